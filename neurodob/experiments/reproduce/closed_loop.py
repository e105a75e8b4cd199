"""The reproduction's closed-loop section: the paper's recipe and ours, side by side.

**Ours** (:func:`neurodob.sim.aggregation.learn`: the recipe chosen per driver on validation roads --
seeded roads of the training road's family -- among the linear and linear-history laws, synchronised
DAgger rounds kept only when they improve validation): for every training seed, D0 on map1 (Cases 1 and 2) and on
map3 (Case 3) and every other built-in driver on map1 -- D1-D3 (the preview follower) and D4-D9 (the two-point,
intermittent and optimal-preview families, ``ReproduceConfig.family_drivers``) -- each with ``rounds`` rounds of
DAgger (round 0 is the paper's data recipe: the driver's own 100 s).
**The paper's recipe**: the models the main pipeline trains (D0 on map1 and map3 for every seed,
one model per driver on map1 with the base seed).

Measured, all in closed loop on the default plant:

* Cases 1-3 for both recipes (every seed), and the e_y/e_psi ranges of the training states of each
  case (the driver's drive for the paper's recipe, all aggregated rounds for ours) beside the range
  the test drive visits;
* on map2 (held out), every personal model of both recipes (the paper's: D0-D3), plain LQR, and every
  driver itself with and without its noise, for every seed: ``rmse_e_y_vs_driver_m`` of model i
  against driver j's quiet drive (the closed-loop personalisation matrix, D0-D9 for ours), |e_y|,
  ``steer_power_above_2hz_fraction``, the steering-rate RMS against the driver's own;
* on ``closed_loop_test_roads`` seeded roads of map2's family (:func:`seeded_test_roads`; seeds apart
  from the validation roads'), our model and LQR against each driver's quiet drive;
* the local-linear check (:mod:`neurodob.learning.safeguard`) of every personal model of both recipes:
  at its training states and along its map2 run.

:func:`report_lines` prints the tables, the issue's targets (each against its value, met or not) and
a discussion whose every sentence is computed from these numbers.
"""
from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from neurodob import signals as S

__all__ = ["LearnJob", "DriveJob", "StabilityJob", "learn_stage", "closed_loop_section", "report_lines", "closed_loop_figure"]

_OURS = "ours"
_PAPER = "paper"
LABEL = {_OURS: "ours (linear least-squares law chosen on validation, synchronised DAgger)", _PAPER: "paper's recipe"}
# the candidates the reproduction's learner chooses between (the (64, 64) MLP candidate of `neurodob learn`
# costs about a minute per model on two cores; tools/driver_families.py runs all three)
_REPRO_RECIPES = ("linear", "linear-history")


@dataclass(frozen=True)
class LearnJob:
    """``learn`` for one driver on one road with one seed; the selected model saved to ``out``."""

    driver: str
    road: str
    plant: str
    seed: int
    rounds: int
    duration_s: float | None
    out: str
    sensors: str | None = None


@dataclass(frozen=True)
class DriveJob:
    """One closed-loop drive of ``road``: ``kind`` is ``model`` (``model`` a checkpoint), ``driver``
    (``driver``'s drive; ``quiet``: with its noise off), or a registry controller name (``lqr``, ``lqr-ff``)."""

    road: str
    plant: str
    seed: int
    duration_s: float | None
    kind: str
    model: str | None = None
    driver: str | None = None
    quiet: bool = False
    sensors: str | None = None


@dataclass(frozen=True)
class StabilityJob:
    """The local-linear check of ``model``: at the states of the datasets ``data`` and along a drive of ``road``."""

    model: str
    data: tuple[str, ...]
    road: str
    plant: str
    seed: int
    duration_s: float | None


def _cfg_road(plant: str, road: str):
    from neurodob.experiments.plants import plant_for
    from neurodob.road.geometry import load_road
    from neurodob.vehicle.plant_config import load_plant

    cfg, r = load_plant(plant), load_road(road)
    return cfg, r, plant_for(cfg, r)


def _state_ranges(paths) -> dict:
    from neurodob.learning.dataset import load_dataset

    ey = np.concatenate([load_dataset(p)["e_y"] for p in paths])
    ep = np.concatenate([load_dataset(p)["e_psi"] for p in paths])
    return {"e_y_m": [float(ey.min()), float(ey.max())], "e_psi_rad": [float(ep.min()), float(ep.max())]}


def learn_job(job: LearnJob) -> dict:
    from neurodob.controllers.driver import load_driver
    from neurodob.experiments.plants import plant_for
    from neurodob.experiments.reproduce.jobs import sensors_of
    from neurodob.learning.train import save_checkpoint
    from neurodob.sim.aggregation import LearnConfig, learn

    cfg, road, _ = _cfg_road(job.plant, job.road)
    rounds_dir = Path(job.out).with_name(Path(job.out).name + ".rounds")
    ck = learn([road], load_driver(job.driver), cfg, rounds_dir,
               LearnConfig(rounds=job.rounds, duration_s=job.duration_s, recipes=_REPRO_RECIPES),
               seed=job.seed, progress=False, plant_for=plant_for, sensors=sensors_of(job.sensors))
    save_checkpoint(ck, job.out)
    data = sorted(str(p) for p in rounds_dir.glob("round*_*.npz"))
    return {"path": job.out, "selected_round": ck["learn"]["selected_round"], "data": data,
            "recipe": ck["learn"]["recipe"] + (" → plain LQR" if (ck["learn"].get("plain_lqr") or {}).get("returned") else ""),
            "validation_roads": ck["learn"]["validation_roads"],
            "rounds": [{"round": r["round"], "rows": r["rows"],
                        "rmse_e_y_vs_driver_m": r["mean_rmse_e_y_vs_driver_m"]} for r in ck["learn"]["rounds"]],
            "training_states": _state_ranges(data)}


