"""Tyre force model, compiled with numba (it runs once per physics step for four tyres).

Per tyre, in the wheel frame (x along the wheel heading, y to its left):

* slip angle ``alpha = -atan2(v_y, max(|v_x|, v_min))`` [rad], lagged by a first-order relaxation
  length sigma: ``alpha_eff += (1 - exp(-|v_x| dt / sigma)) (alpha - alpha_eff)``;
* cornering stiffness with load sensitivity ``C(Fz) = C0 (Fz/Fz0) (1 + q (1 - Fz/Fz0))`` [N/rad],
  equal to C0 at the static load Fz0 (the paper's per-tyre value);
* ``linear`` model: ``Fy = C0 alpha_eff`` (constant stiffness: what the bicycle model assumes);
  ``magic_formula``: ``Fy = D sin(C atan(B a - E (B a - atan(B a))))`` with ``D = sqrt((mu Fz)^2 - Fx^2)``
  (friction circle) and ``B = C(Fz) / (C D)`` so that the slope at zero slip is C(Fz);
* longitudinal force ``Fx`` (drive and rolling resistance) limited to the friction circle.

Forces are applied as ``xfrc_applied`` on the wheel bodies: the force at the contact patch, i.e. the
force at the wheel centre plus the moment of lifting it by the wheel radius (so roll and pitch
moments come out right).
"""
from __future__ import annotations

import ctypes
import glob
import math
import os

import mujoco
import numpy as np
from numba import njit, types
from numba.extending import intrinsic

from neurodob.vehicle import magic_formula as mf
from neurodob.vehicle.driveline import spin_update

MODEL_LINEAR = 0
MODEL_MAGIC_FORMULA = 1
V_MIN_MPS = 1.0  # slip angles are computed with |v_x| >= this [m/s]


# Layout of the packed arrays the compiled kernel reads (numba takes flat arrays, not objects). Only
# :func:`pack_parameters`, :func:`pack_indices`, :class:`TyreArrays` and the kernel use these offsets.
# ``prm`` (float64): scalars, then four values each (FL, FR, RL, RR)
P_MODEL, P_Q_LOAD, P_SHAPE_C, P_CURV_E, P_SIGMA, P_RADIUS, P_DT = range(7)
P_C0, P_FZ0, P_MU, P_FX_CMD = 7, 11, 15, 19          # four values each (FL, FR, RL, RR)
# the chassis parts (neurodob.vehicle.driveline, neurodob.vehicle.magic_formula): flags and scalars ...
P_SPIN, P_MZ, P_INERTIA, P_SHAPE_CX, P_CURV_EX, P_TRAIL0, P_TRAIL_C, P_TRAIL_BREL, P_RR, P_Q_MU = range(23, 33)
P_CK0, P_T_DRIVE, P_T_HOLD, P_TRAIL_MECH = 33, 37, 41, 45  # ... and four values each
P_KZ, P_CZ = 49, 50                    # radial tyre stiffness [N/m], damping [N s/m] (3-D roads; 0: MuJoCo contact)
P_FZ_STATIC = 51                       # the plant's own static loads [N], four values (the radial spring's preload)
N_PRM = 55
# ``idx`` (int64): four indices each
I_VEL, I_LOAD, I_SITE, I_BODY = 0, 4, 8, 12
N_IDX = 16
# rows of the per-tyre state array ``st`` (8 x 4)
S_ALPHA_EFF, S_FY, S_FX, S_FZ, S_ALPHA, S_OMEGA, S_KAPPA, S_MZ = range(8)
STATE_ROWS = ("alpha_eff_rad", "fy_n", "fx_n", "fz_n", "alpha_rad", "omega_radps", "kappa", "mz_nm")
N_STATE = len(STATE_ROWS)
CORNERS = ("front_left", "front_right", "rear_left", "rear_right")
MODEL_KINDS = {"linear": MODEL_LINEAR, "magic_formula": MODEL_MAGIC_FORMULA}


