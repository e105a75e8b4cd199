"""The ``neurodob`` controller: LQR plus the learned compensation, bounded by epsilon1.

``delta = -K x + clip(f(s), -epsilon1, epsilon1)`` with ``f`` the folded network
(:class:`neurodob.learning.runtime.FoldedMLP`) and K from :func:`neurodob.controllers.lqr.design_lqr`.
The inputs ``s`` are built each step from the feature table (:mod:`neurodob.learning.features`):
observation entries, ``delta_lqr = -K x``, the road's curvature ahead (:class:`CurvatureTable`,
from the road given to :meth:`reset`) and ring buffers of past states and of this controller's own
past commands (before the first step: the first observation and a zero command).

Gain scheduling over speed: when the plant's speed varies along the road (``speed.profile: curves``),
:meth:`NeuroDOBController.from_checkpoint` schedules the internal LQR's K over the measured
``obs[SPEED]`` exactly as :class:`~neurodob.controllers.lqr.LQRController` does (the same
:class:`~neurodob.controllers.lqr.GainSchedule` on :func:`~neurodob.controllers.lqr.speed_schedule`'s
grid), so the feedback and the network's ``delta_lqr`` input are the LQR of the speed the car drives at;
the ``speed`` feature gives the network the speed itself. At constant speed K is fixed (the paper's).
"""
from __future__ import annotations

import math

import numpy as np

from neurodob import signals
from neurodob.controllers.base import Controller
from neurodob.controllers.lqr import GainSchedule, LQRWeights, design_lqr, speed_schedule
from neurodob.errors import InputError
from neurodob.learning.features import CurvatureTable, parse_features
from neurodob.learning.runtime import FoldedMLP
from neurodob.vehicle.bicycle import BicycleModel
from neurodob.signals import N_OBS, check_observation

__all__ = ["NeuroDOBController"]

_STATE_OBS = (signals.E_Y, signals.E_Y_DOT, signals.E_PSI, signals.E_PSI_DOT)


