"""Dataset files and the paper's preprocessing (synchronisation, outlier removal, standardisation).

File format (``.npz``, written atomically): one 1-D float64 array per column, all of one length,
plus ``metadata``, a 0-d unicode array holding a JSON object with at least ``format``
(``"neurodob-dataset"``), ``format_version`` (:data:`FORMAT_VERSION`) and ``package_versions``;
producers add ``road``, ``driver``, ``plant``, ``seed`` and whatever else documents the data.

Columns (units in ``COLUMN_UNITS``): ``time_s, s_m, curvature_1pm, speed_mps, e_y, e_y_dot, e_psi,
e_psi_dot, delta_lqr, delta_d`` and optionally ``curvature_preview_1pm`` and ``delta_cmd`` (the
command that drove the car when it is not ``delta_d``: in closed-loop aggregation data the learner
drives and ``delta_d`` is the shadow driver's label). Only :data:`REQUIRED_COLUMNS` are mandatory (a
vehicle log knows no curvature: its ``curvature_1pm`` is NaN). The network inputs computed from the
columns are the table of :mod:`neurodob.learning.features`.

Format versions: 2 (this one); 1 named the curvature columns ``kappa_1pm`` and ``kappa_preview_1pm``
(:data:`LEGACY_COLUMNS`). Version-1 files are read as version 2 (columns renamed, ``metadata`` records
``upgraded_from_format_version``); files are always written as version 2.

Preprocessing (:func:`preprocess`), applied per dataset file and per continuous segment:

1. *Synchronisation*: the time base is split into segments wherever time does not increase (a new
   episode, a logger restart) or jumps by more than :data:`MAX_GAP_STEPS` (1.5) nominal steps (the
   nominal step is the median step): a gap is never bridged by interpolation. Time that goes back or
   repeats at more than :data:`MAX_TIME_BREAK_SHARE` (1 %) of the steps, or never increases, is not a
   time series: the file is refused, naming the first such row (rows counted from 0). The nominal step
   must lie in :data:`TIME_STEP_RANGE_S` (1e-4 to 1 s), checked when a file is loaded. Rows are never
   re-ordered. A segment whose steps deviate from the nominal by more than 1 % is resampled onto a
   uniform grid by linear interpolation. Rows with a non-finite value in any used column are dropped.
2. *Outlier removal*: with the target ``delta_c = delta_d - delta_lqr``, a row is dropped when its
   robust z-score ``0.6745 |delta_c - median| / MAD`` exceeds ``z_max`` (default 6; skipped if the
   MAD is 0; median and MAD over all rows of all files together), or when ``|delta_d|`` exceeds
   the actuator range ``steer_limit_rad`` (0.6 rad, the default plant's road-wheel limit).
3. *Standardisation*: :func:`standardisation` returns the means and standard deviations (computed on
   the training split by :mod:`neurodob.learning.train` and stored in the checkpoint).
"""
from __future__ import annotations

import io
import json
import math
import platform
import zipfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Iterable, Mapping, Sequence

import numpy as np

from neurodob.io import atomic_write, check_input
from neurodob.errors import ConfigError, InputError, show_value
from neurodob.config import DATASET_BUDGET, MAX_JSON_CHARS, budget_bytes, budget_hint, parse_json
from neurodob.learning.features import check_features_available, feature_matrix, parse_features, required_columns

__all__ = ["FORMAT", "FORMAT_VERSION", "LEGACY_COLUMNS", "COLUMNS", "REQUIRED_COLUMNS", "COLUMN_UNITS",
           "Dataset", "package_versions", "save_dataset", "load_dataset", "preprocess", "Preprocessed",
           "standardisation", "segments", "TIME_STEP_RANGE_S"]

FORMAT = "neurodob-dataset"
MIN_ROWS = 2                 # a dataset file holds at least this many rows
MAX_GAP_STEPS = 1.5          # a time step longer than this many nominal steps starts a new segment
MAX_TIME_BREAK_SHARE = 0.01  # time going back or repeating at more of the steps than this: refused
TIME_STEP_RANGE_S = (1e-4, 1.0)  # the nominal (median) time step of a dataset [s]: 10 kHz to 1 Hz
FORMAT_VERSION = 2
LEGACY_COLUMNS = {1: {"kappa_1pm": "curvature_1pm", "kappa_preview_1pm": "curvature_preview_1pm"}}  # version: old -> new
COLUMNS = ("time_s", "s_m", "curvature_1pm", "speed_mps", "e_y", "e_y_dot", "e_psi", "e_psi_dot",
           "delta_lqr", "delta_d", "curvature_preview_1pm", "delta_cmd")
