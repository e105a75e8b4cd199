"""README.md is the front door: at most 200 lines, its Python runs as written, its links and commands exist.

The Python blocks run in order in one namespace, in a fresh folder that is also on ``sys.path``; a block
whose first line is ``# NAME.py`` is a file the reader is asked to write, so it is written there under that
name and not run. The measured numbers live in docs/results.md (checked by tests/test_docs.py), not here.
"""
from __future__ import annotations

import re
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
README = ROOT / "README.md"
TEXT = README.read_text()
BLOCKS = re.findall(r"^```(\w+)\n(.*?)^```", TEXT, flags=re.S | re.M)
FILE_BLOCK = re.compile(r"# ([\w.]+\.py)\n")


def test_the_readme_is_a_front_door():
    assert len(TEXT.splitlines()) <= 200
    for heading in ("## Install", "## Quickstart", "## The two commands", "## Documentation"):
        assert heading in TEXT
    assert "make reproduce" in TEXT and "make test" in TEXT
    assert "neurodob.tasks.run_episode" in TEXT                      # 1. dm_control with a controller
    assert "neurodob render --road" in TEXT                          # 2. a side-by-side MP4
    assert "neurodob suite --controllers" in TEXT and ".py:Stanley" in TEXT   # 3. your controller on the suite
    assert (ROOT / "tasks" / "evaluate_on_suite.py").is_file() and "tasks/evaluate_on_suite.py" in TEXT


def test_install_is_from_the_clone_through_the_lock():
    assert "-c constraints.txt" in TEXT and '-e ".[test]"' in TEXT
    assert "pip install 'neurodob[" not in TEXT and 'pip install "neurodob[' not in TEXT


def test_every_link_exists():
    links = re.findall(r"\]\(([^)#]+)(?:#[^)]*)?\)", TEXT)
    assert links
    for link in links:
        assert (ROOT / link).exists(), link


def test_every_command_named_exists():
    from neurodob.cli import build_parser

    parser = build_parser()
    commands = set(next(a for a in parser._actions if a.dest == "command").choices)
    named = set(re.findall(r"^neurodob ([a-z][a-z-]*)", TEXT, flags=re.M))
    named |= {c.strip() for c in re.search(r"# and: (.*)", TEXT).group(1).split(",")}
    assert named and named <= commands, named - commands


def test_the_readme_python_runs(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    monkeypatch.syspath_prepend(str(tmp_path))
    namespace: dict = {"__name__": "__readme__"}
    files = []
    for lang, code in BLOCKS:
        if lang != "python":
            continue
        m = FILE_BLOCK.match(code)
        if m:
            (tmp_path / m.group(1)).write_text(code)
            files.append(m.group(1)[:-3])
        else:
            exec(compile(code, str(README), "exec"), namespace)
    assert files == ["my_controllers"]
    assert namespace["result"]["termination"] == "time_limit" and namespace["result"]["steps"] == 1000
    assert namespace["traj"].info["termination"] == "time_limit" and len(namespace["traj"]) == 1000
    assert len(capsys.readouterr().out.splitlines()) == 2
    # the plug-in file is what the suite command loads
    from neurodob.interfaces import Controller
    from neurodob.plugins import load_class

    cls = load_class("my_controllers.py:Stanley", Controller)
    sys.modules.pop("my_controllers", None)
    assert issubclass(cls, Controller)


def test_the_files_users_look_for_agree_on_the_version():
    """LICENSE is the Apache-2.0 text pyproject names; CITATION.cff, CHANGELOG.md, pyproject and the package
    say the same version."""
    import tomllib

    import yaml

    import neurodob

    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    assert project["license"] == "Apache-2.0" and project["version"] == neurodob.__version__
    assert "Apache License" in (ROOT / "LICENSE").read_text()[:200]
    cff = yaml.safe_load((ROOT / "CITATION.cff").read_text())
    assert cff["version"] == neurodob.__version__ and cff["license"] == "Apache-2.0"
    assert cff["preferred-citation"]["title"].startswith("NeuroDOB:")
    assert f"## [{neurodob.__version__}]" in (ROOT / "CHANGELOG.md").read_text()
