"""Training as in the paper, seeded and bit-deterministic on CPU, and the checkpoint format.

Objective: MSE between the network output and the standardised target delta_c = delta_d - delta_LQR.
The inputs are names of :mod:`neurodob.learning.features` (the paper's five by default). Beyond the
paper, ``linear_skip`` fits a linear path in closed form before the MLP learns the residual and
``mirror_symmetric`` makes the compensation odd under the left-right mirror (see
:mod:`neurodob.learning.model`); both are off by default and leave the paper's recipe unchanged.
Adam, learning rate 1e-3, coupled L2 weight decay (``torch.optim.Adam(weight_decay=...)``, the
paper's "l2 regularisation (weight decay) coefficient lambda"; its value is not given, we use 1e-4);
ReduceLROnPlateau on the validation loss (factor 0.5, patience 10); early stopping when the
validation loss has not improved by more than 1e-5 for 50 epochs (the best weights are restored).

Validation split: samples 10 ms apart are nearly identical, so a random-row split would put the
neighbours of every validation sample into the training set and make the validation loss
meaningless. Instead each continuous segment is cut into ``val_blocks`` equal contiguous chunks and
the *last* ``val_fraction`` of every chunk is validation; ``val_gap_samples`` rows on each side of
a validation stretch are used for neither. Segments shorter than 20 rows go to training.

Determinism: one integer seed -> ``numpy.random.SeedSequence(seed).spawn(2)``: one child seeds
torch (initialisation, dropout), the other the numpy generator that permutes the training rows each
epoch. Training runs with one thread and ``torch.use_deterministic_algorithms(True)`` inside
``torch.random.fork_rng`` (the caller's RNG state, thread count and flag are restored), so the
same seed and data give bit-identical weights on the same machine and torch build.

epsilon1 (Theorem 1's bound |delta_c| <= epsilon1): unless ``epsilon1_rad`` is given, it is
``epsilon1_margin`` (1.2) times the largest |delta_c| among all cleaned rows (all files, training and
validation rows, after outlier removal): the runtime clamp then never cuts what the driver actually did.

Checkpoint: a plain dict of tensors and primitives (loads with ``torch.load(weights_only=True)``), whose
keys, types and units are :class:`Checkpoint`'s; :func:`load_checkpoint` validates a file against it.
"""
from __future__ import annotations

import contextlib
import copy
import json
import math
import time
import types
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Sequence, TypedDict, Union, get_args, get_origin, get_type_hints

import numpy as np

from neurodob.config import Checked, bounded, check_range, load_config_file, load_yaml, to_dict
from neurodob.io import atomic_write, check_input
from neurodob.errors import ConfigError, InputError, show_value
from neurodob.learning.dataset import Dataset, package_versions, preprocess, standardisation
from neurodob.learning.stability import EPSILON1_MAX_RAD
from neurodob.learning.features import PAPER_FEATURES, feature_names, mirror_signs, parse_feature, parse_features

CHECKPOINT_FORMAT = "neurodob-checkpoint"
CHECKPOINT_VERSION = 2
# version 1 named the curvature features "kappa" and "kappa_preview": read and renamed (version: old -> new)
LEGACY_FEATURES = {1: {"kappa": "curvature", "kappa_preview": "curvature_preview"}}

__all__ = ["TrainConfig", "load_train_config", "train", "split_blocks", "save_checkpoint", "Checkpoint",
           "load_checkpoint", "CHECKPOINT_FORMAT", "CHECKPOINT_VERSION", "LEGACY_FEATURES"]


class _CheckpointRequired(TypedDict):
    format: str
    format_version: int
    state_dict: dict[str, Any]
    features: list[str]
    hidden_sizes: list[int]
    input_mean: list[float]
    input_std: list[float]
    target_mean: float
    target_std: float
    epsilon1_rad: float


class Checkpoint(_CheckpointRequired, total=False):
    """A NeuroDOB checkpoint: what :func:`train` returns, :func:`save_checkpoint` writes and
    :func:`load_checkpoint` reads back and validates (this schema first, then every value's range and the
    network's shapes). The first ten keys are required; the others are optional (older files lack some).

    Attributes
    ----------
    format : str
        ``"neurodob-checkpoint"`` (:data:`CHECKPOINT_FORMAT`).
    format_version : int
        :data:`CHECKPOINT_VERSION` (2); version 1 is read and upgraded (its curvature features renamed,
        :data:`LEGACY_FEATURES`; then ``upgraded_from_format_version`` is 1).
    state_dict : dict[str, torch.Tensor]
        :class:`~neurodob.learning.model.NeuroDOBNet`'s weights and batch-norm buffers, on the standardised
        inputs and target (shapes :func:`expected_state_shapes`).
    features : list[str]
        The network's inputs, names of :mod:`neurodob.learning.features` (each with its own unit).
    hidden_sizes : list[int]
        Widths of the hidden layers, each in [1, 4096]; empty only with ``linear_skip``.
    input_mean, input_std : list[float]
        Per feature, in ``features`` order and in each feature's unit: the standardisation
        ``(x - mean) / std`` (std > 1e-12; with ``mirror_signs`` an odd feature has mean 0 and its RMS as std).
    target_mean, target_std : float
        [rad]: the standardisation of the target delta_c = delta_d - delta_lqr (|mean| <= 10, 0 < std <= 10).
    epsilon1_rad : float
        [rad]: Theorem 1's bound |delta_c| <= epsilon1, the runtime clamp, in [0, 1].
    dropout : float
        The dropout rate of training, in [0, 1) (default 0).
    linear_skip : bool
        A linear path beside the MLP (default False).
    mirror_signs : list[float] | None
        +1 or -1 per feature when the compensation is odd under the left-right mirror, else None.
    epsilon1_rule : str | None
        How ``epsilon1_rad`` was chosen (``"configured"`` or the margin rule).
    train_config : dict | None
        The :class:`TrainConfig` as a dict.
    seed : int | None
        The training seed.
    metrics : dict | None
        ``epochs``, ``best_epoch``, ``best_val_loss`` and ``train_loss``/``val_loss`` lists (standardised MSE),
        ``lr``, ``stopped_early``, ``n_train``/``n_val`` [rows], ``seconds``, ``seconds_per_epoch`` [s],
        ``preprocess`` (row counts), ``linear_fit``.
    datasets : list[dict] | None
        One ``{path, road, driver, plant, seed, n_rows}`` per training file.
    plant : str | None
        The plant profile the data were collected on, when the files agree.
    plant_config : dict | None
        That plant's :class:`~neurodob.vehicle.plant_config.PlantConfig` as a dict, when the files agree.
    package_versions : dict[str, str] | None
        Python and package versions at training time.
    local_stability : dict | None
        With a local loop: the local-linear check of the training states (``local_spectral_radius_max``,
        ``fraction_radius_at_least_1``, ``local_spectral_radius_median``, ``n_states``, ``warning``, ``loop``).
    stability_states : torch.Tensor | None
        Those states, (n, len(features)), raw features (each feature's unit).
    learn : dict
        Written by closed-loop training (``neurodob learn``) and log import: how the model was chosen.
    upgraded_from_format_version : int
        Set on reading a version-1 file.
    """

    dropout: float
    linear_skip: bool
    mirror_signs: list[float] | None
    epsilon1_rule: str | None
    train_config: dict[str, Any] | None
    seed: int | None
    metrics: dict[str, Any] | None
    datasets: list[dict[str, Any]] | None
    plant: str | None
    plant_config: dict[str, Any] | None
    package_versions: dict[str, str] | None
    local_stability: dict[str, Any] | None
    stability_states: Any   # a torch.Tensor or None: its dtype, layout and shape are checked on their own
    learn: dict[str, Any]
    upgraded_from_format_version: int