def drive_job(job: DriveJob) -> dict:
    """Metrics and the trajectory (obs and commands, for the distances computed afterwards)."""
    from neurodob.controllers import load_driver, make_controller
    from neurodob.controllers.driver import make_driver
    from neurodob.experiments.reproduce.jobs import sensors_of
    from neurodob.sim.rollout import rollout, trajectory_metrics

    cfg, _, plant = _cfg_road(job.plant, job.road)
    if job.kind == "driver":
        ctrl = make_driver(load_driver(job.driver), cfg)
        ctrl = ctrl.quiet() if job.quiet else ctrl
    else:
        ctrl = make_controller("neurodob" if job.kind == "model" else job.kind, plant=cfg, model=job.model)
    traj = rollout(ctrl, plant=plant, duration_s=job.duration_s, seed=job.seed, record_qpos=False,
                   sensors=sensors_of(job.sensors))
    return {"job": job, "metrics": trajectory_metrics(traj), "trajectory": traj}


def stability_job(job: StabilityJob) -> dict:
    from neurodob.controllers.neurodob import NeuroDOBController
    from neurodob.learning.dataset import load_dataset, preprocess
    from neurodob.learning.safeguard import local_radii, radius_summary
    from neurodob.learning.train import load_checkpoint
    from neurodob.sim.safeguard import local_stability_along_run, plant_loop

    cfg, _, plant = _cfg_road(job.plant, job.road)
    loop = plant_loop(cfg)
    ckpt = load_checkpoint(job.model)
    ctl = NeuroDOBController.from_checkpoint(job.model, cfg)
    pre = preprocess([load_dataset(p) for p in job.data], ckpt["features"], z_max=None)
    S = pre.X[np.linspace(0, len(pre.X) - 1, min(len(pre.X), 2000)).round().astype(int)]
    training = radius_summary(local_radii(ctl.net, S, loop, ctl.epsilon1_rad))
    run = local_stability_along_run(ctl, plant, job.duration_s, job.seed, every=2, loop=loop)
    run.pop("radius_series")
    return {"training": training, "closed_loop": run}


def _stats(v) -> dict:
    v = [x for x in v if x is not None and math.isfinite(x)]
    if not v:
        return {"mean": None, "std": None, "max": None, "values": []}
    return {"mean": float(np.mean(v)), "std": float(np.std(v, ddof=1)) if len(v) > 1 else 0.0,
            "max": float(np.max(v)), "values": [float(x) for x in v]}


def _cpu() -> float:
    import resource

    own, kids = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return own.ru_utime + own.ru_stime + kids.ru_utime + kids.ru_stime


def _rounds(c) -> int:
    return 2 if c.quick else 3


def ours_drivers(c) -> tuple:
    """The drivers our learner imitates: the cases' driver (when it is not among them), the paper's personal
    drivers, then the other families'."""
    first = () if c.driver in c.drivers else (c.driver,)
    return first + tuple(c.drivers) + tuple(d for d in c.family_drivers if d not in c.drivers and d != c.driver)


def seeded_test_roads(c, out: Path) -> list[str]:
    """``c.closed_loop_test_roads`` seeded roads of the test road's family, written as road files under
    ``out/roads`` (their paths returned). Seeds from ``SeedSequence([base_seed, 0x74657374])`` ("test"),
    apart from the learner's validation roads ("val")."""
    import dataclasses

    from neurodob.io import atomic_write
    from neurodob.road.geometry import generate_road_spec, load_road, road_family, road_spec_to_yaml

    fam = road_family(load_road(c.personal_test_road))
    ss = np.random.SeedSequence([int(c.base_seed), 0x74657374])
    paths = []
    for j, child in enumerate(ss.spawn(c.closed_loop_test_roads)):
        name = f"{c.personal_test_road}_test{j}"
        spec = generate_road_spec(dataclasses.replace(fam, name=name), child)
        text = road_spec_to_yaml(spec, f"seeded test road {j} of {c.personal_test_road}'s family (closed-loop section)")
        paths.append(str(atomic_write(Path(out) / "roads" / f"{name}.yaml", lambda fh: fh.write(text), mode="w")))
    return paths


def learn_stage(c, seeds: list, workers=None, progress: bool = True, out: Path | None = None) -> dict:
    """Our models: ``learn`` for every driver on the personal training road and for the case driver on
    map3, every seed; returns ``{(driver, road, seed): record}`` (its wall and CPU time under ``"timing_s"``)."""
    import time

    from neurodob.experiments.parallel import parallel_map

    t0, c0 = time.perf_counter(), _cpu()
    out = Path(out or ".")
    keys = [(d, c.personal_train_road, s) for s in seeds for d in ours_drivers(c)] + [(c.driver, "map3", s) for s in seeds]
    jobs = [LearnJob(driver=d, road=r, plant=c.plant, seed=s, rounds=_rounds(c), duration_s=c.collect_duration_s,
                     out=str(out / "models" / f"ours_{r}_{d}_s{s}.pt"), sensors=c.sensors) for d, r, s in keys]
    learned = dict(zip(keys, parallel_map(learn_job, jobs, workers, "learn", progress)))
    learned["timing_s"] = {"wall": time.perf_counter() - t0, "cpu": _cpu() - c0}
    return learned


