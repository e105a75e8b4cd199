"""The dm_control lane-keeping suite: dm_env conformance and suite-wide invariants (as
``dm_control/suite/suite_test.py``), bad input, termination, and agreement with the lean runner."""
from __future__ import annotations

import math
import unittest

import dm_env
import numpy as np
import pytest
from dm_env import test_utils

from neurodob import tasks
from neurodob import signals as S
from neurodob.errors import InputError
from neurodob.controllers.lqr import design_lqr
from neurodob.vehicle.bicycle import BicycleModel
from neurodob.vehicle.plant import PlantDivergence
from neurodob.sim.rollout import rollout
from neurodob.sim.termination import Termination
from neurodob.tasks import lane_keeping

TASK_IDS = [f"{d}/{t}" for d, t in tasks.ALL_TASKS]
SHORT = 0.1  # [s] time limit of the conformance episodes: 10 control steps


def _load(domain, task, time_limit=SHORT, random=0, **kw):
    return tasks.load(domain, task, task_kwargs={"time_limit": time_limit, "random": random, **kw})


class MinimalLQR:
    """u = -K x on the error state; stands in for neurodob.controllers in these tests."""

    name = "lqr"

    def __init__(self, cfg):
        self.K = design_lqr(BicycleModel.from_plant(cfg)).ravel()

    def reset(self, road=None, seed=None):
        pass

    def step(self, obs):
        return -float(self.K @ obs[S.ERROR_STATE])


# ----------------------------------------------------------------------------- dm_env conformance
def _conformance_case(domain, task, suffix="", **kw):
    def make_object_under_test(self):
        return _load(domain, task, **kw)

    name = "TestConformance_" + task + (suffix or ("_longitudinal" if kw else ""))
    return type(name, (test_utils.EnvironmentTestMixin, unittest.TestCase),
                {"make_object_under_test": make_object_under_test, "__doc__": f"dm_env API of {domain}/{task} {kw}"})


for _d, _t in tasks.ALL_TASKS:
    _case = _conformance_case(_d, _t)
    globals()[_case.__name__] = _case
# the 2-D action of longitudinal control, in radians and normalised, on a flat and a 3-D road
for _t in ("map2", "map2_normalised", "hilly", "random_road"):
    _case = _conformance_case("lane_keeping", _t, longitudinal_control=True)
    globals()[_case.__name__] = _case
# observations through the production sensors, with the preview controller's window (a new road per episode too)
for _t in ("map2", "random_road"):
    _case = _conformance_case("lane_keeping", _t, "_sensors_window", sensors="production", preview_window_steps=30)
    globals()[_case.__name__] = _case
del _d, _t, _case


# ---------------------------------------------------------------------------------- the registry
def test_registry_lists_the_issue_tasks_with_tags():
    names = set(tasks.TASKS_BY_DOMAIN["lane_keeping"])
    assert {"map1", "map2", "map3", "random_road", "low_friction", "crosswind",
            "map2_30kmh", "map2_50kmh", "map2_80kmh"} <= names
    assert set(tasks.PAPER) == {("lane_keeping", m) for m in ("map1", "map2", "map3")}
    assert set(tasks.BENCHMARKING) == {("lane_keeping", f"{t}_normalised")
                                       for t in ("map1", "map2", "map3", "low_friction", "crosswind")}
    assert ("lane_keeping", "random_road") in tasks.GENERALISATION
    assert all(t in tasks.ALL_TASKS for tag in tasks.ALL_TAGS for t in tasks.TASKS_BY_TAG[tag])


def test_unknown_domain_error_lists_domains_and_tasks():
    with pytest.raises(InputError, match=r"unknown domain 'cartpole'.*lane_keeping: map1, map2"):
        tasks.load("cartpole", "swingup")


def test_unknown_task_error_lists_tasks():
    with pytest.raises(InputError, match=r"unknown task 'map9'.*map1.*random_road.*map2_80kmh"):
        tasks.load("lane_keeping", "map9")


