"""Plug-in drivers and controllers, and --sensors, through suite, robustness and sweep; the suite's steering
effort, deterministic tasks, report and plots; a recorded plant that does not load is an error, not the default."""
from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from neurodob.cli import main
from neurodob.errors import ConfigError
from neurodob.experiments.sweep import RESULTS_FILE, read_results
from neurodob.experiments.sweep.config import ControllerEntry

HERE = Path(__file__).parent
FILE = HERE / "plugin_drivers.py"
DELAYED = f"{FILE}:DelayedLinear"
STANLEY = f"{FILE}:Stanley"


def _one_line_error(capsys) -> str:
    err = capsys.readouterr().err.strip()
    assert err and "\n" not in err and "Traceback" not in err, err
    return err


# ------------------------------------------------------------------------------ bad plug-ins, every command
@pytest.mark.parametrize("command", ["suite", "robustness", "sweep"])
@pytest.mark.parametrize("case", ["missing-file", "missing-class", "wrong-base", "bad-driver", "bad-params"])
def test_a_bad_plugin_is_one_line_naming_it_and_writes_nothing(tmp_path, capsys, command, case):
    plug = tmp_path / "plug.py"
    plug.write_text(FILE.read_text())
    out = tmp_path / "out"
    ctrl, driver, options, needle = {
        "missing-file": (f"{tmp_path}/nope.py:Stanley", None, None, "no such file"),
        "missing-class": (f"{plug}:Nope", None, None, "has no 'Nope'"),
        "wrong-base": (f"{plug}:NotADriver", None, None, "is not a subclass of neurodob.Controller"),
        "bad-driver": ("driver", f"{plug}:Stanley", None, "is not a subclass of neurodob.Driver"),
        "bad-params": (f"{plug}:Stanley", None, {"no_such_gain": 1.0}, "params refused"),
    }[case]
    if command == "sweep":
        cfg = tmp_path / "s.yaml"
        entry = {"name": ctrl.replace(f"{tmp_path}/", ""), **({"options": options} if options else {})}
        cfg.write_text(json.dumps({"roads": ["map2"], "controllers": [entry], "duration_s": 1.0,
                                   **({"drivers": [driver.replace(f"{tmp_path}/", "")]} if driver else {})}))
        argv = ["sweep", str(cfg), "--out", str(out), "--executor", "serial", "--quiet"]
    else:
        if options:   # options of a plug-in come from a controllers file
            f = tmp_path / "c.yaml"
            f.write_text(json.dumps({"controllers": [{"name": ctrl, "options": options}]}))
            ctrl = str(f)
        argv = [command, "--controllers", ctrl, "--out", str(out), "--quiet"]
        argv += ["--driver", driver] if driver else []
        argv += ["--tasks", "map2", "--time-limit", "1"] if command == "suite" else ["--quick", "--factors", "mass"]
    assert main(argv) == 2
    err = _one_line_error(capsys)
    assert needle in err
    assert not out.exists()


