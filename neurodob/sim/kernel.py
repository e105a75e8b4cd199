"""One compiled call for a whole lean closed-loop run: per control step the observation, the Frenet
tracker update, the controller, the steering chain, the speed hold, the wind and the physics substeps.

:func:`neurodob.sim.rollout.rollout` is the reference (Python per step); this module runs the same
arithmetic in one numba function (:func:`run_loop`), in the same order, calling the same compiled
pieces the Python path calls (the tyre kernel :func:`neurodob.vehicle.tyre.tyre_step`, the projection
:func:`neurodob.road.surface.project_2d`, NeuroDOB's folded network :mod:`neurodob.learning.runtime`)
and libmujoco's own ``mj_step1``/``mj_step2`` by address. A run through it equals the Python run to the
last bit in the tests (``tests/test_kernel.py``; the stated tolerance is 1e-12 in every logged signal).

What it covers (:func:`compiled_reason` says why a run does not qualify; such a run takes the Python path):

* plants on a flat road of one friction, or on open ground, with the constant-speed hold, the steering
  chain (delay, lag, rate limit, Ackermann), crosswind gusts, aerodynamic drag and crosswind moments,
  on the ``c`` step path; no wheel spin, no speed profile, no 3-D road surface, no split friction;
* controllers of the exact classes ``LQRController``, ``LQRFeedforwardController`` and ``PreviewController``
  (unscheduled), ``DOBController`` around any of them (``dob``, ``dob-known-curvature``, ``lqr-ff-dob``,
  ``preview-dob``; unscheduled), and ``NeuroDOBController`` (unscheduled; every feature kind: observation
  entries, ``delta_lqr``, curvature look-ahead, state and command history; with or without a linear skip
  path or mirror symmetry); a subclass, a plug-in or an object whose ``step`` was replaced runs in Python;
* runs without sensors or a longitudinal controller. Shadows (which never act) are stepped afterwards, in
  Python, on the logged observations in the same order: their commands are what they would have been.

Every kernel is compiled with ``cache=True`` (on disk, beside the module): the MuJoCo functions are
called through their addresses passed in as integers (:func:`_call_md`), so nothing process-specific is
baked into the compiled code.
"""
from __future__ import annotations

import ctypes
import math

import numpy as np
from numba import njit, types
from numba.extending import intrinsic

from neurodob import signals as S
from neurodob.controllers.preview import _preview_sum
from neurodob.learning.runtime import _forward, _forward_general, _forward_mirror
from neurodob.road.surface import project_2d
from neurodob.vehicle.tyre import P_FX_CMD, S_FZ, tyre_step

__all__ = ["compiled_reason", "run_compiled", "KERNEL_ENV"]

KERNEL_ENV = "NEURODOB_KERNEL"   # "0" (or "python") makes every rollout take the Python path

# controller kinds (the DOB is a flag on top of the first three)
C_LQR, C_LQR_FF, C_PREVIEW, C_NEURODOB = range(4)
# run status
ST_TIME, ST_END, ST_OFF, ST_BAD_CMD, ST_DIVERGED = range(5)

# plant parameters PP (float64)
(PP_MAX_STEER, PP_LAG_K, PP_MAX_STEP, PP_N_DELAY, PP_ACK, PP_TRACK, PP_WHEELBASE, PP_KP, PP_KI, PP_RR_FORCE,
 PP_RR_COEF, PP_TS, PP_SH0, PP_SH1, PP_SH2, PP_SH3, PP_DRAG, PP_ARM_X, PP_ARM_Z, PP_AERO_ON, PP_HAS_WIND,
 PP_STEADY, PP_PEAK, PP_DUR, PP_NSUB, PP_CHASSIS, PP_A0, PP_A1, PP_PREVIEW, PP_OFF_LIMIT, PP_ROAD, PP_LAST,
 PP_MAXSTEPS, PP_LENGTH, PP_K_END, PP_END_TOL, PP_RECORD) = range(37)
N_PP = 37
# plant state PX (float64)
PX_TIME, PX_STEER_OUT, PX_STEER_I, PX_SPEED_SET, PX_INTEGRAL, PX_TR_I, PX_TR_S, PX_TR_EY, PX_TR_EPSI, PX_TR_KAP, \
    PX_TR_DONE, PX_WIND_F = range(12)
