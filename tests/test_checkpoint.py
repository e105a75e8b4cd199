"""The typed checkpoint (neurodob.learning.train.Checkpoint): what train() writes is the schema, and
load_checkpoint refuses a truncated file, a missing required key or a key of the wrong type in one line that
names the file and the key."""
from __future__ import annotations

import sys
from pathlib import Path

import pytest
import torch

from neurodob.cli import main
from neurodob.errors import InputError
from neurodob.learning import dataset as D
from neurodob.learning import train as T

sys.path.insert(0, str(Path(__file__).parent))
from hostile import synthetic_columns  # noqa: E402

REQUIRED = sorted(T.Checkpoint.__required_keys__)
OPTIONAL = sorted(T.Checkpoint.__optional_keys__)


@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    p = tmp_path_factory.mktemp("data") / "d.npz"
    D.save_dataset(p, synthetic_columns(), {"road": "synthetic", "driver": "formula", "plant": "default", "seed": 0})
    return T.train([D.load_dataset(p)], T.TrainConfig(max_epochs=3, batch_size=128, val_gap_samples=5), seed=1,
                   progress=False)


@pytest.fixture(scope="module")
def good_file(trained, tmp_path_factory):
    return T.save_checkpoint(trained, tmp_path_factory.mktemp("model") / "m.pt")


def _refused(path) -> str:
    with pytest.raises(InputError) as ei:
        T.load_checkpoint(path)
    msg = str(ei.value)
    assert msg and "\n" not in msg and str(path) in msg, msg
    return msg


def test_train_writes_the_schema(trained):
    assert len(REQUIRED) == 10 and set(REQUIRED) | set(OPTIONAL) == set(T.CHECKPOINT_TYPES)
    assert set(REQUIRED) <= set(trained) <= set(T.CHECKPOINT_TYPES)
    for key, value in trained.items():
        assert T._conforms(value, T.CHECKPOINT_TYPES[key]), key
    # the written types, as the schema states them
    assert T._type_text(T.CHECKPOINT_TYPES["mirror_signs"]) == "list[float] | None"
    assert not T._conforms(True, float) and T._conforms(3, float) and not T._conforms(3.0, int)


def test_the_file_round_trips(trained, good_file):
    ck = T.load_checkpoint(good_file)
    assert ck["features"] == trained["features"] and ck["epsilon1_rad"] == trained["epsilon1_rad"]
    assert all(torch.equal(ck["state_dict"][k], v) for k, v in trained["state_dict"].items())


@pytest.mark.parametrize("keep", [0.0, 0.01, 0.5, 0.999])
def test_a_truncated_file_is_one_line_naming_the_file(good_file, tmp_path, keep):
    data = good_file.read_bytes()
    bad = tmp_path / "cut.pt"
    bad.write_bytes(data[: int(keep * len(data))])
    msg = _refused(bad)
    assert "not a readable NeuroDOB checkpoint" in msg or "empty" in msg


@pytest.mark.parametrize("key", REQUIRED)
def test_a_missing_required_key_is_named(trained, tmp_path, key):
    bad = tmp_path / "missing.pt"
    T.save_checkpoint({k: v for k, v in trained.items() if k != key}, bad)
    msg = _refused(bad)
    assert key.replace("_", " ") in msg.replace("_", " ")   # format: "format is not ..."; the rest: "lacks KEY"


def test_a_file_of_the_required_keys_alone_loads(trained, tmp_path):
    """Old files lack optional keys (they were added later): the ten required keys are a checkpoint."""
    p = tmp_path / "old.pt"
    T.save_checkpoint({k: trained[k] for k in REQUIRED}, p)
    assert set(T.load_checkpoint(p)) == set(REQUIRED)


_WRONG = ("x", 7, [["x"]], {"k": ["x"]})   # the first of these that the key's type refuses is written


@pytest.mark.parametrize("key", [k for k, h in T.CHECKPOINT_TYPES.items() if h is not T.Any])
def test_a_key_of_the_wrong_type_is_named(trained, tmp_path, key):
    wrong = next(v for v in _WRONG if not T._conforms(v, T.CHECKPOINT_TYPES[key]))
    bad = tmp_path / "wrong.pt"
    T.save_checkpoint({**trained, key: wrong}, bad)
    msg = _refused(bad)
    assert key in msg.replace("format version", "format_version"), msg


def test_the_schema_check_reaches_the_command_line_in_one_line(trained, tmp_path, capsys):
    bad = tmp_path / "bad.pt"
    T.save_checkpoint({**trained, "datasets": "x"}, bad)
    assert main(["stability", "--model", str(bad), "--road", "map1", "--duration", "1"]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "Traceback" not in err
    assert err.endswith(f"{bad}: datasets = 'x' is a str; the checkpoint schema (neurodob.learning.train.Checkpoint) "
                        "wants list[dict[str, Any]] | None")
