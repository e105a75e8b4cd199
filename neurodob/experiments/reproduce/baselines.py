"""The reproduction's baseline sections: the LQR trade-off and the many-roads statistics.

**Trade-off.** The paper's LQR is one point of a family: its Bryson weight e_y,max = 0.5 m sets how
hard it steers for a lateral error. On map1 (default plant, the whole road) LQR, LQR+FF, LQR+FF+DOB
and the preview controller are each run for every e_y,max of :data:`TRADEOFF_E_Y_MAX_M` (the other
weights as their defaults), and LQR+DOB, the driver D0 and LQR+NeuroDOB (every training seed) as
points: e_y RMSE against steering-rate RMS, with the non-dominated (Pareto) points marked.

**Many roads.** The paper's cases are one road each. Here every controller drives
``roads_per_family`` seeded roads of each :mod:`neurodob.road.families` family (map1-like and
map2-like curvature statistics), each with ``noise_seeds`` seeds of the crosswind gusts of the
``crosswind`` task (the plant's only random element; the default plant without gusts is
deterministic), and NeuroDOB with every training seed of the reproduction (its map1 models). The
unit of comparison is the road: per road the e_y RMSE is averaged over gust seeds (and training
seeds), and the paired differences against LQR and against LQR+FF+DOB get 95 % BCa bootstrap
intervals (:func:`neurodob.experiments.stats.paired_difference`, resampling roads). A difference is
called significant when its interval excludes zero. Roads, runs and resampling all come from
``seed``: the table is the same to the last digit on every run.
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

__all__ = ["TRADEOFF_E_Y_MAX_M", "TRADEOFF_CURVES", "ManyRoadsConfig", "tradeoff_section", "many_roads_section",
           "tradeoff_job", "many_roads_job", "tradeoff_figure", "report_lines", "pareto_front"]

TRADEOFF_E_Y_MAX_M = (1.0, 0.5, 0.3, 0.2, 0.15, 0.1, 0.07)
TRADEOFF_CURVES = ("lqr", "lqr-ff", "lqr-ff-dob", "preview", "preview-dob")
LABELS = {"lqr": "LQR", "lqr-ff": "LQR+FF", "dob": "LQR+DOB", "lqr-ff-dob": "LQR+FF+DOB", "preview": "preview",
          "preview-dob": "preview+DOB",
          "driver": "driver (D0)", "neurodob": "LQR+NeuroDOB",
          "neurodob-learn": "LQR+NeuroDOB (closed-loop training, neurodob learn)"}
_OK = ("time_limit", "end_of_road")


# ------------------------------------------------------------------------------------------ trade-off
def tradeoff_job(job: dict) -> list[dict]:
    """Run ``job["runs"]`` (dicts: label, name, weights, model, driver) on one road; metrics of each."""
    from neurodob.controllers import load_driver, make_controller
    from neurodob.road.geometry import load_road
    from neurodob.sim.rollout import rollout, trajectory_metrics
    from neurodob.vehicle.plant import Plant
    from neurodob.vehicle.plant_config import load_plant

    from neurodob.experiments.reproduce.jobs import sensors_of

    cfg = load_plant(job["plant"])
    plant = Plant(cfg, road=load_road(job["road"]))
    sensors = sensors_of(job.get("sensors"))
    out = []
    for r in job["runs"]:
        kw = {"weights": r["weights"]} if r.get("weights") else {}
        ctrl = make_controller(r["name"], plant=cfg, model=r.get("model"),
                               driver=load_driver(r["driver"]) if r.get("driver") else None, **kw)
        m = trajectory_metrics(rollout(ctrl, plant=plant, duration_s=job["duration_s"], seed=job["seed"],
                                       record_qpos=False, sensors=sensors))
        out.append({**r, "rmse_e_y_m": m["rmse_e_y_m"], "rms_steer_rate_radps": m["rms_steer_rate_radps"],
                    "max_abs_e_y_m": m["max_abs_e_y_m"], "termination": m["termination"]})
    return out


def tradeoff_section(plant: str, models: dict, duration_s: float | None, workers=None,
                     progress: bool = True, road: str = "map1", seed: int = 0,
                     e_y_max_m: tuple = TRADEOFF_E_Y_MAX_M, sensors: str | None = None) -> dict:
    """The trade-off runs (one job per curve, one for the points), in a fixed order. ``models``: NeuroDOB
    checkpoints by group, e.g. ``{"neurodob": [seed 0, seed 1, ...]}`` (each a point)."""
    from neurodob.controllers.lqr import LQRWeights
    from neurodob.controllers.preview import PREVIEW_DOB_WEIGHTS, PREVIEW_WEIGHTS
    from neurodob.experiments.parallel import parallel_map

    jobs = []
    for name in TRADEOFF_CURVES:
        base = {"preview": PREVIEW_WEIGHTS, "preview-dob": PREVIEW_DOB_WEIGHTS}.get(name, LQRWeights())
        runs = [{"label": LABELS[name], "name": name, "curve": True, "e_y_max_m": v,
                 "weights": dataclasses.asdict(dataclasses.replace(base, e_y_max_m=v))} for v in e_y_max_m]
        jobs.append({"plant": plant, "road": road, "duration_s": duration_s, "seed": seed, "runs": runs,
                     "sensors": sensors})
    points = [{"label": LABELS["dob"], "name": "dob", "curve": False},
              {"label": LABELS["driver"], "name": "driver", "driver": "D0", "curve": False}]
    points += [{"label": LABELS.get(g, g), "name": "neurodob", "model": m, "curve": False, "training_seed": i}
               for g, paths in models.items() for i, m in enumerate(paths)]
    jobs.append({"plant": plant, "road": road, "duration_s": duration_s, "seed": seed, "runs": points,
                 "sensors": sensors})
    rows = [r for part in parallel_map(tradeoff_job, jobs, workers, "trade-off", progress) for r in part]
    for r in rows:
        r.pop("weights", None)
        r.pop("model", None)
    ok = [r for r in rows if r["termination"] in _OK]
    front = pareto_front([(r["rms_steer_rate_radps"], r["rmse_e_y_m"]) for r in ok])
    for r, on in zip(ok, front):
        r["pareto"] = on
    return {"road": road, "plant": plant, "duration_s": duration_s, "e_y_max_m": list(e_y_max_m),
            "paper_lqr_e_y_max_m": LQRWeights().e_y_max_m, "rows": rows}


def pareto_front(points) -> list[bool]:
    """For each (x, y) point: is it non-dominated (no other point at least as low in both, lower in one)?"""
    P = np.asarray(points, float).reshape(-1, 2)
    out = []
    for i in range(len(P)):
        dominated = np.any(np.all(P <= P[i], axis=1) & np.any(P < P[i], axis=1))
        out.append(not bool(dominated))
    return out


def tradeoff_figure(out: Path, sec: dict) -> str:
    """``fig_tradeoff.png``: e_y RMSE against steering-rate RMS, every controller, Pareto points ringed."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from neurodob.io import atomic_write

    colours = {"LQR": "tab:red", "LQR+FF": "tab:green", "LQR+FF+DOB": "tab:purple", "preview": "tab:orange",
               "preview+DOB": "tab:olive",
               "LQR+DOB": "tab:brown", "driver (D0)": "k", "LQR+NeuroDOB": "tab:blue"}
    ok = [r for r in sec["rows"] if r["termination"] in _OK]
    fig, ax = plt.subplots(figsize=(7.5, 5))
    for label in dict.fromkeys(r["label"] for r in ok if r["curve"]):
        pts = [r for r in ok if r["curve"] and r["label"] == label]
        ax.plot([r["rms_steer_rate_radps"] for r in pts], [r["rmse_e_y_m"] for r in pts], "o-",
                color=colours.get(label), label=f"{label} (e_y,max {pts[0]['e_y_max_m']:g} … {pts[-1]['e_y_max_m']:g} m)",
                ms=4, lw=1)
        for r in pts:
            if r["e_y_max_m"] == sec["paper_lqr_e_y_max_m"]:
                ax.plot(r["rms_steer_rate_radps"], r["rmse_e_y_m"], "s", color=colours.get(label), ms=8, mfc="none")
    for label in dict.fromkeys(r["label"] for r in ok if not r["curve"]):
        pts = [r for r in ok if not r["curve"] and r["label"] == label]
        ax.plot([r["rms_steer_rate_radps"] for r in pts], [r["rmse_e_y_m"] for r in pts], "D",
                color=colours.get(label), label=label, ms=6)
    front = [r for r in ok if r.get("pareto")]
    ax.plot([r["rms_steer_rate_radps"] for r in front], [r["rmse_e_y_m"] for r in front], "o", ms=11, mfc="none",
            mec="0.4", label="Pareto front")
    ax.set_yscale("log")
    ax.set(xlabel="steering-rate RMS [rad/s]", ylabel="e_y RMSE [m]",
           title=f"trade-off on {sec['road']} (squares: e_y,max = {sec['paper_lqr_e_y_max_m']:g} m, the paper's)")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=7)
    fig.tight_layout()
    atomic_write(out / "fig_tradeoff.png", lambda fh: fig.savefig(fh, format="png", dpi=110))
    plt.close(fig)
    return "fig_tradeoff.png"


