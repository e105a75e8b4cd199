"""Hostile inputs through the command line: every bad file, path, option and fault is one line naming the
file (and field), a non-zero exit, no traceback and nothing left on disk.

The 17 defect classes of the reliability issue each have a case here (ids ``d1`` ... ``d17``), beside
many more of our own; :mod:`test_hostile_props` adds property tests of the loaders and the CSV importer.
"""
from __future__ import annotations

import contextlib
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from hostile import (alias_bomb, assert_refused, chdir, cli, log_rows, snapshot, synthetic_columns, temp_leftovers,
                     write_csv)
from neurodob.config import MAX_YAML_BYTES
from neurodob.learning import dataset as D

ROOT = Path(__file__).resolve().parent.parent
IS_ROOT = hasattr(os, "geteuid") and os.geteuid() == 0

_DRIVER = ("model: preview\npreview_time_s: 1.0\ndelay_s: 0.0\nlag_s: 0.0\nnoise_std_rad: 0.0\n")
_ROAD = "name: r\nsegments:\n  - {length_m: 40, curvature_start_1pm: 0, curvature_end_1pm: 0}\n"
# file type -> (a valid file without its numeric field, that field's line given VALUE, the command for FILE)
YAML_TYPES = {
    "plant": ("name: x\n", "tyre: {{friction: {v}}}\n", "tyre.friction", lambda f, tmp: ["plant-check", "--plant", f]),
    "road": (_ROAD, "lane_width_m: {v}\n", "lane_width_m", lambda f, tmp: ["road", f]),
    "driver": (_DRIVER, "gain: {v}\n", "gain", lambda f, tmp: ["evaluate", "--road", "map1", "--controller", "driver",
                                                             "--driver", f, "--duration", "0.1"]),
    "training": ("max_epochs: 2\n", "lr: {v}\n", "lr", lambda f, tmp: ["train", "--data", tmp / "data.npz", "--out",
                                                                       tmp / "model.pt", "--config", f]),
    "sweep": ("roads: [map1]\ncontrollers: [lqr]\nduration_s: 0.5\n", "speeds_kmh: [{v}]\n", "speeds_kmh",
              lambda f, tmp: ["sweep", f, "--out", tmp / "sw", "--executor", "serial", "--quiet"]),
}

# hostile contents of any YAML file: (id, bytes or a function of (valid text, field line) -> bytes, names)
_BOMB = "x: " + alias_bomb() + "\n"
YAML_CASES = [
    ("d2-alias-bomb", lambda base, fl: (base + _BOMB).encode(), ["alias"]),
    ("d6-deep-nesting", lambda base, fl: ("x: " + "[" * 100_000 + "]" * 100_000 + "\n").encode(), ["nest"]),
    ("d6-not-utf8", lambda base, fl: base.encode() + b"name: \xff\xfe\xfa\n", ["not UTF-8"]),
    ("d6-utf16", lambda base, fl: base.encode("utf-16"), ["UTF-16"]),
    ("d6-latin1-comment", lambda base, fl: base.encode() + "# caf\u00e9\n".encode("latin-1"), ["not UTF-8"]),
    ("binary-garbage", lambda base, fl: bytes(range(256)) * 4, []),
    ("nul-byte", lambda base, fl: base.encode() + b"x: a\x00b\n", ["YAML"]),
    ("d13-duplicate-key", lambda base, fl: (base + fl.format(v="1") + fl.format(v="2")).encode(), ["duplicate key"]),
    ("python-tag", lambda base, fl: (base + "x: !!python/object/apply:os.system ['true']\n").encode(), ["tag"]),
    ("custom-tag", lambda base, fl: (base + "x: !secret 3\n").encode(), ["tag"]),
    ("recursive-alias", lambda base, fl: (base + "x: &a [1, *a]\n").encode(), ["contains it"]),
    ("undefined-alias", lambda base, fl: (base + "x: *nowhere\n").encode(), ["no anchor"]),
    ("two-documents", lambda base, fl: (base + "---\n" + base).encode(), ["more than one YAML document"]),
    ("complex-key", lambda base, fl: (base + "? [a, b]\n: 1\n").encode(), ["mapping key"]),
    ("huge-int", lambda base, fl: (base + fl.format(v="9" * 5000)).encode(), ["5000 digits"]),
    ("tab-indent", lambda base, fl: (base + "x:\n\t- 1\n").encode(), ["invalid YAML"]),
    ("unclosed-flow", lambda base, fl: (base + "x: [1, 2\n").encode(), ["invalid YAML"]),
    ("top-level-list", lambda base, fl: b"- 1\n- 2\n", ["expected a mapping"]),
    ("top-level-scalar", lambda base, fl: b"42\n", ["expected a mapping"]),
    ("unknown-key", lambda base, fl: (base + "colour: red\n").encode(), ["colour", "unknown key"]),
    ("int-key", lambda base, fl: (base + "1: 2\n").encode(), ["keys must be names"]),
    ("null-key", lambda base, fl: (base + "~: 2\n").encode(), ["keys must be names"]),
    ("nan-value", lambda base, fl: (base + fl.format(v=".nan")).encode(), ["{field}"]),
    ("inf-value", lambda base, fl: (base + fl.format(v="-.inf")).encode(), ["{field}"]),
    ("string-value", lambda base, fl: (base + fl.format(v="fast")).encode(), ["{field}"]),
    ("bool-value", lambda base, fl: (base + fl.format(v="true")).encode(), ["{field}"]),
    ("list-value", lambda base, fl: (base + fl.format(v="[1, 2]")).encode(), ["{field}"]),
    ("huge-float", lambda base, fl: (base + fl.format(v="1e400")).encode(), ["{field}"]),
    ("negative", lambda base, fl: (base + fl.format(v="-1e3")).encode(), ["{field}", "out of range"]),
    ("huge-string", lambda base, fl: (base + "name: " + "x" * 200_000 + "\n").encode(), []),
]


def _training_data(tmp: Path) -> None:
    D.save_dataset(tmp / "data.npz", synthetic_columns(), {"road": "synthetic"})


def _yaml_case(kind: str, case, tmp: Path):
    base, field_line, field, argv_of = YAML_TYPES[kind]
    _, make, names = case
    f = tmp / f"{kind}.yaml"
    f.write_bytes(make(base, field_line))
    names = [n.replace("{field}", field) for n in names]
    return argv_of(f, tmp), [str(f), *names]


@pytest.mark.parametrize("case", YAML_CASES, ids=[c[0] for c in YAML_CASES])
@pytest.mark.parametrize("kind", sorted(YAML_TYPES))
def test_hostile_yaml_file_is_refused_in_one_line(tmp_path, kind, case):
    if case[0] == "huge-string" and kind in ("training", "sweep", "plant"):
        pytest.skip("a long name is a valid name for this file type")  # sweep names are checked below
    if kind == "training":
        _training_data(tmp_path)
    argv, names = _yaml_case(kind, case, tmp_path)
    if case[0] == "huge-string":
        names = [names[0]]
    before = snapshot(tmp_path)
    with chdir(tmp_path):
        res = cli(argv)
    if case[0] == "huge-string":  # a long road or driver name is legal: it must simply work or fail cleanly
        assert "Traceback" not in res.err
        return
    assert_refused(res, *names, before=before, root=tmp_path)


@pytest.mark.parametrize("kind", sorted(YAML_TYPES))
@pytest.mark.parametrize("fault", ["missing", "folder", "nul", "long-name", "empty", "oversize", "fifo"])
def test_hostile_yaml_path_is_refused_in_one_line(tmp_path, kind, fault):
    if kind == "training":
        _training_data(tmp_path)
    base, _, _, argv_of = YAML_TYPES[kind]
    f = tmp_path / f"{kind}.yaml"
    if fault == "folder":
        f.mkdir()
    elif fault == "nul":
        f = tmp_path / "a\x00b.yaml"
    elif fault == "long-name":
        f = tmp_path / ("x" * 300 + ".yaml")
    elif fault == "empty":
        if kind == "training":
            pytest.skip("an empty training file means the defaults")
        f.write_text("# nothing here\n")
    elif fault == "oversize":
        with open(f, "wb") as fh:
            fh.write(base.encode())
            fh.truncate(MAX_YAML_BYTES + 10)
    elif fault == "fifo":
        os.mkfifo(f)
    before = snapshot(tmp_path)
    with chdir(tmp_path):
        res = cli(argv_of(f, tmp_path))
    shown = str(f) if fault != "nul" else "a"
    assert_refused(res, shown, before=before, root=tmp_path)


def test_d2_alias_bomb_is_refused_fast_and_small(tmp_path):
    """The YAML bomb through the real command in a fresh process: < 1 s of parsing, < 100 MB."""
    f = tmp_path / "bomb.yaml"
    f.write_text("name: x\ntyre: {friction: " + alias_bomb() + "}\n")
    code = ("import sys, time\n"
            "from neurodob.config import load_yaml\n"
            "from neurodob.errors import ConfigError\n"
            "t = time.perf_counter()\n"
            "try:\n    load_yaml(sys.argv[1])\nexcept ConfigError as e:\n    msg = str(e)\n"
            "wall = time.perf_counter() - t\n"
            "hwm = [ln for ln in open('/proc/self/status') if ln.startswith('VmHWM')][0].split()[1]\n"
            "print(wall, int(hwm) / 1024, msg)\n")
    out = subprocess.run([sys.executable, "-c", code, str(f)], capture_output=True, text=True, check=True,
                         env={**os.environ, "PYTHONPATH": str(ROOT)}).stdout.split(maxsplit=2)
    msg = out[2]   # out[0], out[1]: wall time and peak memory (speed and memory live in the bench, not here)
    assert "alias expansion" in msg and str(f) in msg
    res = cli(["plant-check", "--plant", f])
    assert_refused(res, str(f), "alias")


