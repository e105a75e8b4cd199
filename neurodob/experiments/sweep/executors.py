"""Executors (serial, process pool, Ray), :func:`run_jobs` (any picklable jobs with a ``run_id``, one
JSONL record each, resumable) and :func:`run_sweep` (a sweep config's runs through it)."""
from __future__ import annotations

import json
import os
import sys
from pathlib import Path
from typing import Callable, Iterable, Iterator, Sequence

from neurodob.config import check_range, to_dict
from neurodob.errors import ConfigError
from neurodob.experiments.parallel import THREAD_VARS, imap_unordered, one_thread
from neurodob.experiments.plants import warm_kernels
from neurodob.experiments.sweep.config import EXECUTORS, RESULTS_FILE, ExecutorUnavailable, SweepConfig
from neurodob.experiments.sweep.results import _ResultsWriter, read_results
from neurodob.experiments.sweep.runs import expand, run_one, validate, warm_plants
from neurodob.experiments.sweep.summary import summarise, write_summary


def _serial(specs: Sequence, workers: int, address: str | None, fn: Callable = run_one,
            warm: Callable | None = None) -> Iterator[dict]:
    for s in specs:
        yield fn(s)


def _process(specs: Sequence, workers: int, address: str | None, fn: Callable = run_one,
             warm: Callable | None = None) -> Iterator[dict]:
    """The one process pool (:func:`neurodob.experiments.parallel.imap_unordered`): ``warm(specs)`` here before
    the fork, the costliest runs handed out first, each record as soon as it is done."""
    return imap_unordered(fn, specs, workers, warm)


def _ray(specs: Sequence, workers: int, address: str | None, fn: Callable = run_one,
         warm: Callable | None = None) -> Iterator[dict]:
    ray = import_ray()
    started_here = False
    if not ray.is_initialized():
        threads = dict(THREAD_VARS)
        if address:  # cluster workers get the one-thread setting through the runtime environment
            try:
                ray.init(address=address, runtime_env={"env_vars": threads}, log_to_driver=False)
            except (ValueError, ConnectionError, RuntimeError) as exc:
                msg = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
                raise ExecutorUnavailable(f"--address {address}: cannot connect to Ray ({msg})") from None
        else:  # local workers inherit it from the raylet started here (a runtime_env costs seconds)
            saved = {k: os.environ.get(k) for k in threads}
            os.environ.update(threads)
            try:
                ray.init(num_cpus=workers, log_to_driver=False, include_dashboard=False)
            finally:
                for k, v in saved.items():
                    if v is None:
                        os.environ.pop(k, None)
                    else:
                        os.environ[k] = v
        started_here = True
    try:
        remote = ray.remote(num_cpus=1)(_ray_task)
        pending = [remote.remote(s, fn) for s in specs]
        while pending:
            done, pending = ray.wait(pending, num_returns=1)
            for ref in done:
                yield ray.get(ref)
    finally:
        if started_here:
            ray.shutdown()


def _ray_task(spec, fn: Callable = run_one) -> dict:
    one_thread()
    return fn(spec)


def import_ray():
    """``import ray`` or raise :class:`ExecutorUnavailable` with a one-line hint."""
    try:
        import ray
    except ImportError:
        raise ExecutorUnavailable("executor 'ray' needs Ray, which is not installed "
                                  "(pip install 'ray[default]'); use --executor process on one machine") from None
    return ray


_EXECUTOR_FNS = {"serial": _serial, "process": _process, "ray": _ray}


def run_jobs(jobs: Sequence, out_dir: str | os.PathLike, fn: Callable[[object], dict] = run_one,
             executor: str = "process", workers: int | None = None, address: str | None = None,
             progress: bool | None = None, on_result: Callable[[dict], None] | None = None,
             desc: str = "runs", warm: Callable[[Sequence], object] | None = None) -> dict:
    """Run every job whose ``run_id`` has no ``ok`` record in ``out_dir/results.jsonl`` yet, appending
    each record (``fn(job)``: a JSON-able dict with ``run_id`` and ``status``) the moment it is done,
    so a killed run resumes where it stopped. ``fn`` and the jobs must be picklable (top-level
    function, frozen dataclasses). Returns ``{"total", "skipped", "ran", "errors", "out_dir"}``.

    ``on_result(record)`` is called after each record is safely on disk (an exception it raises stops
    the run; what was written stays). ``progress``: None = a tqdm bar when stderr is a terminal.
    ``warm(jobs)``: run in this process before the process executor forks its pool, to build what every
    worker would otherwise build for itself (default: :func:`~neurodob.experiments.sweep.runs.warm_plants`
    when ``fn`` is :func:`run_one`, else :func:`~neurodob.experiments.plants.warm_kernels`). The folder is locked while the jobs run (:func:`neurodob.io.folder_lock`):
    a second run on it is refused with one line naming the owner's PID.
    """
    from neurodob.io import check_output, folder_lock, output_folder

    if executor not in EXECUTORS:
        raise ConfigError(f"; allowed one of {', '.join(EXECUTORS)}", field="executor", value=executor)
    if executor == "ray":
        import_ray()
    if workers is None:
        workers = max(1, len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1))
    check_range("workers", workers, 1, 4096)
    out = Path(out_dir)
    check_output(out / RESULTS_FILE, what="the results file")
    with output_folder(out), folder_lock(out, "another run", hint=_LOCK_HINT):
        if warm is None:
            warm = warm_plants if fn is run_one else warm_kernels
        return _run_jobs_locked(jobs, out, fn, executor, workers, address, progress, on_result, desc, warm)


