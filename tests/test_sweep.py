"""Sweeps: same numbers from every executor, resumable after a crash, strict config checked before any run."""
from __future__ import annotations

import json

import pytest

from neurodob.experiments import sweep as sw
from neurodob.errors import ConfigError, InputError

TINY = {"name": "tiny", "roads": ["map1", "map2"], "controllers": ["lqr", "lqr-ff"], "seeds": [0],
        "drivers": ["D0"], "duration_s": 2.0}


def tiny(**over):
    return sw.sweep_config_from_dict({**TINY, **over})


def by_id(records):
    return {r["run_id"]: (r["spec"], r["metrics"]) for r in records}


def test_serial_and_process_executors_give_identical_results(tmp_path):
    cfg = tiny()
    a = sw.run_sweep(cfg, tmp_path / "serial", executor="serial", progress=False)
    b = sw.run_sweep(cfg, tmp_path / "process", executor="process", workers=2, progress=False)
    assert a["ran"] == b["ran"] == cfg.n_runs == 4 and a["errors"] == b["errors"] == 0
    ra = by_id(sw.read_results(tmp_path / "serial" / sw.RESULTS_FILE))
    rb = by_id(sw.read_results(tmp_path / "process" / sw.RESULTS_FILE))
    assert ra == rb
    assert {s.run_id for s in sw.expand(cfg)} == set(ra)
    for name in ("summary.md", "summary.json", "summary_rmse_e_y.png"):
        assert (tmp_path / "process" / name).stat().st_size > 0
    assert a["summary"] == b["summary"]


def test_reused_plant_gives_the_same_numbers_as_a_fresh_one():
    spec = sw.expand(tiny(roads=["map2"], controllers=["lqr"]))[0]
    sw.clear_plant_cache()
    fresh = sw.run_one(spec)
    other = sw.run_one(sw.expand(tiny(roads=["map2"], controllers=["lqr"], seeds=[5]))[0])  # same cached plant
    again = sw.run_one(spec)
    assert fresh["status"] == again["status"] == other["status"] == "ok"
    assert fresh["metrics"] == again["metrics"]


def test_run_id_is_stable_and_depends_on_every_field():
    a, b = sw.expand(tiny())[0], sw.expand(tiny())[0]
    assert a.run_id == b.run_id and len(a.run_id) == 16
    ids = {s.run_id for s in sw.expand(tiny(seeds=[0, 1], speeds_kmh=[40, 50]))}
    assert len(ids) == 16


class Stop(Exception):
    pass


@pytest.mark.parametrize("executor", ["serial", "process"])
def test_interrupted_sweep_resumes_without_rerunning_or_losing_runs(tmp_path, executor):
    cfg = tiny()
    seen = []

    def crash_after_two(rec):
        seen.append(rec["run_id"])
        if len(seen) == 2:
            raise Stop

    with pytest.raises(Stop):
        sw.run_sweep(cfg, tmp_path, executor=executor, workers=2, progress=False, on_result=crash_after_two)
    first = sw.read_results(tmp_path / sw.RESULTS_FILE)
    assert [r["run_id"] for r in first] == seen  # what finished is on disk
    # a crash in the middle of writing leaves a torn last line: it is cut off, not a run
    with open(tmp_path / sw.RESULTS_FILE, "a") as fh:
        fh.write('{"run_id": "deadbeef", "status": "ok", "metr')
    resumed = []
    stats = sw.run_sweep(cfg, tmp_path, executor="serial", progress=False, on_result=lambda r: resumed.append(r["run_id"]))
    assert stats["skipped"] == 2 and stats["ran"] == 2
    assert not set(resumed) & set(seen)
    final = [r["run_id"] for r in sw.read_results(tmp_path / sw.RESULTS_FILE)]
    assert sorted(final) == sorted(s.run_id for s in sw.expand(cfg))  # each run exactly once
    again = sw.run_sweep(cfg, tmp_path, executor="serial", progress=False)
    assert again["ran"] == 0 and again["skipped"] == 4


def test_read_results_refuses_a_corrupt_line_in_the_middle(tmp_path):
    p = tmp_path / sw.RESULTS_FILE
    p.write_text('{"run_id": "a"}\nnot json\n{"run_id": "b"}\n')
    with pytest.raises(InputError, match="line 2"):
        sw.read_results(p)


@pytest.mark.parametrize("over, field", [
    ({"speedz_kmh": [50]}, "speedz_kmh"),
    ({"speeds_kmh": [500]}, "speeds_kmh[0]"),
    ({"frictions": [2.0]}, "frictions[0]"),
    ({"seeds": [-1]}, "seeds[0]"),
    ({"duration_s": "long"}, "duration_s"),
    ({"controllers": [{"name": "lqr", "gain": 2}]}, "controllers[0].gain"),
    ({"roads": []}, "roads"),
    ({"group_by": ["colour"]}, "group_by[0]"),
], ids=["unknown-key", "speed-range", "friction-range", "negative-seed", "bad-type", "unknown-controller-key",
        "empty-roads", "bad-group"])
def test_malformed_config_is_rejected_naming_the_field(tmp_path, over, field):
    path = tmp_path / "bad.yaml"
    path.write_text(json.dumps({**TINY, **over}))  # JSON is YAML
    with pytest.raises(ConfigError) as exc:
        sw.load_sweep_config(path)
    assert field in str(exc.value) and str(path) in str(exc.value)


