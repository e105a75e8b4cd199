"""Speed: the longitudinal acceleration command (Controller protocol, rollout, dm_control and Gymnasium
tasks, the speed-tracking controller) and gain scheduling over speed of the model-based controllers
(LQR, preview, NeuroDOB's internal LQR)."""
from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from neurodob import tasks
from neurodob import signals as S
from neurodob.controllers import make_controller
from neurodob.controllers.base import Controller
from neurodob.controllers.lqr import GainSchedule, LQRController, design_lqr, speed_schedule
from neurodob.controllers.preview import PREVIEW_WEIGHTS, PreviewConfig, PreviewController, preview_gains
from neurodob.controllers.speed import ACCEL_RANGE_MPS2, SpeedTracking
from neurodob.errors import InputError
from neurodob.road.geometry import load_road
from neurodob.sim.rollout import rollout
from neurodob.vehicle.bicycle import BicycleModel
from neurodob.vehicle.plant_config import load_plant

CURVES = {"speed.profile": "curves", "speed.speed_mps": 25.0, "speed.lat_accel_limit_mps2": 3.0}


def _curves(profile="default"):
    return load_plant(profile).replace(**CURVES)


# ------------------------------------------------------------------------------------ gain schedule
def test_gain_schedule_is_numpy_interp_bit_for_bit():
    rng = np.random.default_rng(0)
    v = np.sort(rng.uniform(3.0, 30.0, 12))
    rows = rng.standard_normal((12, 7))
    sched = GainSchedule(v, rows)
    for x in [*rng.uniform(0.0, 35.0, 200), *v, v[0] - 1.0, v[-1] + 1.0]:
        want = np.array([np.interp(x, v, rows[:, j]) for j in range(7)])
        np.testing.assert_array_equal(sched.at(float(x)), want)
    assert np.isnan(sched.at(math.nan)).all()


def test_lqr_schedule_designs_each_grid_speed():
    cfg = _curves()
    bike = BicycleModel.from_plant(cfg)
    ctrl = make_controller("lqr", plant=cfg)
    for v in ctrl.schedule_mps[::7]:
        np.testing.assert_array_equal(ctrl.gains_at(v)[:4], design_lqr(dataclasses.replace(bike, vx_mps=v)).ravel())


def _obs_at(speed_mps, s_m=50.0, seed=0):
    rng = np.random.default_rng(seed)
    obs = np.zeros(S.N_OBS)
    obs[S.ERROR_STATE] = rng.normal(0.0, [0.05, 0.02, 0.01, 0.005])
    obs[S.SPEED], obs[S.S] = speed_mps, s_m
    return obs


def test_preview_is_scheduled_over_speed_and_unchanged_at_constant_speed():
    road = load_road("map1")
    const = make_controller("preview", plant=load_plant("default"))
    assert const.schedule_mps is None                  # constant speed: the fixed design, nothing scheduled
    cfg = _curves()
    sched = make_controller("preview", plant=cfg)
    assert sched.schedule_mps == speed_schedule(cfg)
    bike = BicycleModel.from_plant(cfg)
    for v in sched.schedule_mps[2::9]:   # at a grid speed: exactly the controller designed at that speed
        fixed = PreviewController(dataclasses.replace(bike, vx_mps=v), PREVIEW_WEIGHTS, PreviewConfig())
        K, Kp = sched.gains_at(v)
        np.testing.assert_array_equal(K, fixed.K.ravel())
        np.testing.assert_array_equal(Kp, fixed.Kp)
        sched.reset(road)
        fixed.reset(road)
        for s_m in (10.0, 200.0, 640.0):
            obs = _obs_at(v, s_m)
            assert sched.step(obs) == fixed.step(obs)
    # between grid speeds the gains are interpolated, and differ from the design speed's
    v_mid = 0.5 * (sched.schedule_mps[4] + sched.schedule_mps[5])
    _, Kp4 = preview_gains(dataclasses.replace(bike, vx_mps=sched.schedule_mps[4]), PREVIEW_WEIGHTS)
    _, Kp5 = preview_gains(dataclasses.replace(bike, vx_mps=sched.schedule_mps[5]), PREVIEW_WEIGHTS)
    np.testing.assert_allclose(sched.gains_at(v_mid)[1], 0.5 * (Kp4 + Kp5), rtol=1e-12)
    assert np.max(np.abs(sched.gains_at(v_mid)[1] - const.Kp)) > 0.01 * np.max(np.abs(const.Kp))


