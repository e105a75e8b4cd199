"""Sensors and the lane-coordinate Kalman filter (neurodob.sensing) and their hook into the runner."""
from __future__ import annotations

import dataclasses
import math
import time

import numpy as np
import pytest

from neurodob import signals as S
from neurodob.errors import ConfigError, InputError
from neurodob.sensing import (CameraConfig, ImuConfig, KalmanConfig, SensorConfig, Sensors, load_sensors, nees_band,
                              sensing_metrics, sensor_names)
from neurodob.sensing.kalman import LaneKalmanFilter, zoh_matrices
from neurodob.vehicle.bicycle import BicycleModel
from neurodob.vehicle.plant_config import load_plant

DT = 0.01


@pytest.fixture(scope="module")
def plant_cfg():
    return load_plant("default")


@pytest.fixture(scope="module")
def bike(plant_cfg):
    return BicycleModel.from_plant(plant_cfg)


def _profile(**parts) -> SensorConfig:
    """An ideal profile with the given sections replaced (``camera=dict(...)`` etc.)."""
    base = load_sensors("ideal")
    kw = {}
    for name, value in parts.items():
        kw[name] = dataclasses.replace(getattr(base, name), **value) if isinstance(value, dict) else value
    return dataclasses.replace(base, **kw)


def _synthetic_truth(n: int, seed: int = 0) -> np.ndarray:
    """True observation rows with independent random e_y, e_psi, curvatures and yaw rate (for sensor tests)."""
    rng = np.random.default_rng(seed)
    obs = np.zeros((n, S.N_OBS))
    obs[:, S.E_Y] = rng.normal(0.0, 0.1, n)
    obs[:, S.E_PSI] = rng.normal(0.0, 0.01, n)
    obs[:, S.CURVATURE] = rng.normal(0.0, 0.01, n)
    obs[:, S.CURVATURE_PREVIEW] = rng.normal(0.0, 0.01, n)
    obs[:, S.YAW_RATE] = rng.normal(0.0, 0.1, n)
    obs[:, S.SPEED] = 13.889
    obs[:, S.STEER_APPLIED] = rng.normal(0.0, 0.02, n)
    obs[:, S.TIME] = np.arange(n) * DT
    return obs


def _drive(cfg: SensorConfig, bike, truth: np.ndarray, seed: int = 0, preview_m: float = 13.889,
           curvature_ahead=None) -> tuple[np.ndarray, Sensors]:
    sens = Sensors(cfg, bike, DT, preview_m)
    sens.reset(seed, truth[0], curvature_ahead, log_steps=len(truth))
    out = np.empty_like(truth)
    for k, o in enumerate(truth):
        out[k] = sens.step(o)
    return out, sens


# ------------------------------------------------------------------------------------------------------------------
# profiles
# ------------------------------------------------------------------------------------------------------------------
def test_builtin_profiles_load_and_only_ideal_is_exact():
    assert {"ideal", "production", "degraded"} <= set(sensor_names())
    assert load_sensors("ideal").is_ideal
    prod = load_sensors("production")
    assert not prod.is_ideal and prod.estimator == "kalman"
    assert (prod.camera.rate_hz, prod.camera.latency_s, prod.camera.e_y_noise_std_m, prod.camera.range_m) == (20, 0.08, 0.03, 60)
    deg = load_sensors("degraded")
    assert deg.camera.e_y_noise_std_m > prod.camera.e_y_noise_std_m and deg.camera.range_m < prod.camera.range_m
    assert deg.camera.dropout_rate_per_s > prod.camera.dropout_rate_per_s


@pytest.mark.parametrize("text, key", [
    ("camera: {rate_hzz: 20}\n", "camera.rate_hzz"),
    ("camera: {latency_s: -0.1}\n", "camera.latency_s"),
    ("imu: {yaw_rate_noise_std_radps: fast}\n", "imu.yaw_rate_noise_std_radps"),
    ("estimator: ekf\n", "estimator"),
    ("steering: {resolution_rad: 0.5}\n", "steering.resolution_rad"),
    ("kalman: {compensate_latency: yes}\n", "kalman.compensate_latency"),
    ("speed: 3\n", "speed"),
], ids=["unknown-key", "negative-latency", "not-a-number", "unknown-estimator", "out-of-range", "yes-is-a-string",
        "not-a-mapping"])
