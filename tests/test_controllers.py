"""Controllers: the paper's LQR, LQR+FF, conventional DOB, preview drivers, registry, evaluate.

The linear-model tests simulate the paper's discrete model x[k+1] = Phi x + Gamma (u + d) + Gamma2
V_x kappa themselves; the closed-loop tests at the end drive the MuJoCo plant through the rollout.
"""
from __future__ import annotations

import math

import dataclasses

import numpy as np
import pytest

from neurodob import signals as S
from neurodob.vehicle.bicycle import BicycleModel
from neurodob.controllers import (DOBConfig, DOBController, DriverConfig, LQRController,
                                  LQRFeedforwardController, PreviewDriver, controller_names, driver_names,
                                  load_driver, make_controller)
from neurodob.errors import ConfigError
from neurodob.controllers.lqr import LQRWeights
from neurodob.vehicle.plant_config import load_plant

MODEL = BicycleModel.from_plant(load_plant("default"))
CURVATURE_1PM = 0.01  # [1/m], a 100 m radius


# -- helpers ---------------------------------------------------------------------------------------
class StubRoad:
    """Constant-curvature road with the Road API (position, heading_at, curvature_at, length_m)."""

    def __init__(self, curvature_1pm=0.0, length_m=2000.0, lane_width_m=3.5):
        self._curvature_1pm = curvature_1pm
        self.length_m = length_m
        self.lane_width_m = lane_width_m
        self.name = "stub"

    def heading_at(self, s):
        return self._curvature_1pm * min(max(s, 0.0), self.length_m)

    def curvature_at(self, s):
        return self._curvature_1pm

    def position(self, s):
        s = min(max(s, 0.0), self.length_m)
        if self._curvature_1pm == 0.0:
            return s, 0.0, 0.0
        r = 1.0 / self._curvature_1pm
        return r * math.sin(s / r), r * (1.0 - math.cos(s / r)), 0.0


def linear_obs(x, u_applied, curvature_1pm, model=MODEL, s=0.0, t=0.0):
    """Observation vector for error state ``x`` on a straight road along +x (world = Frenet)."""
    o = np.zeros(S.N_OBS)
    o[S.ERROR_STATE] = x
    o[S.SPEED] = model.vx_mps
    o[S.CURVATURE] = curvature_1pm
    o[S.STEER_APPLIED] = u_applied
    o[S.YAW_RATE] = x[3] + model.vx_mps * curvature_1pm
    o[S.S] = s
    o[S.X] = s
    o[S.Y] = x[0]
    o[S.PSI] = x[2]
    o[S.V_Y] = x[1] - model.vx_mps * x[2]
    o[S.TIME] = t
    return o


def simulate_linear(ctrl, curvature_1pm=CURVATURE_1PM, d_rad=0.0, seconds=30.0, model=MODEL, x0=None,
                    delay_steps=0, lag_s=0.0, road=None):
    """Paper's discrete model, optional actuator delay (steps) and first-order lag; returns (X, U)."""
    Phi, Gam, Gam2 = model.Phi, model.Gamma[:, 0], model.Gamma2[:, 0]
    ctrl.reset(road if road is not None else StubRoad(curvature_1pm), 0)
    x = np.zeros(4) if x0 is None else np.array(x0, float)
    n = int(round(seconds / model.ts_s))
    buf = [0.0] * delay_steps
    a = 1.0 if lag_s == 0 else 1.0 - math.exp(-model.ts_s / lag_s)
    applied = 0.0
    X, U = np.zeros((n, 4)), np.zeros(n)
    s = 0.0
    for k in range(n):
        u = ctrl.step(linear_obs(x, applied, curvature_1pm, model, s, k * model.ts_s))
        X[k], U[k] = x, u
        if delay_steps:
            buf.append(u)
            u = buf.pop(0)
        applied += a * (u - applied)
        x = Phi @ x + Gam * (applied + d_rad) + Gam2 * model.vx_mps * curvature_1pm
        s += model.vx_mps * model.ts_s
    return X, U