N_PX = 12
# controller parameters CP (float64): gains k1..k4, c0, c2, then the observer's or the network's
CP_K1, CP_K2, CP_K3, CP_K4, CP_C0, CP_C2 = range(6)
CP_PHI1, CP_PHI3, CP_G1, CP_G3, CP_H1, CP_H3, CP_Q1, CP_Q3, CP_A, CP_CLIP = 6, 10, 14, 15, 16, 17, 18, 19, 20, 21
CP_EPS, CP_BOUT = 6, 7
CP_STEP_M = 22          # the preview window's spacing [m]
CP_T_LEN, CP_T_END = 23, 24   # NeuroDOB's curvature table: the road's length [m] and end curvature [1/m]
N_CP = 25
# controller integers CI (int64)
CI_KIND, CI_NSTAGE, CI_LQR_POS, CI_PLAIN, CI_FWD, CI_NSRC, CI_DOB, CI_PREV_ROAD, CI_SRC = range(9)  # CI_SRC: (j, obs index) pairs
# controller state CS (float64): DOB stages from CS_STAGES, its previous observation, d_raw, d_hat;
# NeuroDOB's counters
CS_HAS_PREV, CS_PREV, CS_D_RAW, CS_D_HAT, CS_STAGES = 0, 1, 7, 8, 9
CS_NONFINITE, CS_LAST_C, CS_LAST_LQR = 0, 1, 2
N_CS = 16
# NeuroDOB's history and look-ahead HI (int64): flags and counts, then (j, state index, lag) triples,
# (j, lag) pairs of the command history, the look-ahead features' input positions, the ring lengths
HI_HAS, HI_NSTATE, HI_NCMD, HI_CMDLEN, HI_NAHEAD, HI_POS, HI_STARTED = range(7)
MAX_HIST = 32
HI_STATE = 8
HI_CMD = HI_STATE + 3 * MAX_HIST
HI_AHEAD = HI_CMD + 2 * MAX_HIST
HI_RINGLEN = HI_AHEAD + MAX_HIST
N_HI = HI_RINGLEN + 4


# ------------------------------------------------------------------------------------------ MuJoCo by address
@intrinsic
def _call_md(typingctx, fn_addr, m_addr, d_addr):
    """Call ``void fn(const mjModel*, mjData*)`` at address ``fn_addr`` (all three are integers)."""
    from llvmlite import ir

    sig = types.void(types.int64, types.int64, types.int64)

    def codegen(context, builder, signature, args):
        fa, ma, da = args
        vp = ir.IntType(8).as_pointer()
        fnty = ir.FunctionType(ir.VoidType(), [vp, vp])
        fn = builder.inttoptr(fa, fnty.as_pointer())
        builder.call(fn, [builder.inttoptr(ma, vp), builder.inttoptr(da, vp)])
        return context.get_dummy_value()

    return sig, codegen


def _step_addresses() -> tuple[int, int] | None:
    """Addresses of libmujoco's ``mj_step1`` and ``mj_step2`` (the library the ``mujoco`` package loaded)."""
    from neurodob.vehicle import tyre

    if tyre.C_PATH_UNAVAILABLE is not None:
        return None
    return (ctypes.cast(tyre._mj_step1, ctypes.c_void_p).value, ctypes.cast(tyre._mj_step2, ctypes.c_void_p).value)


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
def _observe(qpos, qvel, xmat, PP, PX, G, E, SS, K, DK, obs):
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
def _plant_step(u, ptrs, sensordata, site_xmat, xfrc, qpos, qvel, ctrl, warn, prm, idx, st, PP, PX, buf,
                starts, signs):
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
    for _ in range(int(PP[PP_NSUB])):
        _call_md(ptrs[2], ptrs[0], ptrs[1])
        tyre_step(sensordata, site_xmat, xfrc, prm, idx, st)
        _call_md(ptrs[3], ptrs[0], ptrs[1])
    PX[PX_TIME] = t + PP[PP_TS]
    q0 = qpos[0]
    q1 = qpos[1]
    w0 = qvel[0]
    w5 = qvel[5]
    v = q0 + q1 + w0 + w5
    return (v - v == 0.0) and warn[0] == 0


