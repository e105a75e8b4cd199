"""A lane-coordinate Kalman filter on the paper's bicycle model, with camera-latency compensation.

State (6): ``z = [e_y, e_y_dot, e_psi, e_psi_dot, kappa, b_r]`` in [m, m/s, rad, rad/s, 1/m, rad/s]: the four
error states of :class:`~neurodob.vehicle.bicycle.BicycleModel`, the road curvature at the car (a random walk)
and the gyro's slowly varying bias (first-order Gauss-Markov with the IMU's correlation time). Input: the
measured road-wheel angle delta. Model, per control period T (exact zero-order-hold discretisation of the
continuous error model at the measured speed V, rebuilt when V leaves its ``speed_grid_mps`` cell)::

    x[k+1]     = Phi x[k] + Gamma delta[k] + Gamma2 V kappa[k] + w_x      (psi_dot_des = V kappa)
    kappa[k+1] = kappa[k] + w_kappa
    b[k+1]     = a b[k] + w_b,  a = exp(-T/tau_b)

Measurements: the camera's ``(e_y, e_psi, kappa)`` (noise from the profile) and the gyro's
``r = e_psi_dot + V kappa + b`` (the tracker's own definition e_psi_dot = r - V kappa).

Latency (the method of Kim, Kang and Ahn, "Delay-Compensated Lane-Coordinate Vehicle State Estimation Using
Low-Cost Sensors", Sensors 25(19) 6251, 2025, sec. 3.4: predict the state through the camera's processing delay
with the vehicle model and the logged inputs): the filter keeps, for the last few control steps, its prior
(state and covariance), the steering input, the speed and the gyro samples. A camera frame captured at step
``c`` and delivered ``d`` steps later is fused at ``c`` into the stored prior of ``c``, and the filter re-runs
prediction and gyro updates from ``c`` to the newest gyro sample (exact re-processing: the result is the
filter that had every measurement on time, in order). The gyro's own latency is handled the same way: the
filter's fusion time lags "now" by the gyro latency and the estimate handed to the controller is predicted
from there to now with the logged steering inputs. With ``compensate_latency: false`` a frame is fused as if
captured at the fusion time (the usual uncompensated filter), everything else equal.

A lane-lost episode (no frames) is a stretch without camera updates: the filter predicts through it, its
covariance growing. The covariance is consistent when the process noise covers the plant's departure from the
nominal model; :func:`neurodob.sensing.metrics.sensing_metrics` measures it (NEES).

Cost: the whole step (prediction, updates, any re-run and the prediction to now) is one compiled function,
:func:`filter_advance`, on preallocated buffers (:class:`LaneKalmanFilter` keeps them; the per-step sensor model of
:class:`~neurodob.sensing.sensors.Sensors` calls the same function inside its own compiled step, so a control step
through the sensors is one call from Python). :class:`neurodob.sensing.reference.ReferenceKalmanFilter` is the
same filter in plain numpy, kept as the reference the compiled one is tested against (to 1e-12).

Storage (one run's state, no allocation per step): ``kb`` (float, ``M + 6`` slabs of 8 x 6: row 0 a state, rows
1-6 its covariance, row 7 the step's inputs and measurements): slabs ``0 .. M-1`` are the ring of the last ``M``
control steps (the prior at that step; the steering input, the speed, the gyro sample and the camera frame fused
there); slab ``M`` the posterior at the fusion time, ``M + 1`` the estimate now, ``M + 2`` the constants (row 0 the
camera's and the gyro's noise variances, rows 1-6 ``Q``), ``M + 3 ..`` scratch. ``ki`` (int, ``M + 1`` rows): per
ring step the tag of its prior, its model row, the tags of its gyro sample and camera frame; row ``M`` the fusion
time, the first fusion time, the latency switch and the gyro delay. ``ftab`` (float, rows of ``[F | G]``, 6 x 7):
the model per speed cell, ``cellmap`` (int) a speed cell's row of ``ftab`` (-1: not built yet); both shared by the
process's filters of the same model, period, bias decay and speed grid (:class:`_ModelTable`).
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from neurodob.vehicle.bicycle import BicycleModel

__all__ = ["LaneKalmanFilter", "N_STATE", "STATE_NAMES", "zoh_matrices", "filter_advance", "process_noise"]

STATE_NAMES = ("e_y", "e_y_dot", "e_psi", "e_psi_dot", "curvature", "yaw_rate_bias")
N_STATE = 6
MIN_MODEL_SPEED_MPS = 1.0   # the error model has 1/V terms: below this the model is held at this speed [m/s]
STD_FLOOR = 1e-9   # measurement noise std used for an exact sensor (its unit): keeps the covariance positive definite


def zoh_matrices(model: BicycleModel, vx_mps: float, ts_s: float) -> tuple[np.ndarray, np.ndarray]:
    """(F, G) of the augmented state at speed ``vx_mps``: exact ZOH discretisation of (A, B, B2 V) over ``ts_s``,
    the curvature a random walk, the bias row left for the caller (identity here)."""
    from dataclasses import replace

    from scipy.linalg import expm

    A, B, B2 = replace(model, vx_mps=float(vx_mps)).matrices
    M = np.zeros((6, 6))
    M[:4, :4] = A
    M[:4, 4] = B[:, 0]
    M[:4, 5] = B2[:, 0] * vx_mps
    E = expm(M * ts_s)
    F = np.eye(N_STATE)
    F[:4, :4] = E[:4, :4]
    F[:4, 4] = E[:4, 5]       # psi_dot_des = V kappa enters through kappa (state 4)
    G = np.zeros(N_STATE)
    G[:4] = E[:4, 4]
    return F, G


_ZOH_CACHE: dict = {}     # (model, speed [m/s], period [s], a_b) -> [F | G] (6 x 7): shared by the process's filters
_ZOH_CACHE_MAX = 4096


def _model_block(model: BicycleModel, vx_mps: float, ts_s: float, a_b: float) -> np.ndarray:
    """[F | G] of the filter at speed ``vx_mps`` with the bias decay ``a_b`` (read-only; built once per process).
    Checked for the structure the compiled prediction relies on (:func:`_predict`)."""
    key = (model, float(vx_mps), float(ts_s), float(a_b))
    block = _ZOH_CACHE.get(key)
    if block is None:
        F, G = zoh_matrices(model, vx_mps, ts_s)
        F[5, 5] = a_b
        if not (np.all(F[:4, 5] == 0.0) and np.array_equal(F[4], np.eye(N_STATE)[4]) and np.all(F[5, :5] == 0.0)
                and np.all(G[4:] == 0.0)):   # what the compiled prediction leaves out
            raise AssertionError("LaneKalmanFilter: the model's F and G lost their structure")
        block = np.concatenate([F, G[:, None]], axis=1)
        block.flags.writeable = False
        if len(_ZOH_CACHE) >= _ZOH_CACHE_MAX:
            _ZOH_CACHE.clear()
        _ZOH_CACHE[key] = block
    return block


def process_noise(kalman, dt_s: float, a_b: float, bias_std_radps: float) -> np.ndarray:
    """Q (6 x 6) per control period ``dt_s``: continuous white noise on the accelerations integrated over the
    period (the exact discrete covariance of a double integrator: dt^3/3, dt^2/2, dt), a random walk of the
    curvature, the Gauss-Markov bias (``a_b = exp(-dt/tau_b)``)."""
    dt = float(dt_s)
    Q = np.zeros((N_STATE, N_STATE))
    for i, q in ((0, kalman.lateral_accel_std_mps2 ** 2), (2, kalman.yaw_accel_std_radps2 ** 2)):
        Q[i, i] = q * dt ** 3 / 3.0
        Q[i, i + 1] = Q[i + 1, i] = q * dt ** 2 / 2.0
        Q[i + 1, i + 1] = q * dt
    Q[4, 4] = kalman.curvature_rate_std_1pm_per_s ** 2 * dt
    Q[5, 5] = (1.0 - a_b ** 2) * bias_std_radps ** 2
    return Q


class _ModelTable:
    """The filter's models ``[F | G]`` per speed cell for one (model, period, bias decay, speed grid), shared by the
    process's filters of those (a run's sensors find the cells earlier runs built). Grow-only: ``ftab`` and
    ``cellmap`` are replaced by larger arrays when full, and a row, once given, keeps its model."""

    def __init__(self, model: BicycleModel, dt_s: float, a_b: float, grid_mps: float):
        self.model, self.dt_s, self.a_b, self.grid_mps = model, dt_s, a_b, grid_mps
        self.ftab = np.zeros((16, N_STATE, N_STATE + 1))
        self.cellmap = np.full(0, -1, np.int64)
        self.n_rows = 0

    def row(self, cell: int) -> int:
        """The row of ``ftab`` holding speed cell ``cell``'s model, built when new."""
        if cell < len(self.cellmap):
            row = int(self.cellmap[cell])
            if row >= 0:
                return row
        else:
            grown = np.full(max(2 * len(self.cellmap), cell + 16), -1, np.int64)
            grown[:len(self.cellmap)] = self.cellmap
            self.cellmap = grown
        block = _model_block(self.model, cell * self.grid_mps, self.dt_s, self.a_b)
        row = self.n_rows
        if row == len(self.ftab):
            grown = np.zeros((2 * len(self.ftab), N_STATE, N_STATE + 1))
            grown[:row] = self.ftab
            self.ftab = grown
        self.ftab[row] = block
        self.n_rows = row + 1
        self.cellmap[cell] = row
        return row


