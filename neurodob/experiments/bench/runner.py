"""The bench run: every section in turn (:data:`SECTION_FUNCTIONS`), a failure reported by name, and the
profile of one closed-loop run."""
from __future__ import annotations

import os
import tempfile
from pathlib import Path
from typing import Callable

from neurodob.experiments.bench.closed_loop import section as closed_loop_section
from neurodob.experiments.bench.inference import section as inference_section
from neurodob.experiments.bench.pool import section as pool_section
from neurodob.experiments.bench.ray import section as ray_section
from neurodob.experiments.bench.render import section as render_section
from neurodob.experiments.bench.rl import section as rl_section
from neurodob.experiments.bench.sensors import section as sensors_section
from neurodob.experiments.bench.surface import section as surface_section
from neurodob.experiments.bench.training import section as training_section
from neurodob.experiments.bench.core import (ROAD, SECTION_KEYS, SECTIONS, SKIPPED, TARGETS, BenchResult, Context,
                                             Section, machine_info)

# section name -> function(context) -> Section, run in the order of SECTIONS (a new measurement is a new entry)
SECTION_FUNCTIONS = {"training": training_section, "closed_loop": closed_loop_section, "surface": surface_section,
                     "inference": inference_section, "rl": rl_section, "sensors": sensors_section,
                     "render": render_section, "pool": pool_section, "ray": ray_section}
_SAY = {"training": "training a NeuroDOB network on synthetic data",
        "closed_loop": "closed loop: floor, plant, lean runner, dm_control", "surface": "3-D road surface",
        "inference": "inference", "rl": "vector env and Gym against the bare plant",
        "sensors": "sensors and estimator cost", "render": "render and MP4", "pool": "process pool", "ray": "Ray"}


def run_bench(quick: bool = False, plant="default", model: str | None = None,
              log: Callable[[str], None] | None = None, skip: tuple = ()) -> BenchResult:
    """Run every section of :data:`SECTIONS` in turn; returns the :class:`BenchResult`
    (``.to_dict()``: the flat JSON form with :data:`REQUIRED_KEYS`).

    ``quick`` shortens every block (a functional check, noisier numbers); ``model`` is a NeuroDOB
    checkpoint to use instead of a network trained for a few epochs on synthetic data here. ``skip``
    names sections not to run (``closed_loop`` always runs); their numbers are missing with the reason
    ``"skipped"``. A section that raises reports its numbers missing (``"failed: <error>"``) and is listed
    in ``failed``, and the rest runs; the closed-loop section's failure ends the bench.
    """
    bad = sorted(set(skip) - set(SECTIONS))
    if bad:
        from neurodob.errors import InputError
        raise InputError(f"bench: unknown section {bad[0]!r} to skip; sections: {', '.join(SECTIONS)}")
    from neurodob.vehicle.plant_config import load_plant

    say = log or (lambda s: None)
    cfg = load_plant(plant)
    settings = {"quick": quick, "road": ROAD, "load_avg_before": list(os.getloadavg()), **machine_info(),
                "plant": cfg.name, "physics_timestep_s": cfg.simulation.physics_timestep_s,
                "control_timestep_s": cfg.simulation.control_timestep_s, "n_substeps": cfg.simulation.n_substeps}
    values: dict = {}
    missing: dict = {}
    spread: dict = {}
    failed: dict = {}
    with tempfile.TemporaryDirectory(prefix="neurodob-bench-") as td:
        ctx = Context(quick=quick, cfg=cfg, reps=4 if quick else 25,  # short blocks, many repetitions:
                       n_ctrl=200 if quick else 400,                    # the minimum finds quiet moments
                       tmp=Path(td), skip=tuple(skip), model=model)
        for name in SECTIONS:
            if name in skip and name not in ("training", "closed_loop"):  # training still makes the network
                sec = Section().lack(SECTION_KEYS[name], SKIPPED)
            else:
                say(_SAY[name])
                try:
                    sec = SECTION_FUNCTIONS[name](ctx)
                except Exception as exc:  # noqa: BLE001 - a failed section is reported (failed, missing, exit 1)
                    if name == "closed_loop":
                        raise
                    sec = Section().fail(SECTION_KEYS[name], exc, name)
                    say(f"section {name} FAILED: {sec.failed[name]}")
            values.update(sec.values)
            spread.update(sec.spread)
            failed.update(sec.failed)
            missing.update({k: why for k, why in sec.missing.items() if k not in values})
    settings["load_avg_after"] = list(os.getloadavg())
    met = {}
    for k, (op, bound) in TARGETS.items():
        v = values.get(k)
        met[k] = None if not isinstance(v, (int, float)) else bool(v <= bound if op == "<=" else v >= bound)
    return BenchResult(settings, values, missing, met, spread, failed)


def profile_closed_loop(plant="default", model: str | None = None, seconds: float = 20.0, top: int = 18) -> str:
    """cProfile of one lean closed-loop run (NeuroDOB if ``model`` is given, else LQR) on the Python loop
    (``rollout(kernel=False)``; the compiled loop is one call, with nothing inside for cProfile to see): the
    top entries by own time, as text."""
    import cProfile
    import io
    import pstats

    from neurodob.controllers import make_controller
    from neurodob.road.geometry import load_road
    from neurodob.vehicle.plant import Plant
    from neurodob.vehicle.plant_config import load_plant
    from neurodob.sim.rollout import rollout

    cfg = load_plant(plant)
    p = Plant(cfg, road=load_road(ROAD))
    ctrl = make_controller("neurodob", plant=cfg, model=model) if model else make_controller("lqr", plant=cfg)
    rollout(ctrl, plant=p, duration_s=1.0, kernel=False)
    pr = cProfile.Profile()
    pr.enable()
    rollout(ctrl, plant=p, duration_s=seconds, kernel=False)
    pr.disable()
    s = io.StringIO()
    pstats.Stats(pr, stream=s).sort_stats("tottime").print_stats(top)
    return s.getvalue()
