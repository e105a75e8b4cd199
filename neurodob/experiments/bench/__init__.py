"""How close the closed loop runs to the physics floor, and what everything around it costs.

:func:`run_bench` measures, in one process with one plant model and one set of settings:

* the floor: bare ``mj_step`` of the plant's model (physics steps/s);
* :meth:`Plant.step` with its tyre model and actuator (per physics step), and with the road projection;
  which step path the plant uses (``step_path``: ``c`` or the ``python`` fallback, with the reason) and
  the Python path's cost beside it;
* :meth:`Plant.step` on the 3-D road surface (contact planes, tyre forces in the contact plane) of
  each 3-D task road against the same plant on the flat plane of map2 (``surface_step_ratio``: the worst);
* closed-loop control steps/s of LQR, preview and LQR+NeuroDOB through the lean runner
  (:func:`neurodob.sim.rollout.rollout`; its compiled loop, :mod:`neurodob.sim.kernel`, and its Python loop,
  ``closed_loop_python_*``) and through the dm_control environment (``tasks.load``; with the plant's compiled
  per-call step, and with its Python step, ``dm_control_python_plant_*``), and dm_control on a trivial task
  on the same physics (``dm_control_trivial_*``: that path's floor);
* the same car on its radial tyres on the flat road (``tyre.flat_road_vertical: radial_spring``, opt-in): its
  floor and the lean runner on it (``flat_radial_*``, ``closed_loop_flat_radial_*``);
* NeuroDOB inference per step: the folded, compiled runtime against torch eager at batch 1;
* training seconds per epoch on ~50k samples (synthetic data: the cost does not depend on the values);
* render frames/s at 640x480 and MP4 encoding frames/s;
* process-pool speedup on 2 workers against serial for a small sweep, Ray's per-task overhead, and the same
  sweep through the Ray executor on a local Ray and on a local two-node cluster (``ray_cluster_speedup``).

Timing discipline: every timed block runs with the garbage collector off; single-core blocks are
timed in thread CPU time (robust on a shared machine), rendering, encoding and the parallel sweeps in
wall time; the floor, plant and closed-loop blocks are interleaved within each repetition (so
background load hits them alike). Every ratio is formed within one repetition (both of its blocks ran
side by side) and reported as the **median** over at least :data:`MIN_REPEATS` alternating repetitions,
with its spread (min, quartiles, max, count) in ``spread``; every time is the median of its blocks too.
``overhead_ratio`` is the closed-loop time per physics step over the bare ``mj_step`` time per physics
step. Results are typed (:class:`BenchResult`): every number is a number, or None with its reason in
``missing``: ``"skipped"``, ``"unavailable: <reason>"`` when an optional dependency or facility is
absent (no Ray, no GL context), or ``"failed: <error>"`` when a section or block raised -- a failure is
also listed in ``failed`` and printed at the top of the table, and ``neurodob bench`` then exits 1.

The package, one job per module: :mod:`~neurodob.experiments.bench.core` (the clock, ``timed``, the spread,
:class:`Section`, :class:`BenchResult`, the context, the targets and section names); one module per section, each
with ``section(ctx) -> Section`` (``training``, ``closed_loop``, ``surface``, ``inference``, ``rl``, ``sensors``,
``render``, ``pool``, ``ray``); :mod:`~neurodob.experiments.bench.runner` (:func:`run_bench`, the profile);
:mod:`~neurodob.experiments.bench.table` (the table and the JSON).
"""
from __future__ import annotations

from neurodob.experiments.bench.core import (MIN_REPEATS, REQUIRED_KEYS, ROAD, SECTION_KEYS, SECTIONS, SKIPPED,
                                             TARGETS, BenchResult, Context, Section, spread_of)
from neurodob.experiments.bench.runner import SECTION_FUNCTIONS, profile_closed_loop, run_bench
from neurodob.experiments.bench.surface import SURFACE_ROADS
from neurodob.experiments.bench.table import format_table, to_json
from neurodob.experiments.bench.training import synthetic_dataset, train_tiny

__all__ = ["run_bench", "BenchResult", "Section", "SECTION_FUNCTIONS", "format_table", "to_json", "TARGETS",
           "REQUIRED_KEYS", "SECTIONS", "MIN_REPEATS", "spread_of",
           "SURFACE_ROADS", "SECTION_KEYS", "SKIPPED", "ROAD", "Context", "profile_closed_loop",
           "synthetic_dataset", "train_tiny"]
