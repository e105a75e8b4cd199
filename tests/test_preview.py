"""The optimal preview controller: closed-form gains, the LQR and LQR+FF limits, the Riccati value.

The linear-model runs simulate the paper's discrete model x[k+1] = Phi x + Gamma u + Gamma2 V kappa_k
with the car advancing V T_s per step, so the k-th previewed sample is exactly the curvature the
model applies k steps later (the dm_control ``lqr_test.py`` idea: a run's cost equals the value
of the Riccati solution).
"""
from __future__ import annotations

import numpy as np
import pytest

from neurodob import signals as S
from neurodob.controllers import make_controller
from neurodob.controllers.lqr import LQRWeights
from neurodob.controllers.preview import (PREVIEW_WEIGHTS, PreviewConfig, PreviewController, augmented_system,
                                          preview_gains)
from neurodob.errors import ConfigError
from neurodob.road.geometry import RoadSegment, RoadSpec, load_road
from neurodob.vehicle.bicycle import BicycleModel
from neurodob.vehicle.plant_config import load_plant

MODEL = BicycleModel.from_plant(load_plant("default"))
STEP_M = MODEL.vx_mps * MODEL.ts_s


def _road(segments, name="test"):
    return load_road(RoadSpec(tuple(RoadSegment(*s) for s in segments), name=name))


def _obs(x, s_m, curvature_1pm):
    o = np.zeros(S.N_OBS)
    o[S.ERROR_STATE] = x
    o[S.SPEED] = MODEL.vx_mps
    o[S.CURVATURE] = curvature_1pm
    o[S.S] = s_m
    return o


def _run_linear(ctrl, road, x0, steps):
    """Closed loop on the linear model; returns (X, U, cost sum x'Qx + R u^2 with ctrl's weights)."""
    Q, R = ctrl.weights.matrices()
    Phi, Gam, Gam2 = MODEL.Phi, MODEL.Gamma[:, 0], MODEL.Gamma2[:, 0]
    ctrl.reset(road, 0)
    x = np.array(x0, float)
    X, U = np.zeros((steps, 4)), np.zeros(steps)
    cost = 0.0
    for k in range(steps):
        s = k * STEP_M
        kap = float(road.curvature_at(s))
        u = ctrl.step(_obs(x, s, kap))
        X[k], U[k] = x, u
        cost += float(x @ Q @ x) + float(R[0, 0]) * u * u
        x = Phi @ x + Gam * u + Gam2 * MODEL.vx_mps * kap
    return X, U, cost


@pytest.mark.parametrize("weights", [LQRWeights(), PREVIEW_WEIGHTS], ids=["paper", "preview"])
def test_preview_with_horizon_zero_is_plain_lqr(weights):
    pv = make_controller("preview", plant="nominal", weights=weights, preview={"horizon_steps": 0})
    lqr = make_controller("lqr", plant="nominal", weights=weights)
    np.testing.assert_array_equal(pv.K, lqr.K)
    road = _road([(200, 0.01, 0.01)])
    pv.reset(road, 0)
    rng = np.random.default_rng(3)
    for _ in range(20):
        o = _obs(rng.normal(size=4) * [0.3, 0.5, 0.05, 0.1], rng.uniform(0, 150), 0.01)
        assert pv.step(o) == lqr.step(o)


def test_preview_with_one_held_sample_is_lqr_with_feedforward():
    pv = make_controller("preview", plant="nominal", weights=LQRWeights(), preview={"horizon_steps": 1, "tail": "hold"})
    ff = make_controller("lqr-ff", plant="nominal")
    road = _road([(50, 0.0, 0.0), (30, 0.0, 0.02), (100, 0.02, 0.02)])
    pv.reset(road, 0)
    rng = np.random.default_rng(4)
    for _ in range(20):
        s = rng.uniform(0, 170)
        o = _obs(rng.normal(size=4) * [0.3, 0.5, 0.05, 0.1], s, float(road.curvature_at(s)))
        assert pv.step(o) == pytest.approx(ff.step(o), rel=1e-9, abs=1e-12)


