"""A neurodob controller in a dm_control episode: :class:`ControllerPolicy` and :func:`run_episode`.

>>> from neurodob import tasks
>>> from neurodob.controllers import make_controller
>>> env = tasks.load("lane_keeping", "map2_normalised", task_kwargs={"random": 0})
>>> result = tasks.run_episode(env, make_controller("lqr", plant=env.physics.plant.cfg), seed=0)

A neurodob :class:`~neurodob.interfaces.Controller` does not read the task's observation dict: it takes
``reset(road, seed)`` and then, every control step, ``step(signals) -> road-wheel angle [rad]`` on the full
:mod:`neurodob.signals` vector. :class:`ControllerPolicy` does that bookkeeping:

* ``reset``: ``controller.reset(env.physics.road(), seed)`` (and ``controller.attach_sensors(sensors)`` for a
  controller that defines it, when the task has non-ideal ``sensors``);
* each step: the signals the controller reads (``env.task.signals_seen(physics)``: what the task's sensors
  report, the exact state under ``ideal``; a controller with ``perceives_road`` True, a human driver, reads
  the exact state as in :func:`neurodob.sim.rollout.rollout`), its command, and the action in the task's
  units: divided by the steering range ``max_steer_rad`` on the ``*_normalised`` tasks
  (``normalised_action``); with ``longitudinal_control`` the controller must be ``longitudinal`` and its
  ``accel_cmd_mps2`` becomes the second entry (a fraction of the braking or acceleration limit when
  normalised).

The same episode by hand::

    ts = env.reset()
    policy = tasks.ControllerPolicy(env, controller)
    policy.reset(seed)
    while not ts.last():
        ts = env.step(policy())
"""
from __future__ import annotations

import math

import numpy as np

from neurodob.errors import InputError
from neurodob.sim.termination import Termination

__all__ = ["ControllerPolicy", "run_episode"]


class ControllerPolicy:
    """``controller`` as a policy of ``env`` (a :func:`neurodob.tasks.load` environment of the lane_keeping
    domain): call it after each ``env.reset()``/``env.step()`` for the next action (a fresh array of the
    action spec's shape)."""

    def __init__(self, env, controller):
        from neurodob.controllers.speed import ACCEL_RANGE_MPS2

        self.env = env
        self.controller = controller
        task = env.task
        self._normalised = bool(task.normalised_action)
        self._longitudinal = bool(task.longitudinal_control)
        if self._longitudinal and not getattr(controller, "longitudinal", False):
            raise InputError(f"controller {getattr(controller, 'name', type(controller).__name__)!r} commands no "
                             f"acceleration (its 'longitudinal' is False); this task has longitudinal_control: "
                             f"use a longitudinal controller or a task without it")
        self._accel_lo, self._accel_hi = ACCEL_RANGE_MPS2
        self._reads_truth = bool(getattr(controller, "perceives_road", False))
        self._shape = env.action_spec().shape

    def reset(self, seed=None) -> None:
        """Start the controller on the episode ``env.reset()`` just began; ``seed`` (None: the seed the task
        drew for this episode, ``env.task.episode_seed``) goes to ``controller.reset(road, seed)``."""
        physics, task = self.env.physics, self.env.task
        if seed is None:
            seed = task.episode_seed
        if task.sensors is not None and hasattr(self.controller, "attach_sensors"):
            self.controller.attach_sensors(task.sensors)
        self.controller.reset(physics.road(), seed)

    def signals(self) -> np.ndarray:
        """The :mod:`neurodob.signals` vector the controller reads now (a fresh array)."""
        physics = self.env.physics
        return physics.signals() if self._reads_truth else self.env.task.signals_seen(physics)

    def __call__(self, timestep=None) -> np.ndarray:
        """The action for the current state (``timestep`` is accepted for the usual ``policy(ts)`` call and
        not read: the controller reads the signals, not the observation dict)."""
        obs = self.signals()
        u = self.controller.step(obs)
        scale = 1.0 / self.env.physics.plant.max_steer_rad if self._normalised else 1.0
        if not self._longitudinal:
            return np.array([u * scale]).reshape(self._shape)
        a = self.controller.accel_cmd_mps2(obs)
        if a is None:
            raise InputError("the controller's accel_cmd_mps2 returned None (its speed hold) on a task with "
                             "longitudinal_control, which has no speed hold: return an acceleration [m/s^2]")
        if self._normalised:
            a = a / self._accel_hi if a >= 0.0 else -a / self._accel_lo
        return np.array([u * scale, a])


def run_episode(env, controller, seed=None) -> dict:
    """Drive one episode of ``env`` (a lane_keeping environment of :func:`neurodob.tasks.load`) with the
    neurodob ``controller`` (:class:`ControllerPolicy`).

    ``seed``: an integer reseeds the task's random state with it (``numpy.random.RandomState(seed)``, as
    Gymnasium's ``reset(seed=...)``; on an environment loaded with ``random=seed`` that is its first episode)
    and is the controller's reset seed; None continues the task's own stream and resets the controller with
    the seed the task drew (``env.task.episode_seed``).

    Returns the episode's ``return`` (the sum of the rewards), ``rmse_e_y_m`` (on the true state) [m],
    ``steps``, ``termination`` (the physics' reason, or ``time_limit``: a
    :class:`~neurodob.sim.termination.Termination`), ``lane_departures`` (1 when the car left its lane) and the last ``discount``.
    """
    physics, task = env.physics, env.task
    if seed is not None:
        task._random = np.random.RandomState(int(seed))   # dm_control's base.Task keeps its RandomState there
    policy = ControllerPolicy(env, controller)
    ts = env.reset()
    policy.reset(seed)
    ret, sq, n = 0.0, 0.0, 0
    while not ts.last():
        ts = env.step(policy())
        ret += float(ts.reward)
        e = physics.lateral_error()
        sq += e * e
        n += 1
    reason = physics.termination_reason or Termination.TIME_LIMIT
    return {"return": ret, "rmse_e_y_m": math.sqrt(sq / n) if n else math.nan, "steps": n,
            "termination": reason, "lane_departures": int(reason == Termination.LEFT_LANE),
            "discount": float(ts.discount)}
