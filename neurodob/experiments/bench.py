"""How close the closed loop runs to the physics floor, and what everything around it costs.

:func:`run_bench` measures, in one process with one plant model and one set of settings:

* the floor: bare ``mj_step`` of the plant's model (physics steps/s);
* :meth:`Plant.step` with its tyre model and actuator (per physics step), and with the road projection;
  which step path the plant uses (``step_path``: ``c`` or the ``python`` fallback, with the reason) and
  the Python path's cost beside it;
* :meth:`Plant.step` on the 3-D road surface (contact planes, tyre forces in the contact plane) of
  each 3-D task road against the same plant on the flat plane of map2 (``surface_step_ratio``: the worst);
* closed-loop control steps/s of LQR, preview and LQR+NeuroDOB through the lean runner
  (:func:`neurodob.sim.rollout.rollout`; its compiled loop, :mod:`neurodob.sim.kernel`, and its Python loop,
  ``closed_loop_python_*``) and through the dm_control environment (``tasks.load``; with the plant's compiled
  per-call step, and with its Python step, ``dm_control_python_plant_*``), and dm_control on a trivial task
  on the same physics (``dm_control_trivial_*``: that path's floor);
* the same car on its radial tyres on the flat road (``tyre.flat_road_vertical: radial_spring``, opt-in): its
  floor and the lean runner on it (``flat_radial_*``, ``closed_loop_flat_radial_*``);
* NeuroDOB inference per step: the folded, compiled runtime against torch eager at batch 1;
* training seconds per epoch on ~50k samples (synthetic data: the cost does not depend on the values);
* render frames/s at 640x480 and MP4 encoding frames/s;
* process-pool speedup on 2 workers against serial for a small sweep, and Ray's per-task overhead.

Timing discipline: every timed block runs with the garbage collector off; single-core blocks are
timed in thread CPU time (robust on a shared machine), rendering, encoding and the parallel sweeps in
wall time; the floor, plant and closed-loop blocks are interleaved within each repetition (so
background load hits them alike). Every ratio is formed within one repetition (both of its blocks ran
side by side) and reported as the **median** over at least :data:`MIN_REPEATS` alternating repetitions,
with its spread (min, quartiles, max, count) in ``spread``; every time is the median of its blocks too.
``overhead_ratio`` is the closed-loop time per physics step over the bare ``mj_step`` time per physics
step. Results are typed (:class:`BenchResult`): every number is a number, or None with its reason in
``missing``: ``"skipped"``, ``"unavailable: <reason>"`` when an optional dependency or facility is
absent (no Ray, no GL context), or ``"failed: <error>"`` when a section or block raised -- a failure is
also listed in ``failed`` and printed at the top of the table, and ``neurodob bench`` then exits 1.
"""
from __future__ import annotations

import gc
import json
import math
import os
import platform
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np

__all__ = ["run_bench", "BenchResult", "Section", "SECTION_FUNCTIONS", "format_table", "to_json", "TARGETS", "REQUIRED_KEYS",
           "SECTIONS", "MIN_REPEATS", "spread_of"]

# issue 23's targets (on an idle 2-core machine): overhead_ratio, dm_control_neurodob_overhead_ratio,
# realtime_factor_neurodob and process_pool_speedup; the others are the earlier ones
TARGETS = {"overhead_ratio": ("<=", 1.2), "realtime_factor_neurodob": (">=", 220.0),
           "dm_control_neurodob_overhead_ratio": ("<=", 1.5),
           "closed_loop_preview_over_lqr": ("<=", 1.2), "surface_step_ratio": ("<=", 1.3),
           "neurodob_inference_us": ("<=", 30.0), "process_pool_speedup": (">=", 1.85),
           "tracker_update_us": ("<=", 5.0), "vector_env_overhead_ratio": ("<=", 1.1),
           "gym_overhead_ratio": ("<=", 1.7), "sensors_cost_fraction": ("<=", 0.10)}  # the projection's cost was a unit-test timing; its target lives here
REQUIRED_KEYS = ("floor_steps_per_s", "closed_loop_neurodob_control_steps_per_s", "overhead_ratio",
                 "realtime_factor_neurodob", "neurodob_inference_us", "render_fps")
ROAD = "map2"
MIN_REPEATS = 5   # every ratio is the median of at least this many alternating repetitions


# Single-core blocks are timed in CPU time of this thread: on a machine shared with other jobs, wall
# time measures the scheduler; thread CPU time measures the work (cache pollution by neighbours remains).
CLOCK = time.thread_time


def _timed(fn: Callable[[], float | None], clock: Callable[[], float] = CLOCK) -> float:
    """Time of ``fn()`` [s] on ``clock`` with the garbage collector off; ``fn`` may return its own timing."""
    was = gc.isenabled()
    gc.disable()
    try:
        t0 = clock()
        own = fn()
        t = clock() - t0
    finally:
        if was:
            gc.enable()
    return t if own is None else own


def _unavailable(exc: BaseException | str) -> str:
    msg = exc if isinstance(exc, str) else (str(exc).splitlines()[0] if str(exc) else type(exc).__name__)
    if not isinstance(exc, str) and isinstance(exc, ImportError):
        msg = f"{getattr(exc, 'name', None) or msg} not installed"
    return f"unavailable: {msg}"


def _failed(exc: BaseException) -> str:
    """The reason of a number that could not be measured because its code raised: ``failed: <Type>: <first line>``."""
    first = str(exc).splitlines()[0] if str(exc) else ""
    return f"failed: {type(exc).__name__}{': ' + first if first else ''}"


def _floor_timer(plant, n_phys: int) -> Callable[[], float]:
    """A block timing ``n_phys`` bare ``mj_step`` calls of ``plant``'s model (reset first): the floor [s/step]."""
    import mujoco

    m, d = plant.model, plant.data

    def floor():
        plant.reset(seed=0)
        step = mujoco.mj_step
        t0 = CLOCK()
        for _ in range(n_phys):
            step(m, d)
        return (CLOCK() - t0) / n_phys
    return floor


def spread_of(samples) -> dict:
    """Median and spread of repeated measurements: ``median``, ``min``, ``q25``, ``q75``, ``max``, ``repeats``."""
    a = np.asarray([x for x in samples if x is not None and math.isfinite(x)], float)
    if not len(a):
        return {"median": math.nan, "min": math.nan, "q25": math.nan, "q75": math.nan, "max": math.nan, "repeats": 0}
    q25, med, q75 = np.percentile(a, [25, 50, 75]).tolist()
    return {"median": med, "min": float(a.min()), "q25": q25, "q75": q75, "max": float(a.max()), "repeats": int(len(a))}