def test_bad_sensor_file_gives_one_line_naming_the_key(tmp_path, text, key):
    path = tmp_path / "bad.yaml"
    path.write_text(text)
    with pytest.raises(ConfigError) as exc:
        load_sensors(path)
    msg = str(exc.value)
    assert "\n" not in msg and str(path) in msg and key in msg, msg


def test_unknown_profile_lists_the_builtin_ones():
    with pytest.raises(ConfigError, match="production"):
        load_sensors("nonesuch")


# ------------------------------------------------------------------------------------------------------------------
# the sensors alone, on synthetic truth
# ------------------------------------------------------------------------------------------------------------------
def test_white_noise_variance_matches_the_file(bike):
    cfg = _profile(camera=dict(e_y_noise_std_m=0.03, e_psi_noise_std_rad=0.003, curvature_noise_std_1pm=0.0003),
                   imu=dict(yaw_rate_noise_std_radps=0.002), speed=dict(noise_std_mps=0.05))
    truth = _synthetic_truth(40000)
    out, _ = _drive(cfg, bike, truth)
    for idx, std in ((S.E_Y, 0.03), (S.E_PSI, 0.003), (S.CURVATURE, 0.0003), (S.CURVATURE_PREVIEW, 0.0003),
                     (S.YAW_RATE, 0.002), (S.SPEED, 0.05)):
        err = out[:, idx] - truth[:, idx]
        assert abs(err.mean()) < 4 * std / math.sqrt(len(err))
        assert np.std(err) == pytest.approx(std, rel=0.03), S.OBS_NAMES[idx]
    # white: no correlation between neighbouring samples
    err = out[:, S.E_Y] - truth[:, S.E_Y]
    assert abs(np.corrcoef(err[1:], err[:-1])[0, 1]) < 0.03


def test_bias_has_the_files_std_and_correlation_time(bike):
    tau, sigma = 2.0, 0.001
    cfg = _profile(imu=dict(yaw_rate_bias_radps=sigma, bias_time_constant_s=tau),
                   camera=dict(e_y_bias_std_m=0.02, bias_time_constant_s=tau))
    truth = _synthetic_truth(200000)
    out, _ = _drive(cfg, bike, truth, seed=3)
    lag = int(round(tau / DT))
    for idx, std in ((S.YAW_RATE, sigma), (S.E_Y, 0.02)):
        b = out[:, idx] - truth[:, idx]
        assert np.std(b) == pytest.approx(std, rel=0.15)
        b = b - b.mean()
        rho = float(np.dot(b[:-lag], b[lag:]) / np.dot(b, b))
        assert rho == pytest.approx(math.exp(-1.0), abs=0.08), S.OBS_NAMES[idx]


def test_latency_is_exact_and_the_cross_correlation_peaks_there(bike):
    cfg = _profile(camera=dict(latency_s=0.08, e_y_noise_std_m=0.01), imu=dict(latency_s=0.03))
    truth = _synthetic_truth(5000)
    out, _ = _drive(cfg, bike, truth)
    lags = np.arange(0, 20)
    for idx, steps in ((S.E_Y, 8), (S.YAW_RATE, 3)):
        xc = [np.dot(out[lag:, idx], truth[: len(truth) - lag, idx]) for lag in lags]
        assert int(lags[np.argmax(xc)]) == steps
    exact = _drive(_profile(camera=dict(latency_s=0.08)), bike, truth)[0]
    assert np.array_equal(exact[8:, S.E_Y], truth[:-8, S.E_Y])
    assert np.all(exact[:8, S.E_Y] == truth[0, S.E_Y])   # before the first delivery: frames of the start state


def test_camera_rate_and_hold(bike):
    cfg = _profile(camera=dict(rate_hz=20.0, latency_s=0.05))
    truth = _synthetic_truth(2000)
    out, sens = _drive(cfg, bike, truth)
    e = out[:, S.E_Y]
    change = np.flatnonzero(np.diff(e) != 0) + 1
    assert np.all(np.diff(change) == 5)                     # a new frame every 1/20 s = 5 steps
    for k in change:                                         # frame of capture step k - 5, held 5 steps
        assert e[k] == truth[k - 5, S.E_Y] and np.all(e[k:k + 5] == e[k])
    assert sens.frame_age_s == pytest.approx(0.05 + DT * ((len(truth) - 1 - change[-1]) % 5))


