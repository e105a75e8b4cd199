"""The robustness suite (``neurodob robustness``): every controller, one factor at a time.

Every controller is designed on the nominal ``default`` plant at 50 km/h (its model never sees the
change) and driven on map2 (the road none of the NeuroDOB models is trained on) while one factor
of the plant departs from that design point:

* road friction mu 0.4 and 0.6 (nominal: the road's 0.9);
* speed 30, 80 and 100 km/h with the 50 km/h design, and again with every controller redesigned at
  the run's speed ("scheduled": LQR, FF, DOB and preview on the model at that speed; NeuroDOB's
  LQR at that speed, its network as trained);
* crosswind gusts, those of the ``crosswind`` task (1-cos pulses of 1500 N peak, 2 s long, every
  8 s on average, seeded);
* mass +20 % (``vehicle.mass_scale``; the yaw inertia as nominal) and rear cornering stiffness
  -20 % (``tyre.cornering_stiffness_rear_npr``);
* steering actuator delay 0, 40 and 80 ms (nominal 20 ms);
* the road's cross slope (the same plan, a 3-D road, :mod:`neurodob.road.profiles`): ``bank``, map2
  superelevated by the highway design rule (the ``banked`` road), and ``crown``, map2 with a 2 %
  crown (the lane falling 2 % to the right everywhere, ``map2_crown``);
* sensor quality (:mod:`neurodob.sensing`): the controllers read through the ``ideal``, ``production``
  (typical published lane-camera and IMU figures, a Kalman filter behind them) and ``degraded`` (night
  or rain) sensor profiles, the plant nominal. Every other condition reads through the suite's own
  ``sensors`` (None: the true state, as ``ideal`` to the bit); the metrics are always on the true state.
  A human driver (``driver``) perceives the road itself and is not moved by this factor.

Runs go through the sweep engine (:func:`neurodob.experiments.sweep.run_jobs`), one JSONL record
each in ``OUT/results.jsonl``: a killed suite resumes where it stopped. The summary is a table per
metric (e_y RMSE, max |e_y|, steering-rate RMS, lane departures: the car's body crossing a lane
line), ``robustness.md``, ``robustness.json`` and a heat map ``robustness_rmse_e_y.png``.
Without ``--model``, NeuroDOB is the paper's recipe, trained here once into ``OUT/models`` (D0 on
map1 for 100 s; ``--quick``: 30 s and 40 epochs).
"""
from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path

from neurodob.experiments.sweep.config import ControllerEntry
from neurodob.experiments.sweep.runs import RunSpec, _input_digest
from neurodob.tasks.lane_keeping import CROSSWIND   # the crosswind task's gusts

__all__ = ["Condition", "CONDITIONS", "FACTORS", "RobustnessConfig", "robustness_specs", "run_robustness",
           "paper_recipe_model", "format_tables", "select_conditions",
           "DEFAULT_CONTROLLERS", "METRICS"]

DEFAULT_CONTROLLERS = ("lqr", "lqr-ff", "dob", "lqr-ff-dob", "preview", "preview-dob", "neurodob")
METRICS = (("rmse_e_y_m", "e_y RMSE [mm]", 1e3, ".1f"), ("max_abs_e_y_m", "max |e_y| [mm]", 1e3, ".0f"),
           ("rms_steer_rate_radps", "steering-rate RMS [mrad/s]", 1e3, ".0f"),
           ("lane_departures", "lane departures", 1, "d"))


SENSOR_LEVELS = ("ideal", "production", "degraded")   # the sensor quality factor's profiles


@dataclass(frozen=True)
class Condition:
    """One point of the suite: a factor at one level (everything else nominal)."""

    factor: str
    level: str
    speed_kmh: float = 50.0
    friction: float | None = None
    overrides: tuple = ()          # ((dotted PlantConfig key, value), ...) for the plant only
    scales: tuple = ()             # ((dotted PlantConfig key, factor), ...): the profile's value times factor
    scheduled: bool = False        # controllers designed at the run's speed (else at the design speed)
    road: str | None = None        # a road of the same plan instead of the suite's (bank, crown)
    sensors: str | None = None     # a sensor profile instead of the suite's (sensor quality)

    @property
    def label(self) -> str:
        return self.factor if not self.level else f"{self.factor} {self.level}"


