"""``neurodob bench``: closed loop against the physics floor, inference, training, render, parallel scaling."""
from __future__ import annotations

HELP = "measure closed-loop speed against the bare physics floor, inference, training, rendering and scaling"


def configure(parser) -> None:
    parser.add_argument("--json", action="store_true", help="print the results as JSON (not the table)")
    parser.add_argument("--quick", action="store_true", help="short blocks: a functional check, noisier numbers")
    parser.add_argument("--plant", default="default", help="plant profile name or YAML file (default: default)")
    parser.add_argument("--model", default=None,
                        help="NeuroDOB checkpoint to time (default: a network trained here on synthetic data)")
    parser.add_argument("--skip", default="", help="comma-separated sections not to run: training, surface, "
                        "inference, rl, sensors, render, pool, ray (closed_loop always runs)")
    parser.add_argument("--out", default=None, help="also write the JSON to this file")
    parser.add_argument("--profile", action="store_true",
                        help="instead: cProfile one 20 s closed-loop run and print where the time goes")


def run(args) -> int:
    import sys

    from neurodob.experiments.bench import format_table, profile_closed_loop, run_bench, to_json

    from neurodob.io import check_output

    if args.out:
        check_output(args.out, inputs=[args.plant, args.model], what="--out")
    if args.model is not None:  # a model the user names must load: refused here, not timed as "unavailable"
        from neurodob.learning.train import load_checkpoint

        load_checkpoint(args.model)
    if args.profile:
        print(profile_closed_loop(args.plant, args.model))
        return 0
    skip = tuple(x.strip() for x in args.skip.split(",") if x.strip())
    res = run_bench(quick=args.quick, plant=args.plant, model=args.model, skip=skip,
                    log=None if args.json else (lambda s: print(f"... {s}", file=sys.stderr, flush=True)))
    text = to_json(res)
    if args.out:
        from neurodob.io import atomic_write

        atomic_write(args.out, lambda fh: fh.write(text.encode()))
    print(text if args.json else format_table(res))
    if res.failed:  # a section or block raised: its numbers are missing ("failed: ..."); say so in the exit status
        print(f"neurodob bench: {len(res.failed)} part(s) failed: {', '.join(res.failed)}", file=sys.stderr)
        return 1
    return 0