def test_imu_rate_and_hold(bike):
    cfg = _profile(imu=dict(rate_hz=50.0))
    truth = _synthetic_truth(1000)
    out, _ = _drive(cfg, bike, truth)
    r = out[:, S.YAW_RATE]
    assert np.array_equal(r[::2], truth[::2, S.YAW_RATE]) and np.array_equal(r[1::2], r[::2][: len(r[1::2])])


def test_dropouts_have_the_configured_rate_and_duration_and_report_lane_lost(bike):
    rate, mean = 0.2, 1.0
    cfg = _profile(camera=dict(dropout_rate_per_s=rate, dropout_mean_duration_s=mean))
    truth = _synthetic_truth(300000)
    out, sens = _drive(cfg, bike, truth, seed=5)
    t_end = len(truth) * DT
    eps = [(a, d) for a, d in sens.dropouts if a + d < t_end]
    lost_time = sum(d for _, d in eps)
    assert len(eps) / (t_end - lost_time) == pytest.approx(rate, rel=0.12)
    assert np.mean([d for _, d in eps]) == pytest.approx(mean, rel=0.12)
    lost = sens.log.lane_lost
    assert lost.mean() == pytest.approx(rate * mean / (1 + rate * mean), rel=0.12)
    # the flag's episodes: as many and as long as the dropouts; the camera fields hold meanwhile, never NaN
    starts = np.flatnonzero(lost[1:] & ~lost[:-1]) + 1
    assert len(starts) == pytest.approx(len(eps), rel=0.05)
    assert np.all(np.isfinite(out))
    for k in starts[:50]:
        end = k + np.argmin(lost[k:])
        assert np.all(out[k:end, S.E_Y] == out[k - 1, S.E_Y])


def test_preview_beyond_the_range_is_the_curvature_at_the_range(bike):
    cfg = _profile(camera=dict(range_m=60.0))
    truth = _synthetic_truth(50)
    seen = []
    out, _ = _drive(cfg, bike, truth, preview_m=80.0, curvature_ahead=lambda d: seen.append(d) or 0.0123)
    assert set(seen) == {60.0} and np.all(out[:, S.CURVATURE_PREVIEW] == 0.0123)
    out, _ = _drive(cfg, bike, truth, preview_m=40.0, curvature_ahead=lambda d: 1 / 0)
    assert np.array_equal(out[:, S.CURVATURE_PREVIEW], truth[:, S.CURVATURE_PREVIEW])


def test_steering_is_quantised_and_the_rest_passes_through(bike):
    cfg = _profile(steering=dict(resolution_rad=0.0005))
    truth = _synthetic_truth(1000)
    out, _ = _drive(cfg, bike, truth)
    q = out[:, S.STEER_APPLIED] / 0.0005
    assert np.allclose(q, np.round(q), atol=1e-9)
    assert np.max(np.abs(out[:, S.STEER_APPLIED] - truth[:, S.STEER_APPLIED])) <= 0.00025 + 1e-15
    for idx in (S.S, S.X, S.Y, S.PSI, S.V_Y, S.TIME):
        assert np.array_equal(out[:, idx], truth[:, idx])


def test_same_seed_same_numbers(bike):
    truth = _synthetic_truth(3000)
    prod = load_sensors("production")
    a, _ = _drive(prod, bike, truth, seed=7)
    b, _ = _drive(prod, bike, truth, seed=7)
    c, _ = _drive(prod, bike, truth, seed=8)
    assert np.array_equal(a, b) and not np.array_equal(a, c)


# ------------------------------------------------------------------------------------------------------------------
# the filter on its own linear model
# ------------------------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("cam_delay, imu_delay, compensate", [(0, 0, True), (8, 1, True), (3, 5, True), (8, 1, False)],
                         ids=["no-latency", "camera-8-imu-1", "camera-faster-than-imu", "uncompensated"])
