"""Closed-loop data aggregation (neurodob learn): DAgger lowers the closed-loop distance to the driver,
DART labels noisy drives, the mixture schedule, and bad inputs."""
from __future__ import annotations

import json

import numpy as np
import pytest

pytest.importorskip("torch")

from neurodob.cli import main  # noqa: E402
from neurodob.controllers.driver import load_driver  # noqa: E402
from neurodob.learning.dataset import load_dataset  # noqa: E402
from neurodob.learning.train import TrainConfig, load_checkpoint  # noqa: E402
from neurodob.road.geometry import load_road  # noqa: E402
from neurodob.sim.aggregation import LearnConfig, learn  # noqa: E402
from neurodob.vehicle.plant_config import load_plant  # noqa: E402

SMALL_MLP = TrainConfig(hidden_sizes=(16, 16), max_epochs=30)   # the paper's inputs, a small network


def test_one_aggregation_round_lowers_the_closed_loop_distance_to_the_driver(tmp_path):
    """D0's own drive spans a few cm of e_y; the closed loop of the model trained on it leaves that range.
    One DAgger round, with D0 labelling the states the closed loop visited, brings it closer to D0."""
    ck = learn([load_road("map1")], load_driver("D0"), load_plant("default"), tmp_path, LearnConfig(rounds=2, duration_s=30.0),
               SMALL_MLP, seed=0, progress=False)
    r0, r1 = (r["mean_rmse_e_y_vs_driver_m"] for r in ck["learn"]["rounds"])
    assert r1 < 0.9 * r0
    assert ck["learn"]["selected_round"] == 1
    d0, d1 = load_dataset(tmp_path / "round0_map1.npz"), load_dataset(tmp_path / "round1_map1.npz")
    assert "delta_cmd" not in d0.columns and d1.metadata["round"] == 1 and d1.metadata["method"] == "dagger"
    # the model drove round 1 and the driver only labelled: the applied command is not the label
    assert np.max(np.abs(d1["delta_cmd"] - d1["delta_d"])) > 1e-4
    for i in (0, 1):
        assert (tmp_path / f"round{i}.pt").stat().st_size > 0


def test_dagger_with_beta_one_applies_the_drivers_command(tmp_path):
    learn([load_road("map1")], load_driver("D1"), load_plant("default"), tmp_path,
          LearnConfig(rounds=2, duration_s=5.0, beta=1.0), SMALL_MLP, seed=1, progress=False)
    d1 = load_dataset(tmp_path / "round1_map1.npz")
    np.testing.assert_array_equal(d1["delta_cmd"], d1["delta_d"])


def test_dart_injects_noise_of_the_models_error_size_and_labels_with_the_drivers_command(tmp_path):
    ck = learn([load_road("map1")], load_driver("D1"), load_plant("default"), tmp_path,
               LearnConfig(rounds=2, duration_s=20.0, method="dart", dart_bandwidth_hz=0.0), SMALL_MLP, seed=2,
               progress=False)
    d1 = load_dataset(tmp_path / "round1_map1.npz")
    sigma = d1.metadata["dart_sigma_rad"]
    assert sigma == ck["learn"]["rounds"][1]["dart_sigma_rad"] and sigma > 0
    noise = d1["delta_cmd"] - d1["delta_d"]
    assert np.std(noise) == pytest.approx(sigma, rel=0.05)   # white noise: the injected std is seen directly


def test_learn_command_writes_the_selected_round_and_a_summary(tmp_path, capsys):
    out = tmp_path / "m.pt"
    assert main(["learn", "--road", "map1", "--driver", "D2", "--rounds", "2", "--duration", "10", "--seed", "3",
                 "--out", str(out), "--quiet"]) == 0
    text = capsys.readouterr().out
    assert "round 1:" in text and "from the driver" in text
    ck = load_checkpoint(out)
    summary = json.loads((tmp_path / "m.pt.rounds" / "summary.json").read_text())
    assert summary["selected_round"] == ck["learn"]["selected_round"] and len(summary["rounds"]) == 2
    assert ck["local_stability"]["n_states"] > 0 and ck["features"][5] == "curvature"


@pytest.mark.parametrize("argv, needle", [
    (["--rounds", "0"], "--rounds = 0 is out of range"),
    (["--method", "reinforce"], "--method = 'reinforce' unknown method; allowed: dagger, dart"),
    (["--road", "no_such_road"], "unknown road 'no_such_road'"),
    (["--driver", "D99"], "unknown driver 'D99'"),
    (["--duration", "-1"], "--duration"),
], ids=["rounds-0", "unknown-method", "unknown-road", "unknown-driver", "negative-duration"])
def test_bad_learn_inputs_give_one_line_and_write_nothing(tmp_path, capsys, argv, needle):
    out = tmp_path / "sub" / "m.pt"
    opts = {"--road": "map1", "--driver": "D1", **dict(zip(argv[::2], argv[1::2]))}
    assert main(["learn", "--out", str(out), "--quiet", *[x for kv in opts.items() for x in kv]]) == 2
    err = capsys.readouterr().err.strip()
    assert needle in err and "\n" not in err
    assert not out.exists() and not (tmp_path / "sub" / "m.pt.rounds").exists()


