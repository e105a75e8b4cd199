"""Lane keeping: the neurodob car follows a road's centreline at constant speed.

A dm_control suite-style domain. The physics is a :class:`neurodob.vehicle.plant.Plant` — the MuJoCo car of
``assets/mjcf`` with the tyre model applied between ``mj_step1`` and ``mj_step2`` at every physics
substep — wrapped, not copied: :class:`Physics` shares the Plant's ``MjModel``/``MjData`` and its
:meth:`Physics.step` runs :meth:`Plant.step`, so a dm_control episode and a lean
:func:`neurodob.sim.rollout.rollout` integrate the same equations.

Timing: control timestep 0.01 s, physics timestep 0.002 s (the ``default`` plant profile;
5 substeps). Over a 100 s LQR run on map1, against a 0.5 ms reference, 2 ms is off by at most
2.3 mm in e_y (RMS 0.7 mm, 1 % of the run's e_y RMS of 77 mm), 0.41 mrad in e_psi and
1.5 mrad/s in yaw rate; 1 ms halves those errors (first order) at 1.7x the cost
(about 150 against 260 us per control step on a 2-core CPU).

Action, shape (1,), one of two kinds (task keyword ``normalised_action``):

* ``False`` (the paper tasks' default): the commanded road-wheel angle [rad], bounded by the steering
  actuator's range ``steering.max_angle_rad`` (spec name ``steer_rad``);
* ``True``: the same command as a fraction of that range, in [-1, 1] (spec name ``steer_normalised``;
  ``angle = action * max_angle_rad``), the dm_control benchmarking convention. The ``*_normalised``
  tasks, tagged ``benchmarking``, use it and start each episode from a random offset
  (``initial_offset_m`` 0.2 m, ``initial_heading_rad`` 0.02 rad, uniform): dm_control's benchmarking
  tasks randomise their initial state.

Longitudinal control (task keyword ``longitudinal_control=True``, any task; off by default): the action
has shape (2,), [road-wheel angle, longitudinal acceleration command], and the plant's speed hold gives way
to the command (:meth:`neurodob.vehicle.plant.Plant.step`: the force ``m a`` plus the rolling resistance and
drag the car meets). Its bounds are :data:`neurodob.controllers.speed.ACCEL_RANGE_MPS2`, [-8, 3] m/s^2
(spec name ``steer_rad\taccel_mps2``, dm_control's tab-joined names); with ``normalised_action`` both entries
are in [-1, 1] (``steer_normalised\taccel_normalised``), the second a fraction of the braking limit below 0
and of the acceleration limit above (0 is no acceleration). The observations then add ``speed_set`` [m/s]
(the set speed at the car: ``speed.speed_mps``, or the ``curves`` profile's), the reward is multiplied by
``exp(-ln(10) ((V - V_set) / 2 m/s)^2)`` (0.1 at 2 m/s off the set speed), and the episode ends with
discount 0 when V_x falls below 1 m/s (``stopped``). The ``default`` plant has no brakes of its own (no
wheel spin): there a negative command is a negative force on the driven wheels, limited to what stops
the car (it never reverses it; :meth:`neurodob.vehicle.plant.Plant.step`); profiles with
``driveline.wheel_spin`` (``realistic``) brake with their brakes.

A non-finite action raises :class:`neurodob.errors.InputError`; a finite action outside the bounds is
clipped to them (as the steering actuator would saturate).

Observations (an ``OrderedDict`` of float64 arrays of shape (1,)): ``e_y`` [m], ``e_y_dot`` [m/s],
``e_psi`` [rad], ``e_psi_dot`` [rad/s], ``speed`` [m/s], ``yaw_rate`` [rad/s], ``curvature`` [1/m],
``curvature_preview`` [1/m] (``preview_s`` ahead at the set speed), ``steer_applied`` [rad]. The full
:mod:`neurodob.signals` vector every neurodob controller takes is ``physics.signals()``.

Reward, in [0, 1]: ``exp(-ln(10) * ((e_y / 0.5 m)^2 + (e_psi / 0.1 rad)^2))`` — 1 on the centreline,
0.1 at 0.5 m or 0.1 rad (the LQR's Bryson scales); a Gaussian ``rewards.tolerance`` in closed form.

Termination: discount 0 when the car leaves its lane, i.e. when its body crosses a lane line:
``|e_y| > lane_width / 2 - car half width`` (half width = the widest car geom's lateral extent,
0.85 m for the shipped car: 0.9 m on a 3.5 m lane); discount 0 when the physics diverges
(``physics.termination_reason`` says why; observations keep their last finite values); discount 1
at the end of the road. The time limit is the time the set speed takes to drive the road
(:meth:`neurodob.vehicle.plant.Plant.road_time_s`: the road's length over the set speed at constant speed).

Copying: ``physics.copy()`` (as tree search or MPC over the environment needs) copies the whole state,
including what the Plant keeps outside ``MjData``: the steering actuator's delay line and lag, the speed
hold's integrator, the gusts' random generator and schedule, the tyres' relaxed slip angles, the
car's place along the road and the last command (:meth:`neurodob.vehicle.plant.Plant.copy`). The copy
and the original then step independently, and identical actions give identical trajectories. Note that
``physics.get_state()``/``set_state()`` are dm_control's and cover ``MjData`` only, not that extra state:
to branch an episode, copy the physics.
"""
from __future__ import annotations

