"""Headless rendering from logged trajectories, labelled comparisons and MP4 round trips."""
from __future__ import annotations

import numpy as np
import pytest

from neurodob.sim import render
from neurodob import signals as S
from neurodob.vehicle.bicycle import BicycleModel
from neurodob.errors import InputError
from neurodob.controllers.lqr import design_lqr
from neurodob.road.geometry import load_road
from neurodob.vehicle.plant import Plant
from neurodob.vehicle.plant_config import load_plant
from neurodob.sim.rollout import rollout

W, H = 160, 120


class MinimalLQR:
    name = "lqr"

    def __init__(self, cfg, gain=1.0):
        self.K = gain * design_lqr(BicycleModel.from_plant(cfg)).ravel()

    def reset(self, road=None, seed=None):
        pass

    def step(self, obs):
        return -float(self.K @ obs[S.ERROR_STATE])


@pytest.fixture(scope="module")
def plant():
    return Plant(load_plant("default"), load_road("map1"))


@pytest.fixture(scope="module")
def trajs(plant):
    a = rollout(MinimalLQR(plant.cfg), plant=plant, duration_s=1.0)
    b = rollout(MinimalLQR(plant.cfg, gain=0.5), plant=plant, duration_s=0.8)  # shorter: held at its end
    return a, b


def _read_mp4(path):
    import imageio_ffmpeg

    gen = imageio_ffmpeg.read_frames(str(path))
    meta = next(gen)
    w, h = meta["size"]
    frames = [np.frombuffer(f, np.uint8).reshape(h, w, 3) for f in gen]
    return (w, h), frames


def test_rendered_frame_is_not_blank_and_the_cameras_differ(plant, trajs):
    with render.OffscreenRenderer(plant.model, W, H) as rnd:
        chase = rnd.render_qpos(trajs[0].qpos[50], "chase")
        top = rnd.render_qpos(trajs[0].qpos[50], "top")
    for img in (chase, top):
        assert img.shape == (H, W, 3) and img.dtype == np.uint8
        assert img.std() > 10.0                      # not a flat colour
        assert len(np.unique(img.reshape(-1, 3), axis=0)) > 20
    assert np.abs(chase.astype(int) - top.astype(int)).mean() > 10.0
    # fast settings applied
    assert plant.model.vis.quality.offsamples == 0


def test_unknown_camera_lists_the_cameras(plant):
    with render.OffscreenRenderer(plant.model, W, H) as rnd:
        with pytest.raises(InputError, match="cameras: top, chase"):
            rnd.render_qpos(plant.data.qpos, "front")


def test_side_by_side_mp4_round_trip(tmp_path, plant, trajs):
    out = tmp_path / "cmp.mp4"
    res = render.render_comparison(list(trajs), ["lqr", "soft"], plant.cfg, plant.road, out, camera="chase",
                                   width=W + 1, height=H, fps=10, layout="side")
    (w, h), frames = _read_mp4(out)
    assert (w, h) == (2 * W, H) == (res["width"], res["height"])   # odd tile width made even
    assert len(frames) == res["frames"] == 10                      # 1.0 s at 10 fps
    assert not list(tmp_path.glob(".*tmp*"))                       # temp file renamed away
    left, right = frames[5][:, :W], frames[5][:, W:]
    assert left.std() > 10 and right.std() > 10
    # the label box (dark) is drawn in the top-left corner of each tile
    for tile in (left, right):
        assert (tile[4:18, 5:50].max(axis=2) < 70).mean() > 0.5


def test_ghost_layout_draws_both_cars_in_one_view(tmp_path, plant, trajs):
    a, _ = trajs
    shifted = type(a)(a.obs.copy(), a.steer_cmd_rad, a.tyre, a.qpos.copy(), {}, dict(a.info))
    shifted.qpos[:, 1] += 1.5    # a second car 1.5 m to the left
    frames = list(render.comparison_frames([a, shifted], ["a", "b"], plant.model, "chase", W, H, fps=5,
                                           layout="ghost", duration_s=0.4))
    single = list(render.comparison_frames([a], ["a"], plant.model, "chase", W, H, fps=5, duration_s=0.4))
    assert len(frames) == 2 and frames[0].shape == (H, W, 3)
    assert np.abs(frames[1].astype(int) - single[1].astype(int)).sum() > 0


