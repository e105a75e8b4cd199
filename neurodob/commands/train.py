"""``neurodob train``: fit the NeuroDOB network on one or more datasets and write a checkpoint."""
from __future__ import annotations

HELP = "train the NeuroDOB network (the paper's recipe) on datasets from collect/import-log; writes a checkpoint"


def configure(parser) -> None:
    parser.add_argument("--data", nargs="+", required=True, metavar="FILE", help="dataset file(s) (.npz)")
    parser.add_argument("--out", required=True, metavar="MODEL", help="checkpoint to write (written once, at the end)")
    parser.add_argument("--seed", type=int, default=None, help="seed (default: the config's, 0)")
    parser.add_argument("--config", default=None, metavar="FILE", help="training YAML (keys of TrainConfig)")
    parser.add_argument("--epochs", type=int, default=None, help="override max_epochs")
    parser.add_argument("--epsilon1", type=float, default=None, metavar="RAD",
                        help="bound |delta_c| <= epsilon1 [rad] (default: 1.2 x max |delta_c| of the data)")
    parser.add_argument("--quiet", action="store_true", help="no progress bar")


def run(args) -> int:
    import dataclasses

    from neurodob.config import check_range
    from neurodob.errors import ConfigError
    from neurodob.io import output
    from neurodob.learning.dataset import load_dataset
    from neurodob.learning.train import TrainConfig, load_train_config, save_checkpoint, train

    if args.seed is not None:
        check_range("--seed", args.seed, 0, 2**63 - 1)
    with output(args.out, inputs=[*args.data, args.config], what="--out") as out:
        cfg = load_train_config(args.config) if args.config else TrainConfig()
        over = {}
        if args.epochs is not None:
            over["max_epochs"] = args.epochs
        if args.epsilon1 is not None:
            over["epsilon1_rad"] = args.epsilon1
        if over:
            try:
                cfg = dataclasses.replace(cfg, **over)
            except ConfigError as exc:  # name the option, not the config field
                raise ConfigError(exc.detail, field="--epochs" if "max_epochs" in str(exc.field) else "--epsilon1",
                                  value=exc.value) from None
        datasets = [load_dataset(p) for p in args.data]
        ckpt = train(datasets, cfg, seed=args.seed, progress=not args.quiet, loop=data_loop(datasets))
        save_checkpoint(ckpt, out.path)
    m = ckpt["metrics"]
    print(f"{args.out}: {m['epochs']} epochs ({m['seconds_per_epoch']:.2f} s/epoch), best validation loss "
          f"{m['best_val_loss']:.5g} at epoch {m['best_epoch']}, {m['n_train']} train / {m['n_val']} validation rows, "
          f"epsilon1 = {ckpt['epsilon1_rad']:.4f} rad")
    warn_local_stability(ckpt, args.out)
    return 0


def data_loop(datasets):
    """The local loop of the plant the datasets were collected on (:func:`~neurodob.commands.common.datasets_plant`:
    one line naming the file of a dataset whose plant does not load, or of two recorded on different plants)."""
    from neurodob.commands.common import datasets_plant
    from neurodob.sim.safeguard import plant_loop

    return plant_loop(datasets_plant(datasets))


def warn_local_stability(ckpt: dict, where) -> None:
    """Print the checkpoint's local-stability warning (radius >= 1 at some training state) to stderr."""
    import sys

    warning = (ckpt.get("local_stability") or {}).get("warning")
    if warning:
        print(f"neurodob: warning: {where}: {warning}", file=sys.stderr)
