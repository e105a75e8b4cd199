"""The paper's LQR (delta = -K x) and LQR with Rajamani's curvature feed-forward.

Both design on the *nominal* bicycle model (:meth:`BicycleModel.from_plant`), forward-Euler at
T_s, with :func:`neurodob.controllers.lqr.design_lqr` (python-control ``dlqr``; the closed loop Phi - Gamma K
is checked to be Schur when the controller is built).

Plain LQR leaves a steady lateral offset on a curve of curvature kappa:
``e_y,ss = -delta_ff / k1`` (k1 the e_y gain), because the regulator has to produce the steady
steer delta_ff from an error. The feed-forward (Rajamani, *Vehicle Dynamics and Control*, ch. 3.2)

    delta_ff = L kappa + K_v V_x^2 kappa - k3 (l_r kappa - l_f m V_x^2 kappa / (2 C_ar L)),
    K_v = l_r m / (2 C_af L) - l_f m / (2 C_ar L),

supplies it, so the steady e_y is 0; the steady heading error
``e_psi,ss = -l_r kappa + l_f m V_x^2 kappa / (2 C_ar L)`` (the sideslip) remains. Signs: kappa > 0
is a left curve, e_y > 0 left of the centre, delta > 0 steers left, as in :mod:`neurodob.vehicle.bicycle`.
kappa is ``obs[CURVATURE]`` (the road's curvature at the car) and V_x the measured ``obs[SPEED]``.

Design
------
LQR design on the forward-Euler bicycle error model, exactly as the paper (delta_LQR = -K x).

Weights follow Bryson's rule: Q_ii = 1/x_i,max^2, R = 1/u_max^2, with defaults e_y,max = 0.5 m,
e_psi,max = 0.1 rad (derivative states unweighted) and u_max = 0.1 rad, i.e. Q = diag(4, 0, 100, 0),
R = 100, equivalently Q = diag(0.04, 0, 1, 0), R = 1.

Gain scheduling over speed
--------------------------
When the plant's speed varies along the road (``speed.profile: curves``), the gain K and the
feed-forward coefficients are designed at each speed of a grid (:func:`speed_schedule`: 24 speeds
from a quarter of the top speed to 10 % above it) and interpolated linearly in the measured
``obs[SPEED]`` (clamped to the grid). At constant speed nothing is scheduled (the paper's LQR).
:class:`GainSchedule` is the one scheduler: the preview controller (its K and preview gains, and the
spacing of its window) and NeuroDOB's internal LQR (K, and so its ``delta_lqr`` input) use it the same way.
"""
from __future__ import annotations

import bisect
import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from neurodob.config import Checked, bounded
from neurodob.errors import ConfigError
from neurodob.vehicle.bicycle import BicycleModel
from neurodob.vehicle.plant_config import PlantConfig
from neurodob.controllers.base import Controller
from neurodob.signals import N_OBS, check_observation, CURVATURE, E_PSI, E_PSI_DOT, E_Y, E_Y_DOT, SPEED

__all__ = ["LQRWeights", "design_lqr", "dlqr_gain", "LQRDesign", "LQRController", "LQRFeedforwardController", "feedforward_coefficients",
           "speed_schedule", "GainSchedule"]


@dataclass(frozen=True)
class LQRWeights(Checked):
    """Bryson-style maxima; a zero maximum means that state is not weighted."""

    e_y_max_m: float = bounded(0.5, 0.0, 100.0)
    e_y_dot_max_mps: float = bounded(0.0, 0.0, 100.0)
    e_psi_max_rad: float = bounded(0.1, 0.0, 100.0)
    e_psi_dot_max_radps: float = bounded(0.0, 0.0, 100.0)
    steer_max_rad: float = bounded(0.1, 0.0, 10.0, lo_open=True)

    def _check(self):
        if self.e_y_max_m == 0.0 and self.e_psi_max_rad == 0.0:
            raise ConfigError("e_y_max_m and e_psi_max_rad cannot both be 0 (nothing to regulate)")

    def matrices(self) -> tuple[np.ndarray, np.ndarray]:
        maxima = (self.e_y_max_m, self.e_y_dot_max_mps, self.e_psi_max_rad, self.e_psi_dot_max_radps)
        q = [0.0 if v == 0.0 else 1.0 / v**2 for v in maxima]
        return np.diag(q), np.array([[1.0 / self.steer_max_rad**2]])


