"""What every section shares: the clock and the timed block, the spread of repetitions, the typed results
(:class:`Section`, :class:`BenchResult`), the context the sections pass on, the targets and the section names."""
from __future__ import annotations

import gc
import math
import os
import platform
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np

# issue 23's targets (on an idle 2-core machine): overhead_ratio, dm_control_neurodob_overhead_ratio,
# realtime_factor_neurodob and process_pool_speedup; the others are the earlier ones
TARGETS = {"overhead_ratio": ("<=", 1.2), "realtime_factor_neurodob": (">=", 220.0),
           "dm_control_neurodob_overhead_ratio": ("<=", 1.5),
           "closed_loop_preview_over_lqr": ("<=", 1.2), "surface_step_ratio": ("<=", 1.3),
           "neurodob_inference_us": ("<=", 30.0), "process_pool_speedup": (">=", 1.85),
           "tracker_update_us": ("<=", 5.0), "vector_env_overhead_ratio": ("<=", 1.1),
           "gym_overhead_ratio": ("<=", 1.7), "sensors_cost_fraction": ("<=", 0.10)}  # the projection's cost was a unit-test timing; its target lives here
REQUIRED_KEYS = ("floor_steps_per_s", "closed_loop_neurodob_control_steps_per_s", "overhead_ratio",
                 "realtime_factor_neurodob", "neurodob_inference_us", "render_fps")
ROAD = "map2"
MIN_REPEATS = 5   # every ratio is the median of at least this many alternating repetitions


# Single-core blocks are timed in CPU time of this thread: on a machine shared with other jobs, wall
# time measures the scheduler; thread CPU time measures the work (cache pollution by neighbours remains).
CLOCK = time.thread_time


def timed(fn: Callable[[], float | None], clock: Callable[[], float] = CLOCK) -> float:
    """Time of ``fn()`` [s] on ``clock`` with the garbage collector off; ``fn`` may return its own timing."""
    was = gc.isenabled()
    gc.disable()
    try:
        t0 = clock()
        own = fn()
        t = clock() - t0
    finally:
        if was:
            gc.enable()
    return t if own is None else own


def unavailable_reason(exc: BaseException | str) -> str:
    msg = exc if isinstance(exc, str) else (str(exc).splitlines()[0] if str(exc) else type(exc).__name__)
    if not isinstance(exc, str) and isinstance(exc, ImportError):
        msg = f"{getattr(exc, 'name', None) or msg} not installed"
    return f"unavailable: {msg}"


def failed_reason(exc: BaseException) -> str:
    """The reason of a number that could not be measured because its code raised: ``failed: <Type>: <first line>``."""
    first = str(exc).splitlines()[0] if str(exc) else ""
    return f"failed: {type(exc).__name__}{': ' + first if first else ''}"


def floor_timer(plant, n_phys: int) -> Callable[[], float]:
    """A block timing ``n_phys`` bare ``mj_step`` calls of ``plant``'s model (reset first): the floor [s/step]."""
    import mujoco

    m, d = plant.model, plant.data

    def floor():
        plant.reset(seed=0)
        step = mujoco.mj_step
        t0 = CLOCK()
        for _ in range(n_phys):
            step(m, d)
        return (CLOCK() - t0) / n_phys
    return floor


def spread_of(samples) -> dict:
    """Median and spread of repeated measurements: ``median``, ``min``, ``q25``, ``q75``, ``max``, ``repeats``."""
    a = np.asarray([x for x in samples if x is not None and math.isfinite(x)], float)
    if not len(a):
        return {"median": math.nan, "min": math.nan, "q25": math.nan, "q75": math.nan, "max": math.nan, "repeats": 0}
    q25, med, q75 = np.percentile(a, [25, 50, 75]).tolist()
    return {"median": med, "min": float(a.min()), "q25": q25, "q75": q75, "max": float(a.max()), "repeats": int(len(a))}




