#!/usr/bin/env python
"""Evaluate YOUR controller on the neurodob task suite, episode by episode as ``neurodob suite`` does.

    python tasks/evaluate_on_suite.py --tasks paper --episodes 2

A controller is any object with ``reset(road, seed)`` and ``step(obs) -> road-wheel angle [rad]``
(``obs``: the :mod:`neurodob.signals` vector). The example below is LQR+FF with a gain on the
curvature 1 s ahead; replace ``MyController`` with yours. The episodes are the same as those of
``neurodob suite --seed 0`` (``episode_seed``), so the numbers compare with its table.
"""
import argparse

from neurodob import tasks
from neurodob import signals as S
from neurodob.controllers import Controller, make_controller
from neurodob.experiments.suite import episode_seed, run_episode, select_tasks


class MyController(Controller):
    """LQR+FF plus a little of the curvature ahead (an example, not a tuned controller)."""

    name = "my-controller"

    def __init__(self, plant_cfg, preview_gain_rad_m: float = 0.3):
        self.base = make_controller("lqr-ff", plant=plant_cfg)
        self.k = preview_gain_rad_m

    def reset(self, road=None, seed=None) -> None:
        self.base.reset(road, seed)

    def step(self, obs) -> float:
        return self.base.step(obs) + self.k * (obs[S.CURVATURE_PREVIEW] - obs[S.CURVATURE])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--tasks", nargs="+", default=["paper"], help="tags or task names (default: paper)")
    ap.add_argument("--episodes", type=int, default=1)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--time-limit", type=float, default=None, help="episode time limit [s]")
    args = ap.parse_args()
    print("task                          episode   return   e_y RMSE [m]  termination")
    for domain, task in select_tasks(args.tasks):
        for e in range(args.episodes):
            s = episode_seed(args.seed, e)
            kw = {"random": s} if args.time_limit is None else {"random": s, "time_limit": args.time_limit}
            env = tasks.load(domain, task, task_kwargs=kw)
            res = run_episode(env, MyController(env.physics.plant.cfg), s)
            print(f"{domain}/{task:<18} {e:>7d} {res['return']:>8.1f} {res['rmse_e_y_m']:>14.5f}  {res['termination']}")


if __name__ == "__main__":
    main()
