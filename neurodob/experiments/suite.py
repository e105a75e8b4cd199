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

Controllers are built-in names, plug-ins (``FILE.py:Class``, a :class:`neurodob.Controller`) or
``driver`` with a driver specification (a profile, a YAML file or a plug-in :class:`neurodob.Driver`).
With ``sensors`` (a profile name or file, :mod:`neurodob.sensing`) every episode's task is loaded with
that ``sensors`` option: its observations and ``task.signals_seen`` come through the sensors (seeded from
the episode seed) and every controller but a human driver (``perceives_road``) reads them; the return,
e_y and steering metrics stay on the true state.

Steering effort, per episode, on the applied road-wheel angle delta [rad] at the control period dt:
``rms_steer_rate_radps`` = RMS of (delta[k+1] - delta[k]) / dt [rad/s] and
``steer_total_variation_rad`` = sum |delta[k+1] - delta[k]| [rad] (the total angle the wheels travelled).

Deterministic tasks: a task whose episodes do not depend on the seed (the task's ``deterministic``,
:func:`task_ignores_seed`) run
with a controller that has no noise of its own gives the same episode for every seed; the suite runs
it once and says so (``deterministic`` in the summary, "1 (deterministic)" in the report) instead of
repeating one run (not under noisy sensors, seeded per episode); or, with ``random_start``, loads it with
the task option ``random_start=True`` (the ``*_normalised`` tasks' random start) so that its episodes
differ, and says that instead. Intervals are 95 % Student-t intervals of the mean over the episodes.

Outputs: ``suite.md`` (tables), ``suite.json`` (the summary), ``report.md`` (a comparison per task with
intervals and a ranking) and ``plots/<domain>_<task>.png`` (per task: return, e_y RMSE and steering
rate per controller, with intervals).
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
           "run_suite", "summarise_suite", "format_suite", "format_report", "task_ignores_seed", "interval95",
           "DEFAULT_CONTROLLERS", "SUITE_METRICS"]

DEFAULT_CONTROLLERS = ("lqr", "lqr-ff", "dob", "lqr-ff-dob", "preview", "preview-dob")
# (key, title, scale to the shown unit, format, True when larger is better)
SUITE_METRICS = (("return", "episode return", 1.0, ".1f", True),
                 ("rmse_e_y_m", "e_y RMSE [mm]", 1e3, ".2f", False),
                 ("rms_steer_rate_radps", "steering-rate RMS [mrad/s]", 1e3, ".1f", False),
                 ("steer_total_variation_rad", "steering total variation [rad]", 1.0, ".3f", False))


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
    # fields added later: hashed only when they differ from their defaults (older results keep their ids)
    driver: str | None = None       # driver specification of the ``driver`` controller
    options_json: str = "{}"        # controller options (a plug-in's constructor keywords)
    sensors: str | None = None      # sensor profile the controller reads through (None: the true state)
    inputs_sha256: str = ""         # digest of the plug-in, driver and sensor files behind the job
    random_start: bool = False      # the task's random_start option (a deterministic task's episodes then differ)

    @property
    def run_id(self) -> str:
        d = dataclasses.asdict(self)
        for f in dataclasses.fields(self):
            if f.name in _LATER_FIELDS and d[f.name] == f.default:
                del d[f.name]
        text = json.dumps(d, sort_keys=True, separators=(",", ":"))
        return "suite-" + hashlib.sha256(text.encode()).hexdigest()[:16]


_LATER_FIELDS = ("driver", "options_json", "sensors", "inputs_sha256", "random_start")


def _inputs_digest(c, driver: str | None, sensors: str | None) -> str:
    """SHA-256 over the plug-in controller's file, the driver's files and the sensor profile ("" when none)."""
    from neurodob.config import resolve_named_file
    from neurodob.experiments.sweep.runs import _driver_files, _file_digest, plugin_file
    from neurodob.plugins import is_entry

    parts = []
    if is_entry(c.name):
        f = plugin_file(c.name)
        if f is not None:
            parts.append(("controller", f))
    if c.name == "driver" and driver is not None:
        parts += [("driver", f) for f in _driver_files(driver)]
    if sensors is not None:
        from neurodob.sensing.config import SENSOR_DIR

        parts.append(("sensors", resolve_named_file(sensors, SENSOR_DIR, "sensor profile")))
    if not parts:
        return ""
    h = hashlib.sha256()
    for name, path in parts:
        h.update(f"{name}:{_file_digest(Path(path))};".encode())
    return h.hexdigest()


