"""The MuJoCo plant: the car of ``assets/mjcf`` with the tyre model of :mod:`neurodob.vehicle.tyre`.

:func:`build_spec` loads ``scene.xml`` with :class:`mujoco.MjSpec`, rebuilds masses, geometry,
suspension and steering servo from a :class:`~neurodob.vehicle.plant_config.PlantConfig`, and adds the road
visuals; :class:`Plant` steps it at the control period with its parts: the steering actuator
(:class:`~neurodob.vehicle.actuator.SteeringChain`: delay, rate limit, first-order lag), the speed hold on
the driven front wheels (:class:`~neurodob.vehicle.speed_hold.SpeedHold`), the crosswind
(:class:`~neurodob.vehicle.wind.Crosswind`), the road's friction under the car, and the tyre forces
(:mod:`neurodob.vehicle.tyre`) applied between ``mj_step1`` and ``mj_step2`` at every physics step.

On a road with bank, grade, crown, roughness or split friction the wheels touch the road surface
instead of the ground plane and the tyre forces act in the contact plane
(:mod:`neurodob.vehicle.contact`); flat roads of uniform friction run exactly as before.
"""
from __future__ import annotations

import math
import os
from pathlib import Path

import mujoco
import numpy as np

from neurodob.config import PACKAGE_DIR
from neurodob import signals as S
from neurodob.vehicle.actuator import SteeringChain
from neurodob.vehicle.aero import Aero
from neurodob.vehicle.contact import (FlatGround, FlatRadialSubstepLoop, RoadContact, SurfaceSubstepLoop,
                                     add_contact_surface, needs_surface, observe_3d)
from neurodob.vehicle.driveline import Driveline
from neurodob.vehicle.steering import wheel_angles
from neurodob.errors import QUIET_MUJOCO_ENV, InputError, NeurodobError, require_type, show_value
from neurodob.road.geometry import FrenetTracker, Road
from neurodob.vehicle.plant_config import G, PlantConfig
from neurodob.vehicle.speed_hold import SpeedHold
from neurodob.vehicle.speed_profile import SpeedProfile
from neurodob.vehicle.tyre import CORNERS, SubstepLoop, TyreArrays
from neurodob.vehicle.wind import Crosswind

ASSET_DIR = PACKAGE_DIR.parent / "assets" / "mjcf"   # a source checkout
if not ASSET_DIR.is_dir():  # installed as a wheel: assets are packaged inside neurodob
    ASSET_DIR = PACKAGE_DIR / "assets" / "mjcf"
SCENE_XML = ASSET_DIR / "scene.xml"
SPRING_DESIGN_ROLL_INERTIA_RATIO = 0.30   # sprung roll inertia / yaw inertia (typical hatchback)
SPRING_DESIGN_PITCH_INERTIA_RATIO = 1.05  # sprung pitch inertia / yaw inertia
PREVIEW_TIME_S = 1.0                      # curvature_preview looks this far ahead at the commanded speed
FRONT_HUB_MASS_KG = 1.0                   # part of wheel_mass_kg carried by the suspension slider



MAX_START_OFFSET_M = 10.0                 # |e_y0_m| of a reset: beyond it the car starts off any lane
MAX_START_HEADING_RAD = math.pi / 2       # |e_psi0_rad| of a reset: beyond it the car starts facing backwards
MAX_START_S_M = 1.0e6                     # s0_m of a reset without a road


def real_arg(name: str, value, lo: float | None = None, hi: float | None = None, unit: str = "") -> float:
    """``value`` as a float if it is a real number (a Python or numpy int or float, or a 0-d array of one;
    not a bool or a string) within ``[lo, hi]`` when they are given; else one :class:`InputError` line."""
    if isinstance(value, np.ndarray) and value.ndim == 0:
        value = value[()]
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise InputError(f"{name} must be a real number, got {type(value).__name__} {show_value(value)}")
    v = float(value)
    if lo is not None and not (math.isfinite(v) and lo <= v <= hi):
        raise InputError(f"{name} = {show_value(value)} is out of range; allowed a finite number in "
                         f"[{lo:g}, {hi:g}]{' ' + unit if unit else ''}")
    return v


class PlantDivergence(NeurodobError):
    """The physics produced non-finite values or MuJoCo warnings; the episode must end."""

    subject = "plant"  # the CLI names the --plant file


def static_loads_n(cfg: PlantConfig) -> np.ndarray:
    """Static normal load per tyre (FL, FR, RL, RR) [N] of the *nominal* vehicle."""
    v = cfg.vehicle
    m = v.mass_kg
    front = m * G * v.lr_m / (2 * v.wheelbase_m)
    rear = m * G * v.lf_m / (2 * v.wheelbase_m)
    return np.array([front, front, rear, rear])