def pack_parameters(tyre_cfg, wheel_radius_m: float, physics_timestep_s: float, static_loads_n,
                    driveline_cfg=None, caster_trail_m: float = 0.0, plant_static_loads_n=None) -> np.ndarray:
    """The kernel's parameter array ``prm`` for a :class:`~neurodob.vehicle.plant_config.TyreConfig`.

    ``static_loads_n``: the four static loads Fz0 [N] at which each tyre's stiffness is the configured
    one (the nominal vehicle's). The friction ``mu`` starts at ``tyre_cfg.friction`` and the drive
    forces (or, with wheel spin, the drive and brake torques) at zero; the plant updates them in place
    (:class:`TyreArrays` views). ``driveline_cfg`` (wheel spin) and ``caster_trail_m`` (the front
    wheels' mechanical trail, with ``tyre_cfg.aligning_moment``) switch on the chassis parts.
    ``plant_static_loads_n``: the plant's own static loads [N] (its mass scale included; default
    ``static_loads_n``), the preload of the radial tyre spring on 3-D roads.
    """
    prm = np.zeros(N_PRM)
    prm[P_MODEL] = MODEL_KINDS[tyre_cfg.model]
    prm[P_Q_LOAD] = tyre_cfg.load_sensitivity
    prm[P_SHAPE_C] = tyre_cfg.shape_c
    prm[P_CURV_E] = tyre_cfg.curvature_e
    prm[P_SIGMA] = tyre_cfg.relaxation_length_m
    prm[P_RADIUS] = wheel_radius_m
    prm[P_DT] = physics_timestep_s
    c_front = tyre_cfg.cornering_stiffness_front_npr * tyre_cfg.stiffness_scale
    c_rear = tyre_cfg.cornering_stiffness_rear_npr * tyre_cfg.stiffness_scale
    prm[P_C0:P_C0 + 4] = (c_front, c_front, c_rear, c_rear)
    prm[P_FZ0:P_FZ0 + 4] = static_loads_n
    prm[P_MU:P_MU + 4] = tyre_cfg.friction
    from neurodob.vehicle.magic_formula import tyre_params

    tp = tyre_params(tyre_cfg, 1.0, 1.0)  # the load-independent coefficients
    prm[P_SPIN] = 1.0 if driveline_cfg is not None and driveline_cfg.wheel_spin else 0.0
    prm[P_MZ] = 1.0 if tyre_cfg.aligning_moment else 0.0
    prm[P_INERTIA] = driveline_cfg.wheel_spin_inertia_kgm2 if driveline_cfg is not None else 1.0
    prm[P_SHAPE_CX] = tp.shape_cx
    prm[P_CURV_EX] = tp.curv_ex
    prm[P_TRAIL0] = tp.trail0_m
    prm[P_TRAIL_C] = tp.trail_c
    prm[P_TRAIL_BREL] = tp.trail_b_rel
    prm[P_RR] = tyre_cfg.rolling_resistance
    prm[P_Q_MU] = tyre_cfg.friction_load_sensitivity
    prm[P_CK0:P_CK0 + 4] = tyre_cfg.longitudinal_stiffness_per_load * np.asarray(static_loads_n, float)
    prm[P_TRAIL_MECH:P_TRAIL_MECH + 4] = (caster_trail_m, caster_trail_m, 0.0, 0.0)
    if tyre_cfg.vertical_model == "radial_spring":
        prm[P_KZ] = tyre_cfg.radial_stiffness_npm
        prm[P_CZ] = tyre_cfg.radial_damping_nspm
    prm[P_FZ_STATIC:P_FZ_STATIC + 4] = static_loads_n if plant_static_loads_n is None else plant_static_loads_n
    return prm


def pack_indices(model: mujoco.MjModel) -> np.ndarray:
    """The kernel's index array ``idx``: per corner the address of its ``<corner>_velocity`` and
    ``<corner>_load`` sensors, its ``<corner>_wheel_site`` and the body of its ``<corner>_wheel`` geom."""
    idx = np.zeros(N_IDX, np.int64)
    idx[I_VEL:I_VEL + 4] = [model.sensor_adr[model.sensor(f"{k}_velocity").id] for k in CORNERS]
    idx[I_LOAD:I_LOAD + 4] = [model.sensor_adr[model.sensor(f"{k}_load").id] for k in CORNERS]
    idx[I_SITE:I_SITE + 4] = [model.site(f"{k}_wheel_site").id for k in CORNERS]
    idx[I_BODY:I_BODY + 4] = [int(model.geom_bodyid[model.geom(f"{k}_wheel").id]) for k in CORNERS]
    return idx