REQUIRED_COLUMNS = ("time_s", "speed_mps", "e_y", "e_y_dot", "e_psi", "e_psi_dot", "delta_lqr", "delta_d")
COLUMN_UNITS = {"time_s": "s", "s_m": "m", "curvature_1pm": "1/m", "speed_mps": "m/s", "e_y": "m",
                "e_y_dot": "m/s", "e_psi": "rad", "e_psi_dot": "rad/s", "delta_lqr": "rad",
                "delta_d": "rad", "curvature_preview_1pm": "1/m", "delta_cmd": "rad"}


def package_versions() -> dict[str, str]:
    """Versions of python and the packages that shape the data (missing ones are left out)."""
    from importlib import metadata

    out = {"python": platform.python_version()}
    for name in ("neurodob", "numpy", "scipy", "torch", "mujoco", "dm-control", "control"):
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            pass
    return out


@dataclass
class Dataset:
    """Columns (name -> 1-D float64 array, one length) and the metadata dict of one file."""

    columns: dict[str, np.ndarray]
    metadata: dict = field(default_factory=dict)
    path: str | None = None

    def __len__(self) -> int:
        return len(next(iter(self.columns.values()))) if self.columns else 0

    def __getitem__(self, name: str) -> np.ndarray:
        try:
            return self.columns[name]
        except KeyError:
            raise InputError(f"{self.path or 'dataset'}: no column {name!r}; columns: "
                             f"{', '.join(self.columns)}") from None


def _check_columns(columns: Mapping[str, np.ndarray], where: str) -> dict[str, np.ndarray]:
    out = {}
    n = None
    for name, arr in columns.items():
        if not isinstance(name, str) or not name.isidentifier() or name == "metadata":
            raise InputError(f"{where}: invalid column name {name!r}")
        raw = np.asarray(arr)
        if raw.dtype.kind not in "iuf":
            raise InputError(f"{where}: column {name!r} is not numeric (dtype {raw.dtype}); "
                             "every column must hold integer or floating-point numbers")
        if raw.dtype.kind in "iu" and raw.size and max(abs(int(raw.min())), abs(int(raw.max()))) > 2 ** 53:
            raise InputError(f"{where}: column {name!r} holds integers beyond 2**53 (up to "
                             f"{show_value(max(abs(int(raw.min())), abs(int(raw.max()))))}), not exact as numbers")
        a = raw.astype(np.float64)
        if a.ndim != 1:
            raise InputError(f"{where}: column {name!r} must be 1-D, got shape {a.shape}")
        if n is None:
            n = len(a)
        elif len(a) != n:
            raise InputError(f"{where}: column {name!r} has {len(a)} rows, expected {n}")
        out[name] = a
    missing = [c for c in REQUIRED_COLUMNS if c not in out]
    if missing:
        raise InputError(f"{where}: missing column(s) {', '.join(missing)}; required: {', '.join(REQUIRED_COLUMNS)}")
    return out


def _check_time_base(time_s: np.ndarray, where: str) -> None:
    """At load: the nominal step of a time base in order (what :func:`segments` accepts) in range; one out of
    order is left to :func:`segments`, which names its first bad row."""
    dt = np.diff(time_s)
    ok = np.isfinite(dt)
    if np.count_nonzero(ok & (dt <= 0)) > MAX_TIME_BREAK_SHARE * len(dt):
        return
    good = dt[ok & (dt > 0)]
    if len(good):
        _check_time_step(float(np.median(good)), where)


def _check_time_step(nominal_s: float, where: str) -> None:
    """The nominal (median) time step in :data:`TIME_STEP_RANGE_S`, else one InputError line (a step of
    5e-324 s would make the resampling grid astronomically long, one of 1e300 s is not a control log)."""
    lo, hi = TIME_STEP_RANGE_S
    if not lo <= nominal_s <= hi:
        raise InputError(f"{where}: time_s steps by {nominal_s:.6g} s (the median step), out of range; "
                         f"allowed [{lo:g}, {hi:g}] s")


