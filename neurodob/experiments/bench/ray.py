"""Ray: per-task overhead on a local 2-CPU Ray, the bench sweep through the Ray executor against serial, and
the same sweep over a local two-node cluster (``ray start --head`` plus a second node on this machine)."""
from __future__ import annotations

import time
from pathlib import Path

from neurodob.experiments.bench.core import MIN_REPEATS, Context, Section
from neurodob.experiments.bench.pool import pool_sweep_config, timed_sweep


def _noop(x):
    return x


def _bench_ray(quick: bool, tmp: Path) -> "Section":
    """Local Ray with 2 CPUs: start time, per-task overhead of a no-op (throughput with 2 workers and
    one-at-a-time round trip), and (full mode) the bench sweep through the ray executor against the serial
    sweep, alternating, :data:`MIN_REPEATS` times (``ray_speedup``: the median of the pairs)."""
    try:
        import ray
    except ImportError as exc:
        return Section().lack("ray_task_overhead_ms", exc)
    n_tasks = 100 if quick else 1000
    t0 = time.perf_counter()
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    sec = Section({"ray_start_s": time.perf_counter() - t0, "ray_version": ray.__version__})
    try:
        f = ray.remote(num_cpus=1)(_noop)
        ray.get([f.remote(i) for i in range(20)])  # workers up
        over, trip = [], []
        m = max(n_tasks // 4, 10)
        for _ in range(MIN_REPEATS):
            t0 = time.perf_counter()
            ray.get([f.remote(i) for i in range(n_tasks)])
            over.append((time.perf_counter() - t0) / n_tasks * 1e3)
            t0 = time.perf_counter()
            for i in range(m):
                ray.get(f.remote(i))
            trip.append((time.perf_counter() - t0) / m * 1e3)
        sec.median("ray_task_overhead_ms", over)
        sec.median("ray_task_roundtrip_ms", trip)
        if not quick:
            cfg = pool_sweep_config(quick)
            serials, rays = [], []
            for rep in range(MIN_REPEATS):
                serials.append(timed_sweep(cfg, tmp / f"sweep_serial_ray_{rep}", "serial")[0])
                rays.append(timed_sweep(cfg, tmp / f"sweep_ray_{rep}", "ray")[0])
            sec.median("ray_2workers_s", rays)
            sec.median("ray_speedup", [a / b for a, b in zip(serials, rays)])
    finally:
        ray.shutdown()
    if not quick:
        _bench_cluster(sec, tmp)
    return sec


CLUSTER_KEYS = ("ray_cluster_speedup", "ray_cluster_2nodes_s", "ray_cluster_start_s")


def _bench_cluster(sec: Section, tmp: Path) -> Section:
    """The bench sweep over a local two-node cluster (:func:`~neurodob.experiments.sweep.ray_cluster.local_ray_cluster`,
    one CPU a node) through the Ray executor against the serial sweep, alternating, :data:`MIN_REPEATS` times
    (``ray_cluster_speedup``: the median of the pairs). One driver connection serves every repetition, so the
    nodes' workers stay up between sweeps, as on a cluster in use; the first pair pays their start. The
    cluster's start and stop are not counted (``ray_cluster_start_s``). No ``ray`` command or a node that does
    not start makes these numbers unavailable; anything else that raises fails the section."""
    import ray

    from neurodob.experiments.sweep import ExecutorUnavailable
    from neurodob.experiments.sweep.ray_cluster import local_ray_cluster

    cfg = pool_sweep_config(False)
    t0 = time.perf_counter()
    try:
        with local_ray_cluster(nodes=2, cpus_per_node=1) as address:
            ray.init(address=address, log_to_driver=False)
            sec.values["ray_cluster_start_s"] = time.perf_counter() - t0
            try:
                serials, clusters = [], []
                for rep in range(MIN_REPEATS):
                    serials.append(timed_sweep(cfg, tmp / f"sweep_serial_cluster_{rep}", "serial")[0])
                    clusters.append(timed_sweep(cfg, tmp / f"sweep_cluster_{rep}", "ray")[0])
            finally:
                ray.shutdown()
    except ExecutorUnavailable as exc:
        return sec.lack(CLUSTER_KEYS, exc)
    sec.median("ray_cluster_2nodes_s", clusters)
    sec.median("ray_cluster_speedup", [a / b for a, b in zip(serials, clusters)])
    return sec


def section(ctx: Context) -> Section:
    return _bench_ray(ctx.quick, ctx.tmp)