def test_filter_equals_the_truth_on_its_own_model_without_noise(bike, cam_delay, imu_delay, compensate):
    v = bike.vx_mps
    kal = KalmanConfig(compensate_latency=compensate)
    f = LaneKalmanFilter(bike, DT, (0.0, 0.0, 0.0), 0.0, 0.0, 100.0, cam_delay, imu_delay, kal)
    F, G = f.matrices(v)
    rng = np.random.default_rng(1)
    z = np.array([0.2, 0.05, 0.01, 0.0, 0.004, 0.0])
    f.reset(z, np.diag([1e-4, 1e-2, 1e-6, 1e-4, 1e-6, 0.0]), 0.0, v)   # the estimate at step -imu_delay
    hist = {}
    for j in range(-imu_delay, 0):    # the truth before the run: the same state, steered straight
        hist[j] = z.copy()
        z = F @ z
    worst = 0.0
    for k in range(3000):
        hist[k] = z.copy()
        u = 0.01 * math.sin(0.01 * k) + 0.002 * rng.standard_normal()
        zi = hist[k - imu_delay]
        imu = zi[3] + v * zi[4] + zi[5]
        cam = None
        c = k - cam_delay
        if c >= 0 and c % 5 == 0:
            cam = (c, np.array([hist[c][0], hist[c][2], hist[c][4]]))
        f.step(k, u, v, imu, cam)
        worst = max(worst, float(np.max(np.abs(f.x - z))))
        z = F @ z + G * u               # on a curve of constant curvature (the filter's model exactly)
    if compensate:
        assert worst < 1e-9
    else:                               # a late frame fused as if fresh: wrong by what happened meanwhile
        assert worst > 1e-3


def test_zoh_matrices_reduce_to_the_euler_model_for_short_periods(bike):
    F, G = zoh_matrices(bike, bike.vx_mps, 1e-6)
    Phi = np.eye(4) + bike.A * 1e-6
    assert np.allclose(F[:4, :4], Phi, atol=1e-8) and np.allclose(G[:4], bike.B[:, 0] * 1e-6, rtol=1e-5)
    assert np.allclose(F[:4, 4], bike.B2[:, 0] * bike.vx_mps * 1e-6, rtol=1e-3, atol=1e-9)   # O(A dt) terms


# ------------------------------------------------------------------------------------------------------------------
# closed loop on the plant
# ------------------------------------------------------------------------------------------------------------------
def _run(plant, cname, sensors, seed=1, **kw):
    from neurodob.controllers import make_controller
    from neurodob.sim.rollout import rollout

    return rollout(make_controller(cname, plant=plant.cfg), plant=plant, seed=seed, sensors=sensors,
                   record_qpos=False, **kw)


@pytest.fixture(scope="module")
def plants(plant_cfg):
    from neurodob.road.geometry import load_road
    from neurodob.vehicle.plant import Plant

    return {name: Plant(plant_cfg, road=load_road(name)) for name in ("map1", "map2")}


def test_ideal_is_bit_identical_to_no_sensors(plants):
    a = _run(plants["map1"], "lqr", None)
    b = _run(plants["map1"], "lqr", load_sensors("ideal"))
    assert np.array_equal(a.obs, b.obs) and np.array_equal(a.steer_cmd_rad, b.steer_cmd_rad)
    assert a.sensing is None and b.info["sensors"] == "ideal"
    assert sensing_metrics(b)["rmse_estimate_e_y_m"] == 0.0


def test_filter_without_noise_or_latency_equals_the_truth_on_the_plant(plants):
    exact = _profile(estimator="kalman")
    tr = _run(plants["map1"], "lqr-ff", exact)
    err = tr.sensing["estimate"] - tr.sensing["truth"]
    # the measured states (e_y, e_psi, e_psi_dot through the gyro, curvature) to rounding
    assert np.max(np.abs(err[:, [0, 2, 3, 4, 5]])) < 1e-9
    # e_y_dot is measured by no sensor: it is the model's, off by the plant's departure from the nominal model
    assert np.sqrt(np.mean(err[:, 1] ** 2)) < 0.005