def chassis_com_offset_m(cfg: PlantConfig) -> tuple[float, float]:
    """(x, z) of the chassis (sprung) centre of mass from the whole car's CG [m]: placed so that the
    whole car's CG is at the chassis frame origin."""
    v = cfg.vehicle
    mw, m_c = v.wheel_mass_kg, v.mass_kg * v.mass_scale - 4 * v.wheel_mass_kg
    xs = np.array([v.lf_m, v.lf_m, -v.lr_m, -v.lr_m])
    return float(-mw * xs.sum() / m_c), float(-4 * mw * (v.wheel_radius_m - v.cg_height_m) / m_c)


_PLANT_HINT = "resolve a profile name or YAML path once with neurodob.vehicle.plant_config.load_plant"
_ROAD_HINT = "resolve a road name or YAML path once with neurodob.road.geometry.load_road"


def build_spec(cfg: PlantConfig, road: Road | None = None) -> mujoco.MjSpec:
    """``scene.xml`` with the car rebuilt from ``cfg`` (and the road's visuals if ``road`` is given)."""
    require_type(cfg, PlantConfig, "build_spec(cfg)", _PLANT_HINT)
    require_type(road, (Road, type(None)), "build_spec(road)", _ROAD_HINT)
    spec = mujoco.MjSpec.from_file(str(SCENE_XML))
    v = cfg.vehicle
    m_total = v.mass_kg * v.mass_scale
    iz_total = v.yaw_inertia_kgm2 * v.inertia_scale
    mw, r, h, half_t = v.wheel_mass_kg, v.wheel_radius_m, v.cg_height_m, 0.5 * v.track_width_m
    m_c = m_total - 4 * mw
    xs = np.array([v.lf_m, v.lf_m, -v.lr_m, -v.lr_m])
    ys = np.array([half_t, -half_t, half_t, -half_t])
    x_c, z_c = chassis_com_offset_m(cfg)
    wheel_izz = 0.4 * mw * r * r  # solid sphere (the front hub's share differs negligibly)
    izz_c = iz_total - m_c * x_c**2 - np.sum(wheel_izz + mw * (xs**2 + ys**2))
    if izz_c <= 0:
        raise InputError(f"vehicle.yaw_inertia_kgm2 = {iz_total:g} is too small for the wheel masses", subject="plant")
    if izz_c + SPRING_DESIGN_ROLL_INERTIA_RATIO * iz_total < SPRING_DESIGN_PITCH_INERTIA_RATIO * iz_total:
        raise InputError(f"vehicle.yaw_inertia_kgm2 = {iz_total:g} is too small for the wheelbase "
                         f"(lf_m + lr_m = {v.lf_m + v.lr_m:g} m): the chassis' own inertia would be unphysical",
                         subject="plant")
    chassis = spec.body("chassis")
    chassis.pos = [0.0, 0.0, h]
    chassis.ipos = [x_c, 0.0, z_c]
    chassis.mass = m_c
    chassis.inertia = [SPRING_DESIGN_ROLL_INERTIA_RATIO * iz_total,
                       SPRING_DESIGN_PITCH_INERTIA_RATIO * iz_total, izz_c]
    chassis.explicitinertial = True
    # suspension: ride frequency of the sprung mass per corner, preloaded to static ride height. A roll
    # centre h_rc above ground tilts each slider outward at the top by theta, tan(theta) = 2 h_rc / t (the
    # contact patch then moves sideways with wheel travel as a swing arm to the roll centre would move it);
    # the rate and damping along the tilted axis are scaled by cos^2(theta) so the vertical wheel rate stays
    su = cfg.suspension
    f_static = static_loads_n(cfg) * v.mass_scale
    omega = 2 * math.pi * su.ride_frequency_hz
    tilt = [math.atan2(2 * h_rc, v.track_width_m) for h_rc in (su.roll_centre_front_m, su.roll_centre_rear_m)]
    slip_z = -r if cfg.tyre.slip_point == "contact_patch" else 0.0  # where the velocimeter sits on the wheel
    for i, corner in enumerate(CORNERS):
        hub = spec.body(f"{corner}_hub")
        hub.pos = [xs[i], ys[i], r - h]
        sprung_n = f_static[i] - mw * G
        m_s = sprung_n / G
        k = m_s * omega**2
        th = tilt[i // 2]
        cos2 = math.cos(th) ** 2
        joint = spec.joint(f"{corner}_suspension")
        if th != 0.0:
            side = 1.0 if ys[i] > 0 else -1.0
            joint.axis = [0.0, side * math.sin(th), math.cos(th)]
        joint.stiffness = [k * cos2, 0.0, 0.0]
        joint.damping = [2 * su.damping_ratio * math.sqrt(k * m_s) * cos2, 0.0, 0.0]
        joint.springref = -sprung_n * math.cos(th) / (k * cos2)
        for gname in (f"{corner}_wheel",):
            geom = spec.geom(gname)
            geom.size = [r, 0, 0]
            geom.mass = mw - FRONT_HUB_MASS_KG if corner.startswith("front") else mw
        spec.geom(f"{corner}_tyre").size = [r, 0.1, 0]
        site = spec.site(f"{corner}_wheel_site")
        site.size = [r + 0.03, 0, 0]
        site.pos = [0.0, 0.0, slip_z]
    # anti-roll bars: a spring on the difference of the two sliders of an axle, k = K_phi cos^2 / t^2
    for axle, k_roll in (("front", su.anti_roll_front_nmprad), ("rear", su.anti_roll_rear_nmprad)):
        if k_roll > 0.0:
            th = tilt[0 if axle == "front" else 1]
            bar = spec.add_tendon(name=f"{axle}_anti_roll_bar")
            bar.wrap_joint(f"{axle}_left_suspension", 1.0)
            bar.wrap_joint(f"{axle}_right_suspension", -1.0)
            bar.stiffness = [k_roll * math.cos(th) ** 2 / v.track_width_m**2, 0.0, 0.0]
            bar.springlength = [0.0, 0.0]
    for corner in CORNERS[:2]:
        spec.body(f"{corner}_hub").mass = FRONT_HUB_MASS_KG
        joint = spec.joint(f"{corner}_steer")
        joint.range = [-cfg.steering.max_angle_rad - 0.05, cfg.steering.max_angle_rad + 0.05]
        act = spec.actuator(f"{corner}_steer")
        act.ctrlrange = [-cfg.steering.max_angle_rad, cfg.steering.max_angle_rad]
        kp = cfg.steering.wheel_stiffness_nmprad  # the steering compliance at each road wheel
        act.gainprm[0] = kp
        act.biasprm[1] = -kp
    spec.option.timestep = cfg.simulation.physics_timestep_s
    if road is not None:
        from neurodob.road.visual import add_road_to_spec
        add_road_to_spec(spec, road)
        if needs_surface(road):
            add_contact_surface(spec, road, mujoco_contact=cfg.tyre.vertical_model == "mujoco_contact")
    if flat_radial(cfg, road):   # the radial tyre carries the car: the wheels touch nothing
        for corner in CORNERS:
            wheel = spec.geom(f"{corner}_wheel")
            wheel.contype = wheel.conaffinity = 0
    return spec


def flat_radial(cfg: PlantConfig, road: Road | None) -> bool:
    """Whether the plant of ``cfg`` on ``road`` (None: open ground) stands on the flat ground on its radial tyres
    (``tyre.flat_road_vertical: radial_spring``) instead of MuJoCo's ground contact."""
    return cfg.tyre.flat_road_vertical == "radial_spring" and not needs_surface(road)


def quiet_mujoco_warnings() -> None:
    """Under the command line (``NEURODOB_QUIET_MUJOCO=1``, set by :func:`neurodob.cli.main`) MuJoCo's raw
    warnings go nowhere: the plant counts them (``data.warning``) and raises one
    :class:`PlantDivergence` line, so the C warning would be a second line. Library users keep MuJoCo's default."""
    if os.environ.get(QUIET_MUJOCO_ENV) == "1" and mujoco.get_mju_user_warning() is None:
        mujoco.set_mju_user_warning(lambda text: None)


def build_model(cfg: PlantConfig, road: Road | None = None) -> mujoco.MjModel:
    """Compiled :class:`mujoco.MjModel` of the car (and road visuals) for ``cfg``."""
    spec = build_spec(cfg, road)
    try:
        return spec.compile()
    except ValueError as exc:  # MuJoCo refuses the model: one line, not a traceback
        from neurodob.errors import one_line

        raise InputError(f"plant {cfg.name!r} does not compile in MuJoCo ({one_line(str(exc).splitlines()[0])})",
                         subject="plant") from None


def compiled_mass_properties(model: mujoco.MjModel) -> dict:
    """Total mass [kg], CG position [m] and yaw inertia about the CG [kg m^2] of the compiled car."""
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    root = model.body("chassis").id
    bodies = [b for b in range(model.nbody) if b == root or _is_descendant(model, b, root)]
    masses = model.body_mass[bodies]
    com = (masses[:, None] * data.xipos[bodies]).sum(0) / masses.sum()
    izz = 0.0
    for b, mb in zip(bodies, masses):
        rot = data.ximat[b].reshape(3, 3)
        inertia_world = rot @ np.diag(model.body_inertia[b]) @ rot.T
        d = data.xipos[b] - com
        izz += inertia_world[2, 2] + mb * (d[0] ** 2 + d[1] ** 2)
    return {"mass_kg": float(masses.sum()), "cg_m": com, "yaw_inertia_kgm2": float(izz)}


def _is_descendant(model, body, root) -> bool:
    while body > 0:
        body = model.body_parentid[body]
        if body == root:
            return True
    return False


class Plant:
    """The car on a road, stepped at the control period.

    Parameters
    ----------
    cfg : the :class:`PlantConfig` (``load_plant("default")`` for the shipped profile).
    road : the :class:`~neurodob.road.geometry.Road` (``load_road("map1")``), or None for open ground.
    seed : int or SeedSequence for the gusts (the only random part of the plant).
    step_path : ``c``, ``python`` or None (automatic): how the physics substeps call MuJoCo
        (:class:`~neurodob.vehicle.tyre.SubstepLoop`; both give bit-identical results). On the ``c`` path a plant
        on a flat road of one friction (or open ground) without wheel spin or a speed profile runs each
        :meth:`step` (with the speed hold) and :meth:`observation` as one compiled call
        (:mod:`neurodob.vehicle.step_kernel`, the same arithmetic to the last bit; ``kernel_fallback_reason``
        says why not otherwise, ``$NEURODOB_KERNEL=0`` turns it off); ``python`` always runs the Python code.

    Attributes
    ----------
    model, data : the MuJoCo model and data.
    road, tracker : the road and its Frenet tracker (None on open ground).
    steering : :class:`SteeringChain` (its ``output`` is the servo set point [rad]).
    speed_hold : :class:`SpeedHold`; wind : :class:`Crosswind` (``wind.force_n``: the last force [N]).
    tyres : :class:`~neurodob.vehicle.tyre.TyreArrays` (named views of the kernel's packed arrays).
    substeps : :class:`~neurodob.vehicle.tyre.SubstepLoop` (``substeps.path``: ``c`` or ``python``).
    time_s, control_timestep_s, physics_timestep_s, n_substeps, preview_m.
    """

    def __init__(self, cfg: PlantConfig, road: Road | None = None, seed=None, *, step_path: str | None = None):
        self.cfg = require_type(cfg, PlantConfig, "Plant(cfg)", _PLANT_HINT)
        require_type(road, (Road, type(None)), "Plant(road)", _ROAD_HINT)
        self.tracker = FrenetTracker(road) if road is not None else None
        self.road = road
        quiet_mujoco_warnings()
        self.model = build_model(cfg, road)
        self.data = mujoco.MjData(self.model)
        self._bind_views()
        # a 3-D or split-mu road: contact planes under the wheels, mu per wheel (the substep loop sets it)
        self.contact = RoadContact(self.model, road) if needs_surface(road) else None
        self.ground = FlatGround(self.model) if flat_radial(cfg, road) else None   # flat ground, radial tyre
        self._road_3d = road is not None and not road.is_flat
        self._varying_mu = (self.contact is None and road is not None
                            and len(set(road.friction_at(road.segment_start_m).tolist())) > 1)
        sim = cfg.simulation
        self.n_substeps = sim.n_substeps
        self.control_timestep_s = sim.control_timestep_s
        self.physics_timestep_s = sim.physics_timestep_s
        st = cfg.steering
        self.tyres = TyreArrays(self.model, cfg.tyre, cfg.vehicle.wheel_radius_m, self.physics_timestep_s,
                                static_loads_n(cfg), cfg.driveline, st.caster_trail_m,
                                static_loads_n(cfg) * cfg.vehicle.mass_scale)
        self._chassis_id = self.model.body("chassis").id
        self._steer_qadr = [int(self.model.jnt_qposadr[self.model.joint(f"{k}_steer").id]) for k in CORNERS[:2]]
        self.max_steer_rad = cfg.steering.max_angle_rad   # |command| limit of the actuator [rad]
        self.steering = SteeringChain(st.delay_s, st.lag_s, st.rate_limit_radps, self.control_timestep_s)
        self._ackermann = (st.ackermann, cfg.vehicle.track_width_m, cfg.vehicle.wheelbase_m)
        self.driveline = Driveline(cfg.driveline, cfg.vehicle.wheel_radius_m)
        self.speed_hold = SpeedHold(cfg, self.control_timestep_s, self.driveline.force_shares())
        self._mass_kg = cfg.vehicle.mass_kg * cfg.vehicle.mass_scale
        self.speed_profile = SpeedProfile(cfg.speed, road) if cfg.speed.profile == "curves" and road is not None else None
        self.wind = Crosswind(cfg.wind)
        x_c, z_c = chassis_com_offset_m(cfg)
        self.aero = Aero(cfg.aero, (x_c, z_c), cfg.vehicle.cg_height_m)
        self._crosswind_moment = cfg.aero.centre_of_pressure_m != 0.0 or cfg.aero.centre_of_pressure_height_m > 0.0
        self.preview_m = PREVIEW_TIME_S * cfg.speed.speed_mps  # default distance of curvature_preview [m]
        self.substeps = self._substep_loop(step_path)  # compiles it now
        self.reset(seed)
        self._fast = self._compiled_step()

    def _compiled_step(self):
        """The compiled control period (:class:`~neurodob.vehicle.step_kernel.CompiledPlantStep`) when this plant
        qualifies, else None, with the reason in :attr:`kernel_fallback_reason`."""
        from neurodob.vehicle.step_kernel import CompiledPlantStep, plant_reason

        self.kernel_fallback_reason = plant_reason(self)
        return CompiledPlantStep(self) if self.kernel_fallback_reason is None else None

    def _substep_loop(self, path):
        if self.ground is not None:
            return FlatRadialSubstepLoop(self.model, self.data, self.tyres, self.ground, path)
        if self.contact is None:
            return SubstepLoop(self.model, self.data, self.tyres, path)
        return SurfaceSubstepLoop(self.model, self.data, self.tyres, self.contact, path)

    def _bind_views(self) -> None:
        """Cache numpy views into ``self.data`` (each ``data.<array>`` access builds a new view, ~0.1-0.5 us;
        the hot loop makes a dozen per control step). MjData never reallocates, so the views stay valid."""
        d = self.data
        self._qpos, self._qvel, self._ctrl = d.qpos, d.qvel, d.ctrl
        self._xfrc = d.xfrc_applied
        self._chassis_xmat = d.xmat[self.model.body("chassis").id]
        self._badqacc = d.warning[mujoco.mjtWarning.mjWARN_BADQACC]  # live view of the warning counter

    def copy(self, share_model: bool = False) -> "Plant":
        """An independent plant in exactly this state: stepping either leaves the other alone, and the
        same commands give both the same trajectory (to the last bit).

        Copied: ``MjData`` (``mj_copyData``), the tyre arrays (slip state, friction, drive commands), the
        steering chain (delay line and lag), the speed hold's integrator, the crosswind (its random
        generator and gust schedule), the Frenet tracker's position along the road and the time.
        Shared (immutable): the configuration and the road. ``share_model``: share the ``MjModel`` too
        (as :meth:`dm_control.mujoco.Physics.copy` does) instead of copying it.
        """
        import copy as _copy

        new = object.__new__(Plant)
        new.__dict__.update(self.__dict__)  # scalars, cfg and road (immutable), then the state below
        new.model = self.model if share_model else _copy.copy(self.model)
        new.data = mujoco.MjData(new.model)
        mujoco.mj_copyData(new.data, new.model, self.data)
        new._bind_views()
        new.tyres = self.tyres.copy()
        new.contact = self.contact.copy() if self.contact is not None else None
        new.ground = self.ground.copy() if self.ground is not None else None
        new.substeps = new._substep_loop(self.substeps.path)
        new.steering = _copy.deepcopy(self.steering)
        new.speed_hold = _copy.deepcopy(self.speed_hold)
        new.wind = _copy.deepcopy(self.wind)
        # the tracker's grids are never written after construction: share them, copy its position
        new.tracker = _copy.copy(self.tracker) if self.tracker is not None else None
        new._fast = new._compiled_step() if self._fast is not None else None
        return new

    # ------------------------------------------------------------------ episode
    def reset(self, seed=None, s0_m: float = 0.0, e_y0_m: float = 0.0, e_psi0_rad: float = 0.0) -> None:
        """Put the car on the road at arc length ``s0_m`` (offset ``e_y0_m``, heading error ``e_psi0_rad``)
        at the commanded speed, wheels straight, suspension at static ride height; gusts drawn from ``seed``."""
        s_max = self.road.length_m if self.road is not None else MAX_START_S_M
        s0_m = real_arg("s0_m", s0_m, 0.0, s_max, "m")
        e_y0_m = real_arg("e_y0_m", e_y0_m, -MAX_START_OFFSET_M, MAX_START_OFFSET_M, "m")
        e_psi0_rad = real_arg("e_psi0_rad", e_psi0_rad, -MAX_START_HEADING_RAD, MAX_START_HEADING_RAD, "rad")
        m, d = self.model, self.data
        mujoco.mj_resetData(m, d)
        self.speed_hold.speed_mps = self.cfg.speed.speed_mps  # an acceleration command may have moved it
        if self.speed_profile is not None:
            self.speed_hold.speed_mps = self.speed_profile.at(s0_m)[0]
        v = self.speed_hold.speed_mps
        if self._road_3d:     # standing on the lane surface, heading along it
            p, quat, fwd = self.contact.start_pose(s0_m, e_y0_m, e_psi0_rad, self.cfg.vehicle.cg_height_m)
            d.qpos[0:3] = p
            d.qpos[3:7] = quat
            d.qvel[0:3] = v * fwd
            self.tracker.reset(s0_m)
        elif self.road is not None:
            x0, y0, _ = self.road.position(s0_m)
            psi_r = float(self.road.heading_at(s0_m))
            x0 = float(x0) - math.sin(psi_r) * e_y0_m
            y0 = float(y0) + math.cos(psi_r) * e_y0_m
            psi0 = psi_r + e_psi0_rad
            self.tracker.reset(s0_m)
        else:
            x0 = y0 = 0.0
            psi0 = e_psi0_rad
        if not self._road_3d:
            d.qpos[0:3] = (x0, y0, self.cfg.vehicle.cg_height_m)
            d.qpos[3:7] = (math.cos(psi0 / 2), 0.0, 0.0, math.sin(psi0 / 2))
            d.qvel[0:3] = (v * math.cos(psi0), v * math.sin(psi0), 0.0)
        if self.contact is not None:
            self.contact.reset(d, self.tyres.prm)
        mujoco.mj_forward(m, d)
        self.tyres.reset(v)
        self.speed_hold.reset()
        self._accel_mode = False
        self.steering.reset()
        self.time_s = 0.0
        self.wind.reset(seed)
        self._has_wind = self.wind.active
        self._update_friction()

    def _update_friction(self) -> None:
        """Surface friction under the car: the road's mu at the car's arc length (its segment's value),
        or the plant's ``tyre.friction`` on open ground. The arc length is the one of the last
        :meth:`observation` (the projection runs there), i.e. one control period (~0.14 m) late."""
        if self.contact is not None:
            return                 # set per wheel, every physics step, by the surface loop
        if self.road is None:
            self.tyres.mu[:] = self.cfg.tyre.friction
        else:
            self.tyres.mu[:] = float(self.road.friction_at(self.tracker.s_m))

    # ------------------------------------------------------------------ stepping
    def step(self, steer_cmd_rad: float, accel_cmd_mps2: float | None = None) -> None:
        """Advance one control period with the commanded road-wheel angle [rad].

        The command is clipped to the actuator range, delayed, rate limited and lagged; a non-finite
        command raises :class:`~neurodob.errors.InputError` before anything reaches MuJoCo.
        ``accel_cmd_mps2`` (optional) commands the longitudinal acceleration [m/s^2] instead of the
        speed hold: the force demand is ``m a`` plus the rolling resistance and drag the car meets; once
        commands stop (None), the speed hold keeps the speed the car then has. Without wheel spin (no
        brakes modelled) a braking demand is limited to what stops the car within the control period:
        braking never drives it backwards, and a stopped car stays stopped.
        """
        # a float (numpy's float64 is one) costs one isinstance; anything else is checked: "0.1" is no command
        u = float(steer_cmd_rad) if isinstance(steer_cmd_rad, float) else real_arg("steering command", steer_cmd_rad)
        if not math.isfinite(u):
            raise InputError(f"steering command must be finite, got {steer_cmd_rad!r}")
        if accel_cmd_mps2 is None and self._fast is not None and not self._accel_mode:
            # the same arithmetic below, compiled: clip, steering chain, speed hold, wind, substeps
            if not self._fast.step(u):
                raise PlantDivergence(f"physics diverged at t = {self.time_s:.2f} s (non-finite state or bad acceleration)")
            return
        lim = self.max_steer_rad
        u = lim if u > lim else (-lim if u < -lim else u)
        ctrl = self._ctrl
        servo = self.steering.step(u)  # delay, lag, rate limit: the servo's set point
        if self._ackermann[0] == 0.0:
            ctrl[0] = ctrl[1] = servo
        else:
            ctrl[0], ctrl[1] = wheel_angles(servo, *self._ackermann)
        qv = self._qvel
        qp = self._qpos
        cpsi, spsi = self._cos_sin_yaw(qp)
        if self._road_3d:   # speed along the car's own (tilted) forward axis: what the wheels roll at
            v0, v1, v2 = qv[0:3].tolist()
            m = self._chassis_xmat.tolist()
            vx = v0 * m[0] + v1 * m[3] + v2 * m[6]
        else:
            v0, v1 = qv[0:2].tolist()
            vx = v0 * cpsi + v1 * spsi
        t = self.tyres
        sh = self.speed_hold
        if accel_cmd_mps2 is None:
            if self._accel_mode:          # commands stopped: hold the speed reached
                sh.hold_current_speed(vx)
                self._accel_mode = False
            if self.speed_profile is not None:  # the set speed at the car's arc length, and its acceleration
                sh.speed_mps, a_ff = self.speed_profile.at(self.tracker.s_m)
                demand = sh.force_demand_n(vx) + self._mass_kg * a_ff
            else:
                demand = sh.force_demand_n(vx)
        else:
            a = (float(accel_cmd_mps2) if isinstance(accel_cmd_mps2, float)
                 else real_arg("acceleration command", accel_cmd_mps2))
            if not math.isfinite(a):
                raise InputError(f"acceleration command must be finite, got {accel_cmd_mps2!r}")
            self._accel_mode = True
            demand = self._mass_kg * a + sh.resistance_n(vx) + self.aero.drag_factor * vx * abs(vx)
            if not t.wheel_spin:   # no brakes to model: braking stops the car within a period, never reverses it
                rr_n = self.cfg.tyre.rolling_resistance * sum(t.fz_n.tolist())
                stop = rr_n - self._mass_kg * max(vx, 0.0) / self.control_timestep_s
                if demand < stop:
                    demand = stop
        if t.wheel_spin:
            self.driveline.torques(demand, t.drive_torque_nm, t.hold_torque_nm, t.omega_radps.tolist())
        else:
            t.fx_cmd[:] = sh.split_n(demand, t.fz_n.tolist())
        xf = self._xfrc
        if self.aero.active or self._crosswind_moment:
            fw = self.wind.force_at(self.time_s) if self._has_wind else 0.0
            xf[self._chassis_id] = self.aero.wrench(vx, fw, cpsi, spsi)
        elif self._has_wind:  # crosswind on the chassis, lateral in the body frame
            fw = self.wind.force_at(self.time_s)
            xf[self._chassis_id, 0] = -spsi * fw
            xf[self._chassis_id, 1] = cpsi * fw
        # n x (mj_step1, tyre forces, mj_step2): one compiled call per control period on the C path
        self.substeps.run(self.n_substeps)
        self.time_s += self.control_timestep_s
        q0, q1 = qp[0:2].tolist()
        w0, w5 = qv[0], qv[5]
        if not math.isfinite(q0 + q1 + w0 + w5) or self._badqacc.number:
            raise PlantDivergence(f"physics diverged at t = {self.time_s:.2f} s (non-finite state or bad acceleration)")
        if self._varying_mu:
            self._update_friction()

    @staticmethod
    def _cos_sin_yaw(qp) -> tuple[float, float]:
        w, x, y, z = qp[3:7].tolist()  # python floats: same IEEE arithmetic, faster than numpy scalars
        c = 1.0 - 2.0 * (y * y + z * z)
        s = 2.0 * (w * z + x * y)
        n = math.hypot(c, s)
        return c / n, s / n

    # ------------------------------------------------------------------ accessors
    def pose(self) -> tuple[float, float, float]:
        """World (x [m], y [m], yaw [rad]) of the chassis frame (the CG)."""
        qp = self._qpos
        c, s = self._cos_sin_yaw(qp)
        return float(qp[0]), float(qp[1]), math.atan2(s, c)

    def body_velocity(self) -> tuple[float, float, float]:
        """(v_x [m/s], v_y [m/s], r [rad/s]) in the horizontal body frame."""
        v0, v1 = self._qvel[0:2].tolist()
        c, s = self._cos_sin_yaw(self._qpos)
        # free-joint angular velocity is in the body frame; project it on world z
        x6, x7, x8 = self._chassis_xmat[6:9].tolist()
        w0, w1, w2 = self._qvel[3:6].tolist()
        return (v0 * c + v1 * s, -v0 * s + v1 * c, x6 * w0 + x7 * w1 + x8 * w2)

    def steer_applied_rad(self) -> float:
        """Mean road-wheel angle of the two front wheels [rad]."""
        q = self._qpos
        return 0.5 * (q[self._steer_qadr[0]] + q[self._steer_qadr[1]])

    def tyre_forces_n(self) -> np.ndarray:
        """(4, 3) wheel-frame forces [Fx, Fy, Fz] for FL, FR, RL, RR [N] from the last physics step."""
        t = self.tyres
        return np.stack([t.fx_n, t.fy_n, t.fz_n], axis=1)

    def slip_angles_rad(self) -> np.ndarray:
        """Effective (relaxed) slip angles of FL, FR, RL, RR [rad] (a copy)."""
        return self.tyres.alpha_eff_rad.copy()

    def normal_loads_n(self) -> np.ndarray:
        """Normal loads of FL, FR, RL, RR [N] from the last physics step (a copy)."""
        return self.tyres.fz_n.copy()

    @property
    def tyre_state(self) -> np.ndarray:
        """The live (8, 4) tyre state, rows :data:`neurodob.vehicle.tyre.STATE_ROWS` (alpha_eff, Fy, Fx,
        Fz, alpha, wheel spin omega, longitudinal slip kappa, aligning moment M_z), columns FL, FR, RL, RR: read it, copy it to keep it; the plant overwrites it each step."""
        return self.tyres.state

    def observation(self, out: np.ndarray | None = None, preview_m: float | None = None) -> np.ndarray:
        """The signals vector (:mod:`neurodob.signals`); road terms are 0 without a road.

        ``curvature_preview`` is the curvature ``preview_m`` [m] ahead; default :attr:`preview_m`
        (1 s of travel at the commanded speed)."""
        if preview_m is None:
            preview_m = self.preview_m
        if out is None:
            out = np.zeros(S.N_OBS)
        if self._fast is not None and type(out) is np.ndarray and out.dtype == np.float64 and out.shape == (S.N_OBS,):
            self._fast.observe(out, float(preview_m))   # the same arithmetic below, compiled
            return out
        # pose and body velocity from one quaternion evaluation (same arithmetic as pose()/body_velocity()),
        # python floats throughout (numpy scalar access costs ~0.1 us each)
        q = self._qpos.tolist()
        v = self._qvel.tolist()
        w, qx, qy, qz = q[3], q[4], q[5], q[6]
        c = 1.0 - 2.0 * (qy * qy + qz * qz)
        s_ = 2.0 * (w * qz + qx * qy)
        nrm = math.hypot(c, s_)
        c, s_ = c / nrm, s_ / nrm
        x, y = q[0], q[1]
        psi = math.atan2(s_, c)
        vx = v[0] * c + v[1] * s_
        vy = -v[0] * s_ + v[1] * c
        x6, x7, x8 = self._chassis_xmat[6:9].tolist()
        r = x6 * v[3] + x7 * v[4] + x8 * v[5]
        a0, a1 = self._steer_qadr
        tracker = self.tracker
        if self._road_3d:   # lane-relative in the road plane; speed, v_y and r in that plane too
            s, e_y, e_y_dot, e_psi, e_psi_dot, curvature, vx, vy, r = observe_3d(tracker, q, v,
                                                                                 self._chassis_xmat.tolist())
            curvature_preview = tracker.curvature_ahead(preview_m)
        elif tracker is not None:
            s, e_y, e_y_dot, e_psi, e_psi_dot, curvature = tracker.update(x, y, psi, vx, vy, r)
            curvature_preview = tracker.curvature_ahead(preview_m)
        else:
            s = e_y = e_y_dot = e_psi = e_psi_dot = curvature = curvature_preview = 0.0
        # written by name into a python list (~20 ns per item), then one vector write
        o = [0.0] * S.N_OBS
        o[S.E_Y] = e_y
        o[S.E_Y_DOT] = e_y_dot
        o[S.E_PSI] = e_psi
        o[S.E_PSI_DOT] = e_psi_dot
        o[S.SPEED] = vx
        o[S.YAW_RATE] = r
        o[S.CURVATURE] = curvature
        o[S.CURVATURE_PREVIEW] = curvature_preview
        o[S.STEER_APPLIED] = 0.5 * (q[a0] + q[a1])
        o[S.S] = s
        o[S.X] = x
        o[S.Y] = y
        o[S.PSI] = psi
        o[S.V_Y] = vy
        o[S.TIME] = self.time_s
        out[:] = o
        return out

    def road_time_s(self) -> float:
        """The time [s] the set speed takes to drive the whole road: its length over ``speed.speed_mps``, or,
        with a speed profile, the integral of 1/V(s) along it (the default length of a run and of a task)."""
        if self.road is None:
            raise ValueError("road_time_s: the plant has no road")
        prof = self.speed_profile
        if prof is None:
            return self.road.length_m / self.cfg.speed.speed_mps
        return float(np.trapezoid(1.0 / prof.speed_mps, prof.s_m))

    def speed_set_mps(self) -> float:
        """The set speed [m/s] at the car's arc length (of the last :meth:`observation`): the profile's, or
        ``speed.speed_mps``. What the speed hold follows, and what a longitudinal controller should."""
        if self.speed_profile is None:
            return self.cfg.speed.speed_mps
        return self.speed_profile.at(self.tracker.s_m)[0]

    @property
    def road_done(self) -> bool:
        """Whether the car has passed the end of the road (always False on open ground)."""
        return self.tracker is not None and self.tracker.done
