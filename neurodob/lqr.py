"""LQR design on the forward-Euler bicycle error model, exactly as the paper (delta_LQR = -K x).

Weights follow Bryson's rule: Q_ii = 1/x_i,max^2, R = 1/u_max^2, with defaults e_y,max = 0.5 m,
e_psi,max = 0.1 rad (derivative states unweighted) and u_max = 0.1 rad, i.e. Q = diag(4, 0, 100, 0),
R = 100, equivalently Q = diag(0.04, 0, 1, 0), R = 1.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from neurodob.bicycle import BicycleModel
from neurodob.config import check_range
from neurodob.errors import ConfigError


@dataclass(frozen=True)
class LQRWeights:
    """Bryson-style maxima; a zero maximum means that state is not weighted."""

    e_y_max_m: float = 0.5
    e_y_dot_max_mps: float = 0.0
    e_psi_max_rad: float = 0.1
    e_psi_dot_max_radps: float = 0.0
    steer_max_rad: float = 0.1

    def __post_init__(self):
        for name in ("e_y_max_m", "e_y_dot_max_mps", "e_psi_max_rad", "e_psi_dot_max_radps"):
            check_range(f"lqr.{name}", getattr(self, name), 0.0, 100.0)
        check_range("lqr.steer_max_rad", self.steer_max_rad, 0.0, 10.0, lo_open=True)
        if self.e_y_max_m == 0.0 and self.e_psi_max_rad == 0.0:
            raise ConfigError("lqr.e_y_max_m and lqr.e_psi_max_rad cannot both be 0 (nothing to regulate)")

    def matrices(self) -> tuple[np.ndarray, np.ndarray]:
        maxima = (self.e_y_max_m, self.e_y_dot_max_mps, self.e_psi_max_rad, self.e_psi_dot_max_radps)
        q = [0.0 if v == 0.0 else 1.0 / v**2 for v in maxima]
        return np.diag(q), np.array([[1.0 / self.steer_max_rad**2]])


def design_lqr(model: BicycleModel, weights: LQRWeights = LQRWeights()) -> np.ndarray:
    """Gain K (1x4) of ``control.dlqr`` on (Phi, Gamma); raises unless Phi - Gamma K is Schur."""
    import control as ct

    Q, R = weights.matrices()
    K, _, _ = ct.dlqr(model.Phi, model.Gamma, Q, R)
    K = np.asarray(K, dtype=float).reshape(1, 4)
    rho = max(abs(np.linalg.eigvals(model.Phi - model.Gamma @ K)))
    if not rho < 1.0 or not math.isfinite(rho):
        raise ConfigError(f"LQR closed loop is not Schur (spectral radius {rho:.6f}); check weights and speed")
    return K