def test_bad_requests_are_refused(tmp_path, plant, trajs):
    with pytest.raises(InputError, match="layout"):
        list(render.comparison_frames(list(trajs), ["a", "b"], plant.model, layout="grid"))
    with pytest.raises(InputError, match="labels"):
        list(render.comparison_frames(list(trajs), ["a"], plant.model))
    with pytest.raises(InputError, match=r"\.mp4"):
        render.write_mp4([np.zeros((4, 4, 3), np.uint8)], tmp_path / "x.avi", fps=5)


def test_frame_indices_sample_the_log_at_the_video_rate():
    idx = render.frame_indices(n_steps=100, control_timestep_s=0.01, fps=25)
    assert len(idx) == 25 and idx[0] == 0 and idx[1] == 4 and idx[-1] == 96


def test_render_command_writes_a_labelled_comparison(tmp_path):
    controllers = pytest.importorskip("neurodob.controllers", reason="neurodob.controllers not available")
    if not hasattr(controllers, "make_controller"):
        pytest.skip("neurodob.controllers.make_controller not available")
    from neurodob.cli import main

    out = tmp_path / "cli.mp4"
    rc = main(["render", "--road", "map1", "--controllers", "lqr,lqr-ff", "--out", str(out), "--duration", "0.5",
               "--fps", "10", "--width", "64", "--height", "48", "--camera", "top"])
    assert rc == 0
    (w, h), frames = _read_mp4(out)
    assert (w, h) == (128, 48) and len(frames) == 5
    assert main(["render", "--road", "map1", "--controllers", "lqr,nope", "--out", str(out), "--duration", "0.5"]) == 2


# ------------------------------------------------------------------ overlays, top-zoom view, file mode
def _centroid_col(mask) -> float:
    cols = np.nonzero(mask)[1]
    assert len(cols) > 0, "colour not found"
    return float(cols.mean())


def _masks(tile):
    r, g, b = (tile[..., i].astype(int) for i in range(3))
    return {"red": (r > 150) & (g < 90) & (b < 90), "blue": (b > 150) & (r < 120),
            "magenta": (r > 150) & (b > 150) & (g < 120)}


def test_top_zoom_draws_the_centreline_and_each_trail_at_its_cars_e_y(plant, trajs):
    a = trajs[0]
    b = type(a)(a.obs.copy(), a.steer_cmd_rad, a.tyre, a.qpos.copy(), {}, dict(a.info))
    b.obs[:, S.E_Y] += 0.5                      # car b's logged path 0.5 m left of car a's
    w, h, view_width_m = 320, 240, 8.0
    frames = list(render.comparison_frames([a, b], ["a", "b"], plant.model, "top-zoom", w, h, fps=5, road=plant.road,
                                           overlays=("centreline", "trails"), top_zoom_width_m=view_width_m))
    tile = frames[-1][:, :w]                    # follows car a, heading up
    ahead, behind = _masks(tile[:40]), _masks(tile[-40:])
    px_per_m = w / view_width_m
    centre = _centroid_col(ahead["magenta"])    # ahead of the car: only the centreline
    assert abs(centre - w / 2) < 2.0            # car a is on the centre (|e_y| < 1 mm)
    assert not ahead["blue"].any()              # no trail ahead of the car
    red, blue = _centroid_col(behind["red"]), _centroid_col(behind["blue"])
    assert abs(red - centre) < 2.0
    assert 0.9 * 0.5 * px_per_m < red - blue < 1.05 * 0.5 * px_per_m   # left of it by 0.5 m (camera at roof height)
    bare = list(render.comparison_frames([a, b], ["a", "b"], plant.model, "top-zoom", w, h, fps=5, road=plant.road,
                                         overlays=(), top_zoom_width_m=view_width_m))[-1][:, :w]
    assert not _masks(bare[:40])["magenta"].any() and not _masks(bare[-40:])["blue"].any()