# ------------------------------------------------------------------------------ suite invariants
@pytest.mark.parametrize("domain,task", tasks.ALL_TASKS, ids=TASK_IDS)
def test_task_invariants(domain, task):
    """Named elements, >= 2 cameras, bounded action spec, finite observations matching the spec,
    reward and discount in [0, 1], observations not sharing memory; same seed -> same trajectory."""
    env = _load(domain, task, time_limit=0.3, random=7, initial_offset_m=0.2, initial_heading_rad=0.02)
    model = env.physics.model
    for obj, size in [("body", "nbody"), ("joint", "njnt"), ("geom", "ngeom"), ("site", "nsite"),
                      ("camera", "ncam"), ("light", "nlight"), ("mesh", "nmesh"), ("texture", "ntex"),
                      ("material", "nmat"), ("actuator", "nu"), ("sensor", "nsensor")]:
        for i in range(getattr(model, size)):
            assert model.id2name(i, obj), f"unnamed {obj} {i} in {task}"
    assert {"chase", "top"} <= {model.id2name(i, "camera") for i in range(model.ncam)}
    a_spec = env.action_spec()
    assert a_spec.shape == (1,) and a_spec.minimum[0] < 0 < a_spec.maximum[0]
    obs_spec = env.observation_spec()
    assert tuple(obs_spec) == lane_keeping.OBS_KEYS

    rng = np.random.default_rng(0)
    actions = rng.uniform(a_spec.minimum, a_spec.maximum, size=(30, 1)) * 0.05

    def run(e):
        ts = e.reset()
        out = [np.concatenate(list(ts.observation.values()))]
        prev = ts.observation
        for a in actions:
            ts = e.step(a)
            for k, spec in obs_spec.items():
                spec.validate(ts.observation[k])
                assert np.all(np.isfinite(ts.observation[k])), k
                assert not np.shares_memory(ts.observation[k], prev[k])
            assert 0.0 <= ts.reward <= 1.0
            assert 0.0 <= ts.discount <= 1.0
            out.append(np.concatenate(list(ts.observation.values())))
            prev = ts.observation
            if ts.last():
                break
        return np.array(out)

    first = run(env)
    again = run(_load(domain, task, time_limit=0.3, random=7, initial_offset_m=0.2, initial_heading_rad=0.02))
    np.testing.assert_array_equal(first, again)
    assert len(first) == 31  # 30 steps, the last one LAST by the time limit


def test_random_road_draws_a_new_road_each_episode_and_keeps_the_specs():
    env = _load("lane_keeping", "random_road", time_limit=0.05, random=3)
    env.reset()
    road_a = env.physics.road()
    spec_a = env.action_spec(), env.observation_spec()
    env.reset()
    road_b = env.physics.road()
    assert road_a.spec != road_b.spec
    assert (env.action_spec(), env.observation_spec()) == spec_a
    # the physics' model is the new plant's, road visuals included
    assert env.physics.model.ptr is env.physics.plant.model


def test_variants_configure_the_plant():
    lf = _load("lane_keeping", "low_friction")
    lf.reset()
    np.testing.assert_allclose(lf.physics.plant.tyres.mu, 0.4)
    for kmh in (30, 50, 80):
        e = _load("lane_keeping", f"map2_{kmh}kmh", time_limit=None)
        ts = e.reset()
        assert ts.observation["speed"][0] == pytest.approx(kmh / 3.6)
        # time limit from road length and speed
        assert e._step_limit * 0.01 == pytest.approx(e.physics.road().length_m / (kmh / 3.6))
    cw = tasks.load("lane_keeping", "crosswind", task_kwargs={"random": 1})
    cw.reset()
    assert max(abs(cw.physics.plant.wind.force_at(t)) for t in np.arange(0.0, 60.0, 0.1)) > 1000.0


# ---------------------------------------------------------------------------------- bad input
def test_non_finite_action_raises_before_the_physics():
    env = _load("lane_keeping", "map2")
    env.reset()
    qpos = env.physics.data.qpos.copy()
    for bad in (np.nan, np.inf, -np.inf):
        with pytest.raises(InputError, match="finite"):
            env.step([bad])
    np.testing.assert_array_equal(env.physics.data.qpos, qpos)
    with pytest.raises(InputError, match="one road-wheel angle"):
        env.step([0.0, 0.1])