def save_dataset(path: str | Path, columns: Mapping[str, np.ndarray], metadata: Mapping | None = None) -> Path:
    """Write ``columns`` and ``metadata`` atomically to ``path`` (``.npz``); returns the path.

    ``format``, ``format_version`` and ``package_versions`` are added to the metadata (a
    caller-provided ``package_versions`` is kept). Metadata must be JSON-serialisable.
    """
    path = Path(path)
    cols = _check_columns(columns, str(path))
    n_rows = len(next(iter(cols.values())))
    if n_rows < MIN_ROWS:
        raise InputError(f"{path}: {n_rows} row(s); a dataset needs at least {MIN_ROWS} (nothing written)")
    meta = dict(metadata or {})
    meta["format"] = FORMAT
    meta["format_version"] = FORMAT_VERSION
    meta.setdefault("package_versions", package_versions())
    meta.setdefault("n_rows", len(next(iter(cols.values()))))
    try:
        meta_json = json.dumps(meta, sort_keys=True, allow_nan=True)
    except TypeError as exc:
        raise InputError(f"{path}: metadata is not JSON-serialisable ({exc})") from None
    arrays = dict(cols)
    arrays["metadata"] = np.array(meta_json)

    def write(fh):
        buf = io.BytesIO()
        np.savez_compressed(buf, **arrays)
        fh.write(buf.getvalue())

    return atomic_write(path, write)


MAX_NPZ_MEMBERS = 256        # columns (and metadata) of one dataset file


def check_npz(p: Path, what: str = ".npz dataset") -> dict[str, tuple]:
    """Every member of the ``.npz`` archive ``p`` checked *before* it is decompressed: an ``.npy`` array of
    plain numbers (no pickled objects) whose header's shape fits its zip entry's uncompressed size, and,
    all together, at most the dataset budget (:data:`neurodob.config.DATASET_BUDGET`). Returns
    member name (without ``.npy``) -> (shape, dtype); any fault is one :class:`InputError` naming the file."""
    fmt = np.lib.format
    budget = budget_bytes(DATASET_BUDGET)
    total, out = 0, {}
    try:
        with zipfile.ZipFile(p) as zf:
            infos = zf.infolist()
            if len(infos) > MAX_NPZ_MEMBERS:
                raise InputError(f"not a readable {what} ({len(infos)} members; at most {MAX_NPZ_MEMBERS})", file=p)
            for info in infos:
                name = info.filename
                if not name.endswith(".npy") or info.is_dir():
                    raise InputError(f"not a readable {what} (member {show_value(name)} is not an .npy array)",
                                     file=p)
                with zf.open(info) as fh:
                    version = fmt.read_magic(fh)
                    if version == (1, 0):
                        shape, _, dtype = fmt.read_array_header_1_0(fh, max_header_size=10_000)
                    elif version == (2, 0):
                        shape, _, dtype = fmt.read_array_header_2_0(fh, max_header_size=10_000)
                    else:
                        raise ValueError(f"npy format version {version} is not supported")
                    header_len = fh.tell()
                key = name[:-4]
                if dtype.hasobject:
                    raise InputError(f"not a readable {what} (member {show_value(key)} holds pickled Python "
                                     "objects; refused without loading them)", file=p)
                nbytes = math.prod(int(n) for n in shape) * dtype.itemsize
                if header_len + nbytes > info.file_size:
                    raise InputError(f"not a readable {what} (member {show_value(key)} declares shape "
                                     f"{show_value(tuple(shape))} of {dtype}, {nbytes} bytes, but its entry holds "
                                     f"{info.file_size - header_len}; truncated or forged)", file=p)
                if key == "metadata" and (dtype.kind != "U" or dtype.itemsize > 4 * MAX_JSON_CHARS):
                    raise InputError(f"metadata is not JSON text of at most {MAX_JSON_CHARS} characters "
                                     f"(dtype {dtype}, shape {show_value(tuple(shape))})", file=p)
                total += nbytes
                if total > budget:
                    raise InputError(f"its arrays would take more than the dataset budget when decompressed (member "
                                     f"{show_value(key)}: shape {show_value(tuple(shape))} of {dtype}, {nbytes} bytes); "
                                     f"refused before reading; {budget_hint(DATASET_BUDGET)}", file=p)
                out[key] = (tuple(shape), dtype)
    except InputError:
        raise
    except (OSError, zipfile.BadZipFile, EOFError, KeyError, ValueError, RuntimeError, NotImplementedError) as exc:
        text = str(exc).splitlines()[0] if str(exc) else "corrupt"
        raise InputError(f"not a readable {what} ({type(exc).__name__}: {text[:120]})", file=p) from None
    return out


