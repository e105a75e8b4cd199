"""The sensors and the Kalman filter in plain Python and numpy: the reference the compiled ones are tested against.

:class:`ReferenceKalmanFilter` is :class:`~neurodob.sensing.kalman.LaneKalmanFilter` written for reading, not speed:
matrix products, the history of priors, inputs and measurements in dictionaries keyed by control step, a delayed
frame fused at its capture time by re-running the filter from the stored prior there. :class:`ReferenceSensors` is
:class:`~neurodob.sensing.sensors.Sensors` step by step in Python (delay lines as deques), on the reference filter.
Same constructor, ``reset`` and ``step`` as the compiled classes, and the same random numbers; about 20 times slower.
``tests/test_sensing_kernel.py`` holds the compiled classes to them: the measurements to the bit, the estimate and
its covariance to 1e-12 over long runs with dropouts.
"""
from __future__ import annotations

import math
from collections import deque

import numpy as np

from neurodob import signals as S
from neurodob.seeding import seed_sequence
from neurodob.sensing.config import SensorConfig, steps_of
from neurodob.sensing.kalman import MIN_MODEL_SPEED_MPS, N_STATE, STD_FLOOR, process_noise, zoh_matrices
from neurodob.sensing.sensors import SensingLog
from neurodob.vehicle.bicycle import BicycleModel

__all__ = ["ReferenceKalmanFilter", "ReferenceSensors"]

_BLOCK = 4096           # rows of standard normals drawn at once (the compiled Sensors draws fewer: the same stream)
(_N_EY, _N_EPSI, _N_K, _N_KP, _N_BEY, _N_BEPSI, _N_R, _N_BR, _N_V) = range(9)


class ReferenceKalmanFilter:
    """:class:`~neurodob.sensing.kalman.LaneKalmanFilter` in numpy (same parameters, ``reset``, ``step``, ``x``,
    ``P``). The window of steps a late frame may reach back is the compiled filter's ring, ``M`` steps."""

    def __init__(self, model: BicycleModel, dt_s: float, camera_std, yaw_rate_std_radps: float,
                 bias_std_radps: float, bias_time_constant_s: float, camera_delay_steps: int, imu_delay_steps: int,
                 kalman):
        self.model = model
        self.dt_s = float(dt_s)
        self.compensate = bool(kalman.compensate_latency)
        sy, sp, sk = (max(float(v), STD_FLOOR) for v in camera_std)
        self.R_cam = np.diag([sy * sy, sp * sp, sk * sk])
        self.R_r = max(float(yaw_rate_std_radps), STD_FLOOR) ** 2
        self.a_b = math.exp(-self.dt_s / bias_time_constant_s)
        self.Q = process_noise(kalman, self.dt_s, self.a_b, float(bias_std_radps))
        self.d_cam = int(camera_delay_steps)
        self.d_imu = int(imu_delay_steps)
        self.M = max(self.d_cam, self.d_imu) + 3
        self._grid = kalman.speed_grid_mps
        self._models: dict[int, tuple[np.ndarray, np.ndarray]] = {}
        self.x = np.zeros(N_STATE)
        self.P = np.eye(N_STATE)

    def matrices(self, v: float) -> tuple[np.ndarray, np.ndarray]:
        """(F, G) at measured speed ``v`` [m/s]: the model of its speed cell."""
        cell = int(math.floor(max(v, MIN_MODEL_SPEED_MPS) / self._grid + 0.5))
        if cell not in self._models:
            F, G = zoh_matrices(self.model, cell * self._grid, self.dt_s)
            F[5, 5] = self.a_b
            self._models[cell] = (F, G)
        return self._models[cell]

    def reset(self, x0, P0, u0: float, v0: float) -> None:
        self._f = self._f0 = -self.d_imu
        self._u0, self._v0 = float(u0), float(v0)
        self._u: dict[int, float] = {}
        self._v: dict[int, float] = {}
        self._gyro: dict[int, float] = {}
        self._frame: dict[int, np.ndarray] = {}
        self._prior = {self._f: (np.array(x0, float), np.array(P0, float))}
        self._post = self._prior[self._f]
        self.x, self.P = self._post[0].copy(), self._post[1].copy()

    def _predict(self, x, P, j: int):
        """The prior at step j + 1 from the posterior at j (the input and model of step j)."""
        F, G = self.matrices(self._v.get(j, self._v0))
        return F @ x + G * self._u.get(j, self._u0), F @ P @ F.T + self.Q

    def _fuse(self, x, P, j: int):
        """The measurements of step j: the camera's (e_y, e_psi, kappa) one state at a time (Joseph form), then
        the gyro r = e_psi_dot + V kappa + b."""
        x, P = x.copy(), P.copy()
        z = self._frame.get(j)
        if z is not None:
            for i, zi, r in zip((0, 2, 4), z, np.diag(self.R_cam)):
                s = P[i, i] + r
                if s > 0.0:
                    k = P[:, i] / s
                    x = x + k * (zi - x[i])
                    A = np.eye(N_STATE) - np.outer(k, np.eye(N_STATE)[i])
                    P = A @ P @ A.T + r * np.outer(k, k)
        g = self._gyro.get(j)
        if g is not None:
            h = np.array([0.0, 0.0, 0.0, 1.0, self._v.get(j, self._v0), 1.0])
            ph = P @ h
            s = h @ ph + self.R_r
            if s > 0.0:
                x = x + ph / s * (g - h @ x)
                P = P - np.outer(ph, ph) / s
        return x, P

    def step(self, k: int, u: float, v: float, imu, cam) -> None:
        self._u[k], self._v[k] = float(u), float(v)
        f_new = k - self.d_imu
        if imu is not None:
            self._gyro[f_new] = float(imu)
        start = None
        if cam is not None:
            c = cam[0] if self.compensate else f_new
            c = max(c, self._f0, f_new - self.M + 2)     # no further back than the window
            self._frame[c] = np.array(cam[1], float)
            if c <= self._f:
                start = c                                 # re-run from the prior at the capture time
        if start is None and f_new > self._f:
            self._prior[f_new] = self._predict(*self._post, self._f)
            start = f_new
        if start is not None:
            x, P = self._prior[start]
            for j in range(start, f_new + 1):
                if j > start:
                    x, P = self._predict(x, P, j - 1)
                    self._prior[j] = (x, P)
                x, P = self._fuse(x, P, j)
            self._post = (x, P)
        x, P = self._post
        for j in range(f_new, k):                        # from the fusion time to now
            x, P = self._predict(x, P, j)
        self.x, self.P = x, P
        self._f = f_new
        old = f_new - 2 * self.M                         # forget what no frame can reach any more
        for d in (self._u, self._v, self._gyro, self._frame, self._prior):
            for j in [j for j in d if j < old]:
                del d[j]


