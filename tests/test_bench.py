"""``neurodob bench --quick`` runs end to end and reports every headline number (no timing assertions)."""
from __future__ import annotations

import json
import math

import pytest

from neurodob.experiments.bench import REQUIRED_KEYS, format_table

pytestmark = pytest.mark.slow  # the whole pipeline: registered in pyproject.toml, run by `make test`


@pytest.fixture(scope="module")
def quick_bench(tmp_path_factory):
    from neurodob.cli import main

    out = tmp_path_factory.mktemp("bench") / "bench.json"
    # Ray and the pool are covered by tests/test_sweep.py; here they would only cost time
    rc = main(["bench", "--quick", "--json", "--skip", "ray,pool", "--out", str(out)])
    assert rc == 0
    return json.loads(out.read_text())


def positive_finite(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) and v > 0


def test_quick_bench_reports_every_required_number_positive_and_finite(quick_bench):
    for key in REQUIRED_KEYS:
        v = quick_bench[key]
        if key == "render_fps" and v is None:
            assert quick_bench["missing"][key].startswith("unavailable: ")  # no GL on this machine: said, not crashed
            continue
        assert positive_finite(v), (key, v)


def test_quick_bench_measures_each_route_and_the_runtime_against_torch(quick_bench):
    for key in ("floor_us_per_physics_step", "plant_step_us_per_physics_step", "closed_loop_lqr_control_steps_per_s",
                "dm_control_lqr_control_steps_per_s", "dm_control_neurodob_control_steps_per_s",
                "torch_eager_batch1_us", "training_s_per_epoch", "realtime_factor_neurodob"):
        assert positive_finite(quick_bench[key]), key
    assert quick_bench["training_rows"] >= 49_000
    assert quick_bench["runtime_vs_torch_max_abs_diff_rad"] < 1e-5  # the folded runtime is the same network
    assert quick_bench["ray_task_overhead_ms"] is None and quick_bench["process_pool_speedup"] is None
    assert quick_bench["missing"]["ray_task_overhead_ms"] == quick_bench["missing"]["process_pool_speedup"] == "skipped"


def test_bench_numbers_are_numbers_or_none_with_a_reason(quick_bench):
    """Typed results: no number is ever a string; a missing one is None and says why, in one place."""
    strings = {"cpu", "python", "plant", "road", "neurodob_model", "step_path", "step_path_fallback_reason",
               "render_settings", "ray_version"}
    for key, v in quick_bench.items():
        if key in strings or key in ("versions", "missing", "targets", "targets_met", "load_avg_before",
                                     "load_avg_after", "quick", "spread", "failed"):
            continue
        assert v is None or (isinstance(v, (int, float)) and not isinstance(v, bool)), (key, v)
        assert (v is None) == (key in quick_bench["missing"]), key
    assert all(why == "skipped" or why.startswith("unavailable: ") for why in quick_bench["missing"].values())
    assert quick_bench["failed"] == {}   # nothing raised: a failure would be listed here and in missing
    assert quick_bench["targets_met"]["process_pool_speedup"] is None   # not measured: neither met nor missed
    assert isinstance(quick_bench["targets_met"]["overhead_ratio"], bool)


def test_a_failing_section_is_reported_as_failed_and_the_rest_runs(monkeypatch, capsys):
    from neurodob.experiments import bench

    def broken(ctx):
        raise RuntimeError("no such renderer")

    monkeypatch.setitem(bench.SECTION_FUNCTIONS, "render", broken)
    res = bench.run_bench(quick=True, skip=("training", "inference", "pool", "ray"))
    why = "failed: RuntimeError: no such renderer"
    assert res.get("render_fps") is None and res.missing["render_fps"] == why and res.failed == {"render": why}
    assert res.get("floor_steps_per_s") > 0 and res.missing["neurodob_inference_us"] == "skipped"
    assert "render_fps" in res.to_dict() and res.to_dict()["render_fps"] is None
    assert res.to_dict()["failed"] == {"render": why}
    table = bench.format_table(res)
    assert f"FAILED: render: {why}" in table.splitlines()[:6]   # at the top, not hidden in a row


