"""The GL backend: MUJOCO_GL chosen only where nothing else can work and never forced; ``neurodob render``
without a working backend fails in one line naming the fix, within 10 s, before simulating or writing."""
from __future__ import annotations

import ctypes.util
import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

from neurodob import gl
from neurodob.errors import InputError

ROOT = Path(__file__).resolve().parents[1]
RENDER = ["render", "--road", "map1", "--controllers", "lqr", "--duration", "0.2", "--fps", "5",
          "--width", "32", "--height", "32"]
# a Python start-up hook that makes a library unloadable: a machine without libEGL (or libOSMesa)
NO_LIBRARY_HOOK = '''import ctypes
_init = ctypes.CDLL.__init__
def _refuse(self, name, *args, **kwargs):
    if name and "{lib}" in str(name):
        raise OSError(f"{{name}}: cannot open shared object file: No such file or directory")
    _init(self, name, *args, **kwargs)
ctypes.CDLL.__init__ = _refuse
'''
NO_EGL_HOOK = NO_LIBRARY_HOOK.format(lib="EGL")
NO_OSMESA_HOOK = NO_LIBRARY_HOOK.format(lib="OSMesa")
HAS_OSMESA = ctypes.util.find_library("OSMesa") is not None


# ------------------------------------------------------------------------------------- the rule
@pytest.mark.parametrize("env, expected", [
    ({}, "egl"),                                        # headless, unset: EGL
    ({"DISPLAY": ":0"}, None),                          # a desktop: left unset (GLFW; viewers work)
    ({"WAYLAND_DISPLAY": "wayland-0"}, None),
    ({"DISPLAY": ""}, "egl"),                           # an empty DISPLAY is no display
    ({"MUJOCO_GL": "osmesa"}, "osmesa"),                # a user's choice is never changed
    ({"MUJOCO_GL": "glfw"}, "glfw"),
    ({"MUJOCO_GL": "bogus"}, "bogus"),
    ({"MUJOCO_GL": "egl", "DISPLAY": ":0"}, "egl"),
])
def test_egl_is_chosen_only_when_unset_and_no_display(env, expected):
    env = dict(env)
    assert gl.choose_backend(env) == expected
    assert env.get("MUJOCO_GL") == expected


def test_the_backend_names_mujoco_accepts_and_the_ones_it_refuses():
    for value, name in (("egl", "egl"), ("EGL", "egl"), ("osmesa", "osmesa"), ("glfw", "glfw"), ("glx", "glfw"),
                        ("", "glfw"), ("1", "glfw")):
        assert gl.backend_name({"MUJOCO_GL": value}) == name
    assert gl.backend_name({}) == "glfw"   # MuJoCo's default where nothing was chosen
    with pytest.raises(InputError, match=r"MUJOCO_GL='bogus' is not a rendering backend.*egl.*libegl1.*osmesa"):
        gl.backend_name({"MUJOCO_GL": "bogus"})
    with pytest.raises(InputError, match="turns rendering off"):
        gl.backend_name({"MUJOCO_GL": "off"})
    with pytest.raises(InputError, match=r"\\n"):          # a control character is shown, the message one line
        gl.backend_name({"MUJOCO_GL": "egl\nx"})


def test_glfw_without_a_display_is_refused_without_touching_gl():
    t0 = time.perf_counter()
    with pytest.raises(InputError, match="no display.*MUJOCO_GL=egl"):
        gl.check_backend({"MUJOCO_GL": "glfw"})
    assert time.perf_counter() - t0 < 1.0


def test_a_conflicting_pyopengl_platform_is_named():
    with pytest.raises(InputError, match="PYOPENGL_PLATFORM='osmesa'.*unset PYOPENGL_PLATFORM"):
        gl.check_backend({"MUJOCO_GL": "egl", "PYOPENGL_PLATFORM": "osmesa"})


def test_the_backend_of_the_tests_renders():
    assert os.environ.get("MUJOCO_GL") == "egl"   # conftest
    t0 = time.perf_counter()
    assert gl.check_backend() == "egl"
    assert time.perf_counter() - t0 < 10.0


# ------------------------------------------------------------------------- neurodob render, no backend
def _render(tmp_path, env_over: dict, hook: str | None = None):
    env = {k: v for k, v in os.environ.items() if k not in ("MUJOCO_GL", "DISPLAY", "WAYLAND_DISPLAY",
                                                            "PYOPENGL_PLATFORM")}
    env.update(PYTHONPATH=str(ROOT), OMP_NUM_THREADS="1", **env_over)
    if hook is not None:
        (tmp_path / "hook").mkdir()
        (tmp_path / "hook" / "sitecustomize.py").write_text(hook)
        env["PYTHONPATH"] = f"{tmp_path / 'hook'}{os.pathsep}{ROOT}"
    out = tmp_path / "sub" / "video.mp4"
    t0 = time.perf_counter()
    proc = subprocess.run([sys.executable, "-m", "neurodob.cli", *RENDER, "--out", str(out)], env=env,
                          capture_output=True, text=True, timeout=60, cwd=tmp_path)
    return proc, time.perf_counter() - t0, out


