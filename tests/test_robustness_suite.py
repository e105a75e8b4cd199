"""The robustness suite and the task-suite evaluation: complete tables, resume after a kill, and the
suite's episodes equal to the same episodes driven by hand through ``tasks.load``."""
from __future__ import annotations

import json

import numpy as np
import pytest

from neurodob.experiments.sweep import RESULTS_FILE, read_results
from neurodob.experiments.sweep.config import ControllerEntry


class Stop(Exception):
    pass


# -- robustness ------------------------------------------------------------------------------------
def _rob_cfg(**kw):
    from neurodob.experiments.robustness import RobustnessConfig

    return RobustnessConfig(controllers=(ControllerEntry("lqr"), ControllerEntry("dob")), duration_s=4.0, **kw)


def test_robustness_quick_writes_a_complete_table_and_resumes_after_a_kill(tmp_path):
    from neurodob.experiments.robustness import CONDITIONS, format_tables, run_robustness

    cfg = _rob_cfg()
    n_total = len(CONDITIONS) * 2
    seen = []

    def kill_after_7(rec):
        seen.append(rec["run_id"])
        if len(seen) == 7:
            raise Stop

    with pytest.raises(Stop):
        run_robustness(cfg, tmp_path / "killed", workers=1, progress=False, on_result=kill_after_7)
    assert len(read_results(tmp_path / "killed" / RESULTS_FILE)) == 7        # nothing lost
    resumed = run_robustness(cfg, tmp_path / "killed", workers=2, progress=False)
    assert resumed["stats"]["skipped"] == 7 and resumed["stats"]["ran"] == n_total - 7
    assert resumed["complete"]
    fresh = run_robustness(cfg, tmp_path / "fresh", workers=2, progress=False)
    assert resumed["cells"] == fresh["cells"]                                # the same numbers either way
    table = format_tables(resumed)
    for cond in CONDITIONS:
        assert f"| {cond.label} |" in table
    assert "—" not in table                                                  # every cell filled
    for name in ("robustness.md", "robustness.json", "robustness_rmse_e_y.png"):
        assert (tmp_path / "fresh" / name).stat().st_size > 0
    cells = resumed["cells"]
    # the plant changes, the controllers' model does not: the factors move the numbers
    assert cells["lqr"]["speed 100 km/h"]["rmse_e_y_m"] != cells["lqr"]["nominal"]["rmse_e_y_m"]
    assert cells["dob"]["delay 80 ms"]["rmse_e_y_m"] > cells["dob"]["delay 0 ms"]["rmse_e_y_m"]


def test_robustness_conditions_change_the_plant_only():
    from neurodob.experiments.robustness import robustness_specs

    pairs = robustness_specs(_rob_cfg())
    by = {(c.label, s.controller): s for c, s in pairs}
    stiff = json.loads(by[("rear stiffness -20 %", "lqr")].plant_overrides_json)
    assert stiff == {"tyre.cornering_stiffness_rear_npr": pytest.approx(0.8 * 165300.0)}
    fixed, sched = by[("speed 80 km/h", "lqr")], by[("speed (scheduled) 80 km/h", "lqr")]
    assert fixed.design_speed_kmh == 50.0 and sched.design_speed_kmh is None and fixed.speed_kmh == 80.0
    assert len({s.run_id for _, s in pairs}) == len(pairs)


def test_robustness_command_refuses_bad_arguments_in_one_line(capsys):
    from neurodob.cli import main

    assert main(["robustness", "--controllers", "lqr,nope", "--out", "/tmp/x"]) == 2
    assert "unknown controller 'nope'" in capsys.readouterr().err
    assert main(["robustness", "--controllers", "lqr", "--model", "m.pt"]) == 2
    assert "--model applies only" in capsys.readouterr().err


# -- task suite ------------------------------------------------------------------------------------
def test_suite_equals_episodes_driven_by_hand_through_tasks_load(tmp_path):
    from neurodob import tasks
    from neurodob.controllers import make_controller
    from neurodob.experiments.suite import episode_seed, run_suite, select_tasks

    pairs = select_tasks(["map2", "map2_normalised"])
    assert pairs == [("lane_keeping", "map2"), ("lane_keeping", "map2_normalised")]
    summ = run_suite([ControllerEntry("preview")], pairs, tmp_path, episodes=2, seed=3, time_limit_s=4.0,
                     workers=1, progress=False, once_if_deterministic=False)
    assert summ["complete"]
    got = {(r["spec"]["task"], r["spec"]["episode"]): r["metrics"] for r in read_results(tmp_path / RESULTS_FILE)}
    for domain, task in pairs:
        for e in range(2):
            s = episode_seed(3, e)
            env = tasks.load(domain, task, task_kwargs={"random": s, "time_limit": 4.0})
            ts = env.reset()
            ctrl = make_controller("preview", plant=env.physics.plant.cfg)
            ctrl.reset(env.physics.road(), s)
            lim = env.physics.plant.max_steer_rad if env.action_spec().name == "steer_normalised" else 1.0
            ret, n = 0.0, 0
            while not ts.last():
                ts = env.step([ctrl.step(env.physics.signals()) / lim])
                ret += ts.reward
                n += 1
            assert got[(task, e)]["return"] == ret and got[(task, e)]["steps"] == n == 400
    # the random start of the normalised twin differs per episode, the fixed task's does not
    assert got[("map2_normalised", 0)]["return"] != got[("map2_normalised", 1)]["return"]
    assert got[("map2", 0)]["return"] == got[("map2", 1)]["return"]
    rows = {(r["task"], r["controller"]): r for r in summ["rows"]}
    r = rows[("lane_keeping/map2_normalised", "preview")]
    assert r["return"]["mean"] == pytest.approx(np.mean([got[("map2_normalised", e)]["return"] for e in (0, 1)]))
    assert (tmp_path / "suite.md").read_text().count("lane_keeping/map2") == 8    # 2 tasks x 4 metric tables


