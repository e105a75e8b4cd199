"""The car seen through its sensors: the true signals vector in, the vector a controller reads out.

:class:`Sensors` takes the true observation (:mod:`neurodob.signals` layout) once per control step and writes
the measured (``estimator: none``) or estimated (``estimator: kalman``) vector in the same layout, so every
controller works unchanged. Per sensor (keys of :class:`~neurodob.sensing.config.SensorConfig`):

* **Lane camera** (``camera``): a frame is captured at ``rate_hz`` (phase-accumulated on the control grid;
  ``null`` = every step) and holds ``e_y``, ``e_psi``, the curvature at the car and the curvature
  ``preview_m`` ahead, each plus white noise (``*_noise_std_*``) and, for ``e_y`` and ``e_psi``, a slowly varying
  bias (first-order Gauss-Markov, std ``*_bias_std_*``, correlation time ``bias_time_constant_s``). It is
  delivered ``latency_s`` later (rounded to whole control steps) and held until the next one. Beyond
  ``range_m`` the lane is not seen: when ``preview_m > range_m`` the frame's preview is the curvature at
  ``range_m`` ahead, the farthest point seen. Lane-lost episodes start as a Poisson process of rate
  ``dropout_rate_per_s`` and last an exponential time of mean ``dropout_mean_duration_s``: a frame captured
  inside one is delivered empty.
* **IMU** (``imu``): yaw rate at ``rate_hz`` with white noise and a Gauss-Markov bias of std
  ``yaw_rate_bias_radps``, delivered ``latency_s`` later, held.
* **Speed** (``speed``): V_x plus white noise, every step, no latency.
* **Steering** (``steering``): the applied road-wheel angle quantised to ``resolution_rad``.

What the controller reads (indices of :mod:`neurodob.signals`):

=====================  ===============================================  =======================================
signal                 ``estimator: none``                              ``estimator: kalman``
=====================  ===============================================  =======================================
e_y, e_psi, curvature  the held camera frame                            the filter's estimate now
e_y_dot                held difference of the last two frames           the estimate
e_psi_dot              held gyro - V_meas * held camera curvature       the estimate
yaw_rate               the held gyro sample (with its bias)             e_psi_dot + V kappa of the estimate
curvature_preview      the held camera frame's                          the same (not a filter state)
speed, steer_applied   measured                                         measured
s, x, y, psi, v_y,     true (localisation and a map are not modelled    true
time                   here; the preview controller reads the map at s)
=====================  ===============================================  =======================================

**Lane lost** (the convention): the vector never holds NaN. While the newest delivered frame is empty,
:attr:`Sensors.lane_lost` is True and :attr:`Sensors.frame_age_s` grows; the camera fields keep the last
frame's values (``none``) or the filter predicts through the gap (``kalman``: no camera update, covariance
growing). A controller that wants the flag defines ``attach_sensors(sensors)``; the runner calls it once per
run and the controller then reads ``sensors.lane_lost`` in its ``step``. None of the built-in controllers
defines it: all of them (lqr, lqr-ff, dob*, preview*, driver, neurodob) drive on the held values or the
prediction (see :mod:`neurodob.sensing`).

``ideal`` (every sensor exact, immediate, at every step, no estimator: :attr:`SensorConfig.is_ideal`) copies the
true vector: bit-identical to a run without sensors.

**Cost**: a control step through the sensors is one compiled call (:func:`_sensors_step`: the biases, the
captures, the delay lines, the hold, the Kalman filter's step, the output vector and the log), on state kept in
preallocated arrays (layout below). Python keeps what is rare: the lane-lost episodes (drawn from their own
generator when one ends), the camera's curvature at the range when the preview reaches past it (the road's
``curvature_ahead``, called at each capture), refilling the noise block and building the filter's model for a new
speed cell. The noise is the same as drawn by the pure-Python model
(:class:`neurodob.sensing.reference.ReferenceSensors`, the reference the compiled step is tested against): per
step one row of 9 standard normals from the run's generator, in the same order (blocks of :data:`_BLOCK` rows),
so a seed gives the same numbers as before the step was compiled.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from neurodob import signals as S
from neurodob.seeding import seed_sequence
from neurodob.sensing.config import SensorConfig, steps_of
from neurodob.sensing.kalman import (_ROW_NOW, KB_EXTRA, KB_SLAB, MIN_MODEL_SPEED_MPS, N_STATE, LaneKalmanFilter,
                                     filter_advance)
from neurodob.vehicle.bicycle import BicycleModel

__all__ = ["Sensors", "SensingLog"]

_BLOCK = 256            # rows of standard normals drawn at once (any size gives the same stream)
(_N_EY, _N_EPSI, _N_K, _N_KP, _N_BEY, _N_BEPSI, _N_R, _N_BR, _N_V) = range(9)

# --- fs: the float state of Sensors (scalars, then the noise block, then the delay lines' values) ----------------
(_F_DT, _F_CAM_INC, _F_IMU_INC, _F_CAM_PHASE, _F_IMU_PHASE, _F_STD_EY, _F_STD_EPSI, _F_STD_K, _F_BSTD_EY,
 _F_BSTD_EPSI, _F_A_CAM, _F_W_CAM, _F_STD_R, _F_BSTD_R, _F_A_IMU, _F_W_IMU, _F_STD_V, _F_RES, _F_GRID,
 _F_BEY, _F_BEPSI, _F_BR, _F_DROP_START, _F_DROP_END, _F_KP_RANGE, _F_HELD_EY, _F_HELD_EPSI, _F_HELD_K, _F_HELD_KP,
 _F_PREV_EY, _F_HELD_R, _F_FRAME_AGE) = range(32)
_F_OUT = 32             # the output vector (Sensors.out is this view)
_F_N = _F_OUT + S.N_OBS
_CQ_W = 4               # a camera frame in the delay line: e_y, e_psi, kappa, kappa_preview
# --- ist: the int state (scalars, then the delay lines' steps) ----------------------------------------------------
(_I_K, _I_CAM_DELAY, _I_IMU_DELAY, _I_HELD_STEP, _I_PREV_STEP, _I_PREV_VALID, _I_LOST, _I_CQ_HEAD, _I_CQ_N,
 _I_IQ_HEAD, _I_IQ_N, _I_KALMAN, _I_KP_PY, _I_BLOCK, _I_QC, _I_QI, _I_F_CQ, _I_F_IQ, _I_I_CQ, _I_I_IQ, _I_F_KB,
 _I_I_KI, _I_M) = range(23)
_I_N = 23
_CQ_IW = 3              # deliver step, capture step, valid (0: captured inside a lane-lost episode)
# --- the log: one float row per step (and the lane-lost flag apart) -----------------------------------------------
_L_MEAS, _L_SEEN, _L_LOST, _L_OBS = 0, 1, 2, 3
_L_EST = _L_OBS + S.N_OBS
_L_COV, _L_TRUTH = _L_EST + 6, _L_EST + 42
_L_WIDTH_KALMAN, _L_WIDTH = _L_TRUTH + 6, _L_EST
_NEED_NOISE, _NEED_CELL = 1, 2


@njit(cache=True)
def _sensors_step(obs, fs, ist, logf, ftab, cellmap):
    """One control step of :class:`Sensors` (not ideal): ``obs`` (true signals) in, the output vector (in ``fs``)
    written; the Kalman filter's buffers are views into ``fs`` and ``ist`` (few arguments: each costs the call
    about 0.1 us). Returns 0,
    :data:`_NEED_NOISE` (the step used the block's last noise row: refill it before the next step) or
    :data:`_NEED_CELL` (the measured speed's model is not built: nothing was changed, build it and call again)."""
    k = ist[_I_K]
    B = ist[_I_BLOCK]
    r0 = _F_N + (k % B) * 9
    kalman = ist[_I_KALMAN] != 0
    v = obs[S.SPEED] + fs[_F_STD_V] * fs[r0 + _N_V]
    row = 0
    if kalman:
        vv = v
        if MIN_MODEL_SPEED_MPS > vv:
            vv = MIN_MODEL_SPEED_MPS
        q = np.floor(vv / fs[_F_GRID] + 0.5)
        if not (q >= 0.0 and q < cellmap.shape[0]):
            return _NEED_CELL
        row = cellmap[int(q)]
        if row < 0:
            return _NEED_CELL
    ist[_I_K] = k + 1
    out = fs[_F_OUT:_F_OUT + S.N_OBS]
    dt = fs[_F_DT]
    t = k * dt
    # slowly varying biases (Gauss-Markov)
    if fs[_F_BSTD_EY] > 0.0:
        fs[_F_BEY] = fs[_F_A_CAM] * fs[_F_BEY] + fs[_F_W_CAM] * fs[_F_BSTD_EY] * fs[r0 + _N_BEY]
    if fs[_F_BSTD_EPSI] > 0.0:
        fs[_F_BEPSI] = fs[_F_A_CAM] * fs[_F_BEPSI] + fs[_F_W_CAM] * fs[_F_BSTD_EPSI] * fs[r0 + _N_BEPSI]
    if fs[_F_BSTD_R] > 0.0:
        fs[_F_BR] = fs[_F_A_IMU] * fs[_F_BR] + fs[_F_W_IMU] * fs[_F_BSTD_R] * fs[r0 + _N_BR]
    # camera: capture, deliver, hold
    fcq, icq, qc = ist[_I_F_CQ], ist[_I_I_CQ], ist[_I_QC]
    ph = fs[_F_CAM_PHASE] + fs[_F_CAM_INC]
    if ph >= 1.0 - 1e-9:
        ph -= 1.0
        slot = (ist[_I_CQ_HEAD] + ist[_I_CQ_N]) % qc
        ist[_I_CQ_N] += 1
        ist[icq + _CQ_IW * slot] = k + ist[_I_CAM_DELAY]
        ist[icq + _CQ_IW * slot + 1] = k
        if fs[_F_DROP_START] <= t < fs[_F_DROP_END]:
            ist[icq + _CQ_IW * slot + 2] = 0
        else:
            ist[icq + _CQ_IW * slot + 2] = 1
            kp = fs[_F_KP_RANGE] if ist[_I_KP_PY] != 0 else obs[S.CURVATURE_PREVIEW]
            b = fcq + _CQ_W * slot
            fs[b] = obs[S.E_Y] + fs[_F_STD_EY] * fs[r0 + _N_EY] + fs[_F_BEY]
            fs[b + 1] = obs[S.E_PSI] + fs[_F_STD_EPSI] * fs[r0 + _N_EPSI] + fs[_F_BEPSI]
            fs[b + 2] = obs[S.CURVATURE] + fs[_F_STD_K] * fs[r0 + _N_K]
            fs[b + 3] = kp + fs[_F_STD_K] * fs[r0 + _N_KP]
    fs[_F_CAM_PHASE] = ph
    new_frame = False
    new_step = 0
    while ist[_I_CQ_N] > 0:
        slot = ist[_I_CQ_HEAD]
        if ist[icq + _CQ_IW * slot] > k:
            break
        ist[_I_CQ_HEAD] = (slot + 1) % qc
        ist[_I_CQ_N] -= 1
        if ist[icq + _CQ_IW * slot + 2] == 0:
            ist[_I_LOST] = 1
        else:
            ist[_I_LOST] = 0
            ist[_I_PREV_STEP] = ist[_I_HELD_STEP]
            fs[_F_PREV_EY] = fs[_F_HELD_EY]
            ist[_I_PREV_VALID] = 1
            b = fcq + _CQ_W * slot
            fs[_F_HELD_EY] = fs[b]
            fs[_F_HELD_EPSI] = fs[b + 1]
            fs[_F_HELD_K] = fs[b + 2]
            fs[_F_HELD_KP] = fs[b + 3]
            new_step = ist[icq + _CQ_IW * slot + 1]
            ist[_I_HELD_STEP] = new_step
            new_frame = True
    fs[_F_FRAME_AGE] = (k - ist[_I_HELD_STEP]) * dt
    # IMU
    fiq, iiq, qi = ist[_I_F_IQ], ist[_I_I_IQ], ist[_I_QI]
    ph = fs[_F_IMU_PHASE] + fs[_F_IMU_INC]
    if ph >= 1.0 - 1e-9:
        ph -= 1.0
        slot = (ist[_I_IQ_HEAD] + ist[_I_IQ_N]) % qi
        ist[_I_IQ_N] += 1
        ist[iiq + slot] = k + ist[_I_IMU_DELAY]
        fs[fiq + slot] = obs[S.YAW_RATE] + fs[_F_STD_R] * fs[r0 + _N_R] + fs[_F_BR]
    fs[_F_IMU_PHASE] = ph
    imu_new = False
    imu = 0.0
    while ist[_I_IQ_N] > 0:
        slot = ist[_I_IQ_HEAD]
        if ist[iiq + slot] > k:
            break
        ist[_I_IQ_HEAD] = (slot + 1) % qi
        ist[_I_IQ_N] -= 1
        imu = fs[fiq + slot]
        fs[_F_HELD_R] = imu
        imu_new = True
    res = fs[_F_RES]
    delta = obs[S.STEER_APPLIED]
    if res != 0.0:
        delta = res * np.floor(delta / res + 0.5)
    ey = fs[_F_HELD_EY]
    kap = fs[_F_HELD_K]
    for i in range(out.shape[0]):
        out[i] = obs[i]
    if kalman:
        M = ist[_I_M]
        kb = fs[ist[_I_F_KB]:ist[_I_F_KB] + (M + KB_EXTRA) * 48].reshape((M + KB_EXTRA, 8, 6))
        ki = ist[ist[_I_I_KI]:ist[_I_I_KI] + (M + 1) * 4].reshape((M + 1, 4))
        filter_advance(k, delta, v, row, imu_new, imu, new_frame, new_step, fs[_F_HELD_EY], fs[_F_HELD_EPSI],
                       fs[_F_HELD_K], kb, ki, ftab)
        now = kb[M + _ROW_NOW]            # the estimate (row 0) and its covariance (rows 1-6)
        x = now[0]
        if k < logf.shape[0]:
            lg = logf[k]
            for a in range(7):
                for b in range(6):
                    lg[_L_EST + 6 * a + b] = now[a, b]
            lg[_L_TRUTH] = obs[S.E_Y]
            lg[_L_TRUTH + 1] = obs[S.E_Y_DOT]
            lg[_L_TRUTH + 2] = obs[S.E_PSI]
            lg[_L_TRUTH + 3] = obs[S.E_PSI_DOT]
            lg[_L_TRUTH + 4] = obs[S.CURVATURE]
            lg[_L_TRUTH + 5] = fs[_F_BR]
        out[S.E_Y] = x[0]
        out[S.E_Y_DOT] = x[1]
        out[S.E_PSI] = x[2]
        out[S.E_PSI_DOT] = x[3]
        out[S.CURVATURE] = x[4]
        out[S.YAW_RATE] = x[3] + v * x[4]
    else:
        held_step = ist[_I_HELD_STEP]
        prev_step = ist[_I_PREV_STEP]
        if ist[_I_PREV_VALID] != 0 and held_step > prev_step:
            e_y_dot = (ey - fs[_F_PREV_EY]) / ((held_step - prev_step) * dt)
        else:
            e_y_dot = 0.0
        out[S.E_Y] = ey
        out[S.E_Y_DOT] = e_y_dot
        out[S.E_PSI] = fs[_F_HELD_EPSI]
        out[S.E_PSI_DOT] = fs[_F_HELD_R] - v * kap
        out[S.CURVATURE] = kap
        out[S.YAW_RATE] = fs[_F_HELD_R]
    out[S.CURVATURE_PREVIEW] = fs[_F_HELD_KP]
    out[S.SPEED] = v
    out[S.STEER_APPLIED] = delta
    if k < logf.shape[0]:
        lg = logf[k]
        lg[_L_MEAS] = ey
        lg[_L_SEEN] = out[S.E_Y]
        lg[_L_LOST] = 1.0 if ist[_I_LOST] != 0 else 0.0
        for i in range(S.N_OBS):
            lg[_L_OBS + i] = out[i]
    return _NEED_NOISE if k % B == B - 1 else 0


class SensingLog:
    """Per-step record of one run (arrays of length ``steps``): what the camera delivered, what the controller
    read (its e_y, and the whole vector: ``seen_obs``), the lane-lost flag, and, with the Kalman filter, its
    estimate, covariance and the truth of its states. The records are views into one float array the compiled step
    writes, a row per step (:attr:`table`); :attr:`lane_lost` is read from it."""

    def __init__(self, n: int, kalman: bool):
        self.table = np.zeros((n, _L_WIDTH_KALMAN if kalman else _L_WIDTH))
        self.e_y_measured_m = self.table[:, _L_MEAS]   # the held camera e_y
        self.e_y_seen_m = self.table[:, _L_SEEN]       # the e_y the controller read (estimate or held measurement)
        self.seen_obs = self.table[:, _L_OBS:_L_OBS + S.N_OBS]   # the vector the controller read (Sensors.out)
        self.estimate = self.table[:, _L_EST:_L_EST + N_STATE] if kalman else None
        self.covariance = (self.table[:, _L_COV:_L_COV + N_STATE * N_STATE].reshape(n, N_STATE, N_STATE)
                           if kalman else None)
        self.truth = self.table[:, _L_TRUTH:_L_TRUTH + N_STATE] if kalman else None

    @property
    def lane_lost(self) -> np.ndarray:
        """Per step: True while the lane was lost (a bool array, read from :attr:`table`)."""
        return self.table[:, _L_LOST] != 0.0

    def __getstate__(self):        # a copy or a pickle keeps the table; the views are made anew
        return {"table": self.table}

    def __setstate__(self, state):
        t = state["table"]
        self.__init__(len(t), t.shape[1] == _L_WIDTH_KALMAN)
        self.table[...] = t

    def arrays(self, k: int) -> dict:
        """The first ``k`` rows as a dict of arrays (names as the attributes)."""
        out = {"e_y_measured_m": self.e_y_measured_m[:k], "e_y_seen_m": self.e_y_seen_m[:k],
               "lane_lost": self.lane_lost[:k], "seen_obs": self.seen_obs[:k]}
        if self.estimate is not None:
            out.update(estimate=self.estimate[:k], covariance=self.covariance[:k], truth=self.truth[:k])
        return out


_NO_LOG = SensingLog(0, True)


class Sensors:
    """The sensors and estimator of profile ``cfg`` for a plant (see the module docstring).

    Parameters
    ----------
    cfg : a :class:`SensorConfig` (``load_sensors(name)``).
    model : the nominal :class:`BicycleModel` the Kalman filter uses (``BicycleModel.from_plant(plant_cfg)``).
    dt_s : control period [s].
    preview_m : distance of ``curvature_preview`` ahead [m].
    """

    def __init__(self, cfg: SensorConfig, model: BicycleModel, dt_s: float, preview_m: float):
        self.cfg = cfg
        self.model = model
        self.dt_s = float(dt_s)
        self.preview_m = float(preview_m)
        self.ideal = cfg.is_ideal
        self.kalman = cfg.estimator == "kalman"
        c, i = cfg.camera, cfg.imu
        self.cam_delay = steps_of(c.latency_s, dt_s)
        self.imu_delay = steps_of(i.latency_s, dt_s)
        self._cam_inc = 1.0 if c.rate_hz is None else min(1.0, c.rate_hz * dt_s)   # frames per control step
        self._imu_inc = 1.0 if i.rate_hz is None else min(1.0, i.rate_hz * dt_s)
        rng = c.range_m
        self._preview_beyond_range = rng is not None and self.preview_m > rng
        self.log: SensingLog | None = None
        self.filter = None
        self.k = 0
        self._drop_start = self._drop_end = math.inf
        self.dropouts: list[tuple[float, float]] = []
        if self.kalman:
            self.filter = LaneKalmanFilter(
                model, dt_s, (math.hypot(c.e_y_noise_std_m, c.e_y_bias_std_m),
                              math.hypot(c.e_psi_noise_std_rad, c.e_psi_bias_std_rad), c.curvature_noise_std_1pm),
                i.yaw_rate_noise_std_radps, i.yaw_rate_bias_radps, i.bias_time_constant_s, self.cam_delay,
                self.imu_delay, cfg.kalman)
        # the compiled step's state (layout: the _F_* and _I_* offsets above)
        qc, qi = self.cam_delay + 2, self.imu_delay + 2     # delay lines: at most delay + 1 entries in flight
        f_cq = _F_N + 9 * _BLOCK
        f_iq = f_cq + _CQ_W * qc
        f_kb = f_iq + qi
        i_ki = _I_N + _CQ_IW * qc + qi
        M = self.filter.M if self.kalman else 0
        n_kb, n_ki = ((M + KB_EXTRA) * KB_SLAB[0] * KB_SLAB[1], (M + 1) * 4) if self.kalman else (0, 0)
        self._fs = fs = np.zeros(f_kb + n_kb)
        self._ist = ist = np.zeros(i_ki + n_ki, np.int64)
        self.out = fs[_F_OUT:_F_OUT + S.N_OBS]
        self._noise = fs[_F_N:f_cq].reshape(_BLOCK, 9)
        self._cq = fs[f_cq:f_iq].reshape(qc, _CQ_W)
        self._iq = fs[f_iq:f_kb]
        ist[[_I_F_CQ, _I_F_IQ, _I_I_CQ, _I_I_IQ, _I_QC, _I_QI, _I_BLOCK, _I_F_KB, _I_I_KI, _I_M]] = (
            f_cq, f_iq, _I_N, _I_N + _CQ_IW * qc, qc, qi, _BLOCK, f_kb, i_ki, M)
        if self.kalman:    # the filter's buffers become views into fs and ist: one compiled call sees them all
            self.filter.adopt_buffers(fs[f_kb:].reshape(M + KB_EXTRA, *KB_SLAB), ist[i_ki:].reshape(M + 1, 4))
        ist[_I_CAM_DELAY], ist[_I_IMU_DELAY], ist[_I_KALMAN] = self.cam_delay, self.imu_delay, int(self.kalman)
        fs[[_F_DT, _F_CAM_INC, _F_IMU_INC, _F_STD_EY, _F_STD_EPSI, _F_STD_K, _F_BSTD_EY, _F_BSTD_EPSI, _F_STD_R,
            _F_BSTD_R, _F_STD_V, _F_RES, _F_GRID]] = (
            self.dt_s, self._cam_inc, self._imu_inc, c.e_y_noise_std_m, c.e_psi_noise_std_rad,
            c.curvature_noise_std_1pm, c.e_y_bias_std_m, c.e_psi_bias_std_rad, i.yaw_rate_noise_std_radps,
            i.yaw_rate_bias_radps, cfg.speed.noise_std_mps, cfg.steering.resolution_rad, cfg.kalman.speed_grid_mps)
        self._args = ()
        self._drop_k = _NEVER

    _VIEWS = ("out", "_noise", "_cq", "_iq", "_args")

    def __getstate__(self):
        """A copy or a pickle keeps the state arrays; the views into them are made anew (:meth:`__setstate__`)."""
        return {k: v for k, v in self.__dict__.items() if k not in self._VIEWS}

    def __setstate__(self, state):
        self.__dict__.update(state)
        fs, ist = self._fs, self._ist
        f_cq, f_iq, f_kb, i_ki, qc, M = (int(ist[i]) for i in (_I_F_CQ, _I_F_IQ, _I_F_KB, _I_I_KI, _I_QC, _I_M))
        self.out = fs[_F_OUT:_F_OUT + S.N_OBS]
        self._noise = fs[_F_N:f_cq].reshape(_BLOCK, 9)
        self._cq = fs[f_cq:f_iq].reshape(qc, _CQ_W)
        self._iq = fs[f_iq:f_kb]
        if self.filter is not None:
            self.filter.adopt_buffers(fs[f_kb:].reshape(M + KB_EXTRA, *KB_SLAB), ist[i_ki:].reshape(M + 1, 4))
        self._args = ()
        if not self.ideal and hasattr(self, "_rng"):
            self._pack_args()

    # ----------------------------------------------------------------------------------------------------------
    @property
    def lane_lost(self) -> bool:
        """True while the newest delivered camera frame is empty (a lane-lost episode)."""
        return bool(self._ist[_I_LOST])

    @property
    def frame_age_s(self) -> float:
        """Time since the capture of the held camera frame [s]."""
        return float(self._fs[_F_FRAME_AGE])

    @property
    def cam_bias_e_y_m(self) -> float:
        """The camera's e_y bias now [m]."""
        return float(self._fs[_F_BEY])

    @property
    def cam_bias_e_psi_rad(self) -> float:
        """The camera's e_psi bias now [rad]."""
        return float(self._fs[_F_BEPSI])

    @property
    def imu_bias_radps(self) -> float:
        """The gyro's bias now [rad/s]."""
        return float(self._fs[_F_BR])

    # ----------------------------------------------------------------------------------------------------------
    def reset(self, seed, obs0: np.ndarray, curvature_ahead=None, log_steps: int = 0) -> None:
        """Start a run whose first true observation is ``obs0``. ``seed`` (int or SeedSequence) gives the noise;
        ``curvature_ahead(d_m)`` the road's curvature ``d_m`` ahead of the car (needed when the preview is beyond
        the camera's range); ``log_steps > 0`` keeps a :class:`SensingLog` of that many steps in :attr:`log`.

        The sensors have been running before the run: frames and samples due in the first steps are captures
        of ``obs0`` (the car's state at the start)."""
        ss = seed_sequence(seed)
        s_noise, s_drop, s_bias, s_pre = ss.spawn(4)
        self._rng = np.random.default_rng(s_noise)
        self._drop_rng = np.random.default_rng(s_drop)
        self._rng.standard_normal(out=self._noise)
        self._curvature_ahead = curvature_ahead
        self.log = SensingLog(log_steps, self.kalman) if log_steps > 0 else None
        self.k = 0
        o = obs0.tolist()
        self.out[:] = obs0
        fs, ist = self._fs, self._ist
        ist[_I_K] = 0
        ist[_I_LOST] = 0
        fs[_F_FRAME_AGE] = 0.0
        if self.ideal:
            return
        c, i = self.cfg.camera, self.cfg.imu
        b = np.random.default_rng(s_bias).standard_normal(3).tolist()
        a_cam = math.exp(-self.dt_s / c.bias_time_constant_s)
        a_imu = math.exp(-self.dt_s / i.bias_time_constant_s)
        fs[[_F_BEY, _F_BEPSI, _F_BR, _F_A_CAM, _F_A_IMU, _F_W_CAM, _F_W_IMU]] = (
            c.e_y_bias_std_m * b[0], c.e_psi_bias_std_rad * b[1], i.yaw_rate_bias_radps * b[2], a_cam, a_imu,
            math.sqrt(1.0 - a_cam ** 2), math.sqrt(1.0 - a_imu ** 2))
        # dropouts: alternating gaps (exponential, mean 1/rate) and episodes (exponential, mean duration)
        self.dropouts = []     # (start [s], duration [s]) of every episode begun
        self._drop_start = self._drop_end = math.inf
        if c.dropout_rate_per_s > 0.0:
            self._drop_start = self._drop_rng.exponential(1.0 / c.dropout_rate_per_s)
            self._drop_end = self._drop_start + self._drop_rng.exponential(c.dropout_mean_duration_s)
            self.dropouts.append((self._drop_start, self._drop_end - self._drop_start))
        fs[_F_DROP_START], fs[_F_DROP_END] = self._drop_start, self._drop_end
        self._drop_k = self._first_step_at(self._drop_end)
        # the curvature at the range, asked of the road at each capture (Python: the road's own function)
        self._kp_py = self._preview_beyond_range and curvature_ahead is not None
        ist[_I_KP_PY] = int(self._kp_py)
        # delay lines (deliver step, capture step, values) in capture order; the held values
        p_cam = 1.0 / self._cam_inc
        self._cam_phase = 1.0 - self._cam_inc   # a frame is captured at step 0, then every 1/rate
        fs[_F_CAM_PHASE] = self._cam_phase
        fs[_F_IMU_PHASE] = 1.0 - self._imu_inc
        pre = np.random.default_rng(s_pre)   # the noise of the captures before the run
        held = self._capture_frame(o, 0.0, pre.standard_normal(9).tolist())
        fs[[_F_HELD_EY, _F_HELD_EPSI, _F_HELD_K, _F_HELD_KP]] = held
        ist[_I_HELD_STEP] = -self.cam_delay - int(math.ceil(p_cam))
        ist[_I_PREV_VALID] = 0          # no frame before the held one
        cam_q = []
        j = 1
        while True:                    # frames captured before the run and delivered in its first steps
            cstep = -int(round(j * p_cam))
            if cstep + self.cam_delay < 0:
                break
            frame = self._capture_frame(o, 0.0, pre.standard_normal(9).tolist())
            cam_q.insert(0, (cstep + self.cam_delay, cstep, frame))
            j += 1
        ist[_I_CQ_HEAD], ist[_I_CQ_N] = 0, len(cam_q)
        icq = ist[_I_I_CQ]
        for n, (deliver, cstep, frame) in enumerate(cam_q):
            ist[icq + _CQ_IW * n:icq + _CQ_IW * n + 3] = (deliver, cstep, 1 if frame is not None else 0)
            if frame is not None:
                self._cq[n] = frame
        p_imu = 1.0 / self._imu_inc
        bias_r = fs[_F_BR]
        held_r = o[S.YAW_RATE] + i.yaw_rate_noise_std_radps * pre.standard_normal() + bias_r
        fs[_F_HELD_R] = held_r
        imu_q = []
        j = 1
        while True:
            cstep = -int(round(j * p_imu))
            if cstep + self.imu_delay < 0:
                break
            imu_q.insert(0, (cstep + self.imu_delay, o[S.YAW_RATE] + i.yaw_rate_noise_std_radps * pre.standard_normal()
                             + bias_r))
            j += 1
        ist[_I_IQ_HEAD], ist[_I_IQ_N] = 0, len(imu_q)
        iiq = ist[_I_I_IQ]
        for n, (deliver, value) in enumerate(imu_q):
            ist[iiq + n] = deliver
            self._iq[n] = value
        f = self.filter
        if self.kalman:
            cy, cp, ck = (f.R_cam[n, n] for n in range(3))
            v0 = o[S.SPEED]
            ey, epsi, kap = held[0], held[1], held[2]
            x0 = [ey, 0.0, epsi, held_r - v0 * kap, kap, 0.0]
            P0 = np.diag([cy, self.cfg.kalman.initial_e_y_dot_std_mps ** 2, cp,
                          f.R_r + v0 * v0 * ck + i.yaw_rate_bias_radps ** 2, ck, i.yaw_rate_bias_radps ** 2])
            f.reset(x0, P0, self._steer(o[S.STEER_APPLIED]), v0)
        self._pack_args()

    def _pack_args(self) -> None:
        log = self.log if self.log is not None else _NO_LOG
        f = self.filter
        ftab, cellmap = _NO_FILTER if f is None else (f.ftab, f.cellmap)
        self._args = (self._fs, self._ist, log.table, ftab, cellmap)

    def _first_step_at(self, t_s: float) -> int:
        """The first control step k with ``k * dt_s >= t_s`` (as the step computes it)."""
        if not t_s < _NEVER * self.dt_s:
            return _NEVER
        k = max(int(math.ceil(t_s / self.dt_s)) - 1, 0)
        while k * self.dt_s < t_s:
            k += 1
        while k > 0 and (k - 1) * self.dt_s >= t_s:
            k -= 1
        return k

    def _steer(self, delta: float) -> float:
        res = self.cfg.steering.resolution_rad
        return delta if res == 0.0 else res * math.floor(delta / res + 0.5)

    def _capture_frame(self, o: list, t_s: float, row):
        """The camera frame of true signals ``o`` at time ``t_s`` (None inside a lane-lost episode):
        (e_y, e_psi, kappa, kappa_preview) with noise and bias (at reset: the captures before the run)."""
        if self._drop_start <= t_s < self._drop_end:
            return None
        c = self.cfg.camera
        if self._preview_beyond_range and self._curvature_ahead is not None:
            kp = self._curvature_ahead(c.range_m)
        else:
            kp = o[S.CURVATURE_PREVIEW]
        fs = self._fs
        return (o[S.E_Y] + c.e_y_noise_std_m * row[_N_EY] + fs[_F_BEY],
                o[S.E_PSI] + c.e_psi_noise_std_rad * row[_N_EPSI] + fs[_F_BEPSI],
                o[S.CURVATURE] + c.curvature_noise_std_1pm * row[_N_K],
                kp + c.curvature_noise_std_1pm * row[_N_KP])

    # ----------------------------------------------------------------------------------------------------------
    def step(self, obs: np.ndarray) -> np.ndarray:
        """The vector the controller reads at this control step, from the true ``obs`` (written into :attr:`out`
        and returned)."""
        k = self.k
        self.k = k + 1
        out = self.out
        if self.ideal:
            out[:] = obs
            if self.log is not None:
                e = obs[S.E_Y]
                row = self.log.table[k]
                row[_L_MEAS] = row[_L_SEEN] = e
                row[_L_OBS:_L_OBS + S.N_OBS] = obs
            return out
        if k >= self._drop_k:          # k * dt_s >= the end of the current lane-lost episode
            self._next_dropouts(k * self.dt_s)
        if self._kp_py:
            self._preview_at_range(k * self.dt_s)
        r = _sensors_step(obs, *self._args)
        if r:
            self._service(r, obs, k)
        return out

    def _next_dropouts(self, t: float) -> None:
        """The lane-lost episodes that begin once the current one has ended at time ``t`` [s]."""
        c = self.cfg.camera
        while t >= self._drop_end:
            self._drop_start = self._drop_end + self._drop_rng.exponential(1.0 / c.dropout_rate_per_s)
            self._drop_end = self._drop_start + self._drop_rng.exponential(c.dropout_mean_duration_s)
            self.dropouts.append((self._drop_start, self._drop_end - self._drop_start))
        self._fs[_F_DROP_START], self._fs[_F_DROP_END] = self._drop_start, self._drop_end
        self._drop_k = self._first_step_at(self._drop_end)

    def _preview_at_range(self, t: float) -> None:
        """At a capture outside a lane-lost episode: the road's curvature at the camera's range (the compiled step
        keeps the same phase, so both see the same captures)."""
        self._cam_phase += self._cam_inc
        if self._cam_phase >= 1.0 - 1e-9:
            self._cam_phase -= 1.0
            if not (self._drop_start <= t < self._drop_end):
                self._fs[_F_KP_RANGE] = self._curvature_ahead(self.cfg.camera.range_m)

    def _service(self, r: int, obs, k: int) -> None:
        """What the compiled step asked for: the model of a new speed cell (then the step runs), a new noise block."""
        while r == _NEED_CELL:
            v = float(obs[S.SPEED]) + float(self._fs[_F_STD_V]) * float(self._noise[k % _BLOCK, _N_V])
            self.filter._cell_of(v)
            self._pack_args()
            r = _sensors_step(obs, *self._args)
        if r == _NEED_NOISE:
            self._rng.standard_normal(out=self._noise)


_NO_FILTER = (np.zeros((1, N_STATE, N_STATE + 1)), np.zeros(1, np.int64))
_NEVER = 1 << 62
