"""One way to run independent jobs on this machine's cores: a fork process pool, one thread per worker.

:func:`process_pool` is the one pool (the sweeps' ``process`` executor and :func:`parallel_map` both use it).
With ``fork`` the workers inherit what this process holds when the pool starts: imported modules, compiled
numba kernels (those that cannot be cached on disk too) and the plant cache of
:mod:`neurodob.experiments.plants`. ``warm(jobs)``, run here just before the fork, fills those caches once
for every worker and every later pool of this process: :func:`parallel_map` warms the kernels by default
(:func:`~neurodob.experiments.plants.warm_kernels`: a cold worker spent ~1.3 s importing MuJoCo and numba and
compiling the substep loop before its first run, in every pool), a sweep builds its plants too
(:func:`neurodob.experiments.sweep.runs.warm_plants`). Jobs may carry a ``cost_hint`` (seconds of work, any
scale): the pool hands out the costliest first, so the last job to finish is a short one (the tail)."""
from __future__ import annotations

import contextlib
import importlib.util
import multiprocessing as mp
import os
import signal
import sys
from typing import Callable, Iterator, Sequence

from neurodob.experiments.plants import warm_kernels

THREAD_VARS = {"OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1"}


def one_thread() -> None:
    """Keep this process on one thread (torch and BLAS oversubscribe two cores badly otherwise).

    A torch already imported is set to one thread; one not imported yet is not imported here (that costs
    1-2 s per worker): it reads ``OMP_NUM_THREADS=1`` when it is imported, and :func:`torch_one_thread`
    is what a job that imports it later may call to be sure."""
    os.environ.update(THREAD_VARS)
    if "torch" in sys.modules:
        sys.modules["torch"].set_num_threads(1)


def torch_one_thread() -> None:
    """Import torch (if installed) and set it to one thread."""
    os.environ.update(THREAD_VARS)
    if importlib.util.find_spec("torch") is not None:
        import torch

        torch.set_num_threads(1)


def init_worker() -> None:
    """Pool initializer: one thread per worker; children ignore Ctrl-C (the parent handles it)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    one_thread()


def default_workers() -> int:
    return max(1, min(len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1, 8))


def start_method() -> str:
    """``fork`` where the platform has it (the workers inherit this process's caches), else ``spawn``."""
    return "fork" if "fork" in mp.get_all_start_methods() else "spawn"


def costliest_first(jobs: Sequence) -> list:
    """``jobs`` with those of the largest ``cost_hint`` first (a stable sort: equal or absent hints keep their
    order). Handed out in this order, the pool's last job is one of the shortest, so the workers finish
    close together (longest processing time first)."""
    jobs = list(jobs)
    hints = [getattr(j, "cost_hint", None) for j in jobs]
    if all(h is None for h in hints) or len(set(hints)) == 1:
        return jobs
    order = sorted(range(len(jobs)), key=lambda i: -(hints[i] or 0.0))
    return [jobs[i] for i in order]


@contextlib.contextmanager
def process_pool(workers: int, jobs: Sequence = (), warm: Callable[[Sequence], None] | None = None):
    """A process pool of ``workers`` processes (``fork`` where available), one thread each, children ignoring
    Ctrl-C; ``warm(jobs)`` runs in this process first, so that forked workers inherit what it built.
    Closed on a normal exit, terminated (at once) on an exception or an interruption."""
    method = start_method()
    if warm is not None and method == "fork":
        warm(jobs)
    pool = mp.get_context(method).Pool(processes=workers, initializer=init_worker)
    try:
        yield pool
        pool.close()
    finally:
        pool.terminate()
        pool.join()


def imap_unordered(fn: Callable, jobs: Sequence, workers: int,
                   warm: Callable[[Sequence], None] | None = None) -> Iterator:
    """``fn(job)`` for every job over :func:`process_pool`, each result as soon as it is done (any order),
    the costliest jobs handed out first (:func:`costliest_first`). Closing the generator stops the pool."""
    jobs = costliest_first(jobs)
    with process_pool(workers, jobs, warm) as pool:
        yield from pool.imap_unordered(fn, jobs, chunksize=1)


def parallel_map(fn: Callable, jobs: Sequence, workers: int | None = None, desc: str | None = None,
                 progress: bool = True, warm: Callable[[Sequence], None] | None = warm_kernels) -> list:
    """``[fn(job) for job in jobs]`` over :func:`process_pool` (serial when ``workers == 1``), in order,
    with a tqdm bar. ``fn`` must be a top-level (picklable) function; ``warm(jobs)`` runs here before the
    fork (default: :func:`~neurodob.experiments.plants.warm_kernels`, once per process; None: nothing)."""
    from tqdm.auto import tqdm

    jobs = list(jobs)
    workers = default_workers() if workers is None else max(1, int(workers))
    bar = tqdm(total=len(jobs), desc=desc, disable=None if progress else True, leave=False)
    try:
        if workers == 1 or len(jobs) <= 1:
            out = []
            for j in jobs:
                out.append(fn(j))
                bar.update()
            return out
        with process_pool(min(workers, len(jobs)), jobs, warm) as pool:
            out = []
            for r in pool.imap(fn, jobs):
                out.append(r)
                bar.update()
            return out
    finally:
        bar.close()
