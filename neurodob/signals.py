"""Names and indices of the signals every controller sees.

The lean runner and the dm_control tasks hand controllers one flat ``numpy`` observation vector
(float64) in this order; use the index constants, never string lookups, in a control loop.
"""
from __future__ import annotations

OBS_NAMES = (
    "e_y",                # lateral error of the CG from the lane centre, left positive [m]
    "e_y_dot",            # v_y + V_x e_psi [m/s]
    "e_psi",              # heading error psi - psi_road(s) [rad]
    "e_psi_dot",          # r - V_x kappa(s) [rad/s]
    "speed",              # longitudinal speed V_x [m/s]
    "yaw_rate",           # r [rad/s]
    "curvature",          # road curvature at the car, left positive [1/m]
    "curvature_preview",  # road curvature at s + preview distance [1/m]
    "steer_applied",      # road-wheel angle actually applied (after delay, lag, limits) [rad]
    "s",                  # arc length along the road [m]
    "x",                  # world position of the CG [m]
    "y",                  # [m]
    "psi",                # world yaw [rad]
    "v_y",                # lateral velocity in the body frame [m/s]
    "time",               # [s]
)
OBS_INDEX = {n: i for i, n in enumerate(OBS_NAMES)}
N_OBS = len(OBS_NAMES)
(E_Y, E_Y_DOT, E_PSI, E_PSI_DOT, SPEED, YAW_RATE, CURVATURE, CURVATURE_PREVIEW, STEER_APPLIED, S, X, Y, PSI,
 V_Y, TIME) = range(N_OBS)
ERROR_STATE = slice(E_Y, E_PSI_DOT + 1)  # obs[ERROR_STATE] is the bicycle-model state x


def check_observation(obs, who: str = "controller.step(obs)"):
    """``obs`` if it is the observation vector (1-D, :data:`N_OBS` real numbers), else one
    :class:`~neurodob.errors.InputError` line naming ``who`` and the layout (``step(np.zeros(2))`` gave an
    IndexError deep in a controller). Cheap enough for a controller's reset or first step."""
    import numpy as np

    from neurodob.errors import InputError

    shape = getattr(obs, "shape", None)
    kind = getattr(getattr(obs, "dtype", None), "kind", None)
    if shape == (N_OBS,) and kind in ("f", "i", "u"):
        return obs
    if shape is None and isinstance(obs, (list, tuple)):
        try:
            arr = np.asarray(obs, dtype=np.float64)
        except (TypeError, ValueError):
            arr = None
        if arr is not None and arr.shape == (N_OBS,):
            return arr
        shape = (len(obs),)
    got = f"shape {tuple(shape)}" if shape is not None else type(obs).__name__
    if shape == (N_OBS,):
        got = f"dtype {obs.dtype}"
    raise InputError(f"{who}: expected the observation vector of neurodob.signals, {N_OBS} real numbers "
                     f"({', '.join(OBS_NAMES[:4])}, ..., {OBS_NAMES[-1]}); got {got}")