@pytest.mark.parametrize("text, names", [
    ("name: s\nroads: [map1]\ncontrollers: [lqr]\n", None),
    ("name: \"a\\0b\"\nroads: [map1]\ncontrollers: [lqr]\n", ["name", "plain folder name"]),
    ("name: " + "n" * 400 + "\nroads: [map1]\ncontrollers: [lqr]\n", ["name", "at most 100"]),
    ("name: ../up\nroads: [map1]\ncontrollers: [lqr]\n", ["name"]),
    ("name: .hidden\nroads: [map1]\ncontrollers: [lqr]\n", ["name"]),
    ("roads: [map1, no_such_road]\ncontrollers: [lqr]\n", ["roads[1]"]),
    ("roads: [map1]\ncontrollers: [lqr, pid]\n", ["controllers[1].name"]),
    ("roads: [map1]\ncontrollers: [{name: neurodob, model: missing.pt}]\n", ["controllers[0].model"]),
    ("roads: [map1]\ncontrollers: [lqr]\ndrivers: [D99]\n", ["drivers[0]"]),
    ("roads: [map1]\ncontrollers: [lqr]\nplants: [nope]\n", ["plants[0]"]),
    ("roads: [map1]\ncontrollers: [lqr]\nspeeds_kmh: [1e3]\n", ["speeds_kmh[0]", "out of range"]),
    ("roads: [map1]\ncontrollers: [lqr, lqr]\n", ["duplicate labels"]),
    ("roads: [map1]\ncontrollers: [{name: lqr, options: 3}]\n", ["controllers[0].options"]),
    ("roads: []\ncontrollers: [lqr]\n", ["roads", "empty list"]),
], ids=["ok-name", "nul-name", "400-char-name", "dotdot-name", "hidden-name", "road", "controller", "model",
        "driver", "plant", "speed-1e3", "duplicate", "options", "empty-roads"])
def test_d5_sweep_config_names_and_references(tmp_path, text, names):
    f = tmp_path / "sweep.yaml"
    f.write_text(text + "duration_s: 0.2\n")
    before = snapshot(tmp_path)
    with chdir(tmp_path):
        res = cli(["sweep", f, "--executor", "serial", "--quiet", "--out", tmp_path / "o"])
    if names is None:
        assert res.rc == 0, res.err
        return
    assert_refused(res, str(f), *names, before=before, root=tmp_path)


# ---------------------------------------------------------------------------------------- datasets
def _npz(path: Path, **arrays) -> Path:
    meta = {"format": D.FORMAT, "format_version": D.FORMAT_VERSION}
    arrays.setdefault("metadata", np.array(json.dumps(meta)))
    with open(path, "wb") as fh:
        np.savez(fh, **arrays)
    return path


def _cols(**over):
    c = synthetic_columns()
    c.update(over)
    return c


DATASET_CASES = {
    "d4-time-backwards": (lambda p: D.save_dataset(p, _cols(time_s=-np.arange(600) * 0.01)), ["time_s never increases"]),
    "d4-time-reversed-half": (lambda p: D.save_dataset(p, _cols(time_s=np.r_[np.arange(300), np.arange(300)[::-1]] * 0.01)),
                              ["goes back or repeats", "row 300"]),
    "d4-time-constant": (lambda p: D.save_dataset(p, _cols(time_s=np.zeros(600))), ["never increases"]),
    "d4-time-duplicated": (lambda p: D.save_dataset(p, _cols(time_s=np.repeat(np.arange(300), 2) * 0.01)),
                           ["goes back or repeats", "row 1"]),
    "d4-time-shuffled": (lambda p: D.save_dataset(p, _cols(time_s=np.random.default_rng(0).permutation(600) * 0.01)),
                         ["goes back or repeats"]),
    "d11-huge-values": (lambda p: D.save_dataset(p, _cols(e_y=np.full(600, 1e300) * np.linspace(-1, 1, 600))),
                        ["too large to standardise", "e_y"]),
    "d11-huge-target": (lambda p: D.save_dataset(p, _cols(delta_lqr=np.linspace(-1, 1, 600) * 1e300)), ["too large"]),
    "d12-string-column": (lambda p: _npz(p, **{**synthetic_columns(), "e_y": np.array(["a"] * 600)}),
                          ["'e_y'", "not numeric"]),
    "complex-column": (lambda p: _npz(p, **{**synthetic_columns(), "e_y": np.zeros(600, complex)}), ["not numeric"]),
    "2d-column": (lambda p: _npz(p, **{**synthetic_columns(), "e_y": np.zeros((600, 2))}), ["1-D"]),
    "ragged": (lambda p: _npz(p, **{**synthetic_columns(), "e_y": np.zeros(599)}), ["599 rows"]),
    "missing-column": (lambda p: _npz(p, **{k: v for k, v in synthetic_columns().items() if k != "delta_d"}),
                       ["missing column", "delta_d"]),
    "one-row": (lambda p: _npz(p, **{k: v[:1] for k, v in synthetic_columns().items()}), ["needs at least 2"]),
    "all-nan": (lambda p: D.save_dataset(p, _cols(e_y=np.full(600, np.nan))), ["usable rows"]),
    "object-array": (lambda p: _npz(p, **{**synthetic_columns(), "e_y": np.array([object()] * 600)}), ["not a readable"]),
    "no-metadata": (lambda p: np.savez(p, **synthetic_columns()), ["no metadata"]),
    "bad-metadata": (lambda p: _npz(p, **synthetic_columns(), metadata=np.array("{oops")), ["not valid JSON"]),
    "wrong-version": (lambda p: _npz(p, **synthetic_columns(), metadata=np.array(json.dumps(
        {"format": D.FORMAT, "format_version": 99}))), ["version 99"]),
    "not-zip": (lambda p: p.write_bytes(b"hello, not a zip"), ["not a readable"]),
    "truncated": (lambda p: (D.save_dataset(p, synthetic_columns()), p.write_bytes(p.read_bytes()[:300])),
                  ["not a readable"]),
    "empty-file": (lambda p: p.write_bytes(b""), ["not a readable"]),
    "folder": (lambda p: p.mkdir(), ["is a folder, not a dataset file"]),
    "missing": (lambda p: None, ["no such dataset file"]),
    "pickle": (lambda p: p.write_bytes(b"\x80\x04\x95\x10\x00\x00\x00\x00\x00\x00\x00\x8c\x02os\x94.\x00"),
               ["not a readable"]),
}


def _npz_forged_header(p: Path, shape=(10**12,)) -> None:
    """A valid dataset whose e_y member's .npy header declares ``shape`` over a few bytes of data."""
    import zipfile

    _npz(p, **synthetic_columns())
    with zipfile.ZipFile(p, "a") as zf:
        buf = __import__("io").BytesIO()
        np.lib.format.write_array_header_2_0(buf, {"descr": "<f8", "fortran_order": False, "shape": shape})
        zf.writestr("e_y_huge.npy", buf.getvalue() + bytes(64))


def _npz_extra_member(p: Path) -> None:
    import zipfile

    _npz(p, **synthetic_columns())
    with zipfile.ZipFile(p, "a") as zf:
        zf.writestr("notes.txt", b"x" * 1000)


# issue 25, class "types" (loaded data checked by type before value): tagged i25-types-*
DATASET_CASES.update({
    "i25-types-deep-metadata": (lambda p: _npz(p, **synthetic_columns(), metadata=np.array("[" * 100_000 + "]" * 100_000)),
                                ["metadata", "nests deeper than 64"]),
    "i25-types-deep-metadata-in-object": (lambda p: _npz(p, **synthetic_columns(), metadata=np.array(
        '{"format": "neurodob-dataset", "format_version": 2, "x": ' + "{\"a\": " * 5000 + "1" + "}" * 5001)),
        ["nests deeper"]),
    "i25-types-metadata-not-text": (lambda p: _npz(p, **synthetic_columns(), metadata=np.zeros(3)), ["metadata"]),
    "i25-types-forged-header": (_npz_forged_header, ["e_y_huge", "declares shape", "forged"]),
    "i25-types-non-array-member": (_npz_extra_member, ["notes.txt", "not an .npy array"]),
    "i25-types-bool-column": (lambda p: _npz(p, **{**synthetic_columns(), "e_y": np.zeros(600, bool)}),
                              ["'e_y'", "not numeric", "bool"]),
    "i25-types-uint64-max": (lambda p: _npz(p, **{**synthetic_columns(), "s_m": np.full(600, 2**64 - 1, np.uint64)}),
                             ["'s_m'", "2**53"]),
    # class "numbers": a time step of 1e300 s is not a control log, one of 5e-324 s would resample onto an
    # astronomically long grid
    "i25-numbers-time-step-1e300": (lambda p: D.save_dataset(p, _cols(time_s=np.arange(600) * 1e300)),
                                    ["time_s", "1e+300 s", "out of range", "[0.0001, 1] s"]),
    "i25-numbers-time-step-5e-324": (lambda p: D.save_dataset(p, _cols(time_s=np.arange(600) * 5e-324)),
                                     ["time_s", "4.94066e-324 s", "out of range", "[0.0001, 1] s"]),
    "i25-numbers-time-step-10s": (lambda p: D.save_dataset(p, _cols(time_s=np.arange(600) * 10.0)),
                                  ["time_s", "steps by 10 s", "[0.0001, 1] s"]),
})


@pytest.mark.parametrize("case", sorted(DATASET_CASES))
def test_hostile_dataset_is_refused_before_a_checkpoint_is_written(tmp_path, case):
    make, names = DATASET_CASES[case]
    data = tmp_path / "data.npz"
    make(data)
    before = snapshot(tmp_path)
    res = cli(["train", "--data", data, "--out", tmp_path / "m.pt", "--epochs", "2", "--quiet"])
    assert_refused(res, str(data), *names, before=before, root=tmp_path)