# ------------------------------------------------------------------------------------------ many roads
@dataclass(frozen=True)
class ManyRoadsConfig:
    """Sizes of the many-roads comparison (``quick()``: a smoke test)."""

    families: tuple = ("map1-like", "map2-like")
    roads_per_family: int = 20
    road_length_m: float = 300.0
    noise_seeds: int = 3
    seed: int = 0
    controllers: tuple = ("lqr", "lqr-ff", "dob", "lqr-ff-dob", "preview", "preview-dob")
    references: tuple = ("lqr", "lqr-ff-dob")
    n_resamples: int = 9999

    @classmethod
    def quick(cls) -> "ManyRoadsConfig":
        return cls(roads_per_family=2, road_length_m=80.0, noise_seeds=2, n_resamples=999)


def many_roads_job(job: dict) -> dict:
    """Every controller entry on one road, once per gust seed: e_y RMSE [m] and termination of each run."""
    from neurodob.controllers import make_controller
    from neurodob.road.geometry import Road
    from neurodob.sim.rollout import rollout, trajectory_metrics
    from neurodob.vehicle.plant import Plant
    from neurodob.vehicle.plant_config import load_plant
    from neurodob.tasks.lane_keeping import CROSSWIND

    from neurodob.experiments.reproduce.jobs import sensors_of

    design = load_plant(job["plant"])
    plant = Plant(design.replace(**CROSSWIND), road=Road(job["spec"]))
    sensors = sensors_of(job.get("sensors"))
    rows = []
    for group, name, model in job["controllers"]:
        ctrl = make_controller(name, plant=design, model=model)
        for s in job["noise_seeds"]:
            m = trajectory_metrics(rollout(ctrl, plant=plant, seed=s, record_qpos=False, sensors=sensors))
            rows.append({"group": group, "model": model, "noise_seed": s, "rmse_e_y_m": m["rmse_e_y_m"],
                         "termination": m["termination"]})
    return {"family": job["family"], "index": job["index"], "road": job["spec"].name, "rows": rows}


