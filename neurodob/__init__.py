"""neurodob: a MuJoCo testbed for vehicle lateral control and the NeuroDOB reference implementation.

The public API is flat: every name below loads its module on first use, so `import neurodob` stays cheap
(it imports neither numpy nor MuJoCo).

* Car and road: `PlantConfig` (the car's parameters, a frozen dataclass) and `load_plant` (a profile name
  such as `"default"`, or a YAML file); `Plant` (the MuJoCo car on a road); `Road` and `load_road` (a
  built-in name such as `"map1"`, or a road YAML file).
* Controllers and drivers: `Controller` (`reset(road, seed)`, `step(obs) -> road-wheel angle [rad]`, with
  `obs` in the `neurodob.signals` layout) and `Driver` (a controller that a learner imitates: also
  `quiet()` and optionally `sync(applied_steer_rad)`), the base classes of plug-ins; `make_controller`
  (a built-in name, or a plug-in `FILE.py:Class` / `package.module:Class`); `load_driver` (a profile
  `"D0"` ... `"D9"`, a YAML file or a plug-in) and `make_driver` (that specification built for a plant).
* Runs: `rollout` (the lean closed-loop runner, no dm_control in the loop) returns a `Trajectory`;
  `trajectory_metrics` gives its e_y, e_psi and steering metrics; `Termination` is why a run or an episode
  ended (a ``str`` enum: ``off_road``, ``left_lane``, ...); `evaluate` is what `neurodob evaluate`
  runs (names or files in, the metrics dict out); `load_sensors` reads a sensor profile for
  `rollout(..., sensors=...)`.
* Tasks: `neurodob.tasks`, the dm_control suite (`neurodob.tasks.load("lane_keeping", "map2")`).

Examples
--------
>>> import neurodob
>>> cfg, road = neurodob.load_plant("default"), neurodob.load_road("map1")
>>> traj = neurodob.rollout(neurodob.make_controller("lqr-ff", plant=cfg), road=road, plant=cfg)
>>> rmse_m = neurodob.trajectory_metrics(traj)["rmse_e_y_m"]
"""

__version__ = "0.2.0"

# name -> the module that defines it, imported on first use (PEP 562)
_WHERE = {
    "Plant": "neurodob.vehicle.plant",
    "PlantConfig": "neurodob.vehicle.plant_config",
    "load_plant": "neurodob.vehicle.plant_config",
    "Road": "neurodob.road.geometry",
    "load_road": "neurodob.road.geometry",
    "Controller": "neurodob.interfaces",
    "Driver": "neurodob.interfaces",
    "make_controller": "neurodob.controllers.registry",
    "load_driver": "neurodob.controllers.driver",
    "make_driver": "neurodob.controllers.driver",
    "rollout": "neurodob.sim.rollout",
    "Trajectory": "neurodob.sim.rollout",
    "trajectory_metrics": "neurodob.sim.rollout",
    "Termination": "neurodob.sim.termination",
    "evaluate": "neurodob.commands.evaluate",
    "load_sensors": "neurodob.sensing",
}
_SUBMODULES = ("tasks",)

__all__ = sorted(_WHERE) + list(_SUBMODULES) + ["__version__"]


def __getattr__(name: str):
    import importlib

    if name in _WHERE:
        value = getattr(importlib.import_module(_WHERE[name]), name)
    elif name in _SUBMODULES:
        value = importlib.import_module(f"neurodob.{name}")
    else:
        raise AttributeError(f"module 'neurodob' has no attribute {name!r}")
    globals()[name] = value
    return value


def __dir__():
    return sorted(set(globals()) | set(__all__))
