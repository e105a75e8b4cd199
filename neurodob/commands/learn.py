"""``neurodob learn``: NeuroDOB trained by closed-loop data aggregation (DAgger or DART).

Round 0 is the paper's recipe of data (the driver drives, the model is trained on its drive); every
later round adds the states the closed loop visits, labelled by the driver in shadow, synchronised to
the wheel (DAgger), or the driver's drive with injected steering noise (DART). Roads play three roles:
``--road`` (training), ``--validation-road`` (every choice; default: seeded roads of each training
road's family) and the test roads you evaluate on afterwards. See :mod:`neurodob.sim.aggregation`.
The model's form is chosen per driver on validation among ``--recipe`` candidates (default: linear,
linear-history, mlp, mlp-history: :data:`neurodob.sim.aggregation.RECIPES`); ``--config`` gives one
``TrainConfig`` instead (the paper's network with ``features`` left out).

Writes ``--out`` (the selected round's checkpoint, with the per-round table under ``learn``) and,
beside it in ``<out>.rounds/``, every round's datasets and model (each written atomically as soon as
it exists) and ``summary.json``.

``--log FILE`` instead (repeatable; datasets from ``collect`` or ``import-log``): offline behaviour
cloning where no driver can be queried (:mod:`neurodob.sim.offline`): the same candidate recipes,
chosen on the held-out end of each log (``--validation-fraction``), in closed loop when ``--road``
names the road the log was driven on, else open loop. Candidates go to ``<out>.rounds/``.
"""
from __future__ import annotations

HELP = "train NeuroDOB by closed-loop data aggregation (round 0 = the paper's recipe, then DAgger or DART rounds)"


def configure(parser) -> None:
    parser.add_argument("--road", action="append", default=None, metavar="ROAD",
                        help="training road (built-in name or YAML); repeat for several. With --log: the road the "
                             "log was driven on (optional; gives the closed-loop validation)")
    parser.add_argument("--driver", default=None, metavar="D",
                        help="driver profile (D0 ... D9), YAML file, or plug-in FILE.py:Class / package.module:Class")
    parser.add_argument("--log", action="append", default=None, metavar="FILE",
                        help="learn offline from a logged drive (.npz dataset) instead of a driver; repeat for several")
    parser.add_argument("--validation-fraction", type=float, default=0.3, metavar="F",
                        help="with --log: the held-out end of each log that chooses the recipe (default 0.3)")
    parser.add_argument("--validation-road", action="append", default=None, metavar="ROAD",
                        help="validation road (built-in name or YAML); repeat for several (default: seeded roads "
                             "of each training road's family)")
    parser.add_argument("--recipe", action="append", default=None, metavar="NAME",
                        help="candidate recipe, chosen on validation; repeat for several (default: all of "
                             "linear, linear-history, mlp, mlp-history)")
    parser.add_argument("--out", required=True, metavar="MODEL", help="checkpoint to write (the selected round)")
    parser.add_argument("--rounds", type=int, default=None, metavar="N", help="rounds in all, round 0 included (default 3)")
    parser.add_argument("--method", default=None, metavar="M", help="dagger (default) or dart")
    parser.add_argument("--seed", type=int, default=0, metavar="N", help="seed of the drives and the training (default 0)")
    parser.add_argument("--plant", default="default", metavar="P", help="plant profile or YAML file (default: default)")
    parser.add_argument("--duration", type=float, default=None, metavar="S",
                        help="simulated time per road and round [s] (default: the whole road)")
    parser.add_argument("--beta", type=float, default=None, metavar="B",
                        help="DAgger: probability of the driver's command in round i is B^i (default 0)")
    parser.add_argument("--config", default=None, metavar="FILE", help="training YAML (keys of TrainConfig)")
    parser.add_argument("--sensors", default=None, metavar="NAME|FILE",
                        help="sensor profile the learned model and the shadow LQR read (and the data log) through: ideal, production, degraded or a YAML "
                             "file (default: none, the true state; ideal gives the same numbers through the sensors)")
    parser.add_argument("--quiet", action="store_true", help="no progress bar")