# -- LQR ---------------------------------------------------------------------------------------------
def test_lqr_gain_equals_python_control_dlqr_for_bryson_weights():
    import control as ct   # a dependency: the reference design_lqr no longer imports (1.1 s of start-up)

    Q, R = LQRWeights().matrices()
    np.testing.assert_allclose(Q, np.diag([4.0, 0.0, 100.0, 0.0]))
    K_ref, _, _ = ct.dlqr(MODEL.Phi, MODEL.Gamma, Q, R)
    ctrl = LQRController(MODEL)
    np.testing.assert_array_equal(ctrl.K, np.asarray(K_ref).reshape(1, 4))   # to the bit
    x = np.array([0.3, -0.1, 0.02, 0.05])
    assert ctrl.step(linear_obs(x, 0.0, 0.0)) == pytest.approx(-(ctrl.K @ x).item(), rel=1e-12)


@pytest.mark.parametrize("plant", ["nominal", "default", "realistic", "commonroad_v2"])
def test_dlqr_gain_is_python_controls_dlqr_to_the_bit(plant):
    """neurodob's own DARE-based gain reproduces python-control's dlqr (its scipy path) exactly, for every plant
    profile, at several speeds and weights (so no number moved when the import of python-control left start-up)."""
    import dataclasses

    import control as ct

    from neurodob.controllers.lqr import dlqr_gain
    from neurodob.vehicle.bicycle import BicycleModel
    from neurodob.vehicle.plant_config import load_plant

    base = BicycleModel.from_plant(load_plant(plant))
    for vx in (5.0, 13.9, 30.0):
        model = dataclasses.replace(base, vx_mps=vx) if dataclasses.is_dataclass(base) else base
        for w in (LQRWeights(), LQRWeights(e_y_max_m=0.1), LQRWeights(e_y_max_m=2.0, e_psi_max_rad=0.1)):
            Q, R = w.matrices()
            K_ref, _, _ = ct.dlqr(model.Phi, model.Gamma, Q, R)
            np.testing.assert_array_equal(dlqr_gain(model.Phi, model.Gamma, Q, R), np.asarray(K_ref))


def test_lqr_closed_loop_eigenvalues_inside_unit_circle():
    ctrl = LQRController(MODEL)
    eig = np.linalg.eigvals(MODEL.Phi - MODEL.Gamma @ ctrl.K)
    assert np.max(np.abs(eig)) < 0.99


def test_plain_lqr_settles_to_minus_delta_ff_over_k1_on_a_constant_curve():
    lqr, ff = LQRController(MODEL), LQRFeedforwardController(MODEL)
    X, _ = simulate_linear(lqr, CURVATURE_1PM, seconds=40.0)
    predicted = -ff.feedforward(CURVATURE_1PM, MODEL.vx_mps) / lqr.K[0, 0]
    assert predicted < -0.05                                  # a visible offset (outside of the curve)
    assert X[-1, 0] == pytest.approx(predicted, rel=1e-6)
    assert abs(X[-1, 1]) < 1e-9 and abs(X[-1, 3]) < 1e-9


def test_lqr_ff_drives_steady_e_y_to_zero_and_leaves_the_sideslip_heading_error():
    X, U = simulate_linear(LQRFeedforwardController(MODEL), CURVATURE_1PM, seconds=40.0)
    m, v = MODEL, MODEL.vx_mps
    assert abs(X[-1, 0]) < 1e-9
    e_psi_ss = -m.lr_m * CURVATURE_1PM + m.lf_m * m.mass_kg * v * v * CURVATURE_1PM / (2 * m.car_npr * m.wheelbase_m)
    assert X[-1, 2] == pytest.approx(e_psi_ss, rel=1e-6)
    assert U[-1] == pytest.approx(MODEL.steady_state_steer(CURVATURE_1PM), rel=1e-6)


def test_feedforward_matches_the_linear_model_steady_state_exactly():
    ff = LQRFeedforwardController(MODEL)
    A, B, B2 = MODEL.matrices
    x = np.linalg.solve(A - B @ ff.K, -(B[:, 0] * ff.feedforward(CURVATURE_1PM, MODEL.vx_mps) + B2[:, 0] * MODEL.vx_mps * CURVATURE_1PM))
    assert abs(x[0]) < 1e-12