import collections
import functools
import inspect
import math

import numpy as np
from dm_control import mujoco
from dm_control.mujoco import wrapper
from dm_control.rl import control
from dm_control.suite import base
from dm_control.utils import containers
from dm_env import specs

from neurodob import signals as S
from neurodob.controllers.speed import ACCEL_RANGE_MPS2
from neurodob.errors import InputError, show_value
from neurodob.vehicle.plant import PREVIEW_TIME_S, Plant, PlantDivergence
from neurodob.vehicle.plant_config import KMH, PlantConfig, load_plant
from neurodob.road.geometry import Road, RoadGeneratorParams, RoadSpec, generate_road, load_road

_CONTROL_TIMESTEP = 0.01          # [s]; the plant's simulation.control_timestep_s must agree
_DEFAULT_PREVIEW_S = PREVIEW_TIME_S  # curvature preview ahead of the car [s of travel]
_REWARD_E_Y_M = 0.5               # reward 0.1 at this lateral error [m]
_REWARD_E_PSI_RAD = 0.1           # and at this heading error [rad]
_REWARD_SPEED_MPS = 2.0           # longitudinal control: the reward's speed factor is 0.1 this far off the set speed [m/s]
_MIN_SPEED_MPS = 1.0              # longitudinal control: below this speed the episode ends ("stopped") [m/s]
_LN10 = math.log(10.0)
LOW_FRICTION_MU = 0.4
CROSSWIND = {"wind.gust_force_n": 1500.0, "wind.gust_duration_s": 2.0, "wind.gust_interval_s": 8.0}
RANDOM_ROAD = RoadGeneratorParams(length_m=1400.0, name="random_road")
OBS_KEYS = ("e_y", "e_y_dot", "e_psi", "e_psi_dot", "speed", "yaw_rate", "curvature",
            "curvature_preview", "steer_applied")
_OBS_INDEX = (S.E_Y, S.E_Y_DOT, S.E_PSI, S.E_PSI_DOT, S.SPEED, S.YAW_RATE, S.CURVATURE, S.CURVATURE_PREVIEW,
              S.STEER_APPLIED)
_OBS_TAKE = np.array(_OBS_INDEX)
_N_KEYS = len(OBS_KEYS)
BENCHMARK_START = {"initial_offset_m": 0.2, "initial_heading_rad": 0.02}  # the *_normalised tasks' random start

SUITE = containers.TaggedTasks()