def interval95(values) -> dict:
    """``mean``, sample ``std`` and the 95 % Student-t interval of the mean (``lo``, ``hi``; equal to the mean
    for one value) of ``values``; ``n`` the count."""
    a = np.asarray([v for v in values if v is not None], float)
    n = int(a.size)
    if n == 0:
        return {"mean": math.nan, "std": 0.0, "lo": math.nan, "hi": math.nan, "n": 0}
    m = float(a.mean())
    if n == 1:
        return {"mean": m, "std": 0.0, "lo": m, "hi": m, "n": 1}
    from scipy.stats import t

    sd = float(a.std(ddof=1))
    half = float(t.ppf(0.975, n - 1)) * sd / math.sqrt(n)
    return {"mean": m, "std": sd, "lo": m - half, "hi": m + half, "n": n}


def task_ignores_seed(domain: str, task: str) -> bool:
    """True when episodes of ``domain/task`` do not depend on the episode seed: the task's own
    ``deterministic`` (no road drawn per episode, a fixed start, no gusts, exact sensors; the
    ``deterministic`` tag, :data:`neurodob.tasks.DETERMINISTIC`)."""
    from neurodob import tasks

    return (domain, task) in tasks.DETERMINISTIC


def suite_jobs(controllers, task_pairs, episodes: int, seed: int = 0, time_limit_s: float | None = None,
               driver: str | None = None, sensors: str | None = None, once=frozenset(),
               random_start=frozenset()) -> list[SuiteJob]:
    """Jobs for ``controllers`` (``ControllerEntry`` s) x tasks x episodes, in a fixed order.

    ``driver``: the driver specification of the ``driver`` controller; ``sensors``: the sensor profile every
    controller reads through; ``once``: (controller label, domain, task) triples that run one episode only
    (a deterministic task with a noise-free controller); ``random_start``: (domain, task) pairs loaded with
    the task option ``random_start=True`` (the ``*_normalised`` tasks' random start)."""
    jobs = []
    for c in controllers:
        digest = hashlib.sha256(Path(c.model).read_bytes()).hexdigest() if c.model else ""
        drv = driver if c.name == "driver" else None
        extra = {"driver": drv, "options_json": json.dumps(c.options or {}, sort_keys=True), "sensors": sensors,
                 "inputs_sha256": _inputs_digest(c, drv, sensors)}
        for d, t in task_pairs:
            for e in range(1 if (c.label, d, t) in once else episodes):
                jobs.append(SuiteJob(c.label, c.name, c.model, digest, d, t, e, int(seed), time_limit_s, **extra,
                                     random_start=(d, t) in random_start))
    return jobs


def run_episode(env, controller, seed: int) -> dict:
    """Drive one episode of ``env`` (a dm_control Environment of the lane_keeping domain) with
    ``controller`` through :class:`neurodob.tasks.ControllerPolicy` (the road, the signals it reads, the
    action scale; on a task with ``sensors`` the controller reads ``task.signals_seen(physics)``, a human
    driver with ``perceives_road`` the exact state), as :func:`neurodob.tasks.run_episode` does.

    Returns the episode's return, e_y RMSE [m], steering effort (``rms_steer_rate_radps`` [rad/s],
    ``steer_total_variation_rad`` [rad], on the applied road-wheel angle), steps, termination and lane
    departure; on a task with non-ideal sensors also ``rmse_estimate_e_y_m`` (the e_y the sensors reported
    against the truth [m]) and ``lane_lost_fraction``. Every other metric is on the true state."""
    from neurodob.signals import E_Y
    from neurodob.sim.termination import Termination
    from neurodob.tasks import ControllerPolicy

    physics, task = env.physics, env.task
    policy = ControllerPolicy(env, controller)
    ts = env.reset()
    policy.reset(seed)
    sensed = getattr(task, "sensors", None) is not None
    dt = physics.plant.control_timestep_s
    ret, sq, n = 0.0, 0.0, 0
    rate_sq, tv = 0.0, 0.0
    est_sq, lost = 0.0, 0
    prev = physics.steer_applied()
    while not ts.last():
        if sensed:   # what the sensors report this step (stepped once per step, however often asked)
            d = float(task.signals_seen(physics)[E_Y]) - physics.lateral_error()
            est_sq += d * d
            lost += bool(task.sensors.lane_lost)
        ts = env.step(policy())
        ret += float(ts.reward)
        e = physics.lateral_error()
        sq += e * e
        u = physics.steer_applied()
        du = u - prev
        prev = u
        rate_sq += du * du
        tv += abs(du)
        n += 1
    reason = physics.termination_reason or Termination.TIME_LIMIT
    out = {"return": ret, "rmse_e_y_m": math.sqrt(sq / n) if n else math.nan, "steps": n,
           "rms_steer_rate_radps": math.sqrt(rate_sq / n) / dt if n else math.nan,
           "steer_total_variation_rad": tv,
           "termination": reason, "lane_departures": int(reason == Termination.LEFT_LANE),
           "discount": float(ts.discount)}
    if sensed:
        out["rmse_estimate_e_y_m"] = math.sqrt(est_sq / n) if n else math.nan
        out["lane_lost_fraction"] = lost / n if n else math.nan
    return out


