"""``neurodob sweep CONFIG.yaml``: the cross product of a sweep config, resumable, serial/process/Ray."""
from __future__ import annotations

HELP = "run a resumable sweep (roads x drivers x controllers x speeds x frictions x plants x seeds x sensors)"


def configure(parser) -> None:
    parser.add_argument("config", help="sweep YAML file (see examples/sweep_small.yaml)")
    parser.add_argument("--executor", choices=("serial", "process", "ray"), default="process",
                        help="where runs execute (default: a process pool on this machine)")
    parser.add_argument("--workers", type=int, default=None,
                        help="parallel workers (default: the CPUs this process may use)")
    parser.add_argument("--address", default=None,
                        help="Ray cluster address (e.g. ray://head:10001 or auto); default: start a local Ray")
    parser.add_argument("--out", default=None,
                        help="sweep folder for results.jsonl and the summary (default: out/sweeps/<config name>)")
    parser.add_argument("--sensors", default=None, metavar="NAME|FILE",
                        help="sensor profile every run's controllers read through: ideal, production, degraded or a "
                             "YAML file; replaces the config's sensors axis (default: the config's, else none, the "
                             "true state)")
    parser.add_argument("--quiet", action="store_true", help="no progress bar")


def run(args) -> int:
    import sys
    from pathlib import Path

    from neurodob.experiments.sweep import ExecutorUnavailable, format_summary, load_sweep_config, run_sweep

    from neurodob.config import check_range
    from neurodob.errors import ConfigError

    if args.address and args.executor != "ray":
        raise ConfigError(f"--address {args.address} needs --executor ray")
    if args.workers is not None:
        check_range("--workers", args.workers, 1, 4096)
    cfg = load_sweep_config(args.config)
    if args.sensors is not None:
        import dataclasses

        from neurodob.sensing.config import load_sensors

        load_sensors(args.sensors)   # a bad profile names its own file, not the sweep config
        cfg = dataclasses.replace(cfg, sensors=(args.sensors,))
    out = Path(args.out) if args.out else Path("out") / "sweeps" / cfg.name
    try:
        stats = run_sweep(cfg, out, executor=args.executor, workers=args.workers, address=args.address,
                          progress=False if args.quiet else None)
    except ConfigError as exc:  # a road, driver, plant or controller of the config that does not resolve
        raise exc.in_file(args.config) from None
    except ExecutorUnavailable as exc:
        print(f"neurodob sweep: {exc}", file=sys.stderr)
        return 3
    print(format_summary(stats["summary"]))
    print(f"{stats['total']} runs: {stats['ran']} ran ({stats['errors']} failed), {stats['skipped']} already done; "
          f"results in {out / 'results.jsonl'}, summary in {out / 'summary.md'}")
    return 1 if stats["errors"] else 0
