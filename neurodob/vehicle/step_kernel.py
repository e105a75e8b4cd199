"""The plant's control period in compiled code: steering chain, speed hold, wind and drag, the physics substeps
(libmujoco's ``mj_step1``/``mj_step2`` by address around :func:`neurodob.vehicle.tyre.tyre_step`), and the
observation with its Frenet projection (:func:`neurodob.road.surface.project_2d`).

The same arithmetic, in the same order, as :meth:`neurodob.vehicle.plant.Plant.step` and
:meth:`~neurodob.vehicle.plant.Plant.observation` on a flat road of one friction (or open ground) with the
constant-speed hold and no wheel spin: the results are equal to the last bit (``tests/test_kernel.py``).
Two users:

* :class:`CompiledPlantStep`: :meth:`Plant.step` and :meth:`Plant.observation` call it per control period
  when the plant qualifies (:func:`plant_reason`), so every per-step user (the dm_control task, the Gym
  adapter, a user's own loop) gets it; the Python objects (steering chain, speed hold, tracker, time) are
  read before and written after each call, so they stay the plant's state;
* :mod:`neurodob.sim.kernel`: the lean runner's whole loop in one call.

Every kernel is compiled with ``cache=True``: the MuJoCo functions are called through their addresses passed
in as integers (:func:`call_md`), so nothing process-specific is baked into the cached code.
"""
from __future__ import annotations

import math
import os

import numpy as np
from numba import njit

from neurodob import signals as S
from neurodob.road.surface import project_2d
from neurodob.vehicle.contact import flat_ground_tyre_step
from neurodob.vehicle.tyre import P_FX_CMD, S_FZ, call_md, step_addresses, tyre_step

KERNEL_ENV = "NEURODOB_KERNEL"   # "0" (or "python", "off") keeps the plant and the lean runner on Python code

# plant parameters PP (float64)
(PP_MAX_STEER, PP_LAG_K, PP_MAX_STEP, PP_N_DELAY, PP_ACK, PP_TRACK, PP_WHEELBASE, PP_KP, PP_KI, PP_RR_FORCE,
 PP_RR_COEF, PP_TS, PP_SH0, PP_SH1, PP_SH2, PP_SH3, PP_DRAG, PP_ARM_X, PP_ARM_Z, PP_AERO_ON, PP_HAS_WIND,
 PP_STEADY, PP_PEAK, PP_DUR, PP_NSUB, PP_CHASSIS, PP_A0, PP_A1, PP_PREVIEW, PP_OFF_LIMIT, PP_ROAD, PP_LAST,
 PP_MAXSTEPS, PP_LENGTH, PP_K_END, PP_END_TOL, PP_RECORD, PP_FLAT_RADIAL) = range(38)
N_PP = 38
# plant state PX (float64)
PX_TIME, PX_STEER_OUT, PX_STEER_I, PX_SPEED_SET, PX_INTEGRAL, PX_TR_I, PX_TR_S, PX_TR_EY, PX_TR_EPSI, PX_TR_KAP, \
    PX_TR_DONE, PX_WIND_F = range(12)
N_PX = 12


# ------------------------------------------------------------------------------------------ compiled pieces
@njit(cache=True)
def _wheel_angles(delta, ackermann, track, wheelbase):
    """:func:`neurodob.vehicle.steering.wheel_angles`, same arithmetic."""
    if ackermann == 0.0 or delta == 0.0:
        return delta, delta
    t = math.tan(abs(delta))
    radius = wheelbase / t
    if radius > 0.5 * track:
        inner = math.atan(wheelbase / (radius - 0.5 * track))
    else:
        inner = 0.5 * math.pi
    outer = math.atan(wheelbase / (radius + 0.5 * track))
    d = abs(delta)
    inner = d + ackermann * (inner - d)
    outer = d + ackermann * (outer - d)
    if delta > 0:
        return inner, outer
    return -outer, -inner


@njit(cache=True)
def _dl_split(x):
    t = x * 134217729.0   # Veltkamp: 2^27 + 1
    hi = t - (t - x)
    return hi, x - hi


@njit(cache=True)
def _dl_mul(x, y):
    """Dekker's exact product: (hi, lo) with hi + lo = x y."""
    xh, xl = _dl_split(x)
    yh, yl = _dl_split(y)
    p = xh * yh
    q = xh * yl + xl * yh
    z = p + q
    return z, p - z + q + xl * yl