def test_mirror_symmetry_is_tried_only_for_drivers_whose_mirrored_drive_mirrors_theirs(tmp_path):
    """A symmetric driver drives the mirrored road as the mirror image of its drive (to rounding); one with
    a lane bias and curve cutting that differ between the sides (D7) does not, and learn then trains no
    mirrored candidate."""
    from neurodob.sim.aggregation import symmetry_test

    cfg, road = load_plant("default"), load_road("map1")
    sym = symmetry_test(load_driver("D1"), cfg, [road], duration_s=30.0)
    asym = symmetry_test(load_driver("D7"), cfg, [road], duration_s=30.0)
    assert sym["symmetric"] and sym["asymmetry"] < 1e-9
    assert not asym["symmetric"] and asym["asymmetry"] > 0.5
    for name, mirrored in (("D1", True), ("D7", False)):
        ck = learn([road], load_driver(name), cfg, tmp_path / name, LearnConfig(rounds=1, duration_s=30.0,
                   recipes=("linear",), validation_roads=1), seed=0, progress=False)
        assert ("linear+mirror" in ck["learn"]["recipes"]) == mirrored
        assert ck["learn"]["symmetry_test"]["symmetric"] == mirrored


def test_a_training_config_of_ones_own_is_trained_as_given(tmp_path):
    """With train_config, learn trains that network alone: no recipe candidates, no mirrored twin, no mirror test."""
    ck = learn([load_road("map1")], load_driver("D1"), load_plant("default"), tmp_path,
               LearnConfig(rounds=1, duration_s=30.0, validation_roads=1), SMALL_MLP, seed=0, progress=False)
    assert list(ck["learn"]["recipes"]) == ["config"] and ck["learn"]["symmetry_test"] is None
    assert ck["learn"]["train_config"]["hidden_sizes"] == [16, 16] and ck["learn"]["recipe"] == "config"


def test_plain_lqr_competes_and_is_returned_when_nothing_learned_is_closer(tmp_path):
    """A driver whose noise-free twin *is* the LQR: a model fitted to its noisy drive can only move away
    from it, so plain LQR (distance 0 on validation) wins, and the checkpoint says so: epsilon1 = 0, the
    controller is exactly LQR. With ``lqr_competes=False`` the learned model is returned."""
    from pathlib import Path

    from neurodob.controllers import make_controller
    from neurodob.controllers.neurodob import NeuroDOBController
    from neurodob.learning.train import save_checkpoint
    from neurodob.sim.rollout import rollout
    from neurodob.vehicle.plant import Plant

    cfg = load_plant("default")
    entry = str(Path(__file__).with_name("plugin_noisy_lqr.py")) + ":NoisyLQR"
    ck = learn([load_road("map1")], load_driver(entry), cfg, tmp_path / "a",
               LearnConfig(rounds=1, duration_s=30.0, recipes=("linear",)), seed=0, progress=False)
    pl = ck["learn"]["plain_lqr"]
    assert pl["returned"] and pl["validation_rmse_e_y_vs_driver_m"] < 1e-9
    assert pl["validation_rmse_e_y_vs_driver_m"] < ck["learn"]["rounds"][0]["mean_rmse_e_y_vs_driver_m"]
    assert ck["epsilon1_rad"] == 0.0 and ck["learn"]["model_path"].startswith("none (plain LQR")
    path = save_checkpoint(ck, tmp_path / "m.pt")
    plant = Plant(cfg, load_road("map2"))
    a = rollout(NeuroDOBController.from_checkpoint(path, cfg), plant=plant, duration_s=10.0, seed=1, record_qpos=False)
    b = rollout(make_controller("lqr", plant=cfg), plant=plant, duration_s=10.0, seed=1, record_qpos=False)
    np.testing.assert_allclose(a.steer_cmd_rad, b.steer_cmd_rad, rtol=0, atol=1e-12)
    off = learn([load_road("map1")], load_driver(entry), cfg, tmp_path / "b",
                LearnConfig(rounds=1, duration_s=30.0, recipes=("linear",), lqr_competes=False), seed=0, progress=False)
    assert off["learn"]["plain_lqr"] is None and off["epsilon1_rad"] > 0
