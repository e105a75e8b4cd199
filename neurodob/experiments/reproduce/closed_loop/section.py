"""The closed-loop section run: :func:`learn_stage` (our models) and :func:`closed_loop_section` (the drives,
the checks and the numbers the report prints), each step its own function."""
from __future__ import annotations

import functools
import math
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from neurodob import signals as S
from neurodob.experiments.reproduce.jobs import cpu_time_s
from neurodob.experiments.reproduce.closed_loop.jobs import (PERTURB_RAD, DriveJob, LearnJob, StabilityJob, state_ranges,
                                                             drive_job, learn_job, ours_drivers, seeded_test_roads,
                                                             stability_job)

__all__ = ["learn_jobs", "learn_stage", "closed_loop_section", "OURS", "PAPER"]

OURS = "ours"
PAPER = "paper"


def summary_stats(v) -> dict:
    v = [x for x in v if x is not None and math.isfinite(x)]
    if not v:
        return {"mean": None, "std": None, "max": None, "values": []}
    return {"mean": float(np.mean(v)), "std": float(np.std(v, ddof=1)) if len(v) > 1 else 0.0,
            "max": float(np.max(v)), "values": [float(x) for x in v]}


def _rounds(c) -> int:
    return 2 if c.quick else 3


def learn_jobs(c, seeds: list, out: Path) -> tuple[list, list]:
    """Our models' jobs: ``learn`` for every driver on the personal training road and for the case driver on
    map3, every seed; returns ``(keys, jobs)``, keys ``(driver, road, seed)``."""
    keys = [(d, c.personal_train_road, s) for s in seeds for d in ours_drivers(c)] + [(c.driver, "map3", s) for s in seeds]
    jobs = [LearnJob(driver=d, road=r, plant=c.plant, seed=s, rounds=_rounds(c), duration_s=c.collect_duration_s,
                     out=str(Path(out) / "models" / f"ours_{r}_{d}_s{s}.pt"), sensors=c.sensors) for d, r, s in keys]
    return keys, jobs


def learn_stage(c, seeds: list, workers=None, progress: bool = True, out: Path | None = None) -> dict:
    """Our models (:func:`learn_jobs`) on their own pool; returns ``{(driver, road, seed): record}`` (its wall and
    CPU time under ``"timing_s"``). The reproduction runs these jobs in one pool stage with the paper's training."""
    from neurodob.experiments.parallel import parallel_map

    t0, c0 = time.perf_counter(), cpu_time_s()
    keys, jobs = learn_jobs(c, seeds, Path(out or "."))
    learned = dict(zip(keys, parallel_map(learn_job, jobs, workers, "learn", progress)))
    learned["timing_s"] = {"wall": time.perf_counter() - t0, "cpu": cpu_time_s() - c0}
    return learned


def _diag(M) -> list[bool]:
    M = np.asarray(M, float)
    return [bool(np.argmin(M[:, j]) == j) for j in range(M.shape[1])]


# ------------------------------------------------------------------------------------------ report


@dataclass
class _Run:
    """What every step of the section reads: the config, seeds, the drivers (``D``: ours; ``P``: the paper's
    personal models), the models, the seeded test roads, and the finished drives (indexed by their job)."""

    c: object
    seeds: list
    D: list
    P: list
    learned: dict
    models: dict
    paper_personal: dict
    test_roads: list
    drives: list | None = None

    def ours(self, d: str, s: int, road: str | None = None) -> str:
        return self.learned[(d, road or self.c.personal_train_road, s)]["path"]

    def run(self, **kw) -> dict:
        """The one drive whose job has these fields."""
        (r,) = [r for r in self.drives if all(getattr(r["job"], k) == v for k, v in kw.items())]
        return r

    def traj(self, **kw):
        return self.run(**kw)["trajectory"]

    def quiet(self, road: str, s: int, d: str):
        return self.traj(road=road, seed=s, kind="driver", driver=d, quiet=True, perturb_rad=0.0)