def load_dataset(path: str | Path) -> Dataset:
    """Read a dataset file; a missing, corrupt or wrong-version file raises one-line :class:`InputError`.

    Members are checked before they are decompressed (:func:`check_npz`); the metadata is read by
    :func:`neurodob.config.parse_json` (size and depth limits)."""
    p = check_input(path, "dataset")
    members = check_npz(p)
    if "metadata" not in members:
        raise InputError(f"{p}: not a neurodob dataset (no metadata entry)")
    if members["metadata"][0] != ():
        raise InputError(f"{p}: metadata is not one JSON text (shape {members['metadata'][0]})")
    try:
        with np.load(p, allow_pickle=False) as z:
            names = list(z.files)
            meta_raw = z["metadata"]
            columns = {n: z[n] for n in names if n != "metadata"}
    except InputError:
        raise
    except ValueError as exc:
        if "pickle" in str(exc).lower():
            raise InputError(f"{p}: not a readable .npz dataset (it holds pickled Python objects; refused without "
                             "loading them)") from None
        raise InputError(f"{p}: not a readable .npz dataset ({type(exc).__name__}: "
                         f"{str(exc).splitlines()[0] if str(exc) else 'corrupt'})") from None
    except (OSError, zipfile.BadZipFile, EOFError, KeyError, RuntimeError, NotImplementedError) as exc:
        raise InputError(f"{p}: not a readable .npz dataset ({type(exc).__name__}: "
                         f"{str(exc).splitlines()[0] if str(exc) else 'corrupt'})") from None
    meta = parse_json(str(meta_raw), p, what="dataset metadata")
    if not isinstance(meta, dict) or meta.get("format") != FORMAT:
        raise InputError(f"{p}: not a neurodob dataset (metadata format is not {FORMAT!r})")
    version = meta.get("format_version")
    if isinstance(version, int) and not isinstance(version, bool) and version in LEGACY_COLUMNS:
        rename = LEGACY_COLUMNS[version]
        columns = {rename.get(k, k): v for k, v in columns.items()}
        meta = {**meta, "format_version": FORMAT_VERSION, "upgraded_from_format_version": version}
    elif version != FORMAT_VERSION:
        raise InputError(f"{p}: dataset format version {show_value(version)} is not supported; "
                         f"expected {FORMAT_VERSION} (or {', '.join(map(str, LEGACY_COLUMNS))}, read and upgraded)")
    cols = _check_columns(columns, str(p))
    if len(next(iter(cols.values()))) < MIN_ROWS:
        raise InputError(f"{p}: dataset has {len(next(iter(cols.values())))} row(s); needs at least {MIN_ROWS}")
    _check_time_base(cols["time_s"], str(p))
    return Dataset(cols, meta, str(p))


def segments(time_s: np.ndarray, max_gap_steps: float = MAX_GAP_STEPS, where: str = "dataset") -> list[slice]:
    """Continuous stretches of ``time_s``: split where time does not increase or jumps by more than
    ``max_gap_steps`` nominal steps. Time that never increases, or goes back or repeats at more than
    :data:`MAX_TIME_BREAK_SHARE` of the steps, raises :class:`InputError` naming ``where`` and the row."""
    t = np.asarray(time_s, dtype=np.float64)
    if len(t) < 2:
        return [slice(0, len(t))]
    dt = np.diff(t)
    ok = np.isfinite(dt)
    back = np.flatnonzero(ok & (dt <= 0))
    good = dt[ok & (dt > 0)]
    if len(good) == 0:
        raise InputError(f"{where}: time_s never increases (row 1: {t[1]:.6g} s after {t[0]:.6g} s); "
                         "rows must be in time order")
    if len(back) > MAX_TIME_BREAK_SHARE * len(dt):
        i = int(back[0]) + 1
        raise InputError(f"{where}: time_s goes back or repeats at {len(back)} of {len(dt)} steps (first at row {i}: "
                         f"{t[i]:.6g} s after {t[i - 1]:.6g} s); rows must be in time order")
    nominal = float(np.median(good))
    _check_time_step(nominal, where)
    breaks = np.flatnonzero(~(np.isfinite(dt) & (dt > 0) & (dt <= max_gap_steps * nominal))) + 1
    edges = [0, *breaks.tolist(), len(t)]
    return [slice(a, b) for a, b in zip(edges[:-1], edges[1:]) if b > a]