def test_constant_speed_runs_are_bit_identical_to_the_unscheduled_controllers():
    cfg, road = load_plant("default"), load_road("map2")
    bike = BicycleModel.from_plant(cfg)
    for built, plain in ((make_controller("preview", plant=cfg), PreviewController(bike, PREVIEW_WEIGHTS)),
                         (make_controller("lqr", plant=cfg), LQRController(bike))):
        a = rollout(built, road=road, plant=cfg, duration_s=3.0, record_qpos=False)
        b = rollout(plain, road=road, plant=cfg, duration_s=3.0, record_qpos=False)
        np.testing.assert_array_equal(a.steer_cmd_rad, b.steer_cmd_rad)
        assert a.accel_cmd_mps2 is None


@pytest.mark.parametrize("name", ["dob", "lqr-ff-dob", "preview-dob"])
def test_the_dob_is_scheduled_with_its_base_and_unchanged_at_constant_speed(name):
    """At a grid speed the scheduled observer's residual model and projection are exactly those of the
    observer designed at that speed (with the base's K there); at constant speed nothing is scheduled."""
    from neurodob.controllers.dob import DisturbanceObserver

    assert make_controller(name, plant=load_plant("default")).observer._sched is None
    cfg = _curves()
    ctrl = make_controller(name, plant=cfg)
    obs_ = ctrl.observer
    assert obs_._sched is not None and list(obs_._sched.speeds_mps) == list(ctrl.base.schedule_mps)
    bike = BicycleModel.from_plant(cfg)
    for v in ctrl.base.schedule_mps[1::8]:
        m = dataclasses.replace(bike, vx_mps=v)
        fixed = DisturbanceObserver(m, ctrl.base.feedback_gain(m), obs_.config, known_curvature=obs_.known_curvature)
        row = obs_._sched.at(v).tolist()
        assert row[0:4] == list(fixed._phi1) and row[4:8] == list(fixed._phi3)
        assert row[8:14] == [fixed._g1, fixed._g3, fixed._h1, fixed._h3, fixed._p1, fixed._p3]
        for o in (obs_, fixed):   # same two observations at that speed: the same estimate
            o.reset()
        for k in range(2):
            ob = _obs_at(v, 50.0 + k, seed=k)
            ob[S.CURVATURE], ob[S.STEER_APPLIED] = 0.004, 0.01
            assert obs_.update(ob) == fixed.update(ob)


def test_scheduling_the_dob_matters_when_the_speed_varies():
    """LQR+FF+DOB on map2 braking into its curves (a lateral-acceleration limit of 0.5 m/s^2): the
    observer scheduled with its base tracks several times better than the same observer left at the
    top speed's model, whose residual then reads the speed change as a disturbance."""
    cfg = load_plant("default").replace(**{"speed.profile": "curves", "speed.lat_accel_limit_mps2": 0.5})
    road = load_road("map2")
    rmse = {}
    for scheduled in (True, False):
        ctrl = make_controller("lqr-ff-dob", plant=cfg)
        if not scheduled:
            ctrl.observer._sched = None
        tr = rollout(ctrl, road=road, plant=cfg, duration_s=40.0, record_qpos=False)
        rmse[scheduled] = float(np.sqrt(np.mean(tr.obs[:, S.E_Y] ** 2)))
    assert rmse[True] < 0.3 * rmse[False], rmse


def test_neurodob_schedules_its_lqr_over_speed(tmp_path):
    torch = pytest.importorskip("torch")  # noqa: F841 - training needs it
    from hostile import synthetic_columns

    from neurodob.controllers.neurodob import NeuroDOBController
    from neurodob.learning import train as T
    from neurodob.learning.dataset import Dataset

    ck = T.train([Dataset(synthetic_columns(), {})],
                 T.TrainConfig(features=("e_y", "e_y_dot", "e_psi", "e_psi_dot", "delta_lqr", "speed"),
                               hidden_sizes=(8,), max_epochs=2, batch_size=128, val_gap_samples=5),
                 seed=0, progress=False)
    path = T.save_checkpoint(ck, tmp_path / "m.pt")
    const = NeuroDOBController.from_checkpoint(path, load_plant("default"))
    assert const.schedule is None
    cfg = _curves()
    sched = NeuroDOBController.from_checkpoint(path, cfg)
    bike = BicycleModel.from_plant(cfg)
    for v in speed_schedule(cfg)[1::8]:   # at a grid speed: exactly NeuroDOB with the LQR designed there
        fixed = NeuroDOBController.from_checkpoint(path, model=dataclasses.replace(bike, vx_mps=v))
        for seed in range(3):
            obs = _obs_at(v, seed=seed)
            assert sched.step(obs) == fixed.step(obs)
            assert sched.last_delta_lqr == fixed.last_delta_lqr
            assert sched.last_delta_c == fixed.last_delta_c
    slow = _obs_at(speed_schedule(cfg)[1])
    assert sched.step(slow) != const.step(slow)   # off the design speed, the scheduled K differs


