"""Render frames/s at 640x480 and MP4 encoding frames/s."""
from __future__ import annotations

import os
import time
from pathlib import Path

from neurodob.experiments.bench.core import Context, Section, timed, unavailable_reason


def _bench_render(plant, n_frames: int, reps: int, tmp: Path) -> "Section":
    """640x480 frames/s of the chase view from logged qpos and MP4 encoding frames/s, through
    :mod:`neurodob.sim.render` (its fast settings; wall time: llvmpipe is threaded, ffmpeg runs apart).

    No GL context (no EGL/OSMesa/GLFW, or none that starts) makes ``render_fps`` unavailable and no
    ffmpeg makes ``mp4_encode_fps`` unavailable; anything else that raises is a failure of the section."""
    os.environ.setdefault("MUJOCO_GL", "egl")
    from neurodob.controllers import make_controller
    from neurodob.errors import InputError, OutputError
    from neurodob.sim.rollout import rollout
    from neurodob.vehicle.plant import build_model

    try:
        from neurodob.sim import render as R
    except ImportError as exc:
        return Section().lack("render_fps", exc).lack("mp4_encode_fps", "no rendered frames")
    tr = rollout(make_controller("lqr", plant=plant.cfg), plant=plant, duration_s=n_frames * 0.04, seed=0)
    qpos = tr.qpos[::4]
    model = build_model(plant.cfg, plant.road)  # the renderer edits visual settings in place
    try:
        renderer = R.OffscreenRenderer(model, 640, 480)
    except (ImportError, OSError, RuntimeError, AttributeError, InputError) as exc:  # no GL context here
        return Section().lack("render_fps", f"no GL context ({unavailable_reason(exc)[len('unavailable: '):]})").lack(
            "mp4_encode_fps", "no rendered frames")
    frames = []
    sec = Section()
    with renderer as r:
        def render_all(keep=False):
            for q in qpos:
                img = r.render_qpos(q, "chase")
                if keep:
                    frames.append(img)

        render_all(keep=True)  # warm-up (shader compile) and the frames to encode
        sec.median("render_fps", [len(qpos) / timed(render_all, time.perf_counter) for _ in range(reps)])
    sec.values["render_settings"] = (f"640x480 chase view, neurodob.sim.render fast settings, "
                                     f"MUJOCO_GL={os.environ.get('MUJOCO_GL')}")

    def encode():
        R.write_mp4(frames, tmp / "bench.mp4", fps=25)

    try:
        encode()   # warm-up; no ffmpeg here makes the encoding unavailable
    except (ImportError, OutputError) as exc:
        return sec.lack("mp4_encode_fps", exc)
    sec.median("mp4_encode_fps", [len(frames) / timed(encode, time.perf_counter) for _ in range(max(2, reps - 1))])
    return sec


def section(ctx: Context) -> Section:
    return _bench_render(ctx.plant, 20 if ctx.quick else 60, 2 if ctx.quick else 3, ctx.tmp)
