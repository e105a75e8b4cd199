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
called through their addresses passed in as integers (:func:`neurodob.vehicle.step_kernel.call_md`), so nothing
process-specific is baked into the compiled code. The plant's part of a step (steering chain, speed hold, wind,
substeps, observation) is :mod:`neurodob.vehicle.step_kernel`'s, which :meth:`Plant.step` also uses per step.
"""
from __future__ import annotations

import numpy as np
from numba import njit

from neurodob import signals as S
from neurodob.controllers.preview import _preview_sum
from neurodob.learning.runtime import _forward, _forward_general, _forward_mirror
from neurodob.sim.termination import Termination, left_lane
from neurodob.vehicle.step_kernel import (KERNEL_ENV, PP_OFF_LIMIT, PP_RECORD, PX_TR_DONE, WIND_MARGIN_S, PlantArrays,
                                          observe_flat, plant_reason, plant_step)

__all__ = ["compiled_reason", "run_compiled", "KERNEL_ENV"]

# controller kinds (the DOB is a flag on top of the first three)
C_LQR, C_LQR_FF, C_PREVIEW, C_NEURODOB = range(4)
# run status
ST_TIME, ST_END, ST_BEYOND, ST_BAD_CMD, ST_DIVERGED = range(5)   # ST_BEYOND: |e_y| past the run's end limit
_ENDS = (Termination.TIME_LIMIT, Termination.END_OF_ROAD)   # by status ST_TIME, ST_END
_left_lane = njit(cache=True)(left_lane)   # the one departure test of neurodob.sim.termination, compiled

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
             hub_pos, susp_axis, susp_qadr, centres, normals, gaps, obs, obs_log, cmd_log, tyre_log, qpos_log):
    """Up to ``n`` control steps of the lean runner's loop from the observation ``obs`` (already taken).

    Returns ``(steps, status, last command)``; status ST_TIME, ST_END (end of road), ST_BEYOND (past the end limit: the lane's or the road's),
    ST_BAD_CMD (non-finite command: nothing of that step reached the plant) or ST_DIVERGED."""
    record = PP[PP_RECORD] != 0.0
    end_limit = PP[PP_OFF_LIMIT]   # where the run ends [m]: the lane's or the road's limit (rollout)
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
        if not plant_step(u, ptrs, sensordata, site_xmat, xfrc, qpos, qvel, ctrl, warn, prm, idx, st, PP, PX,
                          buf, starts, signs, hub_pos, susp_axis, susp_qadr, centres, normals, gaps):
            return k, ST_DIVERGED, u
        observe_flat(qpos, qvel, xmat, PP, PX, G, E, SS, K, DK, obs)
        if _left_lane(obs[S.E_Y], end_limit):   # the precedence of neurodob.sim.termination
            return k, ST_BEYOND, u
        if PX[PX_TR_DONE] != 0.0:
            return k, ST_END, u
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
    if any(sh is controller for sh in dict(shadow).values()):
        return "the controller is its own shadow"
    if sensors is not None:
        return "sensors run in Python"
    if getattr(controller, "longitudinal", False):
        return "longitudinal controllers run in Python"
    why = plant_reason(plant)
    if why is not None:
        return why
    if plant._accel_mode:
        return "an acceleration command is in force"
    if type(plant).step is not _plant_step_method() or "step" in vars(plant) or "observation" in vars(plant):
        return "the plant's step or observation was replaced"
    spec = _controller_spec(controller)
    return spec if isinstance(spec, str) else None


def _plant_step_method():
    from neurodob.vehicle.plant import Plant

    return Plant.step


def run_compiled(controller, plant, n: int, preview_m: float, end_limit_m: float, beyond: Termination, obs, obs_log,
                 cmd_log, tyre_log, qpos_log, record_qpos: bool) -> tuple[int, Termination]:
    """The lean runner's loop in one compiled call (``compiled_reason(...)`` must be None): fills the logs
    from row 0, leaves the plant and the controller exactly as the Python loop would; returns
    ``(steps, termination)`` (a :class:`~neurodob.sim.termination.Termination`; ``end_limit_m``: |e_y| [m]
    beyond which the run ends, the lane's or the road's limit of :mod:`neurodob.sim.termination`, and ``beyond`` the
    reason it then ends with). Raises what the Python loop raises: :class:`~neurodob.errors.InputError`
    for a non-finite command, :class:`~neurodob.vehicle.plant.PlantDivergence` when the physics diverges."""
    from neurodob.errors import InputError
    from neurodob.vehicle.plant import PlantDivergence

    CI, CP, CS, net, extra, write_ctrl = _controller_spec(controller)
    A = PlantArrays(plant, preview_m, end_limit_m, record_qpos)
    A.load()
    A.gusts_until(plant.time_s + (n + 1) * plant.control_timestep_s + WIND_MARGIN_S)  # the gusts the run can meet
    d = plant.data
    t = plant.tyres
    W, bb, w_out, w_lin, mirror, x, xm, h, z = net
    k, status, u = run_loop(n, A.ptrs, d.sensordata, d.site_xmat, d.xfrc_applied, d.qpos, d.qvel, d.ctrl, d.xmat,
                            A.warn, t.prm, t.idx, t.state, A.PP, A.PX, A.buf, A.starts, A.signs, A.G, A.E, A.SS, A.K,
                            A.DK, CI, CP, CS, W, bb, w_out, w_lin, mirror, x, xm, h, z, *extra, *A.ground_args, obs,
                            obs_log, cmd_log, tyre_log, qpos_log)
    A.store()   # the Python objects take the kernel's state: plant and controller continue as after a Python run
    write_ctrl(CS)
    if status == ST_BAD_CMD:
        raise InputError(f"steering command must be finite, got {float(u)!r}")
    if status == ST_DIVERGED:
        raise PlantDivergence(f"physics diverged at t = {plant.time_s:.2f} s (non-finite state or bad acceleration)")
    return k, beyond if status == ST_BEYOND else _ENDS[status]