# ------------------------------------------------------------------------------ sweep
def test_a_sweep_runs_plugins_relative_to_its_file_through_a_sensors_axis(tmp_path, capsys):
    (tmp_path / "plug.py").write_text(FILE.read_text())
    cfg = tmp_path / "s.yaml"
    cfg.write_text(json.dumps({"name": "plug", "roads": ["map2"], "duration_s": 8.0,
                               "controllers": ["lqr-ff", "plug.py:Stanley", "driver"],
                               "drivers": ["plug.py:DelayedLinear"], "sensors": [None, "ideal", "production"]}))
    out = tmp_path / "out"
    assert main(["sweep", str(cfg), "--out", str(out), "--executor", "serial", "--quiet"]) == 0
    text = capsys.readouterr().out
    assert "9 runs: 9 ran (0 failed)" in text and "plug.py:Stanley" in text and "none (true state)" in text
    recs = {(r["spec"]["controller"], r["spec"]["sensors"]): r["metrics"] for r in read_results(out / RESULTS_FILE)}
    for c in ("lqr-ff", "plug.py:Stanley", "driver"):
        # ideal sensors are the truth to the bit
        for k in ("rmse_e_y_m", "max_abs_e_y_m", "rms_steer_rate_radps"):
            assert recs[(c, "ideal")][k] == recs[(c, None)][k]
        assert recs[(c, "ideal")]["rmse_estimate_e_y_m"] == 0.0 and "rmse_estimate_e_y_m" not in recs[(c, None)]
    # production: LQR+FF reads a noisy, late camera (e_y several times the truth's), the human driver does not
    assert recs[("lqr-ff", "production")]["rmse_e_y_m"] > 3 * recs[("lqr-ff", None)]["rmse_e_y_m"]
    assert 0.002 < recs[("lqr-ff", "production")]["rmse_estimate_e_y_m"] < 0.03
    assert recs[("driver", "production")]["rmse_e_y_m"] == recs[("driver", None)]["rmse_e_y_m"]
    summ = json.loads((out / "summary.json").read_text())
    assert summ["group_by"] == ["controller", "road", "sensors"]      # sensing levels are never pooled
    # --sensors replaces the axis: the production runs are the ones above (same ids: skipped)
    assert main(["sweep", str(cfg), "--out", str(out), "--executor", "serial", "--quiet", "--sensors", "production"]) == 0
    assert "3 runs: 0 ran (0 failed), 3 already done" in capsys.readouterr().out


def test_editing_a_plugin_file_gives_new_run_ids(tmp_path):
    from neurodob.experiments import sweep as sw

    plug = tmp_path / "plug.py"
    plug.write_text(FILE.read_text())
    cfg = sw.sweep_config_from_dict({"roads": ["map2"], "controllers": ["plug.py:Stanley", "driver"],
                                     "drivers": ["plug.py:DelayedLinear"]}, base_dir=tmp_path)
    assert cfg.controllers[0].name == f"{plug}:Stanley" and cfg.drivers == (f"{plug}:DelayedLinear",)
    before = [s.run_id for s in sw.expand(cfg)]
    plug.write_text(FILE.read_text() + "\n# edited\n")
    after = [s.run_id for s in sw.expand(cfg)]
    assert len(set(before)) == 2 and not set(before) & set(after)


# ------------------------------------------------------------------------------ robustness
def test_robustness_sensor_quality_factor_ranks_ideal_production_degraded(tmp_path, capsys):
    """ideal is the nominal run to the bit; LQR+FF degrades with the sensors; the human driver (a plug-in
    through --driver) perceives the road itself and is not moved; the table names the factor."""
    assert main(["robustness", "--controllers", "lqr-ff,driver", "--driver", DELAYED, "--factors", "sensor quality",
                 "--quick", "--out", str(tmp_path), "--quiet", "--json"]) == 0
    summ = json.loads(capsys.readouterr().out)
    assert summ["conditions"] == ["nominal", "sensor quality ideal", "sensor quality production",
                                  "sensor quality degraded"]
    lqr, drv = summ["cells"]["lqr-ff"], summ["cells"]["driver"]
    assert lqr["sensor quality ideal"] == lqr["nominal"]
    e = [lqr[f"sensor quality {s}"]["rmse_e_y_m"] for s in ("ideal", "production", "degraded")]
    assert e[0] < 0.005 and 3 * e[0] < e[1] < e[2], e
    assert {drv[c]["rmse_e_y_m"] for c in summ["conditions"]} == {drv["nominal"]["rmse_e_y_m"]}
    md = (tmp_path / "robustness.md").read_text()
    assert "| sensor quality degraded |" in md and "DelayedLinear" in md


def test_robustness_sensors_apply_to_every_condition_but_the_sensor_factor(tmp_path):
    from neurodob.experiments.robustness import RobustnessConfig, robustness_specs, select_conditions

    cfg = RobustnessConfig(controllers=(ControllerEntry("lqr"),), conditions=select_conditions("mass,sensor quality"),
                           sensors="degraded")
    by = {c.label: s for c, s in robustness_specs(cfg)}
    assert by["nominal"].sensors == by["mass +20 %"].sensors == "degraded"
    assert by["sensor quality production"].sensors == "production"
    assert by["sensor quality degraded"].run_id == by["nominal"].run_id    # the same run, done once


