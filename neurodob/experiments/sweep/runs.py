"""Runs: :class:`RunSpec` (one point of the cross product, with a content-hashed id), :func:`expand`, :func:`validate` and :func:`run_one`."""
from __future__ import annotations

import dataclasses
import hashlib
import itertools
import json
import math
import os
import time
import traceback
from dataclasses import dataclass
from pathlib import Path

from neurodob.errors import ConfigError, NeurodobError
from neurodob.vehicle.plant_config import KMH
from neurodob.experiments.plants import clear_plant_cache, plant_for as _plant_for  # the experiments' one cache
from neurodob.experiments.sweep.config import _TIMING_KEYS, SweepConfig


@dataclass(frozen=True)
class RunSpec:
    """Everything one run depends on (picklable, JSON-able); ``run_id`` is a hash of it."""

    road: str
    controller: str          # label
    controller_name: str     # make_controller name
    model: str | None
    options_json: str        # controller options as canonical JSON ("{}" for none)
    driver: str | None
    shadow_driver: bool
    speed_kmh: float
    friction: float | None
    plant: str
    seed: int
    duration_s: float | None
    inputs_sha256: str = ""  # digest of the files behind road, plant, driver and model (see expand)
    # mismatch between design and plant (the robustness suite): dotted PlantConfig overrides applied to
    # the plant only, and the speed the controllers are designed for (None: the run's speed, i.e.
    # a controller scheduled on speed)
    plant_overrides_json: str = "{}"
    design_speed_kmh: float | None = None
    sensors: str | None = None  # sensor profile name or file the controllers read through (None: the truth)

    @property
    def run_id(self) -> str:
        """First 16 hex digits of the SHA-256 of the spec's canonical JSON. The spec holds a digest of
        its input files, so editing a road, plant, driver or model file (or retraining a model into
        the same path) gives new ids: stale results are never taken as done. Fields added later are
        hashed only when they differ from their defaults, so older results keep their ids."""
        d = dataclasses.asdict(self)
        for f in _LATER_FIELDS:
            if d[f.name] == f.default:
                del d[f.name]
        text = json.dumps(d, sort_keys=True, separators=(",", ":"))
        return hashlib.sha256(text.encode()).hexdigest()[:16]

    @property
    def cost_hint(self) -> float | None:
        """Simulated seconds of this run (its ``duration_s``, else its road's length at its speed): what the
        process pool orders its jobs by, costliest first (:func:`neurodob.experiments.parallel.costliest_first`);
        None when the road cannot be read (the run itself then reports why)."""
        if self.duration_s is not None:
            return float(self.duration_s)
        length = _road_length_m(self.road)
        return None if length is None else length / (self.speed_kmh * KMH)


_LATER_FIELDS = tuple(f for f in dataclasses.fields(RunSpec) if f.name in ("plant_overrides_json", "design_speed_kmh",
                                                                                  "sensors"))


_ROAD_LENGTHS: dict = {}  # road name or file -> length [m], per process


def _road_length_m(road: str) -> float | None:
    if road not in _ROAD_LENGTHS:
        from neurodob.road.geometry import load_road

        try:
            _ROAD_LENGTHS[road] = load_road(road).length_m
        except NeurodobError:
            _ROAD_LENGTHS[road] = None
    return _ROAD_LENGTHS[road]


_DIGESTS: dict = {}  # (path, mtime, size) -> sha256, per process


def _file_digest(path: Path) -> str:
    key = (str(path), path.stat().st_mtime_ns, path.stat().st_size)
    if key not in _DIGESTS:
        _DIGESTS[key] = hashlib.sha256(path.read_bytes()).hexdigest()
    return _DIGESTS[key]


def plugin_file(entry: str, base_dir=None) -> Path | None:
    """The Python file behind plug-in ``entry`` (``FILE.py:Class`` relative to ``base_dir`` or the working
    directory, or ``package.module:Class`` found on the Python path), or None when it has none."""
    where = entry.rpartition(":")[0]
    if where.endswith(".py"):
        p = Path(where)
        return p if p.is_absolute() or base_dir is None else Path(base_dir) / p
    import importlib.util

    try:
        spec = importlib.util.find_spec(where)
    except (ImportError, ValueError):
        return None
    origin = getattr(spec, "origin", None) if spec is not None else None
    return Path(origin) if origin and origin.endswith(".py") else None


