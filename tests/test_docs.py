"""The docs site builds with warnings as errors, and the Python on its pages runs as written.

Each page's ```python blocks run in order in one namespace, in a fresh folder that is also on ``sys.path``;
a block with a title (```python title="my_controllers.py"``) is a file the page asks the reader to write, so
it is written there under that name instead of run. Shell blocks are not run.
"""
from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
DOCS = ROOT / "docs"
# the pages whose code is run: the architecture and closed-loop pages hold interface sketches, not examples
PAGES = ["index.md", "guide.md", "results.md", *sorted(str(p.relative_to(DOCS)) for p in (DOCS / "tutorials").glob("*.md"))]
BLOCK = re.compile(r"^```(\w+)(?: title=\"([^\"]+)\")?\n(.*?)^```", flags=re.S | re.M)


def blocks(page: str):
    """(language, title or None, code) of every fenced block of ``page``."""
    return [(lang, title, code) for lang, title, code in BLOCK.findall((DOCS / page).read_text())]


def test_the_docs_build_strictly(tmp_path):
    """`make docs`: mkdocs build --strict (every warning, broken links and anchors included, fails)."""
    env = {**os.environ, "NO_MKDOCS_2_WARNING": "1"}
    res = subprocess.run([sys.executable, "-m", "mkdocs", "build", "--strict", "--site-dir", str(tmp_path / "site")],
                         cwd=ROOT, capture_output=True, text=True, env=env, timeout=300)
    assert res.returncode == 0, res.stderr[-4000:]
    for page in ("index", "api", "results", "tutorials/dm_control"):
        assert (tmp_path / "site" / f"{page}.html").is_file()
    api = (tmp_path / "site" / "api.html").read_text()
    for name in ("rollout", "make_controller", "load_road", "Trajectory", "evaluate"):
        assert f'id="neurodob.' in api and name in api


def test_every_page_is_in_the_navigation():
    nav = (ROOT / "mkdocs.yml").read_text()
    for page in DOCS.rglob("*.md"):
        assert str(page.relative_to(DOCS)) in nav, page


COMMAND = re.compile(r"`(neurodob [a-z]|python tools/|make reproduce|python tasks/)")


def test_every_results_section_names_its_command():
    """docs/results.md: each section's numbers come with the command (or tool) that printed them."""
    sections = re.split(r"^## ", (DOCS / "results.md").read_text(), flags=re.M)[1:]
    assert len(sections) >= 8
    for section in sections:
        if re.search(r"\d", section):
            assert COMMAND.search(section), section.splitlines()[0]


@pytest.mark.parametrize("page", PAGES)
def test_the_python_on_the_page_runs(page, tmp_path, monkeypatch, capsys):
    code_blocks = [b for b in blocks(page) if b[0] == "python" or b[1]]
    if not code_blocks:
        pytest.skip(f"{page} has no code")
    monkeypatch.chdir(tmp_path)
    monkeypatch.syspath_prepend(str(tmp_path))
    namespace: dict = {"__name__": "__docs__"}
    for lang, title, code in code_blocks:
        if title:
            (tmp_path / title).write_text(code)
        else:
            exec(compile(code, str(DOCS / page), "exec"), namespace)
    for module in [t[:-3] for _, t, _ in code_blocks if t and t.endswith(".py")]:
        sys.modules.pop(module, None)   # the next page's file of the same name is another file
    out = capsys.readouterr().out
    if page == "guide.md":  # the lean runner drove the whole road and printed its metrics; 10 s of data at 100 Hz
        assert namespace["traj"].info["termination"] == "end_of_road" and "rmse_e_y_m" in out
        assert len(namespace["columns"]["e_y"]) == 1000
    if page == "tutorials/video.md":
        assert (tmp_path / "out" / "tutorial" / "cmp.mp4").stat().st_size > 0
    if page == "tutorials/driver_plugin.md":
        assert abs(namespace["traj"].e_y_m[-200:].mean() - 0.3) < 0.05   # the bias of my_driver.yaml


def test_the_api_reference_reads_the_docstrings_habits(monkeypatch):
    """docs/griffe_numpydoc.py: `name : description` parameter lines and Sphinx roles, as the site renders them."""
    monkeypatch.syspath_prepend(str(DOCS))
    from griffe_numpydoc import markdown

    src = ("Drive it (:func:`~neurodob.sim.rollout.rollout`, :class:`Road`)::\n\n    code\n\n"
           "Parameters\n----------\nroad : the :class:`~neurodob.road.geometry.Road`, or None\n"
           "    on open ground.\nseed : int\n\nReturns\n-------\nTrajectory : the run")
    assert markdown(src) == ("Drive it (`rollout`, `Road`):\n\n    code\n\n"
                             "Parameters\n----------\nroad\n    the `Road`, or None\n    on open ground.\nseed\n    int\n\n"
                             "Returns\n-------\nTrajectory : the run")



def test_the_observation_table_is_the_layout(monkeypatch):
    """docs/hooks.py writes the observation vector's table from neurodob/signals.py: every signal in order."""
    from neurodob import signals as S

    monkeypatch.syspath_prepend(str(DOCS))
    from hooks import MARKER, on_page_markdown

    assert MARKER in (DOCS / "api.md").read_text()
    rows = re.findall(r"^\| (\d+) \| `S\.(\w+)` \| `(\w+)` \| (.+) \|$", on_page_markdown(MARKER), flags=re.M)
    assert [r[2] for r in rows] == list(S.OBS_NAMES)
    assert all(getattr(S, const) == int(i) == S.OBS_INDEX[name] for i, const, name, _ in rows)
    assert rows[0][3] == "lateral error of the CG from the lane centre, left positive [m]"