@dataclass(frozen=True)
class TrainConfig(Checked):
    """Training parameters (YAML keys are the field names; unknown keys are rejected)."""

    features: tuple[str, ...] = PAPER_FEATURES  # names of neurodob.learning.features
    hidden_sizes: tuple[int, ...] = bounded((64, 64, 64, 64), 1, 4096)  # () with linear_skip: a linear model
    dropout: float = bounded(0.2, 0.0, 1.0, hi_open=True)
    lr: float = bounded(1e-3, 0.0, 1.0, lo_open=True)
    weight_decay: float = bounded(1e-4, 0.0, 1.0)
    batch_size: int = bounded(256, 2, 1 << 20)
    max_epochs: int = bounded(1000, 1, 1_000_000)
    lr_factor: float = bounded(0.5, 0.0, 1.0, lo_open=True, hi_open=True)
    lr_patience: int = bounded(10, 0, 100_000)
    early_stop_patience: int = bounded(50, 1, 1_000_000)
    early_stop_min_delta: float = bounded(1e-5, 0.0, 1.0)
    val_fraction: float = bounded(0.2, 0.0, 0.9, lo_open=True)
    val_blocks: int = bounded(5, 1, 10_000)
    val_gap_samples: int = bounded(25, 0, 100_000)
    seed: int = bounded(0, 0, 2**63 - 1)
    epsilon1_rad: float | None = bounded(None, 0.0, EPSILON1_MAX_RAD, lo_open=True)  # None: epsilon1_margin * max |delta_c| of the cleaned data
    epsilon1_margin: float = bounded(1.2, 1.0, 10.0)
    outlier_z_max: float = bounded(6.0, 1.0, 1e6)  # robust z-score limit on delta_c (median/MAD)
    steer_limit_rad: float = bounded(0.6, 0.0, 10.0, lo_open=True)  # rows with |delta_d| above this are dropped
    linear_skip: bool = False        # beyond the paper: a linear path fit in closed form, the MLP on the residual
    mirror_symmetric: bool = False   # beyond the paper: the compensation is odd under the left-right mirror
    # beyond the paper: keep the local closed-loop spectral radius below stability_radius_max (0: off)
    stability_weight: float = bounded(0.0, 0.0, 1e6)
    stability_radius_max: float = bounded(0.995, 0.5, 1.0, hi_open=True)
    stability_batch: int = bounded(32, 1, 4096)      # training states penalised per batch
    stability_disc_centre: float = bounded(0.4, 0.0, 0.9)  # penalise |eig - c| / (1 - c): a disc touching z = 1

    def _check(self):
        try:
            feats = parse_features(self.features)
        except ConfigError as exc:
            raise ConfigError(exc.detail, field="features") from None
        object.__setattr__(self, "features", tuple(f.name for f in feats))  # canonical names
        object.__setattr__(self, "hidden_sizes", tuple(self.hidden_sizes))
        if not self.hidden_sizes and not self.linear_skip:
            raise ConfigError("at least one hidden layer is needed (or linear_skip: true)", field="hidden_sizes")


def load_train_config(path: str | Path) -> TrainConfig:
    """A :class:`TrainConfig` from YAML (strict: unknown keys and out-of-range values fail)."""
    data = load_yaml(path, "training")
    return load_config_file(TrainConfig, path, "training", data={} if data is None else data)