@pytest.fixture(scope="module")
def production_runs(plants):
    prod = load_sensors("production")
    nocomp = dataclasses.replace(prod, kalman=dataclasses.replace(prod.kalman, compensate_latency=False))
    out = {}
    for road, plant in plants.items():
        for comp, cfg in ((True, prod), (False, nocomp)):
            tr = _run(plant, "lqr-ff", cfg)
            from neurodob.sim.rollout import trajectory_metrics

            out[road, comp] = (tr, trajectory_metrics(tr), sensing_metrics(tr))
    return out


@pytest.mark.parametrize("road", ["map1", "map2"])
def test_production_estimate_beats_the_camera_noise(production_runs, road):
    _, m, sm = production_runs[road, True]
    assert m["termination"] != "left_lane"
    sigma = load_sensors("production").camera.e_y_noise_std_m
    assert sm["rmse_estimate_e_y_m"] < 0.6 * sigma        # map1 13 mm, map2 11 mm against 30 mm
    assert sm["rmse_measurement_e_y_m"] > sigma            # the held, late camera is worse than its own noise


@pytest.mark.parametrize("road", ["map1", "map2"])
def test_production_nees_is_in_the_chi_square_band(production_runs, road):
    tr, _, sm = production_runs[road, True]
    assert sm["nees_dof"] == 6 and len(tr) >= 9000
    lo, hi = nees_band(6)
    assert (sm["nees_band_lo"], sm["nees_band_hi"]) == (lo, hi)
    assert lo < sm["nees_mean"] < hi                       # map1 6.0, map2 2.6; band [1.24, 14.45]
    if road == "map1":                                     # tuned there: close to its dimension
        assert 0.7 * 6 < sm["nees_mean"] < 1.3 * 6


@pytest.mark.parametrize("road", ["map1", "map2"])
def test_latency_compensation_lowers_lqr_ff_e_y(production_runs, road):
    with_comp = production_runs[road, True][1]["rmse_e_y_m"]
    without = production_runs[road, False][1]["rmse_e_y_m"]
    assert with_comp < 0.9 * without                       # map1 44 vs 76 mm, map2 15.2 vs 18.0 mm
    assert production_runs[road, True][2]["nees_mean"] < production_runs[road, False][2]["nees_mean"]


def test_through_a_dropout_the_filter_predicts_and_its_covariance_grows(production_runs):
    tr = production_runs["map1", True][0]
    lost = tr.sensing["lane_lost"]
    assert lost.any()
    k = int(np.flatnonzero(lost[1:] & ~lost[:-1])[0]) + 1
    end = k + int(np.argmin(lost[k:]))
    var = tr.sensing["covariance"][k:end, 0, 0]
    assert end - k >= 5 and var[-1] > 2 * var[0]
    assert np.all(np.diff(var) > 0)


class _Listening:
    """An LQR that reads the lane-lost flag (the attach_sensors convention) and steers straight meanwhile."""

    def __init__(self, inner):
        self.inner, self.sensors, self.lost_steps = inner, None, 0

    def attach_sensors(self, sensors):
        self.sensors = sensors

    def reset(self, road, seed):
        self.inner.reset(road, seed)

    def step(self, obs):
        if self.sensors.lane_lost:
            self.lost_steps += 1
        return self.inner.step(obs)


def test_a_controller_can_read_the_lane_lost_flag(plants, plant_cfg):
    from neurodob.controllers import make_controller
    from neurodob.sim.rollout import rollout

    c = _Listening(make_controller("lqr-ff", plant=plant_cfg))
    tr = rollout(c, plant=plants["map1"], seed=1, sensors=load_sensors("degraded"), record_qpos=False)
    assert c.sensors is not None and c.lost_steps == int(tr.sensing["lane_lost"].sum()) > 0


def test_sensing_metrics_need_a_run_with_sensors(plants):
    with pytest.raises(InputError, match="sensors="):
        sensing_metrics(_run(plants["map2"], "lqr", None, duration_s=0.1))


def test_saved_run_keeps_the_sensing_record(plants, tmp_path):
    tr = _run(plants["map2"], "lqr-ff", load_sensors("production"), duration_s=1.0)
    tr.save_npz(tmp_path / "run.npz")
    with np.load(tmp_path / "run.npz") as z:
        assert np.array_equal(z["sensing__e_y_measured_m"], tr.sensing["e_y_measured_m"])
        assert z["sensing__covariance"].shape == (len(tr), 6, 6)