CONDITIONS = (
    Condition("nominal", ""),
    Condition("friction", "0.6", friction=0.6),
    Condition("friction", "0.4", friction=0.4),
    *(Condition("speed", f"{v:g} km/h", speed_kmh=v) for v in (30.0, 80.0, 100.0)),
    *(Condition("speed (scheduled)", f"{v:g} km/h", speed_kmh=v, scheduled=True) for v in (30.0, 80.0, 100.0)),
    Condition("gusts", f"{CROSSWIND['wind.gust_force_n']:g} N", overrides=tuple(CROSSWIND.items())),
    Condition("mass", "+20 %", overrides=(("vehicle.mass_scale", 1.2),)),
    Condition("rear stiffness", "-20 %", scales=(("tyre.cornering_stiffness_rear_npr", 0.8),)),
    *(Condition("delay", f"{ms:g} ms", overrides=(("steering.delay_s", ms / 1000.0),)) for ms in (0.0, 40.0, 80.0)),
    Condition("bank", "design rule", road="banked"),
    Condition("crown", "2 %", road="map2_crown"),
    *(Condition("sensor quality", s, sensors=s) for s in SENSOR_LEVELS),
)


FACTORS = tuple(dict.fromkeys(c.factor for c in CONDITIONS if c.factor != "nominal"))


def select_conditions(factors: str | None) -> tuple:
    """The nominal point and the conditions of the comma-separated ``factors`` (None: all)."""
    from neurodob.errors import ConfigError

    if not factors:
        return CONDITIONS
    names = [f.strip() for f in factors.split(",") if f.strip()]
    for f in names:
        if f not in FACTORS:
            raise ConfigError(f"--factors: unknown factor {f!r}; available: {', '.join(FACTORS)}")
    return tuple(c for c in CONDITIONS if c.factor == "nominal" or c.factor in names)


@dataclass(frozen=True)
class RobustnessConfig:
    """What the suite runs. ``duration_s`` None: the whole road (``quick``: 20 s). ``driver``: the driver
    specification (profile name, YAML file or plug-in entry) of the ``driver`` controller (None: ``D0``);
    ``sensors``: the sensor profile (name or file) every condition but the sensor quality factor's reads
    through (None: the true state)."""

    controllers: tuple = field(default_factory=lambda: tuple(ControllerEntry(n) for n in DEFAULT_CONTROLLERS
                                                             if n != "neurodob"))
    road: str = "map2"
    plant: str = "default"
    design_speed_kmh: float = 50.0
    duration_s: float | None = None
    seed: int = 0
    conditions: tuple = CONDITIONS
    driver: str | None = None
    sensors: str | None = None


def _overrides(cond: Condition, plant_cfg) -> dict:
    """The condition's plant overrides, with its scales applied to ``plant_cfg``'s values."""
    out = dict(cond.overrides)
    for key, factor in cond.scales:
        sec, attr = key.split(".", 1)
        out[key] = factor * getattr(getattr(plant_cfg, sec), attr)
    return out


def robustness_specs(cfg: RobustnessConfig) -> list[tuple[Condition, RunSpec]]:
    """Every (condition, controller) run as a sweep :class:`RunSpec`."""
    from neurodob.vehicle.plant_config import load_plant

    base = load_plant(cfg.plant)
    out = []
    for cond in cfg.conditions:
        over = json.dumps(_overrides(cond, base), sort_keys=True)
        road = cond.road or cfg.road
        sensors = cond.sensors or cfg.sensors
        for c in cfg.controllers:
            driver = cfg.driver if c.name == "driver" else None
            out.append((cond, RunSpec(
                road=road, controller=c.label, controller_name=c.name, model=c.model,
                options_json=json.dumps(c.options or {}, sort_keys=True), driver=driver, shadow_driver=False,
                speed_kmh=float(cond.speed_kmh), friction=cond.friction, plant=cfg.plant, seed=int(cfg.seed),
                duration_s=cfg.duration_s,
                inputs_sha256=_input_digest(road, cfg.plant, driver, c.model, c.name, sensors),
                plant_overrides_json=over, design_speed_kmh=None if cond.scheduled else float(cfg.design_speed_kmh),
                sensors=sensors)))
    return out