def dlqr_gain(Phi: np.ndarray, Gamma: np.ndarray, Q: np.ndarray, R: np.ndarray) -> np.ndarray:
    """The discrete LQR gain K of ``x+ = Phi x + Gamma u``, cost ``x'Qx + u'Ru``: the stabilising solution X
    of the discrete algebraic Riccati equation (``scipy.linalg.solve_discrete_are``), then
    ``K = (Gamma' X Gamma + R)^-1 Gamma' X Phi``. The same operations, in the same order, as python-control's
    ``dlqr`` on its scipy path (no slycot), so K is that function's to the bit (tested), without importing
    python-control (1.1 s of every command's start-up: it loads matplotlib.pyplot, scipy.signal, scipy.stats)."""
    import scipy.linalg as sl

    A = np.array(Phi, ndmin=2, dtype=float)
    B = np.array(Gamma, ndmin=2, dtype=float)
    Q = np.array(Q, ndmin=2, dtype=float)
    R = np.array(R, ndmin=2, dtype=float)
    S = np.zeros((Q.shape[0], R.shape[1]))
    X = sl.solve_discrete_are(A, B, Q, R, e=None, s=S)
    return sl.solve(B.T @ X @ B + R, B.T @ X @ A + S.T)


def design_lqr(model: BicycleModel, weights: LQRWeights = LQRWeights()) -> np.ndarray:
    """Gain K (1x4) of the discrete LQR (:func:`dlqr_gain`) on (Phi, Gamma); raises unless Phi - Gamma K is Schur."""
    Q, R = weights.matrices()
    K = np.asarray(dlqr_gain(model.Phi, model.Gamma, Q, R), dtype=float).reshape(1, 4)
    rho = max(abs(np.linalg.eigvals(model.Phi - model.Gamma @ K)))
    if not rho < 1.0 or not math.isfinite(rho):
        raise ConfigError(f"LQR closed loop is not Schur (spectral radius {rho:.6f}); check weights and speed")
    return K


@dataclass(frozen=True)
class LQRDesign:
    """The LQR of a plant's nominal model at any speed: ``gain(vx_mps, ts_s)`` (used by log import)."""

    plant: PlantConfig
    weights: LQRWeights = LQRWeights()

    @property
    def plant_name(self) -> str:
        """The plant profile's name."""
        return self.plant.name

    def gain(self, vx_mps: float, ts_s: float) -> np.ndarray:
        """K (1x4) designed on ``BicycleModel.from_plant(plant, vx_mps, ts_s)``."""
        return design_lqr(BicycleModel.from_plant(self.plant, vx_mps=vx_mps, ts_s=ts_s), self.weights)


def speed_schedule(plant_cfg) -> tuple[float, ...] | None:
    """Design speeds [m/s] for gain scheduling when the plant's speed varies, else None."""
    if plant_cfg.speed.profile == "constant":
        return None
    top = plant_cfg.speed.speed_mps
    return tuple(float(v) for v in np.linspace(max(1.0, 0.25 * top), 1.1 * top, 24))


class GainSchedule:
    """Gains designed at a grid of speeds, interpolated linearly in the measured speed (clamped to the grid).

    ``rows[i]`` holds the gains designed at ``speeds_mps[i]``; :meth:`at` gives, for each gain, exactly what
    ``numpy.interp(vx_mps, speeds_mps, rows[:, j])`` gives (same formula, bit for bit), in one call.
    """

    def __init__(self, speeds_mps, rows):
        v = np.asarray(speeds_mps, float)
        r = np.asarray(rows, float)
        if v.ndim != 1 or len(v) < 2 or not np.all(np.diff(v) > 0) or r.shape[0] != len(v) or r.ndim != 2:
            raise ConfigError("a gain schedule needs >= 2 increasing speeds and one row of gains per speed")
        self.speeds_mps = v
        self.rows = r
        self._v = v.tolist()
        self._slopes = np.diff(r, axis=0) / np.diff(v)[:, None]
        self._nan = np.full(r.shape[1], math.nan)

    @classmethod
    def design(cls, model: BicycleModel, speeds_mps, gains) -> "GainSchedule":
        """``gains(model at v)`` (a 1-D sequence) for each ``v`` in ``speeds_mps`` [m/s]."""
        return cls(speeds_mps, [np.asarray(gains(dataclasses.replace(model, vx_mps=float(v))), float).ravel()
                                for v in speeds_mps])

    def at(self, vx_mps: float) -> np.ndarray:
        """The gains at speed ``vx_mps`` [m/s] (the first/last row outside the grid; NaN for a NaN speed)."""
        v = self._v
        if vx_mps <= v[0]:
            return self.rows[0]
        if vx_mps >= v[-1]:
            return self.rows[-1]
        if vx_mps != vx_mps:
            return self._nan
        i = bisect.bisect_right(v, vx_mps) - 1
        return self._slopes[i] * (vx_mps - v[i]) + self.rows[i]


def feedforward_coefficients(model: BicycleModel, k3: float) -> tuple[float, float]:
    """``(c0, c2)`` with delta_ff = (c0 + c2 V_x^2) kappa  ([m], [s^2/m]); k3 the e_psi gain [-]."""
    m, lf, lr, car = model.mass_kg, model.lf_m, model.lr_m, model.car_npr
    L = model.wheelbase_m
    c0 = L - k3 * lr
    c2 = model.understeer_gradient + k3 * lf * m / (2 * car * L)  # K_v of Rajamani = K_us
    return float(c0), float(c2)