def _drive_jobs(r: _Run) -> list:
    """Every drive of the section, in a fixed order, each through the run's sensors."""
    c, te, T_test = r.c, r.c.personal_test_road, r.c.closed_loop_test_road_duration_s
    drive = functools.partial(DriveJob, sensors=c.sensors)
    jobs = []
    for s in r.seeds:
        for d in r.D:
            jobs.append(drive(te, c.plant, s, c.eval_duration_s, "model", model=r.ours(d, s), driver=d))
            jobs.append(drive(te, c.plant, s, c.eval_duration_s, "driver", driver=d, quiet=True))
            jobs.append(drive(te, c.plant, s, c.eval_duration_s, "driver", driver=d, quiet=False))
            jobs.append(drive(te, c.plant, s, c.eval_duration_s, "driver", driver=d, quiet=True, perturb_rad=PERTURB_RAD))
            if s == r.seeds[0] and d in r.paper_personal:
                jobs.append(drive(te, c.plant, s, c.eval_duration_s, "model", model=r.paper_personal[d], driver=d))
            for tr in r.test_roads:
                jobs.append(drive(tr, c.plant, s, T_test, "model", model=r.ours(d, s), driver=d))
                jobs.append(drive(tr, c.plant, s, T_test, "driver", driver=d, quiet=True))
        jobs.append(drive(te, c.plant, s, c.eval_duration_s, "lqr"))
        jobs += [drive(tr, c.plant, s, T_test, "lqr") for tr in r.test_roads]
        # the cases, ours: Case 1 (map1 model on map1), Case 3 (map3 model on map2); Case 2 is the D0 drive above
        jobs.append(drive("map1", c.plant, s, c.eval_duration_s, "model", model=r.ours(c.driver, s, "map1"), driver=c.driver))
        jobs.append(drive(te, c.plant, s, c.eval_duration_s, "model", model=r.ours(c.driver, s, "map3"), driver=c.driver))
        # the paper's Case 3 models on their own training road and on the test road, and LQR+FF on map3
        case3 = r.models[("case", "map3", s)]["path"]
        jobs.append(drive("map3", c.plant, s, c.eval_duration_s, "model", model=case3, driver=c.driver))
        jobs.append(drive(te, c.plant, s, c.eval_duration_s, "model", model=case3, driver=c.driver))
        jobs.append(drive("map3", c.plant, s, c.eval_duration_s, "lqr-ff"))
    return jobs


def _stability_jobs(r: _Run, paths: dict) -> list:
    """The local-linear check of the paper's and our personal models of ``P`` (base seed)."""
    c, s0, tr, te = r.c, r.seeds[0], r.c.personal_train_road, r.c.personal_test_road
    jobs = [StabilityJob(r.paper_personal[d], (paths[(tr, d)],), te, c.plant, s0, c.eval_duration_s) for d in r.P]
    jobs += [StabilityJob(r.ours(d, s0), tuple(r.learned[(d, tr, s0)]["data"]), te, c.plant, s0, c.eval_duration_s)
             for d in r.P]
    return jobs


def _personalisation(r: _Run) -> dict:
    """The closed-loop personalisation matrices (ours: mean over seeds, D x D; the paper's: base seed, P x P)
    and LQR's row."""
    from neurodob.sim.imitation import distance

    te, s0 = r.c.personal_test_road, r.seeds[0]
    ours = np.array([[np.mean([distance(r.traj(road=te, seed=s, kind="model", model=r.ours(di, s)), r.quiet(te, s, dj))[0]
                               for s in r.seeds]) for dj in r.D] for di in r.D])
    paper = np.array([[distance(r.traj(road=te, seed=s0, kind="model", model=r.paper_personal[di]), r.quiet(te, s0, dj))[0]
                       for dj in r.P] for di in r.P])
    lqr = [float(np.mean([distance(r.traj(road=te, seed=s, kind="lqr"), r.quiet(te, s, dj))[0] for s in r.seeds]))
           for dj in r.D]
    return {"ours": ours.tolist(), "paper": paper.tolist(), "lqr": lqr,
            "ours_diagonal_smallest": _diag(ours), "paper_diagonal_smallest": _diag(paper)}