_TABLES: dict = {}


def _table_for(model: BicycleModel, dt_s: float, a_b: float, grid_mps: float) -> _ModelTable:
    key = (model, float(dt_s), float(a_b), float(grid_mps))
    table = _TABLES.get(key)
    if table is None:
        if len(_TABLES) >= 256:
            _TABLES.clear()
        table = _TABLES[key] = _ModelTable(*key)
    return table


# --- the layout of the buffers (module docstring) -----------------------------------------------------------------
KB_SLAB = (8, N_STATE)
_AUX = 7                                                      # row of a slab: the step's inputs and measurements
_U, _V, _IMU_Z, _CAM_Z = 0, 1, 2, 3                           # its columns
_ROW_POST, _ROW_NOW, _ROW_CONST, _ROW_W1, _ROW_W2, _ROW_WT = range(6)   # rows of kb after the ring (+ M)
KB_EXTRA = 6
_PTAG, _CELL, _IMU_TAG, _CAM_TAG = range(4)                   # columns of ki
_F, _F0, _COMP, _DIMU = range(4)                              # ki[M]
_NONE = -(1 << 62)


@njit(cache=True, inline="always")
def _predict(x, P, FG, u, Q, xo, Po, T):
    """xo = F x + G u, Po = F P F' + Q with FG = [F | G] (6 x 7); T is scratch (xo, Po, T may not alias x, P).

    F has the structure :meth:`LaneKalmanFilter._cell_of` builds: rows 0-3 act on states 0-4 (the error states
    and the curvature; the gyro bias does not enter the dynamics), row 4 is the curvature's random walk (e_4'),
    row 5 the bias's decay (a_b e_5'), and G is zero in rows 4 and 5. The terms with an exact zero are left out:
    the same sums, in the same order, as the full products."""
    for i in range(4):
        acc = FG[i, 6] * u
        for j in range(5):
            acc += FG[i, j] * x[j]
        xo[i] = acc
        for j in range(6):
            t = 0.0
            for m in range(5):
                t += FG[i, m] * P[m, j]
            T[i, j] = t
    xo[4] = x[4]
    a_b = FG[5, 5]
    xo[5] = a_b * x[5]
    for j in range(6):
        T[4, j] = P[4, j]
        T[5, j] = a_b * P[5, j]
    for i in range(6):
        for j in range(i, 6):
            t = Q[i, j]
            if j < 4:
                for m in range(5):
                    t += T[i, m] * FG[j, m]
            elif j == 4:
                t += T[i, 4]
            else:
                t += T[i, 5] * a_b
            Po[i, j] = t
            Po[j, i] = t