def test_the_e_y_chart_draws_every_car_up_to_now_with_a_marker(trajs):
    a, b = trajs
    b = type(b)(b.obs.copy(), b.steer_cmd_rad, b.tyre, b.qpos.copy(), {}, dict(b.info))
    b.obs[:, S.E_Y] -= 0.03                     # the two curves apart
    trajs = (a, b)
    chart = render.EyChart(list(trajs), 320, 240, t_end_s=1.0)
    peak_m = max(float(np.abs(tr.obs[:, S.E_Y]).max()) for tr in trajs)
    assert chart.y_max_m == render._nice_ceil(max(0.01, peak_m)) >= peak_m
    blank = np.full((240, 320, 3), 128, np.uint8)
    early, late = chart.draw(blank, 0.25), chart.draw(blank, 0.75)
    assert (blank == 128).all()                 # the input frame is not drawn on
    box = (slice(chart.y0, chart.y0 + chart.h), slice(chart.x0, chart.x0 + chart.w))
    assert (late[:chart.y0] == 128).all()       # an inset: the rest of the frame untouched

    def coloured(img, rgb):
        return (np.abs(img[box].astype(int) - np.array(rgb)).sum(axis=2) < 40).sum()

    for rgb in render.LABEL_RGB[:2]:            # each car's curve grows with time
        assert 0 < coloured(early, rgb) < coloured(late, rgb)

    def marker_col(img):
        white = (img[box].min(axis=2) > 225)
        return int(np.argmax(white[chart.py0 - chart.y0 + 2:chart.py1 - chart.y0 - 2].sum(axis=0)))

    assert abs((marker_col(late) - marker_col(early)) - 0.5 * (chart.px1 - chart.px0)) <= 1.5


def test_a_thumbnail_has_no_chart_a_tile_has_one(plant, trajs):
    a = trajs[0]
    small = [list(render.comparison_frames([a], ["a"], plant.model, "top", 120, 80, fps=5, duration_s=0.2,
                                           overlays=ov))[-1] for ov in ((), ("chart",))]
    assert not render.EyChart.fits(120, 80) and np.array_equal(*small)
    big = [list(render.comparison_frames([a], ["a"], plant.model, "top", 160, 120, fps=5, duration_s=0.2,
                                         overlays=ov))[-1] for ov in ((), ("chart",))]
    changed = np.abs(big[0].astype(int) - big[1].astype(int)).sum(axis=2) > 0
    assert render.EyChart.fits(160, 120) and changed[60:, 80:].mean() > 0.5 and not changed[:60].any()
    with pytest.raises(InputError, match="at least 136x96 px"):
        render.EyChart([a], 120, 80, t_end_s=1.0)


def test_nice_scale_and_overlay_names():
    assert [render._nice_ceil(x) for x in (0.01, 0.0101, 0.03, 0.185, 0.26, 0.51)] == [0.01, 0.02, 0.05, 0.2, 0.5, 1.0]
    assert render.check_overlays("none") == ()
    assert render.check_overlays("trails, chart") == ("trails", "chart")
    with pytest.raises(InputError, match="overlay 'grid': allowed centreline, trails, chart"):
        render.check_overlays("trails,grid")


@pytest.mark.parametrize("umask, mode", [(0o022, 0o644), (0o027, 0o640)])
def test_mp4_files_get_the_usual_mode_under_the_umask(tmp_path, umask, mode):
    import os
    import stat

    old = os.umask(umask)
    try:
        render.write_mp4([np.zeros((16, 16, 3), np.uint8)] * 3, tmp_path / "m.mp4", fps=5)
    finally:
        os.umask(old)
    assert stat.S_IMODE((tmp_path / "m.mp4").stat().st_mode) == mode


def test_render_command_top_zoom_plugins_and_overlays(tmp_path, capsys):
    from pathlib import Path

    from neurodob.cli import main

    plug = Path(__file__).parent / "plugin_drivers.py"
    out = tmp_path / "zoom.mp4"
    rc = main(["render", "--road", "map1", "--controllers", f"lqr,{plug}:Stanley,driver", "--driver",
               f"{plug}:DelayedLinear", "--out", str(out), "--duration", "0.4", "--fps", "5", "--width", "64",
               "--height", "48", "--camera", "top-zoom", "--view-width", "6", "--overlays", "centreline,chart"])
    assert rc == 0, capsys.readouterr().err
    (w, h), frames = _read_mp4(out)
    assert (w, h) == (192, 48) and len(frames) == 2
    text = capsys.readouterr().out
    assert "Stanley" in text and "driver" in text
    for bad in (["--overlays", "grid"], ["--view-width", "0"]):
        assert main(["render", "--road", "map1", "--controllers", "lqr", "--out", str(tmp_path / "b.mp4"),
                     "--duration", "0.2", *bad]) == 2
        err = capsys.readouterr().err.strip()
        assert "\n" not in err and ("overlay" in err or "--view-width" in err), err
    assert not (tmp_path / "b.mp4").exists()