@njit(cache=True)
def _controller(obs, CI, CP, CS, W, b, w_out, w_lin, mirror, x, xm, h, z, pk, pr_s, pr_k, pr_start,
                HI, rings, cmd_ring, ahead_t, TS, TK, TDK):
    """The controller's ``step(obs)`` (kinds C_*), same arithmetic as its Python class."""
    kind = CI[CI_KIND]
    e_y, e_y_dot, e_psi, e_psi_dot = obs[S.E_Y], obs[S.E_Y_DOT], obs[S.E_PSI], obs[S.E_PSI_DOT]
    if kind == C_NEURODOB:
        u = -(CP[CP_K1] * e_y + CP[CP_K2] * e_y_dot + CP[CP_K3] * e_psi + CP[CP_K4] * e_psi_dot)
        nsrc = CI[CI_NSRC]
        for k in range(nsrc):
            x[CI[CI_SRC + 2 * k]] = obs[CI[CI_SRC + 2 * k + 1]]
        lp = CI[CI_LQR_POS]
        if lp >= 0:
            x[lp] = u
        for k in range(HI[HI_NAHEAD]):   # CurvatureTable.at(s + v t)
            sa = obs[S.S] + obs[S.SPEED] * ahead_t[k]
            if sa >= CP[CP_T_LEN]:
                kap = CP[CP_T_END]
            elif sa <= 0.0:
                kap = TK[0]
            else:
                jj = np.searchsorted(TS, sa, side="right") - 1
                if jj > TS.shape[0] - 2:
                    jj = TS.shape[0] - 2
                kap = TK[jj] + TDK[jj] * (sa - TS[jj])
            x[HI[HI_AHEAD + k]] = kap
        has_hist = HI[HI_HAS] != 0
        if has_hist:
            if HI[HI_STARTED] == 0:   # the first observation fills the state rings, the command ring is zero
                for i in range(4):
                    for q in range(HI[HI_RINGLEN + i]):
                        rings[i, q] = obs[S.E_Y + i]
                for q in range(cmd_ring.shape[0]):
                    cmd_ring[q] = 0.0
                HI[HI_POS] = 0
                HI[HI_STARTED] = 1
            p = HI[HI_POS]
            for k in range(HI[HI_NSTATE]):
                si = HI[HI_STATE + 3 * k + 1]
                x[HI[HI_STATE + 3 * k]] = rings[si, (p - HI[HI_STATE + 3 * k + 2]) % HI[HI_RINGLEN + si]]
            for k in range(HI[HI_NCMD]):
                x[HI[HI_CMD + 2 * k]] = cmd_ring[(p - HI[HI_CMD + 2 * k + 1]) % HI[HI_CMDLEN]]
        if CI[CI_PLAIN] != 0:
            total = u + e_y + e_y_dot + e_psi + e_psi_dot
        else:
            acc = 0.0   # sum(buf.tolist()): the same left-to-right sum (only its finiteness matters)
            for k in range(x.shape[0]):
                acc += x[k]
            total = u + acc
        if total - total != 0.0:
            CS[CS_NONFINITE] += 1.0
            dc = 0.0
        else:
            fwd = CI[CI_FWD]
            if fwd == 2:
                dc = _forward_mirror(x, xm, W, b, w_out, CP[CP_BOUT], w_lin, mirror, h, z)
            elif fwd == 1:
                dc = _forward_general(x, W, b, w_out, CP[CP_BOUT], w_lin, h, z)
            else:
                dc = _forward(x, W, b, w_out, CP[CP_BOUT], h, z)
            e = CP[CP_EPS]
            if dc > e:
                dc = e
            elif dc < -e:
                dc = -e
            elif dc != dc:
                dc = 0.0
        CS[CS_LAST_LQR] = u
        CS[CS_LAST_C] = dc
        out = u + dc
        if has_hist:   # this step's state and command become history
            p = HI[HI_POS]
            for i in range(4):
                n_i = HI[HI_RINGLEN + i]
                if n_i:
                    rings[i, p % n_i] = obs[S.E_Y + i]
            if HI[HI_CMDLEN]:
                cmd_ring[p % HI[HI_CMDLEN]] = out
            HI[HI_POS] = p + 1
        return out
    fb = CP[CP_K1] * e_y + CP[CP_K2] * e_y_dot + CP[CP_K3] * e_psi + CP[CP_K4] * e_psi_dot
    if kind == C_LQR_FF:
        v = obs[S.SPEED]
        base = (CP[CP_C0] + CP[CP_C2] * v * v) * obs[S.CURVATURE] - fb
    else:
        base = -fb
        if kind == C_PREVIEW and CI[CI_PREV_ROAD] != 0:
            base -= _preview_sum(obs[S.S], CP[CP_STEP_M], pk, pr_s, pr_k, pr_start)
    if CI[CI_DOB] == 0:
        return base
    # the disturbance observer's update (DisturbanceObserver.update)
    v = obs[S.SPEED]
    has_prev = CS[CS_HAS_PREV] != 0.0
    p1, p2, p3, p4, pdd = CS[CS_PREV], CS[CS_PREV + 1], CS[CS_PREV + 2], CS[CS_PREV + 3], CS[CS_PREV + 4]
    CS[CS_PREV] = e_y
    CS[CS_PREV + 1] = e_y_dot
    CS[CS_PREV + 2] = e_psi
    CS[CS_PREV + 3] = e_psi_dot
    CS[CS_PREV + 4] = v * obs[S.CURVATURE]
    CS[CS_PREV + 5] = v
    CS[CS_HAS_PREV] = 1.0
    if not has_prev:
        return base - CS[CS_D_HAT]
    ua = obs[S.STEER_APPLIED]
    f = CP_PHI1
    r1 = (e_y_dot - (CP[f] * p1 + CP[f + 1] * p2 + CP[f + 2] * p3 + CP[f + 3] * p4) - CP[CP_G1] * ua
          - CP[CP_H1] * pdd)
    f = CP_PHI3
    r3 = (e_psi_dot - (CP[f] * p1 + CP[f + 1] * p2 + CP[f + 2] * p3 + CP[f + 3] * p4) - CP[CP_G3] * ua
          - CP[CP_H3] * pdd)
    d = CP[CP_Q1] * r1 + CP[CP_Q3] * r3
    CS[CS_D_RAW] = d
    a = CP[CP_A]
    for i in range(CI[CI_NSTAGE]):
        d = CS[CS_STAGES + i] + a * (d - CS[CS_STAGES + i])
        CS[CS_STAGES + i] = d
    c = CP[CP_CLIP]
    d = c if d > c else (-c if d < -c else d)
    CS[CS_D_HAT] = d
    return base - d