# ------------------------------------------------------------------------------ suite
def test_suite_steering_effort_is_the_applied_wheel_angle_travelled(tmp_path):
    from neurodob import tasks
    from neurodob.controllers import make_controller
    from neurodob.experiments.suite import episode_seed, run_episode

    s = episode_seed(0, 0)
    env = tasks.load("lane_keeping", "map2_normalised", task_kwargs={"random": s, "time_limit": 6.0})
    res = run_episode(env, make_controller("lqr-ff", plant=env.physics.plant.cfg), s)
    # by hand: the same episode, logging the applied road-wheel angle
    env = tasks.load("lane_keeping", "map2_normalised", task_kwargs={"random": s, "time_limit": 6.0})
    ctrl = make_controller("lqr-ff", plant=env.physics.plant.cfg)
    ts = env.reset()
    ctrl.reset(env.physics.road(), s)
    u = [env.physics.steer_applied()]
    lim = env.physics.plant.max_steer_rad
    while not ts.last():
        ts = env.step([ctrl.step(env.physics.signals()) / lim])
        u.append(env.physics.steer_applied())
    du = np.diff(u)
    assert res["steps"] == len(du) == 600
    assert res["steer_total_variation_rad"] == pytest.approx(np.abs(du).sum(), rel=1e-12)
    assert res["rms_steer_rate_radps"] == pytest.approx(np.sqrt(np.mean(du ** 2)) / 0.01, rel=1e-12)
    assert 0.01 < res["rms_steer_rate_radps"] < 1.0          # the random start is steered out


def test_suite_runs_deterministic_tasks_once_and_writes_report_and_plots(tmp_path, capsys):
    from neurodob.experiments.suite import task_ignores_seed

    assert task_ignores_seed("lane_keeping", "map2") and not task_ignores_seed("lane_keeping", "crosswind")
    assert not task_ignores_seed("lane_keeping", "map2_normalised")     # random start
    out = tmp_path / "s"
    assert main(["suite", "--tasks", "map2", "crosswind", "--controllers", f"lqr-ff,{STANLEY},driver", "--driver", "D2",
                 "--episodes", "3", "--time-limit", "3", "--out", str(out), "--quiet", "--workers", "1"]) == 0
    text = capsys.readouterr().out
    assert "ran once with each noise-free controller: lane_keeping/map2" in text
    summ = json.loads((out / "suite.json").read_text())
    rows = {(r["task"], r["controller"]): r for r in summ["rows"]}
    # map2 ignores the seed: lqr-ff and the plug-in run once; the noisy driver D2 runs 3 episodes; crosswind's
    # gusts are seeded: 3 each
    assert rows[("lane_keeping/map2", "lqr-ff")]["episodes"] == 1 and rows[("lane_keeping/map2", "lqr-ff")]["deterministic"]
    assert rows[("lane_keeping/map2", "plugin_drivers.py:Stanley")]["episodes"] == 1
    assert rows[("lane_keeping/map2", "driver")]["episodes"] == 3
    assert all(rows[("lane_keeping/crosswind", c)]["episodes"] == 3 for c in summ["controllers"])
    assert summ["stats"]["total"] == 2 + 3 + 9
    r = rows[("lane_keeping/crosswind", "lqr-ff")]["return"]
    assert r["lo"] < r["mean"] < r["hi"] and r["n"] == 3
    vals = rows[("lane_keeping/crosswind", "lqr-ff")]["returns"]
    from scipy.stats import t

    half = t.ppf(0.975, 2) * np.std(vals, ddof=1) / math.sqrt(3)
    assert r["hi"] - r["mean"] == pytest.approx(half, rel=1e-9)
    report = (out / "report.md").read_text()
    assert "## lane_keeping/map2" in report and "1 (deterministic)" in report and "Ranking by episode return" in report
    assert "steering-rate RMS [mrad/s]" in report and "the `driver` controller is `D2`" in report
    for t_ in ("lane_keeping_map2.png", "lane_keeping_crosswind.png"):
        assert (out / "plots" / t_).read_bytes()[:4] == b"\x89PNG"
        assert f"plots/{t_}" in report


