"""The main job end to end, in quick mode."""
import json
import math

import pytest

from neurodob.cli import main
from neurodob.experiments.reproduce import CONTROLLERS

pytestmark = pytest.mark.slow  # the whole pipeline: registered in pyproject.toml, run by `make test`


@pytest.fixture(scope="module")
def quick_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("reproduce")
    rc = main(["reproduce", "--quick", "--out", str(out)])
    return rc, out


def test_quick_reproduce_writes_report_and_metrics(quick_run):
    rc, out = quick_run
    assert rc == 0
    m = json.loads((out / "metrics.json").read_text())
    report = (out / "report.md").read_text()
    assert set(m["cases"]) == {"case1", "case2", "case3"}
    assert m["cases"]["case1"]["train_road"] == "map1" and m["cases"]["case3"]["test_road"] == "map2"
    for case, cm in m["cases"].items():
        assert set(cm["controllers"]) == set(CONTROLLERS)
        for name, r in cm["controllers"].items():
            for key in ("rmse_e_y_m", "rmse_e_psi_rad"):
                assert len(r[key]) == len(m["seeds"])
                assert all(math.isfinite(v) and v >= 0 for v in r[key]), (case, name, key)
    st = m["steering_experiment"]
    assert math.isfinite(st["rmse_steer_lqr_rad"]) and math.isfinite(st["rmse_steer_neurodob_rad"])
    p = m["personalisation"]
    assert len(p["rmse_steer_rad"]) == len(p["drivers"]) >= 2
    assert all(math.isfinite(v) for row in p["rmse_steer_rad"] for v in row)
    assert m["wall_time_s"] > 0
    for table in ("Tables I–IV", "Table V", "Personalisation", "Discussion"):
        assert table in report
    for fig in m["figures"]:
        assert (out / fig).stat().st_size > 1000


def test_quick_reproduce_runs_the_cases_and_sections_under_production_side_by_side(quick_run):
    """Issue 22 item 5: the paper's cases, the trade-off and many roads again through the production sensors, the
    paper's recipe trained on the data logged through them; the report's table and sentences follow both."""
    import copy

    from neurodob.experiments.reproduce.report import sensing_discussion

    _, out = quick_run
    m = json.loads((out / "metrics.json").read_text())
    sc = m["sensing_comparison"]
    assert sc["name"] == "production" and set(sc["cases"]) == set(m["cases"])
    for case, cm in sc["cases"].items():
        assert set(cm["controllers"]) == set(CONTROLLERS)
        ideal, sensed = m["cases"][case]["controllers"], cm["controllers"]
        # the driver perceives the road itself: its drive is the same; every controller reads the sensors
        assert sensed["driver"]["rmse_e_y_m"] == ideal["driver"]["rmse_e_y_m"]
        assert all(sensed[k]["rmse_e_y_m"] != ideal[k]["rmse_e_y_m"] for k in ("lqr", "lqr-ff", "neurodob"))
    assert sc["cases"]["case1"]["training"][0]["path"].endswith("_production.pt")
    assert sc["many_roads"]["families"]["all"]["n_roads"] == m["many_roads"]["families"]["all"]["n_roads"]
    curves = [[(r["label"], r["e_y_max_m"]) for r in t["rows"] if r["curve"]] for t in (sc["tradeoff"], m["tradeoff"])]
    assert curves[0] == curves[1] and curves[0]   # the same LQR-weight curves (ours runs under ideal only)
    report = (out / "report.md").read_text()
    assert "## Sensing: ideal and production, side by side" in report
    before = sensing_discussion(m)
    worse = copy.deepcopy(m)
    worse["sensing_comparison"]["cases"]["case1"]["controllers"]["neurodob"]["rmse_e_y_m"] = [9.0]
    after = sensing_discussion(worse)
    assert before[0] != after[0] and "under production" in after[0]