def closed_loop_section(c, paths: dict, models: dict, personal_models: dict, seeds: list, learned: dict,
                        workers=None, progress: bool = True, out: Path | None = None) -> dict:
    """Run the section for a :class:`~neurodob.experiments.reproduce.config.ReproduceConfig` ``c``.

    ``paths``: the main pipeline's datasets by (road, driver); ``models``: its trained models by key
    (``("case", road, seed)``); ``personal_models``: its personal model record by driver; ``learned``:
    :func:`learn_stage`'s models.
    """
    import time

    from neurodob.experiments.parallel import parallel_map
    from neurodob.sim.imitation import distance

    t0, c0 = time.perf_counter(), _cpu()
    train_road, test_road = c.personal_train_road, c.personal_test_road
    rounds = _rounds(c)
    learn_keys = [k for k in learned if k != "timing_s"]

    paper_personal = {d: personal_models[d]["path"] for d in c.drivers}
    D = list(ours_drivers(c))
    test_roads = seeded_test_roads(c, out or Path("."))
    T_test = c.closed_loop_test_road_duration_s
    drive = functools.partial(DriveJob, sensors=c.sensors)  # every drive through the run's sensors
    djobs = []
    for s in seeds:
        for d in D:
            djobs.append(drive(test_road, c.plant, s, c.eval_duration_s, "model", model=learned[(d, train_road, s)]["path"],
                                  driver=d))
            djobs.append(drive(test_road, c.plant, s, c.eval_duration_s, "driver", driver=d, quiet=True))
            djobs.append(drive(test_road, c.plant, s, c.eval_duration_s, "driver", driver=d, quiet=False))
            if s == seeds[0] and d in paper_personal:
                djobs.append(drive(test_road, c.plant, s, c.eval_duration_s, "model", model=paper_personal[d], driver=d))
            for tr in test_roads:
                djobs.append(drive(tr, c.plant, s, T_test, "model", model=learned[(d, train_road, s)]["path"], driver=d))
                djobs.append(drive(tr, c.plant, s, T_test, "driver", driver=d, quiet=True))
        djobs.append(drive(test_road, c.plant, s, c.eval_duration_s, "lqr"))
        djobs += [drive(tr, c.plant, s, T_test, "lqr") for tr in test_roads]
        # the cases, ours: Case 1 (map1 model on map1), Case 3 (map3 model on map2); Case 2 is the D0 drive above
        djobs.append(drive("map1", c.plant, s, c.eval_duration_s, "model", model=learned[(c.driver, "map1", s)]["path"],
                              driver=c.driver))
        djobs.append(drive(test_road, c.plant, s, c.eval_duration_s, "model", model=learned[(c.driver, "map3", s)]["path"],
                              driver=c.driver))
        # the paper's Case 3 models on their own training road and on the test road, and LQR+FF on map3
        djobs.append(drive("map3", c.plant, s, c.eval_duration_s, "model", model=models[("case", "map3", s)]["path"],
                              driver=c.driver))
        djobs.append(drive(test_road, c.plant, s, c.eval_duration_s, "model", model=models[("case", "map3", s)]["path"],
                              driver=c.driver))
        djobs.append(drive("map3", c.plant, s, c.eval_duration_s, "lqr-ff"))
    drives = parallel_map(drive_job, djobs, workers, "drive", progress)

    sjobs = [StabilityJob(paper_personal[d], (paths[(train_road, d)],), test_road, c.plant, seeds[0], c.eval_duration_s)
             for d in c.drivers]
    sjobs += [StabilityJob(learned[(d, train_road, seeds[0])]["path"], tuple(learned[(d, train_road, seeds[0])]["data"]),
                           test_road, c.plant, seeds[0], c.eval_duration_s) for d in c.drivers]
    stab = parallel_map(stability_job, sjobs, workers, "stability", progress)

    def find(**kw):
        return [r for r in drives if all(getattr(r["job"], k) == v for k, v in kw.items())]

    def traj(**kw):
        (r,) = find(**kw)
        return r

    # personalisation matrices (mean over seeds for ours, the base seed for the paper's), LQR row
    P = list(c.drivers)   # the paper's recipe's personal models exist for these
    ours_M = np.zeros((len(D), len(D)))
    for i, di in enumerate(D):
        for j, dj in enumerate(D):
            ours_M[i, j] = np.mean([distance(traj(road=test_road, seed=s, kind="model",
                                                  model=learned[(di, train_road, s)]["path"])["trajectory"],
                                             traj(road=test_road, seed=s, kind="driver", driver=dj, quiet=True)["trajectory"])[0]
                                    for s in seeds])
    paper_M = np.array([[distance(traj(road=test_road, seed=seeds[0], kind="model", model=paper_personal[di])["trajectory"],
                                  traj(road=test_road, seed=seeds[0], kind="driver", driver=dj, quiet=True)["trajectory"])[0]
                         for dj in P] for di in P])
    lqr_row = [float(np.mean([distance(traj(road=test_road, seed=s, kind="lqr")["trajectory"],
                                       traj(road=test_road, seed=s, kind="driver", driver=dj, quiet=True)["trajectory"])[0]
                              for s in seeds])) for dj in D]

    from neurodob.controllers.driver import load_driver

    families = {d: getattr(load_driver(d), "model", "preview") for d in D}
    per_driver = {}
    for j, d in enumerate(D):
        rows = {"ours": [], "lqr": [], "floor": [], "noisy": [], "rate": [], "rate_driver": [], "rate_driver_quiet": [],
                "max_abs_e_y": [], "hf": [], "rmse_e_y": [], "driver_max_abs_e_y": [], "test_roads": [], "lqr_test_roads": []}
        for s in seeds:
            mine = traj(road=test_road, seed=s, kind="model", model=learned[(d, train_road, s)]["path"])
            q = traj(road=test_road, seed=s, kind="driver", driver=d, quiet=True)
            n = traj(road=test_road, seed=s, kind="driver", driver=d, quiet=False)
            rows["ours"].append(distance(mine["trajectory"], q["trajectory"])[0])
            rows["noisy"].append(distance(mine["trajectory"], n["trajectory"])[0])
            rows["lqr"].append(distance(traj(road=test_road, seed=s, kind="lqr")["trajectory"], q["trajectory"])[0])
            rows["floor"].append(distance(n["trajectory"], q["trajectory"])[0])
            rows["rate"].append(mine["metrics"]["rms_steer_rate_radps"])
            rows["rate_driver"].append(n["metrics"]["rms_steer_rate_radps"])
            rows["rate_driver_quiet"].append(q["metrics"]["rms_steer_rate_radps"])
            rows["max_abs_e_y"].append(mine["metrics"]["max_abs_e_y_m"])
            rows["hf"].append(mine["metrics"]["steer_power_above_2hz_fraction"])
            rows["rmse_e_y"].append(mine["metrics"]["rmse_e_y_m"])
            rows["driver_max_abs_e_y"].append(n["metrics"]["max_abs_e_y_m"])
            for tr in test_roads:
                qt = traj(road=tr, seed=s, kind="driver", driver=d, quiet=True)["trajectory"]
                rows["test_roads"].append(distance(traj(road=tr, seed=s, kind="model",
                                                        model=learned[(d, train_road, s)]["path"])["trajectory"], qt)[0])
                rows["lqr_test_roads"].append(distance(traj(road=tr, seed=s, kind="lqr")["trajectory"], qt)[0])
        per_driver[d] = {k: _stats(v) for k, v in rows.items()}
        per_driver[d]["family"] = families[d]
        per_driver[d]["paper"] = None
        if d in paper_personal:
            pm = traj(road=test_road, seed=seeds[0], kind="model", model=paper_personal[d])
            per_driver[d]["paper"] = {"rmse_e_y_vs_driver_m": float(paper_M[P.index(d), P.index(d)]), **{
                k: pm["metrics"][k] for k in ("rmse_e_y_m", "max_abs_e_y_m", "rms_steer_rate_radps",
                                              "steer_power_above_2hz_fraction", "termination")}}
        per_driver[d]["ours_termination"] = [traj(road=test_road, seed=s, kind="model",
                                                  model=learned[(d, train_road, s)]["path"])["metrics"]["termination"]
                                             for s in seeds]

    cases = {}
    for case, (tr, te) in {"case1": ("map1", "map1"), "case2": ("map1", test_road), "case3": ("map3", test_road)}.items():
        ours_runs = [traj(road=te, seed=s, kind="model", model=learned[(c.driver, tr, s)]["path"]) for s in seeds]
        test_ey = np.concatenate([r["trajectory"].e_y_m for r in ours_runs])
        test_ep = np.concatenate([r["trajectory"].e_psi_rad for r in ours_runs])
        cases[case] = {"train_road": tr, "test_road": te,
                       "ours_rmse_e_y_m": _stats([r["metrics"]["rmse_e_y_m"] for r in ours_runs]),
                       "ours_rmse_e_psi_rad": _stats([r["metrics"]["rmse_e_psi_rad"] for r in ours_runs]),
                       "ours_training_states": [learned[(c.driver, tr, s)]["training_states"] for s in seeds],
                       "paper_training_states": _state_ranges([paths[(tr, c.driver)]]),
                       "ours_test_states": {"e_y_m": [float(test_ey.min()), float(test_ey.max())],
                                            "e_psi_rad": [float(test_ep.min()), float(test_ep.max())]},
                       "ours_rounds": [learned[(c.driver, tr, s)]["rounds"] for s in seeds]}

    # e_y along the test road for the figure (base seed): each driver's quiet drive, its model of each recipe, LQR
    series = {}
    for d in P:
        for name, r in (("driver", traj(road=test_road, seed=seeds[0], kind="driver", driver=d, quiet=True)),
                        (_OURS, traj(road=test_road, seed=seeds[0], kind="model", model=learned[(d, train_road, seeds[0])]["path"])),
                        (_PAPER, traj(road=test_road, seed=seeds[0], kind="model", model=paper_personal[d]))):
            t = r["trajectory"]
            series[f"{d}/{name}"] = {"s_m": t.obs[::10, S.S].tolist(), "e_y_m": t.e_y_m[::10].tolist()}
    t = traj(road=test_road, seed=seeds[0], kind="lqr")["trajectory"]
    series["lqr"] = {"s_m": t.obs[::10, S.S].tolist(), "e_y_m": t.e_y_m[::10].tolist()}

    paper3_own = [traj(road="map3", seed=s, kind="model", model=models[("case", "map3", s)]["path"]) for s in seeds]
    paper3_test = [traj(road=test_road, seed=s, kind="model", model=models[("case", "map3", s)]["path"]) for s in seeds]
    ey3 = np.concatenate([r["trajectory"].e_y_m for r in paper3_test])
    cases["case3"]["paper_on_train_road_rmse_e_y_m"] = _stats([r["metrics"]["rmse_e_y_m"] for r in paper3_own])
    cases["case3"]["lqr_ff_on_train_road_rmse_e_y_m"] = _stats(
        [traj(road="map3", seed=s, kind="lqr-ff")["metrics"]["rmse_e_y_m"] for s in seeds])
    cases["case3"]["paper_test_states"] = {"e_y_m": [float(ey3.min()), float(ey3.max())]}
    pairs = [(d, r) for d, r, s0 in learn_keys if s0 == seeds[0]]
    rounds_table = {f"{d} on {r}": [float(np.mean([learned[(d, r, s)]["rounds"][k]["rmse_e_y_vs_driver_m"] for s in seeds]))
                                    for k in range(rounds)] for d, r in pairs}
    selected = {f"{d} on {r}": [learned[(d, r, s)]["selected_round"] for s in seeds] for d, r in pairs}
    recipes = {f"{d} on {r}": [learned[(d, r, s)]["recipe"] for s in seeds] for d, r in pairs}
    stability = {_PAPER: dict(zip(P, stab[:len(P)])), _OURS: dict(zip(P, stab[len(P):]))}
    worse_than_round0 = {f"{d} on {r} s{s}": [learned[(d, r, s)]["rounds"][k]["rmse_e_y_vs_driver_m"]
                                               for k in (0, learned[(d, r, s)]["selected_round"])]
                         for d, r, s in learn_keys
                         if learned[(d, r, s)]["rounds"][learned[(d, r, s)]["selected_round"]]["rmse_e_y_vs_driver_m"]
                         > learned[(d, r, s)]["rounds"][0]["rmse_e_y_vs_driver_m"]}
    return {"closed_loop": {
        "drivers": D, "paper_drivers": P, "train_road": train_road, "test_road": test_road, "rounds": rounds,
        "seeds": list(seeds), "test_roads": [Path(t).stem for t in test_roads], "test_road_duration_s": T_test,
        "returned_worse_than_round0_on_validation": worse_than_round0,
        "personalisation": {"ours": ours_M.tolist(), "paper": paper_M.tolist(), "lqr": lqr_row,
                            "ours_diagonal_smallest": _diag(ours_M), "paper_diagonal_smallest": _diag(paper_M)},
        "per_driver": per_driver, "cases": cases, "stability": stability, "series": series,
        "rounds_on_validation_m": rounds_table, "selected_round": selected, "recipe": recipes,
        "timing_s": {"wall": time.perf_counter() - t0 + learned["timing_s"]["wall"],
                     "cpu": _cpu() - c0 + learned["timing_s"]["cpu"], "learn_wall": learned["timing_s"]["wall"]}}}