def _driver_files(driver: str) -> list:
    """The files a driver specification reads: its YAML (and the plug-in file a ``model: plugin`` YAML names),
    or a plug-in entry's file."""
    from neurodob.config import resolve_named_file
    from neurodob.controllers.driver import DRIVER_DIR, PluginDriverConfig, load_driver
    from neurodob.plugins import is_entry

    if is_entry(driver) and not driver.endswith((".yaml", ".yml")):
        return [f for f in (plugin_file(driver),) if f is not None]
    files = [resolve_named_file(driver, DRIVER_DIR, "driver")]
    spec = load_driver(driver)
    if isinstance(spec, PluginDriverConfig):
        f = plugin_file(spec.entry, spec.base_dir or None)
        if f is not None:
            files.append(f)
    return files


def _input_digest(road: str, plant: str, driver: str | None, model: str | None, controller: str | None = None,
                  sensors: str | None = None) -> str:
    """SHA-256 over the contents of the files a run reads (built-in profiles included; a plug-in controller's
    or driver's Python file too, so editing it gives new run ids)."""
    from neurodob.config import resolve_named_file
    from neurodob.plugins import is_entry
    from neurodob.vehicle.plant_config import PLANT_DIR
    from neurodob.road.geometry import ROAD_DIR

    h = hashlib.sha256()
    parts = [("road", resolve_named_file(road, ROAD_DIR, "road")), ("plant", resolve_named_file(plant, PLANT_DIR, "plant"))]
    if driver is not None:
        parts += [("driver", f) for f in _driver_files(driver)]
    if model is not None:
        parts.append(("model", Path(model)))
    if controller is not None and is_entry(controller):
        f = plugin_file(controller)
        if f is not None:
            parts.append(("controller", f))
    if sensors is not None:
        from neurodob.sensing.config import SENSOR_DIR

        parts.append(("sensors", resolve_named_file(sensors, SENSOR_DIR, "sensor profile")))
    for name, path in parts:
        h.update(f"{name}:{_file_digest(Path(path))};".encode())
    return h.hexdigest()


MAX_SWEEP_RUNS = 100_000   # a sweep's plan at most (a million runs took over 60 s to plan, before any output)


def _check_size(cfg: SweepConfig) -> None:
    if cfg.n_runs > MAX_SWEEP_RUNS:   # counted from the axes' lengths, before anything is built
        raise ConfigError(f"the sweep expands to {cfg.n_runs} runs; allowed at most {MAX_SWEEP_RUNS} "
                          "(split it into several sweeps)", subject="config")


def expand(cfg: SweepConfig) -> list[RunSpec]:
    """The runs of ``cfg`` in a fixed order (roads outermost, seeds innermost); call :func:`validate`
    first (the input files must exist). More than :data:`MAX_SWEEP_RUNS` runs is one ConfigError line."""
    _check_size(cfg)
    out = []
    drivers = cfg.drivers or (None,)
    digests: dict = {}
    for road, driver, ctrl, v, mu, plant, seed, sens in itertools.product(
            cfg.roads, drivers, cfg.controllers, cfg.speeds_kmh, cfg.frictions, cfg.plants, cfg.seeds, cfg.sensors):
        out.append(RunSpec(road=road, controller=ctrl.label, controller_name=ctrl.name, model=ctrl.model,
                           options_json=json.dumps(ctrl.options or {}, sort_keys=True),
                           driver=driver, shadow_driver=bool(cfg.shadow_driver and driver is not None),
                           speed_kmh=float(v), friction=None if mu is None else float(mu), plant=plant,
                           seed=int(seed), duration_s=cfg.duration_s, sensors=sens,
                           inputs_sha256=digests.setdefault(
                               (road, plant, driver, ctrl.model, ctrl.name, sens),
                               _input_digest(road, plant, driver, ctrl.model, ctrl.name, sens))))
    return out


