"""The results as a table for people (with the targets and the spread) and as JSON."""
from __future__ import annotations

import json

from neurodob.experiments.bench.core import TARGETS, BenchResult


def _fmt(v) -> str:
    if isinstance(v, float):
        return f"{v:,.3g}" if abs(v) < 1000 else f"{v:,.0f}"
    return str(v)


_ROWS = (
    ("floor: bare mj_step", "floor_steps_per_s", "physics steps/s", "floor_us_per_physics_step", "us/physics step"),
    ("plant step (tyre, actuator)", "plant_step_us_per_physics_step", "us/physics step", "plant_step_ratio", "x floor"),
    ("plant step, Python mj_step path", "plant_step_python_path_us_per_physics_step", "us/physics step",
     "plant_step_python_path_ratio", "x floor"),
    ("plant step + road projection", "plant_step_observe_us_per_physics_step", "us/physics step", None, None),
    ("Frenet projection (one update)", "tracker_update_us", "us/update", None, None),
    ("plant step, flat plane (map2)", "surface_flat_us_per_physics_step", "us/physics step", None, None),
    ("  on the 3-D surface: banked", "surface_banked_us_per_physics_step", "us/physics step", "surface_banked_ratio", "x flat"),
    ("  crown", "surface_crown_us_per_physics_step", "us/physics step", "surface_crown_ratio", "x flat"),
    ("  hilly", "surface_hilly_us_per_physics_step", "us/physics step", "surface_hilly_ratio", "x flat"),
    ("  rough (ISO class C)", "surface_rough_us_per_physics_step", "us/physics step", "surface_rough_ratio", "x flat"),
    ("  split_mu", "surface_split_mu_us_per_physics_step", "us/physics step", "surface_split_mu_ratio", "x flat"),
    ("  worst 3-D over flat", "surface_step_ratio", "x flat", None, None),
    ("lean runner, LQR", "closed_loop_lqr_control_steps_per_s", "control steps/s", "closed_loop_lqr_overhead_ratio", "x floor"),
    ("lean runner, LQR+NeuroDOB", "closed_loop_neurodob_control_steps_per_s", "control steps/s", "overhead_ratio", "x floor"),
    ("lean runner, preview", "closed_loop_preview_control_steps_per_s", "control steps/s", "closed_loop_preview_over_lqr", "x LQR"),
    ("  real-time factor (1 core)", "realtime_factor_neurodob", "x real time", None, None),
    ("floor, radial tyre on the flat road", "flat_radial_floor_us_per_physics_step", "us/physics step",
     "flat_radial_floor_over_contact_floor", "x today's floor"),
    ("  lean runner on it, LQR+NeuroDOB", "closed_loop_flat_radial_neurodob_realtime_factor", "x real time",
     "closed_loop_flat_radial_neurodob_over_contact_floor_ratio", "x today's floor"),
    ("lean runner, Python path, LQR", "closed_loop_python_lqr_overhead_ratio", "x floor",
     "closed_loop_python_over_compiled_lqr", "x compiled"),
    ("lean runner, Python path, NeuroDOB", "closed_loop_python_neurodob_overhead_ratio", "x floor",
     "closed_loop_python_over_compiled_neurodob", "x compiled"),
    ("dm_control env, trivial task", "dm_control_trivial_overhead_ratio", "x floor (this path's floor)",
     "dm_control_own_overhead_us_per_control_step", "us/control step dm_control's own"),
    ("dm_control env, LQR", "dm_control_lqr_control_steps_per_s", "control steps/s", "dm_control_lqr_overhead_ratio", "x floor"),
    ("dm_control env, LQR+NeuroDOB", "dm_control_neurodob_control_steps_per_s", "control steps/s", "dm_control_neurodob_overhead_ratio", "x floor"),
    ("  with the Python plant step, LQR", "dm_control_python_plant_lqr_overhead_ratio", "x floor",
     "dm_control_python_plant_over_compiled_lqr", "x compiled plant step"),
    ("  with the Python plant step, NeuroDOB", "dm_control_python_plant_neurodob_overhead_ratio", "x floor",
     "dm_control_python_plant_over_compiled_neurodob", "x compiled plant step"),
    ("NeuroDOB step (folded runtime)", "neurodob_inference_us", "us/step", "neurodob_mlp_run_us", "us MLP only"),
    ("NeuroDOB torch eager, batch 1", "torch_eager_batch1_us", "us/step", "torch_over_runtime", "x runtime"),
    ("training, ~50k samples", "training_s_per_epoch", "s/epoch", "training_rows", "train rows"),
    ("render 640x480", "render_fps", "frames/s", None, None),
    ("MP4 encoding 640x480", "mp4_encode_fps", "frames/s", None, None),
    ("process pool, 2 workers", "process_pool_speedup", "x serial", "pool_serial_s", "s serial"),
    ("  from CPU time (idle machine)", "process_pool_cpu_bound_speedup", "x serial", "pool_parent_cpu_s",
     "s CPU in the parent"),
    ("  a run's CPU in the pool over alone", "pool_run_cpu_over_serial", "x", None, None),
    ("  other jobs' CPU meanwhile", "pool_background_cores_pool", "cores busy (pool run)", "pool_background_cores_serial", "cores, serial run"),
    ("Ray local, 2 workers", "ray_speedup", "x serial", "ray_start_s", "s start, not counted"),
    ("Ray two-node local cluster", "ray_cluster_speedup", "x serial", "ray_cluster_start_s", "s start, not counted"),
    ("Ray per-task overhead", "ray_task_overhead_ms", "ms/task", "ray_task_roundtrip_ms", "ms round trip"),
)