# -- DOB ---------------------------------------------------------------------------------------------
@pytest.mark.parametrize("name", ["dob-known-curvature", "lqr-ff-dob"])
def test_dob_removes_a_constant_input_disturbance_in_steady_state(name):
    d = 0.01  # [rad] e.g. a misaligned steering rack the sensor does not see
    ctrl = make_controller(name, plant="nominal")
    base = make_controller("lqr" if name == "dob-known-curvature" else "lqr-ff", plant="nominal")
    X0, _ = simulate_linear(base, CURVATURE_1PM, seconds=20.0)
    Xb, _ = simulate_linear(base, CURVATURE_1PM, d_rad=d, seconds=20.0)
    Xd, Ud = simulate_linear(ctrl, CURVATURE_1PM, d_rad=d, seconds=20.0)
    assert abs(Xb[-1, 0] - X0[-1, 0]) > 0.03                  # the disturbance moves plain (FF-)LQR
    assert abs(Xd[-1, 0] - X0[-1, 0]) < 1e-6                  # the DOB takes it out completely
    assert ctrl.observer.d_hat == pytest.approx(d, rel=1e-6)


@pytest.mark.parametrize("d_rad", [0.0, -0.01], ids=["curve", "curve+steer-bias"])
def test_paper_form_dob_drives_the_steady_e_y_to_zero_on_a_constant_curve(d_rad):
    """The paper's residual leaves the curve in the disturbance: LQR+DOB removes plain LQR's offset."""
    X, U = simulate_linear(make_controller("dob", plant="nominal"), CURVATURE_1PM, d_rad=d_rad, seconds=30.0)
    Xl, _ = simulate_linear(make_controller("lqr", plant="nominal"), CURVATURE_1PM, d_rad=d_rad, seconds=30.0)
    assert abs(Xl[-1, 0]) > 0.05                               # plain LQR: -delta_ff/k1 and more
    assert abs(X[-1, 0]) < 1e-9 and abs(X[-1, 1]) < 1e-9 and abs(X[-1, 3]) < 1e-9
    assert U[-1] + d_rad == pytest.approx(MODEL.steady_state_steer(CURVATURE_1PM), rel=1e-6)


def test_paper_form_dob_on_the_nominal_plant_removes_99_percent_of_the_curve_offset():
    from neurodob.road.geometry import RoadSegment, RoadSpec, load_road
    from neurodob.sim.rollout import rollout
    from neurodob.vehicle.plant import Plant
    from neurodob.vehicle.plant_config import load_plant

    arc = load_road(RoadSpec((RoadSegment(20, 0, 0), RoadSegment(20, 0, CURVATURE_1PM), RoadSegment(300, CURVATURE_1PM, CURVATURE_1PM)),
                             name="arc"))
    plant = Plant(load_plant("nominal"), road=arc)
    e_dob = rollout(make_controller("dob", plant=plant.cfg), plant=plant, record_qpos=False).e_y_m[-1]
    e_lqr = rollout(make_controller("lqr", plant=plant.cfg), plant=plant, record_qpos=False).e_y_m[-1]
    assert e_lqr < -0.07
    assert abs(e_dob) < 0.015 * abs(e_lqr)


def test_least_squares_projection_leaves_the_predicted_part_of_the_curve_offset():
    """pinv(Gamma) takes only the part of Gamma2 psi_dot_des along Gamma: the rest settles where the
    linear model says, (A - B K) x = -(I - B pinv(B)) B2 V kappa."""
    ctrl = make_controller("dob", plant="nominal", dob={"projection": "least_squares"})
    X, _ = simulate_linear(ctrl, CURVATURE_1PM, seconds=40.0)
    A, B, B2 = MODEL.matrices
    P = B @ np.linalg.pinv(B)
    x_ss = np.linalg.solve(A - B @ ctrl.K, -(np.eye(4) - P) @ B2[:, 0] * MODEL.vx_mps * CURVATURE_1PM)
    Xl, _ = simulate_linear(make_controller("lqr", plant="nominal"), CURVATURE_1PM, seconds=40.0)
    assert X[-1, 0] == pytest.approx(x_ss[0], rel=1e-5)
    assert 0.05 * abs(Xl[-1, 0]) < abs(X[-1, 0]) < 0.25 * abs(Xl[-1, 0])   # smaller than LQR's, not zero


