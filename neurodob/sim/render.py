"""Headless rendering of logged runs: frames, labelled comparisons, MP4.

Rendering happens *after* a run, from the logged ``Trajectory.qpos``: for each frame the pose is
written into an ``MjData``, ``mj_forward`` places bodies and cameras, and MuJoCo draws the scene
offscreen. Nothing renders inside the control loop.

Backend: as ``MUJOCO_GL`` says (``egl``, ``osmesa`` or ``glfw``). Importing this module applies
:func:`neurodob.gl.choose_backend` (``MUJOCO_GL=egl`` only when it is unset and no display is present;
a value the user set is never changed); the GL context is created from the matching
``mujoco.<backend>`` module, so it works even when ``mujoco`` was imported earlier. A backend that
cannot render is one :class:`~neurodob.errors.InputError` line naming the fix (the Debian package);
:func:`neurodob.gl.check_backend` finds that out before any work (``neurodob render`` calls it first).

Overlays (:data:`OVERLAYS`, all on by default): the lane centreline (e_y = 0) as a magenta strip on
the road surface, each car's driven trail (the road point at its logged arc length and e_y, so its
offset from the centreline is exactly the e_y in the labels) in its label colour, in every tile,
and an inset chart (:class:`EyChart`) of every car's e_y against time over the clip, drawn up to the
current time with a marker at it. Strips are scene geoms (flat boxes, :func:`add_polyline`) about
2.5 px wide at any tile size; they cover the followed car's neighbourhood only.

Fast settings (:func:`fast_visual_settings`, applied to the model handed to the renderer): no
multisampling (``model.vis.quality.offsamples = 0``), shadows and reflections off, 2-D textures
flattened to their mean colour. On a loaded 2-core CPU with Mesa llvmpipe: 640x480 chase view about
50 frames/s, top view about 100, against 8 at MuJoCo's defaults.

Cameras: ``chase`` rides with the chassis (behind and above; it pitches and rolls with the car, so
it follows it over hills), ``top`` looks straight down from 30 m and follows the car (north up),
``top-zoom`` looks straight down on the car with its heading up, ``top_zoom_width_m`` of ground
across the frame (8 m by default: 80 px/m at 640 px, so 5 cm of e_y is 4 px) and the car
see-through. Two more keep the horizon level so the road's own tilt shows: ``rear`` looks along the car's heading from behind and
a little above (a bank or crown shows as the road surface tilting against the horizon, hills as
the road rising ahead), ``side`` looks across the car from its right, 15 deg down (grade shows
as the road's slope, the bank as the car's lean). Both are MuJoCo free cameras placed each frame
from the chassis pose.

Layouts for :func:`render_comparison`: ``side`` puts one tile per trajectory side by side (each its
own car); ``ghost`` draws every car in one view, the first opaque and followed by the camera, the
others as translucent coloured copies (their dynamic geoms added with ``mjv_addGeoms``). Every tile
or car is labelled with its controller's name and the live lateral error e_y.

MP4: H.264 (yuv420p) through mediapy with the ffmpeg binary of ``imageio-ffmpeg``; frame sizes are
rounded down to even numbers; the file is written to a temporary name beside the target and renamed,
with the mode of any new file under the umask (0644 under the usual 022), not the temp file's 0600.
"""
from __future__ import annotations

import math
import os
import time
from pathlib import Path

from neurodob import gl

gl.choose_backend()  # MUJOCO_GL=egl only when it is unset and no display is present; before MuJoCo is imported

import mujoco  # noqa: E402
import numpy as np  # noqa: E402

from neurodob import signals as S  # noqa: E402
from neurodob.errors import InputError, OutputError  # noqa: E402

CAMERAS = ("chase", "top", "top-zoom", "rear", "side")
# level cameras placed from the chassis pose: (azimuth from the car's heading [deg], elevation [deg], distance [m])
FREE_CAMERAS = {"rear": (0.0, -12.0, 11.0), "side": (90.0, -15.0, 12.0), "top-zoom": (0.0, -90.0, None)}
TOP_ZOOM_WIDTH_M = 8.0   # ground shown across a top-zoom tile by default [m]: 5 cm of e_y is 4 px at 640 px
TOP_ZOOM_CAR_ALPHA = 0.35  # top-zoom: the car is see-through, so the centreline and its trail show under it
LAYOUTS = ("side", "ghost")
OVERLAYS = ("centreline", "trails", "chart")
GHOST_RGBA = ((0.15, 0.45, 0.95, 0.55), (0.95, 0.8, 0.1, 0.55), (0.2, 0.85, 0.3, 0.55))
LABEL_RGB = ((230, 40, 40), (40, 110, 240), (240, 200, 30), (50, 200, 80))  # car 0 is the model's red
CENTRELINE_RGBA = (0.85, 0.15, 0.85, 1.0)  # magenta: apart from the white lane lines and every car colour


# A flat material lit like its texture: under the scene's lights an untextured material renders
# about 1.65x brighter than the same mean colour as a texture (grass plane, top view; the chase
# view comes out a little darker than textured).
_FLAT_TEXTURE_GAIN = 0.61