# ------------------------------------------------------------------------------------ NeuroDOB model
def synthetic_dataset(n_rows: int, K: np.ndarray, seed: int = 0):
    """One continuous 100 Hz segment with plausible scales: delta_d = delta_lqr + a small smooth term."""
    from neurodob.learning.dataset import Dataset

    rng = np.random.default_rng(seed)
    x = rng.standard_normal((n_rows, 4)) * np.array([0.05, 0.05, 0.01, 0.02])
    d_lqr = -(x @ np.asarray(K, float).reshape(4))
    d_d = d_lqr + 0.004 * np.tanh(8.0 * x[:, 0]) + 0.002 * np.sin(40.0 * x[:, 2]) + 1e-4 * rng.standard_normal(n_rows)
    cols = {"time_s": np.arange(n_rows) * 0.01, "speed_mps": np.full(n_rows, 50 / 3.6),
            "e_y": x[:, 0], "e_y_dot": x[:, 1], "e_psi": x[:, 2], "e_psi_dot": x[:, 3],
            "delta_lqr": d_lqr, "delta_d": d_d}
    return Dataset(cols, {"road": "synthetic", "driver": "synthetic", "plant": "default", "seed": seed})


def train_tiny(plant_cfg, epochs: int, n_train: int = 50_000, seed: int = 0) -> dict:
    """Train a NeuroDOB network for ``epochs`` on synthetic data with about ``n_train`` training rows;
    returns the checkpoint dict (its ``metrics`` hold ``seconds_per_epoch`` and ``n_train``)."""
    from neurodob.vehicle.bicycle import BicycleModel
    from neurodob.learning.train import TrainConfig, train
    from neurodob.controllers.lqr import LQRWeights, design_lqr

    K = design_lqr(BicycleModel.from_plant(plant_cfg), LQRWeights())
    cfg = TrainConfig(max_epochs=epochs, early_stop_patience=max(epochs, 1), seed=seed)
    n_rows = int(math.ceil(n_train / (1.0 - cfg.val_fraction))) + 2 * cfg.val_gap_samples * cfg.val_blocks
    return train(synthetic_dataset(n_rows, K, seed), cfg, progress=False)