@njit(cache=True, inline="always")
def _update_imu(x, P, v, z, r, ph):
    """Scalar update with h = [0, 0, 0, 1, v, 1] (gyro: e_psi_dot + V kappa + bias), in place (ph: scratch)."""
    n = x.shape[0]
    for i in range(n):
        ph[i] = P[i, 3] + v * P[i, 4] + P[i, 5]
    s = ph[3] + v * ph[4] + ph[5] + r
    if s <= 0.0:
        return
    y = z - (x[3] + v * x[4] + x[5])
    for i in range(n):
        x[i] += ph[i] / s * y
    for i in range(n):
        for j in range(n):
            P[i, j] -= ph[i] * ph[j] / s


@njit(cache=True, inline="always")
def _update_scalar(x, P, i, z, r, k):
    """Update with a measurement of state ``i`` (noise variance r), in place (k: scratch)."""
    n = x.shape[0]
    s = P[i, i] + r
    if s <= 0.0:
        return
    for a in range(n):
        k[a] = P[a, i] / s
    y = z - x[i]
    for a in range(n):
        x[a] += k[a] * y
    # Joseph form (I - k e_i') P (I - k e_i')' + r k k': stays positive semi-definite at any r
    for a in range(n):
        pia = P[i, a]
        for b in range(n):
            P[b, a] -= k[b] * pia
    for a in range(n):
        pai = P[a, i]
        for b in range(n):
            P[a, b] -= pai * k[b]
    for a in range(n):
        for b in range(n):
            P[a, b] += r * k[a] * k[b]