@njit(cache=True)
def _py_hypot(a, b):
    """CPython's ``math.hypot(a, b)`` (``vector_norm`` of Python 3.10+: the sum of squares in extended
    precision, one differential correction), so that the compiled observation equals the Python one to the
    bit (numba's ``math.hypot`` is libm's, which differs in the last bit now and then)."""
    x0 = abs(a)
    x1 = abs(b)
    if x0 != x0 or x1 != x1:
        return math.inf if (x0 == math.inf or x1 == math.inf) else math.nan
    mx = x0 if x0 >= x1 else x1
    if mx == math.inf:
        return mx
    if mx == 0.0:
        return mx
    _, max_e = math.frexp(mx)
    if max_e < -1023:
        return math.sqrt(a * a + b * b)   # subnormal: never a yaw quaternion
    scale = math.ldexp(1.0, -max_e)
    csum = 1.0
    frac1 = 0.0
    frac2 = 0.0
    for x in (x0, x1):
        x *= scale
        ph, pl = _dl_mul(x, x)
        sh = csum + ph
        sl = (csum - sh) + ph
        csum = sh
        frac1 += pl
        frac2 += sl
    h = math.sqrt(csum - 1.0 + (frac1 + frac2))
    ph, pl = _dl_mul(-h, h)
    sh = csum + ph
    sl = (csum - sh) + ph
    csum = sh
    frac1 += pl
    frac2 += sl
    x = csum - 1.0 + (frac1 + frac2)
    h += x / (2.0 * h)
    return h / scale


@njit(cache=True)
def _wind_force(t, steady, peak, dur, starts, signs):
    """:meth:`neurodob.vehicle.wind.Crosswind.force_at` on a schedule drawn far enough ahead."""
    if starts.shape[0] == 0:
        return steady
    j = np.searchsorted(starts, t, side="right") - 1
    if j >= 0 and t < starts[j] + dur:
        t0 = starts[j]
        return steady + signs[j] * peak * 0.5 * (1.0 - math.cos(2 * math.pi * (t - t0) / dur))
    return steady


@njit(cache=True)
def observe_flat(qpos, qvel, xmat, PP, PX, G, E, SS, K, DK, obs):
    """:meth:`neurodob.vehicle.plant.Plant.observation` on a flat road (or open ground)."""
    w, qx, qy, qz = qpos[3], qpos[4], qpos[5], qpos[6]
    c = 1.0 - 2.0 * (qy * qy + qz * qz)
    s_ = 2.0 * (w * qz + qx * qy)
    nrm = _py_hypot(c, s_)
    c, s_ = c / nrm, s_ / nrm
    x, y = qpos[0], qpos[1]
    psi = math.atan2(s_, c)
    vx = qvel[0] * c + qvel[1] * s_
    vy = -qvel[0] * s_ + qvel[1] * c
    ch = int(PP[PP_CHASSIS])
    r = xmat[ch, 6] * qvel[3] + xmat[ch, 7] * qvel[4] + xmat[ch, 8] * qvel[5]
    if PP[PP_ROAD] != 0.0:
        last = int(PP[PP_LAST])
        length = PP[PP_LENGTH]
        i, s, e_y, e_psi, kap = project_2d(G, E, int(PX[PX_TR_I]), x, y, psi, last, int(PP[PP_MAXSTEPS]), length)
        PX[PX_TR_I] = i
        PX[PX_TR_S] = s
        PX[PX_TR_EY] = e_y
        PX[PX_TR_EPSI] = e_psi
        PX[PX_TR_KAP] = kap
        PX[PX_TR_DONE] = 1.0 if s >= length - PP[PP_END_TOL] else 0.0
        e_y_dot = vy + vx * e_psi
        e_psi_dot = r - vx * kap
        sa = s + PP[PP_PREVIEW]
        if sa >= length:
            kp = PP[PP_K_END]
        elif sa <= 0.0:
            kp = K[0]
        else:
            j = np.searchsorted(SS, sa, side="right") - 1
            if j > last:
                j = last
            kp = K[j] + DK[j] * (sa - SS[j])
    else:
        s = e_y = e_y_dot = e_psi = e_psi_dot = kap = kp = 0.0
    obs[S.E_Y] = e_y
    obs[S.E_Y_DOT] = e_y_dot
    obs[S.E_PSI] = e_psi
    obs[S.E_PSI_DOT] = e_psi_dot
    obs[S.SPEED] = vx
    obs[S.YAW_RATE] = r
    obs[S.CURVATURE] = kap
    obs[S.CURVATURE_PREVIEW] = kp
    obs[S.STEER_APPLIED] = 0.5 * (qpos[int(PP[PP_A0])] + qpos[int(PP[PP_A1])])
    obs[S.S] = s
    obs[S.X] = x
    obs[S.Y] = y
    obs[S.PSI] = psi
    obs[S.V_Y] = vy
    obs[S.TIME] = PX[PX_TIME]


