"""Names are resolved to objects once, at the edge (registry, commands, experiments, the dm_control task
factories); the library below takes ``PlantConfig``, ``Road`` and ``DriverConfig`` objects."""
from __future__ import annotations

import ast
import json
import sys
from pathlib import Path

import pytest

from neurodob.cli import main
from neurodob.road.geometry import load_road
from neurodob.vehicle.plant_config import load_plant

ROOT = Path(__file__).resolve().parent.parent
LOADERS = ("load_plant", "load_road", "load_driver")
# where a name may become an object: the loaders' own modules, the registry, the top floor, the task factories
EDGE = ("neurodob/vehicle/plant_config.py", "neurodob/road/geometry.py", "neurodob/controllers/driver.py",
        "neurodob/controllers/registry.py", "neurodob/experiments/", "neurodob/commands/", "neurodob/cli.py",
        "neurodob/tasks/", "tasks/",
        "neurodob/road/visual.py")  # road layer, owned by the road branch: takes what load_road takes


def _loader_calls(path: Path) -> list[str]:
    tree = ast.parse(path.read_text(), str(path))
    out = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Call):
            f = node.func
            name = f.id if isinstance(f, ast.Name) else (f.attr if isinstance(f, ast.Attribute) else None)
            if name in LOADERS:
                out.append(f"{path.relative_to(ROOT)}:{node.lineno} {name}")
    return out


def test_no_library_module_resolves_names():
    files = sorted((ROOT / "neurodob").rglob("*.py")) + sorted((ROOT / "tasks").rglob("*.py"))
    calls = [c for p in files if not str(p.relative_to(ROOT)).startswith(EDGE) for c in _loader_calls(p)]
    assert not calls, f"names resolved below the edge: {calls}"


def test_the_loader_scan_sees_a_call(tmp_path):
    src = ROOT / "tests" / "_tmp_scan_probe.py"
    try:
        src.write_text("from neurodob.vehicle import plant_config as pc\ndef f():\n    return pc.load_plant('x')\n")
        assert _loader_calls(src) == ["tests/_tmp_scan_probe.py:3 load_plant"]
    finally:
        src.unlink()


@pytest.fixture
def count_loads(monkeypatch):
    """Wrap every project module's reference to the loaders with counters: ``counts[loader]`` counts the
    calls that resolve a name or path (the argument is not yet the object), ``counts["entered:load_plant"]``
    every call of ``load_plant``."""
    counts = {n: 0 for n in LOADERS}
    counts["entered:load_plant"] = 0
    originals = {}
    import neurodob.controllers.driver as drv_mod
    import neurodob.road.geometry as road_mod
    import neurodob.vehicle.plant_config as plant_mod

    for name, mod in (("load_plant", plant_mod), ("load_road", road_mod), ("load_driver", drv_mod)):
        originals[name] = getattr(mod, name)

    from neurodob.controllers.driver import DriverConfig
    from neurodob.road.geometry import Road
    from neurodob.vehicle.plant_config import PlantConfig

    made = {"load_plant": PlantConfig, "load_road": Road, "load_driver": DriverConfig}

    def wrap(name):
        orig = originals[name]

        def counted(spec=None, *a, **k):
            counts[name] += not isinstance(spec, made[name])
            if name == "load_plant":
                counts["entered:load_plant"] += 1
            return orig(spec, *a, **k)
        return counted

    wrapped = {n: wrap(n) for n in LOADERS}
    for mname, mod in list(sys.modules.items()):
        if not (mname == "neurodob" or mname.startswith(("neurodob.", "tasks"))):
            continue
        for n in LOADERS:
            if getattr(mod, n, None) is originals[n]:
                monkeypatch.setattr(mod, n, wrapped[n])
    return counts


def test_evaluate_resolves_plant_road_and_driver_once(count_loads, capsys):
    import neurodob.commands.evaluate  # noqa: F401 - imported before the counters are installed elsewhere
    rc = main(["evaluate", "--road", "straight", "--controller", "lqr-ff", "--driver", "D1",
               "--duration", "0.2", "--json"])
    assert rc == 0 and json.loads(capsys.readouterr().out)["driver"] == "D1"
    assert count_loads == {"load_plant": 1, "load_road": 1, "load_driver": 1, "entered:load_plant": 1}


def test_collect_resolves_plant_road_and_driver_once(count_loads, tmp_path, capsys):
    rc = main(["collect", "--road", "straight", "--driver", "D0", "--duration", "0.2",
               "--out", str(tmp_path / "d.npz")])
    assert rc == 0 and (tmp_path / "d.npz").is_file()
    assert count_loads == {"load_plant": 1, "load_road": 1, "load_driver": 1, "entered:load_plant": 1}


def test_library_functions_refuse_names_with_a_hint():
    from neurodob.controllers import load_driver, make_controller
    from neurodob.sim.collect import collect
    from neurodob.sim.rollout import rollout
    from neurodob.vehicle.plant import Plant, build_model

    cfg = load_plant("default")
    with pytest.raises(TypeError, match=r"Plant\(cfg\): expected PlantConfig, got str 'default'.*load_plant"):
        Plant("default")
    with pytest.raises(TypeError, match=r"Plant\(road\).*load_road"):
        Plant(cfg, "map1")
    with pytest.raises(TypeError, match=r"build_spec\(cfg\)"):
        build_model("nominal")
    with pytest.raises(TypeError, match=r"rollout\(plant\)"):
        rollout(make_controller("lqr", plant=cfg), road=load_road("straight"), plant="default")
    with pytest.raises(TypeError, match=r"rollout\(road\)"):
        rollout(make_controller("lqr", plant=cfg), road="straight", plant=cfg)
    with pytest.raises(TypeError, match=r"collect\(driver\).*load_driver"):
        collect(load_road("straight"), "D0", cfg)
    assert collect(load_road("straight"), load_driver("D0"), cfg, duration_s=0.1)[1]["driver"] == "D0"


@pytest.mark.parametrize("duration", [float("inf"), float("nan"), -1.0, 0.0, 1e9, "5", True],
                         ids=["inf", "nan", "negative", "zero", "huge", "text", "bool"])
def test_rollout_refuses_a_duration_out_of_range_in_one_line(duration):
    from neurodob.controllers import make_controller
    from neurodob.errors import InputError
    from neurodob.road.geometry import load_road
    from neurodob.sim.rollout import rollout
    from neurodob.vehicle.plant_config import load_plant

    cfg = load_plant("default")
    with pytest.raises(InputError, match=r"rollout\(duration_s\) = .* out of range; allowed \(0, 100000\] s"):
        rollout(make_controller("lqr", plant=cfg), road=load_road("map2"), plant=cfg, duration_s=duration)