def _diag(M) -> list[bool]:
    M = np.asarray(M, float)
    return [bool(np.argmin(M[:, j]) == j) for j in range(M.shape[1])]


# ------------------------------------------------------------------------------------------ report
def _f(x, d=4) -> str:
    return "n/a" if x is None or (isinstance(x, float) and not math.isfinite(x)) else f"{x:.{d}f}"


def _ms(st: dict, d=4) -> str:
    if st["mean"] is None:
        return "n/a"
    return f"{st['mean']:.{d}f} ± {st['std']:.{d}f}" if len(st["values"]) > 1 else f"{st['mean']:.{d}f}"


def _met(ok: bool | None) -> str:
    return "n/a" if ok is None else ("**met**" if ok else "**not met**")


def targets(m: dict) -> list[dict]:
    """The issue's targets: ``{"target", "value", "met"}`` each, from the metrics."""
    cl = m["closed_loop"]
    out = []
    for d in cl["drivers"]:
        if d == m["config"]["driver"]:
            continue
        pd = cl["per_driver"][d]
        lim = max(3.0 * pd["floor"]["mean"], 0.2 * pd["lqr"]["mean"])
        out.append({"target": f"{d} ({pd['family']}): distance to the driver on {cl['test_road']} <= max(3 x its noise floor, "
                              f"0.2 x LQR's) = {lim:.4f} m",
                    "value": f"{_ms(pd['ours'])} m (floor {pd['floor']['mean']:.4f} m, LQR {pd['lqr']['mean']:.4f} m)",
                    "met": pd["ours"]["mean"] <= lim})
        lim_ey = pd["driver_max_abs_e_y"]["max"] + 0.2
        out.append({"target": f"{d}: max |e_y| <= the driver's own max + 0.2 m = {lim_ey:.3f} m, never leaving the road",
                    "value": f"max {pd['max_abs_e_y']['max']:.3f} m",
                    "met": pd["max_abs_e_y"]["max"] <= lim_ey and all(t in ("time_limit", "end_of_road")
                                                                      for t in pd["ours_termination"])})
        out.append({"target": f"{d}: steer_power_above_2hz_fraction < 0.01", "value": f"max {pd['hf']['max']:.2e}",
                    "met": pd["hf"]["max"] < 0.01})
        ratio = pd["rate"]["mean"] / pd["rate_driver"]["mean"]
        ratio_q = pd["rate"]["mean"] / pd["rate_driver_quiet"]["mean"]
        out.append({"target": f"{d}: steering-rate RMS <= 1.5 x the driver's own",
                    "value": f"{ratio:.2f} x the driver's drive ({ratio_q:.2f} x its noise-free drive)",
                    "met": ratio <= 1.5})
    p = cl["personalisation"]
    n = len(cl["drivers"])
    out.append({"target": f"closed-loop personalisation: diagonal smallest in every column ({n} of {n})",
                "value": f"{sum(p['ours_diagonal_smallest'])} of {len(p['ours_diagonal_smallest'])} (paper's recipe, "
                         f"{', '.join(cl['paper_drivers'])}: {sum(p['paper_diagonal_smallest'])} of "
                         f"{len(p['paper_diagonal_smallest'])})",
                "met": all(p["ours_diagonal_smallest"]) and len(p["ours_diagonal_smallest"]) == n})
    bad = cl["returned_worse_than_round0_on_validation"]
    out.append({"target": "no returned model is worse on validation than its round 0",
                "value": f"{len(bad)} of {sum(len(v) for v in cl['selected_round'].values())} models"
                         + (f" ({', '.join(bad)})" if bad else ""), "met": not bad})
    c3 = cl["cases"]["case3"]["ours_rmse_e_y_m"]
    lqr3 = float(np.mean(m["cases"]["case3"]["controllers"]["lqr"]["rmse_e_y_m"]))
    out.append({"target": "Case 3, ours: e_y RMSE <= 0.005 m on map2",
                "value": f"{_ms(c3)} m ({100 * (c3['mean'] - lqr3) / lqr3:+.0f} % against LQR)", "met": c3["mean"] <= 0.005})
    out.append({"target": "Case 3, ours: seed sd <= 20 % of the mean",
                "value": f"{100 * c3['std'] / c3['mean']:.1f} %" if c3["mean"] else "n/a",
                "met": c3["std"] <= 0.2 * c3["mean"] if c3["mean"] else None})
    for case in ("case1", "case2"):
        ours = cl["cases"][case]["ours_rmse_e_y_m"]["mean"]
        paper = float(np.mean(m["cases"][case]["controllers"]["neurodob"]["rmse_e_y_m"]))
        out.append({"target": f"{case}, ours no worse than the paper's recipe", "value": f"{ours:.4f} m vs {paper:.4f} m",
                    "met": ours <= paper})
    for case in ("case1", "case2", "case3"):
        ours = cl["cases"][case]["ours_rmse_e_y_m"]["mean"]
        base = float(np.mean(m["cases"][case]["controllers"]["lqr-ff-dob"]["rmse_e_y_m"]))
        out.append({"target": f"{case}, D0: ours within 10 % of LQR+FF+DOB or better",
                    "value": f"{ours:.4f} m vs {base:.4f} m ({100 * (ours - base) / base:+.0f} %)", "met": ours <= 1.1 * base})
    if m.get("wall_time_s") is not None:
        out.append({"target": "neurodob reproduce takes <= 10 min", "value": f"{m['wall_time_s']:.0f} s on this machine "
                    f"(this section {cl['timing_s']['wall']:.0f} s)", "met": m["wall_time_s"] <= 600})
    return out