def test_out_of_spec_action_is_clipped_to_the_actuator_range():
    env = _load("lane_keeping", "map2")
    env.reset()
    lim = env.action_spec().maximum[0]
    env.step([10.0])
    assert env.physics.steer_command() == lim
    env.step([-10.0])
    assert env.physics.steer_command() == -lim


def test_physics_divergence_ends_the_episode_with_a_reason(monkeypatch):
    env = _load("lane_keeping", "map2", time_limit=1.0)
    ts = env.reset()

    def diverge(u):
        raise PlantDivergence("physics diverged at t = 0.01 s (test)")

    monkeypatch.setattr(env.physics.plant, "step", diverge)
    ts = env.step([0.0])
    assert ts.last() and ts.discount == 0.0 and ts.reward == 0.0
    assert env.physics.termination_reason is Termination.DIVERGED == "diverged"
    assert env.physics.termination_detail == "physics diverged at t = 0.01 s (test)"
    env.reset()
    assert env.physics.termination_reason is None and env.physics.termination_detail is None
    assert all(np.isfinite(v).all() for v in ts.observation.values())


def test_leaving_the_lane_ends_the_episode_with_discount_zero():
    env = _load("lane_keeping", "map2", time_limit=10.0)
    env.reset()
    limit = env.physics.lane_limit_m()
    assert limit == pytest.approx(3.5 / 2 - 0.85)   # lane half width minus the body's half width
    ts = env.reset()
    while not ts.last():
        ts = env.step([0.3])
    assert ts.discount == 0.0 and env.physics.termination_reason is Termination.LEFT_LANE
    assert abs(ts.observation["e_y"][0]) > limit


def test_reward_is_one_on_the_centreline_and_a_tenth_at_the_scales():
    assert lane_keeping.reward(0.0, 0.0) == 1.0
    assert lane_keeping.reward(0.5, 0.0) == pytest.approx(0.1) == lane_keeping.reward(-0.5, 0.0)
    assert lane_keeping.reward(0.0, -0.1) == pytest.approx(0.1)
    assert lane_keeping.reward(0.5, 0.1) == pytest.approx(0.01)
    env = _load("lane_keeping", "map2", time_limit=1.0, initial_offset_m=0.3)
    ts = env.reset()
    while not ts.last():  # the task's reward is that function of the physics' errors
        ts = env.step([0.01])
        assert ts.reward == lane_keeping.reward(env.physics.lateral_error(), env.physics.heading_error())
    assert ts.reward < 0.999


# ------------------------------------------------------------------- same physics as the runner
def test_dm_control_episode_matches_the_lean_runner():
    env = _load("lane_keeping", "map1", time_limit=3.0)
    ctl = MinimalLQR(env.physics.plant.cfg)
    ts = env.reset()
    ph = env.physics
    rows = [ph.signals()]
    while not ts.last():
        ts = env.step([ctl.step(ph.signals())])
        rows.append(ph.signals())
    rows = np.array(rows)
    tr = rollout(ctl, road=env.physics.plant.road, plant=env.physics.plant.cfg, duration_s=3.0)
    n = len(tr)
    np.testing.assert_allclose(rows[:n, :S.TIME], tr.obs[:, :S.TIME], atol=1e-12)
    assert np.abs(tr.e_y_m).max() > 1e-4  # the comparison is not trivially zero
    # the named accessors read the same state
    assert ph.speed() == pytest.approx(ph.plant.body_velocity()[0])
    assert ph.yaw_rate() == ts.observation["yaw_rate"][0]
    assert ph.lateral_error() == ts.observation["e_y"][0]
    assert ph.tyre_forces().shape == (4, 3) and ph.slip_angles().shape == (4,)
    assert np.all(ph.tyre_forces()[:, 2] > 1000.0)


