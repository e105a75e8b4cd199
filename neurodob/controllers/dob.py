"""Conventional disturbance observer (DOB) around LQR or LQR+FF, in the paper's form.

The paper (Sec. "Comparison between Conventional DOB and NeuroDOB") writes the plant as
``x[k+1] = Phi x[k] + Gamma u[k] + Gamma2 psi_dot_des[k] + B_d d[k]`` and the DOB as

    d_hat(k) = Q( y(k) - C_n (Phi_n x(k-1) + Gamma_n u(k-1)) ),        u_f(k) = u(k) - d_hat(k):

the residual of the one-step prediction of the nominal model *without* its curvature term, so the
curvature (psi_dot_des = V_x kappa) is part of what the observer estimates and cancels. That is
``dob`` (on LQR). Here y = x (the four error states are measured) and, because a forward-Euler
model only moves e_y_dot and e_psi_dot in one step, the residual has two informative rows,

    r[k] = (x[k] - Phi x[k-1] - Gamma u[k-1])[rows e_y_dot, e_psi_dot]          [m/s, rad/s per step]

(``known_curvature=True`` also subtracts Gamma2 psi_dot_des[k-1]: the observer then sees only model
mismatch, not the curve; that is ``dob-known-curvature`` on LQR and ``lqr-ff-dob`` on LQR+FF, whose
feed-forward already supplies the curve's steer and must not get it twice).

The paper leaves open how a state residual becomes one steering angle (its B_d). Two projections:

* ``steady_state`` (default): ``d_hat = K_d r``, ``K_d = (C M Gamma)^-1 C M E``, ``M = (I - Phi + Gamma K)^-1``,
  C = e_y row, E = the two residual rows -- the compensation gain of DOB-based control with
  mismatched disturbances (Li, Yang, Chen, Chen, "Generalized extended state observer based control
  for systems with mismatched uncertainties", IEEE TIE 59(12), 2012): any constant residual,
  matched or not, leaves zero steady e_y under the base controller's gain K. For a matched
  disturbance (r = Gamma d) it gives d_hat = d, i.e. exactly the textbook input-equivalent DOB.
* ``least_squares``: ``d_hat = pinv(Gamma) r``, the input-equivalent disturbance that explains the
  residual best in the least-squares sense (also d_hat = d for a matched disturbance). The curve's
  disturbance Gamma2 psi_dot_des is not along Gamma, so on an arc a steady e_y remains (about 15 %
  of plain LQR's offset on the paper's vehicle at 50 km/h).

Details:

* u[k-1] is the steering *applied* over the last period, ``obs[STEER_APPLIED]`` (after the actuator's
  saturation, rate limit and delay), so the actuator's own dynamics are not taken for a disturbance.
  On the linear model the residual then does not depend on u at all: the observer loop is closed
  only through model mismatch, and LQR+DOB is as stable as LQR there.
* Q(z): binomial low-pass 1/(tau s + 1)^n, n = ``order``, tau = 1/(2 pi cutoff_hz), each stage
  discretised exactly (y += a (u - y), a = 1 - exp(-T_s/tau)); unit DC gain, so a constant
  disturbance is removed completely in steady state. The estimate is clipped to
  ``max_estimate_rad``.
* Speed: with ``schedule_mps`` (the registry passes :func:`neurodob.controllers.lqr.speed_schedule`
  when the plant's speed varies) the nominal model's rows, Gamma, Gamma2 and the projection (with the
  base controller's K at each speed) are designed on a grid of speeds and interpolated
  (:class:`~neurodob.controllers.lqr.GainSchedule`) at the speed of the step the residual predicts
  (the previous observation's). At constant speed nothing is scheduled.
* Tuned on map1 only (default plant, 100 s) over cutoff 0.5-7 Hz, order 1-3 and both projections:
  ``examples/dob_tuning.yaml`` (``neurodob sweep examples/dob_tuning.yaml``); the defaults below are
  its best e_y RMSE (see docs/results.md, "Baselines").
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np

from neurodob.vehicle.bicycle import BicycleModel
from neurodob.config import Checked, bounded
from neurodob.controllers.base import Controller
from neurodob.controllers.lqr import GainSchedule
from neurodob.errors import ConfigError
from neurodob.signals import N_OBS, check_observation, CURVATURE, E_PSI, E_PSI_DOT, E_Y, E_Y_DOT, SPEED, STEER_APPLIED

__all__ = ["DOBConfig", "DisturbanceObserver", "DOBController", "PROJECTIONS", "steady_state_compensation_gain"]

PROJECTIONS = ("steady_state", "least_squares")
_RESIDUAL_ROWS = (E_Y_DOT - E_Y, E_PSI_DOT - E_Y)   # rows 1 and 3 of the error state


@dataclass(frozen=True)
class DOBConfig(Checked):
    """Q-filter and projection of the disturbance observer (defaults: tuned on map1, see module doc)."""

    cutoff_hz: float = bounded(5.0, 0.01, 20.0)      # corner frequency of each first-order stage [Hz]
    order: int = bounded(1, 1, 4)                    # number of stages n of 1/(tau s + 1)^n
    projection: Literal["steady_state", "least_squares"] = "steady_state"
    max_estimate_rad: float = bounded(0.2, 0.0, 1.0, lo_open=True)  # |d_hat| clip [rad]: not the whole steering range

    def _check(self):
        if self.projection not in PROJECTIONS:
            raise ConfigError(f"; allowed one of {', '.join(PROJECTIONS)}", field="projection", value=self.projection)


def steady_state_compensation_gain(model: BicycleModel, K: np.ndarray) -> np.ndarray:
    """K_d (2,) mapping the (e_y_dot, e_psi_dot) residual to the steering that leaves zero steady e_y.

    With ``x[k+1] = Phi x + Gamma (-K x - K_d r) + E r`` and r constant, the steady state is
    ``x = M (E - Gamma K_d) r`` with ``M = (I - Phi + Gamma K)^-1``; its e_y is 0 for every r when
    ``K_d = (C M Gamma)^-1 C M E``.
    """
    Phi, Gamma = model.Phi, model.Gamma
    M = np.linalg.inv(np.eye(4) - Phi + Gamma @ np.asarray(K, float).reshape(1, 4))
    E = np.zeros((4, 2))
    E[_RESIDUAL_ROWS[0], 0] = E[_RESIDUAL_ROWS[1], 1] = 1.0
    cm = M[0]
    g = float(cm @ Gamma[:, 0])
    if abs(g) < 1e-12:
        raise ConfigError("DOB steady-state projection: steering has no steady effect on e_y for this gain")
    return (cm @ E) / g


class DisturbanceObserver:
    """Input-equivalent disturbance estimate [rad] from the nominal model's one-step residual.

    Parameters
    ----------
    model : the design model (forward-Euler Phi, Gamma, Gamma2 at the design speed).
    K : the base controller's gain (1x4), needed by the ``steady_state`` projection.
    config : Q-filter and projection.
    known_curvature : subtract Gamma2 V_x kappa from the residual (the curve is then no disturbance).
    schedule_mps, gain_for : design speeds [m/s] and the base controller's ``K = gain_for(model)``:
        schedule the observer over speed (module docstring); None: the design speed only.
    """

    def __init__(self, model: BicycleModel, K: np.ndarray, config: DOBConfig = DOBConfig(),
                 known_curvature: bool = False, schedule_mps: tuple[float, ...] | None = None, gain_for=None):
        self.model = model
        self.config = config
        self.known_curvature = bool(known_curvature)
        row = self._row(model, K)
        self.projection = np.array(row[12:14])
        self._phi1, self._phi3 = tuple(row[0:4]), tuple(row[4:8])
        self._g1, self._g3, self._h1, self._h3, self._p1, self._p3 = row[8:14]
        self._sched = None
        if schedule_mps:
            if gain_for is None:
                raise ConfigError("a scheduled DOB needs the base controller's gain design (gain_for)")
            self._sched = GainSchedule.design(model, schedule_mps, lambda m: self._row(m, gain_for(m)))
        tau = 1.0 / (2.0 * math.pi * config.cutoff_hz)
        self._a = 1.0 - math.exp(-model.ts_s / tau)
        self._n = config.order
        self._clip = config.max_estimate_rad
        self.reset()

    def _row(self, model: BicycleModel, K) -> list[float]:
        """(Phi rows e_y_dot and e_psi_dot (4 + 4), g1, g3, h1, h3, p1, p3) of the observer on ``model``."""
        Phi, Gamma, Gamma2 = model.Phi, model.Gamma, model.Gamma2
        i1, i3 = _RESIDUAL_ROWS
        g1, g3 = float(Gamma[i1, 0]), float(Gamma[i3, 0])
        if self.config.projection == "least_squares":
            norm = g1 * g1 + g3 * g3
            p = (g1 / norm, g3 / norm)     # pinv(Gamma) on the two rows
        else:
            p = tuple(float(v) for v in steady_state_compensation_gain(model, K))
        h = (float(Gamma2[i1, 0]), float(Gamma2[i3, 0])) if self.known_curvature else (0.0, 0.0)
        return [*(float(v) for v in Phi[i1]), *(float(v) for v in Phi[i3]), g1, g3, *h, *p]

    def reset(self) -> None:
        self._stages = [0.0] * self._n
        self._prev = None                 # (x1, x2, x3, x4, psi_dot_des, V_x) of the previous observation
        self.d_raw = 0.0
        self.d_hat = 0.0

    def update(self, obs) -> float:
        """Feed the current observation; return d_hat [rad] (0 on the first call after reset)."""
        obs = obs.tolist()
        x1, x2, x3, x4 = obs[E_Y], obs[E_Y_DOT], obs[E_PSI], obs[E_PSI_DOT]
        prev = self._prev
        self._prev = (x1, x2, x3, x4, obs[SPEED] * obs[CURVATURE], obs[SPEED])
        if prev is None:
            return self.d_hat
        p1, p2, p3, p4, pdd, pv = prev
        u = obs[STEER_APPLIED]
        if self._sched is None:
            f1, f3 = self._phi1, self._phi3
            g1, g3, h1, h3, q1, q3 = self._g1, self._g3, self._h1, self._h3, self._p1, self._p3
        else:   # the model of the step just predicted: at the previous observation's speed
            row = self._sched.at(pv).tolist()
            f1, f3 = row[0:4], row[4:8]
            g1, g3, h1, h3, q1, q3 = row[8:14]
        r1 = x2 - (f1[0] * p1 + f1[1] * p2 + f1[2] * p3 + f1[3] * p4) - g1 * u - h1 * pdd
        r3 = x4 - (f3[0] * p1 + f3[1] * p2 + f3[2] * p3 + f3[3] * p4) - g3 * u - h3 * pdd
        d = q1 * r1 + q3 * r3
        self.d_raw = d
        a, st = self._a, self._stages
        for i in range(self._n):
            d = st[i] + a * (d - st[i])
            st[i] = d
        c = self._clip
        self.d_hat = c if d > c else (-c if d < -c else d)
        return self.d_hat


class DOBController(Controller):
    """``base.step(obs) - d_hat``: ``dob`` (LQR, paper residual), ``dob-known-curvature`` (LQR, curve
    removed from the residual) or ``lqr-ff-dob`` (LQR+FF, curve removed from the residual)."""

    def __init__(self, base: Controller, config: DOBConfig = DOBConfig(), known_curvature: bool = False,
                 name: str | None = None):
        self.base = base
        schedule = getattr(base, "schedule_mps", None)   # the base's speed grid: the observer follows it
        self.observer = DisturbanceObserver(base.model, base.K, config, known_curvature=known_curvature,
                                            schedule_mps=schedule, gain_for=base.feedback_gain if schedule else None)
        self.name = name or f"{base.name}-dob"

    @property
    def model(self) -> BicycleModel:
        return self.base.model

    @property
    def K(self) -> np.ndarray:
        return self.base.K

    def attach_sensors(self, sensors) -> None:
        """Passed on to the base controller (a preview base sees the curvature ahead within the camera's range)."""
        if hasattr(self.base, "attach_sensors"):
            self.base.attach_sensors(sensors)

    def reset(self, road=None, seed=None) -> None:
        self.base.reset(road, seed)
        self.observer.reset()

    def step(self, obs) -> float:
        """u - d_hat [rad]."""
        if type(obs) is not np.ndarray or len(obs) != N_OBS:  # one line for a wrong vector, not an IndexError
            obs = check_observation(obs, f"{type(self).__name__}.step(obs)")
        return self.base.step(obs) - self.observer.update(obs)
