"""Gymnasium wrapper of the dm_control lane-keeping tasks (optional extra ``gym``).

Install the extra from a clone with ``pip install -e '.[gym]'`` (gymnasium >= 1.0). Then::

    from neurodob.tasks.gym_env import LaneKeepingGymEnv
    env = LaneKeepingGymEnv("map2", task_kwargs={"plant": "default"})
    obs, info = env.reset(seed=0)
    obs, reward, terminated, truncated, info = env.step(np.array([0.01]))  # road-wheel angle [rad]

Spaces: ``observation_space`` is a ``Box`` of shape (9,), float64, the task's observations in the
order of :data:`tasks.lane_keeping.OBS_KEYS` (e_y, e_y_dot, e_psi, e_psi_dot, speed, yaw_rate,
curvature, curvature_preview, steer_applied; with ``task_kwargs={"longitudinal_control": True}`` also
speed_set, shape (10,)); ``action_space`` a ``Box`` of the task's action spec: shape (1,) bounded by the
steering actuator's range, or with longitudinal control shape (2,), [road-wheel angle [rad],
acceleration command [m/s^2]] (:mod:`neurodob.tasks.lane_keeping`). ``terminated`` is True when the dm_env episode ends with discount 0 (the
car left its lane, or the physics diverged); ``truncated`` when it ends with discount 1 (time limit
or end of road). ``info`` holds ``termination`` (the reason, a :class:`neurodob.sim.termination.Termination`, or None), ``time_s``, ``discount`` and
``signals`` (the full :mod:`neurodob.signals` vector a neurodob controller reads: through the task's
``sensors`` when it has any, ``task.signals_seen``). Task options that add observations (``speed_set``,
``curvature_window`` of ``preview_window_steps``) lengthen the Box in the task's key order.

``reset(seed=s)`` reseeds the task's random state, so the same seed gives the same episode; without
a seed the episodes continue the task's own stream. ``render_mode="rgb_array"`` renders the
``chase`` camera (``render_camera`` to change it) at ``render_size`` (width, height).
"""
from __future__ import annotations

import numpy as np

try:
    import gymnasium as gym
    from gymnasium import spaces
except ImportError as exc:  # pragma: no cover - exercised only without the extra
    raise ImportError("neurodob.tasks.gym_env needs gymnasium: pip install -e '.[gym]' in the neurodob clone") from exc


class LaneKeepingGymEnv(gym.Env):
    """A ``tasks.load(domain, task_name, ...)`` environment behind the Gymnasium API."""

    metadata = {"render_modes": ["rgb_array"], "render_fps": 100}

    def __init__(self, task_name: str = "map2", domain: str = "lane_keeping", task_kwargs: dict | None = None,
                 environment_kwargs: dict | None = None, render_mode: str | None = None,
                 render_camera: str = "chase", render_size: tuple[int, int] = (640, 480)):
        from neurodob import tasks

        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"render_mode {render_mode!r}: allowed None or 'rgb_array'")
        self._env = tasks.load(domain, task_name, task_kwargs=task_kwargs, environment_kwargs=environment_kwargs)
        self._task = self._env.task
        a = self._env.action_spec()
        self.action_space = spaces.Box(low=np.asarray(a.minimum, np.float64).reshape(a.shape),
                                       high=np.asarray(a.maximum, np.float64).reshape(a.shape), dtype=np.float64)
        n = sum(int(np.prod(s.shape)) for s in self._env.observation_spec().values())
        self.observation_space = spaces.Box(-np.inf, np.inf, shape=(n,), dtype=np.float64)
        self.render_mode = render_mode
        self._camera = render_camera
        self._size = render_size
        self.metadata = {**self.metadata, "render_fps": int(round(1.0 / self._env.control_timestep()))}

    @property
    def dm_env(self):
        """The wrapped :class:`dm_control.rl.control.Environment`."""
        return self._env

    def _obs(self, ts) -> np.ndarray:
        # the task's flat observation of this step (a fresh array): the concatenation of ts.observation in
        # its key order, which the task's dict only holds views of
        return self._task.last_observation

    def _info(self, ts) -> dict:
        ph = self._env.physics
        return {"termination": ph.termination_reason, "time_s": ph.plant.time_s,
                "discount": ts.discount, "signals": self._task.signals_seen(ph)}

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        if seed is not None:
            self._env.task._random = np.random.RandomState(seed)
        ts = self._env.reset()
        return self._obs(ts), self._info(ts)

    def step(self, action):
        env = self._env
        action = np.asarray(action, np.float64).reshape(self.action_space.shape)
        if env._reset_next_step:   # stepped past the end: dm_control's own step (it resets)
            ts = env.step(action)
            terminated = bool(ts.last() and ts.discount == 0.0)
            truncated = bool(ts.last() and not terminated)
            return self._obs(ts), float(ts.reward), terminated, truncated, self._info(ts)
        # dm_control.rl.control.Environment.step, call for call, without building the observation dict (the
        # flat vector is what the adapter returns) or the TimeStep; the environment's counters stay its own
        task, physics = self._task, env.physics
        task.before_step(action, physics)
        physics.step(env._n_sub_steps)
        task.after_step(physics)
        reward = task.get_reward(physics)
        obs = task.last_observation = task.observation_vector(physics)
        env._step_count += 1
        discount = 1.0 if env._step_count >= env._step_limit else task.get_termination(physics)
        if discount is None:
            return obs, float(reward), False, False, self._step_info(1.0)
        env._reset_next_step = True
        terminated = discount == 0.0
        return obs, float(reward), terminated, not terminated, self._step_info(discount)

    def _step_info(self, discount: float) -> dict:
        ph = self._env.physics
        return {"termination": ph.termination_reason, "time_s": ph.plant.time_s,
                "discount": discount, "signals": self._task.signals_seen(ph)}

    def render(self):
        if self.render_mode != "rgb_array":
            return None
        w, h = self._size
        return self._env.physics.render(height=h, width=w, camera_id=self._camera)

    def close(self):
        self._env.close()
