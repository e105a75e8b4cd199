"""The floor, the plant step, the lean runner (compiled and Python loops), the dm_control path and its
trivial-task floor, and the radial tyre on the flat road: interleaved blocks, ratios per repetition."""
from __future__ import annotations

import numpy as np

from neurodob.experiments.bench.core import CLOCK, MIN_REPEATS, ROAD, Context, Section, floor_timer, timed


def _closed_loop_blocks(plant, controllers: dict, n_ctrl: int, use_dm: bool, python_plant=None):
    """Timed blocks (name -> fn returning seconds per unit) for one repetition; ``python_plant``: the same
    plant on the Python step path (``plant_step_python``), when ``plant`` runs the C path."""
    from neurodob.sim.rollout import rollout

    n_phys = n_ctrl * plant.n_substeps
    blocks = {}

    floor = floor_timer(plant, n_phys)

    def plant_step(plant=plant):
        plant.reset(seed=0)
        step = plant.step
        t0 = CLOCK()
        for _ in range(n_ctrl):
            step(0.001)
        return (CLOCK() - t0) / n_phys

    obs = np.zeros(20)

    def plant_step_observe():
        from neurodob import signals as S

        o = obs[:S.N_OBS]
        plant.reset(seed=0)
        step, observe = plant.step, plant.observation
        t0 = CLOCK()
        for _ in range(n_ctrl):
            step(0.001)
            observe(o)
        return (CLOCK() - t0) / n_phys

    from neurodob.road.geometry import FrenetTracker

    tracker = FrenetTracker(plant.road)
    s_pts = np.arange(n_ctrl) * plant.cfg.speed.speed_mps * plant.control_timestep_s
    x_pts, y_pts = plant.road.position(s_pts, 0.3)[:2]
    pts = list(zip(x_pts.tolist(), y_pts.tolist(), plant.road.heading_at(s_pts).tolist()))
    v_pts = plant.cfg.speed.speed_mps

    def tracker_update():
        tracker.reset(0.0)
        update = tracker.update
        t0 = CLOCK()
        for x, y, psi in pts:
            update(x, y, psi, v_pts, 0.1, 0.05)
        return (CLOCK() - t0) / len(pts)

    blocks["floor"] = floor
    blocks["tracker_update"] = tracker_update
    blocks["plant_step"] = plant_step
    if python_plant is not None:
        blocks["plant_step_python"] = lambda: plant_step(python_plant)
    blocks["plant_step_observe"] = plant_step_observe
    dt = plant.control_timestep_s
    for name, ctrl in controllers.items():
        for route, kernel in (("lean", None), ("lean_python", False)):   # the compiled step, then the reference
            def lean(ctrl=ctrl, kernel=kernel):
                t0 = CLOCK()
                tr = rollout(ctrl, plant=plant, duration_s=n_ctrl * dt, seed=0, record_qpos=True, kernel=kernel)
                t = CLOCK() - t0
                if tr.info["steps"] != n_ctrl:
                    raise RuntimeError(f"closed loop ended early: {tr.info['termination']}")
                return t / n_ctrl
            blocks[f"{route}_{name}"] = lean
    if use_dm:
        from neurodob import tasks

        env = tasks.load("lane_keeping", ROAD, task_kwargs={"random": 0, "time_limit": n_ctrl * dt + 0.5 * dt,
                                                             "plant": plant.cfg})
        physics = env.physics
        action = np.zeros(1)
        for name, ctrl in controllers.items():
            for route, fast in (("dm", True), ("dm_python_plant", False)):  # Plant.step compiled per call, or not
                def dm(ctrl=ctrl, fast=fast):
                    p = physics.plant
                    saved = p._fast
                    if not fast:
                        p._fast = None
                    try:
                        ts = env.reset()
                        ctrl.reset(p.road, 0)
                        step_env, step_ctrl, sig = env.step, ctrl.step, physics.signals
                        k = 0
                        t0 = CLOCK()
                        while k < n_ctrl:
                            action[0] = step_ctrl(sig())
                            ts = step_env(action)
                            k += 1
                            if ts.last():
                                break
                        t = CLOCK() - t0
                    finally:
                        p._fast = saved
                    if k != n_ctrl:
                        raise RuntimeError(f"dm_control episode ended after {k} of {n_ctrl} steps")
                    return t / n_ctrl
                blocks[f"{route}_{name}"] = dm
        trivial = _trivial_environment(physics, n_ctrl * dt + 0.5 * dt)

        def dm_trivial():
            trivial.reset()
            step_env = trivial.step
            t0 = CLOCK()
            for _ in range(n_ctrl):
                step_env(action)
            return (CLOCK() - t0) / n_ctrl
        blocks["dm_trivial"] = dm_trivial
    return blocks


