"""One way to run independent jobs on this machine's cores: a fork process pool, one thread per worker."""
from __future__ import annotations

import importlib.util
import multiprocessing as mp
import os
import signal
import sys
from typing import Callable, Sequence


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


def parallel_map(fn: Callable, jobs: Sequence, workers: int | None = None, desc: str | None = None,
                 progress: bool = True) -> list:
    """``[fn(job) for job in jobs]`` over a process pool (serial when ``workers == 1``), in order,
    with a tqdm bar. ``fn`` must be a top-level (picklable) function."""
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
        ctx = mp.get_context("fork" if "fork" in mp.get_all_start_methods() else "spawn")
        with ctx.Pool(min(workers, len(jobs)), initializer=init_worker) as pool:
            out = []
            for r in pool.imap(fn, jobs):
                out.append(r)
                bar.update()
            return out
    finally:
        bar.close()