def test_suite_reads_through_the_tasks_sensors_and_never_runs_noisy_sensing_once(tmp_path):
    from neurodob import tasks
    from neurodob.controllers import make_controller
    from neurodob.experiments.suite import episode_seed, run_suite, select_tasks

    pairs = select_tasks(["map2"])
    runs = {}
    for s in (None, "ideal", "production"):
        runs[s] = run_suite([ControllerEntry("lqr-ff")], pairs, tmp_path / str(s), episodes=2, time_limit_s=8.0,
                            workers=1, progress=False, sensors=s)
    row = {s: summ["rows"][0] for s, summ in runs.items()}
    assert row[None]["episodes"] == row["ideal"]["episodes"] == 1          # deterministic, sensing ideal
    assert row["ideal"]["return"]["mean"] == row[None]["return"]["mean"]
    assert "rmse_estimate_e_y_m" not in row["ideal"]                       # ideal runs no sensor model
    assert row["production"]["episodes"] == 2 and not row["production"]["deterministic"]
    ret = row["production"]["returns"]
    assert ret[0] != ret[1]                                                  # seeded sensor noise
    assert row["production"]["rmse_e_y_m"]["mean"] > 3 * row[None]["rmse_e_y_m"]["mean"]
    assert "through the `production` sensors" in (tmp_path / "production" / "report.md").read_text()
    assert 0.002 < row["production"]["rmse_estimate_e_y_m"]["mean"] < 0.03
    # the suite's episode is the task's own: neurodob.tasks.run_episode on the task loaded with the sensors
    s = episode_seed(0, 1)
    env = tasks.load("lane_keeping", "map2", task_kwargs={"random": s, "time_limit": 8.0, "sensors": "production"})
    by_hand = tasks.run_episode(env, make_controller("lqr-ff", plant=env.physics.plant.cfg), s)
    rec = {r["spec"]["episode"]: r["metrics"] for r in read_results(tmp_path / "production" / RESULTS_FILE)}
    assert by_hand["return"] == rec[1]["return"] == ret[1] and by_hand["rmse_e_y_m"] == rec[1]["rmse_e_y_m"]


