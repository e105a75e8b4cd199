"""Offline learning from a log, where no driver can be queried (a real car's log).

:func:`learn_from_log` is behaviour cloning with the same candidate recipes as
:func:`neurodob.sim.aggregation.learn` (:data:`~neurodob.sim.aggregation.RECIPES`: the linear law,
the linear law on a window of the past, and an MLP on the residual of each) and the same rule: every choice is
made on validation data, never on what is reported afterwards.

Roles of the data
-----------------
* **training**: the first ``1 - validation_fraction`` of each log (by time);
* **validation**: the rest of each log, after a gap of ``gap_s`` (so that no history window and no
  filtered derivative straddles the split). Two measures, both on validation only:

  - *open loop* (always): ``rmse_steer_rad``, the RMS difference between the model's total command
    ``delta_lqr + delta_c`` and the driver's logged command ``delta_d`` on the validation rows (the
    network unbounded), and ``validation_beyond_epsilon1_fraction``, the share of those rows whose
    correction exceeds the bound epsilon1 set from the training part (the bound clips them in the car:
    a log whose end turns harder than its beginning shows it here);
  - *closed loop* (when the road the log was driven on is given): LQR + model drives that road from
    its start for as long as the log lasts, and ``rmse_e_y_vs_log_m`` is the RMS difference of its
    e_y from the logged e_y at the same arc lengths, over the validation part's arc lengths. A model
    that leaves the road scores infinity. This is the closed-loop distance of ``learn`` with the
    driver's logged drive in place of its noise-free drive (a log has no noise-free twin).

  With a road the closed-loop distance chooses (ties and off-road models fall back to the open-loop
  score); without one, the open-loop score chooses, and the result says so.

There are no aggregation rounds (nobody can label the states the model visits); the returned
checkpoint's ``learn`` entry names the source, the split, every candidate's validation scores, the
chosen recipe and its path (linear or MLP, with or without history inputs).
"""
from __future__ import annotations

import math
from pathlib import Path
from typing import Sequence

import numpy as np

from neurodob import signals as S
from neurodob.config import check_range, to_dict
from neurodob.controllers.neurodob import NeuroDOBController
from neurodob.errors import ConfigError, require_type
from neurodob.learning.dataset import Dataset, preprocess
from neurodob.learning.runtime import FoldedMLP
from neurodob.learning.train import save_checkpoint, train
from neurodob.road.geometry import Road
from neurodob.sim.rollout import rollout
from neurodob.vehicle.plant import Plant
from neurodob.vehicle.plant_config import PlantConfig

__all__ = ["split_log", "learn_from_log"]


def split_log(ds: Dataset, validation_fraction: float, gap_s: float) -> tuple[Dataset, Dataset]:
    """``(training, validation)`` parts of ``ds`` by time: the first ``1 - validation_fraction`` of its
    span, then the rest after a gap of ``gap_s`` [s]."""
    t = np.asarray(ds["time_s"], float)
    t0, t1 = float(t[0]), float(t[-1])
    cut = t0 + (1.0 - validation_fraction) * (t1 - t0)
    tr, va = t <= cut, t >= cut + gap_s
    if tr.sum() < 200 or va.sum() < 200:
        raise ConfigError(f"{ds.path or 'log'}: {len(t)} rows over {t1 - t0:.1f} s are too few to split into "
                          f"training and validation (each needs 200 rows)", field="--log")
    part = lambda m: Dataset({k: v[m] for k, v in ds.columns.items()}, dict(ds.metadata), ds.path)  # noqa: E731
    return part(tr), part(va)


def _open_loop(ckpt: dict, val: Sequence[Dataset]) -> tuple[float, float]:
    """RMS error of the (unbounded) network on the validation rows [rad], and the fraction of those rows
    whose target correction lies beyond the checkpoint's epsilon1 (the bound clips them in closed loop)."""
    pre = preprocess(list(val), ckpt["features"], z_max=None)
    err = FoldedMLP.from_checkpoint(ckpt).batch(pre.X) - pre.y
    return float(np.sqrt(np.mean(err**2))), float(np.mean(np.abs(pre.y) > ckpt["epsilon1_rad"]))


