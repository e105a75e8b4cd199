"""``neurodob robustness``: every controller against friction, speed, gusts, mass, tyre stiffness and delay."""
from __future__ import annotations

HELP = ("robustness suite: controllers designed on the nominal model, one plant factor (or the sensor quality) "
        "changed at a time (resumable)")


def configure(parser) -> None:
    parser.add_argument("--controllers", default=None, metavar="A,B,...|FILE.yaml",
                        help="comma-separated controller names or plug-ins FILE.py:Class / package.module:Class "
                             "(default: lqr,lqr-ff,dob,lqr-ff-dob,preview,preview-dob,neurodob), "
                             "or a YAML file with a 'controllers' list in the sweep schema (name, label, options, "
                             "model), e.g. examples/robustness_dob_bandwidth.yaml")
    parser.add_argument("--factors", default=None, metavar="F,G,...",
                        help="only these factors (friction, speed, speed (scheduled), gusts, mass, rear stiffness, "
                             "delay, bank, crown, sensor quality); the nominal point always runs")
    parser.add_argument("--driver", default=None, metavar="D",
                        help="driver of --controllers driver: profile (D0 ... D9), YAML file or plug-in FILE.py:Class "
                             "(default D0)")
    parser.add_argument("--sensors", default=None, metavar="NAME|FILE",
                        help="sensor profile the controllers read through in every condition but the sensor quality "
                             "factor's: ideal, production, degraded or a YAML file (default: none, the true state)")
    parser.add_argument("--model", action="append", default=None, metavar="FILE",
                        help="NeuroDOB checkpoint, repeatable (one neurodob row each); default: the paper's "
                             "recipe (D0 on map1, 100 s) trained once into OUT/models")
    parser.add_argument("--quick", action="store_true",
                        help="20 s per run, and a quickly trained NeuroDOB (30 s of data, 40 epochs)")
    parser.add_argument("--out", default="out/robustness", help="output folder (default out/robustness)")
    parser.add_argument("--plant", default="default", help="plant profile or YAML file the controllers design on")
    parser.add_argument("--workers", type=int, default=None, help="worker processes (default: one per core)")
    parser.add_argument("--json", action="store_true", help="print the summary as JSON instead of the tables")
    parser.add_argument("--quiet", action="store_true", help="no progress bar")


def parse_controllers(text: str | None, models: list[str] | None, default: tuple) -> list[tuple[str, str | None]]:
    """``[(name, model or None), ...]`` from ``--controllers`` and ``--model`` (one neurodob entry per model)."""
    from neurodob.controllers import controller_names
    from neurodob.errors import ConfigError

    names = [n.strip() for n in text.split(",")] if text else list(default)
    known = controller_names()
    from neurodob.plugins import is_entry, load_class

    for n in names:
        if is_entry(n):  # a plug-in: its class is loaded now, so a bad one fails before any work
            from neurodob.controllers.base import Controller

            load_class(n, Controller)
        elif n not in known:
            raise ConfigError(f"--controllers: unknown controller {n!r}; available: {', '.join(known)} "
                              f"(or a plug-in FILE.py:Class / package.module:Class)")
    if len(set(names)) != len(names):
        raise ConfigError(f"--controllers: {text!r} names a controller twice")
    if models and "neurodob" not in names:
        raise ConfigError("--model applies only when --controllers includes neurodob")
    out = []
    for n in names:
        if n == "neurodob" and models:
            out += [("neurodob", m) for m in models]
        else:
            out.append((n, None))
    return out


def run(args) -> int:
    from neurodob.io import json_text
    import sys
    from pathlib import Path

    from neurodob.config import check_range
    from neurodob.errors import ConfigError
    from neurodob.io import check_output
    from neurodob.vehicle.plant_config import load_plant

    if args.workers is not None:
        check_range("--workers", args.workers, 1, 64)
    load_plant(args.plant)   # before the simulator's imports
    if args.driver is not None:
        from neurodob.controllers.driver import load_driver

        load_driver(args.driver)   # a bad driver file or plug-in: one line naming it, before anything is written
    if args.sensors is not None:
        from neurodob.sensing.config import load_sensors

        load_sensors(args.sensors)
    from neurodob.experiments.sweep.config import ControllerEntry, controllers_from_file

    out = Path(args.out)
    file_entries = None
    if args.controllers and args.controllers.endswith((".yaml", ".yml")):
        if args.model:
            raise ConfigError("--model: give the models in the controllers file")
        file_entries = controllers_from_file(args.controllers)   # before the simulator's imports
    from neurodob.experiments.robustness import (DEFAULT_CONTROLLERS, RobustnessConfig, format_tables,
                                                 paper_recipe_model, run_robustness, select_conditions)

    conditions = select_conditions(args.factors)   # before a default NeuroDOB is trained into OUT/models

    if file_entries is not None:
        check_output(out / "robustness.md", inputs=[args.controllers] + [c.model for c in file_entries if c.model],
                     what="--out")
        ctrls = list(file_entries)
        if args.driver is not None and not any(c.name == "driver" for c in ctrls):
            raise ConfigError("--driver applies only when the controllers include driver")
    else:
        entries = parse_controllers(args.controllers, args.model, DEFAULT_CONTROLLERS)
        if args.driver is not None and not any(n == "driver" for n, _ in entries):
            raise ConfigError("--driver applies only when --controllers includes driver")
        for _, m in entries:
            if m is not None and not Path(m).is_file():
                raise ConfigError(f"--model {m}: no such file")
        check_output(out / "robustness.md", inputs=[m for _, m in entries if m], what="--out")
        ctrls = []
        for name, model in entries:
            if name == "neurodob" and model is None:
                print("training the paper's NeuroDOB (D0 on map1) into", out / "models", file=sys.stderr)
                model = paper_recipe_model(out, args.plant, quick=args.quick)
                ctrls.append(ControllerEntry("neurodob", model=model, label="neurodob (paper recipe)"))
            else:
                ctrls.append(ControllerEntry(name, model=model))
    cfg = RobustnessConfig(controllers=tuple(ctrls), plant=args.plant, duration_s=20.0 if args.quick else None,
                           conditions=conditions, driver=args.driver, sensors=args.sensors)
    summ = run_robustness(cfg, out, workers=args.workers, progress=False if args.quiet else None)
    if args.json:
        print(json_text(summ, indent=2, sort_keys=True))
    else:
        print(format_tables(summ))
        st = summ["stats"]
        print(f"{st['total']} runs: {st['ran']} ran ({st['errors']} failed), {st['skipped']} already done; "
              f"tables in {out / 'robustness.md'}, heat map {out / 'robustness_rmse_e_y.png'}, runs in {out / 'results.jsonl'}")
    return 1 if summ["stats"]["errors"] else 0
