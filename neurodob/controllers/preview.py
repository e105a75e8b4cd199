"""Optimal discrete preview control (Tomizuka 1976; Sharp and Valtetsiotis 2001): ``preview``.

The LQR of the paper's error model, augmented with the road curvature previewed over the next N
control steps. At step k the controller knows p[k] = (kappa_k, kappa_{k+1}, ..., kappa_{k+N-1}), the
curvature at the car and at the N-1 points V_x T_s, 2 V_x T_s, ... ahead (read from the road it is
given at ``reset``), and the augmented system is

    x[k+1] = Phi x[k] + Gamma u[k] + Gamma2 V_x p_0[k],
    p[k+1] = S p[k] + e_{N-1} w[k],

with S the shift (p_j <- p_{j+1}) and w the curvature that enters the window, unknown to the
controller. The cost is the paper's LQR cost, sum x'Qx + R u^2 with Bryson weights, so the feedback
part of the gain is exactly the LQR gain K of the same weights and the preview gains follow in
closed form from the LQR's Riccati solution P (the augmented Riccati equation is block triangular):

    K_p,j = (R + Gamma' P Gamma)^-1 Gamma' (A_c')^j P Gamma2 V_x,   A_c = Phi - Gamma K,
    u[k] = -K x[k] - sum_j K_p,j p_j[k].

``tail`` says what the controller assumes about the road beyond its window:

* ``"zero"``: w is zero-mean white noise (the classic formulation; S has a zero last row). The gains
  above are then exactly those of the augmented discrete Riccati equation, and the cost of a run on
  the linear model equals its value z0' P_a z0 (``tests/test_preview.py``). A constant curve leaves
  a steady e_y that shrinks with the horizon (it is the tail the controller does not see).
* ``"hold"`` (default): the last previewed curvature persists (S[N-1, N-1] = 1, a random walk of
  the road ahead). Its gains are the same with the whole tail added to the last one,
  K_p,N-1 = (R + Gamma' P Gamma)^-1 Gamma' (A_c')^(N-1) (I - A_c')^-1 P Gamma2 V_x. The sum of all
  preview gains then equals minus Rajamani's feed-forward coefficient, so a constant curve leaves
  zero steady e_y for every horizon, and N = 1 is exactly LQR+FF.

N = 0 is plain LQR.

Gain scheduling over speed: when the plant's speed varies along the road (``speed.profile: curves``;
the registry passes :func:`neurodob.controllers.lqr.speed_schedule`), K and the N preview gains are
designed at each speed of the grid and interpolated linearly in the measured ``obs[SPEED]`` by the
LQR's :class:`~neurodob.controllers.lqr.GainSchedule`, and the window's points are spaced by the
measured V_x T_s (the window stays N control steps of travel). At constant speed nothing is scheduled
and the controller is exactly the unscheduled one. The previewed curvature is read exactly from the road's dense grid (on which it is
piecewise linear) by a compiled loop. Defaults, tuned on map1 only (``examples/preview_tuning.yaml``; docs/results.md,
"Baselines"): Bryson e_y,max = 0.5 m as the paper's LQR, e_psi unweighted (e_psi,max = 0; the paper's
0.1 rad is a heavy weight, and in a curve e_psi is mostly the sideslip, which no steering removes: the
optimum then fights it at the expense of e_y; 1 rad is within 0.5 % of unweighted) (``PREVIEW_WEIGHTS``),
N = 30 steps (0.30 s, 4.2 m at 50 km/h; N = 20 is within 1.6 %), ``hold``. Longer windows do worse on
e_y here: the cost lets the controller enter curves early, and the design model has none of the
plant's actuator delay and lag. ``neurodob bench`` measures the cost of a closed-loop step against LQR's.

``preview-dob`` (registry) puts the DOB of :mod:`neurodob.controllers.dob` on top, its residual
knowing the curve (the preview supplies it). Tuned together on map1 (``examples/preview_dob_tuning.yaml``):
the best point is e_y,max = 0.3 m, e_psi,max = 0.3 rad (``PREVIEW_DOB_WEIGHTS``), N = 20
(``PREVIEW_DOB_CONFIG``; N = 15 ties within 0.1 %) and the DOB's own default (5 Hz, first order). It does not
beat the preview alone on the paper's roads (the DOB's Q-filter adds lag to a loop that the preview
already leads), and stiffer weights (e_y,max <= 0.2 m) make the loop unstable on the default plant
(``neurodob suite`` and ``neurodob robustness`` measure its margins).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np
from numba import njit

from neurodob.config import Checked, bounded
from neurodob.controllers.base import Controller
from neurodob.controllers.lqr import GainSchedule, LQRWeights, design_lqr
from neurodob.errors import ConfigError
from neurodob.signals import N_OBS, check_observation, E_PSI, E_PSI_DOT, E_Y, E_Y_DOT, S, SPEED
from neurodob.vehicle.bicycle import BicycleModel

__all__ = ["PreviewConfig", "PreviewController", "preview_gains", "augmented_system", "TAILS", "PREVIEW_WEIGHTS",
           "PREVIEW_DOB_WEIGHTS", "PREVIEW_DOB_CONFIG"]

TAILS = ("hold", "zero")
PREVIEW_WEIGHTS = LQRWeights(e_y_max_m=0.5, e_psi_max_rad=0.0)   # tuned on map1 (module doc)
PREVIEW_DOB_WEIGHTS = LQRWeights(e_y_max_m=0.3, e_psi_max_rad=0.3)  # preview-dob's, tuned with its DOB on map1


@dataclass(frozen=True)
class PreviewConfig(Checked):
    """Preview horizon and the road model beyond it (see the module doc)."""

    horizon_steps: int = bounded(30, 0, 2000)   # N previewed samples, one per control step (0: plain LQR)
    tail: Literal["hold", "zero"] = "hold"

    def _check(self):
        if self.tail not in TAILS:
            raise ConfigError(f"; allowed one of {', '.join(TAILS)}", field="tail", value=self.tail)


PREVIEW_DOB_CONFIG = PreviewConfig(horizon_steps=20)   # preview-dob's window, tuned with its DOB on map1


def _riccati(model: BicycleModel, weights: LQRWeights) -> tuple[np.ndarray, np.ndarray]:
    """(K, P) of the LQR on (Phi, Gamma); K is :func:`design_lqr`'s (Schur-checked)."""
    import scipy.linalg

    Q, R = weights.matrices()
    K = design_lqr(model, weights)
    P = scipy.linalg.solve_discrete_are(model.Phi, model.Gamma, Q, R)
    return K, P


