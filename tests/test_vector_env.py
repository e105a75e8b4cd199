"""The vector env: N cars in one process equal N single Gymnasium envs, bit for bit, autoreset included."""
from __future__ import annotations

import gymnasium  # noqa: F401 - in the test extra: never skipped
import numpy as np
import pytest

from neurodob import signals as S
from neurodob.errors import InputError
from neurodob.tasks.gym_env import LaneKeepingGymEnv
from neurodob.tasks.vector_env import LaneKeepingVectorEnv


def _policy(obs: np.ndarray, k: int, i: int, scale: float, accel: bool = False) -> np.ndarray:
    """A feedback law with a per-car, per-step wobble (so the cars' actions differ) [task units]; with
    ``accel`` a second entry, an acceleration command of +-0.3 [m/s^2]."""
    u = (-0.3 * obs[0] - 1.2 * obs[2] + 0.02 * np.sin(0.05 * k + i)) * scale
    return np.array([u, 0.3 * np.sin(0.1 * k)] if accel else [u])


CASES = [
    pytest.param("crosswind_normalised", {"time_limit": 1.5}, id="gusts-random-start-normalised"),
    pytest.param("random_road", {"time_limit": 1.0}, id="a-new-road-per-episode"),
    pytest.param("map2", {"time_limit": 1.2, "sensors": "production", "preview_window_steps": 5,
                          "random_start": True}, id="sensors-and-window"),
    pytest.param("hilly", {"time_limit": 1.0, "longitudinal_control": True, "random_start": True},
                 id="3d-road-acceleration-command"),
]


@pytest.mark.parametrize("task,kw", CASES)
def test_vector_env_equals_single_envs_with_autoreset(task, kw):
    n, steps = 3, 330          # three episodes of at most 150 steps each: two autoresets per car
    seeds = [11, 12, 13]
    vec = LaneKeepingVectorEnv(task, num_envs=n, task_kwargs=kw)
    singles = [LaneKeepingGymEnv(task, task_kwargs=kw) for _ in range(n)]
    scale = 1.0 / 0.6 if task.endswith("_normalised") else 1.0
    assert vec.single_observation_space == singles[0].observation_space
    assert vec.single_action_space == singles[0].action_space
    assert vec.observation_space.shape == (n,) + singles[0].observation_space.shape
    accel = kw.get("longitudinal_control", False)
    assert vec.action_space.shape == (n, 2 if accel else 1)

    obs, _ = vec.reset(seed=seeds[0])           # car i: seed 11 + i
    ref = [env.reset(seed=s)[0] for env, s in zip(singles, seeds)]
    np.testing.assert_array_equal(obs, np.array(ref))
    done = [False] * n
    ends = 0
    for k in range(steps):
        actions = np.array([_policy(obs[i], k, i, scale, accel) for i in range(n)])
        obs, rew, term, trunc, _ = vec.step(actions)
        for i, env in enumerate(singles):
            if done[i]:                          # NEXT_STEP autoreset: the action is ignored
                o, r, te, tr = env.reset()[0], 0.0, False, False
            else:
                o, r, te, tr, _ = env.step(actions[i])
            np.testing.assert_array_equal(obs[i], o)
            assert (rew[i], term[i], trunc[i]) == (r, te, tr)
            done[i] = te or tr
            ends += done[i]
    assert ends >= 2 * n
    np.testing.assert_array_equal(vec.signals()[:, S.S], [env.dm_env.physics.signals()[S.S] for env in singles])


def test_per_car_seeds():
    vec = LaneKeepingVectorEnv("map2_normalised", num_envs=4, task_kwargs={"time_limit": 0.5})
    obs, _ = vec.reset(seed=3)
    assert len({row[0] for row in obs}) == 4          # four random starts (e_y)
    same, _ = vec.reset(seed=[7, 7, 7, 7])
    assert np.all(same == same[0])
    again, _ = vec.reset(seed=[3, 4, 5, 6])
    np.testing.assert_array_equal(again, obs)          # seed=3 is cars 3, 4, 5, 6
    nxt, _ = vec.reset()                               # no seed: the streams continue
    assert not np.array_equal(nxt, obs)
    with pytest.raises(InputError, match="3 seeds for 4 cars"):
        vec.reset(seed=[1, 2, 3])


