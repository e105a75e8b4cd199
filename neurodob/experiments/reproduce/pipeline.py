"""The reproduction end to end: :func:`reproduce` (collect, train, evaluate, personalise, report)."""
from __future__ import annotations

import dataclasses
import json
import time
from pathlib import Path

import numpy as np

from neurodob.io import atomic_write
from neurodob.experiments.reproduce.config import CASES, CONTROLLERS, ReproduceConfig, diagonal_best
from neurodob.experiments.reproduce.figures import make_figures, make_video
from neurodob.experiments.reproduce.jobs import (CollectJob, EvalJob, PersonalJob, TrainJob, collect_job, cpu_time_s,
                                                 eval_job, personal_job, train_job)
from neurodob.experiments.reproduce.baselines import run_sections, section_figures
from neurodob.experiments.reproduce.closed_loop import closed_loop_figure, closed_loop_section, learn_job, learn_jobs
from neurodob.experiments.reproduce.report import render_report


def _call(pair):
    """``fn(job)`` for a ``(fn, job)`` pair: one pool stage runs jobs of several kinds (fn top-level, so picklable)."""
    fn, job = pair
    return fn(job)


def reproduce(out_dir: str | Path = "out/reproduce", config: ReproduceConfig = ReproduceConfig(),
              progress: bool = True) -> dict:
    """Run everything; returns the metrics dict (also written to ``out_dir/metrics.json``)."""
    from tqdm.auto import tqdm

    from neurodob.experiments.parallel import parallel_map

    t_start = time.perf_counter()
    out = Path(out_dir)
    (out / "data").mkdir(parents=True, exist_ok=True)
    (out / "models").mkdir(parents=True, exist_ok=True)
    c = config
    seeds = [c.base_seed + k for k in range(c.seeds)]
    W = c.workers
    stages = tqdm(total=6, desc="reproduce", disable=None if progress else True)
    stage_end_s: dict[str, float] = {}   # wall time [s] from the start at which each stage ended

    # 1. data: D0 on map1 and map3; every personal driver on the personalisation training road
    collect_jobs = {}
    for road in sorted({r for r, _ in CASES.values()}):
        collect_jobs[(road, c.driver)] = road
    for d in c.drivers:
        collect_jobs.setdefault((c.personal_train_road, d), c.personal_train_road)
        collect_jobs.setdefault((c.personal_test_road, d), c.personal_test_road)
    jobs = [CollectJob(road=r, driver=d, plant=c.plant, duration_s=c.collect_duration_s, seed=c.base_seed, sensors=c.sensors,
                       out=str(out / "data" / f"{r}_{d}.npz")) for (r, d) in collect_jobs]
    # the compared sensor profile (c.compare_sensors): the cases' driver's data as the car logs them through it
    cmp, tag = _compared(c)
    cmp_keys = [(r, c.driver) for r in sorted({r for r, _ in CASES.values()})] if cmp else []
    jobs += [CollectJob(road=r, driver=d, plant=c.plant, duration_s=c.collect_duration_s, seed=c.base_seed, sensors=cmp,
                        out=str(out / "data" / f"{r}_{d}_{tag}.npz")) for (r, d) in cmp_keys]
    done = parallel_map(collect_job, jobs, W, "collect", progress)
    paths = dict(zip(collect_jobs, done))
    cmp_paths = dict(zip(cmp_keys, done[len(collect_jobs):]))
    from neurodob.controllers.lqr import LQRDesign
    from neurodob.learning.logs import import_log
    from neurodob.vehicle.plant_config import load_plant
    from neurodob.sim.collect import EXAMPLE_LOG
    from neurodob.learning.dataset import load_dataset, save_dataset
    log_ds = import_log(EXAMPLE_LOG, LQRDesign(load_plant(c.plant)))
    if c.log_duration_s is not None:
        keep = log_ds["time_s"] <= log_ds["time_s"][0] + c.log_duration_s
        log_ds = dataclasses.replace(log_ds, columns={k: v[keep] for k, v in log_ds.columns.items()})
    log_path = str(out / "data" / "highway_log.npz")
    save_dataset(log_path, log_ds.columns, log_ds.metadata)
    stage_end_s["collect"] = time.perf_counter() - t_start
    stages.update()

    # 2. training: per case road x seed, per personal driver (base seed), the log model (base seed)
    train_jobs: dict[tuple, TrainJob] = {}  # key -> job
    for road in ("map1", "map3"):
        for s in seeds:
            train_jobs[("case", road, s)] = TrainJob(
                data=(paths[(road, c.driver)],), seed=s, max_epochs=c.max_epochs,
                out=str(out / "models" / f"neurodob_{road}_{c.driver}_s{s}.pt"))
    for d in c.drivers:
        if d == c.driver and c.personal_train_road == "map1":
            continue  # the case model of seed 0 is that driver's model
        train_jobs[("personal", d)] = TrainJob(
            data=(paths[(c.personal_train_road, d)],), seed=c.base_seed, max_epochs=c.max_epochs,
            out=str(out / "models" / f"neurodob_{c.personal_train_road}_{d}_s{c.base_seed}.pt"))
    if c.personal_ablation_features:
        for d in c.drivers:
            train_jobs[("personal+", d)] = TrainJob(
                data=(paths[(c.personal_train_road, d)],), seed=c.base_seed, max_epochs=c.max_epochs,
                extra_features=tuple(c.personal_ablation_features),
                out=str(out / "models" / f"neurodob_{c.personal_train_road}_{d}_s{c.base_seed}"
                                         f"_{'+'.join(c.personal_ablation_features)}.pt"))
    train_jobs[("log",)] = TrainJob(data=(log_path,), seed=c.base_seed, max_epochs=c.max_epochs,
                                    time_fraction=c.log_train_fraction,
                                    out=str(out / "models" / "neurodob_highway_log.pt"))
    for road, _ in cmp_keys:   # the paper's recipe on the data logged through the compared sensors
        for s in seeds:
            train_jobs[("case", road, s, tag)] = TrainJob(
                data=(cmp_paths[(road, c.driver)],), seed=s, max_epochs=c.max_epochs,
                out=str(out / "models" / f"neurodob_{road}_{c.driver}_s{s}_{tag}.pt"))
    # ours (closed-loop aggregation) needs none of the paper's data or models: its jobs share this pool stage,
    # the paper's trainings first (the longest jobs first keeps both cores busy to the end)
    learn_keys, learn_list = learn_jobs(c, seeds, out)
    t_train, c_train = time.perf_counter(), cpu_time_s()
    done = parallel_map(_call, [(train_job, j) for j in train_jobs.values()] + [(learn_job, j) for j in learn_list],
                        W, "train + learn", progress)
    trained = done[:len(train_jobs)]
    learned = dict(zip(learn_keys, done[len(train_jobs):]))
    learned["timing_s"] = {"wall": time.perf_counter() - t_train, "cpu": cpu_time_s() - c_train,
                           "shared_with": "the paper's training (one pool stage)"}
    models = dict(zip(train_jobs, trained))
    personal_models = {d: models.get(("personal", d)) or models[("case", c.personal_train_road, c.base_seed)]
                       for d in c.drivers}
    stage_end_s["train + learn"] = time.perf_counter() - t_start
    stages.update()

    # 3. closed-loop evaluation per case, controller and seed (seed 0 trajectories kept for plots)
    eval_jobs = []
    for sensors, key in ((c.sensors, ()), (cmp, (tag,))) if cmp else ((c.sensors, ()),):
        for case, (train_road, test_road) in CASES.items():
            for s in seeds:
                for name in CONTROLLERS:
                    eval_jobs.append(EvalJob(
                        case=case, road=test_road, controller=name, plant=c.plant, driver=c.driver, seed=s,
                        duration_s=c.eval_duration_s,
                        model=models[("case", train_road, s, *key)]["path"] if name == "neurodob" else None,
                        shadow_drivers=(c.driver,), keep=s == seeds[0] and not key, sensors=sensors))
    done = parallel_map(eval_job, eval_jobs, W, "evaluate", progress)
    evals = [e for e in done if e.job.sensors == c.sensors]
    cmp_evals = [e for e in done if e.job.sensors != c.sensors]
    stage_end_s["evaluate"] = time.perf_counter() - t_start
    stages.update()

    # 4. steering experiment on the log (open loop, held-out part)
    steering = steering_experiment(log_path, models[("log",)]["path"], c.log_train_fraction)
    stage_end_s["steering experiment"] = time.perf_counter() - t_start
    stages.update()

    # 5. personalisation: model i replayed on driver j's held-out drive of the test road
    logs = [paths[(c.personal_test_road, d)] for d in c.drivers]
    pjobs = [PersonalJob(model=personal_models[d]["path"], logs=tuple(logs)) for d in c.drivers]
    if c.personal_ablation_features:
        pjobs += [PersonalJob(model=models[("personal+", d)]["path"], logs=tuple(logs)) for d in c.drivers]
    rows = parallel_map(personal_job, pjobs, W, "personalise", progress)
    matrix, matrix_ablation = rows[:len(c.drivers)], rows[len(c.drivers):]
    lqr_row = [float(np.sqrt(np.mean((load_dataset(p)["delta_lqr"] - load_dataset(p)["delta_d"]) ** 2)))
               for p in logs]
    # the baselines' sections (reproduce/baselines.py): the LQR trade-off and many roads with bootstrap intervals
    # ours (reproduce/closed_loop/): trained by closed-loop aggregation, then in the baselines' sections too
    ours_map1 = [learned[(c.driver, c.personal_train_road, s)]["path"] for s in seeds]
    baseline_sections = run_sections(c, {"neurodob": [models[("case", "map1", s)]["path"] for s in seeds],
                                         "neurodob learn": ours_map1}, W, progress)
    # the same sections under the compared sensors (the paper's recipe trained on their data; ours is not)
    sensing = None
    if cmp:
        sensing = {"sensors": cmp, "name": tag, "cases": _case_metrics(cmp_evals, models, c, seeds, (tag,)),
                   **run_sections(dataclasses.replace(c, sensors=cmp),
                                  {"neurodob": [models[("case", "map1", s, tag)]["path"] for s in seeds]}, W, progress)}
    # the closed-loop section: the paper's recipe and ours side by side
    closed_loop = closed_loop_section(c, paths, models, personal_models, seeds, learned, W, progress, out)
    stage_end_s["personalisation, sections, closed loop"] = time.perf_counter() - t_start
    stages.update()

    # 6. metrics, figures, video, report
    metrics = {"config": dataclasses.asdict(c), "seeds": seeds, "cases": _case_metrics(evals, models, c, seeds)}
    series = {(e.job.case, e.job.controller): e.trajectory for e in evals if e.trajectory is not None}
    metrics["steering_experiment"] = steering
    metrics["personalisation"] = {"drivers": list(c.drivers), "train_road": c.personal_train_road,
                                  "test_road": c.personal_test_road, "rmse_steer_rad": matrix,
                                  "rmse_steer_lqr_rad": lqr_row,
                                  "ablation_features": list(c.personal_ablation_features),
                                  "rmse_steer_rad_ablation": matrix_ablation,
                                  "diagonal_smallest_in_column": diagonal_best(matrix),
                                  "diagonal_smallest_in_column_ablation": diagonal_best(matrix_ablation)}
    metrics.update(baseline_sections)
    metrics["sensing_comparison"] = sensing
    metrics.update(closed_loop)
    figures = make_figures(out, series, metrics, c) + section_figures(out, metrics) + closed_loop_figure(out, metrics)
    metrics["figures"] = figures
    try:
        metrics["video"] = make_video(out, series, c)
    except Exception as exc:  # the report still stands without the clip; say why
        metrics["video"] = None
        metrics["video_error"] = f"{type(exc).__name__}: {exc}"
    metrics["wall_time_s"] = time.perf_counter() - t_start
    metrics["stage_end_s"] = stage_end_s
    write_json(out / "metrics.json", metrics)
    report = render_report(metrics)
    atomic_write(out / "report.md", lambda fh: fh.write(report), mode="w")
    stages.update()
    stages.close()
    return metrics