def _plant_cfg(plant, speed_kmh: float | None = None, **overrides) -> PlantConfig:
    cfg = load_plant(plant)
    if speed_kmh is not None:
        overrides["speed.speed_mps"] = speed_kmh * KMH
    cfg = cfg.replace(**overrides) if overrides else cfg
    if abs(cfg.simulation.control_timestep_s - _CONTROL_TIMESTEP) > 1e-12:
        raise InputError(f"plant {cfg.name!r}: simulation.control_timestep_s = "
                         f"{cfg.simulation.control_timestep_s:g}; the lane_keeping tasks need {_CONTROL_TIMESTEP:g} s")
    return cfg


MAX_TIME_LIMIT_S = 1.0e6   # an episode's time_limit [s] (11.6 days of driving); None: the road's length at the set speed


def _check_time_limit(time_limit) -> float:
    """``time_limit`` [s] as a float: a real number (not a bool or a string) of at least one control
    timestep and at most :data:`MAX_TIME_LIMIT_S`; else one :class:`InputError` line."""
    if isinstance(time_limit, (bool, np.bool_)) or not isinstance(time_limit, (int, float, np.integer, np.floating)):
        raise InputError(f"time_limit must be a number of seconds or None, got {type(time_limit).__name__} "
                         f"{show_value(time_limit)}")
    t = float(time_limit)
    if not (math.isfinite(t) and _CONTROL_TIMESTEP <= t <= MAX_TIME_LIMIT_S):
        raise InputError(f"time_limit = {show_value(time_limit)} is out of range; allowed [{_CONTROL_TIMESTEP:g}, "
                         f"{MAX_TIME_LIMIT_S:g}] s (at least one control timestep), or None for the whole road")
    return t


def _make_env(road, cfg: PlantConfig, time_limit, random, environment_kwargs, road_params=None,
              **task_kwargs) -> control.Environment:
    """Plant on ``road`` (or on a first road drawn from ``road_params``), task, environment."""
    if time_limit is not None:
        time_limit = _check_time_limit(time_limit)
    if road_params is not None:
        road = generate_road(road_params, 0)   # placeholder until the first episode draws its own
    physics = Physics.from_plant(Plant(cfg, load_road(road)))
    task = LaneKeeping(road_params=road_params, random=random, **task_kwargs)
    if time_limit is None:
        time_limit = physics.plant.road_time_s()
    environment_kwargs = environment_kwargs or {}
    return control.Environment(physics, task, time_limit=time_limit, control_timestep=_CONTROL_TIMESTEP,
                               **environment_kwargs)


# ---------------------------------------------------------------------------------------- tasks
@SUITE.add("paper")
def map1(time_limit=None, random=None, environment_kwargs=None, plant="default", **task_kwargs):
    """The paper's training road (curvature up to 0.028 1/m) at the plant's speed (50 km/h)."""
    return _make_env("map1", _plant_cfg(plant), time_limit, random, environment_kwargs, **task_kwargs)


@SUITE.add("paper")
def map2(time_limit=None, random=None, environment_kwargs=None, plant="default", **task_kwargs):
    """The paper's unseen test road (|curvature| 0.004-0.008 1/m)."""
    return _make_env("map2", _plant_cfg(plant), time_limit, random, environment_kwargs, **task_kwargs)


@SUITE.add("paper")
def map3(time_limit=None, random=None, environment_kwargs=None, plant="default", **task_kwargs):
    """The paper's third road."""
    return _make_env("map3", _plant_cfg(plant), time_limit, random, environment_kwargs, **task_kwargs)


@SUITE.add("generalisation")
def random_road(time_limit=None, random=None, environment_kwargs=None, plant="default",
                road_params: RoadGeneratorParams = RANDOM_ROAD, **task_kwargs):
    """A new seeded road each episode (drawn from ``road_params``); the car, and so the specs, fixed."""
    return _make_env(None, _plant_cfg(plant), time_limit, random, environment_kwargs,
                     road_params=road_params, **task_kwargs)


@SUITE.add("robustness")
def low_friction(time_limit=None, random=None, environment_kwargs=None, plant="default",
                 friction: float = LOW_FRICTION_MU, **task_kwargs):
    """map2 on a low-grip surface: road friction mu = 0.4 (the surface mu the tyres see)."""
    spec = load_road("map2").spec.with_friction(friction)
    return _make_env(spec, _plant_cfg(plant), time_limit, random, environment_kwargs, **task_kwargs)