@njit(cache=True)
def run_loop(n, ptrs, sensordata, site_xmat, xfrc, qpos, qvel, ctrl, xmat, warn, prm, idx, st, PP, PX, buf,
             starts, signs, G, E, SS, K, DK, CI, CP, CS, W, b, w_out, w_lin, mirror, x, xm, h, z,
             pk, pr_s, pr_k, pr_start, HI, rings, cmd_ring, ahead_t, TS, TK, TDK,
             obs, obs_log, cmd_log, tyre_log, qpos_log):
    """Up to ``n`` control steps of the lean runner's loop from the observation ``obs`` (already taken).

    Returns ``(steps, status, last command)``; status ST_TIME, ST_END (end of road), ST_OFF (off road),
    ST_BAD_CMD (non-finite command: nothing of that step reached the plant) or ST_DIVERGED."""
    record = PP[PP_RECORD] != 0.0
    off = PP[PP_OFF_LIMIT]
    nq = qpos.shape[0]
    k = 0
    u = 0.0
    while k < n:
        u = _controller(obs, CI, CP, CS, W, b, w_out, w_lin, mirror, x, xm, h, z, pk, pr_s, pr_k, pr_start,
                        HI, rings, cmd_ring, ahead_t, TS, TK, TDK)
        for j in range(obs.shape[0]):
            obs_log[k, j] = obs[j]
        cmd_log[k] = u
        for r in range(st.shape[0]):
            for c in range(4):
                tyre_log[k, r, c] = st[r, c]
        if record:
            for j in range(nq):
                qpos_log[k, j] = qpos[j]
        k += 1
        if u - u != 0.0:
            return k, ST_BAD_CMD, u
        if not _plant_step(u, ptrs, sensordata, site_xmat, xfrc, qpos, qvel, ctrl, warn, prm, idx, st, PP, PX,
                           buf, starts, signs):
            return k, ST_DIVERGED, u
        _observe(qpos, qvel, xmat, PP, PX, G, E, SS, K, DK, obs)
        if PX[PX_TR_DONE] != 0.0:
            return k, ST_END, u
        if abs(obs[S.E_Y]) > off:
            return k, ST_OFF, u
    return k, ST_TIME, u