def _compared(c) -> tuple[str | None, str | None]:
    """``(c.compare_sensors, its profile's name)``, or ``(None, None)`` when there is none or it is ``c.sensors``."""
    if not c.compare_sensors or c.compare_sensors == c.sensors:
        return None, None
    from neurodob.sensing import load_sensors

    return c.compare_sensors, load_sensors(c.compare_sensors).name


def _case_metrics(evals, models: dict, c, seeds, key: tuple = ()) -> dict:
    """Per case: the roads, each controller's metrics per seed (lists in seed order) and the training records."""
    cases = {}
    for case, (train_road, test_road) in CASES.items():
        ctrls = {}
        for name in CONTROLLERS:
            rows = [e.metrics for e in evals if e.job.case == case and e.job.controller == name]
            ctrls[name] = {"rmse_e_y_m": [m["rmse_e_y_m"] for m in rows],
                           "rmse_e_psi_rad": [m["rmse_e_psi_rad"] for m in rows],
                           "max_abs_e_y_m": [m["max_abs_e_y_m"] for m in rows],
                           "rmse_steer_rad": [m["rmse_steer_rad"] for m in rows],
                           "rms_steer_rate_radps": [m["rms_steer_rate_radps"] for m in rows],
                           "rmse_steer_vs_driver_rad": [m[f"rmse_steer_vs_{c.driver}_rad"] for m in rows],
                           "termination": [m["termination"] for m in rows]}
        cases[case] = {"train_road": train_road, "test_road": test_road, "controllers": ctrls,
                       "training": [models[("case", train_road, s, *key)] for s in seeds]}
    return cases