def preview_gains(model: BicycleModel, weights: LQRWeights = PREVIEW_WEIGHTS,
                  config: PreviewConfig = PreviewConfig()) -> tuple[np.ndarray, np.ndarray]:
    """``(K, Kp)``: the LQR gain (1x4) and the N preview gains on (kappa_k, ..., kappa_{k+N-1}) [rad m]."""
    K, P = _riccati(model, weights)
    N = config.horizon_steps
    Phi, Gamma = model.Phi, model.Gamma
    _, R = weights.matrices()
    W = 1.0 / float(R[0, 0] + Gamma[:, 0] @ P @ Gamma[:, 0])
    Ac_T = (Phi - Gamma @ K).T
    v = P @ model.Gamma2[:, 0] * model.vx_mps      # (A_c')^j P Gamma2 V, j = 0
    Kp = np.zeros(N)
    for j in range(N):
        Kp[j] = W * float(Gamma[:, 0] @ v)
        if j < N - 1:
            v = Ac_T @ v
    if N and config.tail == "hold":
        Kp[-1] = W * float(Gamma[:, 0] @ np.linalg.solve(np.eye(4) - Ac_T, v))
    return K, Kp


def augmented_system(model: BicycleModel, weights: LQRWeights, horizon_steps: int, tail: str = "zero"):
    """``(A_a, B_a, Q_a, R)`` of the preview-augmented model, state z = (x, p_0, ..., p_{N-1})."""
    N = horizon_steps
    n = 4 + N
    A = np.zeros((n, n))
    A[:4, :4] = model.Phi
    if N:
        A[:4, 4] = model.Gamma2[:, 0] * model.vx_mps
        for j in range(N - 1):
            A[4 + j, 5 + j] = 1.0
        if tail == "hold":
            A[n - 1, n - 1] = 1.0
    B = np.zeros((n, 1))
    B[:4] = model.Gamma
    Q, R = weights.matrices()
    Qa = np.zeros((n, n))
    Qa[:4, :4] = Q
    return A, B, Qa, R


@njit(cache=True)
def _preview_sum(s_m, step_m, gains, road_s, road_curvature, start):
    """sum_j gains[j] * kappa(s_m + j step_m), kappa linear between the road's grid nodes (clamped at
    its ends, as ``numpy.interp``). ``start`` (1-element int array) caches the interval found last
    time, so a car moving forward costs a few comparisons per point. Exact, no allocation."""
    n = road_s.shape[0]
    i = start[0]
    if i < 0 or i >= n - 1 or road_s[i] > s_m:      # jumped back (a new run): binary search
        lo, hi = 0, n - 1
        while hi - lo > 1:
            mid = (lo + hi) // 2
            if road_s[mid] <= s_m:
                lo = mid
            else:
                hi = mid
        i = lo
    while i < n - 2 and road_s[i + 1] <= s_m:
        i += 1
    start[0] = i
    total = 0.0
    for j in range(gains.shape[0]):
        x = s_m + j * step_m
        while i < n - 2 and road_s[i + 1] <= x:
            i += 1
        if x <= road_s[0]:
            k = road_curvature[0]
        elif x >= road_s[n - 1]:
            k = road_curvature[n - 1]
        else:
            s0 = road_s[i]
            k = road_curvature[i] + (road_curvature[i + 1] - road_curvature[i]) * (x - s0) / (road_s[i + 1] - s0)
        total += gains[j] * k
    return total