def test_steady_state_projection_is_the_matched_dob_for_a_matched_disturbance():
    from neurodob.controllers.dob import steady_state_compensation_gain

    ctrl = make_controller("lqr", plant="nominal")
    Kd = steady_state_compensation_gain(MODEL, ctrl.K)
    g = MODEL.Gamma[[1, 3], 0]
    assert float(Kd @ g) == pytest.approx(1.0, rel=1e-12)      # r = Gamma d  ->  d_hat = d


def test_dob_with_actuator_delay_and_lag_stays_stable_and_rejects_the_disturbance():
    for name in ("dob", "lqr-ff-dob"):
        ctrl = make_controller(name, plant="default")
        X, _ = simulate_linear(ctrl, CURVATURE_1PM, d_rad=0.01, seconds=20.0, delay_steps=2, lag_s=0.04)
        assert np.all(np.isfinite(X)) and abs(X[-1, 0]) < 1e-6


def test_dob_known_curvature_does_not_remove_the_curvature_offset_of_plain_lqr():
    X, _ = simulate_linear(make_controller("dob-known-curvature"), CURVATURE_1PM, seconds=30.0)
    Xl, _ = simulate_linear(make_controller("lqr"), CURVATURE_1PM, seconds=30.0)
    assert X[-1, 0] == pytest.approx(Xl[-1, 0], rel=1e-6)


def test_dob_config_is_checked():
    with pytest.raises(ConfigError, match="order = 0 is out of range"):
        DOBConfig(order=0)
    with pytest.raises(ConfigError, match="dob.cutoff_hz"):
        make_controller("dob", dob={"cutoff_hz": -1.0})
    with pytest.raises(ConfigError, match="dob.bandwidth"):
        make_controller("dob", dob={"bandwidth": 1.0})
    with pytest.raises(ConfigError, match="dob.projection"):
        make_controller("dob", dob={"projection": "pinv"})


def test_dob_tuning_sweep_is_map1_only_and_contains_the_chosen_default():
    from pathlib import Path

    from neurodob.experiments.sweep import load_sweep_config

    cfg = load_sweep_config(Path(__file__).resolve().parents[1] / "examples" / "dob_tuning.yaml")
    assert cfg.roads == ("map1",)
    points = {(c.name, c.options["dob"]["cutoff_hz"], c.options["dob"]["order"], c.options["dob"]["projection"])
              for c in cfg.controllers}
    d = DOBConfig()
    assert ("dob", d.cutoff_hz, d.order, d.projection) in points
    assert {p[1] for p in points} >= {0.5, 1.0, 2.0, 5.0} and {p[2] for p in points} == {1, 2, 3}


# -- drivers -----------------------------------------------------------------------------------------
def _preview(**kw) -> DriverConfig:
    base = dict(model="preview", preview_time_s=1.5, delay_s=0.0, lag_s=0.0, gain=1.0, noise_std_rad=0.0)
    base.update(kw)
    return DriverConfig(**base)


def _on_circle_obs(road, s, model=MODEL, lateral_m=0.0):
    o = np.zeros(S.N_OBS)
    x, y, _ = road.position(s)
    h = road.heading_at(s)
    o[S.X], o[S.Y] = x - lateral_m * math.sin(h), y + lateral_m * math.cos(h)
    o[S.PSI], o[S.S], o[S.SPEED], o[S.CURVATURE] = h, s, model.vx_mps, road.curvature_at(s)
    o[S.E_Y] = lateral_m
    return o


@pytest.mark.parametrize("cfg", [_preview(), _preview(near_preview_time_s=0.4, near_weight=0.6),
                                 _preview(curvature_ff_weight=1.0)], ids=["far", "near-far", "ff"])