# ------------------------------------------------------------------------------------ benches
def _bench_inference(ckpt: dict, ctrl, n: int, reps: int) -> "Section":
    """µs per call of the runtime (FoldedMLP.run and the whole controller step) and torch eager: the three
    loops alternate within each of ``reps`` repetitions; medians, ``torch_over_runtime`` per repetition."""
    import torch

    from neurodob import signals as S
    from neurodob.learning.runtime import FoldedMLP
    from neurodob.learning.train import build_model

    sec = Section()
    net = FoldedMLP.from_checkpoint(ckpt)
    net.input_buffer[:] = 0.01
    obs = np.zeros(S.N_OBS)
    obs[:4] = (0.05, -0.02, 0.01, 0.003)
    obs[S.SPEED] = 13.9

    def loop_run():
        run = net.run
        for _ in range(n):
            run()

    def loop_step():
        step = ctrl.step
        for _ in range(n):
            step(obs)

    model = build_model(ckpt)
    model.eval()
    xt = torch.full((1, net.n_in), 0.01, dtype=next(model.parameters()).dtype)
    n_t = max(n // 10, 200)

    def loop_torch():
        with torch.no_grad():
            for _ in range(n_t):
                model(xt)

    prev = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        loop_torch()  # warm-up
        loop_run()
        loop_step()
        runs, steps, torches = [], [], []
        for _ in range(max(reps, MIN_REPEATS)):
            runs.append(_timed(loop_run) / n)
            steps.append(_timed(loop_step) / n)
            torches.append(_timed(loop_torch) / n_t)
        X = np.random.default_rng(0).standard_normal((256, net.n_in)) * 0.05
        Xs = (X - np.asarray(ckpt["input_mean"])) / np.asarray(ckpt["input_std"])
        with torch.no_grad():
            ref = model(torch.from_numpy(Xs).to(xt.dtype)).double().numpy() * ckpt["target_std"] + ckpt["target_mean"]
        diff = float(np.max(np.abs(net.batch(X) - ref)))
    finally:
        torch.set_num_threads(prev)
    sec.median("neurodob_inference_us", [t * 1e6 for t in steps])
    sec.median("neurodob_mlp_run_us", [t * 1e6 for t in runs])
    sec.median("torch_eager_batch1_us", [t * 1e6 for t in torches])
    sec.median("torch_over_runtime", [a / b for a, b in zip(torches, runs)])
    sec.values["runtime_vs_torch_max_abs_diff_rad"] = diff
    return sec


def _closed_loop_blocks(plant, controllers: dict, n_ctrl: int, use_dm: bool, python_plant=None):
    """Timed blocks (name -> fn returning seconds per unit) for one repetition; ``python_plant``: the same
    plant on the Python step path (``plant_step_python``), when ``plant`` runs the C path."""
    from neurodob.sim.rollout import rollout

    n_phys = n_ctrl * plant.n_substeps
    blocks = {}

    floor = _floor_timer(plant, n_phys)

    def plant_step(plant=plant):
        plant.reset(seed=0)
        step = plant.step
        t0 = CLOCK()
        for _ in range(n_ctrl):
            step(0.001)
        return (CLOCK() - t0) / n_phys

    obs = np.zeros(20)

    def plant_step_observe():
        from neurodob import signals as S

        o = obs[:S.N_OBS]
        plant.reset(seed=0)
        step, observe = plant.step, plant.observation
        t0 = CLOCK()
        for _ in range(n_ctrl):
            step(0.001)
            observe(o)
        return (CLOCK() - t0) / n_phys

    from neurodob.road.geometry import FrenetTracker

    tracker = FrenetTracker(plant.road)
    s_pts = np.arange(n_ctrl) * plant.cfg.speed.speed_mps * plant.control_timestep_s
    x_pts, y_pts = plant.road.position(s_pts, 0.3)[:2]
    pts = list(zip(x_pts.tolist(), y_pts.tolist(), plant.road.heading_at(s_pts).tolist()))
    v_pts = plant.cfg.speed.speed_mps

    def tracker_update():
        tracker.reset(0.0)
        update = tracker.update
        t0 = CLOCK()
        for x, y, psi in pts:
            update(x, y, psi, v_pts, 0.1, 0.05)
        return (CLOCK() - t0) / len(pts)

    blocks["floor"] = floor
    blocks["tracker_update"] = tracker_update
    blocks["plant_step"] = plant_step
    if python_plant is not None:
        blocks["plant_step_python"] = lambda: plant_step(python_plant)
    blocks["plant_step_observe"] = plant_step_observe
    dt = plant.control_timestep_s
    for name, ctrl in controllers.items():
        for route, kernel in (("lean", None), ("lean_python", False)):   # the compiled step, then the reference
            def lean(ctrl=ctrl, kernel=kernel):
                t0 = CLOCK()
                tr = rollout(ctrl, plant=plant, duration_s=n_ctrl * dt, seed=0, record_qpos=True, kernel=kernel)
                t = CLOCK() - t0
                if tr.info["steps"] != n_ctrl:
                    raise RuntimeError(f"closed loop ended early: {tr.info['termination']}")
                return t / n_ctrl
            blocks[f"{route}_{name}"] = lean
    if use_dm:
        from neurodob import tasks

        env = tasks.load("lane_keeping", ROAD, task_kwargs={"random": 0, "time_limit": n_ctrl * dt + 0.5 * dt,
                                                             "plant": plant.cfg})
        physics = env.physics
        action = np.zeros(1)
        for name, ctrl in controllers.items():
            for route, fast in (("dm", True), ("dm_python_plant", False)):  # Plant.step compiled per call, or not
                def dm(ctrl=ctrl, fast=fast):
                    p = physics.plant
                    saved = p._fast
                    if not fast:
                        p._fast = None
                    try:
                        ts = env.reset()
                        ctrl.reset(p.road, 0)
                        step_env, step_ctrl, sig = env.step, ctrl.step, physics.signals
                        k = 0
                        t0 = CLOCK()
                        while k < n_ctrl:
                            action[0] = step_ctrl(sig())
                            ts = step_env(action)
                            k += 1
                            if ts.last():
                                break
                        t = CLOCK() - t0
                    finally:
                        p._fast = saved
                    if k != n_ctrl:
                        raise RuntimeError(f"dm_control episode ended after {k} of {n_ctrl} steps")
                    return t / n_ctrl
                blocks[f"{route}_{name}"] = dm
        trivial = _trivial_environment(physics, n_ctrl * dt + 0.5 * dt)

        def dm_trivial():
            trivial.reset()
            step_env = trivial.step
            t0 = CLOCK()
            for _ in range(n_ctrl):
                step_env(action)
            return (CLOCK() - t0) / n_ctrl
        blocks["dm_trivial"] = dm_trivial
    return blocks


def _flat_radial_blocks(cfg, road, controllers: dict, n_ctrl: int) -> dict:
    """The same car on its radial tyres on the flat road (``tyre.flat_road_vertical: radial_spring``, opt-in):
    its own floor (bare ``mj_step`` of its model: the wheels touch nothing) and the lean runner's LQR and
    NeuroDOB on it (``flat_radial_*``). Nothing to time when ``cfg``'s tyre has no radial spring."""
    from neurodob.sim.rollout import rollout
    from neurodob.vehicle.plant import Plant

    if cfg.tyre.vertical_model != "radial_spring":
        return {}
    radial = cfg if cfg.tyre.flat_road_vertical == "radial_spring" else cfg.replace(
        **{"tyre.flat_road_vertical": "radial_spring"})
    plant = Plant(radial, road)
    n_phys = n_ctrl * plant.n_substeps
    dt = plant.control_timestep_s

    floor = _floor_timer(plant, n_phys)

    blocks = {"flat_radial_floor": floor}
    for name in ("lqr", "neurodob"):
        if name in controllers:
            def lean(ctrl=controllers[name]):
                t0 = CLOCK()
                tr = rollout(ctrl, plant=plant, duration_s=n_ctrl * dt, seed=0, record_qpos=True)
                t = CLOCK() - t0
                if tr.info["steps"] != n_ctrl:
                    raise RuntimeError(f"closed loop ended early: {tr.info['termination']}")
                return t / n_ctrl
            blocks[f"flat_radial_lean_{name}"] = lean
    return blocks


def _trivial_environment(physics, time_limit_s: float):
    """A dm_control ``Environment`` on the lane-keeping ``physics`` whose task does nothing of its own: the
    action goes to the steering, one constant observation, reward 0, no termination. Its step is the plant
    step and projection plus dm_control's own per-step work: the floor of the dm_control path."""
    from collections import OrderedDict

    from dm_control.rl import control
    from dm_control.suite import base

    class _Trivial(base.Task):
        _obs = OrderedDict(zero=np.zeros(1))

        def initialize_episode(self, physics):
            physics.reset_episode(0)
            super().initialize_episode(physics)

        def action_spec(self, physics):
            from dm_env import specs

            return specs.BoundedArray((1,), np.float64, -np.ones(1), np.ones(1), name="steer_rad")

        def before_step(self, action, physics):
            physics.set_steering(action[0])

        def get_observation(self, physics):
            return self._obs

        def get_reward(self, physics):
            return 0.0

    return control.Environment(physics, _Trivial(random=0), time_limit=time_limit_s,
                               control_timestep=physics.plant.control_timestep_s)


def _bench_render(plant, n_frames: int, reps: int, tmp: Path) -> "Section":
    """640x480 frames/s of the chase view from logged qpos and MP4 encoding frames/s, through
    :mod:`neurodob.sim.render` (its fast settings; wall time: llvmpipe is threaded, ffmpeg runs apart).

    No GL context (no EGL/OSMesa/GLFW, or none that starts) makes ``render_fps`` unavailable and no
    ffmpeg makes ``mp4_encode_fps`` unavailable; anything else that raises is a failure of the section."""
    os.environ.setdefault("MUJOCO_GL", "egl")
    from neurodob.controllers import make_controller
    from neurodob.errors import InputError, OutputError
    from neurodob.sim.rollout import rollout
    from neurodob.vehicle.plant import build_model

    try:
        from neurodob.sim import render as R
    except ImportError as exc:
        return Section().lack("render_fps", exc).lack("mp4_encode_fps", "no rendered frames")
    tr = rollout(make_controller("lqr", plant=plant.cfg), plant=plant, duration_s=n_frames * 0.04, seed=0)
    qpos = tr.qpos[::4]
    model = build_model(plant.cfg, plant.road)  # the renderer edits visual settings in place
    try:
        renderer = R.OffscreenRenderer(model, 640, 480)
    except (ImportError, OSError, RuntimeError, AttributeError, InputError) as exc:  # no GL context here
        return Section().lack("render_fps", f"no GL context ({_unavailable(exc)[len('unavailable: '):]})").lack(
            "mp4_encode_fps", "no rendered frames")
    frames = []
    sec = Section()
    with renderer as r:
        def render_all(keep=False):
            for q in qpos:
                img = r.render_qpos(q, "chase")
                if keep:
                    frames.append(img)

        render_all(keep=True)  # warm-up (shader compile) and the frames to encode
        sec.median("render_fps", [len(qpos) / _timed(render_all, time.perf_counter) for _ in range(reps)])
    sec.values["render_settings"] = (f"640x480 chase view, neurodob.sim.render fast settings, "
                                     f"MUJOCO_GL={os.environ.get('MUJOCO_GL')}")

    def encode():
        R.write_mp4(frames, tmp / "bench.mp4", fps=25)

    try:
        encode()   # warm-up; no ffmpeg here makes the encoding unavailable
    except (ImportError, OutputError) as exc:
        return sec.lack("mp4_encode_fps", exc)
    sec.median("mp4_encode_fps", [len(frames) / _timed(encode, time.perf_counter) for _ in range(max(2, reps - 1))])
    return sec


def _pool_sweep_config(quick: bool):
    from neurodob.experiments.sweep import sweep_config_from_dict

    return sweep_config_from_dict({"name": "bench", "roads": [ROAD], "controllers": ["lqr", "lqr-ff"],
                                   "seeds": [0, 1] if quick else list(range(8)),  # 16 runs: start-up amortised
                                   "duration_s": 4.0 if quick else 60.0})


def _machine_busy_s() -> float | None:
    """CPU seconds all cores of this machine have been busy since boot (Linux ``/proc/stat``)."""
    try:
        f = Path("/proc/stat").read_text().splitlines()[0].split()[1:]
        user, nice, system, idle, iowait, irq, softirq, steal = (float(x) for x in f[:8])
        return (user + nice + system + irq + softirq + steal) / os.sysconf("SC_CLK_TCK")
    except (OSError, ValueError, IndexError):
        return None


def _timed_sweep(cfg, out: Path, executor: str) -> tuple[float, float | None]:
    """(wall time [s], other processes' CPU use during it [cores]) of the bench sweep."""
    from neurodob.experiments import sweep as sw

    sw.clear_plant_cache()  # each executor builds its own plants, as a fresh sweep would
    busy0, own0 = _machine_busy_s(), os.times()
    t0 = time.perf_counter()
    stats = sw.run_sweep(cfg, out, executor=executor, workers=2, progress=False, summary=False)
    wall = time.perf_counter() - t0
    busy1, own1 = _machine_busy_s(), os.times()
    if stats["errors"] or stats["ran"] != cfg.n_runs:
        raise RuntimeError(f"bench sweep with {executor}: {stats['errors']} errors, {stats['ran']} runs")
    other = None
    if busy0 is not None and executor != "ray":  # ray workers are not our children
        own = sum(own1[:4]) - sum(own0[:4])
        other = max(0.0, (busy1 - busy0 - own) / wall)
    return wall, other


def _bench_pool(quick: bool, tmp: Path) -> "Section":
    """Wall time of a small sweep (validation, plant builds, pool start included): serial, then a
    2-worker process pool, alternating, :data:`MIN_REPEATS` times; the speedups are per pair, medians."""
    from neurodob.experiments.sweep import RESULTS_FILE, read_results

    cfg = _pool_sweep_config(quick)
    serials, pools, bg_s, bg_p, cpu_ratio = [], [], [], [], []
    for rep in range(MIN_REPEATS):
        serial, bg_serial = _timed_sweep(cfg, tmp / f"sweep_serial_{rep}", "serial")
        pool, bg_pool = _timed_sweep(cfg, tmp / f"sweep_process_{rep}", "process")
        serials.append(serial)
        pools.append(pool)
        bg_s.append(bg_serial)
        bg_p.append(bg_pool)
        # CPU-time view (robust to other jobs): all runs' CPU in the serial sweep over the busiest
        # worker's CPU in the pool sweep (plant builds included, pool start and parent work left out)
        cpu_serial = sum(r["timing"]["cpu_s"] for r in read_results(tmp / f"sweep_serial_{rep}" / RESULTS_FILE))
        per_worker: dict = {}
        for r in read_results(tmp / f"sweep_process_{rep}" / RESULTS_FILE):
            per_worker[r["timing"]["pid"]] = per_worker.get(r["timing"]["pid"], 0.0) + r["timing"]["cpu_s"]
        cpu_ratio.append(cpu_serial / max(per_worker.values()))
    sec = Section({"pool_sweep_runs": cfg.n_runs, "pool_sweep_run_s": cfg.duration_s})
    sec.median("pool_serial_s", serials)
    sec.median("pool_2workers_s", pools)
    sec.median("process_pool_speedup", [a / b for a, b in zip(serials, pools)])
    sec.median("process_pool_cpu_bound_speedup", cpu_ratio)
    if all(x is not None for x in bg_s + bg_p):
        sec.median("pool_background_cores_serial", bg_s)
        sec.median("pool_background_cores_pool", bg_p)
    else:
        sec.lack(("pool_background_cores_serial", "pool_background_cores_pool"), "no /proc/stat on this machine")
    return sec


def _noop(x):
    return x


def _bench_ray(quick: bool, tmp: Path) -> "Section":
    """Local Ray with 2 CPUs: start time, per-task overhead of a no-op (throughput with 2 workers and
    one-at-a-time round trip), and (full mode) the bench sweep through the ray executor against the serial
    sweep, alternating, :data:`MIN_REPEATS` times (``ray_speedup``: the median of the pairs)."""
    try:
        import ray
    except ImportError as exc:
        return Section().lack("ray_task_overhead_ms", exc)
    n_tasks = 100 if quick else 1000
    t0 = time.perf_counter()
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    sec = Section({"ray_start_s": time.perf_counter() - t0, "ray_version": ray.__version__})
    try:
        f = ray.remote(num_cpus=1)(_noop)
        ray.get([f.remote(i) for i in range(20)])  # workers up
        over, trip = [], []
        m = max(n_tasks // 4, 10)
        for _ in range(MIN_REPEATS):
            t0 = time.perf_counter()
            ray.get([f.remote(i) for i in range(n_tasks)])
            over.append((time.perf_counter() - t0) / n_tasks * 1e3)
            t0 = time.perf_counter()
            for i in range(m):
                ray.get(f.remote(i))
            trip.append((time.perf_counter() - t0) / m * 1e3)
        sec.median("ray_task_overhead_ms", over)
        sec.median("ray_task_roundtrip_ms", trip)
        if not quick:
            cfg = _pool_sweep_config(quick)
            serials, rays = [], []
            for rep in range(MIN_REPEATS):
                serials.append(_timed_sweep(cfg, tmp / f"sweep_serial_ray_{rep}", "serial")[0])
                rays.append(_timed_sweep(cfg, tmp / f"sweep_ray_{rep}", "ray")[0])
            sec.median("ray_2workers_s", rays)
            sec.median("ray_speedup", [a / b for a, b in zip(serials, rays)])
    finally:
        ray.shutdown()
    return sec


def _machine() -> dict:
    cpu = platform.processor() or ""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    vers = {}
    from importlib import metadata

    for name in ("mujoco", "numpy", "torch", "dm-control", "numba"):
        try:
            vers[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            pass
    n_cpu = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    return {"cpu": cpu, "cpus": n_cpu, "python": platform.python_version(), "versions": vers}


SECTIONS = ("training", "closed_loop", "surface", "inference", "rl", "sensors", "render", "pool", "ray")
# the headline numbers of each section: reported missing (None, with the reason) when the section is
# skipped or cannot run
SECTION_KEYS = {"training": ("training_s_per_epoch",),
                "closed_loop": ("floor_steps_per_s", "closed_loop_neurodob_control_steps_per_s", "overhead_ratio",
                                "realtime_factor_neurodob"),
                "surface": ("surface_step_ratio",),
                "inference": ("neurodob_inference_us",),
                "rl": ("vector_env_overhead_ratio", "gym_overhead_ratio"), "sensors": ("sensors_cost_fraction",),
                "render": ("render_fps", "mp4_encode_fps"),
                "pool": ("process_pool_speedup",), "ray": ("ray_task_overhead_ms",)}
SKIPPED = "skipped"


@dataclass
class Section:
    """What one bench section measured: ``values`` (numbers, plus a few descriptive strings such as
    ``step_path``) and, for each number it could not measure, the reason in ``missing``
    (``"skipped"`` or ``"unavailable: <why>"``). A key is in one of the two, never both."""

    values: dict = field(default_factory=dict)
    missing: dict = field(default_factory=dict)
    spread: dict = field(default_factory=dict)    # key -> spread_of(...) of the repetitions behind its median
    failed: dict = field(default_factory=dict)    # what raised (block or section name -> "failed: ...")

    def lack(self, keys, reason) -> "Section":
        """Mark ``keys`` as not measured because of ``reason``: SKIPPED, a string (``unavailable: <it>``)
        or the exception of something optional that is absent (``unavailable: <its first line>``)."""
        why = reason if reason == SKIPPED else _unavailable(reason)
        for k in (keys,) if isinstance(keys, str) else keys:
            self.values.pop(k, None)
            self.spread.pop(k, None)
            self.missing.setdefault(k, why)
        return self

    def fail(self, keys, exc: BaseException, what: str) -> "Section":
        """Mark ``keys`` as not measured because ``what`` raised ``exc`` (a failure: reported, never hidden)."""
        why = _failed(exc)
        self.failed[what] = why
        for k in (keys,) if isinstance(keys, str) else keys:
            self.values.pop(k, None)
            self.spread.pop(k, None)
            self.missing[k] = why
        return self

    def median(self, key: str, samples) -> float:
        """Store the median of ``samples`` as ``key`` and their spread; returns the median."""
        sp = spread_of(samples)
        self.values[key] = sp["median"]
        self.spread[key] = sp
        return sp["median"]


@dataclass
class BenchResult:
    """The bench's results, typed: ``settings`` (what was measured on what: plant, road, time steps,
    machine, load average), ``values`` (key -> number or descriptive string), ``missing`` (key -> why
    it was not measured), ``targets_met`` (target key -> True/False, None when not measured)."""

    settings: dict
    values: dict
    missing: dict
    targets_met: dict
    spread: dict = field(default_factory=dict)
    failed: dict = field(default_factory=dict)

    def get(self, key: str):
        """A measured value, or None when it is missing (see :attr:`missing`) or not a bench key."""
        return self.values.get(key)

    def to_dict(self) -> dict:
        """The flat JSON form: settings and values side by side, each missing key None, plus ``missing``,
        ``targets`` and ``targets_met``."""
        return {**self.settings, **self.values, **{k: None for k in self.missing}, "missing": dict(self.missing),
                "targets": {k: f"{op} {v:g}" for k, (op, v) in TARGETS.items()},
                "targets_met": dict(self.targets_met), "spread": dict(self.spread), "failed": dict(self.failed)}


@dataclass
class _Context:
    """What the sections share: the settings, and what earlier sections made for later ones."""

    quick: bool
    cfg: object            # PlantConfig
    reps: int              # repetitions of each timed block (at least MIN_REPEATS; medians are kept)
    n_ctrl: int            # control steps per closed-loop block
    tmp: Path
    skip: tuple
    model: str | None = None   # NeuroDOB checkpoint (given, or trained by the training section)
    ckpt: dict | None = None
    plant: object = None       # the closed-loop section's Plant (render reuses it)
    ctrls: dict = field(default_factory=dict)


def _section_training(ctx: _Context) -> Section:
    """Training seconds per epoch on ~50k synthetic samples; also the network the later sections time
    (one epoch on 2k rows when training is skipped and no ``model`` was given)."""
    from neurodob.learning.train import load_checkpoint, save_checkpoint

    sec = Section()
    if "training" in ctx.skip:
        sec.lack("training_s_per_epoch", SKIPPED)
        t_ckpt = train_tiny(ctx.cfg, epochs=1, n_train=2000) if ctx.model is None else None
    else:
        t_ckpt = train_tiny(ctx.cfg, epochs=1 if ctx.quick else 3)
        sec.values["training_s_per_epoch"] = t_ckpt["metrics"]["seconds_per_epoch"]
        sec.values["training_rows"] = t_ckpt["metrics"]["n_train"]
    if ctx.model is None:
        ctx.ckpt = t_ckpt
        ctx.model = str(save_checkpoint(t_ckpt, ctx.tmp / "bench_model.pt"))
        sec.values["neurodob_model"] = "synthetic (trained here)"
    else:
        ctx.ckpt = load_checkpoint(ctx.model)
        sec.values["neurodob_model"] = str(ctx.model)
    return sec


_NEURODOB_KEYS = ("closed_loop_neurodob_control_steps_per_s", "overhead_ratio", "realtime_factor_neurodob",
                  "dm_control_neurodob_control_steps_per_s", "dm_control_neurodob_overhead_ratio")


def _section_closed_loop(ctx: _Context) -> Section:
    """The floor, the plant step on both step paths, the lean runner (compiled and Python paths), the
    dm_control environment and dm_control on a trivial task (that path's floor), interleaved within each
    repetition; every ratio per repetition, medians over ``max(reps, MIN_REPEATS)`` repetitions.

    A block that raises is a failure (its numbers ``failed: ...``, listed in ``failed``); no floor, no section."""
    from neurodob.controllers import make_controller
    from neurodob.experiments.plants import plant_for
    from neurodob.road.geometry import load_road
    from neurodob.vehicle.plant import Plant

    sec = Section()
    cfg = ctx.cfg
    plant = ctx.plant = plant_for(cfg, load_road(ROAD))
    sec.values["step_path"] = plant.substeps.path  # how the substeps call MuJoCo: c (compiled) or python
    sec.values["step_path_fallback_reason"] = plant.substeps.fallback_reason
    python_plant = Plant(cfg, road=plant.road, step_path="python") if plant.substeps.path == "c" else None
    ctrls = ctx.ctrls = {"lqr": make_controller("lqr", plant=cfg), "preview": make_controller("preview", plant=cfg)}
    if ctx.model is None:
        sec.lack(_NEURODOB_KEYS, "no NeuroDOB model")
    else:
        ctrls["neurodob"] = make_controller("neurodob", plant=cfg, model=ctx.model)  # a bad model fails the section
    try:
        from neurodob import tasks  # noqa: F401
        use_dm = True
    except ImportError as exc:   # dm_control not installed: that path is unavailable, not failed
        use_dm = False
        sec.lack([f"dm_control_{n}_{k}" for n in (*ctrls, "trivial") for k in ("control_steps_per_s", "overhead_ratio")],
                 exc)
    blocks = _closed_loop_blocks(plant, ctrls, ctx.n_ctrl, use_dm, python_plant)
    blocks.update(_flat_radial_blocks(cfg, plant.road, ctrls, ctx.n_ctrl))
    times: dict = {name: [] for name in blocks}
    failed: dict = {}
    for name, fn in blocks.items():  # warm-up (numba, caches)
        try:
            fn()
        except Exception as exc:  # noqa: BLE001 - reported below as a failure of this block, never hidden
            failed[name] = exc
    if "floor" in failed:
        raise RuntimeError(f"the physics floor could not run: {failed['floor']}")
    reps = max(ctx.reps, MIN_REPEATS)
    for _ in range(reps):
        for name, fn in blocks.items():
            if name not in failed:
                times[name].append(_timed(fn))
    nsub, dt = plant.n_substeps, plant.control_timestep_s
    floor = times["floor"]

    def ratio(name, per=1.0):   # per repetition: the block's time per physics step over that repetition's floor
        return [t / per / f for t, f in zip(times[name], floor)]

    t_floor = sec.median("floor_us_per_physics_step", [t * 1e6 for t in floor]) * 1e-6
    sec.values["floor_steps_per_s"] = 1.0 / t_floor
    sec.values["floor_realtime_factor"] = cfg.simulation.physics_timestep_s / t_floor
    for name, key in (("tracker_update", "tracker_update_us"), ("plant_step", "plant_step_us_per_physics_step"),
                      ("plant_step_observe", "plant_step_observe_us_per_physics_step"),
                      ("plant_step_python", "plant_step_python_path_us_per_physics_step")):
        if name in failed:
            sec.fail(key, failed[name], name)
        elif name in blocks:
            sec.median(key, [t * 1e6 for t in times[name]])
    if "plant_step" in times and "plant_step" not in failed:
        sec.median("plant_step_ratio", ratio("plant_step"))
    if "plant_step_python" in blocks and "plant_step_python" not in failed:
        sec.median("plant_step_python_path_ratio", ratio("plant_step_python"))
    routes = [("lean", "closed_loop", n) for n in ctrls] + [("lean_python", "closed_loop_python", n) for n in ctrls]
    routes += [("dm", "dm_control", n) for n in (*ctrls, "trivial")]
    routes += [("dm_python_plant", "dm_control_python_plant", n) for n in ctrls]
    for route, prefix, name in routes:
        key, label = f"{route}_{name}", f"{prefix}_{name}"
        keys = [f"{label}_{k}" for k in ("control_steps_per_s", "us_per_control_step", "overhead_ratio",
                                        "realtime_factor")]
        if key in failed:
            sec.fail(keys, failed[key], key)
        elif key in blocks:
            t_step = sec.median(keys[1], [t * 1e6 for t in times[key]]) * 1e-6  # per control step
            sec.values[keys[0]] = 1.0 / t_step
            sec.median(keys[2], ratio(key, nsub))
            sec.median(keys[3], [dt / t for t in times[key]])
    if "flat_radial_floor" in times and "flat_radial_floor" not in failed:   # the radial tyre on the flat road
        f_rad = times["flat_radial_floor"]
        sec.median("flat_radial_floor_us_per_physics_step", [t * 1e6 for t in f_rad])
        sec.median("flat_radial_floor_over_contact_floor", [a / b for a, b in zip(f_rad, floor)])
        for name in ctrls:
            key = f"flat_radial_lean_{name}"
            keys = [f"closed_loop_flat_radial_{name}_{k}" for k in ("us_per_control_step", "overhead_ratio",
                                                                     "over_contact_floor_ratio", "realtime_factor")]
            if key in failed:
                sec.fail(keys, failed[key], key)
            elif key in times:
                sec.median(keys[0], [t * 1e6 for t in times[key]])
                sec.median(keys[1], [t / nsub / f for t, f in zip(times[key], f_rad)])   # over its own floor
                sec.median(keys[2], ratio(key, nsub))                                     # over today's floor
                sec.median(keys[3], [dt / t for t in times[key]])
    elif "flat_radial_floor" in failed:
        sec.fail("flat_radial_floor_us_per_physics_step", failed["flat_radial_floor"], "flat_radial_floor")
    if "dm_trivial" in times and "dm_trivial" not in failed and "plant_step_observe" not in failed:
        # dm_control's own cost per control step: its trivial task over the same plant step and projection
        sec.median("dm_control_own_overhead_us_per_control_step",
                   [(a - nsub * b) * 1e6 for a, b in zip(times["dm_trivial"], times["plant_step_observe"])])
    for a, b, key in (("lean_preview", "lean_lqr", "closed_loop_preview_over_lqr"),   # preview's cost against LQR's
                      ("lean_python_lqr", "lean_lqr", "closed_loop_python_over_compiled_lqr"),
                      ("lean_python_neurodob", "lean_neurodob", "closed_loop_python_over_compiled_neurodob"),
                      ("dm_python_plant_lqr", "dm_lqr", "dm_control_python_plant_over_compiled_lqr"),
                      ("dm_python_plant_neurodob", "dm_neurodob", "dm_control_python_plant_over_compiled_neurodob")):
        if a in times and b in times and a not in failed and b not in failed:
            sec.median(key, [x / y for x, y in zip(times[a], times[b])])
    v = sec.values
    if "closed_loop_neurodob_overhead_ratio" in v:
        v["overhead_ratio"] = v["closed_loop_neurodob_overhead_ratio"]
        sec.spread["overhead_ratio"] = sec.spread["closed_loop_neurodob_overhead_ratio"]
        v["realtime_factor_neurodob"] = v["closed_loop_neurodob_realtime_factor"]
        sec.spread["realtime_factor_neurodob"] = sec.spread["closed_loop_neurodob_realtime_factor"]
    else:
        why = sec.missing.get("closed_loop_neurodob_control_steps_per_s", "unavailable: no NeuroDOB run")
        for k in _NEURODOB_KEYS:
            sec.missing.setdefault(k, why)
    return sec


SURFACE_ROADS = ("banked", "crown", "hilly", "rough", "split_mu")


def _section_surface(ctx: _Context) -> Section:
    """Plant step per physics step on each 3-D task road (contact planes, tyre forces in the contact
    plane) against the same plant on the flat plane of map2; ``surface_step_ratio`` is the worst.

    Each plant replays the steering of an LQR run on its own road (every car drives its road, on the
    surface), timed around :meth:`Plant.step` only, interleaved; ratios per repetition, medians."""
    from neurodob.controllers import make_controller
    from neurodob.road.geometry import load_road
    from neurodob.sim.rollout import rollout
    from neurodob.vehicle.plant import Plant

    blocks = {}
    for name in (ROAD,) + SURFACE_ROADS:
        plant = Plant(ctx.cfg, load_road(name))
        cmds = rollout(make_controller("lqr", plant=ctx.cfg), plant=plant,
                       duration_s=ctx.n_ctrl * plant.control_timestep_s, seed=0, record_qpos=False).steer_cmd_rad.tolist()

        def block(plant=plant, cmds=cmds):
            plant.reset(seed=0)
            step = plant.step
            t0 = CLOCK()
            for u in cmds:
                step(u)
            return (CLOCK() - t0) / (len(cmds) * plant.n_substeps)
        blocks[name] = block
    for fn in blocks.values():   # warm-up
        fn()
    times = {k: [] for k in blocks}
    for _ in range(max(ctx.reps, MIN_REPEATS)):
        for name, fn in blocks.items():
            times[name].append(_timed(fn))
    sec = Section()
    sec.median("surface_flat_us_per_physics_step", [t * 1e6 for t in times[ROAD]])
    worst = None
    for name in SURFACE_ROADS:
        sec.median(f"surface_{name}_us_per_physics_step", [t * 1e6 for t in times[name]])
        r = sec.median(f"surface_{name}_ratio", [a / b for a, b in zip(times[name], times[ROAD])])
        if worst is None or r > sec.values[f"surface_{worst}_ratio"]:
            worst = name
    # the worst road's median ratio, with that road's spread
    sec.values["surface_step_ratio"] = sec.values[f"surface_{worst}_ratio"]
    sec.spread["surface_step_ratio"] = {**sec.spread[f"surface_{worst}_ratio"], "road": worst}
    return sec


def _section_inference(ctx: _Context) -> Section:
    if ctx.ckpt is None or "neurodob" not in ctx.ctrls:
        return Section().lack("neurodob_inference_us", "no NeuroDOB model")
    return _bench_inference(ctx.ckpt, ctx.ctrls["neurodob"], 5_000 if ctx.quick else 20_000, min(ctx.reps, 7))


def _section_rl(ctx: _Context) -> Section:
    """The RL paths against the bare plant (``Plant.step`` + ``Plant.observation`` on the same plants), in
    this thread's CPU time, alternating: the vector env at N = 64 per car-step
    (:func:`neurodob.tasks.vector_env.measure_overhead`) and one Gymnasium env (``LaneKeepingGymEnv.step``)."""
    sec = Section()
    try:
        import gymnasium  # noqa: F401
    except ImportError as exc:
        return sec.lack(SECTION_KEYS["rl"], exc)
    from neurodob.tasks.gym_env import LaneKeepingGymEnv
    from neurodob.tasks.vector_env import measure_overhead

    reps = max(MIN_REPEATS, 5 if ctx.quick else 9)
    vec = measure_overhead(num_envs=8 if ctx.quick else 64, repeats=reps)
    sec.median("vector_env_overhead_ratio", vec["ratios"])   # per repeat, alternating with the bare plants
    sec.values["vector_env_us_per_car_step"] = float(vec["vector_us"])
    env = LaneKeepingGymEnv("map2", task_kwargs={"random": 0, "time_limit": 1e5})
    obs, _ = env.reset(seed=0)
    plant = env.unwrapped._env.physics.plant if hasattr(env.unwrapped, "_env") else None
    if plant is None:
        return sec.lack("gym_overhead_ratio", "unavailable: the Gym env's plant")
    chunk = 100 if ctx.quick else 400
    act = np.zeros(1)

    def gym_chunk():
        nonlocal obs
        t = CLOCK()
        for _ in range(chunk):
            act[0] = -0.2 * obs[0] - 1.0 * obs[2]
            obs = env.step(act)[0]
        return (CLOCK() - t) / chunk

    def bare_chunk():
        t = CLOCK()
        o = plant.observation()
        for _ in range(chunk):
            plant.step(-0.2 * o[0] - 1.0 * o[2])
            o = plant.observation()
        return (CLOCK() - t) / chunk

    ratios = []
    for _ in range(reps):
        g, b = _timed(gym_chunk), _timed(bare_chunk)
        ratios.append(g / b)
    sec.median("gym_overhead_ratio", ratios)
    env.close()
    return sec


def _section_sensors(ctx: _Context) -> Section:
    """What the sensors and the estimator cost: LQR+FF on the lean runner's Python path (sensors run there)
    through ``production`` against the same run on the true state, alternating; ``sensors_cost_fraction`` is
    the extra time as a fraction of the true-state control step."""
    from neurodob.controllers import make_controller
    from neurodob.sensing import load_sensors
    from neurodob.sim.rollout import rollout

    sec = Section()
    prod = load_sensors("production")
    ctl = make_controller("lqr-ff", plant=ctx.cfg)
    T = 2.0 if ctx.quick else 8.0

    def run(sensors):
        def go():
            rollout(ctl, plant=ctx.plant, duration_s=T, seed=0, record_qpos=False, sensors=sensors, kernel=False)
        return go

    run(prod)()   # compile the filter's kernels outside the timing
    fr = []
    for _ in range(max(MIN_REPEATS, 5 if ctx.quick else 9)):
        plain, sens = _timed(run(None)), _timed(run(prod))
        fr.append((sens - plain) / plain)
    sec.median("sensors_cost_fraction", fr)
    return sec


def _section_render(ctx: _Context) -> Section:
    return _bench_render(ctx.plant, 20 if ctx.quick else 60, 2 if ctx.quick else 3, ctx.tmp)


def _section_pool(ctx: _Context) -> Section:
    return _bench_pool(ctx.quick, ctx.tmp)


def _section_ray(ctx: _Context) -> Section:
    return _bench_ray(ctx.quick, ctx.tmp)


# section name -> function(context) -> Section, run in the order of SECTIONS (a new measurement is a new entry)
SECTION_FUNCTIONS = {"training": _section_training, "closed_loop": _section_closed_loop, "surface": _section_surface,
                     "inference": _section_inference, "rl": _section_rl, "sensors": _section_sensors,
                     "render": _section_render, "pool": _section_pool, "ray": _section_ray}
_SAY = {"training": "training a NeuroDOB network on synthetic data",
        "closed_loop": "closed loop: floor, plant, lean runner, dm_control", "surface": "3-D road surface",
        "inference": "inference", "rl": "vector env and Gym against the bare plant",
        "sensors": "sensors and estimator cost", "render": "render and MP4", "pool": "process pool", "ray": "Ray"}


def run_bench(quick: bool = False, plant="default", model: str | None = None,
              log: Callable[[str], None] | None = None, skip: tuple = ()) -> BenchResult:
    """Run every section of :data:`SECTIONS` in turn; returns the :class:`BenchResult`
    (``.to_dict()``: the flat JSON form with :data:`REQUIRED_KEYS`).

    ``quick`` shortens every block (a functional check, noisier numbers); ``model`` is a NeuroDOB
    checkpoint to use instead of a network trained for a few epochs on synthetic data here. ``skip``
    names sections not to run (``closed_loop`` always runs); their numbers are missing with the reason
    ``"skipped"``. A section that raises reports its numbers missing (``"failed: <error>"``) and is listed
    in ``failed``, and the rest runs; the closed-loop section's failure ends the bench.
    """
    bad = sorted(set(skip) - set(SECTIONS))
    if bad:
        from neurodob.errors import InputError
        raise InputError(f"bench: unknown section {bad[0]!r} to skip; sections: {', '.join(SECTIONS)}")
    from neurodob.vehicle.plant_config import load_plant

    say = log or (lambda s: None)
    cfg = load_plant(plant)
    settings = {"quick": quick, "road": ROAD, "load_avg_before": list(os.getloadavg()), **_machine(),
                "plant": cfg.name, "physics_timestep_s": cfg.simulation.physics_timestep_s,
                "control_timestep_s": cfg.simulation.control_timestep_s, "n_substeps": cfg.simulation.n_substeps}
    values: dict = {}
    missing: dict = {}
    spread: dict = {}
    failed: dict = {}
    with tempfile.TemporaryDirectory(prefix="neurodob-bench-") as td:
        ctx = _Context(quick=quick, cfg=cfg, reps=4 if quick else 25,  # short blocks, many repetitions:
                       n_ctrl=200 if quick else 400,                    # the minimum finds quiet moments
                       tmp=Path(td), skip=tuple(skip), model=model)
        for name in SECTIONS:
            if name in skip and name not in ("training", "closed_loop"):  # training still makes the network
                sec = Section().lack(SECTION_KEYS[name], SKIPPED)
            else:
                say(_SAY[name])
                try:
                    sec = SECTION_FUNCTIONS[name](ctx)
                except Exception as exc:  # noqa: BLE001 - a failed section is reported (failed, missing, exit 1)
                    if name == "closed_loop":
                        raise
                    sec = Section().fail(SECTION_KEYS[name], exc, name)
                    say(f"section {name} FAILED: {sec.failed[name]}")
            values.update(sec.values)
            spread.update(sec.spread)
            failed.update(sec.failed)
            missing.update({k: why for k, why in sec.missing.items() if k not in values})
    settings["load_avg_after"] = list(os.getloadavg())
    met = {}
    for k, (op, bound) in TARGETS.items():
        v = values.get(k)
        met[k] = None if not isinstance(v, (int, float)) else bool(v <= bound if op == "<=" else v >= bound)
    return BenchResult(settings, values, missing, met, spread, failed)


def profile_closed_loop(plant="default", model: str | None = None, seconds: float = 20.0, top: int = 18) -> str:
    """cProfile of one lean closed-loop run (NeuroDOB if ``model`` is given, else LQR) on the Python loop
    (``rollout(kernel=False)``; the compiled loop is one call, with nothing inside for cProfile to see): the
    top entries by own time, as text."""
    import cProfile
    import io
    import pstats

    from neurodob.controllers import make_controller
    from neurodob.road.geometry import load_road
    from neurodob.vehicle.plant import Plant
    from neurodob.vehicle.plant_config import load_plant
    from neurodob.sim.rollout import rollout

    cfg = load_plant(plant)
    p = Plant(cfg, road=load_road(ROAD))
    ctrl = make_controller("neurodob", plant=cfg, model=model) if model else make_controller("lqr", plant=cfg)
    rollout(ctrl, plant=p, duration_s=1.0, kernel=False)
    pr = cProfile.Profile()
    pr.enable()
    rollout(ctrl, plant=p, duration_s=seconds, kernel=False)
    pr.disable()
    s = io.StringIO()
    pstats.Stats(pr, stream=s).sort_stats("tottime").print_stats(top)
    return s.getvalue()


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
    ("  from CPU time (idle machine)", "process_pool_cpu_bound_speedup", "x serial", None, None),
    ("  other jobs' CPU meanwhile", "pool_background_cores_pool", "cores busy (pool run)", "pool_background_cores_serial", "cores, serial run"),
    ("Ray local, 2 workers", "ray_speedup", "x serial", "ray_start_s", "s start, not counted"),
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