def paper_recipe_model(out_dir: str | Path, plant: str = "default", quick: bool = False, seed: int = 0,
                       duration_s: float | None = None, max_epochs: int | None = None) -> str:
    """The paper's NeuroDOB (D0 on map1, one shot), trained once into ``out_dir/models``; reused after.

    100 s of data and up to 1000 epochs (``quick``: 30 s and 40; ``duration_s``/``max_epochs`` override)."""
    from neurodob.experiments.reproduce.jobs import CollectJob, TrainJob, collect_job, train_job

    duration_s = duration_s if duration_s is not None else (30.0 if quick else 100.0)
    max_epochs = max_epochs if max_epochs is not None else (40 if quick else 1000)
    out = Path(out_dir) / "models"
    tag = f"{duration_s:g}s_{max_epochs}ep"
    path = out / f"neurodob_paper_map1_D0_s{seed}_{tag}.pt"
    if path.is_file():
        return str(path)
    data = out / f"map1_D0_{duration_s:g}s.npz"
    if not data.is_file():
        collect_job(CollectJob(road="map1", driver="D0", plant=plant, duration_s=duration_s, seed=seed, out=str(data)))
    train_job(TrainJob(data=(str(data),), seed=seed, max_epochs=max_epochs, out=str(path)))
    return str(path)


def run_robustness(cfg: RobustnessConfig, out_dir: str | Path, workers: int | None = None,
                   progress: bool | None = None, on_result=None) -> dict:
    """Run (or resume) the suite into ``out_dir``; write the tables, JSON and heat map; return the summary."""
    from neurodob.experiments.sweep import RESULTS_FILE, latest_ok, read_results, run_jobs, validate
    from neurodob.experiments.sweep.config import SweepConfig

    out = Path(out_dir)
    roads = tuple(dict.fromkeys([cfg.road] + [c.road for c in cfg.conditions if c.road]))
    sensors = tuple(dict.fromkeys([cfg.sensors] + [c.sensors for c in cfg.conditions if c.sensors]))
    validate(SweepConfig(roads=roads, controllers=tuple(cfg.controllers), plants=(cfg.plant,),
                         speeds_kmh=tuple(sorted({c.speed_kmh for c in cfg.conditions})),
                         drivers=(cfg.driver,) if cfg.driver is not None else (), sensors=sensors))
    pairs = robustness_specs(cfg)
    stats = run_jobs([s for _, s in pairs], out, progress=progress, workers=workers, on_result=on_result,
                     desc="robustness")
    recs = {r["run_id"]: r for r in latest_ok(read_results(out / RESULTS_FILE))}
    summ = _summary(cfg, pairs, recs)
    summ["stats"] = stats
    _write(summ, out)
    return summ


def _summary(cfg: RobustnessConfig, pairs, recs: dict) -> dict:
    cells: dict = {}
    for cond, spec in pairs:
        r = recs.get(spec.run_id)
        m = r["metrics"] if r else None
        cells.setdefault(spec.controller, {})[cond.label] = None if m is None else {
            "rmse_e_y_m": m["rmse_e_y_m"], "max_abs_e_y_m": m["max_abs_e_y_m"],
            "rms_steer_rate_radps": m["rms_steer_rate_radps"], "lane_departures": m["lane_departures"],
            "termination": m["termination"], "duration_s": m["duration_s"]}
    return {"road": cfg.road, "plant": cfg.plant, "design_speed_kmh": cfg.design_speed_kmh,
            "duration_s": cfg.duration_s, "seed": cfg.seed, "driver": cfg.driver, "sensors": cfg.sensors,
            "conditions": [c.label for c in cfg.conditions], "controllers": [c.label for c in cfg.controllers],
            "cells": cells, "complete": all(v is not None for row in cells.values() for v in row.values())}