def validate(cfg: SweepConfig) -> None:
    """Resolve every road, driver, plant, sensor profile, controller (plug-ins included) and model once; raise
    :class:`ConfigError` naming the first that does not, before any run starts (a plan of more than
    :data:`MAX_SWEEP_RUNS` runs first of all, before any input is read)."""
    from neurodob.controllers import controller_names, load_driver, make_controller
    from neurodob.plugins import is_entry
    from neurodob.sensing.config import load_sensors
    from neurodob.vehicle.plant_config import load_plant
    from neurodob.road.geometry import load_road

    _check_size(cfg)
    for i, r in enumerate(cfg.roads):
        try:
            load_road(r)
        except NeurodobError as exc:
            raise ConfigError(str(exc), field=f"roads[{i}]") from None
    drivers = []
    for i, d in enumerate(cfg.drivers):
        try:
            drivers.append(load_driver(d))
        except NeurodobError as exc:
            raise ConfigError(str(exc), field=f"drivers[{i}]") from None
    for i, x in enumerate(cfg.sensors):
        if x is None:
            continue
        try:
            load_sensors(x)
        except NeurodobError as exc:
            raise ConfigError(str(exc), field=f"sensors[{i}]") from None
    plants = []
    for i, p in enumerate(cfg.plants):
        try:
            plants.append(load_plant(p))
        except NeurodobError as exc:
            raise ConfigError(str(exc), field=f"plants[{i}]") from None
    for i, v in enumerate(cfg.speeds_kmh):  # the plant's own range check at this speed
        try:
            plants[0].replace(**{"speed.speed_mps": v * KMH})
        except NeurodobError as exc:
            raise ConfigError(str(exc), field=f"speeds_kmh[{i}]") from None
    names = controller_names()
    for i, c in enumerate(cfg.controllers):
        where = f"controllers[{i}]"
        if c.name not in names and not is_entry(c.name):
            raise ConfigError(f"; allowed one of {', '.join(names)} or a plug-in FILE.py:Class / "
                              "package.module:Class", field=f"{where}.name", value=c.name)
        if c.model is not None and not _is_file(c.model):
            raise ConfigError(f"{c.model}: no such file", field=f"{where}.model")
        try:
            ctrl_drivers = drivers if c.name == "driver" and drivers else [None]  # each driver builds
            for drv in ctrl_drivers:
                make_controller(c.name, plant=plants[0], driver=drv, model=c.model, **(c.options or {}))
        except (NeurodobError, OSError, KeyError, RuntimeError) as exc:
            msg = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
            raise ConfigError(msg, field=f"{where} ({c.label})") from None


def _is_file(path: str) -> bool:
    try:
        return Path(path).is_file()
    except (OSError, ValueError):
        return False


def _resolve(spec: RunSpec):
    """The spec's names resolved once into objects: (design config, plant config, road, driver, sensors)."""
    from neurodob.controllers import load_driver
    from neurodob.vehicle.plant_config import load_plant
    from neurodob.road.geometry import Road, load_road
    from neurodob.sensing.config import load_sensors

    base = load_plant(spec.plant)
    design_kmh = spec.speed_kmh if spec.design_speed_kmh is None else spec.design_speed_kmh
    cfg = base.replace(**{"speed.speed_mps": design_kmh * KMH})         # what the controllers design for
    plant_cfg = base.replace(**{"speed.speed_mps": spec.speed_kmh * KMH, **json.loads(spec.plant_overrides_json)})
    road = load_road(spec.road)
    if spec.friction is not None:
        road = Road(road.spec.with_friction(spec.friction, name=road.name))
    driver = None if spec.driver is None else load_driver(spec.driver)
    sensors = None if spec.sensors is None else load_sensors(spec.sensors)
    return cfg, plant_cfg, road, driver, sensors