def test_preview_driver_on_a_circle_steers_the_steady_state_angle(cfg):
    road = StubRoad(CURVATURE_1PM)
    drv = PreviewDriver(cfg, MODEL)
    drv.reset(road, 0)
    u = drv.step(_on_circle_obs(road, 100.0))
    assert u == pytest.approx(MODEL.steady_state_steer(CURVATURE_1PM), rel=1e-3)


def test_corner_cutter_aims_inside_the_curve():
    road = StubRoad(CURVATURE_1PM)
    plain, cutter = PreviewDriver(_preview(), MODEL), PreviewDriver(_preview(cut_gain_m_per_1pm=30.0), MODEL)
    plain.reset(road, 0), cutter.reset(road, 0)
    obs = _on_circle_obs(road, 100.0)
    assert cutter.step(obs) > plain.step(obs) * 1.01
    obs_in = _on_circle_obs(road, 100.0, lateral_m=0.3)          # on the inner line it aims for
    assert cutter.step(obs_in) == pytest.approx(MODEL.steady_state_steer(CURVATURE_1PM), rel=0.05)


def test_driver_reads_a_roads_dense_grid_exactly():
    """On a Road the driver's track is the road's own grid (no 0.1 m resampling, whose interpolation
    shifts closed-loop numbers by ~1e-6): guards the attribute names it looks for."""
    from neurodob.controllers.track import Track
    from neurodob.road.geometry import load_road

    road = load_road("map2")
    track = Track(road)
    assert track.s == road.s_m.tolist() and track.k == road.curvature_1pm.tolist()
    assert track.p == road.psi_rad.tolist() and track.x == road.x_m.tolist()
    assert Track(StubRoad(CURVATURE_1PM, length_m=100.0)).s == np.linspace(0.0, 100.0, 1001).tolist()


def test_driver_delay_lag_and_rate_limit():
    road = StubRoad(0.0)
    obs = _on_circle_obs(road, 50.0, lateral_m=-0.5)            # right of the lane: steer left
    ideal = PreviewDriver(_preview(), MODEL)
    ideal.reset(road, 0)
    target = ideal.step(obs)
    assert target > 0
    delayed = PreviewDriver(_preview(delay_s=0.1), MODEL)
    delayed.reset(road, 0)
    out = [delayed.step(obs) for _ in range(12)]
    assert out[:10] == [0.0] * 10 and out[10] == pytest.approx(target)
    lagged = PreviewDriver(_preview(lag_s=0.1), MODEL)
    lagged.reset(road, 0)
    out = [lagged.step(obs) for _ in range(10)]
    assert out[-1] == pytest.approx(target * (1 - math.exp(-1.0)), rel=1e-9)
    limited = PreviewDriver(_preview(steer_rate_limit_radps=0.1), MODEL)
    limited.reset(road, 0)
    out = [limited.step(obs) for _ in range(3)]
    np.testing.assert_allclose(out, [0.001, 0.002, 0.003])


def test_driver_noise_is_seeded_band_limited_with_the_profile_std():
    road = StubRoad(0.0)
    obs = _on_circle_obs(road, 50.0)
    drv = PreviewDriver(_preview(noise_std_rad=0.004, noise_bandwidth_hz=1.5), MODEL)

    def run(seed):
        drv.reset(road, seed)
        return np.array([drv.step(obs) for _ in range(30000)])

    a, b, c = run(3), run(3), run(4)
    np.testing.assert_array_equal(a, b)
    assert not np.allclose(a, c)
    assert np.std(a) == pytest.approx(0.004, rel=0.15)
    assert np.corrcoef(a[:-1], a[1:])[0, 1] > 0.8            # band-limited, not white