def _closed_loop(ckpt_path, plant: Plant, val: Sequence[Dataset], duration_s: float, seed: int) -> float:
    ctl = NeuroDOBController.from_checkpoint(ckpt_path, plant.cfg)
    traj = rollout(ctl, plant=plant, duration_s=duration_s, seed=seed, record_qpos=False)
    if traj.info["termination"] not in ("time_limit", "end_of_road"):
        return math.inf
    s_run, ey_run = traj.obs[:, S.S], traj.obs[:, S.E_Y]
    sq, n = 0.0, 0
    for d in val:
        s_log, ey_log = np.asarray(d["s_m"], float), np.asarray(d["e_y"], float)
        order = np.argsort(s_log)
        s_log, ey_log = s_log[order], ey_log[order]
        m = (s_run >= s_log[0]) & (s_run <= s_log[-1])
        if m.any():
            sq += float(np.sum((ey_run[m] - np.interp(s_run[m], s_log, ey_log)) ** 2))
            n += int(m.sum())
    return math.sqrt(sq / n) if n else math.inf


def learn_from_log(datasets: Sequence[Dataset], plant: PlantConfig, candidates_dir, recipes: Sequence[str] | None = None,
                   validation_fraction: float = 0.3, gap_s: float = 1.0, seed: int = 0, road: Road | None = None,
                   plant_for=None) -> dict:
    """Behaviour cloning on logs with every recipe in ``recipes`` (default: all of
    :data:`~neurodob.sim.aggregation.RECIPES`), chosen on the held-out end of each log (module docstring).

    ``datasets``: loaded logs (:func:`neurodob.learning.dataset.load_dataset`; e.g. from
    ``neurodob import-log``); ``plant``: the :class:`PlantConfig` the model will run with;
    ``candidates_dir``: receives every candidate's checkpoint (``log_<recipe>.pt``, atomically); ``road``:
    the road the logs were driven on, for the closed-loop measure (optional). Returns the chosen
    candidate's checkpoint dict with a ``learn`` entry.
    """
    from neurodob.sim.aggregation import RECIPES
    from neurodob.sim.safeguard import plant_loop

    datasets = list(datasets)
    if not datasets:
        raise ConfigError("at least one log is needed", field="--log")
    for d in datasets:
        require_type(d, Dataset, "learn_from_log(datasets)", "use neurodob.learning.dataset.load_dataset(path)")
    require_type(plant, PlantConfig, "learn_from_log(plant)", "use neurodob.vehicle.plant_config.load_plant(name)")
    if road is not None:
        require_type(road, Road, "learn_from_log(road)", "use neurodob.road.geometry.load_road(name)")
        if any("s_m" not in d.columns for d in datasets):
            raise ConfigError("a closed-loop check on --road needs the logs' arc length column s_m", field="--road")
    check_range("validation_fraction", validation_fraction, 0.05, 0.8)
    check_range("gap_s", gap_s, 0.0, 60.0)
    names = tuple(recipes) if recipes else tuple(RECIPES)
    for r in names:
        if r not in RECIPES:
            raise ConfigError(f"unknown recipe; allowed: {', '.join(RECIPES)}", field="--recipe", value=r)
    parts = [split_log(d, validation_fraction, gap_s) for d in datasets]
    train_parts, val_parts = [p[0] for p in parts], [p[1] for p in parts]
    loop = plant_loop(plant)
    car = (plant_for or Plant)(plant, road) if road is not None else None
    duration_s = max(float(d["time_s"][-1] - d["time_s"][0]) for d in datasets)
    scores, ckpts = {}, {}
    for name in names:
        ck = train(train_parts, RECIPES[name], seed=seed, progress=False, loop=loop)
        path = save_checkpoint(ck, Path(candidates_dir) / f"log_{name}.pt")
        rmse, beyond = _open_loop(ck, val_parts)
        sc = {"rmse_steer_rad": rmse, "validation_beyond_epsilon1_fraction": beyond}
        if car is not None:
            sc["rmse_e_y_vs_log_m"] = _closed_loop(path, car, val_parts, duration_s, seed)
        scores[name], ckpts[name] = sc, ck

    def key(n):
        sc = scores[n]
        return (sc.get("rmse_e_y_vs_log_m", 0.0), sc["rmse_steer_rad"])

    chosen = min(names, key=key)
    tc = RECIPES[chosen]
    result = ckpts[chosen]
    result["learn"] = {
        "source": "log", "logs": [d.path for d in datasets], "recipe": chosen, "train_config": to_dict(tc),
        "model_path": "linear" if not tc.hidden_sizes else f"mlp{tuple(tc.hidden_sizes)} on a linear path",
        "history_inputs": any("_ago_" in f for f in tc.features), "recipes": scores,
        "chosen_by": "rmse_e_y_vs_log_m (closed loop on the log's road)" if car is not None else
                     "rmse_steer_rad (open loop; no road given)",
        "split": {"validation_fraction": validation_fraction, "gap_s": gap_s,
                  "train_rows": int(sum(len(d) for d in train_parts)), "validation_rows": int(sum(len(d) for d in val_parts))},
        "road": None if road is None else road.name, "seed": seed}
    return result