def many_roads_section(plant: str, models: dict, cfg: ManyRoadsConfig = ManyRoadsConfig(),
                       workers=None, progress: bool = True, sensors: str | None = None) -> dict:
    """Run the comparison and compute the paired statistics (see the module doc); ``models``: NeuroDOB
    checkpoints by group (one per training seed), each group one row."""
    from neurodob.experiments.parallel import parallel_map
    from neurodob.road.families import family_roads
    from neurodob.seeding import seed_sequence

    entries = [(g, g, None) for g in cfg.controllers] + [(g, "neurodob", m) for g, paths in models.items()
                                                          for m in paths]
    noise = [int(x) for x in seed_sequence(cfg.seed).generate_state(cfg.noise_seeds)]
    jobs = []
    for fam in cfg.families:
        for i, road in enumerate(family_roads(fam, cfg.roads_per_family, cfg.seed, cfg.road_length_m)):
            jobs.append({"family": fam, "index": i, "spec": road.spec, "plant": plant, "noise_seeds": noise,
                         "controllers": entries, "sensors": sensors})
    results = parallel_map(many_roads_job, jobs, workers, "many roads", progress)
    groups = list(dict.fromkeys(g for g, _, _ in entries))
    sec = {"config": dataclasses.asdict(cfg), "noise_seeds": noise, "groups": groups,
           "training_seeds": {g: len(p) for g, p in models.items()}, "families": {}}
    for fam in list(cfg.families) + ["all"]:
        res = [r for r in results if fam == "all" or r["family"] == fam]
        sec["families"][fam] = _family_stats(res, groups, cfg, learned=set(models))
    sec["per_road"] = [{"family": r["family"], "road": r["road"],
                        "rmse_e_y_m": {g: _road_mean(r, g) for g in groups}} for r in results]
    return sec