@SUITE.add("robustness")
def crosswind(time_limit=None, random=None, environment_kwargs=None, plant="default",
              gust_force_n: float = CROSSWIND["wind.gust_force_n"], **task_kwargs):
    """map2 with seeded lateral gusts: 1-cos pulses of 1500 N peak, 2 s long, every 8 s on average."""
    cfg = _plant_cfg(plant, **{**CROSSWIND, "wind.gust_force_n": gust_force_n})
    return _make_env("map2", cfg, time_limit, random, environment_kwargs, **task_kwargs)


def _speed_task(kmh: float):
    def factory(time_limit=None, random=None, environment_kwargs=None, plant="default", **task_kwargs):
        return _make_env("map2", _plant_cfg(plant, speed_kmh=kmh), time_limit, random, environment_kwargs,
                         **task_kwargs)
    factory.__name__ = factory.__qualname__ = f"map2_{kmh:g}kmh"
    factory.__doc__ = f"map2 at {kmh:g} km/h."
    return factory


for _kmh in (30.0, 50.0, 80.0):
    SUITE.add("speed")(_speed_task(_kmh))
del _kmh


def _normalised_task(base):
    """``base`` with actions in [-1, 1] (``normalised_action=True``) and a random start (:data:`BENCHMARK_START`;
    ``initial_offset_m``/``initial_heading_rad`` override it): the dm_control benchmarking convention."""
    @functools.wraps(base)  # same keyword arguments (tasks.load checks them against base's signature)
    def factory(*args, **task_kwargs):
        if "normalised_action" in task_kwargs:
            raise InputError(f"{base.__name__}_normalised: normalised_action is fixed (True); "
                             f"use the task {base.__name__!r} for road-wheel angles [rad]")
        return base(*args, **{**BENCHMARK_START, **task_kwargs, "normalised_action": True})
    factory.__name__ = factory.__qualname__ = f"{base.__name__}_normalised"
    factory.__doc__ = (f"{base.__doc__} Actions in [-1, 1] (fraction of the steering range); random start "
                       f"(e_y uniform in +-{BENCHMARK_START['initial_offset_m']:g} m, e_psi in "
                       f"+-{BENCHMARK_START['initial_heading_rad']:g} rad).")
    return factory


for _base in (map1, map2, map3, low_friction, crosswind):
    SUITE.add("benchmarking")(_normalised_task(_base))
del _base


# Roads in three dimensions (neurodob/data/roads/<task>.yaml, made by neurodob.road.profiles.task_road_specs):
# the wheels touch the road surface and the tyre forces act in the contact plane (neurodob.vehicle.contact).
@SUITE.add("road3d")
def banked(time_limit=None, random=None, environment_kwargs=None, plant="default", **task_kwargs):
    """map2 superelevated by the highway design rule (AASHTO method 1 at 50 km/h, e_max 8 %: 2.3-4.6 %)."""
    return _make_env("banked", _plant_cfg(plant), time_limit, random, environment_kwargs, **task_kwargs)


@SUITE.add("road3d")
def crown(time_limit=None, random=None, environment_kwargs=None, plant="default", **task_kwargs):
    """A straight-heavy road with a 2 % crown: the lane falls 2 % to the right (~0.2 m/s^2 lateral gravity)."""
    return _make_env("crown", _plant_cfg(plant), time_limit, random, environment_kwargs, **task_kwargs)


@SUITE.add("road3d")
def hilly(time_limit=None, random=None, environment_kwargs=None, plant="default", **task_kwargs):
    """map2 over hills: grades of +-6 % joined by vertical curves (the speed hold climbs and brakes)."""
    return _make_env("hilly", _plant_cfg(plant), time_limit, random, environment_kwargs, **task_kwargs)