@pytest.mark.parametrize("name", ["D0", "D1", "D2", "D3"])
def test_shipped_driver_is_stable_on_the_linear_model_with_steering_lag_and_delay(name):
    """50 km/h, steering actuator lag 0.04 s and delay 0.02 s added; 0.5 m initial offset decays."""
    cfg = load_driver(name)
    import dataclasses

    drv = PreviewDriver(dataclasses.replace(cfg, noise_std_rad=0.0), MODEL)
    X, U = simulate_linear(drv, 0.0, seconds=25.0, x0=[0.5, 0, 0, 0], delay_steps=2, lag_s=0.04,
                           road=StubRoad(0.0))
    assert np.all(np.isfinite(X))
    assert np.max(np.abs(X[-500:, 0])) < 0.05 and np.max(np.abs(X[-500:, 0])) < 0.2 * np.max(np.abs(X[:500, 0]))


def test_shipped_driver_profiles_load_and_differ():
    names = driver_names()
    assert {f"D{i}" for i in range(10)} <= set(names)
    cfgs = [load_driver(n) for n in names]
    assert len({repr(dataclasses.replace(c, name="", description="")) for c in cfgs}) == len(cfgs)
    # D4-D9 span the three literature families, two profiles each
    families = [c.model for c in cfgs if c.name not in ("D0", "D1", "D2", "D3")]
    assert sorted(families) == sorted(["two_point", "intermittent", "optimal_preview"] * 2)
    d0 = load_driver("D0")
    assert d0.preview_time_s == pytest.approx(1.5) and d0.delay_s == 0 and d0.noise_std_rad == 0


_GOOD = "model: preview\npreview_time_s: 1.5\ndelay_s: 0.0\nlag_s: 0.0\ngain: 1.0\nnoise_std_rad: 0.0\n"


@pytest.mark.parametrize("text, field", [
    (_GOOD.replace("gain: 1.0\n", ""), "gain"),
    (_GOOD.replace("delay_s: 0.0", "delay_s: 3.0"), "delay_s"),
    (_GOOD.replace("lag_s: 0.0", "lag_s: fast"), "lag_s"),
    (_GOOD + "preview_tme_s: 2.0\n", "preview_tme_s"),
    (_GOOD.replace("model: preview", "model: stanley"), "model"),
    (_GOOD + "near_weight: 0.5\n", "near_weight"),
], ids=["missing", "range", "type", "unknown", "model", "near-without-time"])
def test_bad_driver_file_fails_naming_the_field(tmp_path, text, field):
    p = tmp_path / "bad.yaml"
    p.write_text(text)
    with pytest.raises(ConfigError, match=field) as exc:
        load_driver(str(p))
    assert "\n" not in str(exc.value) and "bad.yaml" in str(exc.value)


def test_good_driver_file_loads_by_path(tmp_path):
    p = tmp_path / "mine.yaml"
    p.write_text(_GOOD)
    cfg = load_driver(str(p))
    assert cfg.name == "mine" and make_controller("driver", driver=str(p)).name == "driver:mine"


# -- registry ------------------------------------------------------------------------------------------
def test_unknown_names_list_what_exists():
    with pytest.raises(ConfigError, match="lqr, lqr-ff, dob, dob-known-curvature, lqr-ff-dob, preview, preview-dob, driver, neurodob"):
        make_controller("pid")
    with pytest.raises(ConfigError, match="D0, D1, D2, D3"):
        make_controller("driver", driver="D99")
    with pytest.raises(ConfigError, match="unknown option 'gains'"):
        make_controller("lqr", gains=1)


def test_neurodob_without_a_model_says_so_in_one_line():
    with pytest.raises(ConfigError) as exc:
        make_controller("neurodob")
    assert str(exc.value) == "--controller neurodob needs --model FILE"


def test_registry_builds_every_classical_controller_on_the_nominal_model():
    names = controller_names()
    assert names == ["lqr", "lqr-ff", "dob", "dob-known-curvature", "lqr-ff-dob", "preview", "preview-dob", "driver", "neurodob"]
    for n in names[:-1]:
        c = make_controller(n, plant="default")
        assert c.name.startswith(n)
    assert isinstance(make_controller("dob"), DOBController)
    w = make_controller("lqr", weights={"e_y_max_m": 0.2}).K
    assert w[0, 0] > make_controller("lqr").K[0, 0]


