"""The compiled sensors and Kalman filter against their plain-Python reference (neurodob.sensing.reference): the
measurements to the bit, the estimate and its covariance to 1e-12, over long runs with dropouts."""
from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from neurodob import signals as S
from neurodob.sensing import KalmanConfig, Sensors, load_sensors
from neurodob.sensing.kalman import LaneKalmanFilter
from neurodob.sensing.reference import ReferenceKalmanFilter, ReferenceSensors
from neurodob.vehicle.bicycle import BicycleModel
from neurodob.vehicle.plant_config import load_plant

DT = 0.01
TOL = 1e-12


@pytest.fixture(scope="module")
def bike():
    return BicycleModel.from_plant(load_plant("default"))


@pytest.fixture(scope="module")
def truth():
    """The true signals of LQR+FF on map1 for 60 s (6000 control steps), with the speed swept by +-0.5 m/s so the
    filter builds its model for several speed cells."""
    from neurodob.controllers import make_controller
    from neurodob.road.geometry import load_road
    from neurodob.sim.rollout import rollout
    from neurodob.vehicle.plant import Plant

    cfg = load_plant("default")
    tr = rollout(make_controller("lqr-ff", plant=cfg), plant=Plant(cfg, road=load_road("map1")), duration_s=60.0,
                 seed=0, record_qpos=False)
    obs = np.array(tr.obs)
    obs[:, S.SPEED] += 0.5 * np.sin(np.arange(len(obs)) * 2e-3)
    return obs


def _drive(cls, cfg, bike, truth, seed, preview_m=13.889, curvature_ahead=None):
    s = cls(cfg, bike, DT, preview_m)
    s.reset(seed, truth[0], curvature_ahead, log_steps=len(truth))
    out = np.array([s.step(o).copy() for o in truth])
    return out, s


def _lossy(cfg, rate=0.5, **kalman):
    """``cfg`` with a lane-lost episode every 2 s on average (0.5 s long) and the camera biases on."""
    cam = dataclasses.replace(cfg.camera, dropout_rate_per_s=rate, e_y_bias_std_m=0.01, e_psi_bias_std_rad=0.001)
    return dataclasses.replace(cfg, camera=cam, kalman=dataclasses.replace(cfg.kalman, **kalman))


@pytest.mark.parametrize("profile, kalman", [("production", {}), ("degraded", {}),
                                             ("production", {"compensate_latency": False})],
                         ids=["production", "degraded", "production-uncompensated"])
def test_compiled_sensors_equal_the_python_reference(bike, truth, profile, kalman):
    cfg = _lossy(load_sensors(profile), **kalman)
    a, sa = _drive(Sensors, cfg, bike, truth, seed=11)
    b, sb = _drive(ReferenceSensors, cfg, bike, truth, seed=11)
    # the same dropouts, and they matter: a fifth of the run without the lane
    assert sa.dropouts == sb.dropouts and len(sa.dropouts) >= 20
    assert np.array_equal(sa.log.lane_lost, sb.log.lane_lost) and 0.1 < sa.log.lane_lost.mean() < 0.35
    # the measurements to the bit (the same noise, in the same order: 4096-row blocks against 256-row ones)
    assert np.array_equal(sa.log.e_y_measured_m, sb.log.e_y_measured_m) and np.array_equal(sa.log.seen_obs, a)
    for idx in (S.SPEED, S.STEER_APPLIED, S.CURVATURE_PREVIEW, S.S, S.TIME):
        assert np.array_equal(a[:, idx], b[:, idx]), S.OBS_NAMES[idx]
    assert np.array_equal(sa.log.truth, sb.log.truth)
    assert (sa.lane_lost, sa.frame_age_s, sa.imu_bias_radps) == (sb.lane_lost, sb.frame_age_s, sb.imu_bias_radps)
    # the filter: state and covariance to 1e-12 at every step (the estimate is centimetres, its variance 1e-4 m^2)
    assert np.max(np.abs(sa.log.estimate - sb.log.estimate)) < TOL
    assert np.max(np.abs(sa.log.covariance - sb.log.covariance)) < TOL
    assert np.max(np.abs(a - b)) < TOL
    err = (sb.log.estimate[:, 0] - truth[:, S.E_Y])[~sb.log.lane_lost]
    assert np.sqrt(np.mean(err ** 2)) < 0.1                # a real estimate: centimetres while the lane is seen


def test_compiled_sensors_without_the_filter_equal_the_reference_to_the_bit(bike, truth):
    cfg = dataclasses.replace(_lossy(load_sensors("production")), estimator="none")
    a, sa = _drive(Sensors, cfg, bike, truth, seed=3)
    b, sb = _drive(ReferenceSensors, cfg, bike, truth, seed=3)
    assert np.array_equal(a, b) and np.array_equal(sa.log.e_y_seen_m, sb.log.e_y_seen_m)


def test_the_preview_beyond_the_range_asks_the_road_at_the_same_captures(bike, truth):
    cfg = _lossy(load_sensors("degraded"))                  # range 25 m, a preview 40 m ahead
    calls = {Sensors: [], ReferenceSensors: []}
    outs = {}
    for cls in calls:
        def ahead(d_m, seen=calls[cls]):
            seen.append(d_m)
            return 1e-4 * len(seen)                         # a new value per call: the order shows
        outs[cls] = _drive(cls, cfg, bike, truth[:3000], seed=5, preview_m=40.0, curvature_ahead=ahead)[0]
    assert len(calls[Sensors]) == len(calls[ReferenceSensors]) > 100 and set(calls[Sensors]) == {25.0}
    assert np.array_equal(outs[Sensors][:, S.CURVATURE_PREVIEW], outs[ReferenceSensors][:, S.CURVATURE_PREVIEW])


