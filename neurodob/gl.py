"""The OpenGL backend MuJoCo renders with (``MUJOCO_GL``): chosen only where nothing else can work,
never forced, and checked before any work that needs it.

* :func:`choose_backend` -- the one rule every entry point applies before MuJoCo is imported: set
  ``MUJOCO_GL=egl`` when ``MUJOCO_GL`` is unset and no display is present (neither ``DISPLAY`` nor
  ``WAYLAND_DISPLAY``). A value the user set is never changed, and on a desktop the variable stays
  unset, so ``dm_control.viewer`` and ``mujoco.viewer`` open their windows there.
* :func:`backend_name` -- the backend a renderer will use (``egl``, ``osmesa`` or ``glfw``; unset
  means ``glfw``, MuJoCo's own default), or one :class:`~neurodob.errors.InputError` line for a
  value MuJoCo does not accept (``MUJOCO_GL=bogus`` would otherwise make ``import mujoco`` itself fail).
* :func:`check_backend` -- creates a tiny GL context and a MuJoCo render context on a one-geom model
  and draws one frame, in well under a second; a backend that cannot render (no ``libEGL``, no
  ``libOSMesa``, no display for GLFW, a conflicting ``PYOPENGL_PLATFORM``) is one ``InputError`` line
  that names the Debian package or setting that fixes it.
* :func:`context_class` -- the ``GLContext`` class of a backend (``mujoco.egl``, ``mujoco.osmesa``,
  ``mujoco.glfw``), imported on demand so that it works even when ``mujoco`` was imported earlier.

Base layer: the standard library and :mod:`neurodob.errors` at import; MuJoCo only inside
:func:`check_backend` and :func:`context_class`.
"""
from __future__ import annotations

import os
import sys
from typing import Mapping, MutableMapping

from neurodob.errors import InputError, one_line

__all__ = ["BACKENDS", "FIXES", "has_display", "choose_backend", "backend_name", "check_backend", "context_class",
           "backend_error"]

BACKENDS = ("egl", "osmesa", "glfw")
DISPLAY_VARIABLES = ("DISPLAY", "WAYLAND_DISPLAY")
# MUJOCO_GL values MuJoCo's bindings accept on Linux, and the backend each one means
_ALIASES = {"egl": "egl", "osmesa": "osmesa", "glfw": "glfw", "glx": "glfw", "": "glfw",
            "enable": "glfw", "enabled": "glfw", "on": "glfw", "true": "glfw", "1": "glfw"}
_DISABLED = ("disable", "disabled", "off", "false", "0")
# what makes each backend work on Debian / Ubuntu
FIXES = {
    "egl": "install the Debian package libegl1 (with libgl1-mesa-dri for CPU rendering), "
           "or use MUJOCO_GL=osmesa (libosmesa6)",
    "osmesa": "install the Debian package libosmesa6, or use MUJOCO_GL=egl (libegl1)",
    "glfw": "run it on a display (DISPLAY or WAYLAND_DISPLAY set; libglfw3 and libgl1 installed), "
            "or render headless with MUJOCO_GL=egl (libegl1)",
}


def has_display(environ: Mapping[str, str] | None = None) -> bool:
    """Whether a window system is reachable: ``DISPLAY`` or ``WAYLAND_DISPLAY`` is set and not empty."""
    env = os.environ if environ is None else environ
    return any(env.get(v) for v in DISPLAY_VARIABLES)


def choose_backend(environ: MutableMapping[str, str] | None = None) -> str | None:
    """Set ``MUJOCO_GL=egl`` in ``environ`` (default ``os.environ``) when it is unset and no display is
    present; never change a value that is set. Call before MuJoCo is imported. Returns ``MUJOCO_GL``
    afterwards (None: unset, MuJoCo's default GLFW on this desktop)."""
    env = os.environ if environ is None else environ
    if "MUJOCO_GL" not in env and not has_display(env):
        env["MUJOCO_GL"] = "egl"
    return env.get("MUJOCO_GL")


def backend_name(environ: Mapping[str, str] | None = None) -> str:
    """The backend a renderer uses under ``environ``'s ``MUJOCO_GL``: ``egl``, ``osmesa`` or ``glfw``.

    Unset or empty means ``glfw`` (MuJoCo's default). A value MuJoCo refuses, or one that turns rendering
    off (``off``, ``0``, ...), is an :class:`InputError` saying which values work."""
    env = os.environ if environ is None else environ
    raw = env.get("MUJOCO_GL", "")
    value = raw.strip().lower()
    if value in _ALIASES:
        return _ALIASES[value]
    allowed = "egl (headless: libegl1), osmesa (software: libosmesa6) or glfw (on a display)"
    if value in _DISABLED:
        raise InputError(f"MUJOCO_GL={one_line(raw)!r} turns rendering off; set it to {allowed}, or unset it")
    raise InputError(f"MUJOCO_GL={one_line(raw)!r} is not a rendering backend; set it to {allowed}, or unset it")


def context_class(backend: str):
    """The ``GLContext`` class of ``backend`` (``egl``, ``osmesa`` or ``glfw``), imported now."""
    if backend == "egl":
        from mujoco.egl import GLContext
    elif backend == "osmesa":
        from mujoco.osmesa import GLContext
    elif backend == "glfw":
        from mujoco.glfw import GLContext
    else:
        raise InputError(f"rendering backend {backend!r}: use one of {', '.join(BACKENDS)}")
    return GLContext