# ---------------------------------------------------------------------------------------- gym
def test_gymnasium_wrapper():
    import gymnasium  # noqa: F401 - in the test extra: the adapter is tested on every run, never skipped
    from neurodob.tasks.gym_env import LaneKeepingGymEnv

    env = LaneKeepingGymEnv("map2", task_kwargs={"time_limit": 0.2})
    obs, info = env.reset(seed=5)
    assert env.observation_space.contains(obs) and obs.shape == (9,)
    assert env.action_space.shape == (1,) and env.action_space.high[0] == pytest.approx(0.6)
    traj = [obs]
    done = False
    while not done:
        obs, reward, terminated, truncated, info = env.step(np.array([0.01]))
        assert 0.0 <= reward <= 1.0 and env.observation_space.contains(obs)
        traj.append(obs)
        done = terminated or truncated
    assert truncated and not terminated and len(traj) == 21
    obs2, _ = env.reset(seed=5)
    np.testing.assert_array_equal(obs2, traj[0])
    assert math.isfinite(info["time_s"]) and info["signals"].shape == (S.N_OBS,)


# ------------------------------------------------------- dm_control suite_test-style contracts, every task
@pytest.mark.parametrize("domain,task", tasks.ALL_TASKS, ids=TASK_IDS)
def test_task_supports_environment_kwargs(domain, task):
    env = tasks.load(domain, task, task_kwargs={"time_limit": SHORT, "random": 0},
                     environment_kwargs={"flat_observation": True})
    assert set(env.observation_spec()) == {"observations"}
    ts = env.reset()
    assert ts.observation["observations"].shape == (len(lane_keeping.OBS_KEYS),)


@pytest.mark.parametrize("domain,task", tasks.ALL_TASKS, ids=TASK_IDS)
def test_task_refuses_an_unknown_keyword_naming_what_it_takes(domain, task):
    with pytest.raises(InputError, match=r"unknown task_kwargs \['colour'\]; allowed: .*'initial_offset_m'.*'plant'"):
        tasks.load(domain, task, task_kwargs={"colour": "red"})


def test_the_keyword_check_sees_through_var_keyword_factories():
    """Every factory passes **task_kwargs to the Task: the check takes its parameters from the Task."""
    assert all(any(p.kind is p.VAR_KEYWORD for p in __import__("inspect").signature(lane_keeping.SUITE[t]).parameters.values())
               for _, t in tasks.ALL_TASKS)
    assert "road_params" not in lane_keeping.TASK_PARAMETERS   # random_road's own
    with pytest.raises(InputError, match="road_params"):
        tasks.load("lane_keeping", "map2", task_kwargs={"road_params": lane_keeping.RANDOM_ROAD})
    env = tasks.load("lane_keeping", "map2", task_kwargs={"time_limit": SHORT, "preview_s": 0.5, "random": 0})
    assert env.reset().observation["curvature_preview"].shape == (1,)


@pytest.mark.parametrize("domain,task", tasks.ALL_TASKS, ids=TASK_IDS)
def test_randomised_start_differs_across_seeds_and_repeats_with_one(domain, task):
    """dm_control's test_initial_state_is_randomized: the benchmarking tasks randomise their start by
    default; the others when asked (``initial_offset_m``; the paper's runs start on the centreline)."""
    kw = {} if (domain, task) in tasks.BENCHMARKING else {"initial_offset_m": 0.2, "initial_heading_rad": 0.02}

    def first_obs(seed, env=None):
        env = env or tasks.load(domain, task, task_kwargs={"time_limit": SHORT, "random": seed, **kw})
        return np.concatenate(list(env.reset().observation.values())), env

    a, env = first_obs(42)
    b, _ = first_obs(42, env)            # the next episode of the same task: a new draw
    c, _ = first_obs(42)                 # the same seed from the start: the same draw
    d, _ = first_obs(43)
    assert not np.array_equal(a, b) and not np.array_equal(a, d)
    np.testing.assert_array_equal(a, c)