def test_the_command_exits_1_when_a_section_failed(monkeypatch, capsys):
    from neurodob.cli import main
    from neurodob.experiments import bench

    def broken(ctx):
        raise ValueError("bad sweep")

    monkeypatch.setitem(bench.SECTION_FUNCTIONS, "pool", broken)
    assert main(["bench", "--quick", "--json", "--skip", "training,inference,render,ray"]) == 1
    out, err = capsys.readouterr()
    assert '"process_pool_speedup": null' in out and "1 part(s) failed: pool" in err


def test_every_ratio_is_a_median_of_at_least_five_alternating_repeats(quick_bench):
    from neurodob.experiments.bench import MIN_REPEATS

    spread = quick_bench["spread"]
    ratios = [k for k, v in quick_bench.items() if isinstance(v, float) and ("ratio" in k or "speedup" in k
                                                                         or k.endswith("_over_lqr") or "_over_" in k)]
    assert "overhead_ratio" in ratios and "dm_control_neurodob_overhead_ratio" in ratios
    for k in ratios:
        sp = spread[k]
        assert sp["repeats"] >= MIN_REPEATS, k
        assert sp["min"] <= sp["q25"] <= sp["median"] <= sp["q75"] <= sp["max"], k
        assert sp["median"] == quick_bench[k], k


def test_the_radial_tyre_on_the_flat_road_is_timed_against_its_own_and_todays_floor(quick_bench):
    assert 0.0 < quick_bench["flat_radial_floor_over_contact_floor"] < 1.0   # no contact to solve: cheaper
    for k in ("closed_loop_flat_radial_neurodob_overhead_ratio", "closed_loop_flat_radial_neurodob_realtime_factor",
              "closed_loop_flat_radial_lqr_over_contact_floor_ratio"):
        assert positive_finite(quick_bench[k]), k


def test_the_dm_control_floor_and_both_lean_paths_are_measured(quick_bench):
    assert positive_finite(quick_bench["dm_control_trivial_overhead_ratio"])
    assert isinstance(quick_bench["dm_control_own_overhead_us_per_control_step"], float)
    for name in ("lqr", "neurodob"):
        assert positive_finite(quick_bench[f"closed_loop_python_{name}_overhead_ratio"])
        assert positive_finite(quick_bench[f"closed_loop_python_over_compiled_{name}"])
    # the trivial task does less than the lane-keeping task on the same physics
    assert quick_bench["dm_control_trivial_overhead_ratio"] < quick_bench["dm_control_lqr_overhead_ratio"] * 1.5
    table = format_table(quick_bench)
    assert "dm_control env, trivial task" in table and "[median of " in table


def test_quick_bench_reports_the_step_path_and_times_the_python_fallback(quick_bench):
    assert quick_bench["step_path"] in ("c", "python")
    if quick_bench["step_path"] == "c":
        assert quick_bench["step_path_fallback_reason"] is None
        assert positive_finite(quick_bench["plant_step_python_path_us_per_physics_step"])
    else:  # the fallback says why
        assert quick_bench["step_path_fallback_reason"]
    assert "step path: " + quick_bench["step_path"] in format_table(quick_bench)


def test_bench_table_names_the_targets(quick_bench):
    table = format_table(quick_bench)
    assert "overhead_ratio <= 1.2" in table and "real-time factor" in table
    assert "dm_control_neurodob_overhead_ratio <= 1.5" in table and "process_pool_speedup >= 1.85" in table


def test_bench_rejects_an_unknown_section():
    from neurodob.experiments.bench import run_bench
    from neurodob.errors import InputError

    with pytest.raises(InputError, match="colour"):
        run_bench(quick=True, skip=("colour",))


def test_quick_bench_times_the_3d_surface_against_the_flat_plane(quick_bench):
    from neurodob.experiments.bench import SURFACE_ROADS

    ratios = [quick_bench[f"surface_{name}_ratio"] for name in SURFACE_ROADS]
    assert all(math.isfinite(r) and r > 0.0 for r in ratios)
    assert quick_bench["surface_step_ratio"] == max(ratios) and quick_bench["surface_flat_us_per_physics_step"] > 0.0
    assert "surface_step_ratio" in quick_bench["targets_met"]