@pytest.mark.parametrize("n", [1, 7, 40])
def test_closed_form_gains_equal_the_augmented_riccati_solution(n):
    import scipy.linalg

    A, B, Q, R = augmented_system(MODEL, PREVIEW_WEIGHTS, n, tail="zero")
    P = scipy.linalg.solve_discrete_are(A, B, Q, R)
    Ka = np.linalg.solve(R + B.T @ P @ B, B.T @ P @ A).ravel()
    K, Kp = preview_gains(MODEL, PREVIEW_WEIGHTS, PreviewConfig(horizon_steps=n, tail="zero"))
    np.testing.assert_allclose(K.ravel(), Ka[:4], rtol=1e-8)
    np.testing.assert_allclose(Kp, Ka[4:], rtol=1e-7, atol=1e-10 * np.abs(Kp).max())


@pytest.mark.parametrize("n", [5, 30])
def test_run_cost_on_the_linear_model_equals_the_riccati_value(n):
    """Curvature only inside the first window, none after: the zero-tail model is exact, so the
    infinite-horizon cost of the run is z0' P_a z0, z0 = (x0, previewed curvature)."""
    import scipy.linalg

    cfg = PreviewConfig(horizon_steps=n, tail="zero")
    ctrl = PreviewController(MODEL, PREVIEW_WEIGHTS, cfg)
    bump_end = (n - 1) * STEP_M                           # the last previewed point at k = 0
    road = _road([(0.3 * bump_end, 0.0, 0.0), (0.4 * bump_end, 0.0, 0.02), (0.3 * bump_end, 0.02, 0.0),
                  (500.0, 0.0, 0.0)])
    x0 = np.array([0.2, -0.1, 0.03, 0.02])
    _, _, cost = _run_linear(ctrl, road, x0, steps=6000)
    A, B, Q, R = augmented_system(MODEL, PREVIEW_WEIGHTS, n, tail="zero")
    P = scipy.linalg.solve_discrete_are(A, B, Q, R)
    z0 = np.concatenate([x0, ctrl.previewed_curvature(0.0)])
    assert np.abs(z0[4:]).max() > 0.005                   # the window does hold the curve
    assert cost == pytest.approx(float(z0 @ P @ z0), rel=1e-6)
    # and it is optimal: a perturbed preview gain costs more (second order in the perturbation)
    ctrl.Kp = ctrl.Kp * 1.3
    _, _, worse = _run_linear(ctrl, road, x0, steps=6000)
    assert worse > cost * (1 + 1e-6)


@pytest.mark.parametrize("n", [1, 10, 60])
def test_held_tail_leaves_zero_steady_e_y_on_a_constant_curve(n):
    ctrl = PreviewController(MODEL, PREVIEW_WEIGHTS, PreviewConfig(horizon_steps=n, tail="hold"))
    road = _road([(20, 0.0, 0.0), (20, 0.0, 0.01), (2000, 0.01, 0.01)])
    X, U, _ = _run_linear(ctrl, road, np.zeros(4), steps=4000)
    assert abs(X[-1, 0]) < 1e-9
    assert U[-1] == pytest.approx(MODEL.steady_state_steer(0.01), rel=1e-6)


def test_zero_tail_leaves_a_steady_offset_that_shrinks_with_the_horizon():
    road = _road([(20, 0.0, 0.0), (20, 0.0, 0.01), (3000, 0.01, 0.01)])
    offsets = []
    for n in (10, 150, 300):
        ctrl = PreviewController(MODEL, LQRWeights(), PreviewConfig(horizon_steps=n, tail="zero"))
        X, _, _ = _run_linear(ctrl, road, np.zeros(4), steps=6000)
        offsets.append(abs(X[-1, 0]))
    assert offsets[0] > offsets[1] > offsets[2] and offsets[0] > 1e-3 and offsets[2] < 1e-4