def split_blocks(segment_id: np.ndarray, val_fraction: float, n_blocks: int, gap: int) -> tuple[np.ndarray, np.ndarray]:
    """(train indices, validation indices) by contiguous blocks (see the module docstring)."""
    train_idx, val_idx = [], []
    seg = np.asarray(segment_id)
    bounds = np.flatnonzero(np.diff(seg)) + 1
    for a, b in zip([0, *bounds.tolist()], [*bounds.tolist(), len(seg)]):
        n = b - a
        if n < 20:
            train_idx.append(np.arange(a, b))
            continue
        edges = np.linspace(a, b, min(n_blocks, n // 10) + 1).round().astype(int)
        for c0, c1 in zip(edges[:-1], edges[1:]):
            nv = max(1, int(round(val_fraction * (c1 - c0))))
            v0 = c1 - nv
            val_idx.append(np.arange(v0, c1))
            train_idx.append(np.arange(c0, max(c0, v0 - gap)))
    tr = np.concatenate(train_idx) if train_idx else np.zeros(0, int)
    va = np.concatenate(val_idx) if val_idx else np.zeros(0, int)
    if gap and len(va):
        # drop training rows within `gap` after the end of any validation stretch of the same segment
        ends = va[np.flatnonzero(np.diff(va) != 1)].tolist() + [int(va[-1])]
        bad = np.zeros(len(seg), bool)
        for e in ends:
            lo, hi = e + 1, min(len(seg), e + 1 + gap)
            bad[lo:hi] |= seg[lo:hi] == seg[e]
        tr = tr[~bad[tr]]
    return tr.astype(np.int64), va.astype(np.int64)


def _seeds(seed: int) -> tuple[int, np.random.Generator]:
    torch_ss, shuffle_ss = np.random.SeedSequence(seed).spawn(2)
    return int(torch_ss.generate_state(1, np.uint64)[0] >> np.uint64(1)), np.random.default_rng(shuffle_ss)


def _run_epoch(model, opt, Xtr, ytr, perm, batch_size, penalty=None):
    """One pass over the permuted training rows; returns the mean training loss (dropout on), the
    stability penalty included when ``penalty`` (a :class:`_StabilityPenalty`) is given."""
    import torch

    Xp = Xtr[perm]
    yp = ytr[perm]
    n = len(perm)
    nb = n // batch_size
    if n - nb * batch_size >= 2:  # a last batch of one row would break batch norm
        nb += 1
    total = 0.0
    seen = 0
    mse = torch.nn.functional.mse_loss
    for i in range(nb):
        xb = Xp[i * batch_size:(i + 1) * batch_size]
        yb = yp[i * batch_size:(i + 1) * batch_size]
        opt.zero_grad(set_to_none=True)
        loss = mse(model(xb), yb)
        if penalty is not None:
            loss = loss + penalty(model, xb)
        loss.backward()
        opt.step()
        total += loss.item() * len(yb)
        seen += len(yb)
    return total / max(seen, 1)


class _StabilityPenalty:
    """``stability_weight * mean(relu((bound - rho_max) / (1 - rho_max))^2)`` over the first
    ``stability_batch`` rows of a batch, with ``bound`` ``loop.radius_bound_torch`` (a differentiable
    upper bound of the spectral radius, :mod:`neurodob.learning.safeguard`)
    of the local loop whose Jacobian is taken in eval mode (batch-norm running statistics, no dropout:
    the network the controller will run), in raw units ``J = (sigma_t / sigma_s) dg/dz``."""

    def __init__(self, loop, features, sx, sy, config):
        import torch

        self.loop = loop
        A0, c, P = loop.parts(parse_features(features))
        self.A0 = torch.from_numpy(A0)
        self.c = torch.from_numpy(c)
        self.P = torch.from_numpy(P)
        self.scale = torch.from_numpy(np.asarray(sy / np.asarray(sx, float), float))
        self.weight, self.rho_max, self.n = config.stability_weight, config.stability_radius_max, config.stability_batch
        c = config.stability_disc_centre
        self.A0 = (self.A0 - c * torch.eye(self.A0.shape[0], dtype=self.A0.dtype)) / (1.0 - c)
        self.c = self.c / (1.0 - c)

    def jacobian(self, model, z):
        import torch

        zs = z[:self.n].detach().clone().requires_grad_(True)
        was = model.training
        model.eval()
        try:
            (J,) = torch.autograd.grad(model(zs).sum(), zs, create_graph=True)
        finally:
            model.train(was)
        return J.double() * self.scale

    def bound(self, model, z):
        q = self.jacobian(model, z) @ self.P
        return self.loop.radius_bound_torch(self.A0[None] + self.c[None, :, None] * q[:, None, :])

    def __call__(self, model, z):
        import torch

        v = torch.relu((self.bound(model, z) - self.rho_max) / (1.0 - self.rho_max))
        return (self.weight * torch.mean(v * v)).float()


def _adam(torch, model, config):
    """Adam with coupled L2 weight decay; the fused CPU kernel where available (faster, deterministic)."""
    try:
        return torch.optim.Adam(model.parameters(), lr=config.lr, weight_decay=config.weight_decay, fused=True)
    except (RuntimeError, TypeError, ValueError):
        return torch.optim.Adam(model.parameters(), lr=config.lr, weight_decay=config.weight_decay)


def _fit_linear(model, Z: np.ndarray, y: np.ndarray, signs, freeze: bool = True) -> dict:
    """Least-squares fit of the linear skip path on standardised rows; the path is then frozen and
    the MLP's output layer starts at zero, so training begins at the linear fit and learns the residual.

    The fit runs in float64 on the unrounded rows; the minimum-norm solution of ``numpy.linalg.lstsq``
    with singular values below 1e-7 of the largest dropped handles the exact collinearity of
    ``delta_lqr`` with the four states (otherwise rounding noise would be fitted with huge,
    cancelling gains). With mirror symmetry only the odd part of the inputs (even features
    contribute nothing to an odd function) enters the fit.
    """
    import torch

    A = np.asarray(Z, np.float64)
    if signs is not None:
        A = A * (signs < 0)
    w, _, rank, _ = np.linalg.lstsq(A, np.asarray(y, np.float64), rcond=1e-7)
    with torch.no_grad():
        model.linear.weight.copy_(torch.from_numpy(w.astype(np.float32)).reshape(1, -1))
        if model.hidden_sizes:
            model.layers[-1].weight.zero_()
            model.layers[-1].bias.zero_()
    model.linear.weight.requires_grad_(not freeze)  # trained on only under the stability penalty
    resid = float(np.mean((A @ w - y) ** 2))
    return {"rank": int(rank), "train_mse_standardised": resid}


def _summary(ds: Dataset) -> dict:
    m = ds.metadata
    keep = {k: m.get(k) for k in ("road", "driver", "plant", "seed")}
    keep = json.loads(json.dumps(keep, default=str))
    return {"path": ds.path, "n_rows": len(ds), **keep}


def train(datasets: Sequence[Dataset] | Dataset, config: TrainConfig = TrainConfig(), seed: int | None = None,
          progress: bool = True, callback: Callable[[int, dict], None] | None = None, loop=None) -> Checkpoint:
    """Train a NeuroDOB network on ``datasets``; returns the checkpoint (:class:`Checkpoint`).

    ``seed`` overrides ``config.seed``. ``callback(epoch, metrics)`` runs after every epoch (an
    exception it raises, e.g. KeyboardInterrupt, aborts training and propagates). ``loop`` (a
    :class:`neurodob.learning.safeguard.LocalLoop`: the plant, actuator and LQR the model will run
    in) adds the local-linear check of up to ``loop.STABILITY_STATES`` training states to the
    checkpoint (``local_stability``, ``stability_states``); it is required by ``stability_weight > 0``.

    The steps, in order (one function each): :func:`_prepare` (the rows), :func:`split_blocks` (training and
    validation rows), :func:`_standardise`, :func:`_epsilon1`, :func:`_fit` (the network, seeded), then
    :func:`_package` (the checkpoint) and the loop's local-stability check.
    """
    if isinstance(datasets, Dataset):
        datasets = [datasets]
    if config.stability_weight > 0 and loop is None:
        raise ConfigError("stability_weight > 0 needs the plant's local loop (train(..., loop=LocalLoop))",
                          field="stability_weight")
    seed = config.seed if seed is None else int(seed)
    check_range("seed", seed, 0, 2**63 - 1)
    pre = _prepare(datasets, config)
    tr, va = _split(pre, config, datasets)
    scales = _standardise(pre, tr, config, datasets)
    eps1, rule = _epsilon1(pre, config)
    fit = _fit(pre, tr, va, scales, config, seed, loop, progress, callback)
    ckpt = _package(datasets, config, seed, pre, tr, va, scales, eps1, rule, fit)
    if loop is not None:
        loop.attach(ckpt, pre.X[tr])
    return ckpt


def _data_names(datasets) -> str:
    return ", ".join(str(d.path or "dataset") for d in datasets)


def _prepare(datasets, config: TrainConfig):
    """The cleaned rows of every file (:func:`neurodob.learning.dataset.preprocess`): at least 40."""
    pre = preprocess(datasets, config.features, z_max=config.outlier_z_max, steer_limit_rad=config.steer_limit_rad)
    if len(pre.y) < 40:
        raise InputError(f"{_data_names(datasets)}: only {len(pre.y)} usable rows after preprocessing; need at least 40")
    return pre


def _split(pre, config: TrainConfig, datasets) -> tuple[np.ndarray, np.ndarray]:
    """Training and validation row indices (:func:`split_blocks`); neither may be (nearly) empty."""
    tr, va = split_blocks(pre.segment_id, config.val_fraction, config.val_blocks, config.val_gap_samples)
    if len(va) == 0 or len(tr) < 2:
        raise InputError(f"{_data_names(datasets)}: validation split is empty ({len(tr)} train, {len(va)} validation rows)")
    return tr, va


@dataclass(frozen=True)
class _Scales:
    """The standardisation of the inputs (per feature, its unit) and of the target [rad], and the mirror signs."""

    mx: np.ndarray
    sx: np.ndarray
    my: float
    sy: float
    signs: np.ndarray | None


def _standardise(pre, tr: np.ndarray, config: TrainConfig, datasets) -> _Scales:
    """Mean and std of the training rows; with ``mirror_symmetric`` scale-only for the odd inputs and the target."""
    mx, sx, my, sy = standardisation(pre.X[tr], pre.y[tr])
    signs = mirror_signs(config.features) if config.mirror_symmetric else None
    if signs is not None:  # scale-only standardisation of the mirrored inputs and the target
        odd = signs < 0
        mx = np.where(odd, 0.0, mx)
        rms = np.sqrt(np.mean(pre.X[tr] ** 2, axis=0))
        sx = np.where(odd, np.where(rms > 1e-12, rms, 1.0), sx)
        my = 0.0
        ry = float(np.sqrt(np.mean(pre.y[tr] ** 2)))
        sy = ry if ry > 1e-12 else 1.0
    _check_statistics(datasets, config.features, mx, sx, my, sy)
    return _Scales(mx, sx, my, sy, signs)


def _epsilon1(pre, config: TrainConfig) -> tuple[float, str]:
    """Theorem 1's bound epsilon1 [rad] and the rule that chose it (module docstring)."""
    if config.epsilon1_rad is not None:
        return float(config.epsilon1_rad), "configured"
    eps1 = max(config.epsilon1_margin * float(np.max(np.abs(pre.y))), 1e-6)
    return eps1, f"{config.epsilon1_margin:g} * max |delta_c| of the cleaned training targets"


@dataclass
class _Fit:
    """What :func:`_fit` found: the best weights and the history of every epoch (losses: standardised MSE)."""

    best_state: dict
    best_val_loss: float
    best_epoch: int
    train_loss: list
    val_loss: list
    lr: list
    stopped_early: bool
    seconds: float
    linear_fit: dict | None


@contextlib.contextmanager
def _deterministic_torch(torch, torch_seed: int):
    """One thread, deterministic algorithms and torch's RNG seeded inside ``fork_rng``; the caller's thread
    count, flag and RNG state are restored afterwards."""
    prev_threads = torch.get_num_threads()
    prev_det = torch.are_deterministic_algorithms_enabled()
    try:
        torch.set_num_threads(1)
        torch.use_deterministic_algorithms(True)
        with torch.random.fork_rng(devices=[]):
            torch.manual_seed(torch_seed)
            yield
    finally:
        torch.set_num_threads(prev_threads)
        if torch.are_deterministic_algorithms_enabled() != prev_det:  # not set when Ctrl-C came during its lazy import
            torch.use_deterministic_algorithms(prev_det)


def _fit(pre, tr, va, scales: _Scales, config: TrainConfig, seed: int, loop, progress: bool, callback) -> _Fit:
    """Build the network (seeded), fit its linear path in closed form (``linear_skip``), then train it with
    Adam and early stopping (:func:`_epochs`); the best weights by validation loss. Refuses a diverged fit."""
    import torch

    from neurodob.learning.model import NeuroDOBNet

    mx, sx, my, sy, signs = scales.mx, scales.sx, scales.my, scales.sy, scales.signs
    Xn = ((pre.X - mx) / sx).astype(np.float32)
    yn = ((pre.y - my) / sy).astype(np.float32)
    torch_seed, rng = _seeds(seed)
    with _deterministic_torch(torch, torch_seed):
        model = NeuroDOBNet(len(config.features), config.hidden_sizes, config.dropout,
                            linear_skip=config.linear_skip, mirror_signs=signs)
        Xtr, ytr = torch.from_numpy(Xn[tr]), torch.from_numpy(yn[tr])
        linear_fit = None
        penalty = _StabilityPenalty(loop, config.features, sx, sy, config) if config.stability_weight > 0 else None
        if config.linear_skip:
            linear_fit = _fit_linear(model, (pre.X[tr] - mx) / sx, (pre.y[tr] - my) / sy, signs,
                                     freeze=penalty is None)
        Xva, yva = torch.from_numpy(Xn[va]), torch.from_numpy(yn[va])
        fit = _epochs(torch, model, config, rng, Xtr, ytr, Xva, yva, penalty, progress, callback)
        fit.linear_fit = linear_fit
    if not math.isfinite(fit.best_val_loss) or not all(bool(torch.isfinite(v).all())
                                                       for v in fit.best_state.values() if v.is_floating_point()):
        raise InputError(f"training diverged (best validation loss {fit.best_val_loss!r}, {len(fit.val_loss)} epochs): "
                         "no checkpoint written; check the data's scale or lower lr")
    return fit


def _epochs(torch, model, config: TrainConfig, rng, Xtr, ytr, Xva, yva, penalty, progress, callback) -> _Fit:
    """The epoch loop: Adam, ReduceLROnPlateau, early stopping, the best weights restored. Without hidden
    layers or a penalty (the closed-form linear model alone) no epoch runs: its validation loss, once."""
    from tqdm.auto import tqdm

    trains = bool(config.hidden_sizes) or penalty is not None
    opt = _adam(torch, model, config) if trains else None
    sched = (torch.optim.lr_scheduler.ReduceLROnPlateau(opt, mode="min", factor=config.lr_factor,
                                                        patience=config.lr_patience) if opt else None)
    best = math.inf
    best_epoch = -1
    best_state = copy.deepcopy(model.state_dict())
    since = 0
    hist_tr, hist_va, hist_lr = [], [], []
    stopped_early = False
    t0 = time.perf_counter()
    n_epochs = config.max_epochs if trains else 0
    bar = tqdm(range(n_epochs), desc="train", unit="epoch", disable=None if progress else True, leave=False)
    for epoch in bar:
        model.train()
        perm = torch.from_numpy(rng.permutation(len(Xtr)))
        tl = _run_epoch(model, opt, Xtr, ytr, perm, config.batch_size, penalty)
        model.eval()
        with torch.no_grad():
            vl = float(torch.nn.functional.mse_loss(model(Xva), yva))
        lr_now = opt.param_groups[0]["lr"]
        sched.step(vl)
        hist_tr.append(tl)
        hist_va.append(vl)
        hist_lr.append(lr_now)
        if vl < best - config.early_stop_min_delta:
            best, best_epoch, since = vl, epoch, 0
            best_state = {k: v.detach().clone() for k, v in model.state_dict().items()}
        else:
            since += 1
        bar.set_postfix(train=f"{tl:.4g}", val=f"{vl:.4g}", best=f"{best:.4g}", lr=f"{lr_now:.2g}")
        if callback is not None:
            callback(epoch, {"train_loss": tl, "val_loss": vl, "lr": lr_now, "best_val_loss": best})
        if since >= config.early_stop_patience:
            stopped_early = True
            break
    bar.close()
    if not trains:  # the closed-form linear model: its validation loss, once
        model.eval()
        with torch.no_grad():
            best = float(torch.nn.functional.mse_loss(model(Xva), yva))
        best_epoch, best_state = 0, {k: v.detach().clone() for k, v in model.state_dict().items()}
    return _Fit(best_state, best, best_epoch, hist_tr, hist_va, hist_lr, stopped_early, time.perf_counter() - t0, None)


def _package(datasets, config: TrainConfig, seed: int, pre, tr, va, scales: _Scales, eps1: float, rule: str,
             fit: _Fit) -> Checkpoint:
    """The checkpoint (:class:`Checkpoint`): the network, its standardisation, epsilon1, the training record
    and the plant the datasets share (name and config, or None where they differ)."""
    plants = {p if isinstance(p, str) else None for p in (d.metadata.get("plant") for d in datasets)}
    plant = plants.pop() if len(plants) == 1 else None
    pcfgs = {json.dumps(d.metadata.get("plant_config"), sort_keys=True) for d in datasets}
    plant_config = json.loads(pcfgs.pop()) if len(pcfgs) == 1 else None
    signs = scales.signs
    return {
        "format": CHECKPOINT_FORMAT,
        "format_version": CHECKPOINT_VERSION,
        "state_dict": fit.best_state,
        "features": list(config.features),
        "hidden_sizes": list(config.hidden_sizes),
        "dropout": float(config.dropout),
        "linear_skip": bool(config.linear_skip),
        "mirror_signs": None if signs is None else [float(v) for v in signs],
        "input_mean": [float(v) for v in scales.mx],
        "input_std": [float(v) for v in scales.sx],
        "target_mean": float(scales.my),
        "target_std": float(scales.sy),
        "epsilon1_rad": float(eps1),
        "epsilon1_rule": rule,
        "train_config": to_dict(config),
        "seed": seed,
        "metrics": {
            "epochs": len(fit.val_loss), "best_epoch": fit.best_epoch, "best_val_loss": float(fit.best_val_loss),
            "stopped_early": fit.stopped_early, "train_loss": fit.train_loss, "val_loss": fit.val_loss, "lr": fit.lr,
            "n_train": int(len(tr)), "n_val": int(len(va)), "seconds": fit.seconds,
            "seconds_per_epoch": fit.seconds / max(len(fit.val_loss), 1),
            "preprocess": {k: v for k, v in pre.report.items()},
            "linear_fit": fit.linear_fit,
        },
        "datasets": [_summary(d) for d in datasets],
        "plant": plant,
        "plant_config": plant_config if isinstance(plant_config, dict) else None,
        "package_versions": package_versions(),
    }


def _check_statistics(datasets, features, mx, sx, my, sy) -> None:
    """Standardisation must be finite (values near the float range overflow the variance)."""
    names = ", ".join(str(d.path or "dataset") for d in datasets)
    for f, m, sd in zip(features, mx, sx):
        if not (math.isfinite(m) and math.isfinite(sd)):
            raise InputError(f"{names}: feature {f!r} has mean {m:.3g} and standard deviation {sd:.3g}: the values "
                             "are too large to standardise; no checkpoint written")
    if not (math.isfinite(my) and math.isfinite(sy)):
        raise InputError(f"{names}: the target delta_d - delta_lqr has mean {my:.3g} and standard deviation {sy:.3g}: "
                         "too large to standardise; no checkpoint written")


CHECKPOINT_TYPES = get_type_hints(Checkpoint)   # key -> type, the schema load_checkpoint checks


def save_checkpoint(checkpoint: Checkpoint, path: str | Path) -> Path:
    """``torch.save`` the checkpoint atomically (an interrupted save leaves no file at ``path``)."""
    import torch

    return atomic_write(path, lambda fh: torch.save(checkpoint, fh))


def load_checkpoint(path: str | Path, features: Sequence[str] | None = None) -> Checkpoint:
    """Load and validate a checkpoint with ``torch.load(weights_only=True)`` against :class:`Checkpoint`.

    A missing, truncated or corrupt file, another format or version, a missing required key, a key of the
    wrong type (the schema's types, :data:`CHECKPOINT_TYPES`), a number out of its range, non-finite
    normalisation or weights, a state dict that does not fit ``features`` x ``hidden_sizes``, or (when
    ``features`` is given) other input features raise :class:`InputError` with one line.
    """
    import pickle
    import warnings

    import torch

    p = check_input(path, "model")
    _check_archive(p)
    try:
        with warnings.catch_warnings():  # torch's own warnings would be extra lines
            warnings.simplefilter("ignore")
            ckpt = torch.load(p, map_location="cpu", weights_only=True)
    except Exception as exc:  # torch raises many types for corrupt files
        raise InputError(f"{p}: not a readable NeuroDOB checkpoint ({_load_reason(exc, pickle)})") from None
    if not isinstance(ckpt, dict) or ckpt.get("format") != CHECKPOINT_FORMAT:
        raise InputError(f"{p}: not a NeuroDOB checkpoint (format is not {CHECKPOINT_FORMAT!r})")
    version = ckpt.get("format_version")
    legacy = isinstance(version, int) and not isinstance(version, bool) and version in LEGACY_FEATURES
    if version != CHECKPOINT_VERSION and not legacy:
        raise InputError(f"{p}: format_version = {show_value(version)} is not supported; "
                         f"expected {CHECKPOINT_VERSION} (or {', '.join(map(str, LEGACY_FEATURES))}, read and upgraded)")
    missing = [k for k in CHECKPOINT_TYPES if k in Checkpoint.__required_keys__ and k not in ckpt]
    if missing:
        raise InputError(f"{p}: checkpoint lacks {', '.join(missing)} (required keys of "
                         "neurodob.learning.train.Checkpoint)")
    if legacy and isinstance(ckpt["features"], list):
        rename = LEGACY_FEATURES[version]
        ckpt["features"] = [rename.get(f, f) if isinstance(f, str) else f for f in ckpt["features"]]
        tc = ckpt.get("train_config")
        if isinstance(tc, dict) and isinstance(tc.get("features"), list):
            tc["features"] = [rename.get(f, f) if isinstance(f, str) else f for f in tc["features"]]
        ckpt["format_version"], ckpt["upgraded_from_format_version"] = CHECKPOINT_VERSION, version
    try:
        _check_checkpoint(ckpt, torch)
    except InputError as exc:
        raise exc.in_file(p) from None
    feats = list(ckpt["features"])
    if features is not None and list(features) != feats:
        raise InputError(f"{p}: model features {feats} do not match the expected {list(features)}")
    return ckpt


MAX_CHECKPOINT_ENTRIES = 10_000   # records in a checkpoint's zip archive (one per tensor storage, and a few)


def _check_archive(p: Path) -> None:
    """The checkpoint's zip archive checked before torch reads it: torch's own zip format (the legacy
    format, a bare pickle, is not read), at most :data:`MAX_CHECKPOINT_ENTRIES` records, and records that
    decompress to at most the checkpoint budget (:data:`neurodob.config.CHECKPOINT_BUDGET`) together."""
    import zipfile

    from neurodob.config import CHECKPOINT_BUDGET, budget_bytes, budget_hint

    budget = budget_bytes(CHECKPOINT_BUDGET)
    try:
        with zipfile.ZipFile(p) as zf:
            infos = zf.infolist()
    except (zipfile.BadZipFile, OSError, EOFError, ValueError, RuntimeError) as exc:
        raise InputError(f"{p}: not a readable NeuroDOB checkpoint (not a zip archive as torch.save writes: "
                         f"{type(exc).__name__})") from None
    if len(infos) > MAX_CHECKPOINT_ENTRIES:
        raise InputError(f"{p}: not a readable NeuroDOB checkpoint ({len(infos)} records; at most "
                         f"{MAX_CHECKPOINT_ENTRIES})")
    total = sum(i.file_size for i in infos)
    if total > budget:
        big = max(infos, key=lambda i: i.file_size)
        raise InputError(f"{p}: the checkpoint's records would take {total} bytes when read (largest "
                         f"{show_value(big.filename)}: {big.file_size} bytes, {big.compress_size} in the file); refused "
                         f"before reading; {budget_hint(CHECKPOINT_BUDGET)}")


def _load_reason(exc: BaseException, pickle) -> str:
    text = str(exc).strip()
    if isinstance(exc, pickle.UnpicklingError) and "weights only" in text.lower():
        return "it holds Python objects other than tensors and plain data; refused without running them"
    first = text.splitlines()[0] if text else "corrupt"
    if len(first) > 100:
        first = first[:100].rsplit(" ", 1)[0] + " ..."
    return f"{type(exc).__name__}: {first}"


# the ranges of a checkpoint's numbers (the training options' ranges, where the field is one)
TARGET_MAX_RAD = 10.0         # TrainConfig.steer_limit_rad's upper bound: |target_mean|, target_std
MIN_STD = 1e-12               # standardisation's floor (a smaller std is written as 1): input_std, target_std
REAL_FLOAT_DTYPES = ("float16", "bfloat16", "float32", "float64")
MAX_STABILITY_STATES = 1_000_000


def _number(ckpt: dict, key: str, lo: float, lo_open: bool, hi: float = math.inf, hi_open: bool = False,
            default=None) -> float:
    v = ckpt.get(key, default)
    ok = isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)
    ok = ok and (v > lo if lo_open else v >= lo) and (v < hi if hi_open else v <= hi)
    if not ok:
        from neurodob.config import Range

        allowed = Range(None if lo == -math.inf else lo, None if hi == math.inf else hi, lo_open, hi_open).text()
        raise InputError(f"is out of range; allowed a finite number in {allowed}", field=key, value=v)
    return float(v)


def _tensor_kind(t, torch, path: str, kind: str = "float") -> None:
    """Type before value: ``t`` (at ``path`` in the checkpoint) is a dense (strided) tensor of real floating
    point (``kind="float"``), of integers (``"int"``) or of either (``"real"``)."""
    if not isinstance(t, torch.Tensor):
        raise InputError(f"is a {type(t).__name__}, not a tensor", field=path)
    if t.layout != torch.strided or t.is_quantized or getattr(t, "is_nested", False):
        layout = "quantized" if t.is_quantized else ("nested" if getattr(t, "is_nested", False) else str(t.layout))
        raise InputError(f"is a {layout.replace('torch.', '')} tensor; expected a dense (strided) one", field=path)
    name = str(t.dtype).replace("torch.", "")
    is_float = name in REAL_FLOAT_DTYPES
    is_int = not (t.is_floating_point() or t.is_complex() or t.dtype == torch.bool)
    if kind == "float" and not is_float:
        raise InputError(f"has dtype {name}; expected real floating point ({', '.join(REAL_FLOAT_DTYPES)})", field=path)
    if kind == "int" and not is_int:
        raise InputError(f"has dtype {name}; expected an integer", field=path)
    if kind == "real" and not (is_float or is_int):
        raise InputError(f"has dtype {name}; expected real numbers (floating point or integers)", field=path)


def expected_state_shapes(n_inputs: int, hidden_sizes: Sequence[int], linear_skip: bool = False,
                          mirror: bool = False) -> dict[str, tuple]:
    """Parameter and buffer shapes of :class:`~neurodob.learning.model.NeuroDOBNet` (its ``state_dict``)."""
    shapes, width = {}, n_inputs
    for layer, h in enumerate(hidden_sizes):
        lin, bn = 4 * layer, 4 * layer + 1
        shapes[f"layers.{lin}.weight"], shapes[f"layers.{lin}.bias"] = (h, width), (h,)
        for name in ("weight", "bias", "running_mean", "running_var"):
            shapes[f"layers.{bn}.{name}"] = (h,)
        shapes[f"layers.{bn}.num_batches_tracked"] = ()
        width = h
    if hidden_sizes:
        n = 4 * len(hidden_sizes)
        shapes[f"layers.{n}.weight"], shapes[f"layers.{n}.bias"] = (1, width), (1,)
    if linear_skip:
        shapes["linear.weight"] = (1, n_inputs)
    if mirror:
        shapes["mirror"] = (n_inputs,)
    return shapes


MAX_CHECKPOINT_NODES = 1_000_000   # values (containers, tensors, numbers, strings) in one checkpoint


def _check_every_tensor(ckpt: dict, torch) -> None:
    """Every tensor anywhere in the checkpoint (the known fields are checked more closely below): dense
    (strided) and of real floating point or integer dtype, before any arithmetic; the tree is walked
    without recursion and at most :data:`MAX_CHECKPOINT_NODES` values."""
    stack, seen, n = [("", ckpt)], set(), 0
    while stack:
        where, v = stack.pop()
        n += 1
        if n > MAX_CHECKPOINT_NODES:
            raise InputError(f"holds more than {MAX_CHECKPOINT_NODES} values; not a checkpoint this program wrote")
        if isinstance(v, torch.Tensor):
            _tensor_kind(v, torch, where.lstrip("."), "real")
        elif isinstance(v, (dict, list, tuple)):
            if id(v) in seen:
                continue
            seen.add(id(v))
            items = v.items() if isinstance(v, dict) else enumerate(v)
            stack.extend((f"{where}.{k}" if isinstance(v, dict) else f"{where}[{k}]", x) for k, x in items)


def _check_checkpoint(ckpt: dict, torch) -> None:
    """Types, finiteness and the architecture (``features`` x ``hidden_sizes``) against the state dict."""
    _check_every_tensor(ckpt, torch)
    feats = ckpt["features"]
    if not isinstance(feats, (list, tuple)) or not feats or not all(isinstance(f, str) for f in feats):
        raise InputError("must be a non-empty list of feature names", field="features", value=feats)
    for f in feats:
        try:
            parse_feature(f)
        except ConfigError:
            raise InputError(f"unknown feature {show_value(f)}; allowed: {feature_names()}", field="features") from None
    if len(set(feats)) != len(feats):
        raise InputError("a feature is repeated", field="features", value=feats)
    skip = ckpt.get("linear_skip", False)
    signs = ckpt.get("mirror_signs")
    if not isinstance(skip, bool):
        raise InputError("must be true or false", field="linear_skip", value=skip)
    if signs is not None and (not isinstance(signs, (list, tuple)) or len(signs) != len(feats)
                              or not all(s in (-1.0, 1.0) for s in signs)):
        raise InputError(f"must be None or one sign (+1/-1) per feature: {show_value(signs)}", field="mirror_signs")
    hs = ckpt["hidden_sizes"]
    if (not isinstance(hs, (list, tuple)) or (not hs and not skip)
            or not all(isinstance(h, int) and not isinstance(h, bool) and 1 <= h <= 4096 for h in hs)):
        raise InputError("must be a list of layer widths in [1, 4096] (empty only with linear_skip)",
                         field="hidden_sizes", value=hs)
    for key in ("input_mean", "input_std"):
        v = ckpt[key]
        if not isinstance(v, (list, tuple)) or len(v) != len(feats):
            raise InputError(f"checkpoint normalisation has {len(v) if isinstance(v, (list, tuple)) else 'no'} "
                             f"entries in {key} for {len(feats)} features")
        if not all(isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x) for x in v) or (
                key == "input_std" and not all(x > MIN_STD for x in v)):
            raise InputError(f"must be finite{f' and > {MIN_STD:g}' if key == 'input_std' else ''} (checkpoint "
                             f"normalisation is invalid): {show_value(v)}", field=key)
    _number(ckpt, "target_mean", -TARGET_MAX_RAD, False, TARGET_MAX_RAD)
    try:
        _number(ckpt, "target_std", MIN_STD, True, TARGET_MAX_RAD)
    except InputError:
        raise InputError(f"must be finite and in ({MIN_STD:g}, {TARGET_MAX_RAD:g}] rad (checkpoint normalisation is "
                         f"invalid): {show_value(ckpt['target_std'])}", field="target_std") from None
    _number(ckpt, "epsilon1_rad", 0.0, False, EPSILON1_MAX_RAD)
    _number(ckpt, "dropout", 0.0, False, 1.0, hi_open=True, default=0.0)
    for key in ("plant", "epsilon1_rule"):
        if ckpt.get(key) is not None and not isinstance(ckpt[key], str):
            raise InputError("must be a name or None", field=key, value=ckpt[key])
    for key in ("plant_config", "train_config", "metrics", "local_stability"):
        if ckpt.get(key) is not None and not isinstance(ckpt[key], dict):
            raise InputError("must be a mapping or None", field=key, value=ckpt[key])
    sd = ckpt["state_dict"]
    if not isinstance(sd, dict):
        raise InputError("must be a mapping of tensors", field="state_dict", value=sd)
    want = expected_state_shapes(len(feats), hs, skip, signs is not None)
    extra, lacking = sorted(set(sd) - set(want), key=str), sorted(set(want) - set(sd))
    if extra or lacking:
        raise InputError(f"does not fit features x hidden_sizes = {len(feats)} x {list(hs)}: "
                         + (f"unexpected {show_value(extra[0])}" if extra else f"lacks {lacking[0]!r}"),
                         field="state_dict")
    for key, shape in want.items():  # every tensor's type, layout and shape before any of its values
        t = sd[key]
        _tensor_kind(t, torch, f"state_dict.{key}", "int" if key.endswith("num_batches_tracked") else "float")
        if tuple(t.shape) != shape:
            raise InputError(f"{key} has shape {tuple(t.shape)}, expected {shape} for features x hidden_sizes = "
                             f"{len(feats)} x {list(hs)}", field="state_dict")
    for key in want:
        t = sd[key]
        if t.is_floating_point() and not bool(torch.isfinite(t).all()):
            raise InputError(f"{key} has {int((~torch.isfinite(t)).sum())} non-finite values", field="state_dict")
        if (key.endswith("running_var") or key.endswith("num_batches_tracked")) and bool((t < 0).any()):
            raise InputError(f"{key} has negative {'variances' if key.endswith('var') else 'values'}",
                             field="state_dict")
    states = ckpt.get("stability_states")
    if states is not None:
        _tensor_kind(states, torch, "stability_states")
        if states.ndim != 2 or states.shape[1] != len(feats) or states.shape[0] > MAX_STABILITY_STATES:
            raise InputError(f"has shape {tuple(states.shape)}; expected (n <= {MAX_STABILITY_STATES}, {len(feats)}) "
                             "(raw features of training states)", field="stability_states")
        if not bool(torch.isfinite(states).all()):
            raise InputError("has non-finite values", field="stability_states")
    _check_schema(ckpt)
    fold_checkpoint(ckpt)