def report_lines(m: dict) -> list[str]:
    """The section's markdown (tables, targets, discussion)."""
    cl = m.get("closed_loop")
    if not cl:
        return []
    D, tr, te = cl["drivers"], cl["train_road"], cl["test_road"]
    L = ["## Closed loop: the paper's recipe and ours", "",
         f"Ours: a linear least-squares law (no hidden layer) on the paper's five inputs plus the curvature now and "
         f"0.25-4 s ahead, with or without a window of past states and commands (linear / linear-history: chosen per "
         f"driver and seed on two seeded validation roads of the training road's family), mirrored twins only for a "
         f"driver whose drive of the mirrored road mirrors its own (its mirror test), and "
         f"{cl['rounds']} rounds of closed-loop data aggregation (DAgger with the driver synchronised to the wheel; "
         f"round 0 is the paper's data recipe; a round is kept only when it improves validation). Seeds "
         f"{cl['seeds']}; the paper's recipe is the "
         "main tables' models (its personal models exist for the base seed only). Distances to a driver are RMS "
         "differences of e_y against the driver's own noise-free drive of the same road, aligned by arc length.", "",
         "### Cases 1-3", "",
         "| case | train → test | paper's recipe e_y [m] | ours e_y [m] | ours e_psi [rad] | LQR+FF+DOB e_y [m] | LQR e_y [m] |",
         "|---|---|---|---|---|---|---|"]
    for case, cc in cl["cases"].items():
        ct = m["cases"][case]["controllers"]
        paper = _stats(ct["neurodob"]["rmse_e_y_m"])
        L.append(f"| {case} | {cc['train_road']} → {cc['test_road']} | {_ms(paper)} | "
                 f"{_ms(cc['ours_rmse_e_y_m'])} | {_ms(cc['ours_rmse_e_psi_rad'])} | {np.mean(ct['lqr-ff-dob']['rmse_e_y_m']):.4f} | "
                 f"{np.mean(ct['lqr']['rmse_e_y_m']):.4f} |")
    L += ["", "Training states (the range of e_y and e_psi in the data each recipe trains on) and the states the test "
          "drive of our model visits:", "",
          "| case | paper's recipe: e_y [m] | e_psi [rad] | ours (all rounds, base seed): e_y [m] | e_psi [rad] | ours' test drive: e_y [m] |",
          "|---|---|---|---|---|---|"]
    for case, cc in cl["cases"].items():
        p, o, t = cc["paper_training_states"], cc["ours_training_states"][0], cc["ours_test_states"]
        L.append(f"| {case} | {p['e_y_m'][0]:+.4f} … {p['e_y_m'][1]:+.4f} | {p['e_psi_rad'][0]:+.4f} … {p['e_psi_rad'][1]:+.4f} | "
                 f"{o['e_y_m'][0]:+.4f} … {o['e_y_m'][1]:+.4f} | {o['e_psi_rad'][0]:+.4f} … {o['e_psi_rad'][1]:+.4f} | "
                 f"{t['e_y_m'][0]:+.4f} … {t['e_y_m'][1]:+.4f} |")
    L += ["", "Our aggregation rounds: closed-loop distance to the driver on the validation roads after each round "
          "(mean over seeds; the recipe, the rounds kept and the round returned are chosen on these, never on a test "
          "road):", "",
          "| driver, training road | " + " | ".join(f"round {k}" for k in range(cl["rounds"]))
          + " | returned round (per seed) | recipe (per seed) |",
          "|---|" + "---|" * (cl["rounds"] + 2)]
    for key, row in cl["rounds_on_validation_m"].items():
        L.append(f"| {key} | " + " | ".join(f"{v:.4f} m" for v in row) + f" | {cl['selected_round'][key]} | "
                 f"{', '.join(cl['recipe'][key])} |")
    P = cl["paper_drivers"]
    tests = cl["test_roads"]
    fams = ", ".join(f"{d} ({cl['per_driver'][d]['family']})" for d in D)
    L += ["", f"### Drivers on {te} (models trained on {tr}, {te} never seen)", "",
          f"Every built-in driver: {fams}. The last column: "
          f"the same distance on {len(tests)} seeded road(s) of {te}'s family ({', '.join(tests)}; "
          f"{_f(cl['test_road_duration_s'], 0)} s each), never seen by the learner; the paper's recipe is run for "
          f"{', '.join(P)} only.", "",
          "| driver | family | ours: distance to the driver [m] | paper's recipe [m] | plain LQR [m] | driver's noisy drive (floor) [m] | "
          "ours: max abs e_y [m] (driver's) | ours: power above 2 Hz | ours: steer rate / driver's | "
          "seeded test roads: ours / LQR [m] |",
          "|---|---|---|---|---|---|---|---|---|---|"]
    for d in D:
        pd = cl["per_driver"][d]
        paper = _f(pd["paper"]["rmse_e_y_vs_driver_m"]) if pd["paper"] else "n/a"
        L.append(f"| {d} | {pd['family']} | {_ms(pd['ours'])} | {paper} | {_ms(pd['lqr'])} | "
                 f"{_ms(pd['floor'])} | {pd['max_abs_e_y']['max']:.3f} ({pd['driver_max_abs_e_y']['max']:.3f}) | "
                 f"{pd['hf']['max']:.1e} | "
                 f"{pd['rate']['mean'] / pd['rate_driver']['mean']:.2f} (noise-free: {pd['rate']['mean'] / pd['rate_driver_quiet']['mean']:.2f}) | "
                 f"{_ms(pd['test_roads'])} / {_ms(pd['lqr_test_roads'])} |")
    p = cl["personalisation"]
    for key, title, rows in (("ours", "ours (mean over seeds)", D), ("paper", "the paper's recipe (base seed)", P)):
        M = np.asarray(p[key])
        L += ["", f"Closed-loop personalisation, {title}: rmse_e_y_vs_driver_m [mm] of model i (row) driving {te} "
              "against driver j's (column) own drive; bold: the smallest in its column.", "",
              "| model \\ driver | " + " | ".join(rows) + " |", "|---|" + "---|" * len(rows)]
        for i, di in enumerate(rows):
            cells = [f"**{M[i, j] * 1e3:.2f}**" if int(np.argmin(M[:, j])) == i else f"{M[i, j] * 1e3:.2f}"
                     for j in range(len(rows))]
            L.append(f"| {di} | " + " | ".join(cells) + " |")
        L.append("| plain LQR | " + " | ".join(f"{p['lqr'][D.index(dj)] * 1e3:.2f}" for dj in rows) + " |")
        L += ["", f"Diagonal smallest in {sum(p[key + '_diagonal_smallest'])} of {len(rows)} columns."]
    L += ["", "### Local-linear check (network Jacobian, the plant's actuator delay and lag)", "",
          "| driver | paper's recipe: max radius, training states | fraction >= 1 | along its map2 run | fraction >= 1 | "
          "ours: max radius, training states | fraction >= 1 | along its map2 run | fraction >= 1 |",
          "|---|---|---|---|---|---|---|---|---|"]
    for d in P:
        a, b = cl["stability"][_PAPER][d], cl["stability"][_OURS][d]
        L.append(f"| {d} | {_f(a['training']['local_spectral_radius_max'])} | {_f(a['training']['fraction_radius_at_least_1'], 3)} | "
                 f"{_f(a['closed_loop']['local_spectral_radius_max'])} | {_f(a['closed_loop']['fraction_radius_at_least_1'], 3)} | "
                 f"{_f(b['training']['local_spectral_radius_max'])} | {_f(b['training']['fraction_radius_at_least_1'], 3)} | "
                 f"{_f(b['closed_loop']['local_spectral_radius_max'])} | {_f(b['closed_loop']['fraction_radius_at_least_1'], 3)} |")
    L += ["", "### Targets", "", "| target | measured | |", "|---|---|---|"]
    L += [f"| {t['target']} | {t['value']} | {_met(t['met'])} |" for t in targets(m)]
    L += ["", "### Discussion (closed loop)", ""] + discussion(m) + [""]
    return L