class ReferenceSensors:
    """:class:`~neurodob.sensing.sensors.Sensors` in Python on :class:`ReferenceKalmanFilter` (same constructor,
    ``reset``, ``step``, ``out``, ``log``, ``lane_lost``, ``frame_age_s``, ``dropouts``)."""

    def __init__(self, cfg: SensorConfig, model: BicycleModel, dt_s: float, preview_m: float):
        self.cfg = cfg
        self.dt_s = float(dt_s)
        self.preview_m = float(preview_m)
        self.ideal = cfg.is_ideal
        self.kalman = cfg.estimator == "kalman"
        c, i = cfg.camera, cfg.imu
        self.cam_delay = steps_of(c.latency_s, dt_s)
        self.imu_delay = steps_of(i.latency_s, dt_s)
        self._cam_inc = 1.0 if c.rate_hz is None else min(1.0, c.rate_hz * dt_s)
        self._imu_inc = 1.0 if i.rate_hz is None else min(1.0, i.rate_hz * dt_s)
        self._preview_beyond_range = c.range_m is not None and self.preview_m > c.range_m
        self.out = np.zeros(S.N_OBS)
        self.lane_lost = False
        self.frame_age_s = 0.0
        self.log = None
        self.filter = None
        if self.kalman:
            self.filter = ReferenceKalmanFilter(
                model, dt_s, (math.hypot(c.e_y_noise_std_m, c.e_y_bias_std_m),
                              math.hypot(c.e_psi_noise_std_rad, c.e_psi_bias_std_rad), c.curvature_noise_std_1pm),
                i.yaw_rate_noise_std_radps, i.yaw_rate_bias_radps, i.bias_time_constant_s, self.cam_delay,
                self.imu_delay, cfg.kalman)

    def reset(self, seed, obs0: np.ndarray, curvature_ahead=None, log_steps: int = 0) -> None:
        s_noise, s_drop, s_bias, s_pre = seed_sequence(seed).spawn(4)
        self._rng = np.random.default_rng(s_noise)
        self._drop_rng = np.random.default_rng(s_drop)
        self._rows = self._rng.standard_normal((_BLOCK, 9)).tolist()
        self._row = 0
        self._curvature_ahead = curvature_ahead
        self.log = SensingLog(log_steps, self.kalman) if log_steps > 0 else None
        self.k = 0
        o = obs0.tolist()
        self.out[:] = obs0
        self.lane_lost = False
        self.frame_age_s = 0.0
        if self.ideal:
            return
        c, i = self.cfg.camera, self.cfg.imu
        b = np.random.default_rng(s_bias).standard_normal(3).tolist()
        self.cam_bias_e_y_m = c.e_y_bias_std_m * b[0]
        self.cam_bias_e_psi_rad = c.e_psi_bias_std_rad * b[1]
        self.imu_bias_radps = i.yaw_rate_bias_radps * b[2]
        self._a_cam = math.exp(-self.dt_s / c.bias_time_constant_s)
        self._a_imu = math.exp(-self.dt_s / i.bias_time_constant_s)
        self._w_cam = math.sqrt(1.0 - self._a_cam ** 2)
        self._w_imu = math.sqrt(1.0 - self._a_imu ** 2)
        self.dropouts: list[tuple[float, float]] = []
        self._drop_start = self._drop_end = math.inf
        if c.dropout_rate_per_s > 0.0:
            self._drop_start = self._drop_rng.exponential(1.0 / c.dropout_rate_per_s)
            self._drop_end = self._drop_start + self._drop_rng.exponential(c.dropout_mean_duration_s)
            self.dropouts.append((self._drop_start, self._drop_end - self._drop_start))
        p_cam = 1.0 / self._cam_inc
        self._cam_q: deque = deque()
        self._imu_q: deque = deque()
        self._cam_phase = 1.0 - self._cam_inc
        self._imu_phase = 1.0 - self._imu_inc
        pre = np.random.default_rng(s_pre)
        held = self._capture_frame(o, 0.0, pre.standard_normal(9).tolist())
        self._held_cam = held
        self._held_cam_step = -self.cam_delay - int(math.ceil(p_cam))
        self._prev_cam = None
        j = 1
        while True:
            cstep = -int(round(j * p_cam))
            if cstep + self.cam_delay < 0:
                break
            self._cam_q.appendleft((cstep + self.cam_delay, cstep,
                                    self._capture_frame(o, 0.0, pre.standard_normal(9).tolist())))
            j += 1
        p_imu = 1.0 / self._imu_inc
        self._held_r = o[S.YAW_RATE] + i.yaw_rate_noise_std_radps * pre.standard_normal() + self.imu_bias_radps
        j = 1
        while True:
            cstep = -int(round(j * p_imu))
            if cstep + self.imu_delay < 0:
                break
            self._imu_q.appendleft((cstep + self.imu_delay, cstep, o[S.YAW_RATE]
                                    + i.yaw_rate_noise_std_radps * pre.standard_normal() + self.imu_bias_radps))
            j += 1
        if self.kalman:
            cy, cp, ck = (self.filter.R_cam[n, n] for n in range(3))
            v0 = o[S.SPEED]
            ey, epsi, kap = held[0], held[1], held[2]
            x0 = [ey, 0.0, epsi, self._held_r - v0 * kap, kap, 0.0]
            P0 = np.diag([cy, self.cfg.kalman.initial_e_y_dot_std_mps ** 2, cp,
                          self.filter.R_r + v0 * v0 * ck + i.yaw_rate_bias_radps ** 2, ck, i.yaw_rate_bias_radps ** 2])
            self.filter.reset(x0, P0, self._steer(o[S.STEER_APPLIED]), v0)

    def _steer(self, delta: float) -> float:
        res = self.cfg.steering.resolution_rad
        return delta if res == 0.0 else res * math.floor(delta / res + 0.5)

    def _capture_frame(self, o: list, t_s: float, row):
        if self._drop_start <= t_s < self._drop_end:
            return None
        c = self.cfg.camera
        if self._preview_beyond_range and self._curvature_ahead is not None:
            kp = self._curvature_ahead(c.range_m)
        else:
            kp = o[S.CURVATURE_PREVIEW]
        return (o[S.E_Y] + c.e_y_noise_std_m * row[_N_EY] + self.cam_bias_e_y_m,
                o[S.E_PSI] + c.e_psi_noise_std_rad * row[_N_EPSI] + self.cam_bias_e_psi_rad,
                o[S.CURVATURE] + c.curvature_noise_std_1pm * row[_N_K],
                kp + c.curvature_noise_std_1pm * row[_N_KP])

    def step(self, obs: np.ndarray) -> np.ndarray:
        k = self.k
        self.k = k + 1
        out = self.out
        if self.ideal:
            out[:] = obs
            if self.log is not None:
                self.log.e_y_measured_m[k] = self.log.e_y_seen_m[k] = obs[S.E_Y]
                self.log.seen_obs[k] = obs
            return out
        o = obs.tolist()
        cfg = self.cfg
        c, i = cfg.camera, cfg.imu
        t = k * self.dt_s
        row = self._rows[self._row]
        if c.e_y_bias_std_m > 0.0:
            self.cam_bias_e_y_m = self._a_cam * self.cam_bias_e_y_m + self._w_cam * c.e_y_bias_std_m * row[_N_BEY]
        if c.e_psi_bias_std_rad > 0.0:
            self.cam_bias_e_psi_rad = (self._a_cam * self.cam_bias_e_psi_rad
                                       + self._w_cam * c.e_psi_bias_std_rad * row[_N_BEPSI])
        if i.yaw_rate_bias_radps > 0.0:
            self.imu_bias_radps = self._a_imu * self.imu_bias_radps + self._w_imu * i.yaw_rate_bias_radps * row[_N_BR]
        while t >= self._drop_end:
            self._drop_start = self._drop_end + self._drop_rng.exponential(1.0 / c.dropout_rate_per_s)
            self._drop_end = self._drop_start + self._drop_rng.exponential(c.dropout_mean_duration_s)
            self.dropouts.append((self._drop_start, self._drop_end - self._drop_start))
        self._cam_phase += self._cam_inc
        if self._cam_phase >= 1.0 - 1e-9:
            self._cam_phase -= 1.0
            self._cam_q.append((k + self.cam_delay, k, self._capture_frame(o, t, row)))
        new_frame = None
        q = self._cam_q
        while q and q[0][0] <= k:
            _, cstep, frame = q.popleft()
            if frame is None:
                self.lane_lost = True
            else:
                self.lane_lost = False
                self._prev_cam = (self._held_cam_step, self._held_cam[0])
                self._held_cam = frame
                self._held_cam_step = cstep
                new_frame = (cstep, frame)
        self.frame_age_s = (k - self._held_cam_step) * self.dt_s
        self._imu_phase += self._imu_inc
        if self._imu_phase >= 1.0 - 1e-9:
            self._imu_phase -= 1.0
            self._imu_q.append((k + self.imu_delay, k,
                                o[S.YAW_RATE] + i.yaw_rate_noise_std_radps * row[_N_R] + self.imu_bias_radps))
        imu_new = None
        q = self._imu_q
        while q and q[0][0] <= k:
            imu_new = q.popleft()[2]
            self._held_r = imu_new
        v = o[S.SPEED] + cfg.speed.noise_std_mps * row[_N_V]
        delta = self._steer(o[S.STEER_APPLIED])
        self._row += 1
        if self._row == _BLOCK:
            self._rows = self._rng.standard_normal((_BLOCK, 9)).tolist()
            self._row = 0
        ey, epsi, kap, kp = self._held_cam
        out[:] = obs
        if self.kalman:
            f = self.filter
            f.step(k, delta, v, imu_new, None if new_frame is None else (new_frame[0], new_frame[1][:3]))
            x = f.x.tolist()
            out[S.E_Y], out[S.E_Y_DOT], out[S.E_PSI], out[S.E_PSI_DOT], out[S.CURVATURE] = x[:5]
            out[S.YAW_RATE] = x[3] + v * x[4]
        else:
            prev = self._prev_cam
            if prev is not None and self._held_cam_step > prev[0]:
                e_y_dot = (ey - prev[1]) / ((self._held_cam_step - prev[0]) * self.dt_s)
            else:
                e_y_dot = 0.0
            out[S.E_Y], out[S.E_Y_DOT], out[S.E_PSI] = ey, e_y_dot, epsi
            out[S.E_PSI_DOT] = self._held_r - v * kap
            out[S.CURVATURE] = kap
            out[S.YAW_RATE] = self._held_r
        out[S.CURVATURE_PREVIEW] = kp
        out[S.SPEED] = v
        out[S.STEER_APPLIED] = delta
        log = self.log
        if log is not None:
            log.e_y_measured_m[k] = ey
            log.e_y_seen_m[k] = out[S.E_Y]
            log.table[k, 2] = float(self.lane_lost)           # SensingLog.lane_lost is read from its table
            log.seen_obs[k] = out
            if self.kalman:
                log.estimate[k] = self.filter.x
                log.covariance[k] = self.filter.P
                log.truth[k] = (o[S.E_Y], o[S.E_Y_DOT], o[S.E_PSI], o[S.E_PSI_DOT], o[S.CURVATURE], self.imu_bias_radps)
        return out