class TyreArrays:
    """The packed arrays of one car's four tyres with named views into them.

    ``prm``, ``idx`` and ``state`` go to the kernel as they are; the views are what the rest of the
    plant reads and writes: ``mu`` and ``fx_cmd`` (inputs, per tyre) and the state rows
    ``alpha_eff_rad`` (relaxed slip angle), ``fy_n``, ``fx_n``, ``fz_n`` (wheel-frame forces of the
    last physics step) and ``alpha_rad`` (kinematic slip angle), each FL, FR, RL, RR.
    """

    def __init__(self, model: mujoco.MjModel, tyre_cfg, wheel_radius_m: float, physics_timestep_s: float,
                 static_loads_n, driveline_cfg=None, caster_trail_m: float = 0.0, plant_static_loads_n=None):
        self._adopt(pack_parameters(tyre_cfg, wheel_radius_m, physics_timestep_s, static_loads_n, driveline_cfg,
                                    caster_trail_m, plant_static_loads_n),
                    pack_indices(model), np.zeros((N_STATE, 4)))

    def _adopt(self, prm: np.ndarray, idx: np.ndarray, state: np.ndarray) -> None:
        self.prm, self.idx, self.state = prm, idx, state
        self.mu = prm[P_MU:P_MU + 4]
        self.fx_cmd = prm[P_FX_CMD:P_FX_CMD + 4]
        self.drive_torque_nm = prm[P_T_DRIVE:P_T_DRIVE + 4]
        self.hold_torque_nm = prm[P_T_HOLD:P_T_HOLD + 4]   # brake (Coulomb) torque [N m]
        self.wheel_spin = bool(prm[P_SPIN])
        (self.alpha_eff_rad, self.fy_n, self.fx_n, self.fz_n, self.alpha_rad, self.omega_radps, self.kappa,
         self.mz_nm) = state

    def reset(self, speed_mps: float = 0.0) -> None:
        """All tyre state (slip, forces, loads) to zero, wheels rolling at ``speed_mps``: a reused plant
        starts as a new one."""
        self.state[:] = 0.0
        self.omega_radps[:] = speed_mps / self.prm[P_RADIUS]

    def copy(self) -> "TyreArrays":
        """Independent arrays with the same values (the views rebuilt into the copies)."""
        new = object.__new__(TyreArrays)
        new._adopt(self.prm.copy(), self.idx.copy(), self.state.copy())
        return new


@njit(cache=True, fastmath=False)
def tyre_force(prm, st, i, vx, vy, fz):
    """The force law of tyre ``i`` from its tyre-frame velocity ``vx``, ``vy`` [m/s] (at the slip
    point) and normal load ``fz`` [N]: slip with relaxation, wheel spin, Magic Formula, aligning moment.

    Returns ``(fx, fy, mz, omega_dot)`` [N, N, N m, rad/s^2] in the tyre frame and updates ``st``
    in place. The plane kernel (:func:`tyre_step`) and the road-surface kernel
    (:mod:`neurodob.vehicle.contact`) both call it; they differ only in the tyre frame."""
    model_kind = int(prm[P_MODEL])
    q_load = prm[P_Q_LOAD]
    shape_c = prm[P_SHAPE_C]
    curv_e = prm[P_CURV_E]
    sigma_m = prm[P_SIGMA]
    radius_m = prm[P_RADIUS]
    dt = prm[P_DT]
    if fz < 0.0:
        fz = 0.0
    avx = abs(vx)
    alpha = -math.atan2(vy, max(avx, V_MIN_MPS))
    if sigma_m > 0.0:
        k = 1.0 - math.exp(-max(avx, V_MIN_MPS) * dt / sigma_m)
        st[S_ALPHA_EFF, i] += k * (alpha - st[S_ALPHA_EFF, i])
    else:
        st[S_ALPHA_EFF, i] = alpha
    al = st[S_ALPHA_EFF, i]
    # friction falls with load: mu (1 - q_mu (F_z / F_z0 - 1)), at least a tenth of mu
    mu = prm[P_MU + i] * max(1.0 - prm[P_Q_MU] * (fz / prm[P_FZ0 + i] - 1.0), 0.1)
    p = mf.TyreParams(mu, prm[P_FZ0 + i], prm[P_C0 + i], q_load, shape_c, curv_e, prm[P_CK0 + i],
                      prm[P_SHAPE_CX], prm[P_CURV_EX], prm[P_TRAIL0], prm[P_TRAIL_C], prm[P_TRAIL_BREL])
    omega_dot = 0.0
    if prm[P_SPIN] != 0.0:
        avx_f = max(avx, V_MIN_MPS)
        om0 = st[S_OMEGA, i]
        hold = prm[P_T_HOLD + i] + prm[P_RR] * fz * radius_m
        om, fx, fy = spin_update(om0, vx, math.tan(al), avx_f, fz, p, radius_m, prm[P_INERTIA],
                                 prm[P_T_DRIVE + i], hold, dt)
        st[S_OMEGA, i] = om
        st[S_KAPPA, i] = (om * radius_m - vx) / avx_f
        omega_dot = (om - om0) / dt
    else:
        fmax = mu * fz
        fx = prm[P_FX_CMD + i]
        lim = 0.98 * fmax
        if fx > lim:
            fx = lim
        elif fx < -lim:
            fx = -lim
        if fz <= 0.0:
            fy = 0.0
            fx = 0.0
        elif model_kind == MODEL_LINEAR:
            fy = prm[P_C0 + i] * al
        else:
            r = fz / prm[P_FZ0 + i]
            c_alpha = prm[P_C0 + i] * r * (1.0 + q_load * (1.0 - r))
            if c_alpha < 0.0:
                c_alpha = 0.0
            d = math.sqrt(max(fmax * fmax - fx * fx, 1e-9))
            b = c_alpha / (shape_c * d)
            ba = b * al
            fy = d * math.sin(shape_c * math.atan(ba - curv_e * (ba - math.atan(ba))))
    mz = 0.0
    if prm[P_MZ] != 0.0:
        trail = prm[P_TRAIL0] if model_kind == MODEL_LINEAR else mf.pneumatic_trail(al, fz, p)
        mz = -(trail + prm[P_TRAIL_MECH + i]) * fy
    st[S_MZ, i] = mz
    st[S_FY, i] = fy
    st[S_FX, i] = fx
    st[S_FZ, i] = fz
    st[S_ALPHA, i] = alpha
    return fx, fy, mz, omega_dot


