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

Observations (an ``OrderedDict`` of float64 arrays, in this order; ``task.observation_vector(physics)`` is the
same as one flat vector, which the Gymnasium adapter returns):

====================== ======= ================================================================================
key                    shape   contents
====================== ======= ================================================================================
``e_y``                (1,)    lateral offset of the CG from the lane centre, left positive [m]
``e_y_dot``            (1,)    its rate [m/s]
``e_psi``              (1,)    heading error psi - psi_road(s) [rad]
``e_psi_dot``          (1,)    its rate [rad/s]
``speed``              (1,)    longitudinal speed V_x [m/s]
``yaw_rate``           (1,)    r [rad/s]
``curvature``          (1,)    road curvature at the car [1/m]
``curvature_preview``  (1,)    the curvature ``preview_s`` (default 1 s) of travel at the set speed ahead [1/m]
``steer_applied``      (1,)    mean applied road-wheel angle of the front wheels [rad]
``speed_set``          (1,)    only with ``longitudinal_control``: the set speed at the car [m/s]
``curvature_window``   (N,)    only with ``preview_window_steps=N``: the curvature [1/m] at s + j V T_s,
                               j = 0 .. N-1 (T_s = 0.01 s, V the set speed; with a ``curves`` speed profile the
                               measured V_x), read from the road map at the arc length s: exactly the window the
                               ``preview`` controller reads (N = 30; ``preview-dob``: 20). Without it the agent sees
                               two curvature samples where ``preview`` sees 30.
====================== ======= ================================================================================

What the neurodob controllers read instead is the full :mod:`neurodob.signals` vector,
``task.signals_seen(physics)`` (the same vector through the sensors; ``physics.signals()`` is the exact state):
LQR the four errors (and the speed, when gain scheduled), LQR+FF also ``curvature``; the DOBs also
``steer_applied`` and the speed; NeuroDOB the features of its network (:mod:`neurodob.learning.features`,
which may include the curvature ahead on the road map); ``preview`` the errors and the map ahead of ``s`` (the
``curvature_window`` above). Every one of those is in the observation except the map look-ahead, which
``preview_window_steps`` adds.

Sensors (task keyword ``sensors``, default ``"ideal"``): a profile name (``ideal``, ``production``,
``degraded``), a YAML path or a :class:`neurodob.sensing.SensorConfig`, read once by
:func:`neurodob.sensing.load_sensors`. Under any profile but ``ideal`` each episode runs a
:class:`neurodob.sensing.Sensors` (``task.sensors``), reset in ``initialize_episode`` with noise seeded from
``SeedSequence(task.episode_seed).spawn(1)[0]`` and fed the true signals once per control step; the
observations above (and ``signals_seen``) are then what it reports: the held, delayed, noisy camera frame or the
Kalman estimate (table in :mod:`neurodob.sensing.sensors`). ``curvature_window`` stays the map's, as the
preview controller's. The reward, the termination and every accessor of :class:`Physics` stay on the true
state. ``ideal`` runs no sensor model (``task.sensors`` is None): bit-identical to a task without the option.
Note that :meth:`Physics.copy` does not copy the task's sensors.

Seeds: ``task.deterministic`` is True when no episode depends on the seed (no road drawn per episode, a
fixed start, no gusts, ideal sensors): its episodes are all the same run. The ``deterministic`` tag
(:data:`neurodob.tasks.DETERMINISTIC`) lists the tasks for which that holds with the default options (12 of
the 19); ``random_start=True`` gives any task the ``*_normalised`` tasks' random start.