def warm_plants(specs) -> int:
    """Build, in this process, the plants ``specs`` will run on (at most the cache's size,
    :data:`neurodob.experiments.plants.MAX_PLANTS`, in the order of the specs) and load the compiled closed
    loop by one control step on the first: a process pool forked afterwards inherits them, so its
    workers neither build a plant nor compile a kernel (the process executor calls it before the fork).
    A spec that does not resolve or build is left to its run, which records why. Returns the plants built."""
    from neurodob.experiments.plants import MAX_PLANTS, cached_plants, plant_key, warm_kernels

    warm_kernels()
    keys, built = set(), 0
    for spec in specs:
        if len(keys) >= MAX_PLANTS:
            break
        try:
            cfg, plant_cfg, road, _, _ = _resolve(spec)
            key = plant_key(plant_cfg, road)
            if key in keys:
                continue
            keys.add(key)
            before = cached_plants()
            plant = _plant_for(plant_cfg, road)
            if cached_plants() > before:
                built += 1
            if len(keys) == 1:
                _warm_kernel(spec, cfg, plant)
        except (NeurodobError, OSError, ValueError, KeyError, RuntimeError):
            continue   # the run itself fails the same way and records it
    return built


def _warm_kernel(spec: RunSpec, cfg, plant) -> None:
    """One control step of ``spec``'s controller on ``plant`` (compiles or loads the closed-loop kernel here)."""
    from neurodob.controllers import make_controller
    from neurodob.plugins import is_entry
    from neurodob.sim.rollout import rollout

    if spec.controller_name == "driver" or is_entry(spec.controller_name):
        return   # a driver needs its driver, a plug-in runs in Python: nothing to load (and no user code here)
    ctrl = make_controller(spec.controller_name, plant=cfg, model=spec.model, **json.loads(spec.options_json))
    rollout(ctrl, plant=plant, duration_s=plant.control_timestep_s, seed=spec.seed, record_qpos=False)


def run_one(spec: RunSpec) -> dict:
    """Run ``spec`` and return its result record (never raises for a failing run: ``status: error``)."""
    t0, c0 = time.perf_counter(), time.process_time()
    rec = {"run_id": spec.run_id, "spec": dataclasses.asdict(spec)}
    try:
        from neurodob.controllers import make_controller
        from neurodob.sim.rollout import rollout, trajectory_metrics

        # the spec's names resolved once, here; everything below takes the objects
        cfg, plant_cfg, road, driver, sensors = _resolve(spec)
        plant = _plant_for(plant_cfg, road)
        ctrl = make_controller(spec.controller_name, plant=cfg, driver=driver, model=spec.model,
                               **json.loads(spec.options_json))
        shadow = {}
        if spec.shadow_driver and driver is not None and spec.controller_name != "driver":
            shadow["driver"] = make_controller("driver", plant=cfg, driver=driver)
        traj = rollout(ctrl, plant=plant, duration_s=spec.duration_s, seed=spec.seed, shadow=shadow,
                       record_qpos=False, sensors=sensors)
        metrics = trajectory_metrics(traj)
        if sensors is not None:
            from neurodob.sensing import sensing_metrics

            metrics.update(sensing_metrics(traj))
        # lane_departures and time_out_of_lane_s come with trajectory_metrics (neurodob.sim.termination)
        timing = {k: metrics.pop(k) for k in _TIMING_KEYS if k in metrics}
        timing["rollout_wall_s"] = traj.info.get("wall_time_s")
        rec.update(status="ok", metrics=_jsonable(metrics))
    except Exception as exc:  # a broken run is recorded, not fatal to the sweep
        timing = {}
        rec.update(status="error", error=f"{type(exc).__name__}: {exc}",
                   traceback=traceback.format_exc(limit=6))
    timing["wall_s"] = time.perf_counter() - t0
    timing["cpu_s"] = time.process_time() - c0
    timing["pid"] = os.getpid()
    rec["timing"] = _jsonable(timing)
    return rec


def _jsonable(d: dict) -> dict:
    out = {}
    for k, v in d.items():
        if hasattr(v, "item"):
            v = v.item()
        if isinstance(v, float) and not math.isfinite(v):
            v = None if math.isnan(v) else (1e308 if v > 0 else -1e308)
        out[k] = v
    return out
