"""The paper's LQR (delta = -K x) and LQR with Rajamani's curvature feed-forward.

Both design on the *nominal* bicycle model (:meth:`BicycleModel.from_plant`), forward-Euler at
T_s, with :func:`neurodob.lqr.design_lqr` (python-control ``dlqr``; the closed loop Phi - Gamma K
is checked to be Schur when the controller is built).

Plain LQR leaves a steady lateral offset on a curve of curvature kappa:
``e_y,ss = -delta_ff / k1`` (k1 the e_y gain), because the regulator has to produce the steady
steer delta_ff from an error. The feed-forward (Rajamani, *Vehicle Dynamics and Control*, ch. 3.2)

    delta_ff = L kappa + K_v V_x^2 kappa - k3 (l_r kappa - l_f m V_x^2 kappa / (2 C_ar L)),
    K_v = l_r m / (2 C_af L) - l_f m / (2 C_ar L),

supplies it, so the steady e_y is 0; the steady heading error
``e_psi,ss = -l_r kappa + l_f m V_x^2 kappa / (2 C_ar L)`` (the sideslip) remains. Signs: kappa > 0
is a left curve, e_y > 0 left of the centre, delta > 0 steers left, as in :mod:`neurodob.bicycle`.
kappa is ``obs[KAPPA]`` (the road's curvature at the car) and V_x the measured ``obs[SPEED]``.
"""
from __future__ import annotations

from neurodob.bicycle import BicycleModel
from neurodob.controllers.base import Controller
from neurodob.lqr import LQRWeights, design_lqr
from neurodob.signals import E_PSI, E_PSI_DOT, E_Y, E_Y_DOT, KAPPA, SPEED

__all__ = ["LQRController", "LQRFeedforwardController", "feedforward_coefficients"]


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

    def __init__(self, model: BicycleModel, weights: LQRWeights = LQRWeights()):
        self.model = model
        self.weights = weights
        self.K = design_lqr(model, weights)               # (1, 4), Schur-checked
        self._k1, self._k2, self._k3, self._k4 = (float(v) for v in self.K.ravel())

    @classmethod
    def from_plant(cls, plant_cfg, weights: LQRWeights = LQRWeights()) -> "LQRController":
        """Design on the nominal model of ``plant_cfg`` (its speed and control period)."""
        return cls(BicycleModel.from_plant(plant_cfg), weights)

    def reset(self, road=None, seed=None) -> None:
        """Stateless: nothing to reset."""

    def step(self, obs) -> float:
        """-K x [rad]."""
        obs = obs.tolist()  # python floats: ~4x faster than numpy scalar arithmetic
        return -(self._k1 * obs[E_Y] + self._k2 * obs[E_Y_DOT] + self._k3 * obs[E_PSI]
                 + self._k4 * obs[E_PSI_DOT])


class LQRFeedforwardController(LQRController):
    """-K x + delta_ff(kappa, V_x) (Rajamani ch. 3): zero steady e_y on a constant curve."""

    name = "lqr-ff"

    def __init__(self, model: BicycleModel, weights: LQRWeights = LQRWeights()):
        super().__init__(model, weights)
        self._c0, self._c2 = feedforward_coefficients(model, self._k3)

    def feedforward(self, kappa_1pm: float, vx_mps: float) -> float:
        """delta_ff [rad] for curvature ``kappa_1pm`` [1/m] at speed ``vx_mps`` [m/s]."""
        return (self._c0 + self._c2 * vx_mps * vx_mps) * kappa_1pm

    def step(self, obs) -> float:
        """-K x + delta_ff [rad]."""
        obs = obs.tolist()
        v = obs[SPEED]
        return ((self._c0 + self._c2 * v * v) * obs[KAPPA]
                - (self._k1 * obs[E_Y] + self._k2 * obs[E_Y_DOT] + self._k3 * obs[E_PSI]
                   + self._k4 * obs[E_PSI_DOT]))