# ------------------------------------------------------------------------- the acceleration command
class ConstantAccel(Controller):
    """Straight ahead, a constant acceleration command (None: the speed hold)."""

    name = "accel"
    longitudinal = True

    def __init__(self, a_mps2):
        self.a = a_mps2

    def reset(self, road=None, seed=None):
        pass

    def step(self, obs):
        return 0.0

    def accel_cmd_mps2(self, obs):
        return self.a


def test_the_runner_passes_the_acceleration_command_to_the_plant():
    cfg = load_plant("default")
    v0 = cfg.speed.speed_mps
    tr = rollout(ConstantAccel(1.5), plant=cfg, duration_s=2.0, record_qpos=False)
    assert np.all(tr.accel_cmd_mps2 == 1.5)
    assert tr.signal("speed")[-1] - v0 == pytest.approx(1.5 * 1.99, rel=0.03)
    held = rollout(ConstantAccel(None), plant=cfg, duration_s=2.0, record_qpos=False)
    assert np.isnan(held.accel_cmd_mps2).all() and abs(held.signal("speed")[-1] - v0) < 0.01


@pytest.mark.parametrize("profile", ["default", "realistic"])
def test_braking_stops_the_car_and_never_drives_it_backwards(profile):
    """-8 m/s^2 from 50 km/h: the car decelerates hard (default: the front tyres' friction limits it to
    about 6.4 m/s^2, no brakes are modelled and the demand is limited to what stops it; realistic: its
    brakes on four wheels), comes to rest within 2.5 s and stays at rest under a continued braking
    command (realistic's brake torque at standstill lets it roll back by at most a few cm/s once)."""
    from neurodob.vehicle.plant import Plant

    cfg = load_plant(profile)
    plant = Plant(cfg, load_road("straight"))
    plant.reset(0)
    speeds = []
    for _ in range(400):
        plant.step(0.0, -8.0)
        speeds.append(plant.observation()[S.SPEED])
    speeds = np.array(speeds)
    decel = (cfg.speed.speed_mps - speeds[50]) / 0.51
    assert 5.5 < decel < 8.3, decel
    assert np.all(speeds[250:] < 0.05) and np.all(speeds > -0.1), (speeds.min(), speeds[250:].max())
    assert np.all(np.abs(speeds[300:]) < 0.01)


@pytest.mark.parametrize("profile", ["default", "realistic"])
def test_speed_tracking_follows_the_curves_profile_through_the_acceleration_command(profile):
    """Map1 braking into curves (25 m/s top, 3 m/s^2 lateral limit): the controller's acceleration
    command, not the plant's speed hold, keeps the car within 0.06 m/s of the profile's set speed."""
    cfg, road = _curves(profile), load_road("map1")
    ctl = SpeedTracking(make_controller("lqr-ff", plant=cfg), cfg)
    tr = rollout(ctl, road=road, plant=cfg, duration_s=40.0, seed=0, record_qpos=False)
    v = tr.signal("speed")
    v_set = np.array([ctl.profile.at(s)[0] for s in tr.signal("s")])
    assert v.min() < 16.0 and v.max() > 24.0                  # the profile really varies
    assert np.max(np.abs(v - v_set)) < 0.06
    a = tr.accel_cmd_mps2
    assert np.isfinite(a).all() and a.min() < -1.5 and a.max() > 0.8   # braking and accelerating
    assert ACCEL_RANGE_MPS2[0] <= a.min() and a.max() <= ACCEL_RANGE_MPS2[1]
    assert np.max(np.abs(tr.e_y_m)) < 0.1


# ----------------------------------------------------------------------------- tasks with the command
def _env(task="map2", **kw):
    return tasks.load("lane_keeping", task, task_kwargs={"time_limit": 2.0, "random": 0,
                                                          "longitudinal_control": True, **kw})


def test_longitudinal_control_adds_a_bounded_acceleration_action():
    env = _env()
    spec = env.action_spec()
    lim = env.physics.plant.max_steer_rad
    assert spec.shape == (2,) and spec.name == "steer_rad\taccel_mps2"
    np.testing.assert_array_equal(spec.minimum, [-lim, ACCEL_RANGE_MPS2[0]])
    np.testing.assert_array_equal(spec.maximum, [lim, ACCEL_RANGE_MPS2[1]])
    ts = env.reset()
    assert list(ts.observation) == [*tasks.lane_keeping.OBS_KEYS, "speed_set"]
    v0 = ts.observation["speed"][0]
    for _ in range(100):
        ts = env.step([0.0, 2.0])
    assert ts.observation["speed"][0] - v0 == pytest.approx(2.0, rel=0.03)
    assert ts.observation["speed_set"][0] == env.physics.plant.cfg.speed.speed_mps
    dv = (ts.observation["speed"][0] - ts.observation["speed_set"][0]) / 2.0   # reward: 0.1 at 2 m/s off
    lateral = tasks.lane_keeping.reward(ts.observation["e_y"][0], ts.observation["e_psi"][0])
    assert ts.reward == pytest.approx(lateral * 10.0 ** (-dv * dv), rel=1e-12)
    env.step([0.0, 50.0])
    assert env.physics.accel_command() == ACCEL_RANGE_MPS2[1]   # clipped to the spec
    with pytest.raises(InputError, match="acceleration command must be finite"):
        env.step([0.0, np.nan])
    with pytest.raises(InputError, match=r"acceleration command .*got shape \(1,\)"):
        env.step([0.0])
    plain = tasks.load("lane_keeping", "map2", task_kwargs={"time_limit": 0.1})
    assert plain.action_spec().shape == (1,) and plain.physics.accel_command() is None