def _road_mean(result: dict, group: str) -> float:
    v = [x["rmse_e_y_m"] for x in result["rows"] if x["group"] == group]
    return float(np.mean(v)) if v else math.nan


def _family_stats(results: list[dict], groups: list[str], cfg: ManyRoadsConfig, learned: set = frozenset()) -> dict:
    from neurodob.experiments.stats import paired_difference

    y = {g: np.array([_road_mean(r, g) for r in results]) for g in groups}
    ended = {g: sum(x["termination"] not in _OK for r in results for x in r["rows"] if x["group"] == g) for g in groups}
    out = {"n_roads": len(results), "controllers": {}}
    for g in groups:
        row = {"mean_rmse_e_y_m": float(np.mean(y[g])), "sd_over_roads_m": float(np.std(y[g], ddof=1)) if len(y[g]) > 1 else 0.0,
               "ended_early": ended[g], "vs": {}}
        if g in learned:  # the spread of the training seeds: each model's mean over the family's roads
            per_model = {}
            for r in results:
                for x in r["rows"]:
                    if x["group"] == g:
                        per_model.setdefault(x["model"], []).append(x["rmse_e_y_m"])
            row["training_seed_means_m"] = [float(np.mean(v)) for v in per_model.values()]
        for ref in cfg.references:
            if ref != g and ref in y:
                row["vs"][ref] = paired_difference(y[g], y[ref], seed=cfg.seed, n_resamples=cfg.n_resamples)
        out["controllers"][g] = row
    return out


# ------------------------------------------------------------------------------------------ report
def _mm(x: float) -> str:
    return f"{x * 1e3:.2f}"


def _diff_cell(d: dict | None) -> str:
    if d is None:
        return "—"
    sig = "**yes**" if d["significant"] else "no"
    return f"{d['mean'] * 1e3:+.2f} [{d['low'] * 1e3:+.2f}, {d['high'] * 1e3:+.2f}] ({sig})"


def report_lines(m: dict) -> list[str]:
    """The report's sections for ``m["tradeoff"]`` and ``m["many_roads"]`` (when present)."""
    L = []
    t = m.get("tradeoff")
    if t:
        L += _tradeoff_lines(t)
    mr = m.get("many_roads")
    if mr:
        L += _many_roads_lines(mr)
    return L