def _per_driver(r: _Run, personalisation: dict) -> dict:
    """Per driver on the test road and the seeded test roads: ours, LQR, the driver's noise floor, steering."""
    from neurodob.controllers.driver import load_driver
    from neurodob.sim.imitation import distance

    te = r.c.personal_test_road
    paper_M = np.asarray(personalisation["paper"])
    out = {}
    for d in r.D:
        rows = {k: [] for k in ("ours", "lqr", "floor", "noisy", "rate", "rate_driver", "rate_driver_quiet", "max_abs_e_y",
                                "hf", "rmse_e_y", "driver_max_abs_e_y", "test_roads", "lqr_test_roads",
                                "perturbation_floor")}
        for s in r.seeds:
            mine = r.run(road=te, seed=s, kind="model", model=r.ours(d, s))
            q = r.run(road=te, seed=s, kind="driver", driver=d, quiet=True, perturb_rad=0.0)
            n = r.run(road=te, seed=s, kind="driver", driver=d, quiet=False)
            pt = r.run(road=te, seed=s, kind="driver", driver=d, quiet=True, perturb_rad=PERTURB_RAD)
            rows["ours"].append(distance(mine["trajectory"], q["trajectory"])[0])
            rows["noisy"].append(distance(mine["trajectory"], n["trajectory"])[0])
            rows["lqr"].append(distance(r.traj(road=te, seed=s, kind="lqr"), q["trajectory"])[0])
            rows["floor"].append(distance(n["trajectory"], q["trajectory"])[0])
            rows["perturbation_floor"].append(distance(pt["trajectory"], q["trajectory"])[0])
            rows["rate"].append(mine["metrics"]["rms_steer_rate_radps"])
            rows["rate_driver"].append(n["metrics"]["rms_steer_rate_radps"])
            rows["rate_driver_quiet"].append(q["metrics"]["rms_steer_rate_radps"])
            rows["max_abs_e_y"].append(mine["metrics"]["max_abs_e_y_m"])
            rows["hf"].append(mine["metrics"]["steer_power_above_2hz_fraction"])
            rows["rmse_e_y"].append(mine["metrics"]["rmse_e_y_m"])
            rows["driver_max_abs_e_y"].append(n["metrics"]["max_abs_e_y_m"])
            for tr in r.test_roads:
                qt = r.quiet(tr, s, d)
                rows["test_roads"].append(distance(r.traj(road=tr, seed=s, kind="model", model=r.ours(d, s)), qt)[0])
                rows["lqr_test_roads"].append(distance(r.traj(road=tr, seed=s, kind="lqr"), qt)[0])
        rec = {k: summary_stats(v) for k, v in rows.items()}
        rec["family"] = getattr(load_driver(d), "model", "preview")
        rec["paper"] = None
        if d in r.paper_personal:
            pm = r.run(road=te, seed=r.seeds[0], kind="model", model=r.paper_personal[d])
            rec["paper"] = {"rmse_e_y_vs_driver_m": float(paper_M[r.P.index(d), r.P.index(d)]), **{
                k: pm["metrics"][k] for k in ("rmse_e_y_m", "max_abs_e_y_m", "rms_steer_rate_radps",
                                              "steer_power_above_2hz_fraction", "termination")}}
        rec["ours_termination"] = [r.run(road=te, seed=s, kind="model", model=r.ours(d, s))["metrics"]["termination"]
                                   for s in r.seeds]
        out[d] = rec
    return out


def _cases(r: _Run, paths: dict) -> dict:
    """Cases 1-3 with our models; the training-state spans of both recipes; the paper's Case 3 model on map3."""
    c, te = r.c, r.c.personal_test_road
    cases = {}
    for case, (tr, road) in {"case1": ("map1", "map1"), "case2": ("map1", te), "case3": ("map3", te)}.items():
        runs = [r.run(road=road, seed=s, kind="model", model=r.ours(c.driver, s, tr)) for s in r.seeds]
        ey = np.concatenate([x["trajectory"].e_y_m for x in runs])
        ep = np.concatenate([x["trajectory"].e_psi_rad for x in runs])
        cases[case] = {"train_road": tr, "test_road": road,
                       "ours_rmse_e_y_m": summary_stats([x["metrics"]["rmse_e_y_m"] for x in runs]),
                       "ours_rmse_e_psi_rad": summary_stats([x["metrics"]["rmse_e_psi_rad"] for x in runs]),
                       "ours_training_states": [r.learned[(c.driver, tr, s)]["training_states"] for s in r.seeds],
                       "paper_training_states": state_ranges([paths[(tr, c.driver)]]),
                       "ours_test_states": {"e_y_m": [float(ey.min()), float(ey.max())],
                                            "e_psi_rad": [float(ep.min()), float(ep.max())]},
                       "ours_rounds": [r.learned[(c.driver, tr, s)]["rounds"] for s in r.seeds]}
    paper3_own = [r.run(road="map3", seed=s, kind="model", model=r.models[("case", "map3", s)]["path"]) for s in r.seeds]
    paper3_test = [r.run(road=te, seed=s, kind="model", model=r.models[("case", "map3", s)]["path"]) for s in r.seeds]
    ey3 = np.concatenate([x["trajectory"].e_y_m for x in paper3_test])
    cases["case3"]["paper_on_train_road_rmse_e_y_m"] = summary_stats([x["metrics"]["rmse_e_y_m"] for x in paper3_own])
    cases["case3"]["lqr_ff_on_train_road_rmse_e_y_m"] = summary_stats(
        [r.run(road="map3", seed=s, kind="lqr-ff")["metrics"]["rmse_e_y_m"] for s in r.seeds])
    cases["case3"]["paper_test_states"] = {"e_y_m": [float(ey3.min()), float(ey3.max())]}
    return cases