# -- closed loop on the MuJoCo plant (rollout) ----------------------------------------------------------
def _closed_loop(ctrl, road="map1", duration_s=40.0, seed=0, shadow=()):
    pytest.importorskip("mujoco")
    from neurodob.road.geometry import load_road
    from neurodob.sim.rollout import rollout, trajectory_metrics
    from neurodob.vehicle.plant_config import load_plant

    traj = rollout(ctrl, load_road(road), load_plant("default"), duration_s=duration_s, seed=seed, shadow=shadow, record_qpos=False)
    return traj, trajectory_metrics(traj)


def test_closed_loop_d0_drives_map1_in_its_lane_better_than_plain_lqr():
    traj_d, m_d = _closed_loop(make_controller("driver", driver="D0"))
    _, m_l = _closed_loop(make_controller("lqr"))
    assert m_d["termination"] == "time_limit" and m_l["termination"] == "time_limit"
    lane_half = 3.5 / 2
    assert m_d["max_abs_e_y_m"] < lane_half - 1.0             # the car (1.5 m track) stays in its lane
    assert m_d["rmse_e_y_m"] < 0.5 * m_l["rmse_e_y_m"]


@pytest.mark.parametrize("noisy, other, factor", [("D2", "D1", 3.0), ("D3", "D1", 1.3)], ids=["D2-D1", "D3-D1"])
def test_closed_loop_two_driver_profiles_differ_more_than_one_profiles_seed_noise(noisy, other, factor):
    """Steering RMSE between two profiles on map1 beats the RMSE between two seeds of one of them."""
    def steer(name, seed):
        traj, _ = _closed_loop(make_controller("driver", driver=name), duration_s=30.0, seed=seed)
        return traj.steer_cmd_rad

    a0, a1, b0 = steer(noisy, 0), steer(noisy, 1), steer(other, 0)
    n = min(len(a0), len(a1), len(b0))
    noise = np.sqrt(np.mean((a0[:n] - a1[:n]) ** 2))             # run-to-run noise of one profile
    between = np.sqrt(np.mean((a0[:n] - b0[:n]) ** 2))
    assert noise > 0 and between > factor * noise


def test_closed_loop_evaluate_reports_the_metrics_and_shadow_driver():
    pytest.importorskip("mujoco")
    from neurodob.commands.evaluate import evaluate

    res = evaluate("map1", "lqr-ff-dob", driver="D0", duration_s=10.0, seed=0)
    for k in ("rmse_e_y_m", "rmse_e_psi_rad", "max_abs_e_y_m", "rmse_steer_rad", "realtime_factor",
              "rmse_steer_vs_driver_rad"):
        assert math.isfinite(res[k]), k
    assert res["rmse_e_y_m"] < 0.05 and res["rmse_steer_vs_driver_rad"] < 0.01


@pytest.mark.parametrize("name", ["lqr", "lqr-ff", "dob", "lqr-ff-dob", "preview", "preview-dob", "driver"])
def test_a_wrong_observation_vector_is_one_line_naming_the_layout(name):
    """controller.step(np.zeros(2)) was an IndexError deep inside; a list of the right length works as the array."""
    import numpy as np

    from neurodob.controllers import load_driver, make_controller
    from neurodob.errors import InputError
    from neurodob.road.geometry import load_road
    from neurodob.vehicle.plant_config import load_plant
    from neurodob import signals as S

    cfg = load_plant("default")
    ctl = make_controller(name, plant=cfg, driver=load_driver("D4") if name == "driver" else None)
    ctl.reset(load_road("map1"), 0)
    with pytest.raises(InputError, match=r"step\(obs\): expected the observation vector of neurodob.signals, 15 real"):
        ctl.step(np.zeros(2))
    with pytest.raises(InputError, match="got shape"):
        ctl.step(np.zeros((3, S.N_OBS)))
    ctl.reset(load_road("map1"), 0)
    as_list = ctl.step([0.0] * S.N_OBS)
    ctl.reset(load_road("map1"), 0)
    assert as_list == ctl.step(np.zeros(S.N_OBS))