def run_suite_job(job: SuiteJob) -> dict:
    """The sweep engine's job function: build the task's environment and controller, run the episode."""
    t0 = time.perf_counter()
    rec = {"run_id": job.run_id, "spec": dataclasses.asdict(job)}
    try:
        from neurodob import tasks
        from neurodob.controllers import load_driver, make_controller

        s = episode_seed(job.seed, job.episode)
        kw = {"random": s}
        if job.time_limit_s is not None:
            kw["time_limit"] = job.time_limit_s
        if job.sensors is not None:
            kw["sensors"] = job.sensors      # the task's own sensors: observations and signals_seen through them
        if job.random_start:
            kw["random_start"] = True
        env = tasks.load(job.domain, job.task, task_kwargs=kw)
        driver = None if job.driver is None else load_driver(job.driver)
        ctrl = make_controller(job.controller_name, plant=env.physics.plant.cfg, model=job.model, driver=driver,
                               **json.loads(job.options_json))
        rec.update(status="ok", metrics=run_episode(env, ctrl, s))
    except Exception as exc:  # recorded, not fatal to the suite
        rec.update(status="error", error=f"{type(exc).__name__}: {exc}", traceback=traceback.format_exc(limit=6))
    rec["timing"] = {"wall_s": time.perf_counter() - t0}
    return rec


_PER_EPISODE = ("return", "rmse_e_y_m", "rms_steer_rate_radps", "steer_total_variation_rad", "steps",
                "rmse_estimate_e_y_m")