def _resample_segment(cols: dict[str, np.ndarray], sl: slice, tol: float = 0.01):
    """Columns of one segment on a uniform time base (unchanged when already uniform within ``tol``)."""
    t = cols["time_s"][sl]
    seg = {k: v[sl] for k, v in cols.items()}
    if len(t) < 3:
        return seg, False
    dt = np.diff(t)
    nominal = float(np.median(dt))
    if np.all(np.abs(dt - nominal) <= tol * nominal):
        return seg, False
    n = int(math.floor((t[-1] - t[0]) / nominal + 1e-9)) + 1
    grid = t[0] + nominal * np.arange(n)
    out = {"time_s": grid}
    for k, v in seg.items():
        if k != "time_s":
            out[k] = np.interp(grid, t, v)
    return out, True


@dataclass
class Preprocessed:
    """Cleaned rows of several datasets: inputs ``X`` (n x features), target ``y`` (delta_c [rad]).

    ``segment_id`` numbers the continuous stretches (a file, or a part of one between time breaks)
    so that the validation split never straddles a break. ``report`` counts what was dropped.
    """

    X: np.ndarray
    y: np.ndarray
    segment_id: np.ndarray
    features: tuple[str, ...]
    report: dict


def preprocess(datasets: Sequence[Dataset] | Dataset, features: Iterable[str], z_max: float = 6.0,
               steer_limit_rad: float | None = 0.6) -> Preprocessed:
    """Synchronise, drop non-finite rows and outliers (module docstring), stack into X and y.

    ``features`` are names of :mod:`neurodob.learning.features`; they are computed per continuous
    segment after resampling (history and look-ahead never cross a time break).
    """
    if isinstance(datasets, Dataset):
        datasets = [datasets]
    try:
        feats = parse_features(features)
    except ConfigError as exc:
        raise InputError(str(exc)) from None
    names = tuple(f.name for f in feats)
    needed = set(required_columns(feats)) | {"time_s", "delta_lqr", "delta_d"}
    Xs, ys, sids = [], [], []
    rep = {"rows_in": 0, "resampled_segments": 0, "segments": 0, "dropped_nonfinite": 0,
           "dropped_outlier_z": 0, "dropped_steer_limit": 0, "rows_out": 0, "z_max": z_max,
           "steer_limit_rad": steer_limit_rad}
    sid = 0
    for ds in datasets:
        where = ds.path or "dataset"
        check_features_available(feats, ds.columns, where)
        for c in ("time_s", "delta_lqr", "delta_d"):
            if c not in ds.columns:
                raise InputError(f"{where}: column {c!r} is missing; columns: {', '.join(ds.columns)}")
        rep["rows_in"] += len(ds)
        used = {c: ds.columns[c] for c in ds.columns if c in needed}
        for sl in segments(ds.columns["time_s"], where=ds.path or "dataset"):
            seg, resampled = _resample_segment(used, sl)
            rep["resampled_segments"] += int(resampled)
            rep["segments"] += 1
            X_all = feature_matrix(seg, feats)
            finite = np.all(np.isfinite(X_all), axis=1)
            for c in ("time_s", "delta_lqr", "delta_d"):
                finite &= np.isfinite(seg[c])
            rep["dropped_nonfinite"] += int((~finite).sum())
            X = X_all[finite]
            y = seg["delta_d"][finite] - seg["delta_lqr"][finite]
            keep = np.ones(len(y), bool)
            if steer_limit_rad is not None:
                bad = np.abs(seg["delta_d"][finite]) > steer_limit_rad
                rep["dropped_steer_limit"] += int(bad.sum())
                keep &= ~bad
            Xs.append(X[keep])
            ys.append(y[keep])
            sids.append(np.full(int(keep.sum()), sid, dtype=np.int64))
            sid += 1
    X = np.concatenate(Xs) if Xs else np.zeros((0, len(feats)))
    y = np.concatenate(ys) if ys else np.zeros(0)
    sidv = np.concatenate(sids) if sids else np.zeros(0, np.int64)
    if len(y) and z_max is not None:
        med = float(np.median(y))
        mad = float(np.median(np.abs(y - med)))
        if mad > 0:
            z = 0.6745 * np.abs(y - med) / mad
            keep = z <= z_max
            rep["dropped_outlier_z"] = int((~keep).sum())
            X, y, sidv = X[keep], y[keep], sidv[keep]
    rep["rows_out"] = int(len(y))
    return Preprocessed(X, y, sidv, names, rep)


def standardisation(X: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray, float, float]:
    """(input means, input stds, target mean, target std); a zero std becomes 1 (constant feature)."""
    mx = X.mean(axis=0)
    sx = X.std(axis=0)
    sx = np.where(sx > 1e-12, sx, 1.0)
    my = float(y.mean())
    sy = float(y.std())
    if not sy > 1e-12:
        sy = 1.0
    return mx, sx, my, sy
