"""``neurodob suite``: controllers on the registered dm_control tasks, through the Environment API (resumable)."""
from __future__ import annotations

HELP = ("evaluate controllers on the dm_control task suite (episode return, e_y RMSE, steering effort, lane "
        "departures; report.md and per-task plots)")


def configure(parser) -> None:
    parser.add_argument("--controllers", default=None, metavar="A,B,...|FILE.yaml",
                        help="comma-separated controller names or plug-ins FILE.py:Class / package.module:Class (a "
                             "neurodob.Controller; default: lqr,lqr-ff,dob,lqr-ff-dob,preview,preview-dob, "
                             "and neurodob for each --model), or a YAML file with a 'controllers' list in the sweep "
                             "schema (name, label, options: a plug-in's keyword arguments, model)")
    parser.add_argument("--driver", default=None, metavar="D",
                        help="driver of --controllers driver: profile (D0 ... D9), YAML file or plug-in FILE.py:Class "
                             "(default D0)")
    parser.add_argument("--sensors", default=None, metavar="NAME|FILE",
                        help="sensor profile the controllers read through: ideal, production, degraded or a YAML file "
                             "(default: none, the true state); metrics stay on the true state")
    parser.add_argument("--repeat-deterministic", action="store_true",
                        help="run every episode even where the task ignores its seed and the controller has no noise "
                             "(default: such a pair runs once and the report says so)")
    parser.add_argument("--random-start", action="store_true",
                        help="give the tasks that ignore their seed the random start of the *_normalised tasks (e_y "
                             "within +-0.2 m, e_psi within +-0.02 rad; task option random_start) so that every "
                             "episode differs, instead of running them once")
    parser.add_argument("--model", action="append", default=None, metavar="FILE",
                        help="NeuroDOB checkpoint, repeatable (one neurodob column each)")
    parser.add_argument("--tasks", nargs="+", default=None, metavar="TAG|NAME",
                        help="tags (paper, robustness, speed, generalisation, benchmarking, road3d, deterministic) or task names "
                             "(map2, lane_keeping/map2); default: every registered task")
    parser.add_argument("--episodes", type=int, default=3,
                        help="episodes per task and controller (default 3; 1 where the episode cannot differ)")
    parser.add_argument("--seed", type=int, default=0, help="base seed of the episodes (default 0)")
    parser.add_argument("--time-limit", type=float, default=None, metavar="S",
                        help="episode time limit [s] (default: each task's own, the road's length)")
    parser.add_argument("--out", default="out/suite", help="output folder (default out/suite)")
    parser.add_argument("--workers", type=int, default=None, help="worker processes (default: one per core)")
    parser.add_argument("--json", action="store_true", help="print the summary as JSON instead of the tables")
    parser.add_argument("--quiet", action="store_true", help="no progress bar")


def run(args) -> int:
    from neurodob.io import json_text
    from pathlib import Path

    from neurodob.commands.robustness import parse_controllers
    from neurodob.config import check_range
    from neurodob.errors import ConfigError
    from neurodob.experiments.suite import DEFAULT_CONTROLLERS, format_suite, run_suite, select_tasks
    from neurodob.experiments.sweep.config import ControllerEntry
    from neurodob.io import check_output

    check_range("--episodes", args.episodes, 1, 1000)
    check_range("--seed", args.seed, 0, 2**31 - 1)
    if args.time_limit is not None:
        check_range("--time-limit", args.time_limit, 0.0, 36000.0, lo_open=True)
    if args.workers is not None:
        check_range("--workers", args.workers, 1, 64)
    if args.controllers and args.controllers.endswith((".yaml", ".yml")):
        from neurodob.experiments.sweep.config import controllers_from_file

        if args.model:
            raise ConfigError("--model: give the models in the controllers file")
        ctrls = list(controllers_from_file(args.controllers))
        entries = [(c.name, c.model) for c in ctrls]
    else:
        default = DEFAULT_CONTROLLERS + (("neurodob",) if args.model else ())
        entries = parse_controllers(args.controllers, args.model, default)
        ctrls = [ControllerEntry(n, model=m) for n, m in entries]
    if any(n == "neurodob" and m is None for n, m in entries):
        raise ConfigError("--controllers neurodob needs --model FILE")
    if args.driver is not None:
        if not any(n == "driver" for n, _ in entries):
            raise ConfigError("--driver applies only when --controllers includes driver")
        from neurodob.controllers.driver import load_driver

        load_driver(args.driver)   # a bad driver file or plug-in: one line naming it, before anything is written
    if args.sensors is not None:
        from neurodob.sensing.config import load_sensors

        load_sensors(args.sensors)
    pairs = select_tasks(args.tasks)
    out = Path(args.out)
    check_output(out / "suite.md", inputs=[m for _, m in entries if m], what="--out")
    models = sorted({m for _, m in entries if m is not None})
    if models:   # every model loads before anything is written (not one failed episode per model)
        from neurodob.learning.train import load_checkpoint

        for m in models:
            load_checkpoint(m)
    summ = run_suite(ctrls, pairs, out, episodes=args.episodes, seed=args.seed, time_limit_s=args.time_limit,
                     workers=args.workers, progress=False if args.quiet else None, driver=args.driver,
                     sensors=args.sensors, once_if_deterministic=not args.repeat_deterministic,
                     random_start=args.random_start)
    st = summ["stats"]
    if args.json:
        print(json_text(summ, indent=2, sort_keys=True))
    else:
        print(format_suite(summ))
        det = summ["deterministic_tasks"]
        if det:
            print(f"{len(det)} task(s) ignore the seed and ran once with each noise-free controller: {', '.join(det)}")
        if summ["random_start_tasks"]:
            print(f"{len(summ['random_start_tasks'])} task(s) ignore the seed and took random starts: "
                  f"{', '.join(summ['random_start_tasks'])}")
        print(f"{st['total']} episodes: {st['ran']} ran ({st['errors']} failed), {st['skipped']} already done; "
              f"tables in {out / 'suite.md'}, comparison in {out / 'report.md'}, plots in {out / 'plots'}, "
              f"episodes in {out / 'results.jsonl'}")
    return 1 if st["errors"] else 0