@pytest.mark.parametrize("cam_delay, imu_delay, compensate", [(8, 1, True), (3, 5, True), (8, 1, False), (0, 0, True)],
                         ids=["camera-8-imu-1", "camera-faster-than-imu", "uncompensated", "no-latency"])
def test_compiled_filter_equals_the_python_filter_on_a_long_run_with_gaps(bike, cam_delay, imu_delay, compensate):
    """The filter alone, 20 000 steps on its own model with process and measurement noise, frames every 5 steps
    except in gaps (a fifth of the time), gyro samples every step except every 7th, the speed sweeping 10-18 m/s;
    the truth is steered by an LQR on itself, so it stays centimetres from the lane centre."""
    from neurodob.controllers.lqr import design_lqr

    K = design_lqr(bike).ravel()
    kal = KalmanConfig(compensate_latency=compensate)
    args = (bike, DT, (0.03, 0.003, 0.0003), 0.002, 0.001, 100.0, cam_delay, imu_delay, kal)
    fc, fr = LaneKalmanFilter(*args), ReferenceKalmanFilter(*args)
    rng = np.random.default_rng(2)
    z = np.array([0.2, 0.05, 0.01, 0.0, 0.004, 0.0005])
    P0 = np.diag([1e-3, 1e-2, 1e-5, 1e-4, 1e-7, 1e-6])
    for f in (fc, fr):
        f.reset(z, P0, 0.0, 14.0)
    hist = {j: z.copy() for j in range(-20, 0)}
    gap_until = -1
    worst_x = worst_P = 0.0
    for k in range(20000):
        v = 14.0 + 4.0 * math.sin(k * 3e-4)
        hist[k] = z.copy()
        u = -float(K @ z[:4]) + bike.wheelbase_m * z[4] + 0.002 * rng.standard_normal()
        zi = hist[k - imu_delay]
        imu = None if k % 7 == 3 else zi[3] + v * zi[4] + zi[5] + 0.002 * rng.standard_normal()
        if gap_until < k and rng.random() < 0.005:
            gap_until = k + int(rng.integers(20, 200))
        cam = None
        c = k - cam_delay
        if c >= 0 and c % 5 == 0 and not c <= gap_until:
            cam = (c, hist[c][[0, 2, 4]] + rng.normal(0.0, [0.03, 0.003, 0.0003]))
        fc.step(k, u, v, imu, cam)
        fr.step(k, u, v, imu, cam)
        worst_x = max(worst_x, float(np.max(np.abs(fc.x - fr.x))))
        worst_P = max(worst_P, float(np.max(np.abs(fc.P - fr.P))))
        F, G = fr.matrices(v)
        z = F @ z + G * u + rng.normal(0.0, [1e-5, 1e-3, 1e-6, 5e-4, 5e-5, 1e-6])
        hist.pop(k - 30, None)
    print(f"compiled - python: x {worst_x:.2g}, P {worst_P:.2g}; |e_y| {abs(z[0]):.3f} m at the end")
    assert worst_x < TOL and worst_P < TOL, (worst_x, worst_P)
    assert np.max(np.abs(fc.x[[0, 2]] - z[[0, 2]])) < 0.2   # it tracks


def test_noise_blocks_of_any_size_are_the_same_stream():
    """The compiled sensors draw 256 rows at a time, the reference 4096: the generator's stream is the same."""
    a = np.random.default_rng(9).standard_normal((4096, 9))
    rng = np.random.default_rng(9)
    blk = np.empty((256, 9))
    parts = []
    for _ in range(16):
        rng.standard_normal(out=blk)
        parts.append(blk.copy())
    assert np.array_equal(np.concatenate(parts), a)


@pytest.mark.parametrize("how", ["deepcopy", "pickle"])
def test_a_copy_of_the_sensors_mid_run_runs_on_as_the_original(bike, truth, how):
    """The output vector and the filter's buffers are views into the state arrays: a copy keeps them so (the
    vector env deep-copies tasks)."""
    import copy
    import pickle

    cfg = _lossy(load_sensors("production"))
    a = Sensors(cfg, bike, DT, 13.889)
    a.reset(4, truth[0], None, log_steps=len(truth))
    for o in truth[:1000]:
        a.step(o)
    b = copy.deepcopy(a) if how == "deepcopy" else pickle.loads(pickle.dumps(a))
    assert np.shares_memory(b.out, b._fs) and np.shares_memory(b.filter.x, b._fs) and not np.shares_memory(b._fs, a._fs)
    assert np.shares_memory(b.log.covariance, b.log.table)
    for o in truth[1000:3000]:
        assert np.array_equal(a.step(o), b.step(o))
    assert np.array_equal(a.log.covariance, b.log.covariance) and np.array_equal(a.filter.P, b.filter.P)
    assert a.dropouts == b.dropouts and np.array_equal(a.log.lane_lost, b.log.lane_lost)


@pytest.mark.parametrize("profile", ["ideal", "production"])
def test_the_log_keeps_the_vector_the_controller_read(bike, truth, profile):
    s = Sensors(load_sensors(profile), bike, DT, 13.889)
    s.reset(1, truth[0], None, log_steps=500)
    seen = np.array([s.step(o).copy() for o in truth[:500]])
    assert np.array_equal(s.log.seen_obs, seen) and np.array_equal(s.log.arrays(300)["seen_obs"], seen[:300])
    if profile == "ideal":
        assert np.array_equal(seen, truth[:500])
