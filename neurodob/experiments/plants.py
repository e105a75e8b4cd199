"""The one plant cache of the experiments (sweeps, the reproduction, the bench): a process reuses a built
:class:`~neurodob.vehicle.plant.Plant` for the same (configuration, road) instead of compiling a new
model (~0.5 s each); :func:`neurodob.sim.rollout.rollout` resets a plant fully, so reuse changes no
number (``tests/test_plant.py`` checks a reused plant against a fresh one)."""
from __future__ import annotations

from collections import OrderedDict
from typing import TYPE_CHECKING

if TYPE_CHECKING:  # light at import: the plant (numba, MuJoCo) loads on first use
    from neurodob.road.geometry import Road
    from neurodob.vehicle.plant_config import PlantConfig

MAX_PLANTS = 8  # per process; least recently used goes first

_CACHE: "OrderedDict[tuple, object]" = OrderedDict()


def plant_key(cfg: "PlantConfig", road: "Road") -> tuple:
    """The cache's key: the config and the road's spec (equal roads share a plant)."""
    return (cfg, road.spec)


def plant_for(cfg: "PlantConfig", road: "Road"):
    """The cached :class:`Plant` for ``cfg`` on ``road`` (built on first use; keyed by :func:`plant_key`).

    A process pool forked after this process built a plant inherits it (each worker its own copy): the
    sweeps' process executor builds the plants of a sweep here before the fork
    (:func:`neurodob.experiments.sweep.runs.warm_plants`)."""
    key = plant_key(cfg, road)
    plant = _CACHE.get(key)
    if plant is None:
        from neurodob.vehicle.plant import Plant

        while len(_CACHE) >= MAX_PLANTS:
            _CACHE.popitem(last=False)
        plant = _CACHE[key] = Plant(cfg, road=road)
    else:
        _CACHE.move_to_end(key)
    return plant


_KERNELS_WARM = False


def warm_kernels(jobs=()) -> None:
    """Import and compile, in this process, what a plant's first run imports, compiles or loads (once per
    process): MuJoCo, numba and the vehicle modules, the physics substep loop (the plane-contact loop calls
    libmujoco through ctypes globals and numba cannot cache it on disk: about 0.7 s a process), the tyre and
    step kernels and the closed-loop kernel (from numba's disk cache), by building a car of the default profile
    on map2 and running one control step of LQR on it. A process pool forked afterwards inherits them
    (:func:`neurodob.experiments.parallel.parallel_map`'s default ``warm``): its workers started their first
    plant after ~1.3 s of this, now after none. ``jobs`` is ignored (the pool's ``warm`` signature)."""
    global _KERNELS_WARM
    if _KERNELS_WARM:
        return
    from neurodob.controllers import make_controller
    from neurodob.sim.rollout import rollout
    from neurodob.road.geometry import load_road
    from neurodob.vehicle.plant import Plant
    from neurodob.vehicle.plant_config import load_plant

    cfg = load_plant("default")
    plant = Plant(cfg, road=load_road("map2"))   # a road: the kernels' types of every run on one
    rollout(make_controller("lqr", plant=cfg), plant=plant, duration_s=plant.control_timestep_s, seed=0,
            record_qpos=False)
    _KERNELS_WARM = True


def clear_plant_cache() -> None:
    """Forget the plants this process built (a fresh sweep, or a timed one, builds its own)."""
    _CACHE.clear()


def cached_plants() -> int:
    """How many plants the cache holds."""
    return len(_CACHE)