class PreviewController(Controller):
    """-K x - sum_j K_p,j kappa(s + j V_x T_s); the road's curvature comes from ``reset(road)``.

    ``schedule_mps``: design speeds [m/s] to schedule K, the preview gains and the window's spacing over
    the measured speed (module doc), or None for the fixed design at ``model.vx_mps``.
    """

    name = "preview"

    def __init__(self, model: BicycleModel, weights: LQRWeights = PREVIEW_WEIGHTS,
                 config: PreviewConfig = PreviewConfig(), schedule_mps: tuple[float, ...] | None = None):
        self.model = model
        self.weights = weights
        self.config = config
        self.K, self.Kp = preview_gains(model, weights, config)
        self._k1, self._k2, self._k3, self._k4 = (float(v) for v in self.K.ravel())
        self.schedule_mps = schedule_mps
        self._sched = (GainSchedule.design(model, schedule_mps,
                                           lambda m: np.concatenate(preview_gains(m, weights, config), axis=None))
                       if schedule_mps else None)
        self._ts_s = float(model.ts_s)
        self._step_m = float(model.vx_mps * model.ts_s)
        self._offsets_m = np.arange(config.horizon_steps) * self._step_m
        self._road_s = self._road_curvature = None
        self._start = np.zeros(1, dtype=np.int64)

    def feedback_gain(self, model: BicycleModel) -> np.ndarray:
        """K (1x4) this controller designs on ``model`` (a disturbance observer schedules with it)."""
        return preview_gains(model, self.weights, self.config)[0]

    def reset(self, road=None, seed=None) -> None:
        """Take the road's curvature (its dense grid, on which curvature is piecewise linear)."""
        if self.config.horizon_steps == 0:
            return
        if road is None:
            raise ConfigError("the preview controller needs a road (its curvature ahead)")
        self._road_s = np.ascontiguousarray(road.s_m, dtype=float)
        self._road_curvature = np.ascontiguousarray(road.curvature_1pm, dtype=float)
        self._start[0] = -1
        self._range_m = None

    def attach_sensors(self, sensors) -> None:
        """Through sensors (:func:`neurodob.sim.rollout.rollout` calls this after ``reset``): the window is
        seen no further than the camera's ``range_m`` [m]; samples beyond it read the curvature at the range.
        (The built-in windows, 30 and 20 samples of 0.14 m at 50 km/h, lie well inside every preset's range.)"""
        self._range_m = sensors.cfg.camera.range_m

    def previewed_curvature(self, s_m: float) -> np.ndarray:
        """(kappa(s), kappa(s + V T_s), ...) [1/m]; beyond the road's end its last value."""
        return np.interp(s_m + self._offsets_m, self._road_s, self._road_curvature)

    def gains_at(self, vx_mps: float) -> tuple[np.ndarray, np.ndarray]:
        """``(K, Kp)`` at speed ``vx_mps`` [m/s]: interpolated on the schedule, else the fixed design."""
        if self._sched is None:
            return self.K.ravel(), self.Kp
        g = self._sched.at(vx_mps)
        return g[:4], g[4:]

    def _clipped_preview(self, s_m: float, step_m: float, gains) -> float | None:
        """Kp . p with the window clipped at the camera's range, or None when the range does not bind."""
        r = getattr(self, "_range_m", None)
        if r is None or (len(gains) - 1) * step_m <= r:
            return None
        d = np.minimum(np.arange(len(gains)) * step_m, r)
        return float(np.dot(gains, np.interp(s_m + d, self._road_s, self._road_curvature)))

    def step(self, obs) -> float:
        """-K x - Kp . p [rad] (K, Kp and the window's spacing at the measured speed when scheduled)."""
        if type(obs) is not np.ndarray or len(obs) != N_OBS:  # one line for a wrong vector, not an IndexError
            obs = check_observation(obs, f"{type(self).__name__}.step(obs)")
        o = obs.tolist()
        if self._sched is not None:
            v = o[SPEED]
            g = self._sched.at(v)
            k1, k2, k3, k4 = g[:4].tolist()
            u = -(k1 * o[E_Y] + k2 * o[E_Y_DOT] + k3 * o[E_PSI] + k4 * o[E_PSI_DOT])
            if self._road_s is not None:
                step_m = max(v, 0.0) * self._ts_s
                clipped = self._clipped_preview(o[S], step_m, g[4:])
                u -= clipped if clipped is not None else _preview_sum(o[S], step_m, g[4:], self._road_s,
                                                                      self._road_curvature, self._start)
            return u
        u = -(self._k1 * o[E_Y] + self._k2 * o[E_Y_DOT] + self._k3 * o[E_PSI] + self._k4 * o[E_PSI_DOT])
        if self._road_s is not None:
            clipped = self._clipped_preview(o[S], self._step_m, self.Kp)
            u -= clipped if clipped is not None else _preview_sum(o[S], self._step_m, self.Kp, self._road_s,
                                                                  self._road_curvature, self._start)
        return u