# ------------------------------------------------------------------------------ no silent fallback
def test_a_recorded_plant_that_does_not_load_is_one_line_not_the_default(tmp_path, capsys):
    from neurodob.commands.common import data_plant
    from neurodob.experiments.robustness import paper_recipe_model
    from neurodob.learning.train import load_checkpoint, save_checkpoint
    from neurodob.vehicle.plant_config import load_plant

    assert data_plant({}) == load_plant("default")                         # no plant recorded: the default
    assert data_plant({"plant": "default"}) == load_plant("default")
    with pytest.raises(ConfigError, match=r"m\.pt: plant = 'no_such_plant'.*--plant"):
        data_plant({"plant": "no_such_plant"}, source="m.pt")
    with pytest.raises(ConfigError, match=r"m\.pt: plant_config: .*--plant"):
        data_plant({"plant_config": {"vehicle": {"mass_kg": -5}}}, source="m.pt")
    model = Path(paper_recipe_model(tmp_path, duration_s=3.0, max_epochs=2))
    ck = load_checkpoint(model)
    ck["plant"], ck["plant_config"] = "no_such_plant", None
    bad = tmp_path / "bad.pt"
    save_checkpoint(ck, bad)
    assert main(["stability", "--model", str(bad), "--road", "map2", "--duration", "2"]) == 2
    err = _one_line_error(capsys)
    assert str(bad) in err and "no_such_plant" in err and "--plant" in err
    assert main(["stability", "--model", str(bad), "--road", "map2", "--duration", "2", "--plant", "default",
                 "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["plant"] == "default"


def test_stability_checks_a_plugin_drivers_states_too(tmp_path, capsys):
    from neurodob.experiments.robustness import paper_recipe_model

    model = paper_recipe_model(tmp_path, duration_s=3.0, max_epochs=2)
    argv = ["stability", "--model", model, "--road", "map2", "--duration", "4", "--json"]
    main(argv)
    plain = json.loads(capsys.readouterr().out)
    main(argv + ["--driver", f"{FILE}:LeakyIntegrator"])
    rep = json.loads(capsys.readouterr().out)
    assert "driver" not in plain["local"] and plain["local_spectral_radius_max_closed_loop"] == rep["local_spectral_radius_max_closed_loop"]
    d = rep["local"]["driver"]
    assert d["n_states"] == 400 and d["termination"] == "time_limit"
    assert rep["local_spectral_radius_max_driver"] == d["local_spectral_radius_max"] > 0.5
    assert main(argv + ["--driver", f"{FILE}:Stanley"]) == 2
    assert "is not a subclass of neurodob.Driver" in _one_line_error(capsys)


def test_suite_jobs_of_older_suites_keep_their_ids_and_new_fields_change_them():
    import dataclasses
    import hashlib

    from neurodob.experiments.suite import suite_jobs

    job = suite_jobs([ControllerEntry("lqr")], [("lane_keeping", "map2")], 1)[0]
    old = {k: v for k, v in dataclasses.asdict(job).items()
           if k not in ("driver", "options_json", "sensors", "inputs_sha256", "random_start")}
    old_id = "suite-" + hashlib.sha256(json.dumps(old, sort_keys=True, separators=(",", ":")).encode()).hexdigest()[:16]
    assert job.run_id == old_id                       # results.jsonl of an older suite stays done
    sensed = suite_jobs([ControllerEntry("lqr")], [("lane_keeping", "map2")], 1, sensors="production")[0]
    drv = suite_jobs([ControllerEntry("driver")], [("lane_keeping", "map2")], 1, driver="D3")[0]
    assert sensed.inputs_sha256 and len({job.run_id, sensed.run_id, drv.run_id}) == 3


def test_a_controllers_file_gives_a_plugin_its_parameters_in_the_suite(tmp_path, capsys):
    f = tmp_path / "c.yaml"
    f.write_text(json.dumps({"controllers": [{"name": STANLEY, "label": "stanley k=0.5", "options": {"k": 0.5}},
                                             {"name": STANLEY, "label": "stanley k=4", "options": {"k": 4.0}}]}))
    assert main(["suite", "--controllers", str(f), "--tasks", "map2_normalised", "--episodes", "1", "--time-limit", "6",
                 "--out", str(tmp_path / "o"), "--quiet", "--json"]) == 0
    rows = {r["controller"]: r for r in json.loads(capsys.readouterr().out)["rows"]}
    # a stiffer cross-track gain holds the line closer from the same random start
    assert rows["stanley k=4"]["rmse_e_y_m"]["mean"] < rows["stanley k=0.5"]["rmse_e_y_m"]["mean"]
    assert rows["stanley k=4"]["rms_steer_rate_radps"]["mean"] > rows["stanley k=0.5"]["rms_steer_rate_radps"]["mean"]


def test_suite_random_start_makes_a_deterministic_tasks_episodes_differ(tmp_path, capsys):
    from neurodob import tasks
    from neurodob.controllers import make_controller
    from neurodob.experiments.suite import episode_seed

    out = tmp_path / "s"
    assert main(["suite", "--tasks", "map2", "--controllers", "lqr-ff", "--episodes", "2", "--time-limit", "3",
                 "--random-start", "--out", str(out), "--quiet", "--workers", "1"]) == 0
    assert "took random starts: lane_keeping/map2" in capsys.readouterr().out
    row = json.loads((out / "suite.json").read_text())["rows"][0]
    assert row["episodes"] == 2 and not row["deterministic"] and row["random_start"]
    assert row["returns"][0] != row["returns"][1]
    s = episode_seed(0, 1)    # episode 1 is the task loaded with random_start=True, driven by hand
    env = tasks.load("lane_keeping", "map2", task_kwargs={"random": s, "time_limit": 3.0, "random_start": True})
    assert tasks.run_episode(env, make_controller("lqr-ff", plant=env.physics.plant.cfg), s)["return"] == row["returns"][1]
    assert "2 (random start)" in (out / "report.md").read_text()