Reward, in [0, 1]: ``exp(-ln(10) * ((e_y / 0.5 m)^2 + (e_psi / 0.1 rad)^2))`` — 1 on the centreline,
0.1 at 0.5 m or 0.1 rad (the LQR's Bryson scales); a Gaussian ``rewards.tolerance`` in closed form.

Termination (``physics.termination_reason``, a :class:`neurodob.sim.termination.Termination`; None while
the episode runs): discount 0 when the car leaves its lane (``left_lane``), i.e. when its body crosses a lane
line: ``|e_y| > lane_width / 2 - car half width`` (:func:`neurodob.sim.termination.left_lane`, the lean
runner's rule too; half width = the widest car geom's lateral extent, 0.85 m for the shipped car: 0.9 m on a
3.5 m lane); discount 0 when the physics diverges (``diverged``; ``physics.termination_detail`` says how;
observations keep their last finite values); discount 1 at the end of the road (``end_of_road``). The time limit is the time the set speed takes to drive the road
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
from neurodob.sim.termination import Termination, car_half_width_m, lane_limit_m, left_lane
from neurodob.vehicle.plant import PREVIEW_TIME_S, Plant, PlantDivergence
from neurodob.vehicle.plant_config import KMH, PlantConfig, load_plant
from neurodob.road.geometry import Road, RoadGeneratorParams, generate_road, load_road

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
MAX_PREVIEW_WINDOW_STEPS = 2000   # preview_window_steps' bound (the preview controller's horizon bound)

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
    task._seeded_plant = cfg.wind.gust_force_n != 0.0   # gusts drawn from the episode seed
    if time_limit is None:
        time_limit = physics.plant.road_time_s()
    environment_kwargs = environment_kwargs or {}
    return control.Environment(physics, task, time_limit=time_limit, control_timestep=_CONTROL_TIMESTEP,
                               **environment_kwargs)


# ---------------------------------------------------------------------------------------- tasks
@SUITE.add("paper", "deterministic")
def map1(time_limit=None, random=None, environment_kwargs=None, plant="default", **task_kwargs):
    """The paper's training road (curvature up to 0.028 1/m) at the plant's speed (50 km/h)."""
    return _make_env("map1", _plant_cfg(plant), time_limit, random, environment_kwargs, **task_kwargs)


@SUITE.add("paper", "deterministic")
def map2(time_limit=None, random=None, environment_kwargs=None, plant="default", **task_kwargs):
    """The paper's unseen test road (|curvature| 0.004-0.008 1/m)."""
    return _make_env("map2", _plant_cfg(plant), time_limit, random, environment_kwargs, **task_kwargs)


@SUITE.add("paper", "deterministic")
def map3(time_limit=None, random=None, environment_kwargs=None, plant="default", **task_kwargs):
    """The paper's third road."""
    return _make_env("map3", _plant_cfg(plant), time_limit, random, environment_kwargs, **task_kwargs)


@SUITE.add("generalisation")
def random_road(time_limit=None, random=None, environment_kwargs=None, plant="default",
                road_params: RoadGeneratorParams = RANDOM_ROAD, **task_kwargs):
    """A new seeded road each episode (drawn from ``road_params``); the car, and so the specs, fixed."""
    return _make_env(None, _plant_cfg(plant), time_limit, random, environment_kwargs,
                     road_params=road_params, **task_kwargs)


@SUITE.add("robustness", "deterministic")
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
    SUITE.add("speed", "deterministic")(_speed_task(_kmh))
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
@SUITE.add("road3d", "deterministic")
def banked(time_limit=None, random=None, environment_kwargs=None, plant="default", **task_kwargs):
    """map2 superelevated by the highway design rule (AASHTO method 1 at 50 km/h, e_max 8 %: 2.3-4.6 %)."""
    return _make_env("banked", _plant_cfg(plant), time_limit, random, environment_kwargs, **task_kwargs)


@SUITE.add("road3d", "deterministic")
def crown(time_limit=None, random=None, environment_kwargs=None, plant="default", **task_kwargs):
    """A straight-heavy road with a 2 % crown: the lane falls 2 % to the right (~0.2 m/s^2 lateral gravity)."""
    return _make_env("crown", _plant_cfg(plant), time_limit, random, environment_kwargs, **task_kwargs)


@SUITE.add("road3d", "deterministic")
def hilly(time_limit=None, random=None, environment_kwargs=None, plant="default", **task_kwargs):
    """map2 over hills: grades of +-6 % joined by vertical curves (the speed hold climbs and brakes)."""
    return _make_env("hilly", _plant_cfg(plant), time_limit, random, environment_kwargs, **task_kwargs)


@SUITE.add("road3d", "deterministic")
def rough(time_limit=None, random=None, environment_kwargs=None, plant="default", **task_kwargs):
    """map2 with ISO 8608 class C roughness (G_d(n0) = 256e-6 m^3): the suspension and tyre loads vary."""
    return _make_env("rough", _plant_cfg(plant), time_limit, random, environment_kwargs, **task_kwargs)


@SUITE.add("road3d", "deterministic")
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
        self._vals = self._signals.tolist()   # the same signals as python floats (the accessors read them)
        self._n_steps = 0                     # control periods stepped since the episode began
        self._half_width_m = None             # car_half_width_m of this plant's model, once asked
        self._steer_cmd = 0.0
        self._accel_cmd = None
        self._preview_m = _DEFAULT_PREVIEW_S * plant.cfg.speed.speed_mps
        self.termination_reason: Termination | None = None   # why the episode ended (None: it runs)
        self.termination_detail: str | None = None           # with DIVERGED: how, in one line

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
        new._vals = list(self._vals)
        new._n_steps = self._n_steps
        new._half_width_m = self._half_width_m   # the same car
        new._steer_cmd = self._steer_cmd
        new._accel_cmd = self._accel_cmd
        new._preview_m = self._preview_m
        new.termination_reason = self.termination_reason
        new.termination_detail = self.termination_detail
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
        self.termination_detail = None
        self.plant.observation(self._signals, self._preview_m)
        self._vals = self._signals.tolist()
        self._n_steps = 0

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
        n = 1
        if nstep != plant.n_substeps:   # not the usual one control period
            n, rem = divmod(nstep, plant.n_substeps)
            if rem or n < 1:
                raise ValueError(f"lane_keeping physics steps whole control periods of {plant.n_substeps} "
                                 f"physics steps; got nstep={nstep}")
        if self.termination_reason is not None:
            return
        try:
            u, acc = self._steer_cmd, self._accel_cmd
            if n == 1 and acc is None:
                plant.step(u)
            else:
                for _ in range(n):
                    if acc is None:
                        plant.step(u)
                    else:
                        plant.step(u, acc)
        except PlantDivergence as exc:
            self.termination_reason, self.termination_detail = Termination.DIVERGED, str(exc)
            return
        new = self._scratch
        plant.observation(new, self._preview_m)
        vals = new.tolist()
        # a finite sum means every value is finite (one python sum, not a numpy reduction); only a sum that
        # overflowed or is non-finite asks numpy, so the test is exactly "all finite"
        if not math.isfinite(sum(vals)) and not np.isfinite(new).all():
            # keep the last finite signals; the reason says what happened
            self.termination_reason = Termination.DIVERGED
            self.termination_detail = f"non-finite observation at t = {plant.time_s:.2f} s"
            return
        self._signals, self._scratch = new, self._signals
        self._vals = vals
        self._n_steps += 1

    # -- named accessors (values after the last step)
    def signals(self, indices: np.ndarray | None = None) -> np.ndarray:
        """The full :mod:`neurodob.signals` vector (a fresh array): what neurodob controllers take; with
        ``indices`` (an int array of :mod:`neurodob.signals` indices) only those entries, in that order."""
        return self._signals.copy() if indices is None else self._signals.take(indices)

    def preview_m(self) -> float:
        """Distance of ``curvature_preview`` ahead of the car [m] (``preview_s`` at the set speed)."""
        return self._preview_m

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
        return self._vals[S.E_Y]

    def lateral_error_rate(self) -> float:
        return self._vals[S.E_Y_DOT]

    def heading_error(self) -> float:
        """e_psi = psi - psi_road(s) [rad]."""
        return self._vals[S.E_PSI]

    def heading_error_rate(self) -> float:
        return self._vals[S.E_PSI_DOT]

    def speed(self) -> float:
        """Longitudinal speed V_x [m/s]."""
        return self._vals[S.SPEED]

    def yaw_rate(self) -> float:
        """r [rad/s]."""
        return self._vals[S.YAW_RATE]

    def curvature(self) -> float:
        """Road curvature at the car [1/m]."""
        return self._vals[S.CURVATURE]

    def curvature_preview(self) -> float:
        return self._vals[S.CURVATURE_PREVIEW]

    def steer_applied(self) -> float:
        """Mean applied road-wheel angle of the front wheels [rad]."""
        return self._vals[S.STEER_APPLIED]

    def arc_length(self) -> float:
        """Distance along the road [m]."""
        return self._vals[S.S]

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
        """|e_y| beyond which the car's body crosses a lane line [m] (:func:`neurodob.sim.termination.lane_limit_m`)."""
        if self._half_width_m is None:   # 0.6 ms (a kinematics pass over the geoms): once per plant, not per episode
            self._half_width_m = car_half_width_m(self.model)
        return lane_limit_m(self.plant.road.lane_width_m, self._half_width_m)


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
    preview_s : curvature preview horizon of ``curvature_preview`` [s of travel at the set speed].
    initial_offset_m, initial_heading_rad : amplitude of a uniform random initial e_y [m] and e_psi [rad].
    random_start : draw the start as the ``*_normalised`` tasks do (:data:`BENCHMARK_START`: e_y within
        +-0.2 m, e_psi within +-0.02 rad), so that repeated episodes of an otherwise deterministic task differ;
        a non-zero ``initial_offset_m`` or ``initial_heading_rad`` overrides that amplitude.
    normalised_action : actions in [-1, 1] (a fraction of the steering range) instead of the road-wheel
        angle [rad].
    longitudinal_control : a second action entry, the longitudinal acceleration command [m/s^2] (module doc).
    sensors : the sensor profile the observations come through: a built-in name (``ideal``, the default and
        the exact state; ``production``; ``degraded``), a YAML path, or a
        :class:`neurodob.sensing.SensorConfig` (read once, by :func:`neurodob.sensing.load_sensors`).
    preview_window_steps : N > 0 adds the observation ``curvature_window``, shape (N,): the road curvature
        [1/m] at the car and at the N - 1 points one control step of travel apart ahead of it, the window
        the ``preview`` controller reads (N = 30 for ``preview``, 20 for ``preview-dob``); 0 (default): none.
    random : seed or ``numpy.random.RandomState`` for the episode draws (gust seed, initial state, road,
        sensor noise).
    """

    def __init__(self, road_params: RoadGeneratorParams | None = None, preview_s: float = _DEFAULT_PREVIEW_S,
                 initial_offset_m: float = 0.0, initial_heading_rad: float = 0.0, random_start: bool = False,
                 normalised_action: bool = False, longitudinal_control: bool = False, sensors="ideal",
                 preview_window_steps: int = 0, random=None):
        if not (preview_s >= 0.0 and math.isfinite(preview_s)):
            raise InputError(f"preview_s = {preview_s!r}: must be >= 0")
        if not (initial_offset_m >= 0.0 and initial_heading_rad >= 0.0):
            raise InputError("initial_offset_m and initial_heading_rad are amplitudes: must be >= 0")
        if (isinstance(preview_window_steps, (bool, np.bool_))
                or not isinstance(preview_window_steps, (int, np.integer))
                or not 0 <= preview_window_steps <= MAX_PREVIEW_WINDOW_STEPS):
            raise InputError(f"preview_window_steps = {show_value(preview_window_steps)} is out of range; allowed "
                             f"an integer in [0, {MAX_PREVIEW_WINDOW_STEPS}] (control steps of curvature ahead)")
        if random_start:
            initial_offset_m = initial_offset_m or BENCHMARK_START["initial_offset_m"]
            initial_heading_rad = initial_heading_rad or BENCHMARK_START["initial_heading_rad"]
        self._road_params = road_params
        self._preview_s = preview_s
        self._offset = initial_offset_m
        self._heading = initial_heading_rad
        self.normalised_action = bool(normalised_action)
        self.longitudinal_control = bool(longitudinal_control)
        self.sensor_config = _load_sensor_profile(sensors)
        # None when the profile is ideal: the observation is then the exact state, with no per-step cost
        self._sensor_cfg = None if self.sensor_config.is_ideal else self.sensor_config
        self.sensors = None        # the episode's neurodob.sensing.Sensors (built at the first episode)
        self._sensors_plant = None
        self._sensed_step = -1     # the physics' step count the sensors last saw
        self._window_n = int(preview_window_steps)
        self._window_offsets_m = None
        self._road_s = self._road_curvature = None
        self._keys = OBS_KEYS + (("speed_set",) if self.longitudinal_control else ()) + (
            ("curvature_window",) if self._window_n else ())
        sizes = [1] * len(self._keys)
        if self._window_n:
            sizes[-1] = self._window_n
        ends = np.cumsum(sizes).tolist()
        self._slices = tuple(zip([0] + ends[:-1], ends))
        self._n_flat = ends[-1]
        self._plain = len(self._keys) == _N_KEYS   # the nine signals alone: one take, nine views
        self._lane_limit_m = math.inf
        self._seeded_plant = False   # set by the factories: the plant draws gusts from the episode seed
        self.episode_seed: int | None = None   # the seed the last episode drew (plant gusts, sensors)
        self.last_observation: np.ndarray | None = None   # the flat vector of the last get_observation
        super().__init__(random=random)

    # -- what the task is
    @property
    def observation_keys(self) -> tuple:
        """The observation names, in order (:data:`OBS_KEYS`, then ``speed_set``, ``curvature_window``)."""
        return self._keys

    @property
    def observation_size(self) -> int:
        """Length of the flat observation (:meth:`observation_vector`)."""
        return self._n_flat

    @property
    def deterministic(self) -> bool:
        """True when no episode depends on the seed: no road drawn per episode, a fixed start, no gusts and
        exact sensors. Every episode of such a task is then the same run (the seed is ignored), so one
        episode says all; ``random_start=True`` (or ``initial_offset_m``) makes it random."""
        return not (self._road_params is not None or self._offset or self._heading or self._seeded_plant
                    or self._sensor_cfg is not None)

    # -- episode
    def initialize_episode(self, physics: Physics) -> None:
        rng = self.random
        seed = int(rng.randint(2**31 - 1))
        self.episode_seed = seed
        if self._road_params is not None:
            physics.reload_road(generate_road(self._road_params, int(rng.randint(2**31 - 1))))
        e_y0 = rng.uniform(-self._offset, self._offset) if self._offset else 0.0
        e_psi0 = rng.uniform(-self._heading, self._heading) if self._heading else 0.0
        physics.reset_episode(seed, e_y0, e_psi0, self._preview_s)
        self._lane_limit_m = physics.lane_limit_m()
        if self._window_n:
            self._bind_window(physics.plant)
        if self._sensor_cfg is not None:
            self._start_sensors(physics, seed)
        super().initialize_episode(physics)  # dm_control: subclasses delegate after their own initialisation

    def _bind_window(self, plant: Plant) -> None:
        """The road's curvature grid and the window's offsets for ``curvature_window``."""
        road = plant.road
        self._road_s = np.ascontiguousarray(road.s_m, dtype=float)
        self._road_curvature = np.ascontiguousarray(road.curvature_1pm, dtype=float)
        # the preview controller's spacing at constant speed: one control step at the set speed
        self._window_offsets_m = (None if plant.speed_profile is not None else
                                  np.arange(self._window_n) * float(plant.cfg.speed.speed_mps
                                                                    * plant.control_timestep_s))

    def _start_sensors(self, physics: Physics, seed: int) -> None:
        """The episode's sensors, seeded from the episode seed (``SeedSequence(seed).spawn(1)[0]``)."""
        from neurodob.sensing import Sensors
        from neurodob.vehicle.bicycle import BicycleModel

        plant = physics.plant
        s = self.sensors
        if s is None or s.preview_m != physics.preview_m() or self._sensors_plant is not plant.cfg:
            self.sensors = s = Sensors(self._sensor_cfg, BicycleModel.from_plant(plant.cfg),
                                       plant.control_timestep_s, physics.preview_m())
            self._sensors_plant = plant.cfg
        s.reset(np.random.SeedSequence(seed).spawn(1)[0], physics.signals(), plant.tracker.curvature_ahead)
        self._sensed_step = -1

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
        a = np.asarray(action, dtype=np.float64)
        if self.longitudinal_control:
            if a.size != 2:
                raise InputError(f"action must hold a {self._action_what()} and an acceleration command "
                                 f"({'in [-1, 1]' if self.normalised_action else '[m/s^2]'}); got shape {a.shape}")
            u, acc = a.ravel().tolist()
            if not math.isfinite(acc):
                raise InputError(f"action: the acceleration command must be finite, got {acc!r}")
            lo, hi = ACCEL_RANGE_MPS2
            if self.normalised_action:
                acc = (1.0 if acc > 1.0 else (-1.0 if acc < -1.0 else acc))
                acc = acc * hi if acc >= 0.0 else -acc * lo
            physics.set_acceleration(hi if acc > hi else (lo if acc < lo else acc))
        else:
            if a.size != 1:
                raise InputError(f"action must hold one {self._action_what()}; got shape {a.shape}")
            u = a.item()
        if not math.isfinite(u):
            raise InputError(f"action ({self._action_what()}) must be finite, got {u!r}")
        lim = physics.plant.max_steer_rad
        if self.normalised_action:
            u = (1.0 if u > 1.0 else (-1.0 if u < -1.0 else u)) * lim
        physics.set_steering(lim if u > lim else (-lim if u < -lim else u))  # documented clip

    def _action_what(self) -> str:
        return "normalised steering command in [-1, 1]" if self.normalised_action else "road-wheel angle [rad]"

    # no observation_spec: dm_control infers it from an observation, which keeps environment_kwargs such
    # as flat_observation=True working (a Task's own spec would be returned as is, unflattened)

    def signals_seen(self, physics: Physics) -> np.ndarray:
        """The full :mod:`neurodob.signals` vector as the sensors report it (a fresh array): what a neurodob
        controller reads on this task (``physics.signals()``, the exact state, under ``ideal`` sensors)."""
        if self.sensors is None:
            return physics.signals()
        return self._sensed(physics).copy()

    def _sensed(self, physics: Physics) -> np.ndarray:
        """The sensors' vector for the physics' current step (stepped once per control step, however often
        the observation is asked for: dm_control also asks for one to infer the observation spec)."""
        n = physics._n_steps
        if n != self._sensed_step:
            self.sensors.step(physics._signals)
            self._sensed_step = n
        return self.sensors.out

    def observation_vector(self, physics: Physics, out: np.ndarray | None = None) -> np.ndarray:
        """The observation as one flat float64 vector in :attr:`observation_keys` order (a fresh array, or
        written into ``out``, shape (:attr:`observation_size`,)); :meth:`get_observation` holds views of it."""
        src = physics._signals if self.sensors is None else self._sensed(physics)
        if out is None:
            if self._plain:
                return src.take(_OBS_TAKE)
            out = np.empty(self._n_flat)
        src.take(_OBS_TAKE, out=out[:_N_KEYS])
        j = _N_KEYS
        if self.longitudinal_control:
            out[j] = physics.speed_set()
            j += 1
        if self._window_n:
            if self._road_s is None:   # asked before the first episode (dm_control's spec inference)
                self._bind_window(physics.plant)
            offsets = self._window_offsets_m
            if offsets is None:   # speed profile: spaced by the measured speed, as the scheduled controller
                v = float(src[S.SPEED])
                offsets = np.arange(self._window_n) * ((v if v > 0.0 else 0.0) * physics.plant.control_timestep_s)
            out[j:] = np.interp(float(src[S.S]) + offsets, self._road_s, self._road_curvature)
        return out

    def get_observation(self, physics: Physics):
        flat = self.observation_vector(physics)   # one fresh array per step, (1,) views into it
        self.last_observation = flat
        if self._plain:
            return collections.OrderedDict(zip(OBS_KEYS, flat[:, None]))
        return collections.OrderedDict(zip(self._keys, (flat[a:b] for a, b in self._slices)))

    def get_reward(self, physics: Physics) -> float:
        reason = physics.termination_reason
        if reason is Termination.DIVERGED:
            return 0.0
        v = physics._vals
        ey = v[S.E_Y] / _REWARD_E_Y_M          # reward(e_y, e_psi), inline
        ep = v[S.E_PSI] / _REWARD_E_PSI_RAD
        r = math.exp(-_LN10 * (ey * ey + ep * ep))
        if self.longitudinal_control:
            dv = (v[S.SPEED] - physics.speed_set()) / _REWARD_SPEED_MPS
            r *= math.exp(-_LN10 * dv * dv)
        return r

    def get_termination(self, physics: Physics):
        if physics.termination_reason is not None:
            return 0.0
        v = physics._vals
        e_y = v[S.E_Y]
        if left_lane(e_y, self._lane_limit_m):   # the precedence of neurodob.sim.termination
            physics.termination_reason = Termination.LEFT_LANE
            return 0.0
        if self.longitudinal_control and v[S.SPEED] < _MIN_SPEED_MPS:
            physics.termination_reason = Termination.STOPPED
            return 0.0
        if physics.plant.road_done:
            physics.termination_reason = Termination.END_OF_ROAD
            return 1.0
        return None


def _load_sensor_profile(sensors):
    """The task's ``sensors`` option as a :class:`neurodob.sensing.SensorConfig` (read once)."""
    from pathlib import Path

    from neurodob.sensing import SensorConfig, load_sensors

    if not isinstance(sensors, (str, Path, SensorConfig)):
        raise InputError(f"sensors must be a profile name (ideal, production, degraded), a YAML path or a "
                         f"SensorConfig, got {type(sensors).__name__} {show_value(sensors)}")
    return load_sensors(sensors)


# keyword arguments the task factories pass on to LaneKeeping through **task_kwargs (tasks.load checks them)
# (road_params is random_road's own: a fixed-road task must not start drawing roads)
TASK_PARAMETERS = tuple(n for n in inspect.signature(LaneKeeping.__init__).parameters
                        if n not in ("self", "random", "road_params"))

__all__ = ["SUITE", "Physics", "LaneKeeping", "OBS_KEYS", "TASK_PARAMETERS", "BENCHMARK_START", "reward",
           "car_half_width_m", "LOW_FRICTION_MU", "CROSSWIND", "RANDOM_ROAD", "MAX_PREVIEW_WINDOW_STEPS"]