def fast_visual_settings(model: mujoco.MjModel, flat_textures: bool = True) -> None:
    """The cheap settings for CPU rendering: no multisampling, no shadows, and (``flat_textures``)
    2-D textures replaced by their mean colour, no specular highlight. On llvmpipe the fine grass
    checker costs more than the rest of the scene: 640x480 chase view ~24 -> ~55 frames/s."""
    model.vis.quality.offsamples = 0
    model.vis.quality.shadowsize = 0
    if not flat_textures:
        return
    role = mujoco.mjtTextureRole.mjTEXROLE_RGB
    for i in range(model.nmat):
        t = model.mat_texid[i, role]
        if t < 0 or model.tex_type[t] != mujoco.mjtTexture.mjTEXTURE_2D:
            continue
        nch = model.tex_nchannel[t]
        n = model.tex_width[t] * model.tex_height[t] * nch
        mean = model.tex_data[model.tex_adr[t]:model.tex_adr[t] + n].reshape(-1, nch)[:, :3].mean(0) / 255.0
        model.mat_rgba[i, :3] *= mean * _FLAT_TEXTURE_GAIN
        model.mat_texid[i, :] = -1
        model.mat_specular[i] = 0.0


class OffscreenRenderer:
    """An offscreen MuJoCo renderer for one model at a fixed size (RGB uint8 frames).

    ``render(data, camera)`` draws ``data``'s current pose (call ``mj_forward`` first, or use
    :meth:`render_qpos`); ``extra`` adds the dynamic geoms of other ``MjData`` of the same model
    (ghost cars), each recoloured with its RGBA. The constructor applies :func:`fast_visual_settings`
    to ``model`` in place (visual fields only; the physics is untouched).
    """

    def __init__(self, model: mujoco.MjModel, width: int = 640, height: int = 480, max_geom: int = 10000,
                 flat_textures: bool = True, top_zoom_width_m: float = TOP_ZOOM_WIDTH_M):
        if width < 2 or height < 2:
            raise InputError(f"render size {width}x{height}: width and height must be >= 2")
        if not (math.isfinite(top_zoom_width_m) and 0.5 <= top_zoom_width_m <= 500.0):
            raise InputError(f"top-zoom view width {top_zoom_width_m!r} m: must be within [0.5, 500] m")
        self.top_zoom_width_m = float(top_zoom_width_m)
        self.model = model
        self.width, self.height = int(width), int(height)
        fast_visual_settings(model, flat_textures)
        model.vis.global_.offwidth = max(model.vis.global_.offwidth, self.width)
        model.vis.global_.offheight = max(model.vis.global_.offheight, self.height)
        self._gl = None
        backend = gl.backend_name()   # MUJOCO_GL=bogus: one line
        try:
            self._gl = gl.context_class(backend)(self.width, self.height)
            self._gl.make_current()
            self._con = mujoco.MjrContext(model, mujoco.mjtFontScale.mjFONTSCALE_100)
        except Exception as exc:  # no libEGL / libOSMesa / display: one line with the fix, not a GL traceback
            self._gl = None
            raise gl.backend_error(exc) from None
        mujoco.mjr_setBuffer(mujoco.mjtFramebuffer.mjFB_OFFSCREEN, self._con)
        self._scn = mujoco.MjvScene(model, maxgeom=max_geom)
        self._scn.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = 0
        self._scn.flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = 0
        self._opt = mujoco.MjvOption()
        self._pert = mujoco.MjvPerturb()
        self._cam = mujoco.MjvCamera()
        self._cam.type = mujoco.mjtCamera.mjCAMERA_FIXED
        self._rect = mujoco.MjrRect(0, 0, self.width, self.height)
        self._rgb = np.zeros((self.height, self.width, 3), np.uint8)
        self._data = mujoco.MjData(model)
        self._chassis = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "chassis")

    def camera_id(self, camera: str | int) -> int:
        """The model camera's id (``chase``, ``top`` or an index); -1 for the level cameras of :data:`FREE_CAMERAS`."""
        if isinstance(camera, str) and camera in FREE_CAMERAS:
            if self._chassis < 0:
                raise InputError(f"camera {camera!r}: the model has no chassis body to follow")
            return -1
        if isinstance(camera, str):
            cid = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_CAMERA, camera)
            if cid < 0:
                names = [self.model.camera(i).name for i in range(self.model.ncam)]
                raise InputError(f"camera {camera!r}: not in the model; cameras: {', '.join(names)}")
            return cid
        return int(camera)

    def top_zoom_distance_m(self) -> float:
        """Height of the ``top-zoom`` camera above the car [m] that shows ``top_zoom_width_m`` across the frame."""
        half_fovy = math.radians(self.model.vis.global_.fovy) / 2.0
        return self.top_zoom_width_m / 2.0 / (self.width / self.height * math.tan(half_fovy))

    def render(self, data: mujoco.MjData, camera: str | int = "chase", extra=(), lines=()) -> np.ndarray:
        """One RGB frame (height, width, 3) of ``data``; ``extra``: ``[(MjData, rgba), ...]`` ghosts;
        ``lines``: ``[(points (N, 3) [m], rgba, width_m), ...]`` polylines drawn as flat strips (centreline, trails)."""
        self._gl.make_current()
        cid = self.camera_id(camera)
        cam = self._cam
        if cid >= 0:
            cam.type = mujoco.mjtCamera.mjCAMERA_FIXED
            cam.fixedcamid = cid
        else:   # level camera: heading from the chassis' forward axis, world up
            az, el, dist = FREE_CAMERAS[camera]
            rot = data.xmat[self._chassis]
            cam.type = mujoco.mjtCamera.mjCAMERA_FREE
            cam.lookat[:] = data.xpos[self._chassis]
            cam.azimuth = math.degrees(math.atan2(rot[3], rot[0])) + az
            cam.elevation = el
            cam.distance = self.top_zoom_distance_m() if dist is None else dist
        scn = self._scn
        mujoco.mjv_updateScene(self.model, data, self._opt, self._pert, self._cam,
                               mujoco.mjtCatBit.mjCAT_ALL, scn)
        if camera == "top-zoom":  # the car see-through from above
            for i in range(scn.ngeom):
                if scn.geoms[i].category == mujoco.mjtCatBit.mjCAT_DYNAMIC:
                    scn.geoms[i].rgba[3] = min(scn.geoms[i].rgba[3], TOP_ZOOM_CAR_ALPHA)
        for d, rgba in extra:
            n0 = scn.ngeom
            mujoco.mjv_addGeoms(self.model, d, self._opt, self._pert, mujoco.mjtCatBit.mjCAT_DYNAMIC, scn)
            for i in range(n0, scn.ngeom):
                scn.geoms[i].rgba[:] = rgba
        for points, rgba, width_m in lines:
            add_polyline(scn, points, rgba, width_m)
        mujoco.mjr_render(self._rect, scn, self._con)
        mujoco.mjr_readPixels(self._rgb, None, self._rect, self._con)
        return np.flipud(self._rgb).copy()

    def render_qpos(self, qpos: np.ndarray, camera: str | int = "chase", extra_qpos=(), lines=()) -> np.ndarray:
        """Frame of the pose ``qpos``; ``extra_qpos``: ``[(qpos, rgba), ...]`` drawn as ghost cars; ``lines``
        as in :meth:`render`."""
        d = self._data
        d.qpos[:] = qpos
        mujoco.mj_forward(self.model, d)
        extra = []
        for k, (q, rgba) in enumerate(extra_qpos):
            dk = self._ghost_data(k)
            dk.qpos[:] = q
            mujoco.mj_kinematics(self.model, dk)
            extra.append((dk, rgba))
        return self.render(d, camera, extra, lines)

    def _ghost_data(self, k: int) -> mujoco.MjData:
        ghosts = self.__dict__.setdefault("_ghosts", [])
        while len(ghosts) <= k:
            ghosts.append(mujoco.MjData(self.model))
        return ghosts[k]

    def close(self) -> None:
        if getattr(self, "_gl", None) is not None:
            self._con.free()
            self._gl.free()
            self._gl = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def __del__(self):  # pragma: no cover - best effort
        try:
            self.close()
        except Exception:
            pass