@njit(cache=True)
def plant_step(u, ptrs, sensordata, site_xmat, xfrc, qpos, qvel, ctrl, warn, prm, idx, st, PP, PX, buf,
               starts, signs, hub_pos, susp_axis, susp_qadr, centres, normals, gaps):
    """:meth:`neurodob.vehicle.plant.Plant.step` with the speed hold (no acceleration command); ``u`` finite.
    Returns False when the physics diverged."""
    lim = PP[PP_MAX_STEER]
    u = lim if u > lim else (-lim if u < -lim else u)
    # steering chain: delay line, then the rate-limited lag
    nd = int(PP[PP_N_DELAY])
    if nd:
        i = int(PX[PX_STEER_I])
        u, buf[i] = buf[i], u
        PX[PX_STEER_I] = i + 1 if i + 1 < nd else 0
    out = PX[PX_STEER_OUT]
    du = PP[PP_LAG_K] * (u - out)
    m = PP[PP_MAX_STEP]
    out += m if du > m else (-m if du < -m else du)
    PX[PX_STEER_OUT] = out
    if PP[PP_ACK] == 0.0:
        ctrl[0] = out
        ctrl[1] = out
    else:
        ctrl[0], ctrl[1] = _wheel_angles(out, PP[PP_ACK], PP[PP_TRACK], PP[PP_WHEELBASE])
    w, x, y, z = qpos[3], qpos[4], qpos[5], qpos[6]
    c = 1.0 - 2.0 * (y * y + z * z)
    s = 2.0 * (w * z + x * y)
    n = _py_hypot(c, s)
    cpsi, spsi = c / n, s / n
    vx = qvel[0] * cpsi + qvel[1] * spsi
    # speed hold: PI on V_x, split over the driven wheels less each wheel's rolling resistance
    err = PX[PX_SPEED_SET] - vx
    PX[PX_INTEGRAL] += err * PP[PP_TS]
    demand = PP[PP_RR_FORCE] + PP[PP_KP] * err + PP[PP_KI] * PX[PX_INTEGRAL]
    rr = PP[PP_RR_COEF]
    for k in range(4):
        prm[P_FX_CMD + k] = PP[PP_SH0 + k] * demand - rr * st[S_FZ, k]
    ch = int(PP[PP_CHASSIS])
    t = PX[PX_TIME]
    if PP[PP_AERO_ON] != 0.0:
        fw = _wind_force(t, PP[PP_STEADY], PP[PP_PEAK], PP[PP_DUR], starts, signs) if PP[PP_HAS_WIND] != 0.0 else 0.0
        if PP[PP_HAS_WIND] != 0.0:
            PX[PX_WIND_F] = fw
        fx = -PP[PP_DRAG] * vx * abs(vx)
        fy = fw
        mx = -PP[PP_ARM_Z] * fy
        my = PP[PP_ARM_Z] * fx
        mz = PP[PP_ARM_X] * fy
        xfrc[ch, 0] = cpsi * fx - spsi * fy
        xfrc[ch, 1] = spsi * fx + cpsi * fy
        xfrc[ch, 2] = 0.0
        xfrc[ch, 3] = cpsi * mx - spsi * my
        xfrc[ch, 4] = spsi * mx + cpsi * my
        xfrc[ch, 5] = mz
    elif PP[PP_HAS_WIND] != 0.0:
        fw = _wind_force(t, PP[PP_STEADY], PP[PP_PEAK], PP[PP_DUR], starts, signs)
        PX[PX_WIND_F] = fw
        xfrc[ch, 0] = -spsi * fw
        xfrc[ch, 1] = cpsi * fw
    radial = PP[PP_FLAT_RADIAL] != 0.0
    for _ in range(int(PP[PP_NSUB])):
        call_md(ptrs[2], ptrs[0], ptrs[1])
        if radial:
            flat_ground_tyre_step(qpos, hub_pos, susp_axis, susp_qadr, centres, normals, gaps, sensordata, site_xmat,
                                  xfrc, prm, idx, st)
        else:
            tyre_step(sensordata, site_xmat, xfrc, prm, idx, st)
        call_md(ptrs[3], ptrs[0], ptrs[1])
    PX[PX_TIME] = t + PP[PP_TS]
    q0 = qpos[0]
    q1 = qpos[1]
    w0 = qvel[0]
    w5 = qvel[5]
    v = q0 + q1 + w0 + w5
    return (v - v == 0.0) and warn[0] == 0


def kernel_disabled() -> bool:
    """Whether ``$NEURODOB_KERNEL`` turns the compiled code off."""
    return (os.environ.get(KERNEL_ENV) or "").lower() in ("0", "python", "off")