@njit(cache=True, fastmath=False)
def tyre_step(sensordata, site_xmat, xfrc, prm, idx, st):
    """Compute and apply the four tyre forces on the ground plane; updates ``st`` in place.

    Tyre frame: the wheel site's axes (velocity from its velocimeter); the forces act along the
    horizontal components of the site's x and y axes, the aligning moment about the vertical."""
    radius_m = prm[P_RADIUS]
    spin = prm[P_SPIN] != 0.0
    for i in range(4):
        a = idx[I_VEL + i]
        fx, fy, mz, omega_dot = tyre_force(prm, st, i, sensordata[a], sensordata[a + 1], sensordata[idx[I_LOAD + i]])
        # wheel axes in world coordinates (columns of the site frame)
        s = idx[I_SITE + i]
        ex0 = site_xmat[s, 0]
        ex1 = site_xmat[s, 3]
        ey0 = site_xmat[s, 1]
        ey1 = site_xmat[s, 4]
        fwx = ex0 * fx + ey0 * fy
        fwy = ex1 * fx + ey1 * fy
        bi = idx[I_BODY + i]
        xfrc[bi, 0] = fwx
        xfrc[bi, 1] = fwy
        xfrc[bi, 2] = 0.0
        # moment of moving the force from the wheel centre down to the contact patch: r x F, r=(0,0,-R)
        xfrc[bi, 3] = radius_m * fwy
        xfrc[bi, 4] = -radius_m * fwx
        xfrc[bi, 5] = mz  # aligning moment about the (vertical) steering axis
        if spin:  # the spin axis passes the drive/brake reaction, not the tyre's: the difference -I domega/dt
            m_spin = -prm[P_INERTIA] * omega_dot
            xfrc[bi, 3] += m_spin * site_xmat[s, 1]
            xfrc[bi, 4] += m_spin * site_xmat[s, 4]
            xfrc[bi, 5] += m_spin * site_xmat[s, 7]


STEP_PATHS = ("c", "python")
STEP_PATH_ENV = "NEURODOB_STEP_PATH"  # "c" or "python" forces a path; unset or "auto" chooses


def _libmujoco() -> ctypes.CDLL:
    """The libmujoco that the ``mujoco`` Python package itself loaded (its own shared library)."""
    folder = os.path.dirname(mujoco.__file__)
    for pattern in ("libmujoco.so*", "libmujoco*.dylib", "mujoco.dll"):
        hits = sorted(glob.glob(os.path.join(folder, pattern)))
        if hits:
            return ctypes.CDLL(hits[0])
    raise ImportError(f"no libmujoco shared library beside {mujoco.__file__}")


def _bind_c_steps():
    """``(mj_step1, mj_step2, None)`` as ctypes functions of libmujoco, or ``(None, None, reason)``."""
    try:
        lib = _libmujoco()
        step1, step2 = lib.mj_step1, lib.mj_step2
        for f in (step1, step2):
            f.argtypes = [ctypes.c_void_p, ctypes.c_void_p]  # (const mjModel*, mjData*)
            f.restype = None
        return step1, step2, None
    except (OSError, AttributeError, ImportError) as exc:
        return None, None, f"{type(exc).__name__}: {exc}"


