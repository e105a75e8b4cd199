"""The RL paths (the vector env at N = 64 and one Gymnasium env) against the bare plant."""
from __future__ import annotations

import numpy as np

from neurodob.experiments.bench.core import CLOCK, MIN_REPEATS, SECTION_KEYS, Context, Section, timed


def section(ctx: Context) -> Section:
    """The RL paths against the bare plant (``Plant.step`` + ``Plant.observation`` on the same plants), in
    this thread's CPU time, alternating: the vector env at N = 64 per car-step
    (:func:`neurodob.tasks.vector_env.measure_overhead`) and one Gymnasium env (``LaneKeepingGymEnv.step``)."""
    sec = Section()
    try:
        import gymnasium  # noqa: F401
    except ImportError as exc:
        return sec.lack(SECTION_KEYS["rl"], exc)
    from neurodob.tasks.gym_env import LaneKeepingGymEnv
    from neurodob.tasks.vector_env import measure_overhead

    reps = max(MIN_REPEATS, 5 if ctx.quick else 9)
    vec = measure_overhead(num_envs=8 if ctx.quick else 64, repeats=reps)
    sec.median("vector_env_overhead_ratio", vec["ratios"])   # per repeat, alternating with the bare plants
    sec.values["vector_env_us_per_car_step"] = float(vec["vector_us"])
    env = LaneKeepingGymEnv("map2", task_kwargs={"random": 0, "time_limit": 1e5})
    obs, _ = env.reset(seed=0)
    plant = env.unwrapped._env.physics.plant if hasattr(env.unwrapped, "_env") else None
    if plant is None:
        return sec.lack("gym_overhead_ratio", "unavailable: the Gym env's plant")
    chunk = 100 if ctx.quick else 400
    act = np.zeros(1)

    def gym_chunk():
        nonlocal obs
        t = CLOCK()
        for _ in range(chunk):
            act[0] = -0.2 * obs[0] - 1.0 * obs[2]
            obs = env.step(act)[0]
        return (CLOCK() - t) / chunk

    def bare_chunk():
        t = CLOCK()
        o = plant.observation()
        for _ in range(chunk):
            plant.step(-0.2 * o[0] - 1.0 * o[2])
            o = plant.observation()
        return (CLOCK() - t) / chunk

    ratios = []
    for _ in range(reps):
        g, b = timed(gym_chunk), timed(bare_chunk)
        ratios.append(g / b)
    sec.median("gym_overhead_ratio", ratios)
    env.close()
    return sec