# ------------------------------------------------------------------------------------------ the Python side
def _controller_spec(c):
    """``(CI, CP, CS, net arrays, preview and history arrays, writer)`` for a compilable controller, or a string:
    why it is not one. ``writer(CS)`` puts the kernel's controller state back into ``c`` after the run."""
    from neurodob.controllers.dob import DOBController
    from neurodob.controllers.lqr import LQRController, LQRFeedforwardController
    from neurodob.controllers.neurodob import NeuroDOBController
    from neurodob.controllers.preview import PreviewController

    if "step" in vars(c):
        return "its step() was replaced on the instance"
    CI = np.zeros(CI_SRC + 2 * 64, np.int64)
    CP = np.zeros(N_CP)
    CS = np.zeros(N_CS)
    net = None
    z1 = np.zeros(1)
    prev = (z1, z1, z1, np.zeros(1, np.int64))
    hist = (np.zeros(N_HI, np.int64), np.zeros((4, 1)), z1.copy(), z1.copy(), z1, z1, z1)
    bases = (LQRController, LQRFeedforwardController, PreviewController)

    def base_kind(base):
        nonlocal prev
        if type(base) not in bases or "step" in vars(base):
            return f"controller {type(base).__name__} is not one of the compiled kinds"
        if base._sched is not None:
            return f"a speed-scheduled {type(base).__name__} is not compiled"
        CP[CP_K1:CP_K4 + 1] = (base._k1, base._k2, base._k3, base._k4)
        if type(base) is LQRFeedforwardController:
            CP[CP_C0], CP[CP_C2] = base._c0, base._c2
            return C_LQR_FF
        if type(base) is PreviewController:
            if base._road_s is not None:
                CI[CI_PREV_ROAD] = 1
                CP[CP_STEP_M] = base._step_m
                prev = (np.ascontiguousarray(base.Kp, float), base._road_s, base._road_curvature, base._start)
            return C_PREVIEW
        return C_LQR

    def nothing(CS):
        return None

    writer = nothing
    if type(c) in bases:
        kind = base_kind(c)
        if isinstance(kind, str):
            return kind
    elif type(c) is DOBController:
        kind = base_kind(c.base)
        if isinstance(kind, str):
            return kind
        CI[CI_DOB] = 1
        o = c.observer
        if o._sched is not None:
            return "a speed-scheduled DOB is not compiled"
        if o._n > N_CS - CS_STAGES:
            return f"a DOB of order {o._n} is not compiled"
        CP[CP_PHI1:CP_PHI1 + 4] = o._phi1
        CP[CP_PHI3:CP_PHI3 + 4] = o._phi3
        CP[CP_G1], CP[CP_G3], CP[CP_H1], CP[CP_H3], CP[CP_Q1], CP[CP_Q3] = (o._g1, o._g3, o._h1, o._h3, o._p1, o._p3)
        CP[CP_A], CP[CP_CLIP] = o._a, o._clip
        CI[CI_NSTAGE] = o._n
        CS[CS_STAGES:CS_STAGES + o._n] = o._stages
        if o._prev is not None:
            CS[CS_HAS_PREV] = 1.0
            CS[CS_PREV:CS_PREV + 6] = o._prev
        CS[CS_D_RAW], CS[CS_D_HAT] = o.d_raw, o.d_hat

        def writer(CS, o=o):
            o._stages = CS[CS_STAGES:CS_STAGES + o._n].tolist()
            o._prev = tuple(CS[CS_PREV:CS_PREV + 6].tolist()) if CS[CS_HAS_PREV] else None
            o.d_raw, o.d_hat = float(CS[CS_D_RAW]), float(CS[CS_D_HAT])
    elif type(c) is NeuroDOBController:
        if c.schedule is not None:
            return "a speed-scheduled NeuroDOB is not compiled"
        if len(c._src) > 64:
            return "NeuroDOB with more than 64 observation features is not compiled"
        if max(len(c._ahead), len(c._state_hist), len(c._cmd_hist)) > MAX_HIST:
            return f"NeuroDOB with more than {MAX_HIST} look-ahead or history features of one kind is not compiled"
        if c._ahead and c._table is None:
            return "NeuroDOB's look-ahead features have no road (reset(road) first)"
        *hist, (CP[CP_T_LEN], CP[CP_T_END]) = _history_spec(c)
        hist = tuple(hist)
        kind = C_NEURODOB
        CP[CP_K1:CP_K4 + 1] = (c._k0, c._k1, c._k2, c._k3)
        CP[CP_EPS] = c.epsilon1_rad
        m = c.net
        CP[CP_BOUT] = m._b_out
        CI[CI_LQR_POS] = c._lqr_pos
        CI[CI_PLAIN] = 1 if c._plain else 0
        CI[CI_FWD] = 2 if m.mirror is not None else (1 if m._general else 0)
        CI[CI_NSRC] = len(c._src)
        for k, (j, i) in enumerate(c._src):
            CI[CI_SRC + 2 * k], CI[CI_SRC + 2 * k + 1] = j, i
        mirror = m.mirror if m.mirror is not None else np.zeros(m.n_in)
        net = (m._W, m._b, m._w_out, m._w_lin, mirror, m._x, m._xm, m._h, m._z)
        CS[CS_NONFINITE], CS[CS_LAST_C], CS[CS_LAST_LQR] = c.nonfinite_inputs, c.last_delta_c, c.last_delta_lqr

        def writer(CS, c=c, hist=hist):
            c.nonfinite_inputs = int(CS[CS_NONFINITE])
            c.last_delta_c, c.last_delta_lqr = float(CS[CS_LAST_C]), float(CS[CS_LAST_LQR])
            HI, rings, cmd_ring = hist[0], hist[1], hist[2]
            if HI[HI_HAS] and HI[HI_STARTED]:
                c._rings = {i: rings[i, :n].tolist() for i, n in c._ring_len.items()}
                c._cmd_ring = cmd_ring[:c._cmd_len].tolist()
                c._pos = int(HI[HI_POS])
    else:
        return f"controller {type(c).__name__} is not one of the compiled kinds"
    CI[CI_KIND] = kind
    if net is None:
        net = (np.zeros((0, 1, 1)), np.zeros((0, 1)), z1, z1, z1, z1, z1.copy(), z1.copy(), z1.copy())
    return CI, CP, CS, net, prev + hist, writer