def test_suite_resumes_and_selects_by_tag(tmp_path):
    from neurodob import tasks
    from neurodob.experiments.suite import run_suite, select_tasks

    assert select_tasks(["speed"]) == list(tasks.SPEED)
    with pytest.raises(Exception, match="neither a tag"):
        select_tasks(["no_such_task"])
    pairs = select_tasks(["lane_keeping/map2"])
    n = []

    def kill(rec):
        n.append(rec)
        if len(n) == 1:
            raise Stop

    with pytest.raises(Stop):
        run_suite([ControllerEntry("lqr")], pairs, tmp_path, episodes=2, time_limit_s=1.0, workers=1,
                  progress=False, on_result=kill, once_if_deterministic=False)
    summ = run_suite([ControllerEntry("lqr")], pairs, tmp_path, episodes=2, time_limit_s=1.0, workers=1,
                     progress=False, once_if_deterministic=False)
    assert summ["stats"]["skipped"] == 1 and summ["stats"]["ran"] == 1 and summ["complete"]


def test_robustness_takes_controller_variants_from_a_file_and_a_factor_subset(tmp_path):
    from pathlib import Path

    from neurodob.errors import ConfigError
    from neurodob.experiments.robustness import select_conditions
    from neurodob.experiments.sweep.config import controllers_from_file

    f = Path(__file__).resolve().parents[1] / "examples" / "robustness_dob_bandwidth.yaml"
    ctrls = controllers_from_file(str(f))
    assert [c.name for c in ctrls].count("dob") == 3 and len({c.label for c in ctrls}) == len(ctrls)
    conds = select_conditions("delay,mass")
    assert [c.label for c in conds] == ["nominal", "mass +20 %", "delay 0 ms", "delay 40 ms", "delay 80 ms"]
    with pytest.raises(ConfigError, match="unknown factor 'wind'"):
        select_conditions("wind")
    bad = tmp_path / "bad.yaml"
    bad.write_text("controllers: [{name: dob, options: {dob: {cutoff_hz: 99}}}]\n")
    with pytest.raises(ConfigError, match="cutoff_hz"):
        from neurodob.experiments.robustness import RobustnessConfig, run_robustness

        run_robustness(RobustnessConfig(controllers=controllers_from_file(str(bad)), duration_s=1.0,
                                        conditions=select_conditions("mass")), tmp_path / "o", progress=False)


def test_bank_and_crown_conditions_change_the_road_only():
    from neurodob.experiments.robustness import robustness_specs
    from neurodob.road.geometry import load_road

    pairs = robustness_specs(_rob_cfg())
    by = {(c.label, s.controller): s for c, s in pairs}
    for label, road in (("bank design rule", "banked"), ("crown 2 %", "map2_crown")):
        spec = by[(label, "lqr")]
        assert spec.road == road and json.loads(spec.plant_overrides_json) == {}
        # the same plan as the suite's road: only the cross slope differs
        assert load_road(road).spec.length_m == pytest.approx(load_road("map2").spec.length_m)
    assert by[("nominal", "lqr")].road == "map2"


def test_the_suite_example_script_runs(monkeypatch, capsys):
    import runpy
    import sys
    from pathlib import Path

    script = Path(__file__).resolve().parents[1] / "tasks" / "evaluate_on_suite.py"
    monkeypatch.setattr(sys, "argv", [str(script), "--tasks", "map2", "--time-limit", "1.0"])
    runpy.run_path(str(script), run_name="__main__")
    out = capsys.readouterr().out
    assert "lane_keeping/map2" in out and "time_limit" in out


def test_paper_recipe_model_is_trained_once_and_reused(tmp_path):
    from neurodob.experiments.robustness import paper_recipe_model

    p = paper_recipe_model(tmp_path, duration_s=3.0, max_epochs=2)
    mtime = __import__("os").stat(p).st_mtime_ns
    assert paper_recipe_model(tmp_path, duration_s=3.0, max_epochs=2) == p
    assert __import__("os").stat(p).st_mtime_ns == mtime
    from neurodob.controllers import make_controller

    make_controller("neurodob", model=p)          # a valid checkpoint


def test_robustness_command_quick_mode_writes_the_complete_table(tmp_path, capsys):
    from neurodob.cli import main
    from neurodob.experiments.robustness import CONDITIONS

    assert main(["robustness", "--quick", "--controllers", "lqr,preview", "--out", str(tmp_path), "--quiet"]) == 0
    md = (tmp_path / "robustness.md").read_text()
    for cond in CONDITIONS:
        assert md.count(f"| {cond.label} |") == 4                 # one row in each of the four tables
    assert "—" not in md and "20 s per run" in md
    summ = json.loads((tmp_path / "robustness.json").read_text())
    assert summ["complete"] and summ["duration_s"] == 20.0
    assert "runs:" in capsys.readouterr().out