@pytest.mark.parametrize("over, field", [
    ({"roads": ["map1", "no_such_road"]}, "roads[1]"),
    ({"drivers": ["D99"]}, "drivers[0]"),
    ({"plants": ["no_such_plant"]}, "plants[0]"),
    ({"controllers": ["lqr", "pid"]}, "controllers[1].name"),
    ({"controllers": [{"name": "neurodob", "model": "/nonexistent/model.pt"}]}, "controllers[0].model"),
    ({"controllers": ["neurodob"]}, "controllers[0]"),
], ids=["road", "driver", "plant", "controller-name", "model-file", "model-missing"])
def test_unresolvable_names_fail_before_any_run_starts(tmp_path, monkeypatch, over, field):
    def must_not_run(spec):
        raise AssertionError("a run started")

    monkeypatch.setattr(sw, "run_one", must_not_run)
    with pytest.raises(ConfigError) as exc:
        sw.run_sweep(tiny(**over), tmp_path / "out", executor="serial", progress=False)
    assert field in str(exc.value)
    assert not (tmp_path / "out" / sw.RESULTS_FILE).exists()


def test_ray_executor_gives_the_serial_numbers(tmp_path):
    import ray  # noqa: F401 - in the test extra: the Ray executor is tested on every run, never skipped
    cfg = tiny(roads=["map2"], controllers=["lqr"], duration_s=1.0)
    a = sw.run_sweep(cfg, tmp_path / "serial", executor="serial", progress=False)
    b = sw.run_sweep(cfg, tmp_path / "ray", executor="ray", workers=1, progress=False)
    assert a["ran"] == b["ran"] == 1
    assert by_id(sw.read_results(tmp_path / "serial" / sw.RESULTS_FILE)) == \
        by_id(sw.read_results(tmp_path / "ray" / sw.RESULTS_FILE))


def test_ray_executor_without_ray_says_so_in_one_line(tmp_path, monkeypatch):
    import builtins

    real = builtins.__import__

    def no_ray(name, *a, **k):
        if name == "ray":
            raise ImportError("No module named 'ray'")
        return real(name, *a, **k)

    monkeypatch.setattr(builtins, "__import__", no_ray)
    with pytest.raises(sw.ExecutorUnavailable) as exc:
        sw.run_sweep(tiny(), tmp_path, executor="ray", progress=False)
    assert "not installed" in str(exc.value) and "\n" not in str(exc.value)


def test_sweep_command_writes_results_and_summary(tmp_path, capsys):
    from neurodob.cli import main

    cfg = tmp_path / "s.yaml"
    cfg.write_text(json.dumps({**TINY, "roads": ["map2"], "controllers": ["lqr"]}))
    rc = main(["sweep", str(cfg), "--executor", "serial", "--out", str(tmp_path / "out"), "--quiet"])
    assert rc == 0
    out = capsys.readouterr().out
    assert "| lqr | map2 |" in out and "1 ran" in out
    assert (tmp_path / "out" / "summary.md").read_text().count("| lqr |") == 1


def test_editing_an_input_file_gives_new_run_ids(tmp_path):
    from neurodob.road.geometry import ROAD_DIR

    road = tmp_path / "r.yaml"
    road.write_text((ROAD_DIR / "straight.yaml").read_text())
    cfg = tiny(roads=[str(road)])
    before = {s.run_id for s in sw.expand(cfg)}
    assert before == {s.run_id for s in sw.expand(cfg)}
    road.write_text(road.read_text().replace("friction: 0.9", "friction: 0.8") + "\n# edited\n")
    assert not before & {s.run_id for s in sw.expand(cfg)}


def test_mismatch_fields_keep_old_run_ids_and_change_only_the_plant():
    import dataclasses
    import hashlib

    spec = sw.expand(tiny(roads=["map2"], controllers=["lqr"], duration_s=6.0))[0]
    old = {k: v for k, v in dataclasses.asdict(spec).items() if k not in ("plant_overrides_json", "design_speed_kmh", "sensors")}
    old_id = hashlib.sha256(json.dumps(old, sort_keys=True, separators=(",", ":")).encode()).hexdigest()[:16]
    assert spec.run_id == old_id                                   # results of older sweeps stay done
    heavy = dataclasses.replace(spec, plant_overrides_json=json.dumps({"vehicle.mass_scale": 1.2}))
    slow_design = dataclasses.replace(spec, speed_kmh=80.0, design_speed_kmh=50.0)
    scheduled = dataclasses.replace(spec, speed_kmh=80.0)
    assert len({spec.run_id, heavy.run_id, slow_design.run_id, scheduled.run_id}) == 4
    r0, r1, r2, r3 = (sw.run_one(s) for s in (spec, heavy, slow_design, scheduled))
    assert all(r["status"] == "ok" for r in (r0, r1, r2, r3))
    assert r1["metrics"]["rmse_e_y_m"] != r0["metrics"]["rmse_e_y_m"]      # the heavier plant drives differently
    assert r2["metrics"]["rmse_e_y_m"] != r3["metrics"]["rmse_e_y_m"]      # a 50 km/h design differs at 80 km/h
    assert r0["metrics"]["lane_departures"] == 0 and r0["metrics"]["time_out_of_lane_s"] == 0.0


def test_lane_departures_count_each_excursion_once():
    from neurodob.sim.termination import lane_departures

    e = [0.0, 0.95, 1.0, 0.2, -0.95, -0.3, 0.92, 0.93]
    d = lane_departures(e, 0.9, 0.01)
    assert d["lane_departures"] == 3 and d["time_out_of_lane_s"] == pytest.approx(0.05)
    assert lane_departures([1.0, 1.0], 0.9, 0.01)["lane_departures"] == 1
