"""The process pool on 2 workers against serial for a small sweep (wall time, alternating) and its CPU-bound part."""
from __future__ import annotations

import os
import time
from pathlib import Path

import numpy as np

from neurodob.experiments.bench.core import MIN_REPEATS, ROAD, Context, Section


def pool_sweep_config(quick: bool):
    from neurodob.experiments.sweep import sweep_config_from_dict

    return sweep_config_from_dict({"name": "bench", "roads": [ROAD], "controllers": ["lqr", "lqr-ff"],
                                   "seeds": [0, 1] if quick else list(range(8)),  # 16 runs: start-up amortised
                                   "duration_s": 4.0 if quick else 60.0})


def machine_busy_s() -> float | None:
    """CPU seconds all cores of this machine have been busy since boot (Linux ``/proc/stat``)."""
    try:
        f = Path("/proc/stat").read_text().splitlines()[0].split()[1:]
        user, nice, system, idle, iowait, irq, softirq, steal = (float(x) for x in f[:8])
        return (user + nice + system + irq + softirq + steal) / os.sysconf("SC_CLK_TCK")
    except (OSError, ValueError, IndexError):
        return None


def timed_sweep(cfg, out: Path, executor: str) -> tuple[float, float | None, float]:
    """(wall time [s], other processes' CPU use during it [cores], this process's own CPU time during it [s])
    of the bench sweep."""
    from neurodob.experiments import sweep as sw

    sw.clear_plant_cache()  # each executor builds its own plants, as a fresh sweep would
    busy0, own0 = machine_busy_s(), os.times()
    t0 = time.perf_counter()
    stats = sw.run_sweep(cfg, out, executor=executor, workers=2, progress=False, summary=False)
    wall = time.perf_counter() - t0
    busy1, own1 = machine_busy_s(), os.times()
    if stats["errors"] or stats["ran"] != cfg.n_runs:
        raise RuntimeError(f"bench sweep with {executor}: {stats['errors']} errors, {stats['ran']} runs")
    other = None
    if busy0 is not None and executor != "ray":  # ray workers are not our children
        own = sum(own1[:4]) - sum(own0[:4])
        other = max(0.0, (busy1 - busy0 - own) / wall)
    return wall, other, (own1[0] + own1[1]) - (own0[0] + own0[1])


def _bench_pool(quick: bool, tmp: Path) -> "Section":
    """Wall time of a small sweep (validation, plant builds, pool start included): serial, then a
    2-worker process pool, alternating, :data:`MIN_REPEATS` times; the speedups are per pair, medians.

    ``process_pool_cpu_bound_speedup`` is the same pair in CPU time (robust to other jobs on the machine): the
    serial sweep's CPU over the pool sweep's critical path, this process's own CPU during it (validation, the
    plants and kernels built before the fork, the fork, the records) plus the busiest worker's runs.
    ``pool_parent_cpu_s`` is that own part. ``pool_run_cpu_over_serial``: a run's CPU time in the pool over the
    same run's alone (medians; above 1 when two busy cores slow each other: shared cache, memory, clock), which
    no start-up work can win back."""
    from neurodob.experiments.sweep import RESULTS_FILE, read_results

    cfg = pool_sweep_config(quick)
    serials, pools, bg_s, bg_p, cpu_ratio, parent_cpu, run_cpu = [], [], [], [], [], [], []
    for rep in range(MIN_REPEATS):
        serial, bg_serial, cpu_serial = timed_sweep(cfg, tmp / f"sweep_serial_{rep}", "serial")
        pool, bg_pool, cpu_parent = timed_sweep(cfg, tmp / f"sweep_process_{rep}", "process")
        serials.append(serial)
        pools.append(pool)
        bg_s.append(bg_serial)
        bg_p.append(bg_pool)
        per_worker: dict = {}
        pooled = read_results(tmp / f"sweep_process_{rep}" / RESULTS_FILE)
        for r in pooled:
            per_worker[r["timing"]["pid"]] = per_worker.get(r["timing"]["pid"], 0.0) + r["timing"]["cpu_s"]
        cpu_ratio.append(cpu_serial / (cpu_parent + max(per_worker.values())))
        parent_cpu.append(cpu_parent)
        alone = [r["timing"]["cpu_s"] for r in read_results(tmp / f"sweep_serial_{rep}" / RESULTS_FILE)]
        run_cpu.append(float(np.median([r["timing"]["cpu_s"] for r in pooled]) / np.median(alone)))
    sec = Section({"pool_sweep_runs": cfg.n_runs, "pool_sweep_run_s": cfg.duration_s})
    sec.median("pool_serial_s", serials)
    sec.median("pool_2workers_s", pools)
    sec.median("process_pool_speedup", [a / b for a, b in zip(serials, pools)])
    sec.median("process_pool_cpu_bound_speedup", cpu_ratio)
    sec.median("pool_parent_cpu_s", parent_cpu)
    sec.median("pool_run_cpu_over_serial", run_cpu)
    if all(x is not None for x in bg_s + bg_p):
        sec.median("pool_background_cores_serial", bg_s)
        sec.median("pool_background_cores_pool", bg_p)
    else:
        sec.lack(("pool_background_cores_serial", "pool_background_cores_pool"), "no /proc/stat on this machine")
    return sec


def section(ctx: Context) -> Section:
    return _bench_pool(ctx.quick, ctx.tmp)