_PROBE_XML = """<mujoco><visual><global offwidth="16" offheight="16"/><quality offsamples="0"/></visual>
<worldbody><light pos="0 0 3"/><geom type="box" size="0.5 0.5 0.5" rgba="0.8 0.2 0.2 1"/>
<camera name="probe" pos="0 -3 1" xyaxes="1 0 0 0 0.3 1"/></worldbody></mujoco>"""


def check_backend(environ: Mapping[str, str] | None = None) -> str:
    """Prove that rendering works before any simulation: a 16x16 GL context, a MuJoCo render context on a
    one-box model, one frame drawn and read back (about 0.1-0.5 s with EGL on a CPU).

    Returns the backend's name. Raises :class:`InputError`, one line naming the backend, the cause and the fix
    (:data:`FIXES`: the Debian package to install, or the display GLFW needs), when it cannot render.
    ``environ`` defaults to ``os.environ`` and must be the environment MuJoCo is (or will be) imported with.
    """
    env = os.environ if environ is None else environ
    backend = backend_name(env)
    where = f"MUJOCO_GL={env['MUJOCO_GL']}" if env.get("MUJOCO_GL") else "MUJOCO_GL unset or empty: glfw"
    if backend == "glfw" and not has_display(env):
        raise InputError(f"cannot render ({where}): no display (DISPLAY and WAYLAND_DISPLAY are unset); "
                         f"{FIXES['glfw']}")
    platform = env.get("PYOPENGL_PLATFORM", "").strip().lower()
    wanted = {"egl": "egl", "osmesa": "osmesa"}.get(backend)
    if wanted and platform and platform != wanted:
        raise InputError(f"cannot render ({where}): PYOPENGL_PLATFORM={platform!r} asks PyOpenGL for another "
                         f"platform; unset PYOPENGL_PLATFORM or set it to {wanted!r}")
    cause = _probe(backend)
    if cause is not None:
        raise InputError(f"cannot render ({where}): {cause}; {FIXES[backend]}")
    return backend


def backend_error(exc: BaseException, environ: Mapping[str, str] | None = None) -> InputError:
    """The one-line :class:`InputError` (cause and fix) for ``exc``, raised while a renderer of the current
    backend was being made: for renderers made without :func:`check_backend` first (the library's own use)."""
    env = os.environ if environ is None else environ
    backend = backend_name(env)
    where = f"MUJOCO_GL={env['MUJOCO_GL']}" if env.get("MUJOCO_GL") else "MUJOCO_GL unset or empty: glfw"
    return InputError(f"cannot render ({where}): {_cause(backend, exc)}; {FIXES[backend]}")


def _probe(backend: str) -> str | None:
    """None when ``backend`` renders a frame; else the failure's cause in one short line."""
    import gc
    import warnings

    # A GLContext whose constructor failed (OSMesa without libOSMesa) prints "Exception ignored in __del__"
    # when it is collected, and GLFW reports a missing display as warnings: keep both off the terminal.
    hook = sys.unraisablehook
    sys.unraisablehook = lambda unraisable: None
    try:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            try:
                return _draw_one_frame(backend)
            except Exception as exc:  # any failure of the GL stack is the diagnosis, reported in the message
                glfw = [str(w.message) for w in caught if "glfw" in type(w.message).__name__.lower()]
                return _cause(backend, exc, glfw[0] if glfw else None)
            finally:
                gc.collect()
    finally:
        sys.unraisablehook = hook


def _draw_one_frame(backend: str) -> str | None:
    import numpy as np
    import mujoco

    ctx = con = None
    try:
        ctx = context_class(backend)(16, 16)
        ctx.make_current()
        model = mujoco.MjModel.from_xml_string(_PROBE_XML)
        data = mujoco.MjData(model)
        mujoco.mj_forward(model, data)
        con = mujoco.MjrContext(model, mujoco.mjtFontScale.mjFONTSCALE_100)
        mujoco.mjr_setBuffer(mujoco.mjtFramebuffer.mjFB_OFFSCREEN, con)
        scn = mujoco.MjvScene(model, maxgeom=10)
        cam = mujoco.MjvCamera()
        cam.type = mujoco.mjtCamera.mjCAMERA_FIXED
        cam.fixedcamid = 0
        mujoco.mjv_updateScene(model, data, mujoco.MjvOption(), mujoco.MjvPerturb(), cam,
                               mujoco.mjtCatBit.mjCAT_ALL, scn)
        rect = mujoco.MjrRect(0, 0, 16, 16)
        mujoco.mjr_render(rect, scn, con)
        rgb = np.zeros((16, 16, 3), np.uint8)
        mujoco.mjr_readPixels(rgb, None, rect, con)
        return None if rgb.any() else "a test frame came back black"
    finally:
        if con is not None:
            con.free()
        if ctx is not None:
            ctx.free()


def _cause(backend: str, exc: BaseException, glfw_warning: str | None = None) -> str:
    lines = str(exc).strip().splitlines()
    text = one_line(lines[0]) if lines else type(exc).__name__
    if backend == "glfw" and glfw_warning:
        return f"GLFW: {one_line(glfw_warning)[:160]}"
    low = text.lower()
    if backend == "osmesa" and ("osmesa" in low or "undefined function" in low or isinstance(exc, (ImportError, OSError))):
        return "the OSMesa library (libOSMesa) was not found"
    if backend == "egl" and ("no egl library" in low or isinstance(exc, (ImportError, OSError))):
        return "the EGL library (libEGL) was not found"
    if backend == "egl" and "egl" in low and ("display" in low or "device" in low or "context" in low):
        return f"no usable EGL device ({text[:160]})"
    return f"{type(exc).__name__}: {text[:160]}"
