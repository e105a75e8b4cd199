"""Why a run or an episode ended, and the one rule for each way of leaving: the lane, and the road.

Every producer of an end reason uses :class:`Termination`; every lane departure is decided by :func:`left_lane`
against :func:`lane_limit_m`, and every road departure by the same test against :func:`road_limit_m`: the lean
runner (:func:`neurodob.sim.rollout.rollout`), its compiled loop (:mod:`neurodob.sim.kernel`, which compiles
:func:`left_lane` itself), the dm_control task (``LaneKeeping.get_termination``), the Gym adapter and the vector env.

The two events:

* **leaving the lane** (a lane departure): the car's body crosses a lane line,
  ``|e_y| > lane_width / 2 - car half width`` [m] (:func:`lane_limit_m`; the half width is the widest visual geom
  of the car's body, :func:`car_half_width_m`: 0.85 m for the shipped car, so 0.9 m on a 3.5 m lane). A task
  episode ends there (:attr:`Termination.LEFT_LANE`, discount 0: an RL agent's failure), and so does a lean run
  with ``rollout(..., end_at_lane_departure=True)``.
* **leaving the road**: the car's centre is two lane widths from its lane's centre (:func:`road_limit_m`, 7 m on
  a 3.5 m lane: past the neighbouring lane). A lean run ends there by default (:attr:`Termination.OFF_ROAD`): an
  evaluation measures a controller, or a human driver, that crosses a lane line and comes back -- human drivers
  cut curves across the line -- and counts its lane departures (``trajectory_metrics``: ``lane_departures``,
  ``time_out_of_lane_s``) instead of stopping.

Both are checked on the state after every control step; a car on open ground (no road) never leaves either.
Precedence within one step: the departure, then :attr:`Termination.STOPPED` (tasks with longitudinal control),
then :attr:`Termination.END_OF_ROAD`. :attr:`Termination.TIME_LIMIT` is the run's or the episode's length reached
without any of them (on the task, the time limit's last step ends with it, as dm_control decides).
:attr:`Termination.DIVERGED` ends a task episode whose physics diverged (the task's ``physics.termination_detail``
says how); the lean runner raises :class:`~neurodob.vehicle.plant.PlantDivergence` instead.

:class:`Termination` is a ``str`` enum: a member equals its value (``Termination.LEFT_LANE == "left_lane"``),
prints as it (``f"{reason}"`` is ``left_lane``) and is written to JSON as that string.
"""
from __future__ import annotations

import enum
import math
import weakref

__all__ = ["Termination", "ENDED_EARLY", "left_lane", "lane_departures", "lane_limit_m", "road_limit_m", "car_half_width_m",
           "plant_lane_limit_m", "plant_road_limit_m"]


class Termination(str, enum.Enum):
    """Why a run (``Trajectory.info["termination"]``) or a task episode (``physics.termination_reason``,
    ``run_episode(...)["termination"]``) ended."""

    TIME_LIMIT = "time_limit"     # the run's duration or the episode's time limit was reached (discount 1)
    END_OF_ROAD = "end_of_road"   # the car reached the end of the road (discount 1)
    LEFT_LANE = "left_lane"       # the car's body crossed a lane line: left_lane(e_y, lane_limit_m) (discount 0)
    OFF_ROAD = "off_road"         # a lean run: the car's centre two lane widths out, left_lane(e_y, road_limit_m)
    STOPPED = "stopped"           # a task with longitudinal control: V_x below 1 m/s (discount 0)
    DIVERGED = "diverged"         # a task's physics diverged (discount 0; physics.termination_detail says how)

    # the value, not "Termination.LEFT_LANE", in str(), f-strings and %-formatting on every Python version
    __str__ = str.__str__
    __format__ = str.__format__


# the reasons a run ended before its time: the car failed (everything but the time limit and the road's end)
ENDED_EARLY = frozenset({Termination.LEFT_LANE, Termination.OFF_ROAD, Termination.STOPPED, Termination.DIVERGED})


def left_lane(e_y_m: float, limit_m: float) -> bool:
    """True when the car has left its lane: ``|e_y_m| > limit_m`` (both [m]; ``limit_m`` from
    :func:`lane_limit_m`). The one test; :mod:`neurodob.sim.kernel` compiles this function."""
    return abs(e_y_m) > limit_m


def lane_departures(e_y_m, limit_m: float, dt_s: float, ended_at_lane_line: bool = False) -> dict:
    """``lane_departures``: how many times ``|e_y_m|`` went beyond ``limit_m`` [m] (each excursion counts once; a
    run that ended at the lane line, ``ended_at_lane_line``, logged no state beyond it and counts that one too);
    ``time_out_of_lane_s``: how long it stayed beyond [s] (``dt_s`` per logged state)."""
    import numpy as np

    out = np.abs(np.asarray(e_y_m)) > limit_m
    starts = int(out[0]) + int(np.count_nonzero(out[1:] & ~out[:-1])) if len(out) else 0
    return {"lane_departures": starts + int(ended_at_lane_line), "time_out_of_lane_s": float(np.count_nonzero(out) * dt_s)}


def lane_limit_m(lane_width_m: float, half_width_m: float) -> float:
    """|e_y| [m] beyond which the car's body crosses a lane line: ``lane_width_m / 2 - half_width_m``
    (``half_width_m``: :func:`car_half_width_m` of the car's model)."""
    return 0.5 * lane_width_m - half_width_m


def road_limit_m(lane_width_m: float) -> float:
    """|e_y| [m] beyond which the car has left the road: two lane widths from its lane's centre (the car's centre
    past the neighbouring lane)."""
    return 2.0 * lane_width_m


def car_half_width_m(model) -> float:
    """Half width of the car's visible body [m]: the largest lateral extent of its visual geoms
    (group 2; the collision spheres are proxies) from the chassis centreline, car straight.
    0.85 m for the shipped car (the body box). ``model``: a ``mujoco.MjModel`` or dm_control's wrapper."""
    import mujoco as mj
    import numpy as np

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


_HALF_WIDTHS: "weakref.WeakKeyDictionary" = weakref.WeakKeyDictionary()   # Plant -> car_half_width_m (0.6 ms each)


def plant_lane_limit_m(plant) -> float:
    """:func:`lane_limit_m` of a :class:`~neurodob.vehicle.plant.Plant` on its road [m] (the car's half width
    measured once per plant); ``math.inf`` on open ground (no road: no lane to leave)."""
    if plant.road is None:
        return math.inf
    half = _HALF_WIDTHS.get(plant)
    if half is None:
        half = _HALF_WIDTHS[plant] = car_half_width_m(plant.model)
    return lane_limit_m(plant.road.lane_width_m, half)


def plant_road_limit_m(plant) -> float:
    """:func:`road_limit_m` of a :class:`~neurodob.vehicle.plant.Plant`'s road [m]; ``math.inf`` on open ground."""
    return math.inf if plant.road is None else road_limit_m(plant.road.lane_width_m)