@njit(cache=True, inline="always")
def _fuse(j, M, x, P, kb, ki, scratch):
    """The measurements fused at step ``j``: the camera frame (e_y, e_psi, kappa = states 0, 2, 4, diagonal noise,
    three sequential scalar updates: the joint update's result for a diagonal R, and positive at any R), then the
    gyro sample."""
    s = j % M
    c = kb[M + _ROW_CONST, 0]
    aux = kb[s, _AUX]
    if ki[s, _CAM_TAG] == j:
        _update_scalar(x, P, 0, aux[_CAM_Z], c[0], scratch)
        _update_scalar(x, P, 2, aux[_CAM_Z + 1], c[1], scratch)
        _update_scalar(x, P, 4, aux[_CAM_Z + 2], c[2], scratch)
    if ki[s, _IMU_TAG] == j:
        _update_imu(x, P, aux[_V], aux[_IMU_Z], c[3], scratch)


@njit(cache=True, inline="always")
def _copy_slab(src, dst):
    """The state and covariance (rows 0-6) of slab ``src`` into ``dst``."""
    for a in range(7):
        for b in range(6):
            dst[a, b] = src[a, b]


@njit(cache=True)
def filter_advance(k, u, v, row, has_imu, imu, has_cam, cam_step, z0, z1, z2, kb, ki, ftab):
    """One filter step (:meth:`LaneKalmanFilter.step`) on the buffers of the module docstring: the steering ``u``
    [rad] and speed ``v`` [m/s] measured at ``k`` (model row ``row`` of ``ftab``), the gyro sample ``imu`` [rad/s]
    delivered at ``k`` when ``has_imu``, the camera frame ``(z0, z1, z2)`` captured at ``cam_step`` when
    ``has_cam``. Afterwards slab ``M + 1`` of ``kb`` holds the estimate at ``k``."""
    M = kb.shape[0] - KB_EXTRA
    f_old = ki[M, _F]
    f0 = ki[M, _F0]
    s = k % M
    kb[s, _AUX, _U] = u
    kb[s, _AUX, _V] = v
    ki[s, _CELL] = row
    f_new = k - ki[M, _DIMU]
    if has_imu:
        i = f_new % M
        ki[i, _IMU_TAG] = f_new
        kb[i, _AUX, _IMU_Z] = imu
    replay = _NONE
    if has_cam:
        c = cam_step if ki[M, _COMP] != 0 else f_new
        if c < f0:
            c = f0
        if c < f_new - M + 2:
            c = f_new - M + 2
        i = c % M
        ki[i, _CAM_TAG] = c
        kb[i, _AUX, _CAM_Z] = z0
        kb[i, _AUX, _CAM_Z + 1] = z1
        kb[i, _AUX, _CAM_Z + 2] = z2
        if c <= f_old:
            replay = c
    Q = kb[M + _ROW_CONST, 1:7]
    post = kb[M + _ROW_POST]
    xf = post[0]
    Pf = post[1:7]
    w = kb[M + _ROW_W1]
    x = w[0]
    P = w[1:7]
    w2 = kb[M + _ROW_W2]
    T = kb[M + _ROW_WT, 1:7]
    scratch = kb[M + _ROW_WT, 0]
    j = _NONE
    if replay > _NONE:
        j = replay
        _copy_slab(kb[j % M], w)
    elif f_new > f_old:
        s = f_old % M
        _predict(xf, Pf, ftab[ki[s, _CELL]], kb[s, _AUX, _U], Q, x, P, T)
        j = f_new
        _copy_slab(w, kb[j % M])
        ki[j % M, _PTAG] = j
    if j > _NONE:
        while True:
            _fuse(j, M, x, P, kb, ki, scratch)
            if j >= f_new:
                break
            s = j % M
            j += 1
            nxt = kb[j % M]          # the prior at j + 1 is predicted into its ring slab, then copied to fuse
            _predict(x, P, ftab[ki[s, _CELL]], kb[s, _AUX, _U], Q, nxt[0], nxt[1:7], T)
            ki[j % M, _PTAG] = j
            _copy_slab(nxt, w)
        _copy_slab(w, post)
    src = post
    flip = 0
    for j in range(f_new, k):       # from the fusion time to now with the logged inputs (w and w2 in turn)
        s = j % M
        dst = w if flip == 0 else w2
        _predict(src[0], src[1:7], ftab[ki[s, _CELL]], kb[s, _AUX, _U], Q, dst[0], dst[1:7], T)
        src = dst
        flip = 1 - flip
    _copy_slab(src, kb[M + _ROW_NOW])
    ki[M, _F] = f_new