def _history_spec(c):
    """NeuroDOB's look-ahead and history as the kernel's arrays ``(HI, rings, cmd_ring, ahead_t, TS, TK, TDK)``
    (its rings as they stand: a run may continue a history already started)."""
    HI = np.zeros(N_HI, np.int64)
    HI[HI_HAS] = 1 if c._has_hist else 0
    HI[HI_NSTATE], HI[HI_NCMD], HI[HI_CMDLEN], HI[HI_NAHEAD] = len(c._state_hist), len(c._cmd_hist), c._cmd_len, len(c._ahead)
    for k, (j, si, lag) in enumerate(c._state_hist):
        HI[HI_STATE + 3 * k:HI_STATE + 3 * k + 3] = (j, si, lag)
    for k, (j, lag) in enumerate(c._cmd_hist):
        HI[HI_CMD + 2 * k:HI_CMD + 2 * k + 2] = (j, lag)
    ahead_t = np.zeros(max(len(c._ahead), 1))
    for k, (j, t) in enumerate(c._ahead):
        HI[HI_AHEAD + k] = j
        ahead_t[k] = t
    for i, n in c._ring_len.items():
        HI[HI_RINGLEN + i] = n
    rings = np.zeros((4, max([1, *c._ring_len.values()])))
    cmd_ring = np.zeros(max(c._cmd_len, 1))
    if c._has_hist and c._rings is not None:
        HI[HI_STARTED], HI[HI_POS] = 1, c._pos
        for i, ring in c._rings.items():
            rings[i, :len(ring)] = ring
        cmd_ring[:c._cmd_len] = c._cmd_ring
    if c._ahead:
        t = c._table
        TS, TK, TDK = np.array(t._S, float), np.array(t._K, float), np.array(t._DK, float)
        length_end = (t._length, t._end)
    else:
        TS = TK = TDK = np.zeros(2)
        length_end = (0.0, 0.0)
    return HI, rings, cmd_ring, ahead_t, TS, TK, TDK, length_end