def _rounds_dir(out):
    from pathlib import Path

    p = Path(out)
    return p.with_name(p.name + ".rounds")


def run_log(args) -> int:
    """``--log``: offline behaviour cloning (:func:`neurodob.sim.offline.learn_from_log`)."""
    from neurodob.config import check_range
    from neurodob.errors import ConfigError
    from neurodob.io import atomic_write, json_text, output
    from neurodob.learning.dataset import load_dataset
    from neurodob.road.geometry import load_road
    from neurodob.vehicle.plant_config import load_plant

    for flag, given in (("--driver", args.driver), ("--rounds", args.rounds), ("--method", args.method),
                        ("--beta", args.beta), ("--validation-road", args.validation_road), ("--config", args.config),
                        ("--sensors", args.sensors), ("--duration", args.duration)):
        if given is not None:
            raise ConfigError("not with --log (a log has no driver to query: no rounds, no drives of its own)",
                              field=flag)
    if args.road and len(args.road) > 1:
        raise ConfigError("with --log, give at most one road (the one the logs were driven on)", field="--road")
    check_range("--seed", args.seed, 0, 2**63 - 1)
    check_range("--validation-fraction", args.validation_fraction, 0.05, 0.8)
    rounds_dir = _rounds_dir(args.out)
    with output(args.out, inputs=[*args.log, *(args.road or []), args.plant], what="--out") as out:
        logs = [load_dataset(p) for p in args.log]
        road = load_road(args.road[0]) if args.road else None
        plant = load_plant(args.plant)
        from neurodob.commands.train import warn_local_stability
        from neurodob.learning.train import save_checkpoint
        from neurodob.sim.offline import learn_from_log

        ckpt = learn_from_log(logs, plant, rounds_dir, recipes=args.recipe, validation_fraction=args.validation_fraction,
                              seed=args.seed, road=road)
        save_checkpoint(ckpt, out.path)
    info = ckpt["learn"]
    atomic_write(rounds_dir / "summary.json", lambda fh: fh.write(json_text(info, indent=1)), mode="w")
    sp = info["split"]
    print(f"logs: {', '.join(map(str, info['logs']))}; training: the first {1 - sp['validation_fraction']:.0%} of each "
          f"({sp['train_rows']} rows), validation: the rest after {sp['gap_s']:g} s ({sp['validation_rows']} rows)"
          + (f", closed loop on {info['road']}" if info["road"] else ", open loop (no --road)"))
    for name, sc in info["recipes"].items():
        cl = f", {sc['rmse_e_y_vs_log_m']:.4f} m e_y from the log in closed loop" if "rmse_e_y_vs_log_m" in sc else ""
        print(f"recipe {name}: {sc['rmse_steer_rad']:.5f} rad steering RMS from the log on validation{cl}"
              + (" (chosen)" if name == info["recipe"] else ""))
    print(f"wrote {args.out} (recipe {info['recipe']}: {info['model_path']}"
          f"{', history inputs' if info['history_inputs'] else ''}; chosen by {info['chosen_by']})")
    warn_local_stability(ckpt, args.out)
    return 0