class NeuroDOBController(Controller):
    """LQR + bounded NeuroDOB compensation: ``delta = -K x + clip(f(s), -epsilon1, epsilon1)``.

    ``step`` does no allocation beyond python floats and no torch; ``last_delta_c`` and
    ``last_delta_lqr`` hold the latest compensation and LQR command [rad]. ``ts_s`` [s] is the
    control period (needed only by history features). A non-finite network input (NaN or inf in
    the observation or its history) gives no compensation for that step (``delta = -K x``, itself
    NaN if the error states are) and is counted in ``nonfinite_inputs`` (in the run info as
    ``neurodob_nonfinite_inputs``, see :meth:`run_info`). ``schedule`` (a
    :class:`~neurodob.controllers.lqr.GainSchedule` of K rows, or None) replaces K by the gains at the
    measured speed each step.
    """

    name = "neurodob"

    def __init__(self, net: FoldedMLP, K: np.ndarray, epsilon1_rad: float, ts_s: float | None = None,
                 schedule: GainSchedule | None = None):
        if not (isinstance(epsilon1_rad, (int, float)) and math.isfinite(epsilon1_rad) and epsilon1_rad >= 0):
            raise InputError(f"epsilon1_rad = {epsilon1_rad!r}; allowed a finite number >= 0")
        k = np.asarray(K, float).reshape(-1)
        if k.shape != (4,):
            raise InputError(f"LQR gain must have 4 entries, got {k.size}")
        self.net = net
        self.K = k.reshape(1, 4)
        self._k0, self._k1, self._k2, self._k3 = (float(v) for v in k)
        if schedule is not None and schedule.rows.shape[1] != 4:
            raise InputError(f"the gain schedule must hold 4 LQR gains per speed, got {schedule.rows.shape[1]}")
        self.schedule = schedule
        self.epsilon1_rad = float(epsilon1_rad)
        self.features = parse_features(net.features)
        self._src, self._ahead, self._state_hist, self._cmd_hist = [], [], [], []
        self._lqr_pos = -1
        for j, f in enumerate(self.features):
            if f.obs_index is not None:
                self._src.append((j, f.obs_index))
            elif f.kind == "lqr":
                self._lqr_pos = j
            elif f.kind == "road_ahead":
                self._ahead.append((j, f.lookahead_s))
            else:
                if ts_s is None:
                    raise InputError(f"feature {f.name!r} needs the control period ts_s")
                lag = f.lag_steps(ts_s)
                if f.kind == "state_history":
                    self._state_hist.append((j, f.state_index, lag))
                else:
                    self._cmd_hist.append((j, lag))
        # ring buffers: one per state component with history, one for the commands
        self._ring_len = {i: max(lag for _, si, lag in self._state_hist if si == i)
                          for i in {si for _, si, _ in self._state_hist}}
        self._cmd_len = max((lag for _, lag in self._cmd_hist), default=0)
        self._has_hist = bool(self._state_hist or self._cmd_hist)
        self._buf = net.input_buffer
        self._contiguous = len(self._src) == 4 and all(j == i == k for k, (j, i) in enumerate(self._src))
        self._plain = self._contiguous and not self._ahead and not self._has_hist  # inputs: o[0:4] and u only
        self._table = None
        self.reset()

    @classmethod
    def from_checkpoint(cls, path, plant_cfg=None, lqr_weights=None, epsilon1_rad: float | None = None,
                        model=None, K=None) -> "NeuroDOBController":
        """Load ``path``; K from ``design_lqr(BicycleModel.from_plant(plant_cfg), lqr_weights)``
        unless ``K`` (or a ``BicycleModel`` ``model``) is given; epsilon1 from the checkpoint unless given.
        K is scheduled over speed when ``plant_cfg``'s speed varies along the road and K is not given."""
        from neurodob.learning.train import load_checkpoint

        ckpt = load_checkpoint(path)
        if model is None and (K is None or plant_cfg is not None):
            model = BicycleModel.from_plant(plant_cfg)
        schedule = None
        if K is None:
            weights = lqr_weights or LQRWeights()
            K = design_lqr(model, weights)
            speeds = speed_schedule(plant_cfg) if plant_cfg is not None else None
            if speeds:
                schedule = GainSchedule.design(model, speeds, lambda m: design_lqr(m, weights))
        eps = ckpt["epsilon1_rad"] if epsilon1_rad is None else epsilon1_rad
        ctl = cls(FoldedMLP.from_checkpoint(ckpt), K, eps, ts_s=None if model is None else model.ts_s,
                  schedule=schedule)
        ctl.checkpoint_path = str(path)
        return ctl

    def reset(self, road=None, seed=None) -> None:
        """Clear the last values and the history; ``road`` is needed by look-ahead features."""
        self.last_delta_c = 0.0
        self.last_delta_lqr = 0.0
        self.nonfinite_inputs = 0
        if self._ahead:
            self._table = CurvatureTable(road) if road is not None else None
        self._rings = None
        self._pos = 0
        self._range_m = None

    def attach_sensors(self, sensors) -> None:
        """Through sensors (:func:`neurodob.sim.rollout.rollout` calls this after ``reset``): the curvature
        ahead is seen no further than the camera's ``range_m`` [m]; a look-ahead point beyond it reads the
        curvature at the range (the farthest point seen), as the camera's own preview does."""
        self._range_m = sensors.cfg.camera.range_m

    def run_info(self) -> dict:
        """Counters for the run's info (``neurodob.sim.rollout`` adds them)."""
        return {"neurodob_nonfinite_inputs": self.nonfinite_inputs}

    def _start_history(self, o: list) -> None:
        self._rings = {i: [o[_STATE_OBS[i]]] * n for i, n in self._ring_len.items()}
        self._cmd_ring = [0.0] * self._cmd_len
        self._pos = 0

    def step(self, obs: np.ndarray) -> float:
        """Commanded road-wheel angle [rad] for one observation (``neurodob.signals`` layout)."""
        if type(obs) is not np.ndarray or len(obs) != N_OBS:  # one line for a wrong vector, not an IndexError
            obs = check_observation(obs, f"{type(self).__name__}.step(obs)")
        o = obs.tolist()  # python floats: faster than numpy scalars, same IEEE arithmetic
        if self.schedule is None:
            u = -(self._k0 * o[0] + self._k1 * o[1] + self._k2 * o[2] + self._k3 * o[3])
        else:
            k0, k1, k2, k3 = self.schedule.at(o[signals.SPEED]).tolist()
            u = -(k0 * o[0] + k1 * o[1] + k2 * o[2] + k3 * o[3])
        buf = self._buf
        if self._contiguous:
            buf[:4] = o[:4]
        else:
            for j, i in self._src:
                buf[j] = o[i]
        if self._lqr_pos >= 0:
            buf[self._lqr_pos] = u
        if self._ahead:
            table = self._table
            if table is None:
                raise InputError("curvature look-ahead features need a road: call reset(road) before step()")
            s, v = o[signals.S], o[signals.SPEED]
            r = self._range_m
            for j, t in self._ahead:
                d = v * t
                buf[j] = table.at(s + (d if r is None or d <= r else r))
        if self._has_hist:
            if self._rings is None:
                self._start_history(o)
            p = self._pos
            for j, i, lag in self._state_hist:
                ring = self._rings[i]
                buf[j] = ring[(p - lag) % len(ring)]
            for j, lag in self._cmd_hist:
                buf[j] = self._cmd_ring[(p - lag) % self._cmd_len]
        total = u + o[0] + o[1] + o[2] + o[3] if self._plain else u + sum(buf.tolist())
        if total - total != 0.0:  # NaN or inf among the inputs (x - x is NaN then): no compensation
            self.nonfinite_inputs += 1
            dc = 0.0
        else:
            dc = self.net.run()
            e = self.epsilon1_rad
            if dc > e:
                dc = e
            elif dc < -e:
                dc = -e
            elif dc != dc:  # NaN from the network itself: no compensation
                dc = 0.0
        self.last_delta_lqr = u
        self.last_delta_c = dc
        out = u + dc
        if self._has_hist:  # this step's state and command become history
            for i, ring in self._rings.items():
                ring[self._pos % len(ring)] = o[_STATE_OBS[i]]
            if self._cmd_len:
                self._cmd_ring[self._pos % self._cmd_len] = out
            self._pos += 1
        return out