def compiled_reason(controller, plant, shadow=(), sensors=None) -> str | None:
    """None when a :func:`~neurodob.sim.rollout.rollout` of ``controller`` on ``plant`` runs compiled
    (:func:`run_compiled`), else why it runs in Python (one line)."""
    import os

    if (os.environ.get(KERNEL_ENV) or "").lower() in ("0", "python", "off"):
        return f"${KERNEL_ENV}={os.environ[KERNEL_ENV]}"
    if any(sh is controller for sh in dict(shadow).values()):
        return "the controller is its own shadow"
    if sensors is not None:
        return "sensors run in Python"
    if getattr(controller, "longitudinal", False):
        return "longitudinal controllers run in Python"
    if plant.substeps.path != "c" or _step_addresses() is None:
        return f"the plant's step path is {plant.substeps.path!r} (the kernel calls libmujoco by address)"
    if plant.contact is not None or plant._road_3d:
        return "3-D road surfaces run in Python"
    if plant._varying_mu:
        return "a road of varying friction runs in Python"
    if plant.speed_profile is not None:
        return "a speed profile runs in Python"
    if plant.tyres.wheel_spin:
        return "wheel spin runs in Python"
    if plant._accel_mode:
        return "an acceleration command is in force"
    if type(plant).step is not _plant_step_method() or "step" in vars(plant) or "observation" in vars(plant):
        return "the plant's step or observation was replaced"
    spec = _controller_spec(controller)
    return spec if isinstance(spec, str) else None


def _plant_step_method():
    from neurodob.vehicle.plant import Plant

    return Plant.step


_WIND_MARGIN_S = 1.0   # the gust schedule is drawn this far past the run's last step