def _flat_radial_blocks(cfg, road, controllers: dict, n_ctrl: int) -> dict:
    """The same car on its radial tyres on the flat road (``tyre.flat_road_vertical: radial_spring``, opt-in):
    its own floor (bare ``mj_step`` of its model: the wheels touch nothing) and the lean runner's LQR and
    NeuroDOB on it (``flat_radial_*``). Nothing to time when ``cfg``'s tyre has no radial spring."""
    from neurodob.sim.rollout import rollout
    from neurodob.vehicle.plant import Plant

    if cfg.tyre.vertical_model != "radial_spring":
        return {}
    radial = cfg if cfg.tyre.flat_road_vertical == "radial_spring" else cfg.replace(
        **{"tyre.flat_road_vertical": "radial_spring"})
    plant = Plant(radial, road)
    n_phys = n_ctrl * plant.n_substeps
    dt = plant.control_timestep_s

    floor = floor_timer(plant, n_phys)

    blocks = {"flat_radial_floor": floor}
    for name in ("lqr", "neurodob"):
        if name in controllers:
            def lean(ctrl=controllers[name]):
                t0 = CLOCK()
                tr = rollout(ctrl, plant=plant, duration_s=n_ctrl * dt, seed=0, record_qpos=True)
                t = CLOCK() - t0
                if tr.info["steps"] != n_ctrl:
                    raise RuntimeError(f"closed loop ended early: {tr.info['termination']}")
                return t / n_ctrl
            blocks[f"flat_radial_lean_{name}"] = lean
    return blocks


def _trivial_environment(physics, time_limit_s: float):
    """A dm_control ``Environment`` on the lane-keeping ``physics`` whose task does nothing of its own: the
    action goes to the steering, one constant observation, reward 0, no termination. Its step is the plant
    step and projection plus dm_control's own per-step work: the floor of the dm_control path."""
    from collections import OrderedDict

    from dm_control.rl import control
    from dm_control.suite import base

    class _Trivial(base.Task):
        _obs = OrderedDict(zero=np.zeros(1))

        def initialize_episode(self, physics):
            physics.reset_episode(0)
            super().initialize_episode(physics)

        def action_spec(self, physics):
            from dm_env import specs

            return specs.BoundedArray((1,), np.float64, -np.ones(1), np.ones(1), name="steer_rad")

        def before_step(self, action, physics):
            physics.set_steering(action[0])

        def get_observation(self, physics):
            return self._obs

        def get_reward(self, physics):
            return 0.0

    return control.Environment(physics, _Trivial(random=0), time_limit=time_limit_s,
                               control_timestep=physics.plant.control_timestep_s)


_NEURODOB_KEYS = ("closed_loop_neurodob_control_steps_per_s", "overhead_ratio", "realtime_factor_neurodob",
                  "dm_control_neurodob_control_steps_per_s", "dm_control_neurodob_overhead_ratio")