def _series(r: _Run) -> dict:
    """e_y along the test road for the figure (base seed): each of ``P``'s quiet drive and models, and LQR."""
    te, s0 = r.c.personal_test_road, r.seeds[0]
    out = {}
    for d in r.P:
        for name, t in (("driver", r.quiet(te, s0, d)), (OURS, r.traj(road=te, seed=s0, kind="model", model=r.ours(d, s0))),
                        (PAPER, r.traj(road=te, seed=s0, kind="model", model=r.paper_personal[d]))):
            out[f"{d}/{name}"] = {"s_m": t.obs[::10, S.S].tolist(), "e_y_m": t.e_y_m[::10].tolist()}
    t = r.traj(road=te, seed=s0, kind="lqr")
    out["lqr"] = {"s_m": t.obs[::10, S.S].tolist(), "e_y_m": t.e_y_m[::10].tolist()}
    return out


def _rounds_tables(r: _Run) -> dict:
    """Validation distance per round, the returned round and recipe per seed, and any returned model worse on
    validation than its round 0."""
    keys = [k for k in r.learned if k != "timing_s"]
    pairs = [(d, road) for d, road, s0 in keys if s0 == r.seeds[0]]
    L = r.learned
    return {
        "rounds_on_validation_m": {f"{d} on {road}": [float(np.mean([L[(d, road, s)]["rounds"][k]["rmse_e_y_vs_driver_m"]
                                                                    for s in r.seeds])) for k in range(_rounds(r.c))]
                                   for d, road in pairs},
        "selected_round": {f"{d} on {road}": [L[(d, road, s)]["selected_round"] for s in r.seeds] for d, road in pairs},
        "recipe": {f"{d} on {road}": [L[(d, road, s)]["recipe"] for s in r.seeds] for d, road in pairs},
        "returned_worse_than_round0_on_validation": {
            f"{d} on {road} s{s}": [L[(d, road, s)]["rounds"][k]["rmse_e_y_vs_driver_m"] for k in (0, L[(d, road, s)]["selected_round"])]
            for d, road, s in keys
            if L[(d, road, s)]["rounds"][L[(d, road, s)]["selected_round"]]["rmse_e_y_vs_driver_m"]
            > L[(d, road, s)]["rounds"][0]["rmse_e_y_vs_driver_m"]}}


def closed_loop_section(c, paths: dict, models: dict, personal_models: dict, seeds: list, learned: dict,
                        workers=None, progress: bool = True, out: Path | None = None) -> dict:
    """Run the section for a :class:`~neurodob.experiments.reproduce.config.ReproduceConfig` ``c``.

    ``paths``: the main pipeline's datasets by (road, driver); ``models``: its trained models by key
    (``("case", road, seed)``); ``personal_models``: its personal model record by driver; ``learned``:
    :func:`learn_stage`'s models; ``out``: where the seeded test roads are written (``roads/``).
    """
    from neurodob.experiments.parallel import parallel_map

    t0, c0 = time.perf_counter(), cpu_time_s()
    r = _Run(c, list(seeds), list(ours_drivers(c)), list(c.drivers), learned, models,
             {d: personal_models[d]["path"] for d in c.drivers}, seeded_test_roads(c, out or Path(".")))
    r.drives = parallel_map(drive_job, _drive_jobs(r), workers, "drive", progress)
    stab = parallel_map(stability_job, _stability_jobs(r, paths), workers, "stability", progress)
    personalisation = _personalisation(r)
    return {"closed_loop": {
        "drivers": r.D, "paper_drivers": r.P, "train_road": c.personal_train_road, "test_road": c.personal_test_road,
        "rounds": _rounds(c), "seeds": r.seeds, "test_roads": [Path(t).stem for t in r.test_roads],
        "test_road_duration_s": c.closed_loop_test_road_duration_s, "perturbation_rad": PERTURB_RAD,
        "personalisation": personalisation, "per_driver": _per_driver(r, personalisation), "cases": _cases(r, paths),
        "stability": {PAPER: dict(zip(r.P, stab[:len(r.P)])), OURS: dict(zip(r.P, stab[len(r.P):]))},
        "series": _series(r), **_rounds_tables(r),
        "timing_s": {"wall": time.perf_counter() - t0 + learned["timing_s"]["wall"],
                     "cpu": cpu_time_s() - c0 + learned["timing_s"]["cpu"], "learn_wall": learned["timing_s"]["wall"]}}}