def discussion(m: dict) -> list[str]:
    """Sentences computed from the metrics (nothing here is printed whatever the numbers say)."""
    cl = m["closed_loop"]
    D, P, te = cl["drivers"], cl["paper_drivers"], cl["test_road"]
    out = []
    better = [d for d in P if cl["per_driver"][d]["ours"]["mean"] < cl["per_driver"][d]["paper"]["rmse_e_y_vs_driver_m"]]
    ratios = {d: cl["per_driver"][d]["ours"]["mean"] / cl["per_driver"][d]["lqr"]["mean"] for d in D
              if cl["per_driver"][d]["lqr"]["mean"]}
    out.append(f"- On {te}, our model is closer to its own driver than the paper's recipe's model for "
               f"{len(better)} of {len(P)} drivers ({', '.join(better) or 'none'}); its distance is "
               + ", ".join(f"{d} {100 * r:.0f} %" for d, r in ratios.items()) + " of plain LQR's distance to the same driver.")
    tgt = [t for t in targets(m) if "noise floor" in t["target"]]
    missed = [t["target"].split(" ")[0] for t in tgt if not t["met"]]
    if tgt:
        out.append(f"- The distance target (max(3 x the driver's noise floor, 0.2 x LQR's distance)) is met for "
                   f"{len(tgt) - len(missed)} of {len(tgt)} drivers" + (f"; missed for {', '.join(missed)}." if missed else "."))
    if cl["test_roads"]:
        ratio_t = {d: cl["per_driver"][d]["test_roads"]["mean"] / cl["per_driver"][d]["lqr_test_roads"]["mean"] for d in D
                   if cl["per_driver"][d]["lqr_test_roads"]["mean"]}
        closer = [d for d, r in ratio_t.items() if r < 1]
        out.append(f"- On the seeded test roads ({', '.join(cl['test_roads'])}) our model is closer to its driver than "
                   f"plain LQR for {len(closer)} of {len(ratio_t)} drivers"
                   + (f" (not for {', '.join(d for d in ratio_t if d not in closer)})" if len(closer) < len(ratio_t) else "")
                   + ".")
    off = [d for d in P if cl["per_driver"][d]["paper"]["max_abs_e_y_m"] > 0.5]
    if off:
        out.append(f"- The paper's recipe's models of {', '.join(off)} reach |e_y| of "
                   + ", ".join(f"{cl['per_driver'][d]['paper']['max_abs_e_y_m']:.2f} m" for d in off)
                   + f" on {te}; ours stay within "
                   + ", ".join(f"{cl['per_driver'][d]['max_abs_e_y']['max']:.2f} m" for d in off) + ".")
    flagged = [d for d in P if (cl["stability"][_PAPER][d]["training"]["fraction_radius_at_least_1"] or 0) > 0]
    ours_flag = [d for d in P if (cl["stability"][_OURS][d]["training"]["fraction_radius_at_least_1"] or 0) > 0
                 or (cl["stability"][_OURS][d]["closed_loop"]["fraction_radius_at_least_1"] or 0) > 0]
    if flagged:
        out.append(f"- Theorem 1 passes every model; the local-linear check flags the paper's recipe for "
                   f"{', '.join(flagged)} (radius >= 1 at "
                   + ", ".join(f"{100 * cl['stability'][_PAPER][d]['training']['fraction_radius_at_least_1']:.1f} %"
                               for d in flagged) + " of their training states)"
                   + (f", and ours for {', '.join(ours_flag)}." if ours_flag else ", and none of ours."))
    c3 = cl["cases"]["case3"]
    pr = c3["paper_training_states"]["e_y_m"]
    te3 = c3["ours_test_states"]["e_y_m"]
    paper3 = float(np.mean(m["cases"]["case3"]["controllers"]["neurodob"]["rmse_e_y_m"]))
    pt = c3["paper_test_states"]["e_y_m"]
    own = c3["paper_on_train_road_rmse_e_y_m"]["mean"]
    ff3 = c3["lqr_ff_on_train_road_rmse_e_y_m"]["mean"]
    out.append(f"- Case 3: the driver's map3 data span e_y {pr[0] * 1e3:+.1f} … {pr[1] * 1e3:+.1f} mm; the paper's "
               f"recipe's closed loop on {te} spans {pt[0] * 1e3:+.1f} … {pt[1] * 1e3:+.1f} mm "
               f"({'outside' if pt[0] < pr[0] or pt[1] > pr[1] else 'inside'} that range) and reaches {paper3:.4f} m, "
               f"and on map3 itself, its training road, {own:.4f} m (LQR+FF {ff3:.4f} m); ours reaches "
               f"{c3['ours_rmse_e_y_m']['mean']:.4f} m on {te}, its test drive spanning "
               f"{te3[0] * 1e3:+.1f} … {te3[1] * 1e3:+.1f} mm.")
    for case, cc in cl["cases"].items():
        ct = m["cases"][case]["controllers"]
        base, drv = float(np.mean(ct["lqr-ff-dob"]["rmse_e_y_m"])), float(np.mean(ct["driver"]["rmse_e_y_m"]))
        ours = cc["ours_rmse_e_y_m"]["mean"]
        if ours > 1.1 * base:
            out.append(f"- {case}: ours reaches {ours:.4f} m, the driver it imitates {drv:.4f} m and LQR+FF+DOB "
                       f"{base:.4f} m ({100 * (ours - base) / base:+.0f} %).")
    p = cl["personalisation"]
    out.append(f"- Personalisation in closed loop: each model is closest to its own driver in "
               f"{sum(p['ours_diagonal_smallest'])} of {len(D)} columns with ours and "
               f"{sum(p['paper_diagonal_smallest'])} of {len(P)} with the paper's recipe; the open-loop replay matrix "
               f"above has {sum(m['personalisation']['diagonal_smallest_in_column'])} of {len(P)}.")
    return out