class LaneKalmanFilter:
    """The filter of the module docstring. One object per run; per control step call :meth:`step`.

    Parameters
    ----------
    model : the nominal :class:`BicycleModel` (``BicycleModel.from_plant(plant_cfg)``).
    dt_s : control period [s].
    camera_std : (e_y [m], e_psi [rad], kappa [1/m]) standard deviations of a camera frame.
    yaw_rate_std_radps, bias_std_radps, bias_time_constant_s : the gyro's white noise, bias std and correlation time.
    camera_delay_steps, imu_delay_steps : latencies in control steps.
    kalman : a :class:`~neurodob.sensing.config.KalmanConfig` (process noise, latency compensation).

    :attr:`x` (6) and :attr:`P` (6 x 6) are the estimate at the last step, views into the filter's buffers
    (updated in place by every step).
    """

    def __init__(self, model: BicycleModel, dt_s: float, camera_std, yaw_rate_std_radps: float,
                 bias_std_radps: float, bias_time_constant_s: float, camera_delay_steps: int, imu_delay_steps: int,
                 kalman):
        self.model = model
        self.dt_s = float(dt_s)
        self.kalman = kalman
        self.compensate = bool(kalman.compensate_latency)
        sy, sp, sk = (max(float(v), STD_FLOOR) for v in camera_std)
        self.R_cam = np.diag([sy * sy, sp * sp, sk * sk])
        self.R_r = max(float(yaw_rate_std_radps), STD_FLOOR) ** 2
        self.a_b = math.exp(-self.dt_s / bias_time_constant_s)
        self.bias_std = float(bias_std_radps)
        self.Q = process_noise(kalman, self.dt_s, self.a_b, self.bias_std)
        self.d_cam = int(camera_delay_steps)
        self.d_imu = int(imu_delay_steps)
        self.M = M = max(self.d_cam, self.d_imu) + 3     # ring length: the oldest step a delayed frame can need
        self._grid = kalman.speed_grid_mps
        self.kb = np.zeros((M + KB_EXTRA, *KB_SLAB))
        self.ki = np.zeros((M + 1, 4), np.int64)
        const = self.kb[M + _ROW_CONST]
        const[1:7] = self.Q
        const[0, 0:3] = np.diag(self.R_cam)
        const[0, 3] = self.R_r
        self.ki[M, _COMP] = int(self.compensate)
        self.ki[M, _DIMU] = self.d_imu
        self._table = _table_for(model, self.dt_s, self.a_b, self._grid)   # (a copy of the filter keeps its own)
        self.x = self.kb[M + _ROW_NOW, 0]       # views: the estimate at "now" (predicted from the fusion time)
        self.P = self.kb[M + _ROW_NOW, 1:7]
        self.P[:, :] = np.eye(N_STATE)

    def adopt_buffers(self, kb: np.ndarray, ki: np.ndarray) -> None:
        """Keep the state in ``kb`` and ``ki`` (arrays of :attr:`kb`'s and :attr:`ki`'s shapes, e.g. views into a
        caller's larger buffers) from now on; their content is copied over."""
        if kb.shape != self.kb.shape or ki.shape != self.ki.shape:
            raise ValueError(f"LaneKalmanFilter.adopt_buffers: shapes {kb.shape}, {ki.shape}; "
                             f"need {self.kb.shape}, {self.ki.shape}")
        kb[...] = self.kb
        ki[...] = self.ki
        self.kb, self.ki = kb, ki
        self.x = kb[self.M + _ROW_NOW, 0]
        self.P = kb[self.M + _ROW_NOW, 1:7]

    def __getstate__(self):        # a copy or a pickle: the estimate's views are made anew
        return {k: v for k, v in self.__dict__.items() if k not in ("x", "P")}

    def __setstate__(self, state):
        self.__dict__.update(state)
        self.x = self.kb[self.M + _ROW_NOW, 0]
        self.P = self.kb[self.M + _ROW_NOW, 1:7]

    def cell(self, v: float) -> int:
        """The speed cell of measured speed ``v`` [m/s] (the model is held at :data:`MIN_MODEL_SPEED_MPS` below it)."""
        return int(math.floor(max(v, MIN_MODEL_SPEED_MPS) / self._grid + 0.5))

    @property
    def ftab(self) -> np.ndarray:
        """The models ``[F | G]`` (rows of 6 x 7) per speed cell (:class:`_ModelTable`)."""
        return self._table.ftab

    @property
    def cellmap(self) -> np.ndarray:
        """A speed cell's row of :attr:`ftab` (-1: not built yet)."""
        return self._table.cellmap

    def _cell_of(self, v: float) -> int:
        """Row of :attr:`ftab` for speed ``v`` [m/s], built when new (the arrays may be replaced by larger ones)."""
        return self._table.row(self.cell(v))

    def matrices(self, v: float) -> tuple[np.ndarray, np.ndarray]:
        """(F, G) the filter uses at measured speed ``v`` [m/s] (copies)."""
        row = self._cell_of(v)
        return self.ftab[row, :, :N_STATE].copy(), self.ftab[row, :, N_STATE].copy()

    def reset(self, x0, P0, u0: float, v0: float) -> None:
        """Start with estimate ``x0`` (covariance ``P0``) at fusion time ``-imu_delay_steps`` (the gyro sample due
        at step 0 was captured then); the steps before the run have input ``u0`` and speed ``v0``."""
        M, kb, ki = self.M, self.kb, self.ki
        f = -self.d_imu                     # fusion time: the newest step whose gyro sample is in
        ki[M, _F] = ki[M, _F0] = f
        ki[:M, _PTAG] = ki[:M, _IMU_TAG] = ki[:M, _CAM_TAG] = _NONE
        kb[:M, _AUX, _U] = u0
        kb[:M, _AUX, _V] = v0
        ki[:M, _CELL] = self._cell_of(v0)
        post = kb[M + _ROW_POST]
        post[0] = x0
        post[1:7] = P0
        j = f % M
        kb[j, :7] = post[:7]
        ki[j, _PTAG] = f
        self.x[:] = post[0]
        self.P[:, :] = post[1:7]

    def step(self, k: int, u: float, v: float, imu, cam) -> None:
        """Advance to control step ``k``.

        ``u`` [rad] and ``v`` [m/s] are the steering angle and speed measured at ``k``; ``imu`` is the gyro
        sample [rad/s] delivered at ``k`` (captured at ``k - imu_delay_steps``) or None; ``cam`` is None or the
        delivered frame ``(capture step, (e_y, e_psi, kappa))``. Afterwards :attr:`x` and :attr:`P` are the
        estimate at ``k``.
        """
        row = self._cell_of(v)
        if cam is None:
            filter_advance(k, u, v, row, imu is not None, 0.0 if imu is None else imu, False, 0, 0.0, 0.0, 0.0,
                           self.kb, self.ki, self.ftab)
        else:
            z = cam[1]
            filter_advance(k, u, v, row, imu is not None, 0.0 if imu is None else imu, True, int(cam[0]),
                           float(z[0]), float(z[1]), float(z[2]), self.kb, self.ki, self.ftab)