@pytest.mark.parametrize("case, env, hook, fix", [
    ("bogus", {"MUJOCO_GL": "bogus"}, None, r"egl \(headless: libegl1\), osmesa \(software: libosmesa6\)"),
    ("glfw-no-display", {"MUJOCO_GL": "glfw"}, None, "no display.*MUJOCO_GL=egl \\(libegl1\\)"),
    # a display is named (so MUJOCO_GL stays unset: GLFW, MuJoCo's default) but cannot be opened
    ("display-unreachable", {"DISPLAY": ":97"}, None, "MUJOCO_GL unset or empty: glfw.*GLFW: .*:97.*MUJOCO_GL=egl"),
    ("no-egl-library", {"MUJOCO_GL": "egl"}, NO_EGL_HOOK, "libEGL\\) was not found; install the Debian package libegl1"),
    ("osmesa-missing", {"MUJOCO_GL": "osmesa"}, NO_OSMESA_HOOK,    # hidden where libosmesa6 is installed
     "libOSMesa\\) was not found; install the Debian package libosmesa6"),
])
def test_render_without_a_working_backend_fails_in_one_line_before_simulating(tmp_path, case, env, hook, fix):
    proc, wall_s, out = _render(tmp_path, env, hook)
    err = proc.stderr.strip()
    assert proc.returncode == 2, (proc.stdout, err)
    assert "\n" not in err and "Traceback" not in err, err
    assert err.startswith("neurodob render: error: ")
    import re

    assert re.search(fix, err), err
    assert proc.stdout == ""                      # nothing simulated: no controller's summary line
    assert wall_s < 10.0
    assert not out.exists() and not out.parent.exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == (["hook"] if hook else [])


@pytest.mark.skipif(not HAS_OSMESA, reason="libOSMesa is not installed (Debian package libosmesa6)")
def test_osmesa_renders_where_its_library_is_installed(tmp_path):
    code = "from neurodob import gl; print(gl.check_backend())"
    env = {**os.environ, "MUJOCO_GL": "osmesa", "PYTHONPATH": str(ROOT)}
    env.pop("PYOPENGL_PLATFORM", None)
    proc = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0 and proc.stdout.strip() == "osmesa", proc.stderr
    assert proc.stderr == ""
    proc, _, out = _render(tmp_path, {"MUJOCO_GL": "osmesa"})   # the whole command, on OSMesa
    assert proc.returncode == 0 and proc.stderr == "", proc.stderr
    assert out.stat().st_size > 0 and "wrote" in proc.stdout


def test_a_renderer_made_without_the_check_is_one_line_too(tmp_path):
    """The library's own use (render_comparison, reproduce's video): no libEGL is one InputError line."""
    (tmp_path / "hook").mkdir()
    (tmp_path / "hook" / "sitecustomize.py").write_text(NO_EGL_HOOK)
    code = ("from neurodob.errors import InputError\n"
            "from neurodob.sim import render\n"
            "from neurodob.vehicle.plant import build_model\n"
            "from neurodob.vehicle.plant_config import load_plant\n"
            "try:\n"
            "    render.OffscreenRenderer(build_model(load_plant('default')), 32, 32)\n"
            "except InputError as exc:\n"
            "    print(exc)\n")
    env = {**os.environ, "MUJOCO_GL": "egl", "PYTHONPATH": f"{tmp_path / 'hook'}{os.pathsep}{ROOT}"}
    env.pop("PYOPENGL_PLATFORM", None)
    proc = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip() == ("cannot render (MUJOCO_GL=egl): the EGL library (libEGL) was not found; "
                                   f"{gl.FIXES['egl']}")


@pytest.mark.parametrize("display, expected", [(":0", "None"), ("", "egl")])
def test_the_renderer_and_the_cli_apply_the_rule_not_a_default(display, expected):
    code = ("import os, contextlib, io\n"
            "import neurodob.sim.render\n"
            "a = os.environ.get('MUJOCO_GL')\n"
            "os.environ.pop('MUJOCO_GL', None)\n"
            "from neurodob.cli import main\n"
            "with contextlib.redirect_stdout(io.StringIO()):\n"
            "    main([])\n"
            "print(a, os.environ.get('MUJOCO_GL'))\n")
    env = {k: v for k, v in os.environ.items() if k not in ("MUJOCO_GL", "DISPLAY", "WAYLAND_DISPLAY")}
    env.update(PYTHONPATH=str(ROOT), DISPLAY=display)
    proc = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.split() == [expected, expected]


def test_a_bad_mujoco_gl_is_one_line_for_every_command_not_a_traceback(tmp_path):
    """``import mujoco`` raises on a MUJOCO_GL it does not know; the CLI checks it first, for any command."""
    import os
    import subprocess
    import sys

    env = {**os.environ, "MUJOCO_GL": "bogus"}
    r = subprocess.run([sys.executable, "-m", "neurodob.cli", "evaluate", "--road", "map1", "--controller", "lqr",
                        "--duration", "1", "--json"], capture_output=True, text=True, env=env, cwd=tmp_path, timeout=120)
    assert r.returncode == 2 and "Traceback" not in r.stderr, r.stderr
    assert len(r.stderr.strip().splitlines()) == 1 and "MUJOCO_GL='bogus'" in r.stderr and "libegl1" in r.stderr