@SUITE.add("road3d")
def rough(time_limit=None, random=None, environment_kwargs=None, plant="default", **task_kwargs):
    """map2 with ISO 8608 class C roughness (G_d(n0) = 256e-6 m^3): the suspension and tyre loads vary."""
    return _make_env("rough", _plant_cfg(plant), time_limit, random, environment_kwargs, **task_kwargs)


@SUITE.add("road3d")
def split_mu(time_limit=None, random=None, environment_kwargs=None, plant="default", **task_kwargs):
    """map2 with split friction from its first spiral on: mu 0.9 left of the lane centre, 0.3 right of it."""
    return _make_env("split_mu", _plant_cfg(plant), time_limit, random, environment_kwargs, **task_kwargs)


# -------------------------------------------------------------------------------------- physics
class Physics(mujoco.Physics):
    """dm_control physics around a :class:`neurodob.vehicle.plant.Plant` (same ``MjModel`` and ``MjData``).

    Build it with :meth:`from_plant`. :meth:`step` advances whole control periods with the Plant's
    own loop (steering actuator model, speed hold, wind, tyre forces between ``mj_step1`` and
    ``mj_step2`` at every substep) and then projects the car onto the road once; the accessors
    read that projection, so they cost nothing.
    """

    @classmethod
    def from_plant(cls, plant: Plant) -> "Physics":
        physics = cls(wrapper.MjData(plant.data))
        physics._adopt(plant)
        return physics

    def _adopt(self, plant: Plant) -> None:
        if plant.road is None:
            raise InputError("lane_keeping Physics needs a Plant on a road")
        self.plant = plant
        self._signals = np.zeros(S.N_OBS)
        self._scratch = np.zeros(S.N_OBS)
        self._steer_cmd = 0.0
        self._accel_cmd = None
        self._preview_m = _DEFAULT_PREVIEW_S * plant.cfg.speed.speed_mps
        self.termination_reason: str | None = None

    def copy(self, share_model: bool = False) -> "Physics":
        """An independent copy in exactly this state, the Plant's state outside ``MjData`` included
        (:meth:`neurodob.vehicle.plant.Plant.copy`); ``share_model`` shares the ``MjModel``."""
        import mujoco as mj

        plant = self.plant.copy(share_model=share_model)
        new = type(self).from_plant(plant)
        # dm_control's constructor runs mj_forward (for rendering), which rewrites the solver's warm start:
        # copy the data once more so that the next step starts exactly where this physics' would
        mj.mj_copyData(plant.data, plant.model, self.plant.data)
        new._signals[:] = self._signals
        new._steer_cmd = self._steer_cmd
        new._accel_cmd = self._accel_cmd
        new._preview_m = self._preview_m
        new.termination_reason = self.termination_reason
        return new

    # -- episode
    def reload_road(self, road: Road) -> None:
        """Rebuild the plant (same configuration) on another :class:`Road`, and the model with its visuals."""
        plant = Plant(self.plant.cfg, road)
        preview_s = self._preview_m / self.plant.cfg.speed.speed_mps
        self._reload_from_data(wrapper.MjData(plant.data))
        self._adopt(plant)
        self._preview_m = preview_s * plant.cfg.speed.speed_mps

    def reset_episode(self, seed, e_y0_m: float = 0.0, e_psi0_rad: float = 0.0, preview_s: float | None = None):
        """Car at the road start (offset ``e_y0_m``, heading error ``e_psi0_rad``) at speed; gusts seeded."""
        if preview_s is not None:
            self._preview_m = preview_s * self.plant.cfg.speed.speed_mps
        self.plant.reset(seed=seed, e_y0_m=e_y0_m, e_psi0_rad=e_psi0_rad)
        self._steer_cmd = 0.0
        self._accel_cmd = None
        self.termination_reason = None
        self.plant.observation(self._signals, self._preview_m)

    def set_steering(self, steer_rad: float) -> None:
        """Commanded road-wheel angle [rad] for the next :meth:`step` (validated by the Task)."""
        self._steer_cmd = steer_rad

    def set_acceleration(self, accel_mps2: float | None) -> None:
        """Longitudinal acceleration command [m/s^2] for the next :meth:`step`s (validated by the Task), or
        None for the plant's speed hold (the default)."""
        self._accel_cmd = accel_mps2

    def step(self, nstep: int = 1) -> None:
        """Advance ``nstep`` physics steps: a whole number of control periods of the Plant."""
        plant = self.plant
        n, rem = divmod(nstep, plant.n_substeps)
        if rem or n < 1:
            raise ValueError(f"lane_keeping physics steps whole control periods of {plant.n_substeps} "
                             f"physics steps; got nstep={nstep}")
        if self.termination_reason is not None:
            return
        try:
            u, acc = self._steer_cmd, self._accel_cmd
            for _ in range(n):
                if acc is None:
                    plant.step(u)
                else:
                    plant.step(u, acc)
        except PlantDivergence as exc:
            self.termination_reason = f"diverged: {exc}"
            return
        new = self._scratch
        plant.observation(new, self._preview_m)
        if not np.isfinite(new).all():  # keep the last finite signals; the reason says what happened
            self.termination_reason = f"diverged: non-finite observation at t = {plant.time_s:.2f} s"
            return
        self._signals, self._scratch = new, self._signals

    # -- named accessors (values after the last step)
    def signals(self, indices: np.ndarray | None = None) -> np.ndarray:
        """The full :mod:`neurodob.signals` vector (a fresh array): what neurodob controllers take; with
        ``indices`` (an int array of :mod:`neurodob.signals` indices) only those entries, in that order."""
        return self._signals.copy() if indices is None else self._signals.take(indices)

    def steer_command(self) -> float:
        """The road-wheel angle commanded for the next :meth:`step` [rad] (after the Task's clip)."""
        return self._steer_cmd

    def accel_command(self) -> float | None:
        """The acceleration commanded for the next :meth:`step` [m/s^2] (None: the speed hold)."""
        return self._accel_cmd

    def speed_set(self) -> float:
        """The set speed at the car [m/s] (:meth:`neurodob.vehicle.plant.Plant.speed_set_mps`)."""
        return self.plant.speed_set_mps()

    def lateral_error(self) -> float:
        """e_y: lateral offset of the CG from the lane centre, left positive [m]."""
        return float(self._signals[S.E_Y])

    def lateral_error_rate(self) -> float:
        return float(self._signals[S.E_Y_DOT])

    def heading_error(self) -> float:
        """e_psi = psi - psi_road(s) [rad]."""
        return float(self._signals[S.E_PSI])

    def heading_error_rate(self) -> float:
        return float(self._signals[S.E_PSI_DOT])

    def speed(self) -> float:
        """Longitudinal speed V_x [m/s]."""
        return float(self._signals[S.SPEED])

    def yaw_rate(self) -> float:
        """r [rad/s]."""
        return float(self._signals[S.YAW_RATE])

    def curvature(self) -> float:
        """Road curvature at the car [1/m]."""
        return float(self._signals[S.CURVATURE])

    def curvature_preview(self) -> float:
        return float(self._signals[S.CURVATURE_PREVIEW])

    def steer_applied(self) -> float:
        """Mean applied road-wheel angle of the front wheels [rad]."""
        return float(self._signals[S.STEER_APPLIED])

    def arc_length(self) -> float:
        """Distance along the road [m]."""
        return float(self._signals[S.S])

    def tyre_forces(self) -> np.ndarray:
        """(4, 3) wheel-frame [Fx, Fy, Fz] of FL, FR, RL, RR [N]."""
        return self.plant.tyre_forces_n()

    def slip_angles(self) -> np.ndarray:
        """Effective slip angles of FL, FR, RL, RR [rad]."""
        return self.plant.slip_angles_rad()

    def normal_loads(self) -> np.ndarray:
        return self.plant.normal_loads_n()

    def road(self) -> Road:
        return self.plant.road

    def lane_limit_m(self) -> float:
        """|e_y| beyond which the car's body crosses a lane line [m]."""
        return 0.5 * self.plant.road.lane_width_m - car_half_width_m(self.model)