@pytest.mark.parametrize("domain,task", tasks.ALL_TASKS, ids=TASK_IDS)
def test_normalised_actions_scale_to_the_steering_range(domain, task):
    normalised = (domain, task) in tasks.BENCHMARKING
    kw = {} if normalised else {"normalised_action": True}
    env = tasks.load(domain, task, task_kwargs={"time_limit": SHORT, "random": 0, **kw})
    spec = env.action_spec()
    assert (spec.minimum[0], spec.maximum[0], spec.name) == (-1.0, 1.0, "steer_normalised")
    lim = env.physics.plant.max_steer_rad
    env.reset()
    for a, want in ((0.5, 0.5 * lim), (-1.0, -lim), (3.0, lim), (-0.25, -0.25 * lim)):
        env.step([a])
        assert env.physics.steer_command() == want
    with pytest.raises(InputError, match=r"normalised steering command in \[-1, 1\]\) must be finite"):
        env.step([np.nan])
    # without the option the same task takes road-wheel angles [rad]
    if not normalised:
        rad = tasks.load(domain, task, task_kwargs={"time_limit": SHORT, "random": 0}).action_spec()
        assert rad.name == "steer_rad" and rad.maximum[0] == lim


def test_a_normalised_task_is_its_radian_twin_with_scaled_actions_and_a_random_start():
    kw = {"time_limit": 0.5, "random": 9}
    norm = tasks.load("lane_keeping", "crosswind_normalised", task_kwargs=kw)
    twin = tasks.load("lane_keeping", "crosswind", task_kwargs={**kw, **lane_keeping.BENCHMARK_START})
    lim = twin.physics.plant.max_steer_rad
    a, b = norm.reset(), twin.reset()
    while not a.last():
        for k in a.observation:
            np.testing.assert_array_equal(a.observation[k], b.observation[k])
        a, b = norm.step([0.1]), twin.step([0.1 * lim])
    assert b.last() and a.reward == b.reward
    with pytest.raises(InputError, match="normalised_action is fixed"):
        tasks.load("lane_keeping", "map2_normalised", task_kwargs={"normalised_action": False})


def test_benchmarking_tag_marks_exactly_the_tasks_with_unit_actions():
    for domain, task in tasks.ALL_TASKS:
        spec = tasks.load(domain, task, task_kwargs={"time_limit": SHORT}).action_spec()
        unit = (spec.minimum[0], spec.maximum[0]) == (-1.0, 1.0)
        assert unit == ((domain, task) in tasks.BENCHMARKING), task


def test_initialize_episode_delegates_to_the_base_task(monkeypatch):
    from dm_control.suite import base

    calls = []
    original = base.Task.initialize_episode
    monkeypatch.setattr(base.Task, "initialize_episode", lambda self, ph: calls.append(ph) or original(self, ph))
    env = _load("lane_keeping", "map2")
    env.reset()
    env.reset()
    assert calls == [env.physics, env.physics]


@pytest.mark.parametrize("share_model", [False, True], ids=["copied-model", "shared-model"])
def test_physics_copy_branches_an_episode(share_model):
    """Copied mid-episode (gusts, actuator delay and lag, tyre relaxation all live), the copy and the
    original step independently and agree to the last bit under the same actions."""
    env = tasks.load("lane_keeping", "crosswind", task_kwargs={"random": 3, "time_limit": 5.0})
    env.reset()
    ph = env.physics
    for k in range(120):
        env.step([0.02 * math.sin(0.1 * k)])
    twin = ph.copy(share_model=share_model)
    assert (twin.model.ptr is ph.model.ptr) == share_model and twin.data.ptr is not ph.data.ptr
    np.testing.assert_array_equal(twin.signals(), ph.signals())
    assert twin.steer_command() == ph.steer_command()

    def drive(physics, actions):
        rows = []
        for a in actions:
            physics.set_steering(a)
            physics.step(physics.plant.n_substeps)
            rows.append(physics.signals())
        return np.array(rows)

    actions = 0.03 * np.cos(0.07 * np.arange(200))
    branch = drive(twin, actions)
    before = ph.signals()
    drive(twin, -actions)                          # the copy wanders off ...
    np.testing.assert_array_equal(ph.signals(), before)   # ... the original has not moved
    main = drive(ph, actions)
    np.testing.assert_array_equal(main, branch)
    assert np.abs(main[:, S.E_Y]).max() > 0.05 and np.abs(ph.plant.wind.force_n) >= 0.0