def plant_reason(plant) -> str | None:
    """None when ``plant``'s control period can run compiled, else why not (one line)."""
    if kernel_disabled():
        return f"${KERNEL_ENV}={os.environ[KERNEL_ENV]}"
    if plant.substeps.path != "c" or step_addresses() is None:
        return f"the plant's step path is {plant.substeps.path!r} (the kernel calls libmujoco by address)"
    if plant.contact is not None or plant._road_3d:
        return "3-D road surfaces run in Python"
    if plant._varying_mu:
        return "a road of varying friction runs in Python"
    if plant.speed_profile is not None:
        return "a speed profile runs in Python"
    if plant.tyres.wheel_spin:
        return "wheel spin runs in Python"
    return None


WIND_MARGIN_S = 1.0   # the gust schedule is drawn at least this far past the step being computed


class PlantArrays:
    """The packed arrays of one plant for the compiled code: built once per plant (its parameters and the
    views into its ``MjData``); :meth:`load` copies the plant's mutable state in, :meth:`store` back out."""

    def __init__(self, plant, preview_m: float | None = None, off_limit: float = math.inf, record_qpos: bool = False):
        import mujoco

        from neurodob.road.geometry import _END_TOL_M

        self.plant = plant
        d, m = plant.data, plant.model
        st_chain, sh, wind, aero, tr = plant.steering, plant.speed_hold, plant.wind, plant.aero, plant.tracker
        PP = self.PP = np.zeros(N_PP)
        PP[PP_MAX_STEER] = plant.max_steer_rad
        PP[PP_LAG_K], PP[PP_MAX_STEP], PP[PP_N_DELAY] = st_chain._lag_k, st_chain._max_step, st_chain._n_delay
        PP[PP_ACK], PP[PP_TRACK], PP[PP_WHEELBASE] = plant._ackermann
        PP[PP_KP], PP[PP_KI], PP[PP_RR_FORCE], PP[PP_RR_COEF], PP[PP_TS] = (sh._kp, sh._ki, sh._rr_force_n, sh._rr_coef,
                                                                          sh._ts_s)
        PP[PP_SH0:PP_SH3 + 1] = sh._shares
        PP[PP_DRAG], PP[PP_ARM_X], PP[PP_ARM_Z] = aero.drag_factor, aero.arm_x_m, aero.arm_z_m
        PP[PP_AERO_ON] = 1.0 if (aero.active or plant._crosswind_moment) else 0.0
        PP[PP_STEADY], PP[PP_PEAK], PP[PP_DUR] = wind._steady, wind._peak, wind._duration
        PP[PP_NSUB], PP[PP_CHASSIS] = plant.n_substeps, plant._chassis_id
        PP[PP_A0], PP[PP_A1] = plant._steer_qadr
        PP[PP_PREVIEW] = plant.preview_m if preview_m is None else preview_m
        PP[PP_OFF_LIMIT] = off_limit
        PP[PP_RECORD] = 1.0 if record_qpos else 0.0
        if tr is not None:
            road = plant.road
            PP[PP_ROAD], PP[PP_LAST], PP[PP_MAXSTEPS], PP[PP_LENGTH] = 1.0, tr._last, tr._max_steps, tr._length
            PP[PP_K_END], PP[PP_END_TOL] = road.curvature_end_1pm, _END_TOL_M
            self.G, self.E = tr._G, tr._E
            self.SS = np.ascontiguousarray(road.s_m, float)
            self.K = np.ascontiguousarray(road.curvature_1pm, float)
            self.DK = np.ascontiguousarray(road.dcurvature_1pm2, float)
        else:
            self.G, self.E = np.zeros((1, 1)), np.zeros((1, 1))
            self.SS = self.K = self.DK = np.zeros(1)
        self.PX = np.zeros(N_PX)
        self.buf = np.zeros(max(st_chain._n_delay, 1))
        addr = step_addresses()
        self.ptrs = np.array([m._address, d._address, addr[0], addr[1]], np.int64)
        b = int(mujoco.mjtWarning.mjWARN_BADQACC)
        self.warn = d.warning.number[b:b + 1]
        self.starts = self.signs = np.zeros(0)
        self._n_gusts = -1
        self._gust_list = None
        t = plant.tyres
        self.step_args = (self.ptrs, d.sensordata, d.site_xmat, d.xfrc_applied, d.qpos, d.qvel, d.ctrl, self.warn,
                          t.prm, t.idx, t.state, PP, self.PX, self.buf)
        if plant.ground is not None:   # flat ground, radial tyre (neurodob.vehicle.contact.flat_ground_tyre_step)
            PP[PP_FLAT_RADIAL] = 1.0
            self.ground_args = plant.ground.arrays()
        else:
            z3, z = np.zeros((1, 3)), np.zeros(1)
            self.ground_args = (z3, z3, np.zeros(1, np.int64), z3, z3, z)
        self.observe_args = (d.qpos, d.qvel, d.xmat, PP, self.PX, self.G, self.E, self.SS, self.K, self.DK)

    def gusts_until(self, t_s: float) -> None:
        """Draw the gust schedule up to ``t_s`` [s] (in the order the Python wind draws it) and pack it."""
        p = self.plant
        if not p._has_wind:
            self.PP[PP_HAS_WIND] = 0.0
            return
        self.PP[PP_HAS_WIND] = 1.0
        wind = p.wind
        if wind._rng is not None and wind._next_start_s <= t_s:
            wind._force(t_s)
        if wind._starts is not self._gust_list or len(wind._starts) != self._n_gusts:  # a reset draws a new list
            self.starts, self.signs = np.array(wind._starts, float), np.array(wind._signs, float)
            self._gust_list, self._n_gusts = wind._starts, len(wind._starts)

    def load(self, tracker: bool = True) -> None:
        """The plant's mutable state (time, steering chain, speed hold, wind, and the tracker's unless
        ``tracker`` is False) into ``PX``/``buf``."""
        p = self.plant
        st, sh = p.steering, p.speed_hold
        self.PX[PX_TIME:PX_INTEGRAL + 1] = (p.time_s, st.output, st._i, sh.speed_mps, sh._integral_m)
        self.PX[PX_WIND_F] = p.wind.force_n
        self.buf[:] = st._buf
        tr = p.tracker
        if tr is not None and tracker:
            self.PX[PX_TR_I:PX_TR_DONE + 1] = (tr._i, tr.s_m, tr.e_y_m, tr.e_psi_rad, tr.curvature_1pm,
                                               1.0 if tr.done else 0.0)

    def store(self, tracker: bool = True) -> None:
        """``PX``/``buf`` back into the plant's Python objects."""
        p = self.plant
        st = p.steering
        t, out, i, _, integral = self.PX[PX_TIME:PX_INTEGRAL + 1].tolist()
        p.time_s = t
        st.output, st._i, st._buf = out, int(i), self.buf.tolist()
        p.speed_hold._integral_m = integral
        p.wind.force_n = self.PX[PX_WIND_F].item()
        if tracker:
            self.store_tracker()

    def store_tracker(self) -> None:
        tr = self.plant.tracker
        if tr is not None:
            i, tr.s_m, tr.e_y_m, tr.e_psi_rad, tr.curvature_1pm, done = self.PX[PX_TR_I:PX_TR_DONE + 1].tolist()
            tr._i, tr.done = int(i), done != 0.0