def steering_experiment(log_path: str, model_path: str, train_fraction: float) -> dict:
    """Open-loop steering RMSE of LQR and LQR+NeuroDOB against the logged driver, on the held-out part."""
    from neurodob.learning.dataset import Dataset, load_dataset
    from neurodob.learning.logs import replay, replay_features
    from neurodob.learning.runtime import BoundedCompensation

    ds = load_dataset(log_path)
    t = ds["time_s"]
    test = t > t[0] + train_fraction * (t[-1] - t[0])
    held = Dataset({k: v[test] for k, v in ds.columns.items()}, ds.metadata, ds.path)
    comp = BoundedCompensation.from_checkpoint(model_path)
    res = replay(held, comp)
    S = replay_features(held, comp.features)
    res["series"] = {"time_s": held["time_s"].tolist(), "driver": held["delta_d"].tolist(),
                     "lqr": held["delta_lqr"].tolist(),
                     "neurodob": (held["delta_lqr"] + comp.batch(S)).tolist()}
    res["train_fraction"] = train_fraction
    res["mean_speed_mps"] = float(np.mean(ds["speed_mps"]))
    return res


def write_json(path: Path, obj) -> None:
    def default(o):
        if isinstance(o, np.ndarray):
            return o.tolist()
        if isinstance(o, (np.floating, np.integer)):
            return o.item()
        return str(o)

    text = json.dumps(obj, indent=1, default=default, allow_nan=True)
    atomic_write(path, lambda fh: fh.write(text), mode="w")
