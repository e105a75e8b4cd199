"""What the sensors and the estimator cost on the lean runner's Python path."""
from __future__ import annotations

from neurodob.experiments.bench.core import MIN_REPEATS, Context, Section, timed


def section(ctx: Context) -> Section:
    """What the sensors and the estimator cost: LQR+FF on the lean runner's Python path (sensors run there)
    through ``production`` against the same run on the true state, alternating; ``sensors_cost_fraction`` is
    the extra time as a fraction of the true-state control step."""
    from neurodob.controllers import make_controller
    from neurodob.sensing import load_sensors
    from neurodob.sim.rollout import rollout

    sec = Section()
    prod = load_sensors("production")
    ctl = make_controller("lqr-ff", plant=ctx.cfg)
    T = 2.0 if ctx.quick else 8.0

    def run(sensors):
        def go():
            rollout(ctl, plant=ctx.plant, duration_s=T, seed=0, record_qpos=False, sensors=sensors, kernel=False)
        return go

    run(prod)()   # compile the filter's kernels outside the timing
    fr = []
    for _ in range(max(MIN_REPEATS, 5 if ctx.quick else 9)):
        plain, sens = timed(run(None)), timed(run(prod))
        fr.append((sens - plain) / plain)
    sec.median("sensors_cost_fraction", fr)
    return sec
