#!/usr/bin/env python
"""The measurements behind our closed-loop recipe (docs/closed_loop.md), printed as tables.

    python tools/closed_loop_ablations.py [--seed N] [--out DIR] [--only recipe|dead-zone|history|safeguard]
                                          [--drivers D0,D1,...]

Roles of the roads, in every table: training road map1; validation: two seeded roads of map1's family (the
default of ``learn``: every choice is made there); map2 (held out, never used for a choice) is printed for
information only.

* recipe: every built-in driver (``--drivers``, default D0-D9), ``neurodob learn``'s own choice among all its
  candidate recipes (``RECIPES``: linear, linear-history, mlp-history, plus mirrored twins where the driver's
  mirror test passes), 3 rounds of synchronised DAgger: each candidate's round-0 validation distance, the chosen
  recipe, the rounds on validation and the returned round; the returned model on map2.
* dead-zone: the satisficing drivers D4, D6 and D8 (a 0.1 m dead zone), behaviour cloning (one round) with input
  and model variants beyond the recipes (a static MLP; the state history without the command history; the
  command history from 0.05 s only; an MLP on the state history); validation and map2 distances; the drivers'
  perturbation floors (their noise-free drive against the same drive with 1e-5 / 1e-4 / 5e-4 rad of 1 Hz noise at
  the wheel, map2, 3 seeds) beside D5 (the same family without a dead zone).
* history: D3 with our recipe plus the state 0.25 s ago and the last command as inputs.
* safeguard: the paper's recipe for D1 with and without ``stability_weight = 1``: the local radius at
  the training states and along a map2 run, the validation loss, and the closed loop on map2.

Takes several minutes on two cores (recipe: about a minute per driver).
"""
from __future__ import annotations

import argparse
import dataclasses
import sys
from pathlib import Path


def _map2(model_path, driver, cfg, seed):
    from neurodob.controllers.neurodob import NeuroDOBController
    from neurodob.road.geometry import load_road
    from neurodob.sim.imitation import imitation_metrics, reference_drives
    from neurodob.sim.rollout import rollout, trajectory_metrics
    from neurodob.vehicle.plant import Plant

    plant = Plant(cfg, road=load_road("map2"))
    traj = rollout(NeuroDOBController.from_checkpoint(model_path, cfg), plant=plant, seed=seed, record_qpos=False)
    quiet, noisy = reference_drives(driver, plant, None, seed)
    return {**trajectory_metrics(traj), **imitation_metrics(traj, quiet, noisy)}


def recipe(out: Path, seed: int, drivers=tuple(f"D{i}" for i in range(10))) -> None:
    """``learn``'s own choice among every candidate recipe, per driver (module docstring)."""
    from neurodob.controllers.driver import load_driver
    from neurodob.learning.train import save_checkpoint
    from neurodob.road.geometry import load_road
    from neurodob.sim.aggregation import RECIPES, LearnConfig, learn
    from neurodob.vehicle.plant_config import load_plant

    cfg = load_plant("default")
    print("| driver | candidates, round 0 on validation [m] | chosen | validation by round [m] (returned) | "
          "map2 (held out) [m] |\n|---|---|---|---|---|")
    for d in drivers:
        ck = learn([load_road("map1")], load_driver(d), cfg, out / f"recipe_{d}", LearnConfig(rounds=3, recipes=tuple(RECIPES)),
                   seed=seed, progress=False)
        path = save_checkpoint(ck, out / f"recipe_{d}.pt")
        L = ck["learn"]
        cands = ", ".join(f"{n} {v['validation_rmse_e_y_vs_driver_m']:.4f}" for n, v in L["recipes"].items())
        rounds = " / ".join(f"{r['mean_rmse_e_y_vs_driver_m']:.4f}" for r in L["rounds"])
        m2 = _map2(path, load_driver(d), cfg, seed)
        print(f"| {d} | {cands} | {L['recipe']}{' -> plain LQR' if (L['plain_lqr'] or {}).get('returned') else ''} | "
              f"{rounds} ({L['selected_round']}) | {m2['rmse_e_y_vs_driver_m']:.4f} |", flush=True)


def history(out: Path, seed: int) -> None:
    """D3 with the linear recipe plus the state 0.25 s ago and the last command (module docstring)."""
    from neurodob.controllers.driver import load_driver
    from neurodob.learning.train import save_checkpoint
    from neurodob.road.geometry import load_road
    from neurodob.sim.aggregation import RECIPE, LearnConfig, learn
    from neurodob.vehicle.plant_config import load_plant

    cfg = load_plant("default")
    tc = dataclasses.replace(RECIPE, features=RECIPE.features + ("e_y_ago_0.25s", "e_psi_ago_0.25s", "delta_cmd_ago_0.01s"))
    print("| driver | variant | validation by round [m] | map2 (held out) [m] |\n|---|---|---|---|")
    ck = learn([load_road("map1")], load_driver("D3"), cfg, out / "history_D3", LearnConfig(rounds=3), tc, seed=seed,
               progress=False)
    save_checkpoint(ck, out / "history_D3.pt")
    rounds = " / ".join(f"{r['mean_rmse_e_y_vs_driver_m']:.4f}" for r in ck["learn"]["rounds"])
    m2 = _map2(out / "history_D3.pt", load_driver("D3"), cfg, seed)
    print(f"| D3 | linear path + history | {rounds} (returned: round {ck['learn']['selected_round']}) | "
          f"{m2['rmse_e_y_vs_driver_m']:.4f} |", flush=True)


