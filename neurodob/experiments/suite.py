"""Task-suite evaluation (``neurodob suite``): controllers on the registered dm_control tasks.

Evaluated the way users of dm_control evaluate agents: every episode goes through the
``dm_control.rl.control.Environment`` of ``tasks.load`` (not the lean runner), its return is the sum
of the task's rewards, and the suite reports per task and controller the mean episode return, the
e_y RMSE and the lane departures (episodes the task ended because the car's body crossed a lane
line).

Episode ``e`` of a task with base seed ``seed`` is exactly the hand-driven run::

    s = episode_seed(seed, e)
    env = tasks.load(domain, task, task_kwargs={"random": s})          # (+ "time_limit": T if given)
    ts = env.reset()
    ctrl.reset(env.physics.road(), s)
    while not ts.last():
        u = ctrl.step(env.physics.signals())                          # road-wheel angle [rad]
        ts = env.step([u / max_angle if normalised action else u])

(:func:`run_episode`). The controllers are designed on the task's own plant configuration, so a
task at 80 km/h gets controllers designed at 80 km/h. Each episode is one job of the sweep engine
(:func:`neurodob.experiments.sweep.run_jobs`): results go to ``OUT/results.jsonl`` as they finish
and a killed evaluation resumes where it stopped.
"""
from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import time
import traceback
from dataclasses import dataclass
from pathlib import Path

import numpy as np

__all__ = ["SuiteJob", "episode_seed", "select_tasks", "suite_jobs", "run_episode", "run_suite_job",
           "run_suite", "summarise_suite", "format_suite", "DEFAULT_CONTROLLERS"]

DEFAULT_CONTROLLERS = ("lqr", "lqr-ff", "dob", "lqr-ff-dob", "preview", "preview-dob")


def episode_seed(seed: int, episode: int) -> int:
    """The task's ``random`` and the controller's reset seed for episode ``episode`` of base ``seed``."""
    return int(np.random.SeedSequence([int(seed), int(episode)]).generate_state(1)[0] & 0x7FFFFFFF)


def select_tasks(names: list[str] | None) -> list[tuple[str, str]]:
    """(domain, task) pairs for tags, ``task`` or ``domain/task`` names (None: every registered task)."""
    from neurodob import tasks
    from neurodob.errors import ConfigError

    if not names:
        return list(tasks.ALL_TASKS)
    out = []
    for n in names:
        if n in tasks.TASKS_BY_TAG:
            found = list(tasks.TASKS_BY_TAG[n])
        elif "/" in n:
            d, t = n.split("/", 1)
            found = [(d, t)] if (d, t) in tasks.ALL_TASKS else []
        else:
            found = [(d, t) for d, t in tasks.ALL_TASKS if t == n]
        if not found:
            raise ConfigError(f"--tasks: {n!r} is neither a tag ({', '.join(tasks.ALL_TAGS)}) nor a task "
                              f"({', '.join(t for _, t in tasks.ALL_TASKS)})")
        out += [p for p in found if p not in out]
    return out


@dataclass(frozen=True)
class SuiteJob:
    """One episode of one controller on one task (picklable; ``run_id`` hashes it)."""

    controller: str              # label
    controller_name: str         # make_controller name
    model: str | None
    model_sha256: str
    domain: str
    task: str
    episode: int
    seed: int
    time_limit_s: float | None = None

    @property
    def run_id(self) -> str:
        text = json.dumps(dataclasses.asdict(self), sort_keys=True, separators=(",", ":"))
        return "suite-" + hashlib.sha256(text.encode()).hexdigest()[:16]


def suite_jobs(controllers, task_pairs, episodes: int, seed: int = 0, time_limit_s: float | None = None) -> list[SuiteJob]:
    """Jobs for ``controllers`` (``ControllerEntry`` s) x tasks x episodes, in a fixed order."""
    jobs = []
    for c in controllers:
        digest = hashlib.sha256(Path(c.model).read_bytes()).hexdigest() if c.model else ""
        for d, t in task_pairs:
            for e in range(episodes):
                jobs.append(SuiteJob(c.label, c.name, c.model, digest, d, t, e, int(seed), time_limit_s))
    return jobs


def run_episode(env, controller, seed: int) -> dict:
    """Drive one episode of ``env`` (a dm_control Environment of the lane_keeping domain) with
    ``controller``; returns its return, e_y RMSE [m], steps, termination and lane departure."""
    physics = env.physics
    spec = env.action_spec()
    scale = 1.0 / physics.plant.max_steer_rad if spec.name == "steer_normalised" else 1.0
    ts = env.reset()
    controller.reset(physics.road(), seed)
    action = np.zeros(1)
    ret, sq, n = 0.0, 0.0, 0
    while not ts.last():
        action[0] = controller.step(physics.signals()) * scale
        ts = env.step(action)
        ret += float(ts.reward)
        e = physics.lateral_error()
        sq += e * e
        n += 1
    reason = physics.termination_reason or "time_limit"
    return {"return": ret, "rmse_e_y_m": math.sqrt(sq / n) if n else math.nan, "steps": n,
            "termination": reason, "lane_departures": int(reason == "left_lane"),
            "discount": float(ts.discount)}