def _with_spread(res: dict, key: str, unit: str) -> str:
    """``value unit``, and for a median of repetitions ``[min-max, n=N]``."""
    sp = res.get("spread", {}).get(key)
    cell = f"{_fmt(res[key])} {unit}"
    if sp and sp.get("repeats", 0) > 1:
        cell += f" [median of {sp['repeats']}: {_fmt(sp['min'])}-{_fmt(sp['max'])}]"
    return cell


def format_table(res: "BenchResult | dict") -> str:
    """The results (a :class:`BenchResult` or its flat JSON form) as a table for people, with the targets;
    a missing number shows its reason, a median its range over the repetitions, failures come first."""
    if isinstance(res, BenchResult):
        res = res.to_dict()
    missing = res.get("missing", {})
    failed = res.get("failed", {})
    lines = [f"neurodob bench{' (quick)' if res.get('quick') else ''}: plant {res.get('plant')}, road {res.get('road')}, "
             f"{res.get('physics_timestep_s')} s physics x {res.get('n_substeps')} per {res.get('control_timestep_s')} s control step",
             f"step path: {res.get('step_path')}"
             + (f" (fallback: {res['step_path_fallback_reason']})" if res.get("step_path_fallback_reason") else ""),
             f"machine: {res.get('cpu')}, {res.get('cpus')} CPUs, load average {res.get('load_avg_before', [0])[0]:.2f} -> "
             f"{res.get('load_avg_after', [0])[0]:.2f}"]
    lines += [f"FAILED: {what}: {why}" for what, why in failed.items()]
    lines.append("")
    w = max(len(r[0]) for r in _ROWS)
    for label, k1, u1, k2, u2 in _ROWS:
        if k1 not in res:
            continue
        cell = _with_spread(res, k1, u1) if res[k1] is not None else missing.get(k1, "not measured")
        if k2 and res.get(k2) is not None:
            cell += f"   ({_with_spread(res, k2, u2)})"
        tgt = TARGETS.get(k1) or TARGETS.get(k2 or "")
        if tgt:
            key = k1 if k1 in TARGETS else k2
            ok = res.get("targets_met", {}).get(key)
            verdict = "not measured" if ok is None else ("met" if ok else "MISSED")
            cell += f"   [target {key} {tgt[0]} {tgt[1]:g}: {verdict}]"
        lines.append(f"{label:<{w}}  {cell}")
    return "\n".join(lines)


def to_json(res: "BenchResult | dict") -> str:
    """The flat JSON form (:meth:`BenchResult.to_dict`) as text."""
    return json.dumps(res.to_dict() if isinstance(res, BenchResult) else res, indent=2, sort_keys=True, default=str)