def closed_loop_figure(out: Path, m: dict) -> list[str]:
    """e_y along the test road for each driver (noise-free), its model of both recipes, and LQR."""
    cl = m.get("closed_loop")
    if not cl:
        return []
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from neurodob.experiments.reproduce.figures import _savefig

    D = cl["paper_drivers"]
    fig, axes = plt.subplots(len(D), 1, figsize=(9, 1.9 * len(D) + 0.6), sharex=True)
    axes = np.atleast_1d(axes)
    for ax, d in zip(axes, D):
        ser = cl["series"]
        ax.plot(ser["lqr"]["s_m"], ser["lqr"]["e_y_m"], color="0.6", lw=0.8, label="plain LQR")
        ax.plot(ser[f"{d}/{_PAPER}"]["s_m"], ser[f"{d}/{_PAPER}"]["e_y_m"], "tab:red", lw=0.9, label="paper's recipe")
        ax.plot(ser[f"{d}/driver"]["s_m"], ser[f"{d}/driver"]["e_y_m"], "k", lw=1.6, label=f"driver {d} (noise off)")
        ax.plot(ser[f"{d}/{_OURS}"]["s_m"], ser[f"{d}/{_OURS}"]["e_y_m"], "tab:blue", lw=0.9, ls="--", label="ours")
        ax.set_ylabel(f"{d}: e_y [m]")
        ax.grid(alpha=0.3)
    axes[0].legend(loc="upper right", fontsize=7, ncol=4)
    axes[-1].set_xlabel(f"arc length along {cl['test_road']} [m]")
    axes[0].set_title(f"e_y along {cl['test_road']}: each driver and its model (trained on {cl['train_road']})")
    fig.tight_layout()
    return [_savefig(fig, out / "fig_closed_loop_e_y.png")]
