"""Plant configuration: a tree of frozen dataclasses loaded from YAML by a strict loader.

Shipped profiles live in ``neurodob/data/plants``:

* ``nominal`` -- what the linear bicycle model assumes: linear tyres with constant cornering
  stiffness, ideal steering, no relaxation length, a stiff suspension (little body roll).
* ``default`` -- what a real car adds: Magic Formula saturation, load sensitivity, a relaxation
  length of 0.5 m, a steering actuator with delay, lag and rate limit, roll on the suspension.

Per-tyre cornering stiffness: the paper's table lists C_af = 118,800 and C_ar = 165,300 N/rad and its
A matrix uses 2*C per axle, so these are *per tyre* values; at static load each modelled tyre has
exactly that slope.
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Literal

from neurodob.config import DATA_DIR, Checked, bounded, check_range, load_config_file, resolve_named_file, to_dict
from neurodob.errors import ConfigError

PLANT_DIR = DATA_DIR / "plants"
KMH = 1.0 / 3.6  # [m/s per km/h]
G = 9.81         # gravitational acceleration [m/s^2]


@dataclass(frozen=True)
class VehicleConfig(Checked):
    """Rigid-body parameters (the paper's Table II plus the geometry it does not give)."""

    mass_kg: float = bounded(1274.0, 100.0, 20000.0)  # total mass including wheels
    yaw_inertia_kgm2: float = bounded(1523.0, 50.0, 1e5)  # about the vertical axis through the CG
    lf_m: float = bounded(1.016, 0.2, 5.0)  # CG to front axle
    lr_m: float = bounded(1.562, 0.2, 5.0)  # CG to rear axle
    cg_height_m: float = bounded(0.52, 0.1, 2.0)  # above ground at static ride height
    track_width_m: float = bounded(1.50, 0.5, 3.0)
    wheel_radius_m: float = bounded(0.31, 0.1, 1.0)
    wheel_mass_kg: float = bounded(20.0, 5.0, 200.0)  # unsprung mass per corner (wheel, hub, brake)
    mass_scale: float = bounded(1.0, 0.5, 2.0)  # plant mass / nominal mass (model mismatch knob)
    inertia_scale: float = bounded(1.0, 0.5, 2.0)  # plant yaw inertia / nominal

    def _check(self):
        if 4 * self.wheel_mass_kg >= 0.5 * self.mass_kg:
            check_range("wheel_mass_kg", self.wheel_mass_kg, 5.0, self.mass_kg / 8)

    @property
    def wheelbase_m(self) -> float:
        return self.lf_m + self.lr_m


@dataclass(frozen=True)
class TyreConfig(Checked):
    """Tyre force model (per tyre). Lateral force from slip angle and normal load."""

    model: Literal["linear", "magic_formula"] = "magic_formula"
    cornering_stiffness_front_npr: float = bounded(118800.0, 1e3, 1e6)  # per tyre at static load [N/rad]
    cornering_stiffness_rear_npr: float = bounded(165300.0, 1e3, 1e6)  # per tyre at static load [N/rad]
    stiffness_scale: float = bounded(1.0, 0.3, 3.0)  # plant stiffness / nominal (model mismatch knob)
    friction: float = bounded(0.9, 0.05, 1.5)  # surface mu on open ground; on a road the road's friction applies
    shape_c: float = bounded(1.3, 1.0, 1.9)  # Magic Formula C (lateral)
    curvature_e: float = bounded(-0.5, -5.0, 0.9)  # Magic Formula E
    load_sensitivity: float = bounded(0.3, 0.0, 0.9)  # q in C_alpha(Fz) = C0*(Fz/Fz0)*(1 + q*(1 - Fz/Fz0))
    friction_load_sensitivity: float = bounded(0.0, 0.0, 0.5)  # q_mu in mu(Fz) = mu*(1 - q_mu*(Fz/Fz0 - 1))
    relaxation_length_m: float = bounded(0.5, 0.0, 3.0)  # first-order slip lag; 0 = none
    rolling_resistance: float = bounded(0.012, 0.0, 0.05)  # rolling resistance coefficient [-]
    # longitudinal Magic Formula (used with driveline.wheel_spin; neurodob.vehicle.magic_formula)
    longitudinal_stiffness_per_load: float = bounded(20.0, 2.0, 100.0)  # C_kappa / F_z [1 per unit slip]
    shape_cx: float = bounded(1.3, 1.0, 1.9)  # Magic Formula C (longitudinal); = shape_c: isotropic sliding
    curvature_ex: float = bounded(0.0, -5.0, 0.9)  # Magic Formula E (longitudinal)
    # self-aligning moment M_z = -t F_y with pneumatic trail t (off: no M_z)
    aligning_moment: bool = False
    pneumatic_trail_m: float = bounded(0.03, 0.0, 0.2)  # t_0 at zero slip
    trail_shape_c: float = bounded(1.2, 1.01, 1.9)  # C_t
    trail_zero_ratio: float = bounded(1.2, 0.5, 3.0)  # the trail crosses zero at this x the slip of peak F_y
    # where the slip velocity is taken: the contact patch (the bottom of the wheel, which rolls with the
    # body about the ground-level roll axis) or the wheel centre (the original plant: the body's roll rate
    # times the wheel radius enters the slip; the bicycle profile `nominal` keeps it)
    slip_point: Literal["wheel_centre", "contact_patch"] = "contact_patch"
    # the tyre's vertical force on a 3-D road (neurodob.vehicle.contact): a radial spring-damper in the
    # road-surface kernel (wheel_radius_m is the loaded radius at the static load), or MuJoCo's soft
    # contact with the laid plane. Flat roads of uniform friction use MuJoCo's ground contact unless
    # flat_road_vertical is radial_spring.
    vertical_model: Literal["radial_spring", "mujoco_contact"] = "radial_spring"
    radial_stiffness_npm: float = bounded(2.0e5, 2.0e4, 2.0e6)  # tyre vertical stiffness [N/m]
    radial_damping_nspm: float = bounded(150.0, 0.0, 1.0e4)     # tyre vertical damping [N s/m]
    # flat roads of uniform friction and open ground: MuJoCo's contact with the ground plane (the default), or
    # the radial spring on the flat ground too (neurodob.vehicle.contact.flat_ground_tyre_step; the wheels then
    # collide with nothing, so the physics step has no contact to solve; needs vertical_model: radial_spring)
    flat_road_vertical: Literal["mujoco_contact", "radial_spring"] = "mujoco_contact"


@dataclass(frozen=True)
class SteeringConfig(Checked):
    """Steering actuator from the commanded to the applied road-wheel angle."""

    max_angle_rad: float = bounded(0.6, 0.05, 1.0)  # road-wheel angle limit
    delay_s: float = bounded(0.02, 0.0, 0.5)  # pure transport delay (multiple of the control period)
    lag_s: float = bounded(0.04, 0.0, 0.5)  # first-order lag time constant; 0 = ideal
    rate_limit_radps: float = bounded(1.0, 0.0, 10.0)  # road-wheel rate limit; 0 = unlimited
    servo_kp_nmprad: float = bounded(5.0e4, 1e2, 1e7)  # position servo stiffness on each steering hinge
    # the steering system (neurodob.vehicle.steering): commands stay road-wheel angles
    ratio: float = bounded(16.0, 5.0, 30.0)  # steering-wheel angle / road-wheel angle [-]
    column_stiffness_nmprad: float = bounded(0.0, 0.0, 1e4)  # torsion bar + column at the steering wheel; 0 = servo_kp
    caster_trail_m: float = bounded(0.0, 0.0, 0.1)  # mechanical trail of the front wheels (used with tyre.aligning_moment)
    ackermann: float = bounded(0.0, 0.0, 1.0)  # 0 = parallel steer, 1 = full Ackermann

    @property
    def wheel_stiffness_nmprad(self) -> float:
        """Torsional stiffness between the commanded and the actual angle of each road wheel [N m/rad]:
        half the column's referred to the road wheels (``k_col ratio^2 / 2``), or the servo's."""
        if self.column_stiffness_nmprad > 0.0:
            return 0.5 * self.column_stiffness_nmprad * self.ratio**2
        return self.servo_kp_nmprad


@dataclass(frozen=True)
class SuspensionConfig(Checked):
    """A spring-damper per corner, tuned by ride frequency of the sprung mass."""

    ride_frequency_hz: float = bounded(1.5, 0.5, 5.0)
    damping_ratio: float = bounded(0.4, 0.05, 2.0)
    anti_roll_front_nmprad: float = bounded(0.0, 0.0, 2e5)  # anti-roll bar roll stiffness, front axle
    anti_roll_rear_nmprad: float = bounded(0.0, 0.0, 2e5)   # anti-roll bar roll stiffness, rear axle
    roll_centre_front_m: float = bounded(0.0, 0.0, 0.4)     # kinematic roll-centre height above ground
    roll_centre_rear_m: float = bounded(0.0, 0.0, 0.4)


@dataclass(frozen=True)
class DrivelineConfig(Checked):
    """Drive layout, wheel spin and brakes (neurodob.vehicle.driveline).

    ``wheel_spin`` off: the speed hold prescribes each driven tyre's F_x (the original plant). On: the
    wheels spin with inertia, drive and brake torques; F_x comes from longitudinal slip with combined
    slip (needs ``tyre.model: magic_formula``)."""

    layout: Literal["FWD", "RWD", "AWD"] = "FWD"
    front_torque_share: float = bounded(0.5, 0.0, 1.0)  # AWD: share of the drive torque on the front axle
    wheel_spin: bool = False
    wheel_spin_inertia_kgm2: float = bounded(0.8, 0.05, 20.0)  # each wheel about its axle
    brake_front_share: float = bounded(0.66, 0.0, 1.0)
    max_drive_force_n: float = bounded(8000.0, 0.0, 1e5)  # engine torque limit as a force at the road [N]
    max_drive_power_w: float = bounded(80000.0, 1000.0, 1e6)  # engine power limit (wheel spin only)


@dataclass(frozen=True)
class AeroConfig(Checked):
    """Aerodynamic drag, and the point where drag and crosswind act (neurodob.vehicle.aero)."""

    drag_coefficient: float = bounded(0.0, 0.0, 2.0)  # c_d; 0 = no drag
    frontal_area_m2: float = bounded(2.1, 0.5, 15.0)
    air_density_kgpm3: float = bounded(1.2, 0.5, 1.5)
    centre_of_pressure_m: float = bounded(0.0, -3.0, 3.0)  # ahead of the CG: crosswind yaw moment F_w x_cp
    centre_of_pressure_height_m: float = bounded(0.0, 0.0, 3.0)  # above ground; 0 = at the CG height


@dataclass(frozen=True)
class SpeedConfig(Checked):
    """Longitudinal speed hold (PI on speed) and the speed profile along a road.

    ``profile: constant`` holds ``speed_mps``; ``curves`` (on a road) brakes into curves so that
    ``|kappa| V^2 <= lat_accel_limit_mps2``, within the deceleration and acceleration limits
    (:mod:`neurodob.vehicle.speed_profile`); ``speed_mps`` is then the top speed."""

    speed_mps: float = bounded(13.888889, 1.0, 60.0)  # 50 km/h, to the 6 decimals the default profile has always used
    kp_n_per_mps: float = bounded(4000.0, 0.0, 1e5)
    ki_n_per_m: float = bounded(800.0, 0.0, 1e5)
    profile: Literal["constant", "curves"] = "constant"
    lat_accel_limit_mps2: float = bounded(3.0, 0.2, 12.0)
    decel_limit_mps2: float = bounded(2.0, 0.1, 10.0)
    accel_limit_mps2: float = bounded(1.0, 0.1, 10.0)


@dataclass(frozen=True)
class WindConfig(Checked):
    """Lateral crosswind force on the body: steady part plus gusts (1-cos pulses)."""

    steady_force_n: float = bounded(0.0, -5000.0, 5000.0)
    gust_force_n: float = bounded(0.0, -5000.0, 5000.0)  # peak of each gust
    gust_duration_s: float = bounded(2.0, 0.1, 30.0)
    gust_interval_s: float = bounded(10.0, 0.5, 300.0)  # mean time between gust starts (seeded)


@dataclass(frozen=True)
class SimulationConfig(Checked):
    physics_timestep_s: float = bounded(0.002, 1e-4, 0.005)
    control_timestep_s: float = bounded(0.01, 1e-3, 0.1)

    def _check(self):
        n = self.control_timestep_s / self.physics_timestep_s
        if abs(n - round(n)) > 1e-6:
            raise ConfigError(f"must be a whole multiple of physics_timestep_s = {self.physics_timestep_s!r}",
                              field="control_timestep_s", value=self.control_timestep_s)

    @property
    def n_substeps(self) -> int:
        return int(round(self.control_timestep_s / self.physics_timestep_s))


@dataclass(frozen=True)
class PlantConfig(Checked):
    name: str = "default"
    vehicle: VehicleConfig = field(default_factory=VehicleConfig)
    tyre: TyreConfig = field(default_factory=TyreConfig)
    steering: SteeringConfig = field(default_factory=SteeringConfig)
    suspension: SuspensionConfig = field(default_factory=SuspensionConfig)
    speed: SpeedConfig = field(default_factory=SpeedConfig)
    wind: WindConfig = field(default_factory=WindConfig)
    simulation: SimulationConfig = field(default_factory=SimulationConfig)
    driveline: DrivelineConfig = field(default_factory=DrivelineConfig)
    aero: AeroConfig = field(default_factory=AeroConfig)

    def _check(self):
        if self.tyre.flat_road_vertical == "radial_spring" and self.tyre.vertical_model != "radial_spring":
            raise ConfigError("needs tyre.vertical_model: radial_spring (the radial spring it puts on flat ground)",
                              field="tyre.flat_road_vertical", value="radial_spring")
        if self.driveline.wheel_spin and self.tyre.model != "magic_formula":
            raise ConfigError("needs tyre.model: magic_formula (longitudinal slip has no linear tyre)",
                              field="driveline.wheel_spin", value=True)
        if self.tyre.vertical_model == "radial_spring":
            # the radial spring is integrated explicitly per physics step: keep the wheel-hop mode
            # (omega = sqrt(k_z / m_u)) and its damping well inside the stable step (omega dt <= 0.5)
            m_u, dt = self.vehicle.wheel_mass_kg, self.simulation.physics_timestep_s
            k_max, c_max = m_u * (0.5 / dt) ** 2, 0.5 * m_u / dt
            try:
                check_range("radial_stiffness_npm", self.tyre.radial_stiffness_npm, 2.0e4, min(k_max, 2.0e6))
                check_range("radial_damping_nspm", self.tyre.radial_damping_nspm, 0.0, min(c_max, 1.0e4))
            except ConfigError as exc:
                raise exc.under("tyre") from None

    def replace(self, **sections) -> "PlantConfig":
        """Copy with whole sections or dotted overrides, e.g. ``replace(**{"tyre.friction": 0.4})``."""
        cfg = self
        for key, value in sections.items():
            sec, _, attr = key.partition(".")
            try:
                if attr:
                    cfg = dataclasses.replace(cfg, **{sec: dataclasses.replace(getattr(cfg, sec), **{attr: value})})
                else:
                    cfg = dataclasses.replace(cfg, **{key: value})
            except ConfigError as exc:
                raise exc.under(sec if attr else None) from None
        return cfg

    def to_dict(self) -> dict:
        return to_dict(self)


def load_plant(spec: "str | PlantConfig | None" = None) -> PlantConfig:
    """A plant profile by built-in name (``nominal``, ``default``) or a YAML path; None = default."""
    if isinstance(spec, PlantConfig):
        return spec
    path = resolve_named_file(spec or "default", PLANT_DIR, "plant")
    return load_config_file(PlantConfig, path, "plant",
                            empty_hint=" (write at least `name: ...`, or use a built-in profile)")


def plant_names() -> list[str]:
    return sorted(p.stem for p in PLANT_DIR.glob("*.yaml"))