def run_suite_job(job: SuiteJob) -> dict:
    """The sweep engine's job function: build the task's environment and controller, run the episode."""
    t0 = time.perf_counter()
    rec = {"run_id": job.run_id, "spec": dataclasses.asdict(job)}
    try:
        from neurodob import tasks
        from neurodob.controllers import make_controller

        s = episode_seed(job.seed, job.episode)
        kw = {"random": s}
        if job.time_limit_s is not None:
            kw["time_limit"] = job.time_limit_s
        env = tasks.load(job.domain, job.task, task_kwargs=kw)
        ctrl = make_controller(job.controller_name, plant=env.physics.plant.cfg, model=job.model)
        rec.update(status="ok", metrics=run_episode(env, ctrl, s))
    except Exception as exc:  # recorded, not fatal to the suite
        rec.update(status="error", error=f"{type(exc).__name__}: {exc}", traceback=traceback.format_exc(limit=6))
    rec["timing"] = {"wall_s": time.perf_counter() - t0}
    return rec


def summarise_suite(jobs: list[SuiteJob], records: dict) -> dict:
    """Per (task, controller): mean and sd of the return and e_y RMSE, lane departures, episodes done."""
    rows: dict = {}
    for j in jobs:
        r = records.get(j.run_id)
        key = (f"{j.domain}/{j.task}", j.controller)
        row = rows.setdefault(key, {"task": key[0], "controller": j.controller, "episodes": 0, "returns": [],
                                    "rmse_e_y_m": [], "lane_departures": 0, "steps": []})
        if r is None:
            continue
        m = r["metrics"]
        row["episodes"] += 1
        row["returns"].append(m["return"])
        row["rmse_e_y_m"].append(m["rmse_e_y_m"])
        row["steps"].append(m["steps"])
        row["lane_departures"] += m["lane_departures"]
    out = []
    for row in rows.values():
        def ms(v):
            a = np.asarray(v, float)
            return {"mean": float(a.mean()) if a.size else math.nan,
                    "std": float(a.std(ddof=1)) if a.size > 1 else 0.0}
        out.append({**{k: row[k] for k in ("task", "controller", "episodes", "lane_departures")},
                    "return": ms(row["returns"]), "rmse_e_y_m": ms(row["rmse_e_y_m"]),
                    "returns": row["returns"], "steps": row["steps"]})
    tasks_, ctrls = [], []
    for j in jobs:
        t = f"{j.domain}/{j.task}"
        if t not in tasks_:
            tasks_.append(t)
        if j.controller not in ctrls:
            ctrls.append(j.controller)
    return {"tasks": tasks_, "controllers": ctrls, "rows": out,
            "episodes_per_task": max((j.episode for j in jobs), default=-1) + 1,
            "complete": all(j.run_id in records for j in jobs)}


def format_suite(summ: dict) -> str:
    """Markdown: one table of mean episode returns (tasks x controllers), one of e_y RMSE and departures."""
    idx = {(r["task"], r["controller"]): r for r in summ["rows"]}
    ctrls = summ["controllers"]
    n = summ["episodes_per_task"]
    L = [f"### mean episode return ({n} episode(s) per task; reward in [0, 1] per 0.01 s step)", "",
         "| task | " + " | ".join(ctrls) + " |", "|---|" + "---|" * len(ctrls)]
    for t in summ["tasks"]:
        L.append(f"| {t} | " + " | ".join(_fmt(idx[(t, c)]["return"], ".1f") for c in ctrls) + " |")
    L += ["", "### e_y RMSE [mm] (lane departures, if any)", "", "| task | " + " | ".join(ctrls) + " |",
          "|---|" + "---|" * len(ctrls)]
    for t in summ["tasks"]:
        cells = []
        for c in ctrls:
            r = idx[(t, c)]
            v = r["rmse_e_y_m"]
            cell = _fmt({"mean": v["mean"] * 1e3, "std": v["std"] * 1e3}, ".2f")
            if r["lane_departures"]:
                cell += f" ({r['lane_departures']} departed)"
            cells.append(cell)
        L.append(f"| {t} | " + " | ".join(cells) + " |")
    return "\n".join(L) + "\n"


def _fmt(v: dict, fmt: str) -> str:
    if not math.isfinite(v["mean"]):
        return "—"
    return format(v["mean"], fmt) + (f" ± {format(v['std'], fmt)}" if v["std"] else "")


def run_suite(controllers, task_pairs, out_dir: str | Path, episodes: int = 3, seed: int = 0,
              time_limit_s: float | None = None, workers: int | None = None, progress: bool | None = None,
              on_result=None) -> dict:
    """Run (or resume) the evaluation into ``out_dir``; write ``suite.md`` and ``suite.json``; return the summary."""
    from neurodob.experiments.sweep import RESULTS_FILE, latest_ok, read_results, run_jobs
    from neurodob.io import atomic_write, output_folder

    out = Path(out_dir)
    jobs = suite_jobs(controllers, task_pairs, episodes, seed, time_limit_s)
    with output_folder(out):   # a full disk leaves nothing this run created
        stats = run_jobs(jobs, out, fn=run_suite_job, workers=workers, progress=progress, on_result=on_result,
                         desc="suite")
        ids = {j.run_id for j in jobs}
        recs = {r["run_id"]: r for r in latest_ok(read_results(out / RESULTS_FILE), ids)}
        summ = summarise_suite(jobs, recs)
        summ.update(seed=seed, time_limit_s=time_limit_s, stats=stats)
        text = f"# Task suite: {len(summ['tasks'])} task(s), seed {seed}\n\n" + format_suite(summ)
        atomic_write(out / "suite.md", lambda fh: fh.write(text.encode()))
        atomic_write(out / "suite.json", lambda fh: fh.write(json.dumps(summ, indent=2, sort_keys=True).encode()))
    return summ