# ------------------------------------------------------------------------------- scene strips
_UP = np.array([0.0, 0.0, 1.0])


def add_polyline(scn: mujoco.MjvScene, points, rgba, width_m: float, thickness_m: float = 0.004,
                 emission: float = 0.3) -> int:
    """Add the polyline ``points`` ((N, 3) [m]) to ``scn`` as flat boxes ``width_m`` wide, lit by their own
    colour (``emission``), one per segment, until the scene is full. Returns the number of boxes added."""
    pts = np.asarray(points, dtype=float)
    if pts.ndim != 2 or pts.shape[0] < 2:
        return 0
    d = np.diff(pts, axis=0)
    length = np.linalg.norm(d, axis=1)
    keep = length > 1e-6
    if not keep.any():
        return 0
    d, length, mid = d[keep], length[keep], 0.5 * (pts[:-1] + pts[1:])[keep]
    ax = d / length[:, None]
    az = _UP - (ax @ _UP)[:, None] * ax                     # the road's up, square to the segment
    nz = np.linalg.norm(az, axis=1)
    az = np.where(nz[:, None] > 1e-9, az / np.maximum(nz, 1e-9)[:, None], np.array([0.0, 1.0, 0.0]))
    ay = np.cross(az, ax)
    mats = np.stack([ax, ay, az], axis=2).reshape(-1, 9)    # columns: the box's axes in the world
    sizes = np.column_stack([0.5 * length + 0.25 * width_m, np.full(len(length), 0.5 * width_m),
                             np.full(len(length), 0.5 * thickness_m)])
    rgba = np.asarray(rgba, dtype=np.float32)
    n = min(len(length), scn.maxgeom - scn.ngeom)
    box = mujoco.mjtGeom.mjGEOM_BOX
    for i in range(n):
        g = scn.geoms[scn.ngeom]
        mujoco.mjv_initGeom(g, box, sizes[i], mid[i], mats[i], rgba)
        g.emission = emission
        g.category = mujoco.mjtCatBit.mjCAT_DECOR
        scn.ngeom += 1
    return n


# --------------------------------------------------------------------------------------- labels
_FONTS: dict = {}


def _font(size: int):
    from PIL import ImageFont

    if size not in _FONTS:
        try:
            _FONTS[size] = ImageFont.load_default(size=size)
        except TypeError:  # Pillow < 10.1: fixed bitmap font
            _FONTS[size] = ImageFont.load_default()
    return _FONTS[size]