def section(ctx: Context) -> Section:
    """The floor, the plant step on both step paths, the lean runner (compiled and Python paths), the
    dm_control environment and dm_control on a trivial task (that path's floor), interleaved within each
    repetition; every ratio per repetition, medians over ``max(reps, MIN_REPEATS)`` repetitions.

    A block that raises is a failure (its numbers ``failed: ...``, listed in ``failed``); no floor, no section."""
    from neurodob.controllers import make_controller
    from neurodob.experiments.plants import plant_for
    from neurodob.road.geometry import load_road
    from neurodob.vehicle.plant import Plant

    sec = Section()
    cfg = ctx.cfg
    plant = ctx.plant = plant_for(cfg, load_road(ROAD))
    sec.values["step_path"] = plant.substeps.path  # how the substeps call MuJoCo: c (compiled) or python
    sec.values["step_path_fallback_reason"] = plant.substeps.fallback_reason
    python_plant = Plant(cfg, road=plant.road, step_path="python") if plant.substeps.path == "c" else None
    ctrls = ctx.ctrls = {"lqr": make_controller("lqr", plant=cfg), "preview": make_controller("preview", plant=cfg)}
    if ctx.model is None:
        sec.lack(_NEURODOB_KEYS, "no NeuroDOB model")
    else:
        ctrls["neurodob"] = make_controller("neurodob", plant=cfg, model=ctx.model)  # a bad model fails the section
    try:
        from neurodob import tasks  # noqa: F401
        use_dm = True
    except ImportError as exc:   # dm_control not installed: that path is unavailable, not failed
        use_dm = False
        sec.lack([f"dm_control_{n}_{k}" for n in (*ctrls, "trivial") for k in ("control_steps_per_s", "overhead_ratio")],
                 exc)
    blocks = _closed_loop_blocks(plant, ctrls, ctx.n_ctrl, use_dm, python_plant)
    blocks.update(_flat_radial_blocks(cfg, plant.road, ctrls, ctx.n_ctrl))
    times: dict = {name: [] for name in blocks}
    failed: dict = {}
    for name, fn in blocks.items():  # warm-up (numba, caches)
        try:
            fn()
        except Exception as exc:  # noqa: BLE001 - reported below as a failure of this block, never hidden
            failed[name] = exc
    if "floor" in failed:
        raise RuntimeError(f"the physics floor could not run: {failed['floor']}")
    reps = max(ctx.reps, MIN_REPEATS)
    for _ in range(reps):
        for name, fn in blocks.items():
            if name not in failed:
                times[name].append(timed(fn))
    nsub, dt = plant.n_substeps, plant.control_timestep_s
    floor = times["floor"]

    def ratio(name, per=1.0):   # per repetition: the block's time per physics step over that repetition's floor
        return [t / per / f for t, f in zip(times[name], floor)]

    t_floor = sec.median("floor_us_per_physics_step", [t * 1e6 for t in floor]) * 1e-6
    sec.values["floor_steps_per_s"] = 1.0 / t_floor
    sec.values["floor_realtime_factor"] = cfg.simulation.physics_timestep_s / t_floor
    for name, key in (("tracker_update", "tracker_update_us"), ("plant_step", "plant_step_us_per_physics_step"),
                      ("plant_step_observe", "plant_step_observe_us_per_physics_step"),
                      ("plant_step_python", "plant_step_python_path_us_per_physics_step")):
        if name in failed:
            sec.fail(key, failed[name], name)
        elif name in blocks:
            sec.median(key, [t * 1e6 for t in times[name]])
    if "plant_step" in times and "plant_step" not in failed:
        sec.median("plant_step_ratio", ratio("plant_step"))
    if "plant_step_python" in blocks and "plant_step_python" not in failed:
        sec.median("plant_step_python_path_ratio", ratio("plant_step_python"))
    routes = [("lean", "closed_loop", n) for n in ctrls] + [("lean_python", "closed_loop_python", n) for n in ctrls]
    routes += [("dm", "dm_control", n) for n in (*ctrls, "trivial")]
    routes += [("dm_python_plant", "dm_control_python_plant", n) for n in ctrls]
    for route, prefix, name in routes:
        key, label = f"{route}_{name}", f"{prefix}_{name}"
        keys = [f"{label}_{k}" for k in ("control_steps_per_s", "us_per_control_step", "overhead_ratio",
                                        "realtime_factor")]
        if key in failed:
            sec.fail(keys, failed[key], key)
        elif key in blocks:
            t_step = sec.median(keys[1], [t * 1e6 for t in times[key]]) * 1e-6  # per control step
            sec.values[keys[0]] = 1.0 / t_step
            sec.median(keys[2], ratio(key, nsub))
            sec.median(keys[3], [dt / t for t in times[key]])
    if "flat_radial_floor" in times and "flat_radial_floor" not in failed:   # the radial tyre on the flat road
        f_rad = times["flat_radial_floor"]
        sec.median("flat_radial_floor_us_per_physics_step", [t * 1e6 for t in f_rad])
        sec.median("flat_radial_floor_over_contact_floor", [a / b for a, b in zip(f_rad, floor)])
        for name in ctrls:
            key = f"flat_radial_lean_{name}"
            keys = [f"closed_loop_flat_radial_{name}_{k}" for k in ("us_per_control_step", "overhead_ratio",
                                                                     "over_contact_floor_ratio", "realtime_factor")]
            if key in failed:
                sec.fail(keys, failed[key], key)
            elif key in times:
                sec.median(keys[0], [t * 1e6 for t in times[key]])
                sec.median(keys[1], [t / nsub / f for t, f in zip(times[key], f_rad)])   # over its own floor
                sec.median(keys[2], ratio(key, nsub))                                     # over today's floor
                sec.median(keys[3], [dt / t for t in times[key]])
    elif "flat_radial_floor" in failed:
        sec.fail("flat_radial_floor_us_per_physics_step", failed["flat_radial_floor"], "flat_radial_floor")
    if "dm_trivial" in times and "dm_trivial" not in failed and "plant_step_observe" not in failed:
        # dm_control's own cost per control step: its trivial task over the same plant step and projection
        sec.median("dm_control_own_overhead_us_per_control_step",
                   [(a - nsub * b) * 1e6 for a, b in zip(times["dm_trivial"], times["plant_step_observe"])])
    for a, b, key in (("lean_preview", "lean_lqr", "closed_loop_preview_over_lqr"),   # preview's cost against LQR's
                      ("lean_python_lqr", "lean_lqr", "closed_loop_python_over_compiled_lqr"),
                      ("lean_python_neurodob", "lean_neurodob", "closed_loop_python_over_compiled_neurodob"),
                      ("dm_python_plant_lqr", "dm_lqr", "dm_control_python_plant_over_compiled_lqr"),
                      ("dm_python_plant_neurodob", "dm_neurodob", "dm_control_python_plant_over_compiled_neurodob")):
        if a in times and b in times and a not in failed and b not in failed:
            sec.median(key, [x / y for x, y in zip(times[a], times[b])])
    v = sec.values
    if "closed_loop_neurodob_overhead_ratio" in v:
        v["overhead_ratio"] = v["closed_loop_neurodob_overhead_ratio"]
        sec.spread["overhead_ratio"] = sec.spread["closed_loop_neurodob_overhead_ratio"]
        v["realtime_factor_neurodob"] = v["closed_loop_neurodob_realtime_factor"]
        sec.spread["realtime_factor_neurodob"] = sec.spread["closed_loop_neurodob_realtime_factor"]
    else:
        why = sec.missing.get("closed_loop_neurodob_control_steps_per_s", "unavailable: no NeuroDOB run")
        for k in _NEURODOB_KEYS:
            sec.missing.setdefault(k, why)
    return sec