def car_half_width_m(model) -> float:
    """Half width of the car's visible body [m]: the largest lateral extent of its visual geoms
    (group 2; the collision spheres are proxies) from the chassis centreline, car straight.
    0.85 m for the shipped car (the body box)."""
    import mujoco as mj

    raw = model.ptr if hasattr(model, "ptr") else model
    d = mj.MjData(raw)
    mj.mj_kinematics(raw, d)
    y_c = d.xpos[raw.body("chassis").id, 1]
    half = 0.0
    for g in range(raw.ngeom):
        if raw.geom_bodyid[g] == 0 or raw.geom_group[g] != 2:
            continue
        rot = d.geom_xmat[g].reshape(3, 3)
        centre = d.geom_xpos[g] + rot @ raw.geom_aabb[g, :3]
        ext = np.abs(rot[1]) @ raw.geom_aabb[g, 3:]
        half = max(half, abs(centre[1] - y_c) + ext)
    return float(half)


# ----------------------------------------------------------------------------------------- task
def reward(e_y_m: float, e_psi_rad: float) -> float:
    """The task's reward in [0, 1]: ``exp(-ln(10) ((e_y / 0.5 m)^2 + (e_psi / 0.1 rad)^2))``."""
    ey = e_y_m / _REWARD_E_Y_M
    ep = e_psi_rad / _REWARD_E_PSI_RAD
    return math.exp(-_LN10 * (ey * ey + ep * ep))