def run_compiled(controller, plant, n: int, preview_m: float, off_limit: float, obs, obs_log, cmd_log, tyre_log,
                 qpos_log, record_qpos: bool) -> tuple[int, str]:
    """The lean runner's loop in one compiled call (``compiled_reason(...)`` must be None): fills the logs
    from row 0, leaves the plant and the controller exactly as the Python loop would; returns
    ``(steps, termination)``. Raises what the Python loop raises: :class:`~neurodob.errors.InputError`
    for a non-finite command, :class:`~neurodob.vehicle.plant.PlantDivergence` when the physics diverges."""
    import mujoco

    from neurodob.errors import InputError
    from neurodob.road.geometry import _END_TOL_M
    from neurodob.vehicle.plant import PlantDivergence

    CI, CP, CS, net, extra, write_ctrl = _controller_spec(controller)
    d, m = plant.data, plant.model
    ch, st_chain, sh, wind, aero, tr = plant._chassis_id, plant.steering, plant.speed_hold, plant.wind, plant.aero, plant.tracker
    PP = np.zeros(N_PP)
    PP[PP_MAX_STEER] = plant.max_steer_rad
    PP[PP_LAG_K], PP[PP_MAX_STEP], PP[PP_N_DELAY] = st_chain._lag_k, st_chain._max_step, st_chain._n_delay
    PP[PP_ACK], PP[PP_TRACK], PP[PP_WHEELBASE] = plant._ackermann
    PP[PP_KP], PP[PP_KI], PP[PP_RR_FORCE], PP[PP_RR_COEF], PP[PP_TS] = sh._kp, sh._ki, sh._rr_force_n, sh._rr_coef, sh._ts_s
    PP[PP_SH0:PP_SH3 + 1] = sh._shares
    PP[PP_DRAG], PP[PP_ARM_X], PP[PP_ARM_Z] = aero.drag_factor, aero.arm_x_m, aero.arm_z_m
    PP[PP_AERO_ON] = 1.0 if (aero.active or plant._crosswind_moment) else 0.0
    PP[PP_HAS_WIND] = 1.0 if plant._has_wind else 0.0
    PP[PP_STEADY], PP[PP_PEAK], PP[PP_DUR] = wind._steady, wind._peak, wind._duration
    if plant._has_wind and wind._rng is not None:   # the gusts the run can meet, drawn in the same order
        wind._force(plant.time_s + (n + 1) * plant.control_timestep_s + _WIND_MARGIN_S)
    starts, signs = np.array(wind._starts, float), np.array(wind._signs, float)
    PP[PP_NSUB], PP[PP_CHASSIS] = plant.n_substeps, ch
    PP[PP_A0], PP[PP_A1] = plant._steer_qadr
    PP[PP_PREVIEW], PP[PP_OFF_LIMIT] = preview_m, off_limit
    PP[PP_RECORD] = 1.0 if record_qpos else 0.0
    PX = np.zeros(N_PX)
    PX[PX_TIME] = plant.time_s
    PX[PX_STEER_OUT], PX[PX_STEER_I] = st_chain.output, st_chain._i
    PX[PX_SPEED_SET], PX[PX_INTEGRAL] = sh.speed_mps, sh._integral_m
    PX[PX_WIND_F] = wind.force_n
    if tr is not None:
        road = plant.road
        PP[PP_ROAD], PP[PP_LAST], PP[PP_MAXSTEPS], PP[PP_LENGTH] = 1.0, tr._last, tr._max_steps, tr._length
        PP[PP_K_END], PP[PP_END_TOL] = road.curvature_end_1pm, _END_TOL_M
        PX[PX_TR_I], PX[PX_TR_S], PX[PX_TR_EY], PX[PX_TR_EPSI] = tr._i, tr.s_m, tr.e_y_m, tr.e_psi_rad
        PX[PX_TR_KAP], PX[PX_TR_DONE] = tr.curvature_1pm, 1.0 if tr.done else 0.0
        G, E = tr._G, tr._E
        SS = np.ascontiguousarray(road.s_m, float)
        K = np.ascontiguousarray(road.curvature_1pm, float)
        DK = np.ascontiguousarray(road.dcurvature_1pm2, float)
    else:
        G, E = np.zeros((1, 1)), np.zeros((1, 1))
        SS = K = DK = np.zeros(1)
    buf = np.array(st_chain._buf, float)
    addr = _step_addresses()
    ptrs = np.array([m._address, d._address, addr[0], addr[1]], np.int64)
    b = mujoco.mjtWarning.mjWARN_BADQACC
    warn = d.warning.number[int(b):int(b) + 1]
    t = plant.tyres
    W, bb, w_out, w_lin, mirror, x, xm, h, z = net
    k, status, u = run_loop(n, ptrs, d.sensordata, d.site_xmat, d.xfrc_applied, d.qpos, d.qvel, d.ctrl, d.xmat, warn,
                            t.prm, t.idx, t.state, PP, PX, buf, starts, signs, G, E, SS, K, DK, CI, CP, CS,
                            W, bb, w_out, w_lin, mirror, x, xm, h, z, *extra, obs, obs_log, cmd_log, tyre_log,
                            qpos_log)
    # the Python objects take the kernel's state: the plant and the controller continue as after a Python run
    plant.time_s = float(PX[PX_TIME])
    st_chain.output, st_chain._i, st_chain._buf = float(PX[PX_STEER_OUT]), int(PX[PX_STEER_I]), buf.tolist()
    sh._integral_m = float(PX[PX_INTEGRAL])
    wind.force_n = float(PX[PX_WIND_F])
    if tr is not None:
        tr._i, tr.s_m, tr.e_y_m, tr.e_psi_rad = int(PX[PX_TR_I]), float(PX[PX_TR_S]), float(PX[PX_TR_EY]), float(PX[PX_TR_EPSI])
        tr.curvature_1pm, tr.done = float(PX[PX_TR_KAP]), bool(PX[PX_TR_DONE])
    write_ctrl(CS)
    if status == ST_BAD_CMD:
        raise InputError(f"steering command must be finite, got {float(u)!r}")
    if status == ST_DIVERGED:
        raise PlantDivergence(f"physics diverged at t = {plant.time_s:.2f} s (non-finite state or bad acceleration)")
    return k, ("time_limit", "end_of_road", "off_road")[status]