def _tradeoff_lines(t: dict) -> list[str]:
    span = "the whole road" if t["duration_s"] is None else f"{t['duration_s']:g} s"
    L = ["## The trade-off: where the paper's LQR sits", "",
         f"On {t['road']} ({span}), "
         "each curve sweeps the Bryson weight e_y,max of its LQR (other weights as the controller's default); "
         "e_y RMSE [mm] / steering-rate RMS [rad/s]; *off road*: the car left the road; P: on the Pareto front "
         "of all runs (no other run has both less e_y and less steering rate).", "",
         "| controller | " + " | ".join(f"e_y,max {v:g} m" for v in t["e_y_max_m"]) + " |",
         "|---|" + "---|" * len(t["e_y_max_m"])]
    for label in dict.fromkeys(r["label"] for r in t["rows"] if r["curve"]):
        cells = []
        for r in (r for r in t["rows"] if r["curve"] and r["label"] == label):
            cells.append("*off road*" if r["termination"] not in _OK else
                         f"{_mm(r['rmse_e_y_m'])} / {r['rms_steer_rate_radps']:.3f}{' P' if r.get('pareto') else ''}")
        L.append(f"| {label} | " + " | ".join(cells) + " |")
    pts = [r for r in t["rows"] if not r["curve"]]
    L += ["", "| point | e_y RMSE [mm] | steering-rate RMS [rad/s] | Pareto |", "|---|---|---|---|"]
    for r in pts:
        name = r["label"] + (f" (training seed {r['training_seed']})" if "training_seed" in r else "")
        if r["termination"] not in _OK:
            L.append(f"| {name} | *off road* | | |")
        else:
            L.append(f"| {name} | {_mm(r['rmse_e_y_m'])} | {r['rms_steer_rate_radps']:.3f} | {'yes' if r.get('pareto') else ''} |")
    paper = next((r for r in t["rows"] if r["curve"] and r["name"] == "lqr" and r["e_y_max_m"] == t["paper_lqr_e_y_max_m"]), None)
    lqr = [r for r in t["rows"] if r["curve"] and r["name"] == "lqr" and r["termination"] in _OK]
    if paper and lqr:
        best = min(lqr, key=lambda r: r["rmse_e_y_m"])
        lost = [r["e_y_max_m"] for r in t["rows"] if r["curve"] and r["name"] == "lqr" and r["termination"] not in _OK]
        front = sorted({r["label"] for r in t["rows"] if r.get("pareto")})
        L += ["", f"The paper's LQR (e_y,max = {paper['e_y_max_m']:g} m) reaches {_mm(paper['rmse_e_y_m'])} mm at "
              f"{paper['rms_steer_rate_radps']:.3f} rad/s: the soft end of its curve. Stiffer weights cut its e_y to "
              f"{_mm(best['rmse_e_y_m'])} mm (e_y,max = {best['e_y_max_m']:g} m, {best['rms_steer_rate_radps']:.3f} rad/s)"
              + (f"; at e_y,max = {', '.join(f'{v:g}' for v in lost)} m it loses the road (the actuator's delay and lag "
                 "are not in its model)" if lost else "")
              + f". On the Pareto front: {', '.join(front) if front else 'none'}.", ""]
    return L


