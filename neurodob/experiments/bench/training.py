"""Training seconds per epoch on ~50k synthetic samples, and the NeuroDOB network the later sections time."""
from __future__ import annotations

import math

import numpy as np

from neurodob.experiments.bench.core import SKIPPED, Context, Section


def synthetic_dataset(n_rows: int, K: np.ndarray, seed: int = 0):
    """One continuous 100 Hz segment with plausible scales: delta_d = delta_lqr + a small smooth term."""
    from neurodob.learning.dataset import Dataset

    rng = np.random.default_rng(seed)
    x = rng.standard_normal((n_rows, 4)) * np.array([0.05, 0.05, 0.01, 0.02])
    d_lqr = -(x @ np.asarray(K, float).reshape(4))
    d_d = d_lqr + 0.004 * np.tanh(8.0 * x[:, 0]) + 0.002 * np.sin(40.0 * x[:, 2]) + 1e-4 * rng.standard_normal(n_rows)
    cols = {"time_s": np.arange(n_rows) * 0.01, "speed_mps": np.full(n_rows, 50 / 3.6),
            "e_y": x[:, 0], "e_y_dot": x[:, 1], "e_psi": x[:, 2], "e_psi_dot": x[:, 3],
            "delta_lqr": d_lqr, "delta_d": d_d}
    return Dataset(cols, {"road": "synthetic", "driver": "synthetic", "plant": "default", "seed": seed})


def train_tiny(plant_cfg, epochs: int, n_train: int = 50_000, seed: int = 0) -> dict:
    """Train a NeuroDOB network for ``epochs`` on synthetic data with about ``n_train`` training rows;
    returns the checkpoint dict (its ``metrics`` hold ``seconds_per_epoch`` and ``n_train``)."""
    from neurodob.vehicle.bicycle import BicycleModel
    from neurodob.learning.train import TrainConfig, train
    from neurodob.controllers.lqr import LQRWeights, design_lqr

    K = design_lqr(BicycleModel.from_plant(plant_cfg), LQRWeights())
    cfg = TrainConfig(max_epochs=epochs, early_stop_patience=max(epochs, 1), seed=seed)
    n_rows = int(math.ceil(n_train / (1.0 - cfg.val_fraction))) + 2 * cfg.val_gap_samples * cfg.val_blocks
    return train(synthetic_dataset(n_rows, K, seed), cfg, progress=False)

def section(ctx: Context) -> Section:
    """Training seconds per epoch on ~50k synthetic samples; also the network the later sections time
    (one epoch on 2k rows when training is skipped and no ``model`` was given)."""
    from neurodob.learning.train import load_checkpoint, save_checkpoint

    sec = Section()
    if "training" in ctx.skip:
        sec.lack("training_s_per_epoch", SKIPPED)
        t_ckpt = train_tiny(ctx.cfg, epochs=1, n_train=2000) if ctx.model is None else None
    else:
        t_ckpt = train_tiny(ctx.cfg, epochs=1 if ctx.quick else 3)
        sec.values["training_s_per_epoch"] = t_ckpt["metrics"]["seconds_per_epoch"]
        sec.values["training_rows"] = t_ckpt["metrics"]["n_train"]
    if ctx.model is None:
        ctx.ckpt = t_ckpt
        ctx.model = str(save_checkpoint(t_ckpt, ctx.tmp / "bench_model.pt"))
        sec.values["neurodob_model"] = "synthetic (trained here)"
    else:
        ctx.ckpt = load_checkpoint(ctx.model)
        sec.values["neurodob_model"] = str(ctx.model)
    return sec