def test_normalised_longitudinal_actions_scale_to_the_braking_and_acceleration_limits():
    env = _env("map2_normalised")
    spec = env.action_spec()
    assert spec.name == "steer_normalised\taccel_normalised"
    np.testing.assert_array_equal(spec.minimum, [-1, -1])
    np.testing.assert_array_equal(spec.maximum, [1, 1])
    env.reset()
    lo, hi = ACCEL_RANGE_MPS2
    for a, want in ((0.5, 0.5 * hi), (-0.5, 0.5 * lo), (-3.0, lo), (0.0, 0.0)):
        env.step([0.1, a])
        assert env.physics.accel_command() == want
        assert env.physics.steer_command() == pytest.approx(0.1 * env.physics.plant.max_steer_rad)


def test_braking_to_a_stop_ends_the_episode():
    env = _env(plant="realistic", time_limit=5.0)
    env.reset()
    ts = env.step([0.0, ACCEL_RANGE_MPS2[0]])
    while not ts.last():
        ts = env.step([0.0, ACCEL_RANGE_MPS2[0]])
    assert ts.discount == 0.0 and env.physics.termination_reason == "stopped"
    assert env.physics.plant.time_s < 2.5           # 13.9 m/s at up to 8 m/s^2 (the tyres' limit on this road)


def test_longitudinal_dm_control_episode_matches_the_lean_runner():
    cfg = _curves()
    ctl = SpeedTracking(make_controller("lqr-ff", plant=cfg), cfg)
    env = tasks.load("lane_keeping", "map1", task_kwargs={"time_limit": 3.0, "longitudinal_control": True,
                                                         "plant": cfg})
    ph = env.physics
    ts = env.reset()
    ctl.reset(ph.plant.road)
    rows = [ph.signals()]
    while not ts.last():
        sig = ph.signals()
        ts = env.step([ctl.step(sig), ctl.accel_cmd_mps2(sig)])
        rows.append(ph.signals())
    tr = rollout(ctl, road=ph.plant.road, plant=cfg, duration_s=3.0, record_qpos=False)
    np.testing.assert_allclose(np.array(rows)[:len(tr), :S.TIME], tr.obs[:, :S.TIME], atol=1e-12)
    assert np.isfinite(tr.accel_cmd_mps2).all() and np.ptp(tr.signal("speed")) > 0.1


def test_gymnasium_wrapper_takes_the_acceleration_command():
    from neurodob.tasks.gym_env import LaneKeepingGymEnv

    env = LaneKeepingGymEnv("map2", task_kwargs={"time_limit": 0.5, "longitudinal_control": True})
    assert env.action_space.shape == (2,) and env.action_space.low[1] == ACCEL_RANGE_MPS2[0]
    obs, _ = env.reset(seed=1)
    assert obs.shape == (10,) and env.observation_space.contains(obs)
    v0 = obs[4]
    for _ in range(50):
        obs, _, terminated, _, _ = env.step(np.array([0.0, -2.0]))
    assert obs[4] - v0 == pytest.approx(-1.0, rel=0.05) and not terminated


def test_evaluate_lets_the_speed_tracker_command_the_acceleration(capsys):
    import json

    from neurodob.cli import main

    args = ["evaluate", "--road", "map1", "--controller", "lqr-ff", "--speed-profile", "curves", "--lat-accel-limit",
            "2.0", "--duration", "30", "--json"]
    assert main(args + ["--speed-tracking"]) == 0
    res = json.loads(capsys.readouterr().out)
    assert res["controller"] == "lqr-ff+speed" and res["termination"] == "time_limit"
    assert res["max_abs_speed_error_mps"] < 0.06 and res["rmse_e_y_m"] < 0.02
    assert main(args) == 0                                   # the plant's own speed hold, measured the same way
    hold = json.loads(capsys.readouterr().out)
    assert hold["controller"] == "lqr-ff" and hold["max_abs_speed_error_mps"] < 0.06
