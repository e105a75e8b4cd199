"""The flat public API of ``neurodob/__init__.py``: every name resolves, is listed and documented, and
``import neurodob`` alone loads none of the heavy modules (MuJoCo, torch, numba, numpy)."""
from __future__ import annotations

import inspect
import subprocess
import sys
import types

import pytest

import neurodob

API = ["Plant", "PlantConfig", "load_plant", "Road", "load_road", "Controller", "Driver", "make_controller",
       "make_driver", "load_driver", "rollout", "evaluate", "Trajectory", "trajectory_metrics", "Termination", "load_sensors",
       "tasks"]


@pytest.mark.parametrize("name", API)
def test_every_public_name_resolves_and_is_documented(name):
    value = getattr(neurodob, name)
    assert name in neurodob.__all__ and name in dir(neurodob)
    assert inspect.getdoc(value), f"neurodob.{name} has no docstring"
    if name == "tasks":
        assert isinstance(value, types.ModuleType) and value.__name__ == "neurodob.tasks"
    else:
        assert value.__name__ == name


def test_the_api_is_the_deep_objects_themselves():
    from neurodob.interfaces import Controller
    from neurodob.road.geometry import load_road
    from neurodob.sim.rollout import rollout

    assert neurodob.Controller is Controller and neurodob.load_road is load_road and neurodob.rollout is rollout


def test_an_unknown_name_is_an_attribute_error():
    with pytest.raises(AttributeError, match="no attribute 'Stanley'"):
        neurodob.Stanley  # noqa: B018
    assert not hasattr(neurodob, "experiments_are_not_api")


def test_import_neurodob_is_cheap():
    code = ("import sys, neurodob; heavy = [m for m in ('numpy', 'mujoco', 'torch', 'numba', 'dm_control') "
            "if m in sys.modules]; print(heavy); print(neurodob.__version__)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.split()
    assert out[0] == "[]", out
    assert out[1].count(".") == 2


def test_a_controller_drives_a_dm_control_episode_in_three_lines():
    """The README's dm_control quickstart, shortened to 2 s of simulated time."""
    env = neurodob.tasks.load("lane_keeping", "map2", task_kwargs={"random": 0, "time_limit": 2.0})
    controller = neurodob.make_controller("lqr-ff", plant=env.physics.plant.cfg)
    result = neurodob.tasks.run_episode(env, controller)
    assert result["steps"] == 200 and result["termination"] == "time_limit"
    assert 0.0 < result["rmse_e_y_m"] < 0.05 and result["return"] > 0.0


def test_a_plug_in_controller_through_the_api(tmp_path):
    """A Controller subclass of one's own runs through ``neurodob.rollout`` like a built-in one."""

    class Half(neurodob.Controller):
        name = "half-lqr-ff"

        def __init__(self, cfg):
            self.base = neurodob.make_controller("lqr-ff", plant=cfg)

        def reset(self, road=None, seed=None):
            self.base.reset(road, seed)

        def step(self, obs):
            return self.base.step(obs)

    cfg, road = neurodob.load_plant("default"), neurodob.load_road("map2")
    traj = neurodob.rollout(Half(cfg), road=road, plant=cfg, duration_s=1.0)
    assert isinstance(traj, neurodob.Trajectory) and len(traj) == 100
    assert neurodob.trajectory_metrics(traj)["rmse_e_y_m"] < 0.05