def run(args) -> int:
    from neurodob.config import check_range
    from neurodob.controllers.driver import load_driver
    from neurodob.errors import ConfigError
    from neurodob.io import atomic_write, json_text, output
    from neurodob.road.geometry import load_road, run_reach_m
    from neurodob.vehicle.plant_config import load_plant

    if args.log:
        return run_log(args)
    if not args.road or args.driver is None:
        raise ConfigError("give --road and --driver (or --log FILE to learn from a logged drive)",
                          field="--road" if not args.road else "--driver")
    args.rounds = 3 if args.rounds is None else args.rounds
    args.method = args.method or "dagger"
    check_range("--seed", args.seed, 0, 2**63 - 1)
    if args.duration is not None:   # before the roads are read (their reach follows from it)
        check_range("--duration", args.duration, 0.0, 3600.0, lo_open=True)
    if args.method not in ("dagger", "dart"):
        raise ConfigError("unknown method; allowed: dagger, dart", field="--method", value=args.method)
    opts = {"rounds": args.rounds, "method": args.method, "duration_s": args.duration}
    if args.recipe:
        opts["recipes"] = tuple(args.recipe)
    if args.recipe and args.config:
        raise ConfigError("give --recipe or --config, not both", field="--recipe")
    if args.beta is not None:
        opts["beta"] = args.beta
    rounds_dir = _rounds_dir(args.out)
    with output(args.out, inputs=[*args.road, *(args.validation_road or []), args.driver, args.plant, args.config,
                                  args.sensors],
                what="--out") as out:
        # a long road only as far as --duration reaches (its validation family is then measured on that part)
        reach = run_reach_m(args.duration)
        roads = [load_road(r, reach_m=reach) for r in args.road]
        val_roads = [load_road(r, reach_m=reach) for r in args.validation_road] if args.validation_road else None
        driver, plant = load_driver(args.driver), load_plant(args.plant)
        from neurodob.sensing import load_sensors

        sensors = None if args.sensors is None else load_sensors(args.sensors)
        # the simulator after the files are read: a bad file costs no imports
        from neurodob.commands.train import warn_local_stability
        from neurodob.learning.train import load_train_config, save_checkpoint
        from neurodob.sim.aggregation import LearnConfig, learn

        try:
            cfg = LearnConfig(**opts)
        except ConfigError as exc:  # name the option, not the config field
            flag = {"rounds": "--rounds", "duration_s": "--duration", "beta": "--beta",
                    "recipes": "--recipe"}.get(str(exc.field), exc.field)
            raise ConfigError(exc.detail, field=flag, value=exc.value) from None

        train_cfg = load_train_config(args.config) if args.config else None
        if args.duration is not None:
            check_range("--duration", args.duration, 100 * plant.simulation.control_timestep_s, 3600.0)
        ckpt = learn(roads, driver, plant, rounds_dir, cfg, train_cfg, seed=args.seed, progress=not args.quiet,
                     validation_roads=val_roads, sensors=sensors)
        save_checkpoint(ckpt, out.path)
    info = ckpt["learn"]
    table = info["rounds"]
    atomic_write(rounds_dir / "summary.json", lambda fh: fh.write(json_text(ckpt["learn"], indent=1)), mode="w")
    print(f"training roads: {', '.join(info['roads'])}; validation roads: {', '.join(info['validation_roads'])}")
    for name, r in info["recipes"].items():
        print(f"recipe {name}: {r['validation_rmse_e_y_vs_driver_m']:.4f} m from the driver on validation"
              + (" (chosen)" if name == info["recipe"] else ""))
    for r in table:
        ls = r["local_stability"]
        print(f"round {r['round']}: {r['rows']} rows, {r['mean_rmse_e_y_vs_driver_m']:.4f} m from the driver on "
              f"validation ({'kept' if r['kept'] else 'dropped: not better'}), local radius max "
              f"{ls['local_spectral_radius_max']:.4f}")
    if info.get("plain_lqr"):
        pl = info["plain_lqr"]
        print(f"plain LQR: {pl['validation_rmse_e_y_vs_driver_m']:.4f} m from the driver on validation"
              + (" -- closer than every learned model: the checkpoint is plain LQR (epsilon1 = 0)" if pl["returned"] else ""))
    print(f"wrote {args.out} (round {info['selected_round']} of {len(table)}, {args.method}, recipe {info['recipe']}: "
          f"{info['model_path']}{', history inputs' if info['history_inputs'] else ''}); rounds in {rounds_dir}")
    warn_local_stability(ckpt, args.out)
    return 0