class LaneKeeping(base.Task):
    """Follow the centreline.

    Parameters
    ----------
    road_params : a :class:`RoadGeneratorParams` to draw a new road every episode, or None.
    preview_s : curvature preview horizon [s of travel at the set speed].
    initial_offset_m, initial_heading_rad : amplitude of a uniform random initial e_y [m] and e_psi [rad].
    normalised_action : actions in [-1, 1] (a fraction of the steering range) instead of the road-wheel
        angle [rad].
    longitudinal_control : a second action entry, the longitudinal acceleration command [m/s^2] (module doc).
    random : seed or ``numpy.random.RandomState`` for the episode draws (gust seed, initial state, road).
    """

    def __init__(self, road_params: RoadGeneratorParams | None = None, preview_s: float = _DEFAULT_PREVIEW_S,
                 initial_offset_m: float = 0.0, initial_heading_rad: float = 0.0, normalised_action: bool = False,
                 longitudinal_control: bool = False, random=None):
        if not (preview_s >= 0.0 and math.isfinite(preview_s)):
            raise InputError(f"preview_s = {preview_s!r}: must be >= 0")
        if not (initial_offset_m >= 0.0 and initial_heading_rad >= 0.0):
            raise InputError("initial_offset_m and initial_heading_rad are amplitudes: must be >= 0")
        self._road_params = road_params
        self._preview_s = preview_s
        self._offset = initial_offset_m
        self._heading = initial_heading_rad
        self.normalised_action = bool(normalised_action)
        self.longitudinal_control = bool(longitudinal_control)
        self._lane_limit_m = math.inf
        super().__init__(random=random)

    def initialize_episode(self, physics: Physics) -> None:
        rng = self.random
        seed = int(rng.randint(2**31 - 1))
        if self._road_params is not None:
            physics.reload_road(generate_road(self._road_params, int(rng.randint(2**31 - 1))))
        e_y0 = rng.uniform(-self._offset, self._offset) if self._offset else 0.0
        e_psi0 = rng.uniform(-self._heading, self._heading) if self._heading else 0.0
        physics.reset_episode(seed, e_y0, e_psi0, self._preview_s)
        self._lane_limit_m = physics.lane_limit_m()
        super().initialize_episode(physics)  # dm_control: subclasses delegate after their own initialisation

    def action_spec(self, physics: Physics) -> specs.BoundedArray:
        lim = physics.plant.max_steer_rad
        if not self.longitudinal_control:
            if self.normalised_action:
                return specs.BoundedArray((1,), np.float64, -np.ones(1), np.ones(1), name="steer_normalised")
            return specs.BoundedArray((1,), np.float64, np.full(1, -lim), np.full(1, lim), name="steer_rad")
        if self.normalised_action:
            return specs.BoundedArray((2,), np.float64, -np.ones(2), np.ones(2),
                                      name="steer_normalised\taccel_normalised")
        lo, hi = ACCEL_RANGE_MPS2
        return specs.BoundedArray((2,), np.float64, np.array([-lim, lo]), np.array([lim, hi]),
                                  name="steer_rad\taccel_mps2")

    def before_step(self, action, physics: Physics) -> None:
        what = "normalised steering command in [-1, 1]" if self.normalised_action else "road-wheel angle [rad]"
        a = np.asarray(action, dtype=np.float64)
        if self.longitudinal_control:
            if a.size != 2:
                raise InputError(f"action must hold a {what} and an acceleration command "
                                 f"({'in [-1, 1]' if self.normalised_action else '[m/s^2]'}); got shape {a.shape}")
            u, acc = (float(x) for x in a.reshape(-1))
            if not math.isfinite(acc):
                raise InputError(f"action: the acceleration command must be finite, got {acc!r}")
            lo, hi = ACCEL_RANGE_MPS2
            if self.normalised_action:
                acc = (1.0 if acc > 1.0 else (-1.0 if acc < -1.0 else acc))
                acc = acc * hi if acc >= 0.0 else -acc * lo
            physics.set_acceleration(hi if acc > hi else (lo if acc < lo else acc))
        else:
            if a.size != 1:
                raise InputError(f"action must hold one {what}; got shape {a.shape}")
            u = float(a.reshape(-1)[0])
        if not math.isfinite(u):
            raise InputError(f"action ({what}) must be finite, got {u!r}")
        lim = physics.plant.max_steer_rad
        if self.normalised_action:
            u = (1.0 if u > 1.0 else (-1.0 if u < -1.0 else u)) * lim
        physics.set_steering(lim if u > lim else (-lim if u < -lim else u))  # documented clip

    # no observation_spec: dm_control infers it from an observation, which keeps environment_kwargs such
    # as flat_observation=True working (a Task's own spec would be returned as is, unflattened)

    def get_observation(self, physics: Physics):
        vals = physics.signals(_OBS_TAKE)   # one fresh array per step, nine (1,) views into it
        obs = collections.OrderedDict(zip(OBS_KEYS, (vals[i:i + 1] for i in range(_N_KEYS))))
        if self.longitudinal_control:
            obs["speed_set"] = np.array([physics.speed_set()])
        return obs

    def get_reward(self, physics: Physics) -> float:
        if physics.termination_reason is not None and physics.termination_reason.startswith("diverged"):
            return 0.0
        r = reward(physics.lateral_error(), physics.heading_error())
        if self.longitudinal_control:
            dv = (physics.speed() - physics.speed_set()) / _REWARD_SPEED_MPS
            r *= math.exp(-_LN10 * dv * dv)
        return r

    def get_termination(self, physics: Physics):
        reason = physics.termination_reason
        if reason is not None:
            return 0.0
        if abs(physics.lateral_error()) > self._lane_limit_m:
            physics.termination_reason = "left_lane"
            return 0.0
        if self.longitudinal_control and physics.speed() < _MIN_SPEED_MPS:
            physics.termination_reason = "stopped"
            return 0.0
        if physics.plant.road_done:
            physics.termination_reason = "end_of_road"
            return 1.0
        return None


# keyword arguments the task factories pass on to LaneKeeping through **task_kwargs (tasks.load checks them)
# (road_params is random_road's own: a fixed-road task must not start drawing roads)
TASK_PARAMETERS = tuple(n for n in inspect.signature(LaneKeeping.__init__).parameters
                        if n not in ("self", "random", "road_params"))

__all__ = ["SUITE", "Physics", "LaneKeeping", "OBS_KEYS", "TASK_PARAMETERS", "BENCHMARK_START", "reward", "car_half_width_m", "LOW_FRICTION_MU", "CROSSWIND",
           "RANDOM_ROAD"]