def _cell(v: dict | None, key: str, scale: float, fmt: str) -> str:
    if v is None:
        return "—"
    x = v[key]
    text = format(int(x) if fmt == "d" else x * scale, fmt)
    if key == "rmse_e_y_m" and v["termination"] not in ("time_limit", "end_of_road"):
        text += f" ({v['termination']})"
    return text


def format_tables(summ: dict) -> str:
    """One Markdown table per metric: conditions (rows) x controllers (columns)."""
    conds, ctrls = summ["conditions"], summ["controllers"]
    lines = []
    for key, title, scale, fmt in METRICS:
        lines += [f"### {title}", "", "| condition | " + " | ".join(ctrls) + " |", "|---|" + "---|" * len(ctrls)]
        for k in conds:
            lines.append(f"| {k} | " + " | ".join(_cell(summ["cells"][c].get(k), key, scale, fmt) for c in ctrls) + " |")
        lines.append("")
    return "\n".join(lines)


def _write(summ: dict, out: Path) -> None:
    from neurodob.io import atomic_write

    span = "the whole road" if summ["duration_s"] is None else f"{summ['duration_s']:g} s"
    head = (f"# Robustness: {summ['road']}, plant `{summ['plant']}`, controllers designed at "
            f"{summ['design_speed_kmh']:g} km/h on the nominal model (scheduled columns: at the run's speed)\n\n"
            f"One factor at a time; {span} per run, seed {summ['seed']}. A lane departure is the car's body "
            "crossing a lane line. Controllers read "
            + ("the true state" if not summ.get("sensors") else f"through the `{summ['sensors']}` sensors")
            + " except under the sensor quality factor (its profile named); every metric is on the true state"
            + (f"; the `driver` controller is `{summ['driver']}`" if summ.get("driver") else "") + ".\n\n")
    text = head + format_tables(summ)
    atomic_write(out / "robustness.md", lambda fh: fh.write(text.encode()))
    atomic_write(out / "robustness.json", lambda fh: fh.write(json.dumps(summ, indent=2, sort_keys=True).encode()))
    _heatmap(summ, out / "robustness_rmse_e_y.png")


def _heatmap(summ: dict, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    from neurodob.io import atomic_write

    conds, ctrls = summ["conditions"], summ["controllers"]
    M = np.full((len(ctrls), len(conds)), np.nan)
    dep = np.zeros_like(M)
    for i, c in enumerate(ctrls):
        for j, k in enumerate(conds):
            v = summ["cells"][c].get(k)
            if v is not None:
                M[i, j] = max(v["rmse_e_y_m"], 1e-5) * 1e3
                dep[i, j] = v["lane_departures"]
    fig, ax = plt.subplots(figsize=(1.0 * len(conds) + 2.5, 0.55 * len(ctrls) + 2.2))
    im = ax.imshow(np.log10(M), cmap="viridis_r", aspect="auto")
    for i in range(M.shape[0]):
        for j in range(M.shape[1]):
            if math.isfinite(M[i, j]):
                txt = f"{M[i, j]:.3g}" + (f"\n×{int(dep[i, j])}" if dep[i, j] else "")
                ax.text(j, i, txt, ha="center", va="center", fontsize=7,
                        color="w" if np.log10(M[i, j]) > np.nanmean(np.log10(M)) else "k")
    ax.set_xticks(range(len(conds)), conds, rotation=45, ha="right", fontsize=8)
    ax.set_yticks(range(len(ctrls)), ctrls, fontsize=8)
    ax.set_title(f"e_y RMSE [mm] on {summ['road']} (×n: lane departures)", fontsize=9)
    cb = fig.colorbar(im, ax=ax)
    cb.set_label("log10 e_y RMSE [mm]")
    fig.tight_layout()
    atomic_write(path, lambda fh: fig.savefig(fh, format="png", dpi=110))
    plt.close(fig)