_LOCK_HINT = "; wait for it to finish or give another --out"


def _run_jobs_locked(jobs, out: Path, fn, executor, workers, address, progress, on_result, desc, warm) -> dict:
    from tqdm.auto import tqdm

    results_path = out / RESULTS_FILE
    done = {r["run_id"] for r in read_results(results_path) if r.get("status") == "ok"}
    seen, todo = set(), []
    for s in jobs:  # a repeated job (same id) runs once
        if s.run_id not in done and s.run_id not in seen:
            seen.add(s.run_id)
            todo.append(s)
    stats = {"total": len(jobs), "skipped": len(jobs) - len(todo), "ran": 0, "errors": 0, "out_dir": str(out)}
    writer = _ResultsWriter(results_path)
    bar = tqdm(total=len(jobs), initial=stats["skipped"], desc=desc, unit="run",
               disable=None if progress is None else not progress, smoothing=0.1)
    gen = _EXECUTOR_FNS[executor](todo, min(workers, max(len(todo), 1)), address, fn, warm) if todo else iter(())
    try:
        for rec in gen:
            writer.write(rec)
            stats["ran"] += 1
            if rec.get("status") != "ok":
                stats["errors"] += 1
                bar.write(f"run {rec['run_id']} failed: {rec.get('error')}", file=sys.stderr)
            bar.update(1)
            if on_result is not None:
                on_result(rec)
    finally:
        close = getattr(gen, "close", None)
        if close is not None:
            close()  # stops a pool at once on an interruption
        bar.close()
        writer.close()
    return stats


def run_sweep(cfg: SweepConfig, out_dir: str | os.PathLike, executor: str = "process", workers: int | None = None,
              address: str | None = None, progress: bool | None = None,
              on_result: Callable[[dict], None] | None = None, summary: bool = True) -> dict:
    """Validate ``cfg``, run every run not yet in ``out_dir/results.jsonl``, append each result at once,
    then summarise. Returns ``{"total", "skipped", "ran", "errors", "out_dir", "summary"}``.

    ``on_result(record)`` is called after each record is safely on disk (an exception it raises stops
    the sweep; what was written stays). ``progress``: None = a tqdm bar when stderr is a terminal.
    The folder is locked for the whole sweep (:func:`neurodob.io.folder_lock`): a second sweep on it
    is refused with one line naming the owner's PID.
    """
    from neurodob.io import atomic_write, check_output, folder_lock, output_folder

    if executor not in EXECUTORS:
        raise ConfigError(f"; allowed one of {', '.join(EXECUTORS)}", field="executor", value=executor)
    if executor == "ray":
        import_ray()
    if workers is not None:
        check_range("workers", workers, 1, 4096)
    out = Path(out_dir)
    check_output(out / RESULTS_FILE, what="the sweep's results file")
    validate(cfg)
    specs = expand(cfg)   # the plan before the folder: a refused plan leaves nothing
    with output_folder(out), folder_lock(out, "another sweep", hint=_LOCK_HINT):
        atomic_write(out / "sweep_config.json",
                     lambda fh: fh.write(json.dumps(to_dict(cfg), indent=2, sort_keys=True).encode()))
        stats = run_jobs(specs, out, executor=executor, workers=workers, address=address, progress=progress,
                         on_result=on_result, desc=f"sweep {cfg.name}")
        if summary:
            records = latest_ok(read_results(out / RESULTS_FILE), {s.run_id for s in specs})
            summ = summarise(records, cfg.group_by)
            write_summary(summ, out, cfg.name)
            stats["summary"] = summ
    return stats


def latest_ok(records: Iterable[dict], run_ids: set | None = None) -> list[dict]:
    """The last ``ok`` record per run id (restricted to ``run_ids`` when given)."""
    by_id = {}
    for r in records:
        if r.get("status") == "ok" and (run_ids is None or r["run_id"] in run_ids):
            by_id[r["run_id"]] = r
    return list(by_id.values())
