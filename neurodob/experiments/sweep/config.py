"""Sweep configs: the strict YAML schema (:class:`SweepConfig`) and its loading."""
from __future__ import annotations

import dataclasses
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from neurodob.config import Checked, bounded, from_dict, load_yaml
from neurodob.errors import ConfigError, NeurodobError, show_value


EXECUTORS = ("serial", "process", "ray")
RESULTS_FILE = "results.jsonl"
SUMMARY_METRICS = ("rmse_e_y_m", "max_abs_e_y_m", "rmse_e_psi_rad", "rmse_steer_rad", "rms_steer_rate_radps",
                   "rmse_steer_vs_driver_rad", "rmse_estimate_e_y_m", "lane_lost_fraction")
GROUP_KEYS = ("controller", "road", "driver", "plant", "speed_kmh", "friction", "seed", "sensors")
_TIMING_KEYS = ("realtime_factor",)
MAX_NAME_CHARS = 100  # a sweep name becomes a folder name  # non-deterministic metrics moved from "metrics" to "timing"


class ExecutorUnavailable(NeurodobError):
    """The chosen executor cannot run here (e.g. Ray is not installed)."""


@dataclass(frozen=True)
class ControllerEntry(Checked):
    """One controller of the sweep: a :func:`neurodob.controllers.make_controller` name (or a plug-in
    ``FILE.py:Class`` / ``package.module:Class``, a :class:`neurodob.Controller`; in a sweep file a relative
    ``FILE.py`` is taken from the file's folder), an optional
    NeuroDOB checkpoint ``model``, ``options`` passed on (``weights``, ``dob``, ``epsilon1_rad``) and a
    ``label`` for tables (default: the name, or ``name:<model stem>``)."""

    name: str
    model: str | None = None
    label: str | None = None
    options: Any = None

    def _check(self):
        if self.options is not None and not isinstance(self.options, dict):
            raise ConfigError(f"expected a mapping, got {type(self.options).__name__}", field="options")
        if self.label is None:
            from neurodob.plugins import is_entry

            if is_entry(self.name) and self.model is None:   # a plug-in: its file's name and class, not its folder
                where, _, cls = self.name.rpartition(":")
                label = f"{Path(where).name}:{cls}" if where.endswith(".py") else self.name
            else:
                label = self.name if self.model is None else f"{self.name}:{Path(self.model).stem}"
            object.__setattr__(self, "label", label)


@dataclass(frozen=True)
class SweepConfig(Checked):
    """A sweep: every combination of the lists below is one run.

    ``duration_s`` is simulated time per run [s] (None: the whole road); ``frictions`` are road surface
    mu values (None: the road's own); ``drivers`` go to controllers that need one (``driver``) and, with
    ``shadow_driver``, ride along in shadow so ``rmse_steer_vs_driver_rad`` compares steering with
    them; an empty ``drivers`` list means no driver axis (a driver is a profile name, a YAML file or a
    plug-in ``FILE.py:Class``). ``sensors`` is an axis of sensor profiles (``ideal``, ``production``,
    ``degraded`` or a YAML file; ``null``: the controllers read the true state) the controllers read
    through. ``group_by`` picks the summary's groups (``sensors`` is added when that axis has more than
    one value and the groups do not name it).
    """

    roads: tuple[str, ...]
    controllers: tuple[ControllerEntry, ...]
    name: str = "sweep"
    drivers: tuple[str, ...] = ()
    speeds_kmh: tuple[float, ...] = bounded((50.0,), 3.6, 216.0)
    frictions: tuple[float | None, ...] = bounded((None,), 0.05, 1.5)
    plants: tuple[str, ...] = ("default",)
    seeds: tuple[int, ...] = bounded((0,), 0, 2**63 - 1)
    sensors: tuple[str | None, ...] = (None,)
    duration_s: float | None = bounded(None, 0.0, 36000.0, lo_open=True)
    shadow_driver: bool = True
    group_by: tuple[str, ...] = ("controller", "road")

    def _check(self):
        for key in ("roads", "controllers", "speeds_kmh", "frictions", "plants", "seeds", "sensors"):
            if len(getattr(self, key)) == 0:
                raise ConfigError("empty list; give at least one value", field=key)
        for key in ("roads", "drivers", "plants", "speeds_kmh", "frictions", "seeds", "sensors"):
            vals = getattr(self, key)
            if len(set(vals)) != len(vals):
                raise ConfigError(f"duplicate values {show_value(list(vals))}", field=key)
        labels = [c.label for c in self.controllers]
        if len(set(labels)) != len(labels):
            raise ConfigError(f"duplicate labels {show_value(labels)}; give each entry a distinct 'label'",
                              field="controllers")
        if not _plain_folder_name(self.name):
            raise ConfigError(f"; needs a plain folder name (at most {MAX_NAME_CHARS} characters, no '/', "
                              "'\\', control characters or leading '.')", field="name", value=self.name)
        for i, g in enumerate(self.group_by):
            if g not in GROUP_KEYS:
                raise ConfigError(f"; allowed one of {', '.join(GROUP_KEYS)}", field=f"group_by[{i}]", value=g)
        if len(self.sensors) > 1 and "sensors" not in self.group_by:  # never pool runs of different sensing
            object.__setattr__(self, "group_by", tuple(self.group_by) + ("sensors",))

    @property
    def n_runs(self) -> int:
        return (len(self.roads) * max(len(self.drivers), 1) * len(self.controllers) * len(self.speeds_kmh)
                * len(self.frictions) * len(self.plants) * len(self.seeds) * len(self.sensors))