def summarise_suite(jobs: list[SuiteJob], records: dict, deterministic=frozenset()) -> dict:
    """Per (task, controller): mean, sd and 95 % interval (:func:`interval95`) of the return, the e_y RMSE
    [m] and the steering effort (``rms_steer_rate_radps`` [rad/s], ``steer_total_variation_rad`` [rad]),
    lane departures, episodes done, and ``deterministic`` (the pair ran once: ``deterministic`` holds its
    (controller label, domain, task))."""
    rows: dict = {}
    for j in jobs:
        r = records.get(j.run_id)
        key = (f"{j.domain}/{j.task}", j.controller)
        row = rows.setdefault(key, {"task": key[0], "controller": j.controller, "episodes": 0, "lane_departures": 0,
                                    "deterministic": (j.controller, j.domain, j.task) in deterministic,
                                    "random_start": j.random_start,
                                    **{k: [] for k in _PER_EPISODE}})
        if r is None:
            continue
        m = r["metrics"]
        row["episodes"] += 1
        for k in _PER_EPISODE:
            if m.get(k) is not None:
                row[k].append(m[k])
        row["lane_departures"] += m["lane_departures"]
    out = []
    for row in rows.values():
        entry = {k: row[k] for k in ("task", "controller", "episodes", "lane_departures", "deterministic",
                                     "random_start")}
        for k, *_ in SUITE_METRICS:
            entry[k] = interval95(row[k])
        if row["rmse_estimate_e_y_m"]:
            entry["rmse_estimate_e_y_m"] = interval95(row["rmse_estimate_e_y_m"])
        entry["returns"], entry["steps"] = row["return"], row["steps"]
        out.append(entry)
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
    """Markdown: one table per metric (tasks x controllers; mean ± sd over the episodes): the episode return,
    e_y RMSE (with lane departures), steering-rate RMS and steering total variation."""
    idx = {(r["task"], r["controller"]): r for r in summ["rows"]}
    ctrls = summ["controllers"]
    n = summ["episodes_per_task"]
    det = any(r["deterministic"] for r in summ["rows"])
    note = f"{n} episode(s) per task" + ("; * : deterministic, run once" if det else "")
    L = []
    for key, title, scale, fmt, _ in SUITE_METRICS:
        extra = "; reward in [0, 1] per 0.01 s step" if key == "return" else ""
        extra += "; lane departures, if any" if key == "rmse_e_y_m" else ""
        L += [f"### {'mean ' if key == 'return' else ''}{title} ({note}{extra})", "",
              "| task | " + " | ".join(ctrls) + " |", "|---|" + "---|" * len(ctrls)]
        for t in summ["tasks"]:
            cells = []
            for c in ctrls:
                r = idx[(t, c)]
                v = r[key]
                cell = _fmt({"mean": v["mean"] * scale, "std": v["std"] * scale}, fmt)
                if key == "rmse_e_y_m" and r["lane_departures"]:
                    cell += f" ({r['lane_departures']} departed)"
                if r["deterministic"] and cell != "—":
                    cell += " *"
                cells.append(cell)
            L.append(f"| {t} | " + " | ".join(cells) + " |")
        L.append("")
    return "\n".join(L)


def _fmt(v: dict, fmt: str) -> str:
    if not math.isfinite(v["mean"]):
        return "—"
    return format(v["mean"], fmt) + (f" ± {format(v['std'], fmt)}" if v["std"] else "")


def _ci(v: dict, scale: float, fmt: str) -> str:
    """``mean [lo, hi]`` (the 95 % interval), or the mean alone for one episode."""
    if not math.isfinite(v["mean"]):
        return "—"
    m = format(v["mean"] * scale, fmt)
    if v.get("n", 0) < 2:
        return m
    return f"{m} [{format(v['lo'] * scale, fmt)}, {format(v['hi'] * scale, fmt)}]"


def plot_name(task: str) -> str:
    """The plot file of ``domain/task`` under ``OUT/plots``."""
    return task.replace("/", "_") + ".png"


def _ranks(summ: dict) -> dict:
    """Per controller: its mean rank over the complete tasks (1 = best return), wins, and how many tasks."""
    idx = {(r["task"], r["controller"]): r for r in summ["rows"]}
    ctrls = summ["controllers"]
    ranks = {c: [] for c in ctrls}
    wins = {c: 0 for c in ctrls}
    for t in summ["tasks"]:
        vals = [(idx[(t, c)]["return"]["mean"], c) for c in ctrls]
        if not all(math.isfinite(v) for v, _ in vals):
            continue
        order = sorted(vals, key=lambda x: -x[0])
        for k, (_, c) in enumerate(order):
            ranks[c].append(k + 1)
        wins[order[0][1]] += 1
    return {c: {"mean_rank": float(np.mean(ranks[c])) if ranks[c] else math.nan, "wins": wins[c],
                "tasks": len(ranks[c])} for c in ctrls}