def test_quick_neurodob_beats_plain_lqr_on_its_training_road(quick_run):
    _, out = quick_run
    ct = json.loads((out / "metrics.json").read_text())["cases"]["case1"]["controllers"]
    assert sum(ct["neurodob"]["rmse_e_y_m"]) < sum(ct["lqr"]["rmse_e_y_m"])
    assert sum(ct["lqr-ff"]["rmse_e_y_m"]) < sum(ct["lqr"]["rmse_e_y_m"])


def test_quick_reproduce_numbers_agree_with_their_own_series(quick_run):
    """The reported numbers are the ones the saved series give, not just present and finite."""
    import numpy as np

    _, out = quick_run
    m = json.loads((out / "metrics.json").read_text())
    st = m["steering_experiment"]
    s = {k: np.asarray(v) for k, v in st["series"].items()}
    assert len(s["driver"]) == st["n_rows"] > 100
    rmse = lambda a, b: float(np.sqrt(np.mean((a - b) ** 2)))  # noqa: E731
    assert st["rmse_steer_neurodob_rad"] == pytest.approx(rmse(s["neurodob"], s["driver"]), rel=1e-9)
    assert st["rmse_steer_lqr_rad"] == pytest.approx(rmse(s["lqr"], s["driver"]), rel=1e-9)
    assert st["change_percent"] == pytest.approx(100 * (st["rmse_steer_neurodob_rad"] / st["rmse_steer_lqr_rad"] - 1))
    p = m["personalisation"]
    M = np.asarray(p["rmse_steer_rad"])
    assert p["diagonal_smallest_in_column"] == [bool(np.argmin(M[:, j]) == j) for j in range(M.shape[1])]
    assert np.all(M > 0) and len(p["rmse_steer_lqr_rad"]) == M.shape[1]


def test_bad_seed_count_is_refused(tmp_path, capsys):
    assert main(["reproduce", "--seeds", "0", "--out", str(tmp_path / "r")]) != 0
    assert "--seeds" in capsys.readouterr().err
    assert not (tmp_path / "r").exists()


def test_quick_closed_loop_section_reports_both_recipes_and_the_targets(quick_run):
    """The closed-loop section (reproduce/closed_loop/): both recipes on the held-out road, the closed-loop
    personalisation matrix, the training-state spans, the local check, every target with its verdict."""
    _, out = quick_run
    m = json.loads((out / "metrics.json").read_text())
    cl = m["closed_loop"]
    D, P = cl["drivers"], cl["paper_drivers"]
    assert D == [*P, *m["config"]["family_drivers"]] and len(D) > len(P)   # ours imitates the other families too
    for key, rows in (("ours", D), ("paper", P)):
        M = cl["personalisation"][key]
        assert len(M) == len(rows) and all(len(r) == len(rows) and all(math.isfinite(v) and v >= 0 for v in r) for r in M)
    # every driver's distance on the seeded test roads, and the targets of the issue (D1-D9 style) for each
    assert len(cl["test_roads"]) == m["config"]["closed_loop_test_roads"] >= 1
    for d in D:
        assert math.isfinite(cl["per_driver"][d]["test_roads"]["mean"]) and math.isfinite(cl["per_driver"][d]["lqr_test_roads"]["mean"])
        # the perturbation floor: a real drive against the driver's own, so positive (0.1 mrad moves every car)
        assert 0 < cl["per_driver"][d]["perturbation_floor"]["mean"] < 0.5
    # our D0 model drives map2 closer to D0's own drive than plain LQR does
    assert cl["per_driver"]["D0"]["ours"]["mean"] < cl["per_driver"]["D0"]["lqr"]["mean"]
    for case in ("case1", "case2", "case3"):
        st = cl["cases"][case]["paper_training_states"]["e_y_m"]
        assert st[0] < st[1] and math.isfinite(cl["cases"][case]["ours_rmse_e_y_m"]["mean"])
    assert cl["stability"]["paper"]["D0"]["training"]["n_states"] > 0
    report = (out / "report.md").read_text()
    assert "## Closed loop: the paper's recipe and ours" in report and "### Targets" in report
    assert report.count("**met**") + report.count("**not met**") >= 8
    assert "noise floor" in report and "no returned model is worse on validation than its round 0" in report
    assert (out / "fig_closed_loop_e_y.png").stat().st_size > 1000


