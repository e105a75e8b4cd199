"""Offline learning from a log (neurodob.sim.offline, ``neurodob learn --log``): behaviour cloning with the
history inputs, every choice on the held-out end of the log."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from neurodob.cli import main
from neurodob.controllers.driver import load_driver
from neurodob.learning.dataset import Dataset, load_dataset, save_dataset
from neurodob.road.geometry import load_road
from neurodob.sim.collect import collect
from neurodob.vehicle.plant_config import load_plant

DELAYED = str(Path(__file__).with_name("plugin_drivers.py")) + ":DelayedLinear"


@pytest.fixture(scope="module")
def delayed_log(tmp_path_factory):
    """60 s of the pure-delay driver on map2, logged as a dataset (what a car would log)."""
    cfg = load_plant("default")
    cols, meta = collect(load_road("map2"), load_driver(DELAYED), cfg, 60.0, seed=0)
    path = tmp_path_factory.mktemp("log") / "delayed.npz"
    save_dataset(path, cols, meta)
    return path


def test_the_split_keeps_training_and_validation_apart_by_time(delayed_log):
    from neurodob.sim.offline import split_log

    ds = load_dataset(delayed_log)
    tr, va = split_log(ds, 0.3, 1.0)
    t, t_tr, t_va = ds["time_s"], tr["time_s"], va["time_s"]
    assert t_tr[-1] + 1.0 <= t_va[0] + 1e-9                      # the gap
    assert t_tr[-1] == pytest.approx(t[0] + 0.7 * (t[-1] - t[0]), abs=0.011)
    assert len(tr) + len(va) < len(ds) and set(tr.columns) == set(ds.columns)


def test_a_history_model_learned_from_a_log_reproduces_a_pure_delay_driver(delayed_log, tmp_path):
    """u[k] = -K x[k - 20] + ff kappa[k]: from the log alone, the validation (the log's held-out end) chooses
    the linear-history law, which fits the logged commands almost exactly; the linear law cannot. With the
    road given, the closed-loop check drives the road: closer to the log with history than without, but
    not exactly, because map2's last 30 % turns harder than its first 70 % and the bound epsilon1 (set
    on the training part) clips the correction there -- which the result reports."""
    from neurodob.sim.offline import learn_from_log

    cfg = load_plant("default")
    ck = learn_from_log([load_dataset(delayed_log)], cfg, tmp_path, recipes=("linear", "linear-history"), seed=0,
                        road=load_road("map2"))
    rec = ck["learn"]["recipes"]
    assert ck["learn"]["recipe"] == "linear-history" and ck["learn"]["history_inputs"]
    assert rec["linear-history"]["rmse_steer_rad"] < 1e-4
    assert rec["linear"]["rmse_steer_rad"] > 10 * rec["linear-history"]["rmse_steer_rad"]
    assert rec["linear-history"]["rmse_e_y_vs_log_m"] < rec["linear"]["rmse_e_y_vs_log_m"]
    assert 0.0 < rec["linear-history"]["validation_beyond_epsilon1_fraction"] < 0.5
    assert ck["learn"]["chosen_by"].startswith("rmse_e_y_vs_log_m")
    assert (tmp_path / "log_linear.pt").exists() and (tmp_path / "log_linear-history.pt").exists()


def test_learn_from_a_log_through_the_cli(delayed_log, tmp_path, capsys):
    out = tmp_path / "m.pt"
    assert main(["learn", "--log", str(delayed_log), "--recipe", "linear", "--recipe", "linear-history",
                 "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "open loop (no --road)" in text and "recipe linear-history" in text and "(chosen)" in text
    from neurodob.learning.train import load_checkpoint

    assert load_checkpoint(out)["learn"]["source"] == "log"


@pytest.mark.parametrize("extra, needle", [
    (["--driver", "D1"], "--driver: not with --log"),
    (["--rounds", "2"], "--rounds: not with --log"),
    (["--road", "map1", "--road", "map2"], "at most one road"),
    (["--validation-fraction", "0.99"], "--validation-fraction"),
    (["--recipe", "deep"], "unknown recipe"),
])
def test_bad_log_learning_inputs_give_one_line_and_write_nothing(delayed_log, tmp_path, capsys, extra, needle):
    out = tmp_path / "m.pt"
    assert main(["learn", "--log", str(delayed_log), *extra, "--out", str(out)]) != 0
    err = capsys.readouterr().err.strip()
    assert needle in err and len(err.splitlines()) == 1, err
    assert not out.exists() and not (tmp_path / "m.pt.rounds").exists()


def test_a_log_too_short_to_split_is_refused(tmp_path):
    from neurodob.errors import ConfigError
    from neurodob.sim.offline import split_log

    t = np.arange(300) * 0.01
    with pytest.raises(ConfigError, match="too few to split"):
        split_log(Dataset({"time_s": t, "e_y": 0 * t}, {}, "short.npz"), 0.3, 1.0)