def machine_info() -> dict:
    cpu = platform.processor() or ""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    vers = {}
    from importlib import metadata

    for name in ("mujoco", "numpy", "torch", "dm-control", "numba"):
        try:
            vers[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            pass
    n_cpu = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    return {"cpu": cpu, "cpus": n_cpu, "python": platform.python_version(), "versions": vers}


SECTIONS = ("training", "closed_loop", "surface", "inference", "rl", "sensors", "render", "pool", "ray")
# the headline numbers of each section: reported missing (None, with the reason) when the section is
# skipped or cannot run
SECTION_KEYS = {"training": ("training_s_per_epoch",),
                "closed_loop": ("floor_steps_per_s", "closed_loop_neurodob_control_steps_per_s", "overhead_ratio",
                                "realtime_factor_neurodob"),
                "surface": ("surface_step_ratio",),
                "inference": ("neurodob_inference_us",),
                "rl": ("vector_env_overhead_ratio", "gym_overhead_ratio"), "sensors": ("sensors_cost_fraction",),
                "render": ("render_fps", "mp4_encode_fps"),
                "pool": ("process_pool_speedup",), "ray": ("ray_task_overhead_ms",)}
SKIPPED = "skipped"


@dataclass
class Section:
    """What one bench section measured: ``values`` (numbers, plus a few descriptive strings such as
    ``step_path``) and, for each number it could not measure, the reason in ``missing``
    (``"skipped"`` or ``"unavailable: <why>"``). A key is in one of the two, never both."""

    values: dict = field(default_factory=dict)
    missing: dict = field(default_factory=dict)
    spread: dict = field(default_factory=dict)    # key -> spread_of(...) of the repetitions behind its median
    failed: dict = field(default_factory=dict)    # what raised (block or section name -> "failed: ...")

    def lack(self, keys, reason) -> "Section":
        """Mark ``keys`` as not measured because of ``reason``: SKIPPED, a string (``unavailable: <it>``)
        or the exception of something optional that is absent (``unavailable: <its first line>``)."""
        why = reason if reason == SKIPPED else unavailable_reason(reason)
        for k in (keys,) if isinstance(keys, str) else keys:
            self.values.pop(k, None)
            self.spread.pop(k, None)
            self.missing.setdefault(k, why)
        return self

    def fail(self, keys, exc: BaseException, what: str) -> "Section":
        """Mark ``keys`` as not measured because ``what`` raised ``exc`` (a failure: reported, never hidden)."""
        why = failed_reason(exc)
        self.failed[what] = why
        for k in (keys,) if isinstance(keys, str) else keys:
            self.values.pop(k, None)
            self.spread.pop(k, None)
            self.missing[k] = why
        return self

    def median(self, key: str, samples) -> float:
        """Store the median of ``samples`` as ``key`` and their spread; returns the median."""
        sp = spread_of(samples)
        self.values[key] = sp["median"]
        self.spread[key] = sp
        return sp["median"]


@dataclass
class BenchResult:
    """The bench's results, typed: ``settings`` (what was measured on what: plant, road, time steps,
    machine, load average), ``values`` (key -> number or descriptive string), ``missing`` (key -> why
    it was not measured), ``targets_met`` (target key -> True/False, None when not measured)."""

    settings: dict
    values: dict
    missing: dict
    targets_met: dict
    spread: dict = field(default_factory=dict)
    failed: dict = field(default_factory=dict)

    def get(self, key: str):
        """A measured value, or None when it is missing (see :attr:`missing`) or not a bench key."""
        return self.values.get(key)

    def to_dict(self) -> dict:
        """The flat JSON form: settings and values side by side, each missing key None, plus ``missing``,
        ``targets`` and ``targets_met``."""
        return {**self.settings, **self.values, **{k: None for k in self.missing}, "missing": dict(self.missing),
                "targets": {k: f"{op} {v:g}" for k, (op, v) in TARGETS.items()},
                "targets_met": dict(self.targets_met), "spread": dict(self.spread), "failed": dict(self.failed)}


@dataclass
class Context:
    """What the sections share: the settings, and what earlier sections made for later ones."""

    quick: bool
    cfg: object            # PlantConfig
    reps: int              # repetitions of each timed block (at least MIN_REPEATS; medians are kept)
    n_ctrl: int            # control steps per closed-loop block
    tmp: Path
    skip: tuple
    model: str | None = None   # NeuroDOB checkpoint (given, or trained by the training section)
    ckpt: dict | None = None
    plant: object = None       # the closed-loop section's Plant (render reuses it)
    ctrls: dict = field(default_factory=dict)
