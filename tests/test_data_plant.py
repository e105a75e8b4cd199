"""No silent fallback to the default plant (issue 24 item 11): the plant that training data or a checkpoint
record is loaded, or refused in one line naming the file and the field; the default only where nothing is
recorded. (One file's plant through ``neurodob stability``: tests/test_commands_plugins_sensors.py.)"""
from __future__ import annotations

import sys
from pathlib import Path

import pytest

from neurodob.cli import main
from neurodob.commands.common import data_plant, datasets_plant
from neurodob.config import to_dict
from neurodob.errors import ConfigError
from neurodob.learning import dataset as D
from neurodob.vehicle.plant_config import load_plant

sys.path.insert(0, str(Path(__file__).parent))
from hostile import synthetic_columns  # noqa: E402


def _data(tmp_path, name, **meta):
    p = tmp_path / f"{name}.npz"
    D.save_dataset(p, synthetic_columns(), {"road": "synthetic", "driver": "formula", "seed": 0, **meta})
    return D.load_dataset(p)


def test_the_recorded_plant_is_loaded_and_the_default_only_where_none_is(tmp_path):
    realistic = load_plant("realistic")
    assert realistic != load_plant("default")
    assert datasets_plant([_data(tmp_path, "a", plant="realistic"), _data(tmp_path, "b", plant="realistic")]) == realistic
    by_config = _data(tmp_path, "c", plant="renamed", plant_config=to_dict(realistic))
    assert datasets_plant([by_config, _data(tmp_path, "d", plant="realistic")]) == realistic   # the config counts
    assert datasets_plant([_data(tmp_path, "e"), _data(tmp_path, "f", plant="realistic")]) == realistic
    assert datasets_plant([_data(tmp_path, "g"), _data(tmp_path, "h")]) == load_plant("default")


def test_a_plant_that_does_not_load_is_one_line_naming_the_file(tmp_path):
    good, bad = _data(tmp_path, "good", plant="default"), _data(tmp_path, "bad", plant="no_such_plant")
    with pytest.raises(ConfigError) as ei:
        datasets_plant([good, bad])
    msg = str(ei.value)
    assert "\n" not in msg and msg.startswith(f"{bad.path}: plant = 'no_such_plant'") and "--plant" not in msg
    bad_cfg = _data(tmp_path, "bad_cfg", plant="x", plant_config={"vehicle": {"mass_kg": -5}})
    with pytest.raises(ConfigError, match=r"bad_cfg\.npz: plant_config: vehicle\.mass_kg = -5\.0 is out of range"):
        datasets_plant([bad_cfg])
    with pytest.raises(ConfigError, match=r"m\.pt: plant = 'no_such_plant'.*\(give --plant P to choose one\)$"):
        data_plant({"plant": "no_such_plant"}, source="m.pt")   # a command with --plant names it


def test_datasets_of_two_plants_are_refused_not_trained_on_the_default(tmp_path):
    a, b = _data(tmp_path, "a", plant="default"), _data(tmp_path, "b", plant="realistic")
    with pytest.raises(ConfigError) as ei:
        datasets_plant([a, b])
    msg = str(ei.value)
    assert "\n" not in msg and msg.startswith(f"{b.path}: plant: was collected on plant 'realistic', {a.path} on "
                                              "'default'")


def test_neurodob_train_names_the_dataset_whose_plant_does_not_load(tmp_path, capsys):
    bad = _data(tmp_path, "bad", plant="no_such_plant")
    assert main(["train", "--data", str(bad.path), "--out", str(tmp_path / "m.pt"), "--epochs", "1", "--quiet"]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and f"{bad.path}: plant = 'no_such_plant'" in err and "--plant" not in err
    assert not (tmp_path / "m.pt").exists()