# ------------------------------------------------------------------------------ the sensors option
def _drive(env, steps, ctl=None):
    """Observation vectors (flat, task order), rewards and true signals of ``steps`` LQR-driven steps."""
    ctl = ctl or MinimalLQR(env.physics.plant.cfg)
    ts = env.reset()
    obs, rew, truth = [env.task.observation_vector(env.physics)], [], [env.physics.signals()]
    for _ in range(steps):
        if ts.last():
            break
        ts = env.step([ctl.step(env.task.signals_seen(env.physics))])
        obs.append(np.concatenate(list(ts.observation.values())))
        rew.append(ts.reward)
        truth.append(env.physics.signals())
    return np.array(obs), np.array(rew), np.array(truth)


def test_ideal_sensors_are_the_default_and_change_nothing():
    a = _load("lane_keeping", "crosswind", time_limit=2.0, random=4)
    b = _load("lane_keeping", "crosswind", time_limit=2.0, random=4, sensors="ideal")
    assert a.task.sensor_config.name == b.task.sensor_config.name == "ideal"
    for x, y in zip(_drive(a, 200), _drive(b, 200)):
        np.testing.assert_array_equal(x, y)
    assert a.task.sensors is None and b.task.sensors is None   # no sensor model runs under ideal


def test_production_sensors_give_the_observation_what_the_sensors_report():
    """Each observation is the output of a Sensors of the profile seeded from the episode seed and fed the
    true signals once per step; the reward and the termination stay on the true state."""
    from neurodob.sensing import Sensors, load_sensors
    from neurodob.vehicle.bicycle import BicycleModel

    env = _load("lane_keeping", "map2", time_limit=8.0, random=11, sensors="production")
    obs, rew, truth = _drive(env, 800)
    ph = env.physics
    ref = Sensors(load_sensors("production"), BicycleModel.from_plant(ph.plant.cfg), 0.01, ph.preview_m())
    ref.reset(np.random.SeedSequence(env.task.episode_seed).spawn(1)[0], truth[0],
              ph.plant.tracker.curvature_ahead)
    seen = np.array([ref.step(t).copy() for t in truth])
    idx = [S.OBS_INDEX[k] for k in lane_keeping.OBS_KEYS]
    np.testing.assert_array_equal(obs, seen[:, idx])
    np.testing.assert_array_equal(rew, [lane_keeping.reward(t[S.E_Y], t[S.E_PSI]) for t in truth[1:]])
    # the Kalman estimate of e_y is off the truth, by less than the camera's own 3 cm noise
    err = obs[:, 0] - truth[:, S.E_Y]
    assert 1e-4 < np.sqrt(np.mean(err ** 2)) < 0.03
    # asking for the observation again (as dm_control does for the spec) does not step the sensors
    before = env.task.observation_vector(ph)
    env.observation_spec()
    np.testing.assert_array_equal(env.task.observation_vector(ph), before)


def test_sensor_noise_follows_the_seed():
    def first_e_y(seed):
        env = _load("lane_keeping", "map2", time_limit=1.0, random=seed, sensors="degraded")
        return _drive(env, 100)[0][:, 0]

    np.testing.assert_array_equal(first_e_y(5), first_e_y(5))
    assert not np.array_equal(first_e_y(5), first_e_y(6))


@pytest.mark.parametrize("bad,match", [("foggy", "foggy"), (3, "sensors must be a profile name")],
                         ids=["unknown-name", "not-a-name"])
def test_bad_sensor_option_is_one_line(bad, match):
    from neurodob.errors import NeurodobError

    with pytest.raises(NeurodobError, match=match) as info:
        _load("lane_keeping", "map2", sensors=bad)
    assert "\n" not in str(info.value)