class LQRController(Controller):
    """delta_LQR = -K x, x = obs[E_Y:E_PSI_DOT+1]; K from ``design_lqr(model, weights)``."""

    name = "lqr"

    def __init__(self, model: BicycleModel, weights: LQRWeights = LQRWeights(),
                 schedule_mps: tuple[float, ...] | None = None):
        self.model = model
        self.weights = weights
        self.K = design_lqr(model, weights)               # (1, 4), Schur-checked
        self._k1, self._k2, self._k3, self._k4 = (float(v) for v in self.K.ravel())
        self.schedule_mps = schedule_mps
        self._sched = GainSchedule.design(model, schedule_mps, self._design_row) if schedule_mps else None

    def _design_row(self, model: BicycleModel) -> list[float]:
        """(k1, k2, k3, k4, c0, c2) designed at ``model``'s speed."""
        k = design_lqr(model, self.weights).ravel()
        return [*k, *feedforward_coefficients(model, float(k[2]))]

    def feedback_gain(self, model: BicycleModel) -> np.ndarray:
        """K (1x4) this controller designs on ``model`` (a disturbance observer schedules with it)."""
        return design_lqr(model, self.weights)

    def gains_at(self, vx_mps: float) -> tuple[float, ...]:
        """(k1, k2, k3, k4, c0, c2) at speed ``vx_mps``: interpolated on the schedule, else the fixed design."""
        if self._sched is None:
            return (self._k1, self._k2, self._k3, self._k4, *feedforward_coefficients(self.model, self._k3))
        return tuple(self._sched.at(vx_mps).tolist())

    @classmethod
    def from_plant(cls, plant_cfg, weights: LQRWeights = LQRWeights()) -> "LQRController":
        """Design on the nominal model of ``plant_cfg`` (its speed and control period)."""
        return cls(BicycleModel.from_plant(plant_cfg), weights)

    def reset(self, road=None, seed=None) -> None:
        """Stateless: nothing to reset."""

    def step(self, obs) -> float:
        """-K x [rad] (K at the measured speed when scheduled)."""
        if type(obs) is not np.ndarray or len(obs) != N_OBS:  # one line for a wrong vector, not an IndexError
            obs = check_observation(obs, f"{type(self).__name__}.step(obs)")
        obs = obs.tolist()  # python floats: ~4x faster than numpy scalar arithmetic
        if self._sched is not None:
            k1, k2, k3, k4, _, _ = self.gains_at(obs[SPEED])
            return -(k1 * obs[E_Y] + k2 * obs[E_Y_DOT] + k3 * obs[E_PSI] + k4 * obs[E_PSI_DOT])
        return -(self._k1 * obs[E_Y] + self._k2 * obs[E_Y_DOT] + self._k3 * obs[E_PSI]
                 + self._k4 * obs[E_PSI_DOT])


class LQRFeedforwardController(LQRController):
    """-K x + delta_ff(kappa, V_x) (Rajamani ch. 3): zero steady e_y on a constant curve."""

    name = "lqr-ff"

    def __init__(self, model: BicycleModel, weights: LQRWeights = LQRWeights(),
                 schedule_mps: tuple[float, ...] | None = None):
        super().__init__(model, weights, schedule_mps)
        self._c0, self._c2 = feedforward_coefficients(model, self._k3)

    def feedforward(self, curvature_1pm: float, vx_mps: float) -> float:
        """delta_ff [rad] for curvature ``curvature_1pm`` [1/m] at speed ``vx_mps`` [m/s]."""
        return (self._c0 + self._c2 * vx_mps * vx_mps) * curvature_1pm

    def step(self, obs) -> float:
        """-K x + delta_ff [rad]."""
        if type(obs) is not np.ndarray or len(obs) != N_OBS:  # one line for a wrong vector, not an IndexError
            obs = check_observation(obs, f"{type(self).__name__}.step(obs)")
        obs = obs.tolist()
        v = obs[SPEED]
        if self._sched is not None:
            k1, k2, k3, k4, c0, c2 = self.gains_at(v)
            return ((c0 + c2 * v * v) * obs[CURVATURE]
                    - (k1 * obs[E_Y] + k2 * obs[E_Y_DOT] + k3 * obs[E_PSI] + k4 * obs[E_PSI_DOT]))
        return ((self._c0 + self._c2 * v * v) * obs[CURVATURE]
                - (self._k1 * obs[E_Y] + self._k2 * obs[E_Y_DOT] + self._k3 * obs[E_PSI]
                   + self._k4 * obs[E_PSI_DOT]))