def draw_labels(frame: np.ndarray, lines, origin=(8, 6), size: int | None = None) -> np.ndarray:
    """Write ``lines`` (``[(text, (r, g, b)), ...]``) onto ``frame`` on a dark box; returns the frame."""
    from PIL import Image, ImageDraw

    h = frame.shape[0]
    size = size or max(11, h // 28)
    img = Image.fromarray(frame)
    draw = ImageDraw.Draw(img)
    font = _font(size)
    x, y = origin
    widths = [draw.textlength(t, font=font) for t, _ in lines]
    step = int(size * 1.3)
    draw.rectangle([x - 4, y - 3, x + max(widths) + 6, y + step * len(lines) + 2], fill=(20, 20, 20))
    for i, (text, rgb) in enumerate(lines):
        draw.text((x, y + i * step), text, fill=rgb, font=font)
    return np.asarray(img)


# ---------------------------------------------------------------------------------------- video
def _even(n: int) -> int:
    return max(2, int(n) - int(n) % 2)


def write_mp4(frames, out_path, fps: float, crf: int = 23) -> dict:
    """Encode ``frames`` (an iterable of equal-sized RGB uint8 arrays) to H.264 MP4, atomically.

    Frames with odd sizes are cropped by one pixel to even. The video goes to a temp file beside
    ``out_path`` (named by :func:`neurodob.io.temp_path`, so a killed render's leftover is removed by
    the next render of the same file) and is renamed when ffmpeg has finished; if ffmpeg cannot
    write (full disk, read-only folder) the error is an :class:`~neurodob.errors.OutputError` naming
    the file and ffmpeg's reason. Returns ``{"path", "frames", "width", "height", "encode_wall_s"}``
    (``encode_wall_s`` includes producing the frames if ``frames`` is a generator).
    """
    import imageio_ffmpeg
    import mediapy

    from neurodob.io import os_cause, temp_path

    mediapy.set_ffmpeg(imageio_ffmpeg.get_ffmpeg_exe())
    out_path = Path(out_path)
    if out_path.suffix.lower() != ".mp4":
        raise InputError(f"--out {out_path}: the video file must end in .mp4")
    try:
        out_path.parent.mkdir(parents=True, exist_ok=True)
        tmp = temp_path(out_path, suffix=".mp4")
    except OSError as exc:
        raise OutputError(f"cannot write ({os_cause(exc)})", file=out_path) from None
    n = 0
    writer = None
    t0 = time.perf_counter()
    try:
        try:
            for frame in frames:
                frame = np.asarray(frame)
                if writer is None:
                    h, w = _even(frame.shape[0]), _even(frame.shape[1])
                    writer = mediapy.VideoWriter(tmp, shape=(h, w), fps=fps, codec="h264", crf=crf)
                    writer.__enter__()
                writer.add_image(np.ascontiguousarray(frame[:h, :w, :3]))
                n += 1
            if writer is None:
                raise InputError("no frames to write (duration too short?)")
            done, writer = writer, None
            done.__exit__(None, None, None)
            os.chmod(tmp, _usual_file_mode())  # mkstemp made it 0600: readable by others as any new file
            os.replace(tmp, out_path)
        except (OSError, RuntimeError) as exc:  # ffmpeg died (BrokenPipeError on its stdin) or failed at the end
            raise OutputError(f"cannot write the video ({_ffmpeg_reason(writer, exc, os_cause)})", file=out_path) from None
    finally:
        if writer is not None:
            try:
                writer.__exit__(None, None, None)
            except Exception:
                pass
        try:
            tmp.unlink()
        except OSError:
            pass
    return {"path": str(out_path), "frames": n, "width": w, "height": h,
            "encode_wall_s": time.perf_counter() - t0}


def _usual_file_mode() -> int:
    """The mode a new file gets under this process's umask (``0o644`` under the usual umask 022)."""
    umask = os.umask(0)
    os.umask(umask)
    return 0o666 & ~umask


def _ffmpeg_reason(writer, exc, os_cause) -> str:
    """ffmpeg's own last error line when it left one, else the exception's cause."""
    text = ""
    proc = getattr(writer, "_proc", None) if writer is not None else None
    try:
        if proc is not None and proc.stderr is not None:
            proc.wait(timeout=5)
            text = proc.stderr.read().decode("utf-8", "replace")
    except Exception:
        text = ""
    if not text and isinstance(exc, RuntimeError):
        text = str(exc)
    lines = [ln.strip() for ln in text.splitlines() if ln.strip()]
    return f"ffmpeg: {lines[-1][:200]}" if lines else os_cause(exc)


# ---------------------------------------------------------------------------------- comparisons
def frame_indices(n_steps: int, control_timestep_s: float, fps: float, duration_s: float | None = None) -> np.ndarray:
    """Trajectory row shown in each video frame: frame k shows time k / fps [s]."""
    total = n_steps * control_timestep_s if duration_s is None else min(duration_s, n_steps * control_timestep_s)
    n_frames = max(1, int(math.floor(total * fps + 1e-9)))
    return np.minimum(np.round(np.arange(n_frames) / fps / control_timestep_s).astype(int), n_steps - 1)


# camera -> (metres behind, metres ahead of the followed car) in which the centreline and trails are drawn,
# and the height of the view near the car [m] (top: 30 m up, fovy 45 deg; chase about 15 m from the road
# ahead of the car, fovy 50 deg), from which the strips get _STRIP_PX pixels of width at any tile size
_STRIP_WINDOW_M = {"chase": (15.0, 60.0), "rear": (15.0, 60.0), "side": (40.0, 40.0), "top": (25.0, 25.0)}
_VIEW_HEIGHT_M = {"chase": 14.0, "rear": 9.0, "side": 10.0, "top": 24.9}
_STRIP_PX = 2.5
_CENTRE_SPACING_M = 0.5    # centreline strip segment length [m]
_TRAIL_SPACING_M = 0.1     # shortest trail segment [m] (or three strip widths: about 7 px)
_CENTRE_LIFT_M = 0.015     # above the road surface: over the asphalt and lane lines, under the trails
_TRAIL_LIFT_M = 0.02       # car k's trail 4 mm above car k-1's


def check_overlays(overlays) -> tuple:
    """``overlays`` (an iterable of names from :data:`OVERLAYS`, or a comma-separated string; ``none``: none)
    as a tuple; an unknown name is an :class:`InputError`."""
    if isinstance(overlays, str):
        overlays = [] if overlays.strip().lower() == "none" else [o.strip() for o in overlays.split(",") if o.strip()]
    overlays = tuple(overlays)
    bad = [o for o in overlays if o not in OVERLAYS]
    if bad:
        raise InputError(f"overlay {bad[0]!r}: allowed {', '.join(OVERLAYS)} (comma-separated) or none")
    return overlays


class _Strips:
    """The lane centreline and every car's driven trail as scene strips near the followed car.

    The trail of car k is the road point at its logged (s, e_y) (its lateral error from the centreline,
    exactly as the labels and the chart give it), on the road surface; without a road, its logged
    (x, y) on the ground plane (and no centreline)."""

    def __init__(self, trajectories, road, camera: str, top_zoom_width_m: float, overlays: tuple,
                 tile_width: int = 640, tile_height: int = 480):
        if camera == "top-zoom":
            self.window_m = (top_zoom_width_m, top_zoom_width_m)
            self.width_m = _STRIP_PX * top_zoom_width_m / tile_width
        else:
            self.window_m = _STRIP_WINDOW_M[camera]
            self.width_m = _STRIP_PX * _VIEW_HEIGHT_M[camera] / tile_height
        self.road = road
        self.centre_s = self.centre_pts = None
        if "centreline" in overlays and road is not None:
            s_all = np.concatenate([tr.obs[:, S.S] for tr in trajectories])
            lo = max(0.0, float(s_all.min()) - self.window_m[0] - 1.0)
            hi = min(road.length_m, float(s_all.max()) + self.window_m[1] + 1.0)
            self.centre_s = np.linspace(lo, hi, max(2, int(math.ceil((hi - lo) / _CENTRE_SPACING_M)) + 1))
            self.centre_pts = self._surface(self.centre_s, np.zeros_like(self.centre_s), _CENTRE_LIFT_M)
        self.trails = []   # per car: (rows kept, their s [m], points (n, 3))
        if "trails" in overlays:
            for k, tr in enumerate(trajectories):
                obs = tr.obs
                if road is not None:
                    pts = self._surface(obs[:, S.S], obs[:, S.E_Y], _TRAIL_LIFT_M + 0.004 * k)
                else:
                    pts = np.column_stack([obs[:, S.X], obs[:, S.Y], np.full(len(obs), _TRAIL_LIFT_M + 0.004 * k)])
                step = np.r_[0.0, np.linalg.norm(np.diff(pts[:, :2], axis=0), axis=1)]
                bins = np.floor(np.cumsum(step) / max(_TRAIL_SPACING_M, 3.0 * self.width_m))
                rows = np.flatnonzero(np.r_[True, np.diff(bins) > 0])
                self.trails.append((rows, obs[rows, S.S], pts[rows]))

    def _surface(self, s, lateral, lift_m):
        x, y, z = self.road.position(s, lateral)
        return np.column_stack([x, y, np.asarray(z) + lift_m])

    def lines(self, s_now: float, rows_now) -> list:
        """The strips to draw when the followed car is at arc length ``s_now`` [m] and car k at row ``rows_now[k]``."""
        lo, hi = s_now - self.window_m[0], s_now + self.window_m[1]
        out = []
        if self.centre_pts is not None:
            i0, i1 = np.searchsorted(self.centre_s, [lo, hi])
            out.append((self.centre_pts[max(0, i0 - 1):i1 + 1], CENTRELINE_RGBA, self.width_m))
        for k, (rows, s_rows, pts) in enumerate(self.trails):
            upto = np.searchsorted(rows, rows_now[k], side="right")
            seen = np.flatnonzero((s_rows[:upto] >= lo) & (s_rows[:upto] <= hi))
            if len(seen) >= 2:  # a trail is continuous in time: from its first row in view to the car
                rgba = (*(np.array(LABEL_RGB[k]) / 255.0), 1.0)
                out.append((np.vstack([pts[seen[0]:seen[-1] + 1], pts[upto - 1:upto]]), rgba, self.width_m))
        return out


def _nice_ceil(x: float) -> float:
    """The smallest of 1, 2, 2.5, 5 x 10^n not below ``x``."""
    e = math.floor(math.log10(x))
    for m in (1.0, 2.0, 2.5, 5.0, 10.0):
        if m * 10.0 ** e >= x * (1 - 1e-9):
            return m * 10.0 ** e
    return 10.0 ** (e + 1)


class EyChart:
    """An inset strip chart of every car's e_y [m] against time [s] over the whole clip, drawn up to the
    current time, with a marker at it (:meth:`draw`). The vertical scale is symmetric, the largest |e_y|
    of any car in the clip rounded up (1, 2, 2.5, 5 x 10^n m; at least 1 cm)."""

    MIN_FRAME_PX = (136, 96)   # smaller frames get no chart (it would hide the view)

    @staticmethod
    def _size(frame_width: int, frame_height: int, tile_width: int | None = None) -> tuple[int, int]:
        base = min(frame_width, tile_width or frame_width)
        return (int(min(frame_width - 16, max(150, round(0.6 * base)))), int(max(48, round(0.27 * frame_height))))

    @classmethod
    def fits(cls, frame_width: int, frame_height: int) -> bool:
        """Whether a frame this size [px] has room for the chart (at least :attr:`MIN_FRAME_PX`)."""
        return frame_width >= cls.MIN_FRAME_PX[0] and frame_height >= cls.MIN_FRAME_PX[1]

    def __init__(self, trajectories, frame_width: int, frame_height: int, t_end_s: float, tile_width: int | None = None):
        if not self.fits(frame_width, frame_height):
            raise InputError(f"an e_y chart needs a frame of at least {self.MIN_FRAME_PX[0]}x{self.MIN_FRAME_PX[1]} px; "
                             f"got {frame_width}x{frame_height}")
        self.w, self.h = self._size(frame_width, frame_height, tile_width)
        self.x0 = frame_width - self.w - 8
        self.y0 = frame_height - self.h - 8
        self.font_px = max(9, self.h // 9)
        self.t_end_s = max(float(t_end_s), 1e-6)
        self.series = []
        peak = 0.0
        for tr in trajectories:
            t, e = tr.obs[:, S.TIME], tr.obs[:, S.E_Y]
            shown = t <= self.t_end_s + 1e-9
            if shown.any():
                peak = max(peak, float(np.abs(e[shown]).max()))
            self.series.append((t, e))
        self.y_max_m = _nice_ceil(max(peak, 0.01))
        pad = self.font_px // 2
        self.px0 = self.x0 + int(self.font_px * 3.2)      # plot area: room for the scale on the left
        self.px1 = self.x0 + self.w - pad
        self.py0 = self.y0 + self.font_px + pad           # room for the title on top
        self.py1 = self.y0 + self.h - self.font_px - pad  # room for the time axis below
        cols = np.arange(self.px0, self.px1 + 1)
        self.col_t = (cols - self.px0) / max(1, self.px1 - self.px0) * self.t_end_s
        self.curves = []
        for t, e in self.series:
            inside = self.col_t <= t[-1] + 1e-9
            y = self._y(np.interp(self.col_t[inside], t, e))
            self.curves.append((cols[inside], y))

    def _y(self, e_m):
        mid = 0.5 * (self.py0 + self.py1)
        half = 0.5 * (self.py1 - self.py0)
        return mid - np.clip(np.asarray(e_m) / self.y_max_m, -1.0, 1.0) * half

    def _x(self, t_s: float) -> float:
        return self.px0 + min(max(t_s / self.t_end_s, 0.0), 1.0) * (self.px1 - self.px0)

    def draw(self, frame: np.ndarray, t_now_s: float) -> np.ndarray:
        """``frame`` with the chart drawn into its bottom-right corner at time ``t_now_s`` [s]."""
        from PIL import Image, ImageDraw

        frame = np.array(frame, copy=True)
        box = frame[self.y0:self.y0 + self.h, self.x0:self.x0 + self.w]
        img = Image.fromarray((0.15 * box + 0.85 * 18).astype(np.uint8))  # darkened, the scene faintly behind
        draw = _OffsetDraw(ImageDraw.Draw(img), self.x0, self.y0)        # frame coordinates in the box
        font = _font(self.font_px)
        grey, white = (120, 120, 120), (235, 235, 235)
        mid = 0.5 * (self.py0 + self.py1)
        draw.rectangle([self.px0, self.py0, self.px1, self.py1], outline=(70, 70, 70))
        draw.line([(self.px0, mid), (self.px1, mid)], fill=grey)          # e_y = 0: the centreline
        ym = self.y_max_m
        digits = 3 if ym < 0.1 else 2
        for val, yy in ((ym, self.py0), (-ym, self.py1)):
            draw.text((self.x0 + 3, yy - self.font_px // 2), f"{val:+.{digits}f}", fill=grey, font=font)
        draw.text((self.x0 + 3, mid - self.font_px // 2), "0", fill=grey, font=font)
        draw.text((self.px0, self.y0 + 2), "e_y [m]", fill=white, font=font)
        draw.text((self.px0, self.py1 + 2), "0 s", fill=grey, font=font)
        end = f"{self.t_end_s:g} s"
        draw.text((self.px1 - draw.textlength(end, font=font), self.py1 + 2), end, fill=grey, font=font)
        lw = 2 if self.h >= 90 else 1
        for k, ((cols, y), (t, e)) in enumerate(zip(self.curves, self.series)):
            n = int(np.searchsorted(self.col_t[:len(cols)], t_now_s + 1e-9, side="right"))
            if n >= 2:
                draw.line(list(zip(cols[:n].tolist(), y[:n].tolist())), fill=LABEL_RGB[k], width=lw)
            if t_now_s <= t[-1] + 1e-9:
                yk = float(self._y(np.interp(t_now_s, t, e)))
                xk = self._x(t_now_s)
                draw.ellipse([xk - 2, yk - 2, xk + 2, yk + 2], fill=LABEL_RGB[k])
        xn = self._x(t_now_s)
        draw.line([(xn, self.py0), (xn, self.py1)], fill=white)          # now
        box[:] = np.asarray(img)
        return frame


class _OffsetDraw:
    """A PIL ``ImageDraw`` of a crop, addressed in the whole frame's pixel coordinates."""

    def __init__(self, draw, x0: int, y0: int):
        self._d, self._x0, self._y0 = draw, x0, y0

    def _xy(self, pts):
        if pts and isinstance(pts[0], (tuple, list)):
            return [(x - self._x0, y - self._y0) for x, y in pts]
        return [v - (self._x0 if i % 2 == 0 else self._y0) for i, v in enumerate(pts)]

    def line(self, pts, **kw):
        self._d.line(self._xy(pts), **kw)

    def rectangle(self, box, **kw):
        self._d.rectangle(self._xy(box), **kw)

    def ellipse(self, box, **kw):
        self._d.ellipse(self._xy(box), **kw)

    def text(self, xy, text, **kw):
        self._d.text((xy[0] - self._x0, xy[1] - self._y0), text, **kw)

    def textlength(self, text, **kw):
        return self._d.textlength(text, **kw)


def comparison_frames(trajectories, labels, model: mujoco.MjModel, camera: str = "chase", width: int = 640,
                      height: int = 480, fps: float = 30.0, layout: str = "side", duration_s: float | None = None,
                      stats: dict | None = None, road=None, overlays=OVERLAYS,
                      top_zoom_width_m: float = TOP_ZOOM_WIDTH_M):
    """Yield the frames of :func:`render_comparison` (RGB uint8), rendering as they are consumed.

    ``road``: the :class:`~neurodob.road.geometry.Road` the trajectories ran on, for the centreline and the
    trails on its surface (None: trails on the ground plane from the logged x, y, no centreline).
    ``overlays``: any of :data:`OVERLAYS` (``centreline``, ``trails``, ``chart``; see :func:`render_comparison`)."""
    overlays = check_overlays(overlays)
    if layout not in LAYOUTS:
        raise InputError(f"--layout {layout!r}: allowed {', '.join(LAYOUTS)}")
    if camera not in CAMERAS:
        raise InputError(f"--camera {camera!r}: allowed {', '.join(CAMERAS)}")
    if not trajectories:
        raise InputError("nothing to render: no trajectories")
    if len(labels) != len(trajectories):
        raise InputError(f"{len(labels)} labels for {len(trajectories)} trajectories")
    if len(trajectories) > len(LABEL_RGB):
        raise InputError(f"at most {len(LABEL_RGB)} trajectories per video; got {len(trajectories)}")
    for tr, lab in zip(trajectories, labels):
        if len(tr) == 0 or tr.qpos.shape[0] != len(tr):
            raise InputError(f"trajectory {lab!r} has no logged qpos (run rollout with record_qpos=True)")
        if tr.qpos.shape[1] != model.nq:
            raise InputError(f"trajectory {lab!r}: qpos has {tr.qpos.shape[1]} columns; the model has {model.nq}")
    dt = trajectories[0].info.get("control_timestep_s", 0.01)
    n_max = max(len(tr) for tr in trajectories)
    idx = frame_indices(n_max, dt, fps, duration_s)
    n = len(trajectories)
    tile_w = _even(width)
    tile_h = _even(height)
    stats = stats if stats is not None else {}
    stats.update(frames=0, render_wall_s=0.0, renders=0)
    body_geom = model.geom("body_lower").id
    body_rgba = model.geom_rgba[body_geom].copy()
    strips = _Strips(trajectories, road, camera, top_zoom_width_m, overlays, tile_w, tile_h) if (
        "trails" in overlays or "centreline" in overlays) else None
    chart = None
    frame_w = tile_w * (n if layout == "side" else 1)
    if "chart" in overlays and EyChart.fits(frame_w, tile_h):   # a thumbnail-sized video has no room for it
        chart = EyChart(trajectories, frame_w, tile_h, t_end_s=len(idx) / fps, tile_width=tile_w)
    try:
        with OffscreenRenderer(model, tile_w, tile_h, top_zoom_width_m=top_zoom_width_m) as rnd:
            for i in idx:
                t0 = time.perf_counter()
                rows = [min(i, len(tr) - 1) for tr in trajectories]
                texts = []
                for k, (tr, lab, r) in enumerate(zip(trajectories, labels, rows)):
                    ended = " (ended: %s)" % tr.info.get("termination") if i >= len(tr) else ""
                    texts.append((f"{lab}  e_y {tr.obs[r, S.E_Y]:+.3f} m{ended}", LABEL_RGB[k]))
                t_s = trajectories[0].obs[rows[0], S.TIME]
                if layout == "side":
                    tiles = []
                    for k, (tr, r) in enumerate(zip(trajectories, rows)):
                        model.geom_rgba[body_geom, :3] = np.array(LABEL_RGB[k]) / 255.0  # car k in its label colour
                        lines = strips.lines(tr.obs[r, S.S], rows) if strips is not None else ()
                        img = rnd.render_qpos(tr.qpos[r], camera, lines=lines)
                        text = [texts[k]] + ([(f"t {t_s:5.1f} s", (235, 235, 235))] if k == 0 else [])
                        tiles.append(draw_labels(img, text))
                    frame = np.concatenate(tiles, axis=1) if n > 1 else tiles[0]
                    stats["renders"] += n
                else:
                    extra = [(tr.qpos[r], GHOST_RGBA[k - 1]) for k, (tr, r) in enumerate(zip(trajectories, rows)) if k]
                    lines = strips.lines(trajectories[0].obs[rows[0], S.S], rows) if strips is not None else ()
                    img = rnd.render_qpos(trajectories[0].qpos[rows[0]], camera, extra, lines=lines)
                    frame = draw_labels(img, texts + [(f"t {t_s:5.1f} s", (235, 235, 235))])
                    stats["renders"] += 1
                if chart is not None:
                    frame = chart.draw(frame, float(t_s))
                stats["render_wall_s"] += time.perf_counter() - t0
                stats["frames"] += 1
                yield frame
    finally:
        model.geom_rgba[body_geom] = body_rgba  # the caller's model as it was


def render_comparison(trajectories, labels, plant_cfg, road, out_path, camera: str = "chase", width: int = 640,
                      height: int = 480, fps: float = 30.0, layout: str = "side",
                      duration_s: float | None = None, overlays=OVERLAYS,
                      top_zoom_width_m: float = TOP_ZOOM_WIDTH_M) -> dict:
    """Render 1-4 trajectories of the same road and plant to an MP4 (``out_path``) and return stats.

    Parameters
    ----------
    trajectories : :class:`neurodob.sim.rollout.Trajectory` list, each with logged ``qpos``.
    labels : one name per trajectory (drawn with the live e_y).
    plant_cfg, road : the :class:`PlantConfig` and :class:`Road` (or None) the trajectories ran on (the model
        is rebuilt from them, road visuals included).
    camera : one of :data:`CAMERAS` (``chase``, ``top``, ``top-zoom``, ``rear``, ``side``); ``top-zoom`` looks
        straight down on the followed car, its heading up, ``top_zoom_width_m`` of ground across the tile.
    width, height : size of one tile [px] (side: the video is ``len(trajectories) * width`` wide);
    fps : video frame rate (frames sample the 100 Hz log).
    layout : ``side`` (tiles) or ``ghost`` (all cars in one view, the first followed by the camera).
    duration_s : clip length [s]; default the longest trajectory.
    overlays : any of :data:`OVERLAYS`: ``centreline`` (the lane centre, e_y = 0, a magenta strip on the road),
        ``trails`` (each car's driven path so far, in its label colour, in every tile), ``chart`` (an inset of
        every car's e_y against time over the clip, with a marker at the current time; left out of frames
        smaller than :attr:`EyChart.MIN_FRAME_PX`). Default: all three.

    Returns ``{"path", "frames", "width", "height", "render_fps", "encode_wall_s", "wall_s"}``;
    ``render_fps`` counts rendered views (tiles) per second of rendering alone (labels and overlays included).
    """
    from neurodob.vehicle.plant import build_model

    overlays = check_overlays(overlays)
    model = build_model(plant_cfg, road)
    stats: dict = {}
    t0 = time.perf_counter()
    out = write_mp4(comparison_frames(trajectories, labels, model, camera, width, height, fps, layout,
                                      duration_s, stats, road=road, overlays=overlays,
                                      top_zoom_width_m=top_zoom_width_m), out_path, fps)
    wall = time.perf_counter() - t0
    out.update(wall_s=wall, renders=stats["renders"],
               render_fps=stats["renders"] / stats["render_wall_s"] if stats["render_wall_s"] > 0 else math.inf,
               encode_and_label_wall_s=wall - stats["render_wall_s"], fps=fps, layout=layout, camera=camera,
               overlays=list(overlays))
    return out


def render_frame(plant_cfg, road, qpos: np.ndarray, camera: str = "chase", width: int = 640,
                 height: int = 480) -> np.ndarray:
    """One RGB frame of the car at ``qpos`` on ``road`` (a :class:`Road` or None) for ``plant_cfg`` (a
    :class:`PlantConfig`); a convenience that builds a model each call."""
    from neurodob.vehicle.plant import build_model

    model = build_model(plant_cfg, road)
    with OffscreenRenderer(model, width, height) as rnd:
        return rnd.render_qpos(qpos, camera)


__all__ = ["OffscreenRenderer", "render_comparison", "comparison_frames", "render_frame", "write_mp4",
           "draw_labels", "frame_indices", "fast_visual_settings", "add_polyline", "check_overlays", "EyChart",
           "CAMERAS", "FREE_CAMERAS", "LAYOUTS", "OVERLAYS", "TOP_ZOOM_WIDTH_M"]