def test_leaving_the_lane_terminates_and_the_next_step_resets():
    vec = LaneKeepingVectorEnv("map2", num_envs=2, task_kwargs={"time_limit": 10.0})
    first, _ = vec.reset(seed=0)
    steer = np.array([[0.3], [0.0]])                   # car 0 turns off the lane, car 1 drives straight on
    for k in range(400):
        obs, rew, term, trunc = vec.step_arrays(steer)
        if term[0]:
            break
    assert term[0] and not trunc[0] and not term[1]
    assert vec.termination_reasons()[0] == "left_lane" and abs(obs[0, 0]) > 0.9
    obs, rew, term, trunc = vec.step_arrays(steer)
    np.testing.assert_array_equal(obs[0], first[0])    # map2 is deterministic: the same first observation
    assert rew[0] == 0.0 and not term[0] and not trunc[0]
    assert vec.termination_reasons()[0] is None and rew[1] > 0.99


@pytest.mark.parametrize("bad", [0, -3, 2.0, True, 5000], ids=["zero", "negative", "float", "bool", "too-many"])
def test_bad_num_envs_is_one_line(bad):
    with pytest.raises(InputError, match=r"num_envs = .* allowed an integer in \[1, 4096\]"):
        LaneKeepingVectorEnv("map2", num_envs=bad)


def test_bad_action_shape_is_one_line():
    vec = LaneKeepingVectorEnv("map2", num_envs=2, task_kwargs={"time_limit": 0.1})
    vec.reset(seed=0)
    with pytest.raises(InputError, match=r"actions must have shape \(2, 1\)"):
        vec.step(np.zeros(3))
    vec.step(np.zeros(2))   # (N,) for a one-entry action is that shape


def test_measure_overhead_reports_both_costs_per_car_step():
    """The bench's measurement (no speed assert here: speed lives in the bench)."""
    from neurodob.tasks.vector_env import measure_overhead

    m = measure_overhead(num_envs=2, chunk_steps=2, repeats=1)
    assert m["num_envs"] == 2 and m["vector_us"] > 0.0 and m["plant_us"] > 0.0
    assert m["overhead_ratio"] == pytest.approx(m["vector_us"] / m["plant_us"], rel=1e-12)


def test_reset_mask_resets_only_the_masked_cars():
    vec = LaneKeepingVectorEnv("map2_normalised", num_envs=3, task_kwargs={"time_limit": 1.0})
    first, _ = vec.reset(seed=0)
    for _ in range(20):
        moved = vec.step_arrays(np.full((3, 1), 0.1))[0]
    obs, _ = vec.reset(seed=[None, 1, None], options={"reset_mask": [False, True, False]})
    np.testing.assert_array_equal(obs[[0, 2]], moved[[0, 2]])            # cars 0 and 2 drive on
    np.testing.assert_array_equal(obs[1], first[1])                       # car 1: seed 1 again, its first start


def test_controllers_drive_the_cars_as_run_episode_drives_one():
    """One neurodob controller per car (reset at each car's episode start, autoresets included): each car's
    first episode is tasks.run_episode of that seed, to the bit."""
    from neurodob import tasks
    from neurodob.controllers import make_controller

    kw = {"time_limit": 0.8}
    vec = LaneKeepingVectorEnv("crosswind_normalised", num_envs=2, task_kwargs=kw)
    cfg = vec.physics[0].plant.cfg
    policy = vec.controller_policy([make_controller("lqr-ff", plant=cfg) for _ in range(2)])
    vec.reset(seed=[21, 22])
    returns, resets = np.zeros(2), 0
    for _ in range(81):                                # 80 steps, then the autoreset of both cars
        obs, rew, term, trunc, _ = vec.step(policy())
        returns += rew
        resets += vec.episode_started().sum()
    assert resets == 2 and not term.any()
    for i, seed in enumerate((21, 22)):
        env = tasks.load("lane_keeping", "crosswind_normalised", task_kwargs=kw)
        ref = tasks.run_episode(env, make_controller("lqr-ff", plant=cfg), seed=seed)
        assert ref["steps"] == 80 and returns[i] == pytest.approx(ref["return"], abs=0.0)
    with pytest.raises(InputError, match="one per car"):
        vec.controller_policy([make_controller("lqr-ff", plant=cfg)])