def test_preview_config_and_road_are_checked():
    with pytest.raises(ConfigError, match="preview.horizon_steps"):
        make_controller("preview", preview={"horizon_steps": -1})
    with pytest.raises(ConfigError, match="preview.tail"):
        make_controller("preview", preview={"tail": "extend"})
    with pytest.raises(ConfigError, match="needs a road"):
        make_controller("preview").reset(None, 0)


def test_preview_beats_preview_dob_which_beats_lqr_ff_dob_on_both_paper_roads():
    """The tuned defaults (map1 only) on map1 and on the unseen map2, default plant, 40 s: the DOB's
    Q-filter adds lag to a loop that the preview already leads, so the preview alone is the best."""
    from neurodob.sim.rollout import rollout
    from neurodob.vehicle.plant import Plant
    from neurodob.vehicle.plant_config import load_plant

    cfg = load_plant("default")
    for name in ("map1", "map2"):
        plant = Plant(cfg, road=load_road(name))
        e = {c: float(np.sqrt(np.mean(rollout(make_controller(c, plant=cfg), plant=plant, duration_s=40.0,
                                              record_qpos=False).e_y_m ** 2)))
             for c in ("preview", "preview-dob", "lqr-ff-dob")}
        assert e["preview"] < e["preview-dob"] < e["lqr-ff-dob"], (name, e)


def test_preview_tuning_sweep_is_map1_only_and_contains_the_chosen_default():
    from pathlib import Path

    from neurodob.experiments.sweep import load_sweep_config

    cfg = load_sweep_config(Path(__file__).resolve().parents[1] / "examples" / "preview_tuning.yaml")
    assert cfg.roads == ("map1",)
    points = {(c.options["weights"]["e_y_max_m"], c.options["weights"]["e_psi_max_rad"],
               c.options["preview"]["horizon_steps"], c.options["preview"]["tail"]) for c in cfg.controllers}
    d = PreviewConfig()
    assert (PREVIEW_WEIGHTS.e_y_max_m, PREVIEW_WEIGHTS.e_psi_max_rad, d.horizon_steps, d.tail) in points
    assert (LQRWeights().e_y_max_m, LQRWeights().e_psi_max_rad, 0, "hold") in points   # the paper's LQR itself


def test_preview_dob_tuning_sweep_is_map1_only_and_contains_the_default():
    from pathlib import Path

    from neurodob.controllers.dob import DOBConfig
    from neurodob.controllers.preview import PREVIEW_DOB_CONFIG, PREVIEW_DOB_WEIGHTS
    from neurodob.experiments.sweep import load_sweep_config

    cfg = load_sweep_config(Path(__file__).resolve().parents[1] / "examples" / "preview_dob_tuning.yaml")
    assert cfg.roads == ("map1",) and {c.name for c in cfg.controllers} == {"preview-dob"}
    points = {(c.options["weights"]["e_y_max_m"], c.options["weights"]["e_psi_max_rad"],
               c.options["preview"]["horizon_steps"], c.options["dob"]["cutoff_hz"]) for c in cfg.controllers}
    assert (PREVIEW_DOB_WEIGHTS.e_y_max_m, PREVIEW_DOB_WEIGHTS.e_psi_max_rad, PREVIEW_DOB_CONFIG.horizon_steps,
            DOBConfig().cutoff_hz) in points
    ctrl = make_controller("preview-dob")
    assert ctrl.base.weights == PREVIEW_DOB_WEIGHTS and ctrl.base.config == PREVIEW_DOB_CONFIG
    assert ctrl.observer.known_curvature


def test_the_mpc_step_cost_script_solves_its_qp(monkeypatch, capsys):
    import runpy
    import sys
    from pathlib import Path

    pytest.importorskip("osqp")
    script = Path(__file__).resolve().parents[1] / "tools" / "mpc_step_cost.py"
    monkeypatch.setattr(sys, "argv", [str(script), "--horizons", "5", "--steps", "60"])
    runpy.run_path(str(script), run_name="__main__")
    out = capsys.readouterr().out
    assert "N =   5" in out and "(solved" in out
