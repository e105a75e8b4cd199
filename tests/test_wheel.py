"""The wheel: ``python -m build`` makes one, and installed into a new venv it works without the clone.

The new venv gets the wheel alone (``--no-deps``); its dependencies are borrowed from the venv running the
tests through a ``.pth`` line (a plain path: the ``.pth`` files there, the editable neurodob among them, are
not processed), so ``neurodob`` can only come from the wheel. That takes seconds; ``make wheel`` installs the
wheel with all its dependencies through the lock into a venv of its own (minutes, about 2 GB).
"""
from __future__ import annotations

import os
import subprocess
import sys
import sysconfig
import venv
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent

pytestmark = pytest.mark.slow


def _run(cmd, cwd, **kw):
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "PYTHONHOME")}
    return subprocess.run(cmd, cwd=cwd, env=env, capture_output=True, text=True, timeout=600, **kw)


@pytest.fixture(scope="module")
def wheel(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("dist")
    # no isolation: the build backend (setuptools) is the locked one of this venv, no download
    res = _run([sys.executable, "-m", "build", "--wheel", "--no-isolation", "--skip-dependency-check",
                "--outdir", str(out), str(ROOT)], cwd=ROOT)
    assert res.returncode == 0, res.stdout[-2000:] + res.stderr[-2000:]
    (whl,) = out.glob("neurodob-*.whl")
    return whl


@pytest.fixture(scope="module")
def installed(wheel, tmp_path_factory) -> Path:
    env_dir = tmp_path_factory.mktemp("venv")
    venv.create(env_dir, with_pip=True)
    py = env_dir / "bin" / "python"
    site = Path(_run([str(py), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"], cwd=env_dir)
                .stdout.strip())
    (site / "borrowed_dependencies.pth").write_text(sysconfig.get_paths()["purelib"] + "\n")
    res = _run([str(py), "-m", "pip", "install", "--no-deps", "--no-index", "--quiet", str(wheel)], cwd=env_dir)
    assert res.returncode == 0, res.stderr[-2000:]
    return env_dir


def test_the_wheel_holds_the_package_and_its_data_only(wheel):
    import neurodob

    names = zipfile.ZipFile(wheel).namelist()
    tops = {n.split("/")[0] for n in names}
    assert tops == {"neurodob", f"neurodob-{neurodob.__version__}.dist-info"}, tops
    assert any(n.startswith("neurodob/data/roads/") for n in names)
    assert any(n.startswith("neurodob/assets/") for n in names)
    assert "neurodob/tasks/__init__.py" in names


def test_the_installed_wheel_runs_outside_the_clone(installed, tmp_path):
    py, cli = installed / "bin" / "python", installed / "bin" / "neurodob"
    res = _run([str(cli), "--help"], cwd=tmp_path)
    assert res.returncode == 0 and "evaluate" in res.stdout, res.stderr[-2000:]
    code = ("import neurodob, pathlib; neurodob.load_road; print(neurodob.__file__); "
            "print(neurodob.load_road('map1').length_m)")
    res = _run([str(py), "-c", code], cwd=tmp_path)
    assert res.returncode == 0, res.stderr[-2000:]
    where, length = res.stdout.split()
    assert Path(where).is_relative_to(installed) and float(length) > 100.0
    res = _run([str(py), "-c", "import tasks"], cwd=tmp_path)
    assert res.returncode != 0 and "No module named 'tasks'" in res.stderr


def test_the_dependencies_the_wheel_declares_are_the_locked_ones(installed, tmp_path):
    """Every Requires-Dist of the wheel (no extra) is met by the locked versions it runs on."""
    code = ("from importlib.metadata import requires, version\n"
            "from packaging.requirements import Requirement\n"
            "bad = []\n"
            "for r in map(Requirement, requires('neurodob')):\n"
            "    if r.marker is None and version(r.name) not in r.specifier:\n"
            "        bad.append(f'{r} but {version(r.name)}')\n"
            "print(bad)\n")
    res = _run([str(installed / "bin" / "python"), "-c", code], cwd=tmp_path)
    assert res.returncode == 0 and res.stdout.strip() == "[]", res.stdout + res.stderr[-2000:]