def _conforms(v, hint) -> bool:
    """``v`` is of the schema type ``hint`` (a float may be written as an int; bool is no number)."""
    origin = get_origin(hint)
    if hint is Any:
        return True
    if hint is type(None):
        return v is None
    if origin is Union or origin is types.UnionType:   # Optional[X], X | None
        return any(_conforms(v, a) for a in get_args(hint))
    if hint is float:
        return isinstance(v, (int, float)) and not isinstance(v, bool)
    if hint is int:
        return isinstance(v, int) and not isinstance(v, bool)
    if hint in (str, bool):
        return isinstance(v, hint)
    if origin is list:
        (item,) = get_args(hint)
        return isinstance(v, (list, tuple)) and all(_conforms(x, item) for x in v)
    if origin is dict:
        kt, vt = get_args(hint)
        return isinstance(v, dict) and all(_conforms(a, kt) and _conforms(b, vt) for a, b in v.items())
    raise TypeError(f"no check for the schema type {hint!r}")


def _type_text(hint) -> str:
    """The schema type as Python spells it: ``list[float] | None``."""
    if hint is type(None):
        return "None"
    if hint is Any:
        return "Any"
    args = get_args(hint)
    if get_origin(hint) in (Union, types.UnionType):
        return " | ".join(_type_text(a) for a in args)
    if args:
        return f"{get_origin(hint).__name__}[{', '.join(_type_text(a) for a in args)}]"
    return hint.__name__