def format_report(summ: dict) -> str:
    """The comparison ``report.md``: settings, a ranking of the controllers by episode return, then per task a
    table of every metric with its 95 % interval and the plot."""
    ctrls = summ["controllers"]
    idx = {(r["task"], r["controller"]): r for r in summ["rows"]}
    sens = summ.get("sensors")
    L = [f"# Task-suite comparison: {len(summ['tasks'])} task(s), {len(ctrls)} controller(s)", "",
         f"- episodes: up to {summ['episodes_per_task']} per task and controller, base seed {summ.get('seed')} "
         "(episode e: `episode_seed(seed, e)`), time limit "
         + ("each task's own" if summ.get("time_limit_s") is None else f"{summ['time_limit_s']:g} s"),
         "- controllers read " + ("the true state (`physics.signals()`)" if not sens else
                                  f"through the `{sens}` sensors (a human driver perceives the road itself)")
         + "; every metric is on the true state",
         "- intervals: 95 % Student-t intervals of the mean over the episodes; a deterministic pair (the task "
         "ignores its seed and the controller has no noise of its own) ran once and has none",
         "- steering effort on the applied road-wheel angle: RMS steering rate [mrad/s] and total variation "
         "(the angle the wheels travelled over the episode) [rad]"]
    if summ.get("driver"):
        L.append(f"- the `driver` controller is `{summ['driver']}`")
    if summ.get("random_start_tasks"):
        L.append("- random starts: " + ", ".join(f"`{t}`" for t in summ["random_start_tasks"])
                 + " ignore the seed and were loaded with `random_start=True` (e_y uniform within +-0.2 m, e_psi "
                 "within +-0.02 rad), so their episodes differ")
    rk = _ranks(summ)
    L += ["", "## Ranking by episode return", "",
          "| controller | mean rank | tasks won | tasks ranked |", "|---|---|---|---|"]
    for c in sorted(ctrls, key=lambda c: (rk[c]["mean_rank"] if math.isfinite(rk[c]["mean_rank"]) else 1e9, c)):
        mr = rk[c]["mean_rank"]
        L.append(f"| {c} | {mr:.2f} | {rk[c]['wins']} | {rk[c]['tasks']} |" if math.isfinite(mr)
                 else f"| {c} | — | 0 | 0 |")
    for t in summ["tasks"]:
        rows = [idx[(t, c)] for c in ctrls]
        best = max((r for r in rows if math.isfinite(r["return"]["mean"])), key=lambda r: r["return"]["mean"],
                   default=None)
        L += ["", f"## {t}", ""]
        if best is not None:
            L += [f"Highest mean return: **{best['controller']}** ({best['return']['mean']:.1f}).", ""]
        L += ["| controller | episodes | " + " | ".join(title for _, title, *_ in SUITE_METRICS)
              + " | lane departures |", "|---|---|" + "---|" * len(SUITE_METRICS) + "---|"]
        for r in rows:
            ep = (f"{r['episodes']} (deterministic)" if r["deterministic"]
                  else f"{r['episodes']} (random start)" if r.get("random_start") else str(r["episodes"]))
            cells = [_ci(r[k], scale, fmt) for k, _, scale, fmt, _ in SUITE_METRICS]
            L.append(f"| {r['controller']} | {ep} | " + " | ".join(cells) + f" | {r['lane_departures']} |")
        L += ["", f"![{t}](plots/{plot_name(t)})"]
    return "\n".join(L) + "\n"


