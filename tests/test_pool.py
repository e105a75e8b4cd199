"""The process pool: workers inherit the plants built before the fork, the costliest runs go first, and a
pooled sweep gives the serial sweep's numbers to the bit whatever order its runs took."""
from __future__ import annotations

import dataclasses
import multiprocessing as mp
import os

import pytest

from neurodob.experiments import sweep as sw
from neurodob.experiments.parallel import costliest_first, parallel_map
from neurodob.experiments.plants import cached_plants, clear_plant_cache
from neurodob.experiments.sweep.runs import warm_plants

needs_fork = pytest.mark.skipif("fork" not in mp.get_all_start_methods(), reason="workers inherit caches only by fork")


def cfg(**over):
    return sw.sweep_config_from_dict({"name": "pool", "roads": ["map2"], "controllers": ["lqr"], "seeds": [0],
                                      "duration_s": 1.0, **over})


def plants_seen_by_worker(_job) -> tuple[int, int]:
    """(plants in this worker's cache before it built any, its pid)."""
    return cached_plants(), os.getpid()


@needs_fork
def test_workers_inherit_the_plants_warm_plants_built_before_the_fork():
    specs = sw.expand(cfg(roads=["map1", "map2"], speeds_kmh=[40, 60]))   # 4 runs, 4 distinct plants
    clear_plant_cache()
    try:
        assert warm_plants(specs) == 4 and cached_plants() == 4
        clear_plant_cache()
        warm = parallel_map(plants_seen_by_worker, specs, workers=2, progress=False, warm=warm_plants)
        assert all(n == 4 for n, _ in warm) and all(pid != os.getpid() for _, pid in warm)
        clear_plant_cache()
        cold = parallel_map(plants_seen_by_worker, specs, workers=2, progress=False)
        assert [n for n, _ in cold] == [0, 0, 0, 0]   # without warm-up each worker builds its own
    finally:
        clear_plant_cache()


def test_warm_plants_builds_each_distinct_plant_once_and_skips_what_does_not_resolve():
    specs = sw.expand(cfg(controllers=["lqr", "lqr-ff"], seeds=[0, 1]))   # 4 runs on one plant
    clear_plant_cache()
    try:
        assert warm_plants(specs) == 1 and cached_plants() == 1
        assert warm_plants(specs) == 0   # already cached
        broken = [dataclasses.replace(specs[0], road="no_such_road")]
        assert warm_plants(broken) == 0   # left to the run, which records why
        assert sw.run_one(broken[0])["status"] == "error"
    finally:
        clear_plant_cache()


def test_the_costliest_runs_are_handed_out_first_and_equal_ones_keep_their_order():
    specs = sw.expand(cfg(roads=["map2", "highway"], speeds_kmh=[40, 80], duration_s=None))
    hints = [s.cost_hint for s in specs]
    assert hints == pytest.approx([1389.0 / (40 / 3.6), 1389.0 / (80 / 3.6), 2300.0 / (40 / 3.6), 2300.0 / (80 / 3.6)])
    ordered = costliest_first(specs)
    assert [s.cost_hint for s in ordered] == sorted(hints, reverse=True)
    same = sw.expand(cfg(controllers=["lqr", "lqr-ff"], seeds=[0, 1, 2]))   # all 1.0 s: the order is kept
    assert costliest_first(same) == same
    assert costliest_first([3, 1, 2]) == [3, 1, 2]   # no hints at all: unchanged


@needs_fork
def test_a_pooled_sweep_in_costliest_first_order_gives_the_serial_numbers(tmp_path):
    c = cfg(roads=["map2", "straight"], controllers=["lqr", "lqr-ff"], speeds_kmh=[60, 90], duration_s=None)
    specs = sw.expand(c)
    assert [s.run_id for s in costliest_first(specs)] != [s.run_id for s in specs]   # the pool reorders them
    clear_plant_cache()
    a = sw.run_sweep(c, tmp_path / "serial", executor="serial", progress=False, summary=False)
    clear_plant_cache()
    b = sw.run_sweep(c, tmp_path / "process", executor="process", workers=2, progress=False, summary=False)
    assert a["ran"] == b["ran"] == 8 and a["errors"] == b["errors"] == 0
    serial = {r["run_id"]: r["metrics"] for r in sw.read_results(tmp_path / "serial" / sw.RESULTS_FILE)}
    pooled = {r["run_id"]: r["metrics"] for r in sw.read_results(tmp_path / "process" / sw.RESULTS_FILE)}
    assert serial == pooled   # every metric equal to the last bit (JSON floats round-trip exactly)
    assert all(m["duration_s"] > 50.0 for m in serial.values())   # whole roads, not a stub
    pids = {r["timing"]["pid"] for r in sw.read_results(tmp_path / "process" / sw.RESULTS_FILE)}
    assert len(pids) == 2 and os.getpid() not in pids


def _default_substep_loop():
    """(module, name) of the compiled substep loop the default car on map2 runs (None off the ``c`` path)."""
    from neurodob.road.geometry import load_road
    from neurodob.vehicle.plant import Plant
    from neurodob.vehicle.plant_config import load_plant

    loop = Plant(load_plant("default"), load_road("map2")).substeps
    if loop.path != "c":
        return None
    fn = loop._fn   # the numba function, or a Python closure that calls one (the flat-radial loop)
    if not hasattr(fn, "py_func"):
        fn = next(fn.__globals__[n] for n in fn.__code__.co_names if hasattr(fn.__globals__.get(n), "py_func"))
    return fn.py_func.__module__, fn.py_func.__name__


def compiled_versions(where) -> int:
    """How many compiled versions of the numba function ``where`` = (module, name) this process holds."""
    import importlib

    return len(getattr(importlib.import_module(where[0]), where[1]).signatures)


@needs_fork
def test_parallel_map_workers_inherit_the_kernels_compiled_before_the_fork():
    from neurodob.experiments.plants import warm_kernels

    warm_kernels()
    where = _default_substep_loop()
    if where is None:
        pytest.skip("no compiled step path here (libmujoco not bound)")
    assert compiled_versions(where) >= 1
    inherited = parallel_map(compiled_versions, [where] * 3, workers=2, progress=False)
    assert len(inherited) == 3 and all(n >= 1 for n in inherited)   # compiled before the fork, not in the worker


@needs_fork
def test_parallel_map_warms_the_kernels_by_default_so_fresh_workers_compile_nothing():
    """In a fresh process (nothing compiled yet): the default ``warm`` compiles the substep loop once before
    the fork and every worker holds it; ``warm=None`` leaves each worker to compile its own."""
    import subprocess
    import sys

    where = _default_substep_loop()
    if where is None:
        pytest.skip("no compiled step path here (libmujoco not bound)")
    script = (
        "import importlib\n"
        "from neurodob.experiments.parallel import parallel_map\n"
        f"WHERE = {where!r}\n"
        "def f(_):\n"
        "    return len(getattr(importlib.import_module(WHERE[0]), WHERE[1]).signatures)\n"
        "print(parallel_map(f, [0, 1], workers=2, progress=False, warm=None),\n"
        "      parallel_map(f, [0, 1], workers=2, progress=False))\n")
    out = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=300,
                         env={**os.environ, "OMP_NUM_THREADS": "1"})
    assert out.returncode == 0, out.stderr[-2000:]
    assert out.stdout.split() == ["[0,", "0]", "[1,", "1]"], out.stdout