_mj_step1, _mj_step2, C_PATH_UNAVAILABLE = _bind_c_steps()  # the reason when libmujoco could not be bound

# ------------------------------------------------------------------------------------------ MuJoCo by address
@intrinsic
def call_md(typingctx, fn_addr, m_addr, d_addr):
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


def step_addresses() -> tuple[int, int] | None:
    """Addresses of libmujoco's ``mj_step1`` and ``mj_step2`` (the library the ``mujoco`` package loaded)."""
    if C_PATH_UNAVAILABLE is not None:
        return None
    return (ctypes.cast(_mj_step1, ctypes.c_void_p).value, ctypes.cast(_mj_step2, ctypes.c_void_p).value)


if _mj_step1 is not None:
    @njit(cache=False)  # calls C functions by address: numba cannot cache it (compiles in ~0.2 s)
    def _c_substeps(n, model_ptr, data_ptr, sensordata, site_xmat, xfrc, prm, idx, st):
        for _ in range(n):
            _mj_step1(model_ptr, data_ptr)
            tyre_step(sensordata, site_xmat, xfrc, prm, idx, st)
            _mj_step2(model_ptr, data_ptr)
else:
    _c_substeps = None


def _python_substeps(n, model, data, sensordata, site_xmat, xfrc, prm, idx, st):
    step1, step2 = mujoco.mj_step1, mujoco.mj_step2
    for _ in range(n):
        step1(model, data)
        tyre_step(sensordata, site_xmat, xfrc, prm, idx, st)
        step2(model, data)


class SubstepLoop:
    """``n`` physics steps of one car: ``mj_step1``, the tyre forces, ``mj_step2``.

    Two paths with bit-identical results (the same MuJoCo functions, the same compiled tyre kernel):

    * ``c`` -- the whole loop in compiled code, calling libmujoco's ``mj_step1``/``mj_step2`` through
      ctypes by the address of the ``MjModel``/``MjData`` (one call per control period; the fast one);
    * ``python`` -- the Python bindings ``mujoco.mj_step1``/``mj_step2`` around the compiled kernel
      (three interpreter round trips per physics step).

    ``path=None`` takes ``$NEURODOB_STEP_PATH`` when set, else ``auto``: ``c`` when libmujoco can be
    found, bound and compiled against, else ``python``, with the reason in :attr:`fallback_reason`.
    Asking for ``c`` where it cannot work raises :class:`~neurodob.errors.InputError`.

    Parameters
    ----------
    model, data : the :class:`mujoco.MjModel` and :class:`mujoco.MjData` (kept alive by the caller).
    tyres : the car's :class:`TyreArrays`.
    """

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData, tyres: "TyreArrays", path: str | None = None):
        from neurodob.errors import InputError

        requested = path if path is not None else (os.environ.get(STEP_PATH_ENV) or "auto")
        if requested not in ("auto",) + STEP_PATHS:
            where = "step_path" if path is not None else f"${STEP_PATH_ENV}"
            raise InputError(f"{where} = {requested!r}; allowed: auto, c, python")
        arrays = self._arrays(model, data, tyres)
        c_loop, python_loop = self._loops()
        self.fallback_reason = None if requested != "python" else "python path requested"
        self.path = "python"
        self._fn, self._args = python_loop, (model, data) + arrays
        if requested in ("auto", "c"):
            reason = C_PATH_UNAVAILABLE
            if reason is None:
                try:
                    args = (model._address, data._address) + arrays
                    c_loop(0, *args)  # compiles the loop now (n = 0 steps nothing), not in a timed step
                    self.path, self._fn, self._args = "c", c_loop, args
                except Exception as exc:  # noqa: BLE001 - any failure to bind or compile means: use Python
                    reason = f"{type(exc).__name__}: {str(exc).splitlines()[0] if str(exc) else ''}"
            if reason is not None and requested == "c":
                raise InputError(f"step path 'c' is unavailable: {reason}")
            self.fallback_reason = reason

    def _loops(self):
        """``(compiled loop over C calls or None, Python-bindings loop)``: what one physics step does
        (a subclass adds its own per-step work, :class:`neurodob.vehicle.contact.SurfaceSubstepLoop`)."""
        return _c_substeps, _python_substeps

    def _arrays(self, model, data, tyres) -> tuple:
        """The arrays the loops take after ``n`` and the model/data."""
        return (data.sensordata, data.site_xmat, data.xfrc_applied, tyres.prm, tyres.idx, tyres.state)

    def run(self, n: int) -> None:
        """Advance ``n`` physics steps."""
        self._fn(n, *self._args)