def dead_zone(out: Path, seed: int) -> None:
    """Behaviour-cloning variants for the satisficing drivers, and their perturbation floors (module docstring)."""
    import numpy as np

    from neurodob.controllers.driver import load_driver, make_driver
    from neurodob.learning.train import save_checkpoint
    from neurodob.road.geometry import load_road
    from neurodob.sim.aggregation import RECIPES, LearnConfig, NoisyDriver, learn
    from neurodob.sim.imitation import distance
    from neurodob.sim.rollout import rollout
    from neurodob.vehicle.plant import Plant
    from neurodob.vehicle.plant_config import load_plant

    cfg = load_plant("default")
    lin, hist = RECIPES["linear"], RECIPES["linear-history"]
    state_hist = tuple(f for f in hist.features if "_ago_" in f and "delta_cmd" not in f)
    late_hist = tuple(f for f in hist.features if "_ago_" in f and f not in ("delta_cmd_ago_0.01s", "delta_cmd_ago_0.02s"))
    mlp = dict(hidden_sizes=(64, 64), dropout=0.0, max_epochs=40, early_stop_patience=8)
    variants = {"linear": lin, "linear-history": hist, "mlp-history": RECIPES["mlp-history"],
                "mlp, no history": dataclasses.replace(lin, **mlp),
                "linear + state history only": dataclasses.replace(lin, features=lin.features + state_hist),
                "linear + history, commands from 0.05 s": dataclasses.replace(lin, features=lin.features + late_hist),
                "mlp + state history only": dataclasses.replace(lin, features=lin.features + state_hist, **mlp)}
    map2 = Plant(cfg, load_road("map2"))
    print("| driver | variant | validation [m] | map2 (held out) [m] | returned |\n|---|---|---|---|---|")
    for d in ("D4", "D6", "D8"):
        for name, tc in variants.items():
            tag = f"dz_{d}_{name.replace(' ', '_').replace(',', '').replace('.', '')}"
            ck = learn([load_road("map1")], load_driver(d), cfg, out / tag, LearnConfig(rounds=1), tc, seed=seed,
                       progress=False)
            path = save_checkpoint(ck, out / f"{tag}.pt")
            m2 = _map2(path, load_driver(d), cfg, seed)
            print(f"| {d} | {name} | {ck['learn']['rounds'][0]['mean_rmse_e_y_vs_driver_m']:.4f} | "
                  f"{m2['rmse_e_y_vs_driver_m']:.4f} | {ck['learn']['model_path']} |", flush=True)
    print("\n| driver | perturbation floor on map2 at 1e-5 / 1e-4 / 5e-4 rad [m] (mean of 3 seeds) |\n|---|---|")
    for d in ("D4", "D5", "D6", "D8"):
        quiet = make_driver(load_driver(d), cfg).quiet()
        ref = rollout(quiet, plant=map2, seed=seed, record_qpos=False)
        cells = []
        for sigma in (1e-5, 1e-4, 5e-4):
            runs = [rollout(NoisyDriver(make_driver(load_driver(d), cfg).quiet(), sigma, 1.0, cfg.simulation.control_timestep_s,
                                        sync=False), plant=map2, seed=seed + k, record_qpos=False) for k in range(3)]
            cells.append(f"{np.mean([distance(r, ref)[0] for r in runs]):.4f}")
        print(f"| {d} | {' / '.join(cells)} |", flush=True)


def safeguard(out: Path, seed: int) -> None:
    from neurodob.controllers.driver import load_driver
    from neurodob.controllers.neurodob import NeuroDOBController
    from neurodob.learning.dataset import Dataset
    from neurodob.learning.train import TrainConfig, save_checkpoint, train
    from neurodob.road.geometry import load_road
    from neurodob.sim.collect import collect
    from neurodob.sim.safeguard import local_stability_along_run, plant_loop
    from neurodob.vehicle.plant import Plant
    from neurodob.vehicle.plant_config import load_plant

    cfg, drv = load_plant("default"), load_driver("D1")
    loop = plant_loop(cfg)
    cols, meta = collect(load_road("map1"), drv, cfg, 100.0, 1)
    print("| stability_weight | val loss | radius >= 1, training states | along map2 | map2: distance to D1 [m] | "
          "max abs e_y [m] | power above 2 Hz |\n|---|---|---|---|---|---|---|")
    for w in (0.0, 1.0):
        ck = train([Dataset(cols, meta)], TrainConfig(stability_weight=w), seed=seed, progress=False, loop=loop)
        path = save_checkpoint(ck, out / f"D1_paper_w{w:g}.pt")
        run = local_stability_along_run(NeuroDOBController.from_checkpoint(path, cfg), Plant(cfg, road=load_road("map2")),
                                        None, seed, loop=loop)
        m2 = _map2(path, drv, cfg, seed)
        print(f"| {w:g} | {ck['metrics']['best_val_loss']:.4f} | {ck['local_stability']['fraction_radius_at_least_1']:.3f} | "
              f"{run['fraction_radius_at_least_1']:.3f} | {m2['rmse_e_y_vs_driver_m']:.4f} | {m2['max_abs_e_y_m']:.3f} | "
              f"{m2['steer_power_above_2hz_fraction']:.3f} |", flush=True)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", default="out/closed_loop_ablations")
    ap.add_argument("--only", choices=("recipe", "dead-zone", "history", "safeguard"), default=None)
    ap.add_argument("--drivers", default=",".join(f"D{i}" for i in range(10)), help="recipe: the drivers")
    args = ap.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    if args.only in (None, "recipe"):
        recipe(out, args.seed, tuple(args.drivers.split(",")))
    if args.only in (None, "dead-zone"):
        dead_zone(out, args.seed)
    if args.only in (None, "history"):
        history(out, args.seed)
    if args.only in (None, "safeguard"):
        safeguard(out, args.seed)
    return 0


if __name__ == "__main__":
    sys.exit(main())