def _plot_task(summ: dict, task: str, path: Path) -> None:
    """Per task: the return, e_y RMSE and steering-rate RMS per controller, bars with 95 % intervals."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from neurodob.io import atomic_write

    idx = {(r["task"], r["controller"]): r for r in summ["rows"]}
    ctrls = summ["controllers"]
    panels = SUITE_METRICS[:3]
    fig, axes = plt.subplots(1, len(panels), figsize=(3.2 * len(panels) + 0.8, 3.4 + 0.12 * len(ctrls)))
    x = np.arange(len(ctrls))
    for ax, (key, title, scale, _, _) in zip(axes, panels):
        m, lo, hi = [], [], []
        for c in ctrls:
            v = idx[(task, c)][key]
            m.append(v["mean"] * scale)
            lo.append((v["mean"] - v["lo"]) * scale if v.get("n", 0) > 1 else 0.0)
            hi.append((v["hi"] - v["mean"]) * scale if v.get("n", 0) > 1 else 0.0)
        ax.bar(x, m, color=[f"C{i % 10}" for i in range(len(ctrls))], yerr=[lo, hi], capsize=3)
        ax.set_xticks(x, ctrls, rotation=45, ha="right", fontsize=7)
        ax.set_title(title, fontsize=9)
        ax.grid(axis="y", alpha=0.3)
    n = summ["episodes_per_task"]
    fig.suptitle(f"{task}: mean over up to {n} episode(s), 95 % intervals", fontsize=9)
    fig.tight_layout()
    atomic_write(path, lambda fh: fig.savefig(fh, format="png", dpi=100))
    plt.close(fig)


def run_suite(controllers, task_pairs, out_dir: str | Path, episodes: int = 3, seed: int = 0,
              time_limit_s: float | None = None, workers: int | None = None, progress: bool | None = None,
              on_result=None, driver: str | None = None, sensors: str | None = None,
              once_if_deterministic: bool = True, plots: bool = True, random_start: bool = False) -> dict:
    """Run (or resume) the evaluation into ``out_dir``; write ``suite.md``, ``suite.json``, ``report.md`` and
    ``plots/``; return the summary.

    ``controllers``: ``ControllerEntry`` s (names, plug-in entries, ``driver``); ``driver``: the ``driver``
    controller's specification (None: ``D0``); ``sensors``: a sensor profile name or file every controller
    reads through (None: the true state). With ``once_if_deterministic``, a task that ignores its seed
    (:func:`task_ignores_seed`) runs once with each controller that has no noise of its own (``noisy``
    false), instead of ``episodes`` identical times (never under sensors other than ideal: their noise is
    drawn from the episode seed). With ``random_start`` such tasks are loaded with ``random_start=True``
    instead (the ``*_normalised`` tasks' random start) and run every episode."""
    from neurodob.experiments.sweep import RESULTS_FILE, latest_ok, read_results, run_jobs
    from neurodob.io import atomic_write, output_folder

    out = Path(out_dir)
    # every controller built once here, before anything is written: a plug-in that refuses its parameters
    # is one ConfigError, not one failed episode per task
    noisy = {c.label: _noisy(c, driver) for c in controllers}
    once = frozenset()
    noisy_sensors = False
    if sensors is not None:
        from neurodob.sensing.config import load_sensors

        noisy_sensors = not load_sensors(sensors).is_ideal   # sensor noise is drawn from the episode seed
    starts = frozenset(p for p in task_pairs if task_ignores_seed(*p)) if random_start else frozenset()
    if once_if_deterministic and episodes > 1 and not noisy_sensors and not random_start:
        quiet = [c.label for c in controllers if not noisy[c.label]]
        det = [(d, t) for d, t in task_pairs if quiet and task_ignores_seed(d, t)]
        once = frozenset((c, d, t) for c in quiet for d, t in det)
    jobs = suite_jobs(controllers, task_pairs, episodes, seed, time_limit_s, driver=driver, sensors=sensors,
                      once=once, random_start=starts)
    with output_folder(out):   # a full disk leaves nothing this run created
        stats = run_jobs(jobs, out, fn=run_suite_job, workers=workers, progress=progress, on_result=on_result,
                         desc="suite")
        ids = {j.run_id for j in jobs}
        recs = {r["run_id"]: r for r in latest_ok(read_results(out / RESULTS_FILE), ids)}
        summ = summarise_suite(jobs, recs, once)
        summ.update(seed=seed, time_limit_s=time_limit_s, stats=stats, driver=driver, sensors=sensors,
                    deterministic_tasks=sorted({f"{d}/{t}" for _, d, t in once}),
                    random_start_tasks=sorted(f"{d}/{t}" for d, t in starts))
        text = f"# Task suite: {len(summ['tasks'])} task(s), seed {seed}\n\n" + format_suite(summ)
        atomic_write(out / "suite.md", lambda fh: fh.write(text.encode()))
        atomic_write(out / "suite.json", lambda fh: fh.write(json.dumps(summ, indent=2, sort_keys=True).encode()))
        report = format_report(summ)
        atomic_write(out / "report.md", lambda fh: fh.write(report.encode()))
        if plots:
            (out / "plots").mkdir(exist_ok=True)
            for t in summ["tasks"]:
                _plot_task(summ, t, out / "plots" / plot_name(t))
    return summ


def _noisy(c, driver) -> bool:
    """Whether controller entry ``c`` has random parts of its own (so its episodes differ on a fixed task): a
    driver with motor noise, or a controller whose ``noisy`` attribute says so (built on the default plant)."""
    from neurodob.controllers import load_driver, make_controller

    ctrl = make_controller(c.name, plant="default", model=c.model,
                           driver=None if driver is None else load_driver(driver), **(c.options or {}))
    return bool(getattr(ctrl, "noisy", False))