class CompiledPlantStep:
    """One control period of a qualifying plant (:func:`plant_reason`) in one compiled call, and its observation
    in another: what :meth:`Plant.step` (speed hold, no acceleration command) and :meth:`Plant.observation`
    (flat road) run when ``plant._fast`` is set. Each call loads the plant's state from its Python objects and
    stores it back, so the plant stays one object whichever path stepped it."""

    def __init__(self, plant):
        self.arrays = PlantArrays(plant)

    def step(self, u: float) -> bool:
        """Advance one control period with the finite command ``u`` [rad]; False when the physics diverged."""
        A = self.arrays
        A.load(tracker=False)   # the step does not move the tracker (the observation does)
        p = A.plant
        A.gusts_until(p.time_s + p.control_timestep_s + WIND_MARGIN_S)
        s = A.step_args
        g = A.ground_args
        ok = plant_step(u, s[0], s[1], s[2], s[3], s[4], s[5], s[6], s[7], s[8], s[9], s[10], s[11], s[12], s[13],
                        A.starts, A.signs, g[0], g[1], g[2], g[3], g[4], g[5])
        A.store(tracker=False)
        return ok

    def observe(self, out: np.ndarray, preview_m: float) -> None:
        """The signals vector into ``out`` (float64, ``neurodob.signals`` layout)."""
        A = self.arrays
        p = A.plant
        PX, PP = A.PX, A.PP
        PX[PX_TIME] = p.time_s
        PP[PP_PREVIEW] = preview_m
        tr = p.tracker
        if tr is not None:
            PX[PX_TR_I] = tr._i
        o = A.observe_args
        observe_flat(o[0], o[1], o[2], o[3], o[4], o[5], o[6], o[7], o[8], o[9], out)
        A.store_tracker()
