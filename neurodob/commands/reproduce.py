"""``neurodob reproduce``: the paper end to end (three cases, steering experiment, personalisation, report)."""
from __future__ import annotations

HELP = "reproduce the paper: collect, train, evaluate, steering experiment, personalisation; writes DIR/report.md"


def configure(parser) -> None:
    parser.add_argument("--out", default="out/reproduce", help="output folder (default out/reproduce)")
    parser.add_argument("--seeds", type=int, default=None, help="number of seeds (default 3; quick: 1)")
    parser.add_argument("--quick", action="store_true", help="short runs and few epochs (a smoke test, minutes -> seconds)")
    parser.add_argument("--plant", default="default", help="plant profile name or YAML file")
    parser.add_argument("--workers", type=int, default=None, help="worker processes (default: one per core)")
    parser.add_argument("--driver", default=None, metavar="D",
                        help="the cases' driver (default D0): a profile, YAML file or plug-in FILE.py:Class")
    parser.add_argument("--sensors", default=None, metavar="NAME|FILE",
                        help="sensor profile every closed-loop run reads through (ideal, production, degraded or a "
                             "YAML file; default: none, the true state as in the paper)")
    parser.add_argument("--compare-sensors", default="production", metavar="NAME|FILE|none",
                        help="a second sensor profile the paper's cases, the trade-off and the many-roads statistics "
                             "also run under, side by side (default production; none: not run)")


def _absolute_entry(name: str) -> str:
    """A driver name as the workers can load it from any folder: a relative file path made absolute."""
    from pathlib import Path

    from neurodob.plugins import is_entry

    if is_entry(name):
        file, _, cls = name.rpartition(":")
        return f"{Path(file).resolve()}:{cls}" if file.endswith(".py") else name
    return str(Path(name).resolve()) if name.endswith((".yaml", ".yml")) else name


def run(args) -> int:
    from neurodob.config import check_range
    from neurodob.vehicle.plant_config import load_plant
    from neurodob.experiments.reproduce import ReproduceConfig, reproduce

    if args.seeds is not None:
        check_range("--seeds", args.seeds, 1, 100)
    if args.workers is not None:
        check_range("--workers", args.workers, 1, 64)
    from pathlib import Path

    from neurodob.io import check_output

    check_output(Path(args.out) / "report.md", what="--out")  # the folder must be writable before any work
    load_plant(args.plant)  # fail before any work on a bad plant
    kw = {"plant": args.plant, "workers": args.workers}
    if args.driver is not None:
        from neurodob.controllers.driver import load_driver

        load_driver(args.driver)  # resolved here to fail early; the workers load it again by the same name
        kw["driver"] = _absolute_entry(args.driver)
    if args.sensors is not None:
        from neurodob.sensing import load_sensors

        load_sensors(args.sensors)
        kw["sensors"] = args.sensors
    if args.compare_sensors != "none":
        from neurodob.sensing import load_sensors

        load_sensors(args.compare_sensors)   # a bad profile fails here, before any work
    kw["compare_sensors"] = None if args.compare_sensors == "none" else args.compare_sensors
    if args.quick:
        cfg = ReproduceConfig.quick_config(seeds=args.seeds or 1, **kw)
    else:
        cfg = ReproduceConfig(seeds=args.seeds or 3, **kw)
    from neurodob.io import output_folder

    with output_folder(args.out):   # a failure (a full disk) leaves none of the folders this run made
        m = reproduce(args.out, cfg)
    print(f"wrote {args.out}/report.md and metrics.json in {m['wall_time_s']:.0f} s")
    for case, cm in m["cases"].items():
        lq = sum(cm["controllers"]["lqr"]["rmse_e_y_m"]) / len(m["seeds"])
        nd = sum(cm["controllers"]["neurodob"]["rmse_e_y_m"]) / len(m["seeds"])
        print(f"  {case}: e_y RMSE LQR {lq:.4f} m -> NeuroDOB {nd:.4f} m ({100 * (nd - lq) / lq:+.1f} %)")
    return 0