# --------------------------------------------------------------------- the preview controller's window
def test_curvature_window_is_what_the_preview_controller_reads():
    from neurodob.controllers import make_controller

    env = _load("lane_keeping", "map1", time_limit=20.0, random=0, preview_window_steps=30)
    ctl = make_controller("preview", plant=env.physics.plant.cfg)
    assert tuple(env.observation_spec())[-1] == "curvature_window"
    assert env.observation_spec()["curvature_window"].shape == (30,)
    ts = env.reset()
    ctl.reset(env.physics.road(), 0)
    K, Kp = ctl.gains_at(env.physics.speed())
    peak = 0.0
    while not ts.last():
        sig = env.physics.signals()
        w = ts.observation["curvature_window"]
        np.testing.assert_array_equal(w, ctl.previewed_curvature(sig[S.S]))
        # so the preview law is a function of the observation alone
        x = np.array([ts.observation[k][0] for k in ("e_y", "e_y_dot", "e_psi", "e_psi_dot")])
        u = ctl.step(sig)
        assert u == pytest.approx(-float(K @ x) - float(Kp @ w), abs=1e-12)
        peak = max(peak, np.abs(w).max())
        ts = env.step([u])
    assert peak == pytest.approx(0.028, abs=0.002)   # map1's sharpest curve is in the window
    gym_env = __import__("neurodob.tasks.gym_env", fromlist=["x"]).LaneKeepingGymEnv(
        "map2", task_kwargs={"time_limit": 0.1, "preview_window_steps": 20})
    assert gym_env.observation_space.shape == (9 + 20,)


@pytest.mark.parametrize("bad", [-1, 2001, 2.5, True], ids=["negative", "too-long", "float", "bool"])
def test_bad_preview_window_is_one_line(bad):
    with pytest.raises(InputError, match=r"preview_window_steps = .* allowed an integer in \[0, 2000\]"):
        _load("lane_keeping", "map2", preview_window_steps=bad)


# ---------------------------------------------------------------------------- seeds and determinism
@pytest.mark.parametrize("domain,task", tasks.ALL_TASKS, ids=TASK_IDS)
def test_deterministic_tasks_say_so_and_ignore_the_seed(domain, task):
    """``task.deterministic`` (and the ``deterministic`` tag, for the default options): no draw changes the
    episode, so two seeds give one run; every other task differs across seeds."""
    t_s = 15.0 if "crosswind" in task else 0.5   # long enough for the first gust (8 s apart on average)

    def run(seed, **kw):
        env = _load(domain, task, time_limit=t_s, random=seed, **kw)
        obs, rew, _ = _drive(env, int(round(t_s / 0.01)))
        return env.task.deterministic, np.concatenate([obs.ravel(), rew])

    det, a = run(1)
    assert det == ((domain, task) in tasks.DETERMINISTIC)
    _, b = run(2)
    assert np.array_equal(a, b) == det
    if det:   # a random start is one keyword away
        det_r, c = run(1, random_start=True)
        assert not det_r and not np.array_equal(c, a)
        assert not run(1, sensors="production")[0]


# ----------------------------------------------------------------------------- run_episode / policy
def test_run_episode_is_the_hand_driven_episode():
    """tasks.run_episode(env, controller, seed) handles the road, the signals and the action scale: its
    numbers are those of the explicit loop (neurodob suite's episode)."""
    from neurodob.controllers import make_controller

    for task in ("map2_normalised", "crosswind"):
        env = tasks.load("lane_keeping", task, task_kwargs={"random": 17, "time_limit": 3.0})
        ctl = make_controller("lqr-ff", plant=env.physics.plant.cfg)
        got = tasks.run_episode(env, ctl, seed=17)

        env2 = tasks.load("lane_keeping", task, task_kwargs={"random": 17, "time_limit": 3.0})
        scale = 1.0 / env2.physics.plant.max_steer_rad if task.endswith("_normalised") else 1.0
        ts = env2.reset()
        ctl.reset(env2.physics.road(), 17)
        ret, sq, n = 0.0, 0.0, 0
        while not ts.last():
            ts = env2.step([ctl.step(env2.physics.signals()) * scale])
            ret += ts.reward
            sq += env2.physics.lateral_error() ** 2
            n += 1
        assert got == {"return": ret, "rmse_e_y_m": math.sqrt(sq / n), "steps": n, "termination": "time_limit",
                       "lane_departures": 0, "discount": 1.0}
        assert n == 300 and 290.0 < ret <= 300.0
    # seed None continues the task's stream and hands the controller the seed the task drew
    seen = []

    class Spy(MinimalLQR):
        def reset(self, road=None, seed=None):
            seen.append((road.name, seed))

    env = tasks.load("lane_keeping", "map2", task_kwargs={"random": 3, "time_limit": 0.2})
    tasks.run_episode(env, Spy(env.physics.plant.cfg))
    assert seen == [("map2", env.task.episode_seed)]