def test_closed_loop_discussion_follows_the_numbers(quick_run):
    """No sentence is printed whatever the numbers say: change a number and the sentence changes."""
    import copy

    from neurodob.experiments.reproduce.closed_loop import discussion, targets

    _, out = quick_run
    m = json.loads((out / "metrics.json").read_text())
    before = discussion(m)
    worse = copy.deepcopy(m)
    for d in worse["closed_loop"]["drivers"]:
        worse["closed_loop"]["per_driver"][d]["ours"]["mean"] = 10.0   # ours far from every driver
    after = discussion(worse)
    assert before[0] != after[0] and "for 0 of" in after[0]
    # the perturbation-floor sentence appears exactly when a driver's perturbation floor exceeds its target
    fam = [d for d in m["closed_loop"]["drivers"] if d != m["config"]["driver"]]
    for value, expect in ((0.0, False), (10.0, True)):
        mm = copy.deepcopy(m)
        for d in fam:
            mm["closed_loop"]["per_driver"][d]["perturbation_floor"]["mean"] = value
        said = [x for x in discussion(mm) if "perturbation floor exceeds the target" in x]
        assert bool(said) == expect and (not said or all(d in said[0] for d in fam))
    met = {t["target"]: t["met"] for t in targets(worse)}
    assert not any(v for k, v in met.items() if "rmse_e_y_vs_driver_m" in k)


def test_the_reproductions_jobs_run_through_the_sensor_profile_they_name():
    """--sensors reaches every closed-loop run: a job naming a profile is the rollout through it (and not the
    true-state run); naming none is the true-state run."""
    import numpy as np

    from neurodob.controllers import make_controller
    from neurodob.experiments.reproduce.closed_loop import DriveJob, drive_job
    from neurodob.experiments.reproduce.jobs import EvalJob, eval_job
    from neurodob.experiments.plants import plant_for
    from neurodob.road.geometry import load_road
    from neurodob.sensing import load_sensors
    from neurodob.sim.rollout import rollout
    from neurodob.vehicle.plant_config import load_plant

    cfg = load_plant("default")
    ref = rollout(make_controller("lqr-ff", plant=cfg), plant=plant_for(cfg, load_road("map1")), duration_s=5.0, seed=2,
                  record_qpos=False, sensors=load_sensors("production"))
    got = drive_job(DriveJob("map1", "default", 2, 5.0, "lqr-ff", sensors="production"))["trajectory"]
    np.testing.assert_array_equal(got.steer_cmd_rad, ref.steer_cmd_rad)
    true_state = drive_job(DriveJob("map1", "default", 2, 5.0, "lqr-ff"))["trajectory"]
    assert np.max(np.abs(true_state.steer_cmd_rad - ref.steer_cmd_rad)) > 1e-4
    ev = eval_job(EvalJob("case1", "map1", "lqr-ff", "default", "D0", 2, 5.0, sensors="production"))
    assert ev.metrics["rmse_e_y_m"] == pytest.approx(float(np.sqrt(np.mean(ref.e_y_m ** 2))), rel=1e-12)


@pytest.mark.parametrize("argv, needle", [
    (["--sensors", "fog"], "fog"),
    (["--compare-sensors", "smog"], "smog"),
    (["--driver", "no_such_driver.py:Driver"], "no_such_driver.py"),
])
def test_bad_reproduce_sensors_or_driver_is_refused_before_any_work(tmp_path, capsys, argv, needle):
    assert main(["reproduce", "--quick", *argv, "--out", str(tmp_path / "r")]) != 0
    err = capsys.readouterr().err.strip()
    assert needle in err and len(err.splitlines()) == 1, err
    assert not (tmp_path / "r").exists()