def _plain_folder_name(name: str) -> bool:
    return (0 < len(name) <= MAX_NAME_CHARS and name.isprintable() and not name.startswith(".")
            and not any(ch in name for ch in "/\\"))


def sweep_config_from_dict(data: Any, source: str = "sweep config", base_dir: str | os.PathLike | None = None) -> SweepConfig:
    """A :class:`SweepConfig` from a mapping. A controller may be given as a bare name; relative
    ``model``, road, driver and plant *paths* are taken relative to ``base_dir`` (the config's folder)."""
    if not isinstance(data, dict):
        raise ConfigError(f"expected a mapping of sweep settings at the top level, got {type(data).__name__}",
                          file=source)
    data = dict(data)
    ctrls = data.get("controllers")
    if isinstance(ctrls, (list, tuple)):
        data["controllers"] = [{"name": c} if isinstance(c, str) else c for c in ctrls]
    for key in ("roads", "drivers", "plants", "speeds_kmh", "frictions", "seeds", "sensors"):
        if key in data and not isinstance(data[key], (list, tuple)):
            data[key] = [data[key]]  # a single value is a list of one
    try:
        cfg = from_dict(SweepConfig, data)
    except ConfigError as exc:
        raise exc.in_file(source) from None
    if base_dir is not None:
        cfg = _resolve_paths(cfg, Path(base_dir))
    return cfg


def _looks_like_path(s: str) -> bool:
    return s.endswith((".yaml", ".yml", ".pt", ".pth", ".ckpt")) or "/" in s or os.sep in s


def _abs(s: str, base: Path) -> str:
    from neurodob.plugins import is_entry

    if is_entry(s) and not s.endswith((".yaml", ".yml")):  # a plug-in: its FILE.py from the config's folder
        where, _, cls = s.rpartition(":")
        if not where.endswith(".py"):
            return s
        p = Path(where).expanduser()
        return f"{p if p.is_absolute() else (base / p).resolve()}:{cls}"
    if not _looks_like_path(s):
        return s
    p = Path(s).expanduser()
    return str(p if p.is_absolute() else (base / p).resolve())


def _resolve_paths(cfg: SweepConfig, base: Path) -> SweepConfig:
    from neurodob.plugins import is_entry

    ctrls = tuple(dataclasses.replace(c, model=_abs(c.model, base) if c.model else None,
                                      name=_abs(c.name, base) if is_entry(c.name) else c.name)
                  for c in cfg.controllers)
    return dataclasses.replace(cfg, controllers=ctrls, roads=tuple(_abs(r, base) for r in cfg.roads),
                               drivers=tuple(_abs(d, base) for d in cfg.drivers),
                               plants=tuple(_abs(p, base) for p in cfg.plants),
                               sensors=tuple(None if x is None else _abs(x, base) for x in cfg.sensors))


def load_sweep_config(path: str | os.PathLike) -> SweepConfig:
    """Read and strictly check a sweep YAML file (errors name the file and the field)."""
    p = Path(path)
    return sweep_config_from_dict(load_yaml(p, "sweep"), str(p), base_dir=p.resolve().parent)


def controllers_from_file(path: str) -> tuple:
    """The ``controllers`` list of a YAML file, in the sweep schema (models relative to the file): the
    controllers of ``neurodob robustness`` and ``neurodob suite``."""
    data = load_yaml(path)
    if not isinstance(data, dict) or set(data) - {"controllers"} or "controllers" not in data:
        raise ConfigError(f"{path}: expected a mapping with one key, 'controllers' (a list in the sweep schema)")
    cfg = sweep_config_from_dict({"roads": ["map2"], "controllers": data["controllers"]}, path,
                                 base_dir=Path(path).resolve().parent)
    return cfg.controllers
