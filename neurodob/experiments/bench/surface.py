"""The plant step on each 3-D task road against the same plant on the flat plane of map2."""
from __future__ import annotations

from neurodob.experiments.bench.core import CLOCK, MIN_REPEATS, ROAD, Context, Section, timed

SURFACE_ROADS = ("banked", "crown", "hilly", "rough", "split_mu")


def section(ctx: Context) -> Section:
    """Plant step per physics step on each 3-D task road (contact planes, tyre forces in the contact
    plane) against the same plant on the flat plane of map2; ``surface_step_ratio`` is the worst.

    Each plant replays the steering of an LQR run on its own road (every car drives its road, on the
    surface), timed around :meth:`Plant.step` only, interleaved; ratios per repetition, medians."""
    from neurodob.controllers import make_controller
    from neurodob.road.geometry import load_road
    from neurodob.sim.rollout import rollout
    from neurodob.vehicle.plant import Plant

    blocks = {}
    for name in (ROAD,) + SURFACE_ROADS:
        plant = Plant(ctx.cfg, load_road(name))
        cmds = rollout(make_controller("lqr", plant=ctx.cfg), plant=plant,
                       duration_s=ctx.n_ctrl * plant.control_timestep_s, seed=0, record_qpos=False).steer_cmd_rad.tolist()

        def block(plant=plant, cmds=cmds):
            plant.reset(seed=0)
            step = plant.step
            t0 = CLOCK()
            for u in cmds:
                step(u)
            return (CLOCK() - t0) / (len(cmds) * plant.n_substeps)
        blocks[name] = block
    for fn in blocks.values():   # warm-up
        fn()
    times = {k: [] for k in blocks}
    for _ in range(max(ctx.reps, MIN_REPEATS)):
        for name, fn in blocks.items():
            times[name].append(timed(fn))
    sec = Section()
    sec.median("surface_flat_us_per_physics_step", [t * 1e6 for t in times[ROAD]])
    worst = None
    for name in SURFACE_ROADS:
        sec.median(f"surface_{name}_us_per_physics_step", [t * 1e6 for t in times[name]])
        r = sec.median(f"surface_{name}_ratio", [a / b for a, b in zip(times[name], times[ROAD])])
        if worst is None or r > sec.values[f"surface_{worst}_ratio"]:
            worst = name
    # the worst road's median ratio, with that road's spread
    sec.values["surface_step_ratio"] = sec.values[f"surface_{worst}_ratio"]
    sec.spread["surface_step_ratio"] = {**sec.spread[f"surface_{worst}_ratio"], "road": worst}
    return sec