def test_controller_policy_feeds_the_sensors_output_and_attaches_them():
    from neurodob.controllers import make_controller

    env = tasks.load("lane_keeping", "map2", task_kwargs={"random": 2, "time_limit": 1.0, "sensors": "production"})
    inner = make_controller("lqr", plant=env.physics.plant.cfg)
    reads, attached = [], []

    class Recorder:
        name = "recorder"

        def attach_sensors(self, sensors):
            attached.append(sensors)

        def reset(self, road=None, seed=None):
            inner.reset(road, seed)

        def step(self, obs):
            reads.append(obs.copy())
            return inner.step(obs)

    ts = env.reset()
    policy = tasks.ControllerPolicy(env, Recorder())
    policy.reset(2)
    truth = []
    while not ts.last():
        truth.append(env.physics.signals())
        ts = env.step(policy(ts))
    assert attached == [env.task.sensors]
    reads, truth = np.array(reads), np.array(truth)
    assert not np.array_equal(reads[:, S.E_Y], truth[:, S.E_Y])           # the controller reads the sensors
    np.testing.assert_array_equal(reads[:, S.S], truth[:, S.S])            # which leave the arc length true


def test_controller_policy_refuses_a_lateral_controller_on_a_longitudinal_task():
    env = _load("lane_keeping", "map2", longitudinal_control=True)
    with pytest.raises(InputError, match="commands no acceleration"):
        tasks.ControllerPolicy(env, MinimalLQR(env.physics.plant.cfg))


@pytest.mark.parametrize("task,kw,steer", [
    ("map2_normalised", {"time_limit": 1.0}, 0.0),                               # truncated by the time limit
    ("map2", {"time_limit": 10.0}, 0.3),                                         # terminated: left the lane
    ("hilly", {"time_limit": 1.0, "longitudinal_control": True, "preview_window_steps": 4}, 0.01),
], ids=["time-limit", "left-lane", "longitudinal-window"])
def test_gym_step_is_the_dm_control_step(task, kw, steer):
    """The adapter steps the task's hooks itself (no observation dict): the same numbers as dm_control's step."""
    from neurodob.tasks.gym_env import LaneKeepingGymEnv

    g = LaneKeepingGymEnv(task, task_kwargs=kw)
    d = tasks.load("lane_keeping", task, task_kwargs=kw)
    obs, _ = g.reset(seed=8)
    d.task._random = np.random.RandomState(8)
    ts = d.reset()
    np.testing.assert_array_equal(obs, np.concatenate(list(ts.observation.values())))
    a = np.array([steer, 0.2] if kw.get("longitudinal_control") else [steer])
    done = False
    while not done:
        obs, r, term, trunc, info = g.step(a)
        ts = d.step(a)
        np.testing.assert_array_equal(obs, np.concatenate(list(ts.observation.values())))
        assert (r, term, trunc, info["discount"]) == (ts.reward, ts.last() and ts.discount == 0.0,
                                                      ts.last() and ts.discount == 1.0, ts.discount)
        done = term or trunc
    assert ts.last()
    assert g.dm_env.physics.termination_reason == d.physics.termination_reason
    assert (term, g.dm_env.physics.termination_reason) == ((True, "left_lane") if steer == 0.3 else (False, None))