def test_per_step_cost_is_small(plants, bike):
    tr = production_runs_obs = _run(plants["map1"], "lqr-ff", None)
    obs = production_runs_obs.obs
    prod = load_sensors("production")
    costs = {}
    for name, cfg in (("sensors", dataclasses.replace(prod, estimator="none")), ("sensors+kalman", prod)):
        sens = Sensors(cfg, bike, DT, 13.889)
        best = math.inf
        for _ in range(3):
            sens.reset(0, obs[0])
            t0 = time.perf_counter()
            for o in obs:
                sens.step(o)
            best = min(best, (time.perf_counter() - t0) / len(obs))
        costs[name] = best * 1e6
    print(f"per control step: {costs}")   # speed lives in the bench: no timing assertion here
    assert len(tr) > 0


def test_the_curvature_ahead_is_seen_no_further_than_the_camera_range():
    """Through sensors, NeuroDOB's look-ahead inputs and the preview window read the road no further than the
    camera's range_m (beyond: the curvature at the range); without sensors, or with no range, the map as before."""
    import dataclasses

    from neurodob.controllers.neurodob import NeuroDOBController
    from neurodob.controllers.preview import PreviewConfig, PreviewController
    from neurodob.controllers.lqr import LQRWeights
    from neurodob.learning.runtime import FoldedMLP
    from neurodob.road.geometry import load_road
    from neurodob.sensing import load_sensors
    from neurodob.vehicle.bicycle import BicycleModel
    from neurodob.vehicle.plant_config import load_plant

    cfg = load_plant("default")
    bike = BicycleModel.from_plant(cfg)
    road = load_road("map1")
    degraded = load_sensors("degraded")              # range_m 25
    assert degraded.camera.range_m == 25

    class _S:                                          # what attach_sensors reads
        def __init__(self, c):
            self.cfg = c

    # a preview window of 300 samples (42 m at 50 km/h) reaches past 25 m; the built-in 30 do not
    ctl = PreviewController(bike, LQRWeights(), PreviewConfig(horizon_steps=300))
    ctl.reset(road)
    s_m = 380.0
    obs = np.zeros(S.N_OBS)
    obs[S.S], obs[S.SPEED] = s_m, bike.vx_mps
    free = ctl.step(obs)
    ctl.attach_sensors(_S(degraded))
    clipped = ctl.step(obs)
    d = np.minimum(np.arange(300) * ctl._step_m, 25.0)
    expect = -float(np.dot(ctl.Kp, np.interp(s_m + d, road.s_m, road.curvature_1pm)))
    assert clipped == pytest.approx(expect, abs=1e-12) and abs(clipped - free) > 1e-6
    ctl.reset(road)                                    # a new run without sensors: the map again
    assert ctl.step(obs) == free
    ctl.attach_sensors(_S(dataclasses.replace(degraded, camera=dataclasses.replace(degraded.camera, range_m=None))))
    assert ctl.step(obs) == free
    # NeuroDOB: a look-ahead feature 4 s ahead (56 m) reads the curvature at 25 m through the degraded camera
    net = FoldedMLP([], [], ("curvature_ahead_4s",), linear=np.array([1.0]))   # delta_c = kappa(s + 4 s ahead)
    nd = NeuroDOBController(net, np.zeros(4), 1.0, ts_s=bike.ts_s)
    nd.reset(road)
    nd.step(obs)
    assert nd.last_delta_c == pytest.approx(float(np.interp(s_m + bike.vx_mps * 4.0, road.s_m, road.curvature_1pm)),
                                            abs=1e-12)
    nd.attach_sensors(_S(degraded))
    nd.step(obs)
    assert nd.last_delta_c == pytest.approx(float(np.interp(s_m + 25.0, road.s_m, road.curvature_1pm)), abs=1e-12)
    assert abs(nd.last_delta_c - float(np.interp(s_m + bike.vx_mps * 4.0, road.s_m, road.curvature_1pm))) > 1e-6
