"""``neurodob render``: the same road driven by 1-3 controllers, rendered headless to one MP4.

The rendering backend is checked first (:func:`neurodob.gl.check_backend`: a tiny GL context draws one
frame): without a working one the command fails in one line naming the fix, in about a second,
before anything is simulated or written. Each controller then runs on its own copy of the plant
with the same seed (lean runner, no rendering in the loop); the logged poses are rendered offscreen
(EGL where ``MUJOCO_GL`` is unset and no display is present, else as ``MUJOCO_GL`` says) either side
by side (``--layout side``: one tile per controller, the video is N tiles wide) or as ghost cars in
one view (``--layout ghost``: the first controller's car opaque and followed by the camera, the
others translucent). Every tile or car is labelled with its controller and live e_y; by default the
lane centreline, every car's driven trail (in its label colour) and an inset chart of each car's e_y
against time are drawn (``--overlays``). ``--camera top-zoom`` looks straight down on the followed
car, heading up, ``--view-width`` metres of ground across the tile (8 m: 5 cm of e_y is 4 px at 640 px).
"""
from __future__ import annotations

HELP = "render 1-3 controllers on the same road to an MP4 (side by side or as ghost cars), headless"


def configure(parser) -> None:
    """Add the command's arguments to ``parser``."""
    parser.add_argument("--road", required=True, metavar="ROAD", help="built-in road name (map1, ...) or road YAML file")
    parser.add_argument("--controllers", required=True, metavar="A,B[,C]",
                        help="comma-separated controller names (lqr, lqr-ff, dob, dob-known-curvature, lqr-ff-dob, preview, preview-dob, driver, neurodob) or plug-ins FILE.py:Class")
    parser.add_argument("--out", required=True, metavar="FILE.mp4", help="output video (written atomically)")
    parser.add_argument("--duration", type=float, default=20.0, metavar="S", help="simulated and shown time [s] (default 20)")
    parser.add_argument("--camera", choices=("chase", "top", "top-zoom", "rear", "side"), default="chase",
                        help="camera: chase (rides with the car), top, top-zoom (straight down on the car, heading up, "
                             "--view-width across), rear or side (level horizon: shows bank and grade); default chase")
    parser.add_argument("--view-width", type=float, default=8.0, metavar="M",
                        help="ground shown across a tile by --camera top-zoom [m] (default 8)")
    parser.add_argument("--overlays", default="centreline,trails,chart", metavar="LIST",
                        help="comma-separated: centreline (lane centre on the road), trails (each car's driven path, "
                             "its colour), chart (e_y of every car against time, inset); or none "
                             "(default centreline,trails,chart)")
    parser.add_argument("--layout", choices=("side", "ghost"), default="side", help="tiles or ghost cars (default side)")
    parser.add_argument("--plant", default="default", metavar="P", help="plant profile or YAML file (default: default)")
    parser.add_argument("--driver", default=None, metavar="D", help="driver profile, YAML file or plug-in FILE.py:Class for the 'driver' controller (default D0)")
    parser.add_argument("--model", default=None, metavar="FILE", help="NeuroDOB checkpoint (for 'neurodob')")
    parser.add_argument("--fps", type=float, default=30.0, metavar="N", help="video frame rate (default 30)")
    parser.add_argument("--width", type=int, default=640, metavar="PX", help="tile width [px] (default 640, made even)")
    parser.add_argument("--height", type=int, default=480, metavar="PX", help="tile height [px] (default 480, made even)")
    parser.add_argument("--seed", type=int, default=0, metavar="N", help="seed of plant and controller noise")
    parser.add_argument("--sensors", default=None, metavar="NAME|FILE",
                        help="sensor profile the controllers read through: ideal, production, degraded or a YAML "
                             "file (default: none, the true state; ideal gives the same numbers through the sensors)")


def run(args) -> int:
    """Run the controllers, render, print a one-line summary."""
    from neurodob.config import check_range
    from neurodob.errors import InputError

    names = [c.strip() for c in args.controllers.split(",") if c.strip()]
    if not 1 <= len(names) <= 3:
        raise InputError(f"--controllers {args.controllers!r}: give 1 to 3 comma-separated names")
    check_range("--duration", args.duration, 0.0, 3600.0, lo_open=True)
    check_range("--fps", args.fps, 1.0, 120.0)
    check_range("--width", args.width, 16, 3840)
    check_range("--height", args.height, 16, 2160)
    check_range("--view-width", args.view_width, 0.5, 500.0)
    from neurodob.io import check_output

    check_output(args.out, inputs=[args.road, args.plant, args.driver, args.model, args.sensors], what="--out",
                 suffix=".mp4")
    from neurodob import gl

    gl.check_backend()  # one line with the fix, before MuJoCo's rendering is needed (or MuJoCo is imported)

    from neurodob.vehicle.plant_config import load_plant
    from neurodob.road.geometry import load_road, run_reach_m

    cfg = load_plant(args.plant)   # the files first: a bad one costs no simulator imports
    road = load_road(args.road, reach_m=run_reach_m(args.duration))   # a long road only as far as the run gets
    from neurodob.sensing import load_sensors

    sensors = None if args.sensors is None else load_sensors(args.sensors)
    from neurodob.sim import render

    overlays = render.check_overlays(args.overlays)
    from neurodob.controllers import make_controller
    from neurodob.vehicle.plant import Plant
    from neurodob.sim.rollout import rollout, trajectory_metrics

    plant = Plant(cfg, road)
    trajs, labels = [], []
    # all names checked first; the driver and the checkpoint go only to the controllers that take them
    ctrls = [make_controller(name, plant=cfg, driver=args.driver if name == "driver" else None,
                             model=args.model if name == "neurodob" else None) for name in names]
    for name, ctrl in zip(names, ctrls):
        tr = rollout(ctrl, plant=plant, duration_s=args.duration, seed=args.seed, sensors=sensors)
        m = trajectory_metrics(tr)
        print(f"{name:12s} rmse_e_y {m['rmse_e_y_m']:.4f} m  max_e_y {m['max_abs_e_y_m']:.4f} m  "
              f"({tr.info['termination']})")
        trajs.append(tr)
        labels.append(name if sensors is None else f"{name} ({sensors.name} sensors)")
    out = render.render_comparison(trajs, labels, cfg, road, args.out, camera=args.camera, width=args.width,
                                   height=args.height, fps=args.fps, layout=args.layout, duration_s=args.duration,
                                   overlays=overlays, top_zoom_width_m=args.view_width)
    print(f"wrote {out['path']}: {out['frames']} frames {out['width']}x{out['height']} at {args.fps:g} fps "
          f"({out['render_fps']:.0f} views/s rendering, {out['wall_s']:.1f} s total)")
    return 0