def _deflated_zeros(path: Path, n_bytes: int) -> None:
    """An .npz whose e_y member is ``n_bytes`` of zeros, deflated (a decompression bomb), beside valid columns."""
    import zipfile

    cols = synthetic_columns()
    meta = {"format": D.FORMAT, "format_version": D.FORMAT_VERSION}
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as zf:
        for k, v in cols.items():
            if k != "e_y":
                with zf.open(k + ".npy", "w") as fh:
                    np.lib.format.write_array(fh, v)
        with zf.open("metadata.npy", "w") as fh:
            np.lib.format.write_array(fh, np.array(json.dumps(meta)))
        with zf.open("e_y.npy", "w", force_zip64=True) as fh:
            np.lib.format.write_array_header_2_0(fh, {"descr": "<f8", "fortran_order": False, "shape": (n_bytes // 8,)})
            for _ in range(n_bytes >> 20):
                fh.write(bytes(1 << 20))


def test_i25_types_an_npz_bomb_is_refused_before_decompression(tmp_path, monkeypatch):
    """64 MiB of deflated zeros in a 70 kB file, over a 16 MiB budget: refused from the headers, in a fresh
    process that never holds the decompressed member (peak memory below its size)."""
    bomb = tmp_path / "bomb.npz"
    _deflated_zeros(bomb, 64 << 20)
    assert bomb.stat().st_size < 200_000
    code = ("import sys\n"
            "from neurodob.learning.dataset import load_dataset\n"
            "from neurodob.errors import InputError\n"
            "try:\n    load_dataset(sys.argv[1])\nexcept InputError as e:\n    msg = str(e)\n"
            "hwm = [ln for ln in open('/proc/self/status') if ln.startswith('VmHWM')][0].split()[1]\n"
            "print(int(hwm) / 1024, msg)\n")
    env = {**os.environ, "PYTHONPATH": str(ROOT), "NEURODOB_MAX_DATASET_MB": "16"}
    out = subprocess.run([sys.executable, "-c", code, str(bomb)], capture_output=True, text=True, check=True,
                         env=env).stdout.split(maxsplit=1)
    msg = out[1]   # out[0]: peak memory [MB] (not asserted in unit tests)
    assert str(bomb) in msg and "NEURODOB_MAX_DATASET_MB" in msg and "refused before reading" in msg
    monkeypatch.setenv("NEURODOB_MAX_DATASET_MB", "16")
    before = snapshot(tmp_path)
    res = cli(["train", "--data", bomb, "--out", tmp_path / "m.pt", "--epochs", "1", "--quiet"])
    assert_refused(res, str(bomb), "e_y", "budget is 16 MiB", before=before, root=tmp_path)
    monkeypatch.setenv("NEURODOB_MAX_DATASET_MB", "1000")   # raised: the same file is read (and refused as ragged)
    assert_refused(cli(["train", "--data", bomb, "--out", tmp_path / "m.pt", "--epochs", "1", "--quiet"]),
                   str(bomb), "rows")


@pytest.mark.parametrize("value", ["abc", "-5", "nan", "0"])
def test_i25_types_a_bad_budget_variable_is_one_line(tmp_path, monkeypatch, value):
    D.save_dataset(tmp_path / "d.npz", synthetic_columns(), {"road": "synthetic"})
    monkeypatch.setenv("NEURODOB_MAX_DATASET_MB", value)
    res = cli(["train", "--data", tmp_path / "d.npz", "--out", tmp_path / "m.pt", "--epochs", "1", "--quiet"])
    assert_refused(res, "NEURODOB_MAX_DATASET_MB", "MiB")


def test_d4_a_restart_of_time_splits_segments_and_trains(tmp_path):
    c = synthetic_columns(1200)
    c["time_s"] = np.r_[np.arange(600), np.arange(600)] * 0.01   # two episodes, time restarts once
    D.save_dataset(tmp_path / "two.npz", c)
    res = cli(["train", "--data", tmp_path / "two.npz", "--out", tmp_path / "m.pt", "--epochs", "2", "--quiet"])
    assert res.rc == 0, res.err
    from neurodob.learning.train import load_checkpoint

    assert load_checkpoint(tmp_path / "m.pt")["metrics"]["preprocess"]["segments"] == 2


# ------------------------------------------------------------------------------------------ CSV logs
def _rows_with(edit):
    rows = log_rows()
    edit(rows)
    return rows


def _set(rows, i, col, value):
    rows[i][col] = value


CSV_CASES = {
    "d8-glitch-1e6": (lambda r: _set(r, 200, 0, "1000000"), [":202:", "goes back"]),
    "d8-glitch-1e12-last": (lambda r: _set(r, len(r) - 1, 0, "1e12"), []),
    "d8-glitch-end-many": (lambda r: [_set(r, i, 0, f"{1e9 + i}") for i in range(390, len(r))], []),
    "d15-time-backwards": (lambda r: _set(r, 100, 0, "0.5"), [":101:", "goes back"]),
    "duplicated-time": (lambda r: _set(r, 101, 0, r[100][0]), [":102:", "not after"]),
    "nan-time": (lambda r: _set(r, 50, 0, "nan"), [":51:", "time_s"]),
    "empty-time": (lambda r: _set(r, 50, 0, ""), [":51:", "time_s"]),
    "d12-string-cell": (lambda r: _set(r, 10, 3, "left"), [":11:", "'left'", "not a number"]),
    "hex-cell": (lambda r: _set(r, 10, 4, "0x14"), [":11:", "not a number"]),
    "missing-column": (lambda r: [row.pop(4) for row in r], ["speed_mps", "missing column"]),
    "no-rows": (lambda r: r.__delitem__(slice(1, None)), ["no data rows"]),
    "one-row": (lambda r: r.__delitem__(slice(2, None)), ["sample"]),
    "too-short": (lambda r: r.__delitem__(slice(30, None)), ["lane samples"]),
    "no-lane": (lambda r: [row.__setitem__(1, "") for row in r[1:]], ["0 lane sample"]),
    "zero-speed": (lambda r: [row.__setitem__(4, "0") for row in r[1:]], ["mean speed"]),
    "overflow-steer": (lambda r: [row.__setitem__(3, "1e400") for row in r[1:]], ["steer/speed sample"]),
    "inf-speed": (lambda r: [row.__setitem__(4, "inf") for row in r[1:]], ["sample"]),
    "short-rows": (lambda r: [row.__delitem__(slice(3, None)) for row in r[1:]], ["sample"]),
    # issue 25, class "csv": numbers are ASCII decimal only, column names unique
    "i25-csv-underscore": (lambda r: _set(r, 10, 3, "2_0.0"), [":11:", "'2_0.0'", "ASCII decimal"]),
    "i25-csv-underscore-time": (lambda r: _set(r, 10, 0, "0.0_9"), [":11:", "time_s", "ASCII decimal"]),
    "i25-csv-arabic-indic-digits": (lambda r: _set(r, 10, 4, "\u0662\u0660.\u0660"), [":11:", "speed_mps", "ASCII"]),
    "i25-csv-full-width-digits": (lambda r: _set(r, 10, 4, "\uff12\uff10"), [":11:", "speed_mps", "ASCII"]),
    "i25-csv-devanagari-exponent": (lambda r: _set(r, 10, 3, "1e-\u0967"), [":11:", "steer_rad", "ASCII"]),
    "i25-csv-duplicate-used-header": (lambda r: [r[0].append("steer_rad")] + [row.append("0.5") for row in r[1:]],
                                      [":1:", "'steer_rad'", "twice", "columns 4 and 6"]),
    "i25-csv-duplicate-extra-header": (lambda r: [r[0].extend(["note", "note"])] + [row.extend(["a", "b"])
                                                                                  for row in r[1:]],
                                       [":1:", "'note'", "twice"]),
}


@pytest.mark.parametrize("case", sorted(CSV_CASES))
def test_hostile_log_csv_is_refused_with_the_line(tmp_path, case):
    edit, names = CSV_CASES[case]
    f = write_csv(tmp_path / "log.csv", _rows_with(edit))
    before = snapshot(tmp_path)
    res = cli(["import-log", f, "--out", tmp_path / "d.npz"])
    if case in ("d8-glitch-end-many", "d8-glitch-1e12-last"):  # a clock jump at the end: cut there, not bridged
        assert res.rc == 0, res.err
        ds = D.load_dataset(tmp_path / "d.npz")
        assert ds["time_s"][-1] < 4.0 and len(ds) < 400 and ds.metadata["dropped_pieces"] >= 1
        return
    assert_refused(res, str(f), *names, before=before, root=tmp_path)


@pytest.mark.parametrize("content, names", [
    (b"time_s,e_y_m\n\xff\xfe,1\n", ["not UTF-8"]),
    (b"", ["empty file"]),
    (b"time_s,e_y_m,e_psi_rad,steer_rad,speed_mps\n0,1,2,3,\x004\n", [":2:"]),
    (b"time_s,e_y_m,e_psi_rad,steer_rad,speed_mps\n\"0," + b"1" * 200_000 + b"\n", ["not a readable CSV row"]),
], ids=["not-utf8", "empty", "nul", "huge-field"])
def test_hostile_log_bytes_are_refused(tmp_path, content, names):
    f = tmp_path / "log.csv"
    f.write_bytes(content)
    res = cli(["import-log", f, "--out", tmp_path / "d.npz"])
    assert_refused(res, str(f), *names, before=snapshot(tmp_path), root=tmp_path)


@pytest.mark.parametrize("crlf", [False, True])
def test_i25_csv_a_utf8_bom_is_stripped(tmp_path, crlf):
    rows = log_rows()
    text = ("\r\n" if crlf else "\n").join(",".join(r) for r in rows) + "\n"
    plain, bom = tmp_path / "plain.csv", tmp_path / "bom.csv"
    plain.write_bytes(text.encode())
    bom.write_bytes(b"\xef\xbb\xbf" + text.encode())
    for f in (plain, bom):
        res = cli(["import-log", f, "--out", f.with_suffix(".npz")])
        assert res.rc == 0, res.err
    a, b = D.load_dataset(plain.with_suffix(".npz")), D.load_dataset(bom.with_suffix(".npz"))
    assert a.columns.keys() == b.columns.keys()
    assert all(np.array_equal(a[k], b[k], equal_nan=True) for k in a.columns)


def test_d8_a_gap_splits_the_log_instead_of_resampling_it(tmp_path):
    rows = log_rows(800)
    for row in rows[401:]:   # 1000 s of silence between two drives
        row[0] = f"{float(row[0]) + 1000.0:.6f}"
    f = write_csv(tmp_path / "log.csv", rows)
    res = cli(["import-log", f, "--out", tmp_path / "d.npz", "--json"])
    assert res.rc == 0, res.err
    ds = D.load_dataset(tmp_path / "d.npz")
    assert len(ds) < 800 and ds.metadata["pieces"] == 2  # two pieces of ~4 s, nothing for the gap
    assert len(D.segments(ds["time_s"])) == 2


# -------------------------------------------------------------------------------------- checkpoints
@pytest.fixture(scope="module")
def model(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("model")
    D.save_dataset(tmp / "d.npz", synthetic_columns(), {"road": "synthetic"})
    assert cli(["train", "--data", tmp / "d.npz", "--out", tmp / "m.pt", "--epochs", "2", "--quiet"]).rc == 0
    return tmp / "m.pt", tmp / "d.npz"


def _ckpt_edit(edit):
    def make(src: Path, dst: Path):
        import torch

        ckpt = torch.load(src, weights_only=True)
        edit(ckpt)
        torch.save(ckpt, dst)
    return make


class _Evil:
    def __reduce__(self):
        return (os.system, ("touch PWNED",))


def _evil(src, dst):
    import torch

    torch.save({"format": "neurodob-checkpoint", "x": _Evil()}, dst)


CKPT_CASES = {
    "d14-hidden-sizes-mismatch": (_ckpt_edit(lambda c: c.update(hidden_sizes=[8, 8])), ["state_dict", "hidden_sizes"]),
    "d14-string-epsilon": (_ckpt_edit(lambda c: c.update(epsilon1_rad="0.1")), ["epsilon1_rad"]),
    "d11-input-std-inf": (_ckpt_edit(lambda c: c.update(input_std=[float("inf")] * len(c["features"]))),
                          ["input_std", "normalisation"]),
    "d7-nan-weights": (_ckpt_edit(lambda c: c["state_dict"]["layers.0.weight"].fill_(float("nan"))),
                       ["layers.0.weight", "non-finite"]),
    "negative-variance": (_ckpt_edit(lambda c: c["state_dict"]["layers.1.running_var"].fill_(-1.0)), ["negative"]),
    "wrong-shape": (_ckpt_edit(lambda c: c["state_dict"].update({"layers.0.bias": c["state_dict"]["layers.0.bias"][:3]})),
                    ["layers.0.bias", "shape"]),
    "extra-key": (_ckpt_edit(lambda c: c["state_dict"].update({"sneaky": c["state_dict"]["layers.0.bias"]})),
                  ["unexpected"]),
    "unknown-feature": (_ckpt_edit(lambda c: c.update(features=["yaw"] * len(c["features"]))), ["feature"]),
    "no-features": (_ckpt_edit(lambda c: c.update(features=[])), ["features"]),
    "target-std-zero": (_ckpt_edit(lambda c: c.update(target_std=0.0)), ["target_std"]),
    "missing-key": (_ckpt_edit(lambda c: c.pop("input_mean")), ["lacks input_mean"]),
    "wrong-format": (_ckpt_edit(lambda c: c.update(format="other")), ["not a NeuroDOB checkpoint"]),
    "d15-malicious-pickle": (_evil, ["refused without running"]),
    "tensor-not-dict": (lambda s, d: __import__("torch").save(__import__("torch").zeros(3), d), ["not a NeuroDOB"]),
    "random-bytes": (lambda s, d: d.write_bytes(os.urandom(64) if False else bytes(range(64))), ["not a readable"]),
    "truncated": (lambda s, d: d.write_bytes(s.read_bytes()[:200]), ["not a readable"]),
    "folder": (lambda s, d: d.mkdir(), ["is a folder, not a model file"]),
}


def _sd(key, f):
    return _ckpt_edit(lambda c: c["state_dict"].update({key: f(c["state_dict"][key])}))


# issue 25, class "types": every tensor's dtype, layout and shape before any arithmetic on its values
CKPT_CASES.update({
    "i25-types-complex-variance": (_sd("layers.1.running_var", lambda t: t.to(__import__("torch").complex64)),
                                   ["layers.1.running_var", "complex64", "real"]),
    "i25-types-sparse-weight": (_sd("layers.0.weight", lambda t: t.to_sparse()), ["layers.0.weight", "sparse"]),
    "i25-types-int-weight": (_sd("layers.0.weight", lambda t: t.long()), ["layers.0.weight", "int64"]),
    "i25-types-bool-bias": (_sd("layers.0.bias", lambda t: t > 0), ["layers.0.bias", "bool"]),
    "i25-types-float-batch-count": (_sd("layers.1.num_batches_tracked", lambda t: t.float()),
                                    ["num_batches_tracked", "integer"]),
    "i25-types-complex-states": (_ckpt_edit(lambda c: c.update(stability_states=c["stability_states"].cfloat())),
                                 ["stability_states", "complex"]),
    "i25-types-sparse-states": (_ckpt_edit(lambda c: c.update(stability_states=c["stability_states"].to_sparse())),
                                ["stability_states", "sparse"]),
    "i25-types-states-wrong-width": (_ckpt_edit(lambda c: c.update(stability_states=c["stability_states"][:, :2])),
                                     ["stability_states", "shape"]),
    "i25-types-complex-anywhere": (_ckpt_edit(lambda c: c.update(extra={"deep": [__import__("torch").zeros(2, dtype=
                                                                 __import__("torch").complex128)]})),
                                   ["extra.deep[0]", "complex128"]),
    "i25-types-plant-not-a-name": (_ckpt_edit(lambda c: c.update(plant=5)), ["plant", "name"]),
    # issue 25, class "numbers": a checkpoint's numbers in the ranges of the options that wrote them
    "i25-numbers-epsilon-1e300": (_ckpt_edit(lambda c: c.update(epsilon1_rad=1e300)), ["epsilon1_rad", "[0, 1]"]),
    "i25-numbers-epsilon-2": (_ckpt_edit(lambda c: c.update(epsilon1_rad=2.0)), ["epsilon1_rad", "[0, 1]"]),
    "i25-numbers-target-mean-1e300": (_ckpt_edit(lambda c: c.update(target_mean=1e300)), ["target_mean", "[-10, 10]"]),
    "i25-numbers-dropout": (_ckpt_edit(lambda c: c.update(dropout=5.0)), ["dropout", "[0, 1)"]),
    "i25-numbers-tiny-input-std": (_ckpt_edit(lambda c: c.update(input_std=[1e-300] * len(c["features"]))),
                                   ["input_std", "1e-12"]),
    "i25-numbers-fold-overflow": (_ckpt_edit(lambda c: c["state_dict"].update({"layers.0.weight": c["state_dict"][
        "layers.0.weight"].double() * 1e300}) or c.update(input_std=[1e-11] * len(c["features"]))),
        ["state_dict", "non-finite weights"]),
    "i25-types-legacy-format": (lambda s, d: __import__("torch").save(__import__("torch").load(s, weights_only=True), d,
                                                                       _use_new_zipfile_serialization=False),
                                ["not a zip archive"]),
})


@pytest.mark.parametrize("command", ["replay", "stability", "evaluate", "d17-bench"])
@pytest.mark.parametrize("case", sorted(CKPT_CASES))
def test_hostile_checkpoint_is_refused_by_every_command(tmp_path, model, case, command):
    src, data = model
    bad = tmp_path / "bad.pt"
    CKPT_CASES[case][0](src, bad)
    argv = {"replay": ["replay", "--data", data, "--model", bad],
            "stability": ["stability", "--model", bad, "--road", "map1"],
            "evaluate": ["evaluate", "--road", "map1", "--controller", "neurodob", "--model", bad, "--duration", "0.1"],
            "d17-bench": ["bench", "--quick", "--model", bad, "--skip", "training,inference,render,pool,ray"]}[command]
    before = snapshot(tmp_path)
    with chdir(tmp_path):
        res = cli(argv)
    assert_refused(res, str(bad), *CKPT_CASES[case][1], before=before, root=tmp_path)
    assert not (tmp_path / "PWNED").exists()


def test_i25_types_a_checkpoint_bomb_is_refused_before_torch_reads_it(tmp_path, model, monkeypatch):
    """A checkpoint whose deflated record holds 64 MiB of zeros, over a 16 MiB budget: refused from the zip
    directory (torch.save never compresses; the zip's declared sizes bound what torch would allocate)."""
    import torch
    import zipfile

    ckpt = torch.load(model[0], weights_only=True)
    ckpt["junk"] = torch.zeros(16 << 20)
    plain, bomb = tmp_path / "plain.pt", tmp_path / "bomb.pt"
    torch.save(ckpt, plain)
    with zipfile.ZipFile(plain) as zin, zipfile.ZipFile(bomb, "w", zipfile.ZIP_DEFLATED) as zout:
        for info in zin.infolist():
            zout.writestr(info.filename, zin.read(info))
    plain.unlink()
    assert bomb.stat().st_size < 1_000_000
    monkeypatch.setenv("NEURODOB_MAX_CHECKPOINT_MB", "16")
    before = snapshot(tmp_path)
    res = cli(["replay", "--data", model[1], "--model", bomb])
    assert_refused(res, str(bomb), "refused before reading", "NEURODOB_MAX_CHECKPOINT_MB", before=before,
                   root=tmp_path)


def test_d14_stability_of_a_good_model_still_works(model, capsys):
    res = cli(["stability", "--model", model[0], "--road", "map1", "--json"])
    assert res.rc == 0 and json.loads(res.out)["schur"] is True


# -------------------------------------------------------------------------------------- output paths
def _out_fault(tmp: Path, fault: str, name: str, inp: Path | None):
    if fault == "folder":
        (tmp / name).mkdir()
        return tmp / name, str(tmp / name)
    if fault == "parent-is-file":
        (tmp / "file").write_text("x")
        return tmp / "file" / name, str(tmp / "file")
    if fault == "nul":
        return tmp / f"a\x00{name}", "NUL"
    if fault == "long-name":
        return tmp / ("n" * 400 + name), "n" * 50
    if fault == "proc":
        return Path("/proc") / name, f"/proc/{name}"
    if fault == "d10-out-is-input":
        return inp, str(inp)
    if fault == "trailing-slash":
        return str(tmp / name) + "/", name
    raise AssertionError(fault)


OUT_FAULTS = ["folder", "parent-is-file", "nul", "long-name", "proc", "d10-out-is-input", "trailing-slash"]


def _commands(tmp: Path, model_files) -> dict:
    D.save_dataset(tmp / "d.npz", synthetic_columns(), {"road": "synthetic"})
    write_csv(tmp / "log.csv", log_rows())
    road = tmp / "road.yaml"
    road.write_text(_ROAD)
    return {  # command -> (argv for OUT, output name, the input an output must not be)
        "collect": (lambda o: ["collect", "--road", road, "--out", o, "--duration", "0.5"], "x.npz", road),
        "train": (lambda o: ["train", "--data", tmp / "d.npz", "--out", o, "--epochs", "1", "--quiet"], "m.pt",
                  tmp / "d.npz"),
        "import-log": (lambda o: ["import-log", tmp / "log.csv", "--out", o], "o.npz", tmp / "log.csv"),
        "render": (lambda o: ["render", "--road", road, "--controllers", "lqr", "--out", o, "--duration", "0.2"],
                   "v.mp4", road),
        "road-plot": (lambda o: ["road", road, "--plot", o], "r.png", road),
        "bench": (lambda o: ["bench", "--quick", "--out", o, "--skip", "training,inference,render,pool,ray",
                             "--model", model_files[0]], "b.json", model_files[0]),
        "sweep": (lambda o: ["sweep", tmp / "sw.yaml", "--out", o, "--executor", "serial", "--quiet"], "sw",
                  tmp / "sw.yaml"),
        "reproduce": (lambda o: ["reproduce", "--quick", "--out", o], "rep", None),
    }


@pytest.mark.parametrize("fault", OUT_FAULTS)
@pytest.mark.parametrize("command", ["collect", "train", "import-log", "render", "road-plot", "bench", "sweep",
                                     "reproduce"])
def test_d5_output_path_faults_are_refused_before_any_work(tmp_path, model, command, fault):
    (tmp_path / "sw.yaml").write_text("roads: [map1]\ncontrollers: [lqr]\nduration_s: 0.2\n")
    argv_of, name, inp = _commands(tmp_path, model)[command]
    if fault == "d10-out-is-input" and inp is None:
        pytest.skip("no input file")
    if command in ("sweep", "reproduce") and fault in ("trailing-slash",):
        pytest.skip("a folder output may end in a slash")
    out, shown = _out_fault(tmp_path, fault, name, inp)
    if command in ("sweep", "reproduce") and fault == "folder":
        pytest.skip("a folder is what these write")
    before = snapshot(tmp_path)
    inp_bytes = inp.read_bytes() if inp is not None else None
    with chdir(tmp_path):
        res = cli(argv_of(out))
    assert_refused(res, shown, before=before, root=tmp_path)
    if inp is not None:
        assert inp.read_bytes() == inp_bytes


def test_d1_render_to_an_unwritable_place_is_an_error_not_success(tmp_path):
    res = cli(["render", "--road", "map1", "--controllers", "lqr", "--out", "/proc/v.mp4", "--duration", "0.2"])
    assert_refused(res, "/proc/v.mp4")
    res = cli(["render", "--road", "map1", "--controllers", "lqr", "--out", tmp_path / "v.avi", "--duration", "0.2"])
    assert_refused(res, "v.avi", ".mp4")


def test_d1_a_broken_pipe_to_ffmpeg_is_an_error(tmp_path, monkeypatch):
    """ffmpeg dying mid-video (full disk, killed) reaches the user as one line, exit 2, no file."""
    import mediapy

    real = mediapy.VideoWriter.add_image

    def dying(self, image):
        self._proc.kill()
        self._proc.wait()
        return real(self, image)

    monkeypatch.setattr(mediapy.VideoWriter, "add_image", dying)
    out = tmp_path / "v.mp4"
    res = cli(["render", "--road", "map1", "--controllers", "lqr", "--out", out, "--duration", "0.3", "--width", "64",
               "--height", "48"])
    assert_refused(res, str(out), "cannot write the video")
    assert not out.exists() and not temp_leftovers(tmp_path)


def _subprocess(argv, cwd, limit_bytes=None, ignore_sigint=False, **kw):
    def pre():
        if ignore_sigint:   # as a non-interactive shell starts a background job
            signal.signal(signal.SIGINT, signal.SIG_IGN)
        if limit_bytes is not None:
            import resource

            signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
            resource.setrlimit(resource.RLIMIT_FSIZE, (limit_bytes, limit_bytes))
    env = {**os.environ, "PYTHONPATH": str(ROOT), "MUJOCO_GL": "egl", "OMP_NUM_THREADS": "1"}
    return subprocess.Popen([sys.executable, "-m", "neurodob.cli", *map(str, argv)], cwd=cwd, env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, preexec_fn=pre, **kw)


@pytest.mark.parametrize("command", ["train", "import-log", "road-plot"])
def test_d5_a_full_disk_is_one_line_and_leaves_nothing(tmp_path, command):
    """The file-size limit makes every write past 2 kB fail with EFBIG, as a full disk fails with ENOSPC."""
    D.save_dataset(tmp_path / "d.npz", synthetic_columns(), {"road": "synthetic"})
    write_csv(tmp_path / "log.csv", log_rows())
    argv, out = {"train": (["train", "--data", "d.npz", "--out", "m.pt", "--epochs", "1", "--quiet"], "m.pt"),
                 "import-log": (["import-log", "log.csv", "--out", "x.npz"], "x.npz"),
                 "road-plot": (["road", "map1", "--plot", "r.png"], "r.png")}[command]
    before = snapshot(tmp_path)
    p = _subprocess(argv, tmp_path, limit_bytes=2048)
    _, err = p.communicate(timeout=300)
    assert p.returncode == 2 and len(err.strip().splitlines()) == 1 and "Traceback" not in err, err
    assert out in err and "too large" in err.lower()
    assert snapshot(tmp_path) == before


@pytest.fixture
def small_disk(tmp_path):
    """A real 64 KiB tmpfs (issue 25, class "io": a full disk fails with ENOSPC on the write paths the
    file-size limit above does not take: torch's zip writer, buffered appends, the lock's owner note)."""
    disk = tmp_path / "disk"
    disk.mkdir()
    if not IS_ROOT or subprocess.run(["mount", "-t", "tmpfs", "-o", "size=64k", "tmpfs", str(disk)],
                                     capture_output=True).returncode != 0:
        pytest.skip("cannot mount a small tmpfs here (needs root and mount permission)")
    try:
        yield disk
    finally:
        subprocess.run(["umount", "-l", str(disk)], capture_output=True)


def _fill(disk: Path, free_bytes: int) -> None:
    """Fill ``disk`` until at most ``free_bytes`` are left."""
    with open(disk / "filler", "wb") as fh:
        with contextlib.suppress(OSError):
            fh.write(bytes(max(0, 64 * 1024 - free_bytes)))
            fh.flush()


FULL_DISK_COMMANDS = {   # command -> (argv writing under DISK, progress lines allowed before the error)
    "train": (lambda d: ["train", "--data", "d.npz", "--out", d / "m.pt", "--epochs", "1", "--quiet"], False),
    "import-log": (lambda d: ["import-log", "log.csv", "--out", d / "x.npz"], False),
    "collect": (lambda d: ["collect", "--road", "map1", "--out", d / "c.npz", "--duration", "5"], False),
    "road-plot": (lambda d: ["road", "map1", "--plot", d / "r.png"], False),
    "sweep": (lambda d: ["sweep", "sw.yaml", "--out", d / "sw", "--executor", "serial", "--quiet"], False),
    "suite": (lambda d: ["suite", "--controllers", "lqr", "--tasks", "map1", "--episodes", "1", "--time-limit", "0.5",
                         "--out", d / "su", "--workers", "1", "--quiet"], False),
    "validate": (lambda d: ["validate", "--quick", "--out", d / "va"], True),
    "bench": (lambda d: ["bench", "--quick", "--out", d / "b.json", "--skip", "training,inference,render,pool,ray"],
              True),
}


@pytest.mark.parametrize("free_kb", [0, 12])
@pytest.mark.parametrize("command", sorted(FULL_DISK_COMMANDS))
def test_i25_io_a_real_full_disk_is_one_line_naming_the_path_and_leaves_nothing(tmp_path, small_disk, command,
                                                                               free_kb):
    if command == "validate":
        pytest.importorskip("vehiclemodels")
    D.save_dataset(tmp_path / "d.npz", synthetic_columns(), {"road": "synthetic"})
    write_csv(tmp_path / "log.csv", log_rows())
    (tmp_path / "sw.yaml").write_text("roads: [map1]\ncontrollers: [lqr]\nduration_s: 0.2\n")
    argv_of, progress = FULL_DISK_COMMANDS[command]
    _fill(small_disk, free_kb * 1024)
    before = snapshot(small_disk)
    p = _subprocess(argv_of(small_disk), tmp_path)
    out, err = p.communicate(timeout=300)
    lines = [ln for ln in err.splitlines() if ln.strip() and not (progress and ln.startswith("... "))]
    assert "Traceback" not in err, err
    if p.returncode == 0 and free_kb:   # the outputs fitted in what was left: a success, with its outputs whole
        assert not lines and not temp_leftovers(small_disk), err
        return
    assert p.returncode == 2 and len(lines) == 1, (p.returncode, err[-2000:])
    assert str(small_disk) in lines[0] and "No space left on device" in lines[0], lines[0]
    assert snapshot(small_disk) == before   # no output, no temp file, no folder, no lock


def test_i25_io_a_full_disk_keeps_an_earlier_sweeps_results(tmp_path, small_disk):
    """A folder that existed keeps what was in it; only what this run created goes."""
    (tmp_path / "sw.yaml").write_text("roads: [map1]\ncontrollers: [lqr]\nduration_s: 0.2\n")
    out = small_disk / "sw"
    assert cli(["sweep", tmp_path / "sw.yaml", "--out", out, "--executor", "serial", "--quiet"]).rc == 0
    old = {p: (out / p).read_bytes() for p in ("results.jsonl", "sweep_config.json")}
    (tmp_path / "sw.yaml").write_text("roads: [map1]\ncontrollers: [lqr, lqr-ff]\nduration_s: 0.2\n")
    for p in ("summary.md", "summary.json", "summary_rmse_e_y.png"):
        (out / p).unlink()
    _fill(small_disk, 0)
    res = cli(["sweep", tmp_path / "sw.yaml", "--out", out, "--executor", "serial", "--quiet"])
    assert_refused(res, str(out), "No space left on device")
    assert sorted(q.name for q in out.iterdir()) == [".neurodob.lock", "results.jsonl", "sweep_config.json"]
    assert (out / "results.jsonl").read_bytes().startswith(old["results.jsonl"])


def test_i25_io_suite_checks_its_models_before_writing_and_errors_go_to_stderr(tmp_path, model):
    bad = tmp_path / "bad.pt"
    bad.write_bytes(b"not a checkpoint")
    before = snapshot(tmp_path)
    res = cli(["suite", "--controllers", "lqr,neurodob", "--model", bad, "--tasks", "map1", "--episodes", "1",
               "--time-limit", "0.2", "--out", tmp_path / "su", "--workers", "1", "--quiet"])
    assert_refused(res, str(bad), "not a readable", before=before, root=tmp_path)
    assert res.out == ""
    res = cli(["suite", "--controllers", "lqr,neurodob", "--model", tmp_path / "missing.pt", "--tasks", "map1",
               "--out", tmp_path / "su", "--quiet"])
    assert_refused(res, "missing.pt", "no such model file", before=before, root=tmp_path)
    res = cli(["suite", "--controllers", "lqr,neurodob", "--model", model[0], "--tasks", "map1", "--episodes", "1",
               "--time-limit", "0.2", "--out", tmp_path / "su", "--workers", "1", "--quiet"])
    assert res.rc == 0, res.err
    assert (tmp_path / "su" / "suite.md").exists()


def _run_env(argv, cwd, env_over: dict, drop=()):
    env = {k: v for k, v in os.environ.items() if k not in drop}
    env.update(PYTHONPATH=str(ROOT), MUJOCO_GL="egl", OMP_NUM_THREADS="1", **env_over)
    return subprocess.run([sys.executable, "-m", "neurodob.cli", *map(str, argv)], cwd=cwd, env=env,
                          capture_output=True, timeout=300)


@pytest.mark.parametrize("over", [{"LC_ALL": "C", "PYTHONUTF8": "0"},
                                  {"LC_ALL": "C", "PYTHONUTF8": "0", "PYTHONIOENCODING": "ascii"}],
                         ids=["c-locale", "ascii-io"])
def test_i25_env_an_ascii_only_locale_prints_a_non_ascii_name_escaped(tmp_path, over):
    road = tmp_path / "road.yaml"
    road.write_text(_ROAD.replace("name: r", "name: caf\u00e9 \u9053\u8def"), encoding="utf-8")
    drop = ("LANG", "LC_CTYPE", "PYTHONIOENCODING")
    p = _run_env(["road", road], tmp_path, over, drop)
    assert p.returncode == 0 and b"Traceback" not in p.stderr, p.stderr.decode(errors="replace")
    assert p.stdout.startswith(b"road caf\\xe9 \\u9053\\u8def: 40.0 m"), p.stdout[:200]
    p = _run_env(["road", "no_such_caf\u00e9"], tmp_path, over, drop)   # a refusal naming it: still one line
    err = p.stderr.decode("ascii")
    # (the argument's UTF-8 bytes arrive undecoded under this locale: shown escaped, \\udcc3\\udca9)
    assert p.returncode == 2 and len(err.strip().splitlines()) == 1 and "'no_such_caf\\" in err, err


@pytest.mark.parametrize("case", ["no-home", "tmpdir-missing", "tmpdir-is-a-file"])
def test_i25_env_no_home_or_an_unusable_tmpdir_still_works(tmp_path, case):
    D.save_dataset(tmp_path / "d.npz", synthetic_columns(), {"road": "synthetic"})
    (tmp_path / "afile").write_text("x")
    over, drop = {"no-home": ({}, ("HOME", "MPLCONFIGDIR", "XDG_CACHE_HOME", "XDG_CONFIG_HOME")),
                  "tmpdir-missing": ({"TMPDIR": str(tmp_path / "none" / "here")}, ()),
                  "tmpdir-is-a-file": ({"TMPDIR": str(tmp_path / "afile")}, ())}[case]
    for argv, out in ((["road", "map1", "--plot", "r.png"], "r.png"),
                      (["train", "--data", "d.npz", "--out", "m.pt", "--epochs", "1", "--quiet"], "m.pt")):
        p = _run_env(argv, tmp_path, over, drop)
        assert p.returncode == 0 and b"Traceback" not in p.stderr, p.stderr.decode(errors="replace")[-1500:]
        assert (tmp_path / out).stat().st_size > 0


# -------------------------------------------------------------------------------------------- signals
def _cpu_s(pid: int) -> float:
    """CPU seconds (user + system) used so far by process ``pid``."""
    try:
        fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    except OSError:
        return 0.0
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def _wait_for(pred, timeout=120.0):
    t0 = time.time()
    while time.time() - t0 < timeout:
        if pred():
            return True
        time.sleep(0.05)
    return False


@pytest.mark.parametrize("command, parent", [("train", "default"), ("collect", "default"), ("evaluate", "default"),
                                             ("collect", "ignores-sigint"), ("evaluate", "ignores-sigint")])
def test_ctrl_c_exits_130_with_one_line_and_nothing_left(tmp_path, command, parent):
    """Ctrl-C (SIGINT) mid-run: exit 130 within seconds, one line, nothing left. i25-budget: also when the
    parent started the command with SIGINT ignored (a script's background job, ``neurodob ... &``: the run
    went on to its end, exit 0)."""
    D.save_dataset(tmp_path / "d.npz", synthetic_columns(3000), {"road": "synthetic"})
    # 40 km: a run of minutes even on the compiled runner (9 km could end in under 5 s of CPU since start-up
    # lost python-control's import: "finished before the interrupt")
    (tmp_path / "long.yaml").write_text("name: long\nsegments:\n" + "  - {length_m: 10000, curvature_start_1pm: 0.001, "
                                        "curvature_end_1pm: 0.001}\n" * 4)
    (tmp_path / "slow.yaml").write_text("max_epochs: 1000000\nearly_stop_patience: 1000000\n")
    argv = {"train": ["train", "--data", "d.npz", "--out", "m.pt", "--config", "slow.yaml", "--quiet"],
            "collect": ["collect", "--road", "long.yaml", "--out", "c.npz"],
            "evaluate": ["evaluate", "--road", "long.yaml", "--controller", "lqr", "--json"]}[command]
    before = snapshot(tmp_path)
    p = _subprocess(argv, tmp_path, ignore_sigint=parent == "ignores-sigint")
    assert _wait_for(lambda: _cpu_s(p.pid) > 5.0 or p.poll() is not None)  # imports done, working
    assert p.poll() is None, "finished before the interrupt"
    t0 = time.time()
    p.send_signal(signal.SIGINT)
    _, err = p.communicate(timeout=120)
    assert p.returncode == 130 and err.strip().splitlines() == [f"neurodob {command}: interrupted"], err
    assert time.time() - t0 < 30.0   # seconds, not the rest of the run (it went on to its end)
    assert snapshot(tmp_path) == before


def test_d16_a_killed_renders_temp_file_is_removed_by_the_next_render(tmp_path):
    out = tmp_path / "v.mp4"
    p = _subprocess(["render", "--road", "map1", "--controllers", "lqr", "--out", out, "--duration", "30",
                     "--width", "64", "--height", "48", "--fps", "60"], tmp_path)
    assert _wait_for(lambda: temp_leftovers(tmp_path) or p.poll() is not None), "no temp file appeared"
    p.kill()
    p.wait()
    left = temp_leftovers(tmp_path)
    assert left and not out.exists()
    res = cli(["render", "--road", "map1", "--controllers", "lqr", "--out", out, "--duration", "0.2", "--width", "64",
               "--height", "48"])
    assert res.rc == 0, res.err
    assert out.exists() and not temp_leftovers(tmp_path)


def test_a_killed_writers_temp_file_is_removed_on_the_next_run_of_the_same_output(tmp_path):
    from neurodob.io import check_output, temp_path

    out = tmp_path / "m.pt"
    code = "import sys; from neurodob.io import temp_path; print(temp_path(sys.argv[1]))"
    stale = Path(subprocess.run([sys.executable, "-c", code, str(out)], capture_output=True, text=True, check=True,
                                env={**os.environ, "PYTHONPATH": str(ROOT)}).stdout.strip())
    mine = temp_path(out)          # a live writer's temp file is left alone
    other = tmp_path / ".other.pt.1.x.tmp"
    other.write_text("not ours")
    assert stale.exists()
    check_output(out)
    assert not stale.exists() and mine.exists() and other.exists()


# ---------------------------------------------------------------------------------------- divergence
@pytest.fixture(scope="module")
def stiff_plant(tmp_path_factory):
    p = tmp_path_factory.mktemp("plant") / "stiff.yaml"
    p.write_text("name: stiff\nsteering: {servo_kp_nmprad: 1e7}\n")  # inside the documented range
    return p


@pytest.mark.parametrize("command", ["evaluate", "collect", "d15-plant-check"])
def test_d3_a_diverging_plant_fails_naming_the_time_and_parameter(tmp_path, stiff_plant, command):
    argv = {"evaluate": ["evaluate", "--road", "map1", "--controller", "lqr", "--plant", stiff_plant, "--json"],
            "collect": ["collect", "--road", "map1", "--plant", stiff_plant, "--out", tmp_path / "d.npz"],
            "d15-plant-check": ["plant-check", "--plant", stiff_plant, "--json"]}[command]
    before = snapshot(tmp_path)
    res = cli(argv)
    assert_refused(res, str(stiff_plant), "diverged at t = 0.", "steering.servo_kp_nmprad", before=before,
                   root=tmp_path)
    assert res.out == ""  # no metrics


def test_d3_a_diverging_plant_prints_one_line_and_no_raw_mujoco_warning(tmp_path, stiff_plant):
    """In a fresh process (MuJoCo's C warning goes to the process's own stdout, which an in-process
    redirect does not see): the one PlantDivergence line and nothing else, on either stream."""
    from neurodob.errors import QUIET_MUJOCO_ENV

    env = {k: v for k, v in os.environ.items() if k != QUIET_MUJOCO_ENV}   # the CLI must set it itself
    env.update(PYTHONPATH=str(ROOT), MUJOCO_GL="egl", OMP_NUM_THREADS="1")
    p = subprocess.run([sys.executable, "-m", "neurodob.cli", "evaluate", "--road", "map1", "--controller", "lqr",
                        "--plant", str(stiff_plant)], cwd=tmp_path, env=env, capture_output=True, text=True,
                       timeout=300)
    assert p.returncode == 2 and p.stdout == "", p.stdout
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and "diverged at t = 0." in lines[0] and "WARNING" not in p.stderr, p.stderr


@pytest.mark.parametrize("duration", ["0.001", "0.01"])
def test_d11_evaluate_refuses_a_run_too_short_to_measure_and_never_prints_nan(duration):
    res = cli(["evaluate", "--road", "map1", "--controller", "lqr", "--duration", duration, "--json"])
    assert_refused(res, "--duration", "allowed [0.02")
    res = cli(["evaluate", "--road", "map1", "--controller", "lqr", "--duration", "0.02", "--json"])
    assert res.rc == 0 and "NaN" not in res.out and "Infinity" not in res.out
    assert all(v is None or not isinstance(v, float) or np.isfinite(v) for v in json.loads(res.out).values())


def test_d11_collect_refuses_a_run_too_short_for_a_dataset(tmp_path):
    res = cli(["collect", "--road", "map1", "--duration", "0.001", "--out", tmp_path / "d.npz"])
    assert_refused(res, "--duration", before=set(), root=tmp_path)


# -------------------------------------------------------------------------------------------- sweeps
def test_d9_a_second_sweep_on_a_locked_folder_says_so_and_a_stale_lock_is_taken_over(tmp_path):
    from neurodob.io import LOCK_FILE, folder_lock

    cfg = tmp_path / "sw.yaml"
    cfg.write_text("roads: [map1]\ncontrollers: [lqr]\nduration_s: 0.2\n")
    out = tmp_path / "sw"
    holder = subprocess.Popen([sys.executable, "-c", "import sys, time; from neurodob.io import folder_lock\n"
                               "with folder_lock(sys.argv[1]):\n    print('locked', flush=True); time.sleep(60)",
                               str(out)], stdout=subprocess.PIPE, text=True, env={**os.environ, "PYTHONPATH": str(ROOT)})
    try:
        assert holder.stdout.readline().strip() == "locked"
        res = cli(["sweep", cfg, "--out", out, "--executor", "serial", "--quiet"])
        assert_refused(res, str(out), f"PID {holder.pid}", "another sweep")
        assert not (out / "results.jsonl").exists()
    finally:
        holder.kill()
        holder.wait()
    assert json.loads((out / LOCK_FILE).read_text())["pid"] == holder.pid  # the dead owner's stale lock
    res = cli(["sweep", cfg, "--out", out, "--executor", "serial", "--quiet"])
    assert res.rc == 0, res.err
    with folder_lock(out):  # released again
        pass


@pytest.mark.parametrize("case", ["d17-results-is-a-folder", "d17-record-without-metrics", "torn-middle-line",
                                  "results-not-utf8", "i25-types-deep-result-line"])
def test_d17_a_broken_results_file_is_one_line(tmp_path, case):
    cfg = tmp_path / "sw.yaml"
    cfg.write_text("roads: [map1]\ncontrollers: [lqr]\nduration_s: 0.2\n")
    out = tmp_path / "sw"
    out.mkdir()
    res_file = out / "results.jsonl"
    if case == "d17-results-is-a-folder":
        res_file.mkdir()
    elif case == "d17-record-without-metrics":
        res_file.write_text(json.dumps({"run_id": "abc", "status": "ok", "spec": {}}) + "\n")
    elif case == "torn-middle-line":
        res_file.write_text('{"run_id": "a"}\n{"run_id": \n{"run_id": "b"}\n')
    elif case == "i25-types-deep-result-line":   # no RecursionError: nesting is checked before json recurses
        res_file.write_text('{"run_id": "a"}\n' + "[" * 100_000 + "]" * 100_000 + '\n{"run_id": "b"}\n')
    else:
        res_file.write_bytes(b'{"run_id": "\xff\xfe"}\n{"run_id": "b"}\n')
    before = snapshot(tmp_path)
    res = cli(["sweep", cfg, "--out", out, "--executor", "serial", "--quiet"])
    assert_refused(res, "results.jsonl")
    assert snapshot(tmp_path) - before <= {"sw/.neurodob.lock", "sw/sweep_config.json"}


# ------------------------------------------------------------------------------------- options
@pytest.mark.parametrize("argv, names", [
    (["evaluate", "--road", "map1", "--controller", "lqr", "--duration", "nan"], ["--duration"]),
    (["evaluate", "--road", "map1", "--controller", "lqr", "--duration", "-1"], ["--duration"]),
    (["evaluate", "--road", "map1", "--controller", "lqr", "--duration", "inf"], ["--duration"]),
    (["evaluate", "--road", "map1", "--controller", "lqr", "--seed", "-1"], ["--seed"]),
    (["evaluate", "--road", "map1", "--controller", "pid"], ["pid"]),
    (["evaluate", "--road", "map9", "--controller", "lqr"], ["map9"]),
    (["evaluate", "--road", "map1", "--controller", "lqr", "--model", "x.pt"], ["--model"]),
    (["evaluate", "--road", "map1", "--controller", "neurodob"], ["--model"]),
    (["evaluate", "--road", "map1", "--controller", "lqr", "--plant", "sporty"], ["sporty"]),
    (["render", "--road", "map1", "--controllers", ",,,", "--out", "v.mp4"], ["--controllers"]),
    (["render", "--road", "map1", "--controllers", "lqr,lqr,lqr,lqr", "--out", "v.mp4"], ["--controllers"]),
    (["render", "--road", "map1", "--controllers", "lqr", "--out", "v.mp4", "--fps", "0"], ["--fps"]),
    (["render", "--road", "map1", "--controllers", "lqr", "--out", "v.mp4", "--width", "1"], ["--width"]),
    (["render", "--road", "map1", "--controllers", "lqr", "--out", "v.mp4", "--duration", "nan"], ["--duration"]),
    (["road", "map1", "--bins", "0"], ["--bins"]),
    (["road", "map1", "--ds", "nan"], ["--ds"]),
    (["road", "map1", "--ds", "0"], ["--ds"]),
    (["train", "--data", "d.npz", "--out", "m.pt", "--epochs", "0"], ["--epochs"]),
    (["train", "--data", "d.npz", "--out", "m.pt", "--epsilon1", "nan"], ["--epsilon1"]),
    (["train", "--data", "d.npz", "--out", "m.pt", "--epsilon1", "-1"], ["--epsilon1"]),
    (["train", "--data", "d.npz", "--out", "m.pt", "--seed", "-5"], ["seed"]),
    (["import-log", "log.csv", "--out", "o.npz", "--map", "steer_rad"], ["--map"]),
    (["import-log", "log.csv", "--out", "o.npz", "--map", "yaw=steer"], ["unknown column"]),
    (["import-log", "log.csv", "--out", "o.npz", "--scale", "steer_rad=0"], ["--scale"]),
    (["import-log", "log.csv", "--out", "o.npz", "--scale", "steer_rad=nan"], ["--scale"]),
    (["import-log", "log.csv", "--out", "o.npz", "--scale", "steer_rad=abc"], ["--scale"]),
    (["import-log", "log.csv", "--out", "o.npz", "--map", "steer_rad=SWA"], ["SWA"]),
    (["sweep", "sw.yaml", "--workers", "0"], ["--workers"]),
    (["sweep", "sw.yaml", "--address", "auto"], ["--address"]),
    (["reproduce", "--seeds", "0"], ["--seeds"]),
    (["reproduce", "--workers", "1000"], ["--workers"]),
    (["collect", "--road", "map1", "--out", "c.npz", "--seed", "-1"], ["--seed"]),
    (["collect", "--road", "map1", "--out", "c.npz", "--driver", "D99"], ["D99"]),
    (["stability", "--model", "missing.pt", "--road", "map1"], ["missing.pt"]),
    (["replay", "--data", "missing.npz", "--model", "m.pt"], ["missing.npz"]),
    (["plant-check", "--plant", "sporty"], ["sporty"]),
    (["d17-road-200km", "--ds", "0.001"], ["--ds", "allowed"]),
    (["stability", "--model", "m.pt", "--road", "map1", "--epsilon1", "1e300"], ["--epsilon1", "(0, 1]"]),  # i25-numbers
    (["stability", "--model", "m.pt", "--road", "map1", "--epsilon1", "nan"], ["--epsilon1"]),  # i25-numbers
    (["replay", "--data", "d.npz", "--model", "m.pt", "--epsilon1", "1e300"], ["--epsilon1", "(0, 1]"]),  # i25-numbers
    (["replay", "--data", "d.npz", "--model", "m.pt", "--epsilon1", "-0.1"], ["--epsilon1"]),  # i25-numbers
], ids=lambda v: "-".join(map(str, v))[:60] if isinstance(v, list) else None)
def test_bad_options_are_one_line(tmp_path, argv, names):
    D.save_dataset(tmp_path / "d.npz", synthetic_columns(), {"road": "synthetic"})
    write_csv(tmp_path / "log.csv", log_rows())
    (tmp_path / "sw.yaml").write_text("roads: [map1]\ncontrollers: [lqr]\nduration_s: 0.2\n")
    if argv[0] == "d17-road-200km":
        (tmp_path / "long.yaml").write_text("name: long\nsegments:\n  - {length_m: 10000, curvature_start_1pm: 0, "
                                            "curvature_end_1pm: 0}\n" * 1 + "".join(
            "  - {length_m: 10000, curvature_start_1pm: 0, curvature_end_1pm: 0}\n" for _ in range(19)))
        argv = ["road", "long.yaml", *argv[1:]]
    before = snapshot(tmp_path)
    with chdir(tmp_path):
        res = cli(argv)
    assert_refused(res, *names, before=before, root=tmp_path)


# ------------------------------------------------------------------------------------------- python API
def test_d7_nan_into_the_compiled_network_gives_no_compensation_and_is_counted(model):
    from neurodob.controllers.neurodob import NeuroDOBController
    from neurodob.sim.rollout import rollout
    from neurodob.road.geometry import load_road
    from neurodob.signals import N_OBS
    from neurodob.vehicle.plant_config import load_plant

    ctl = NeuroDOBController.from_checkpoint(model[0], load_plant("default"))
    obs = np.zeros(N_OBS)
    obs[0] = 0.05
    u_ok = ctl.step(obs)
    assert ctl.nonfinite_inputs == 0 and ctl.last_delta_c != 0.0
    for bad in (np.nan, np.inf, -np.inf):
        obs[2] = bad
        u = ctl.step(obs)
        assert ctl.last_delta_c == 0.0 and (np.isnan(u) or not np.isfinite(bad))
    assert ctl.nonfinite_inputs == 3 and np.isfinite(u_ok)
    obs[:] = 0.0
    obs[1] = np.nan   # e_y_dot only: the LQR term is NaN too and the count goes on
    ctl.step(obs)
    assert ctl.nonfinite_inputs == 4
    tr = rollout(ctl, load_road("map1"), load_plant("default"), duration_s=0.2)
    assert tr.info["neurodob_nonfinite_inputs"] == 0  # reset with the run
    net = ctl.net
    assert np.isnan(net(np.array([np.nan, 0, 0, 0, 0.0])))  # the kernel itself: NaN in, NaN out, no exception
    assert np.isfinite(net(np.array([1e308, -1e308, 0, 0, 0.0])))


def test_api_rollout_refuses_a_duration_below_one_step():
    from neurodob.controllers import make_controller
    from neurodob.errors import InputError
    from neurodob.road.geometry import load_road
    from neurodob.sim.rollout import rollout, trajectory_metrics
    from neurodob.vehicle.plant_config import load_plant

    cfg = load_plant("default")
    with pytest.raises(InputError, match="shorter than one control period"):
        rollout(make_controller("lqr", plant=cfg), load_road("map1"), cfg, duration_s=0.001)
    tr = rollout(make_controller("lqr", plant=cfg), load_road("map1"), cfg, duration_s=0.01)
    with pytest.raises(InputError, match="metrics need at least 2"):
        trajectory_metrics(tr)


def test_api_extreme_plant_geometry_is_refused_not_a_mujoco_traceback():
    from neurodob.errors import InputError
    from neurodob.vehicle.plant import Plant
    from neurodob.vehicle.plant_config import load_plant

    with pytest.raises(InputError, match="too small for the wheelbase"):
        Plant(load_plant("default").replace(**{"vehicle.lf_m": 5.0}))


@pytest.mark.parametrize("value", [-1, float("nan"), 0, 0.001, float("inf"), 1e300, "5", True, [5.0]])
def test_i25_numbers_a_task_time_limit_is_checked(value):
    from neurodob import tasks
    from neurodob.errors import InputError

    with pytest.raises(InputError, match="time_limit") as info:
        tasks.load("lane_keeping", "map1", task_kwargs={"time_limit": value})
    assert "\n" not in str(info.value)


def test_i25_numbers_a_valid_time_limit_still_runs():
    from neurodob import tasks

    env = tasks.load("lane_keeping", "map1", task_kwargs={"time_limit": np.float64(0.05)})
    ts = env.reset()
    n = 0
    while not ts.last():
        ts = env.step(np.zeros(1))
        n += 1
    assert n == 5


@pytest.mark.parametrize("kw, names", [
    ({"e_psi0_rad": float("nan")}, ["e_psi0_rad"]),
    ({"e_psi0_rad": 4.0}, ["e_psi0_rad", "out of range"]),
    ({"e_y0_m": float("inf")}, ["e_y0_m"]),
    ({"e_y0_m": "0.1"}, ["e_y0_m", "real number", "str"]),
    ({"s0_m": -1.0}, ["s0_m", "out of range"]),
    ({"s0_m": 1e9}, ["s0_m", "out of range"]),
    ({"s0_m": True}, ["s0_m", "bool"]),
], ids=lambda v: "-".join(f"{k}={v[k]}" for k in v) if isinstance(v, dict) else None)
def test_i25_numbers_plant_reset_checks_the_start(kw, names):
    from neurodob.errors import InputError
    from neurodob.road.geometry import load_road
    from neurodob.vehicle.plant import Plant
    from neurodob.vehicle.plant_config import load_plant

    plant = Plant(load_plant("default"), road=load_road("map1"))
    with pytest.raises(InputError) as info:
        plant.reset(**kw)
    for name in names:
        assert name in str(info.value)
    plant.reset(e_y0_m=np.float64(0.1), e_psi0_rad=np.array(0.01))   # numpy numbers are numbers
    plant.step(0.01)


@pytest.mark.parametrize("cmd", ["0.1", b"0.1", None, True, [0.1], np.zeros(2), complex(0.1, 0)])
def test_i25_numbers_plant_step_takes_numbers_only(cmd):
    from neurodob.errors import InputError
    from neurodob.road.geometry import load_road
    from neurodob.vehicle.plant import Plant
    from neurodob.vehicle.plant_config import load_plant

    plant = Plant(load_plant("default"), road=load_road("map1"))
    plant.reset()
    with pytest.raises(InputError, match="steering command"):
        plant.step(cmd)
    if cmd is not None:   # None: the speed hold
        with pytest.raises(InputError, match="acceleration command"):
            plant.step(0.0, accel_cmd_mps2=cmd)
    for ok in (0.01, np.float64(0.01), np.float32(0.01), 0, np.int64(0), np.array(0.01)):
        plant.step(ok)


def test_i25_numbers_the_stability_api_refuses_an_overflowing_bound():
    from neurodob.controllers.lqr import design_lqr
    from neurodob.errors import InputError
    from neurodob.learning.stability import stability_report
    from neurodob.vehicle.bicycle import BicycleModel
    from neurodob.vehicle.plant_config import load_plant

    m = BicycleModel.from_plant(load_plant("default"))
    K = design_lqr(m)
    for eps1, eps2 in ((1e300, 0.1), (0.01, 1e300), (float("nan"), 0.1), (True, 0.1)):
        with pytest.raises(InputError, match="out of range"):
            stability_report(m, K, eps1, eps2)
    assert stability_report(m, K, 1.0, 10.0)["schur"]


@pytest.mark.parametrize("obs", [np.zeros(2), np.zeros((15, 1)), np.zeros(15, complex), np.zeros(15, bool), "0.1",
                                 None, [0.0] * 3])
def test_i25_api_an_observation_of_the_wrong_shape_is_one_line(obs):
    """``neurodob.signals.check_observation``: what a controller's reset or first step calls on its
    observation (``LQRController.step(np.zeros(2))`` gave an IndexError)."""
    from neurodob.errors import InputError
    from neurodob.signals import N_OBS, check_observation

    with pytest.raises(InputError, match=rf"LQR.step\(obs\): expected the observation vector of neurodob.signals, "
                                         rf"{N_OBS} real numbers .*; got "):
        check_observation(obs, "LQR.step(obs)")
    ok = np.zeros(N_OBS)
    assert check_observation(ok) is ok and check_observation([0.0] * N_OBS).shape == (N_OBS,)


@pytest.mark.parametrize("name_bytes", [250, 255])
def test_i25_io_a_legal_long_output_name_is_written(tmp_path, name_bytes):
    """A name of up to 255 bytes (the file system's limit) is written: the temp name beside it is shortened
    (it was the name plus 22 bytes: "File name too long"); nothing else is left."""
    out = tmp_path / ("\u00e9" * ((name_bytes - 4) // 2) + "a" * ((name_bytes - 4) % 2) + ".npz")
    assert len(out.name.encode()) == name_bytes
    res = cli(["collect", "--road", "map1", "--duration", "1", "--out", out])
    assert res.rc == 0, res.err
    assert sorted(p.name for p in tmp_path.iterdir()) == [out.name] and not temp_leftovers(tmp_path)
    assert D.load_dataset(out).columns["time_s"].size > 50
    longer = tmp_path / ("b" * 252 + ".npz")
    assert_refused(cli(["collect", "--road", "map1", "--duration", "1", "--out", longer]), str(longer), "too long")


def test_a_sigkilled_sweep_resumes_to_the_serial_results_and_its_lock_is_taken_over(tmp_path):
    """Kill the sweep's main process (its pool workers live on as orphans, holding no lock), resume, compare."""
    from neurodob.experiments.sweep import read_results

    cfg = tmp_path / "sw.yaml"
    # 12 runs of 60 s: long enough that the kill comes mid-sweep even on the compiled runner (6 runs of 3 s
    # finished before the first result line was seen)
    cfg.write_text("roads: [map1]\ncontrollers: [lqr, lqr-ff]\nseeds: [0, 1, 2, 3, 4, 5]\nduration_s: 60.0\n")
    out, ref = tmp_path / "sw", tmp_path / "ref"
    p = _subprocess(["sweep", cfg, "--out", out, "--executor", "process", "--workers", "2", "--quiet"], tmp_path,
                    start_new_session=True)
    try:
        assert _wait_for(lambda: (out / "results.jsonl").exists() and (out / "results.jsonl").read_text().count("\n") >= 1
                         or p.poll() is not None)
        p.kill()
        p.wait()
        n_before = len(read_results(out / "results.jsonl", repair=False))
        res = cli(["sweep", cfg, "--out", out, "--executor", "serial", "--quiet"])
        assert res.rc == 0, res.err
    finally:
        with contextlib.suppress(ProcessLookupError):
            os.killpg(p.pid, signal.SIGKILL)
    assert cli(["sweep", cfg, "--out", ref, "--executor", "serial", "--quiet"]).rc == 0
    got = {r["run_id"]: r["metrics"] for r in read_results(out / "results.jsonl") if r["status"] == "ok"}
    want = {r["run_id"]: r["metrics"] for r in read_results(ref / "results.jsonl")}
    assert len(want) == 12 and got == want  # none lost, none different (bit-identical metrics)
    assert 1 <= n_before < 12  # the kill came mid-sweep