def _check_schema(ckpt: dict) -> None:
    """Every key of :class:`Checkpoint` present in ``ckpt`` has the schema's type (keys beyond it are kept)."""
    for key, hint in CHECKPOINT_TYPES.items():
        if key in ckpt and not _conforms(ckpt[key], hint):
            raise InputError(f"is a {type(ckpt[key]).__name__}; the checkpoint schema "
                             f"(neurodob.learning.train.Checkpoint) wants {_type_text(hint)}", field=key, value=ckpt[key])



def fold_checkpoint(ckpt: dict):
    """The eval-mode network of a checkpoint dict folded into float64 matrices (batch norm into the layers,
    the input and target standardisation into the first and last): ``(weights, biases, linear, offset,
    mirror)`` for :class:`neurodob.learning.runtime.FoldedMLP`. Huge but finite weights or normalisation
    that overflow in the fold are refused (:class:`InputError`), never run as inf or NaN."""
    with np.errstate(all="ignore"):  # an overflow is refused below, not printed as a warning
        return _fold(ckpt)


def _fold(ckpt: dict):
    sd = {k: np.asarray(v.detach().cpu().double().numpy() if hasattr(v, "detach") else v, dtype=np.float64)
          for k, v in ckpt["state_dict"].items()}
    n_hidden = len(ckpt["hidden_sizes"])
    Ws, bs = [], []
    try:
        for l in range(n_hidden):
            lin, bn = 4 * l, 4 * l + 1
            W, b = sd[f"layers.{lin}.weight"], sd[f"layers.{lin}.bias"]
            g, beta = sd[f"layers.{bn}.weight"], sd[f"layers.{bn}.bias"]
            rm, rv = sd[f"layers.{bn}.running_mean"], sd[f"layers.{bn}.running_var"]
            s = g / np.sqrt(rv + 1e-5)  # BatchNorm1d default eps
            Ws.append(W * s[:, None])
            bs.append(s * (b - rm) + beta)
        if n_hidden:
            Ws.append(sd[f"layers.{4 * n_hidden}.weight"])
            bs.append(sd[f"layers.{4 * n_hidden}.bias"])
        w_lin = sd["linear.weight"].reshape(-1) if ckpt.get("linear_skip") else None
    except KeyError as exc:
        raise InputError(f"checkpoint state_dict lacks {exc.args[0]!r}") from None
    mu = np.asarray(ckpt["input_mean"], float)
    sig = np.asarray(ckpt["input_std"], float)
    if not (np.all(np.isfinite(sig)) and np.all(sig > 0) and np.all(np.isfinite(mu))
            and math.isfinite(float(ckpt["target_std"])) and float(ckpt["target_std"]) > 0):
        raise InputError("checkpoint normalisation is invalid: input_std and target_std must be finite "
                         "and > 0, input_mean finite")
    if Ws and Ws[0].shape[1] != len(mu):
        raise InputError(f"checkpoint first layer takes {Ws[0].shape[1]} inputs but lists {len(mu)} features")
    st, mt = float(ckpt["target_std"]), float(ckpt["target_mean"])
    if Ws:
        W0 = Ws[0]
        bs[0] = bs[0] - W0 @ (mu / sig)
        Ws[0] = W0 / sig[None, :]
        Ws[-1] = Ws[-1] * st
        bs[-1] = bs[-1] * st + mt
    offset = 0.0 if Ws else mt
    linear = None
    if w_lin is not None:
        if len(w_lin) != len(mu):
            raise InputError(f"checkpoint linear path takes {len(w_lin)} inputs but lists {len(mu)} features")
        linear = st * w_lin / sig
        offset -= float(linear @ mu)
    mirror = ckpt.get("mirror_signs")
    if mirror is not None and len(mirror) != len(mu):
        raise InputError(f"checkpoint mirror_signs has {len(mirror)} entries for {len(mu)} features")
    if not all(np.all(np.isfinite(a)) for a in (*Ws, *bs, offset, *([] if linear is None else [linear]))):
        raise InputError("the network folded with its normalisation has non-finite weights (weights or "
                         "normalisation too large)", field="state_dict", subject="model")
    return Ws, bs, linear, offset, mirror


def build_model(ckpt: dict):
    """The :class:`NeuroDOBNet` of a checkpoint, weights loaded, in eval mode."""
    from neurodob.learning.model import NeuroDOBNet

    model = NeuroDOBNet(len(ckpt["features"]), ckpt["hidden_sizes"], ckpt.get("dropout", 0.2),
                        linear_skip=bool(ckpt.get("linear_skip", False)), mirror_signs=ckpt.get("mirror_signs"))
    try:
        model.load_state_dict(ckpt["state_dict"])
    except (RuntimeError, KeyError) as exc:
        raise InputError(f"checkpoint weights do not fit the network ({str(exc).splitlines()[0][:120]})") from None
    return model.eval()