def _many_roads_lines(mr: dict) -> list[str]:
    c = mr["config"]
    refs = [r for r in c["references"]]
    L = ["## Many roads: paired differences with 95 % bootstrap intervals", "",
         f"{c['roads_per_family']} seeded roads per family ({', '.join(c['families'])}; {c['road_length_m']:g} m each, "
         f"seed {c['seed']}), each with {c['noise_seeds']} seeds of the crosswind task's gusts"
         + "".join(f"; {LABELS.get(g, g)} with {n} training seed(s) (models trained on map1)"
                   for g, n in mr["training_seeds"].items())
         + ". Per road the e_y RMSE is averaged over gust "
         "(and training) seeds; the difference against each reference is paired by road, its interval a BCa "
         f"bootstrap over roads ({c['n_resamples']} resamples, seed {c['seed']}); *yes*: the interval excludes 0. "
         "Negative: better than the reference. Values in mm.", "",
         "| roads | controller | e_y RMSE (mean over roads) | " + " | ".join(f"minus {LABELS.get(r, r)} [95 % CI] (significant)" for r in refs)
         + " | runs ended early |", "|---|---|---|" + "---|" * len(refs) + "---|"]
    for fam, fs in mr["families"].items():
        for g, row in fs["controllers"].items():
            cell = _mm(row["mean_rmse_e_y_m"])
            if row.get("training_seed_means_m"):
                v = row["training_seed_means_m"]
                cell += f" (seeds {min(v) * 1e3:.2f}–{max(v) * 1e3:.2f})"
            L.append(f"| {fam} ({fs['n_roads']}) | {LABELS.get(g, g)} | {cell} | "
                     + " | ".join(_diff_cell(row["vs"].get(r)) for r in refs) + f" | {row['ended_early']} |")
    L += [""] + [f"- {s}" for s in _many_roads_findings(mr)] + [""]
    return L


def _many_roads_findings(mr: dict) -> list[str]:
    """Sentences that follow the numbers: which differences are significant, in which direction."""
    out = []
    for fam, fs in mr["families"].items():
        for ref in mr["config"]["references"]:
            better, worse, neither = [], [], []
            for g, row in fs["controllers"].items():
                d = row["vs"].get(ref)
                if d is None:
                    continue
                (better if d["significant"] and d["mean"] < 0 else worse if d["significant"] else neither).append(LABELS.get(g, g))
            parts = []
            if better:
                parts.append(f"significantly better: {', '.join(better)}")
            if worse:
                parts.append(f"significantly worse: {', '.join(worse)}")
            if neither:
                parts.append(f"no significant difference: {', '.join(neither)}")
            out.append(f"{fam} roads, against {LABELS.get(ref, ref)}: " + "; ".join(parts) + ".")
    return out


# ------------------------------------------------------------------------------------------ hooks
def run_sections(c, models: dict, workers=None, progress: bool = True) -> dict:
    """Both sections for a :class:`ReproduceConfig` ``c`` (quick: short runs, a few roads). ``models``:
    NeuroDOB checkpoints by group, one per training seed: ``{"neurodob": [...]}`` (the paper's recipe), and
    any other method's under its own key (e.g. the closed-loop method's)."""
    import time

    from neurodob.experiments.reproduce.jobs import cpu_time_s as cpu

    mr_cfg = ManyRoadsConfig.quick() if c.quick else ManyRoadsConfig()
    t0, c0 = time.perf_counter(), cpu()
    out = {"tradeoff": tradeoff_section(c.plant, models, 10.0 if c.quick else c.eval_duration_s, workers,
                                        progress, seed=c.base_seed,
                                        e_y_max_m=(0.5, 0.2, 0.1) if c.quick else TRADEOFF_E_Y_MAX_M,
                                        sensors=c.sensors)}
    t1, c1 = time.perf_counter(), cpu()
    out["many_roads"] = many_roads_section(c.plant, models, mr_cfg, workers, progress, sensors=c.sensors)
    t2, c2 = time.perf_counter(), cpu()
    # wall and CPU (this process and its finished workers) of each section: the reproduction's time budget
    out["baselines_timing_s"] = {"tradeoff_wall": t1 - t0, "tradeoff_cpu": c1 - c0,
                                 "many_roads_wall": t2 - t1, "many_roads_cpu": c2 - c1}
    return out


def section_figures(out: Path, metrics: dict) -> list[str]:
    """The sections' figures (file names in ``out``)."""
    return [tradeoff_figure(out, metrics["tradeoff"])] if metrics.get("tradeoff") else []
