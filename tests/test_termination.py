"""One definition of leaving the lane (neurodob.sim.termination): the lean runner, its compiled loop, the
dm_control task and the vector env end the same car's run at the same step, with the same typed reason."""
from __future__ import annotations

import json
import math

import numpy as np
import pytest

from neurodob import tasks
from neurodob.controllers import make_controller
from neurodob.road.geometry import load_road
from neurodob.sim.rollout import rollout
from neurodob.sim.termination import (ENDED_EARLY, Termination, car_half_width_m, lane_limit_m, left_lane,
                                      plant_lane_limit_m)
from neurodob.signals import E_Y
from neurodob.vehicle.plant import Plant
from neurodob.vehicle.plant_config import load_plant


def unstable_lqr(cfg):
    """An LQR with positive feedback on e_y (its own class still: the run compiles): the car drifts out."""
    c = make_controller("lqr", plant=cfg)
    c._k1 = -c._k1
    return c


def test_the_reasons_are_one_typed_set_that_reads_and_writes_as_strings():
    assert [t.value for t in Termination] == ["time_limit", "end_of_road", "left_lane", "off_road", "stopped", "diverged"]
    assert Termination.LEFT_LANE == "left_lane" and Termination("left_lane") is Termination.LEFT_LANE
    assert f"{Termination.LEFT_LANE}" == str(Termination.LEFT_LANE) == "%s" % Termination.LEFT_LANE == "left_lane"
    assert json.dumps({"termination": Termination.END_OF_ROAD}) == '{"termination": "end_of_road"}'
    assert ENDED_EARLY == {"left_lane", "off_road", "stopped", "diverged"}
    with pytest.raises(ValueError):
        Termination("left_road")


def test_the_lane_limit_is_the_lane_half_width_less_the_car_half_width():
    road = load_road("map2")
    plant = Plant(load_plant("default"), road)
    assert car_half_width_m(plant.model) == pytest.approx(0.85)   # the shipped car's body box
    assert plant_lane_limit_m(plant) == lane_limit_m(road.lane_width_m, car_half_width_m(plant.model))
    assert plant_lane_limit_m(plant) == pytest.approx(3.5 / 2 - 0.85)
    assert plant_lane_limit_m(Plant(load_plant("default"), None)) == math.inf   # open ground: no lane to leave
    assert left_lane(0.91, 0.9) and left_lane(-0.91, 0.9) and not left_lane(0.9, 0.9) and not left_lane(-0.2, 0.9)


def test_runner_kernel_task_and_vector_env_leave_the_lane_at_the_same_step():
    cfg = load_plant("default")
    road = load_road("map2")
    plant = Plant(cfg, road)
    limit = plant_lane_limit_m(plant)
    py = rollout(unstable_lqr(cfg), plant=plant, kernel=False, duration_s=20.0, seed=0, end_at_lane_departure=True)
    assert py.info["termination"] is Termination.LEFT_LANE and py.info["step_kernel"] == "python"
    assert abs(plant.observation()[E_Y]) > limit          # the state after the last step is out of the lane
    assert np.max(np.abs(py.e_y_m)) <= limit              # every logged (earlier) state was in it
    n = len(py)
    assert 50 < n < 2000                                  # well before the 20 s: the car drifts out
    compiled = rollout(unstable_lqr(cfg), plant=plant, kernel=True, duration_s=20.0, seed=0, end_at_lane_departure=True)
    assert compiled.info["step_kernel"] == "compiled"
    assert compiled.info["termination"] is Termination.LEFT_LANE and len(compiled) == n
    assert np.array_equal(compiled.e_y_m, py.e_y_m)

    env = tasks.load("lane_keeping", "map2", task_kwargs={"random": 0, "time_limit": 20.0})
    assert env.physics.lane_limit_m() == limit
    res = tasks.run_episode(env, unstable_lqr(cfg), seed=0)
    assert res["termination"] is Termination.LEFT_LANE and res["steps"] == n
    assert res["lane_departures"] == 1 and res["discount"] == 0.0
    assert env.physics.lateral_error() == plant.observation()[E_Y]   # the same state as the lean runner's

    from neurodob.tasks.vector_env import LaneKeepingVectorEnv

    vec = LaneKeepingVectorEnv("map2", num_envs=1, task_kwargs={"time_limit": 20.0})
    vec.reset(seed=0)
    policy = vec.controller_policy([unstable_lqr(cfg)])
    for k in range(1, 2000):
        _, _, term, trunc = vec.step_arrays(policy())
        if term[0] or trunc[0]:
            break
    assert term[0] and k == n and vec.termination_reasons()[0] == Termination.LEFT_LANE


@pytest.mark.parametrize("kernel", [False, True])
def test_a_lean_run_goes_on_across_the_lane_line_and_ends_off_the_road(kernel):
    """By default an evaluation run is not a task episode: a car that crosses the lane line (human drivers cut
    curves across it) goes on, its departures counted, until it is two lane widths out."""
    from neurodob.sim.rollout import trajectory_metrics
    from neurodob.sim.termination import road_limit_m

    cfg = load_plant("default")
    road = load_road("map2")
    plant = Plant(cfg, road)
    lane = rollout(unstable_lqr(cfg), plant=plant, kernel=kernel, duration_s=20.0, seed=0, end_at_lane_departure=True)
    run = rollout(unstable_lqr(cfg), plant=plant, kernel=kernel, duration_s=20.0, seed=0)
    assert run.info["termination"] is Termination.OFF_ROAD and len(run) > len(lane)
    assert np.array_equal(run.e_y_m[:len(lane)], lane.e_y_m)          # the same run up to the lane line
    assert abs(plant.observation()[E_Y]) > road_limit_m(road.lane_width_m) == 7.0
    assert np.max(np.abs(run.e_y_m)) <= 7.0
    m, ml = trajectory_metrics(run), trajectory_metrics(lane)
    assert ml["lane_departures"] == 1 and ml["time_out_of_lane_s"] == 0.0   # ended at the line: that departure
    limit = plant_lane_limit_m(plant)
    assert m["lane_departures"] == 1
    assert m["time_out_of_lane_s"] > 0.0
    assert m["time_out_of_lane_s"] == pytest.approx(np.count_nonzero(np.abs(run.e_y_m) > limit) * 0.01)
