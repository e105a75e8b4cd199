"""``neurodob collect``: driver-in-the-loop data (e_y, ė_y, e_ψ, ė_ψ, δ_LQR in shadow, δ_d) to a dataset file."""
from __future__ import annotations

HELP = "drive a road with a surrogate driver and log the NeuroDOB training data (written atomically)"


def configure(parser) -> None:
    parser.add_argument("--road", required=True, help="built-in road name or road YAML file")
    parser.add_argument("--driver", default="D0", help="driver profile name, YAML file or plug-in FILE.py:Class (default D0)")
    parser.add_argument("--plant", default="default", help="plant profile name or YAML file")
    parser.add_argument("--duration", type=float, default=None, help="simulated seconds (default: the whole road)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--sensors", default=None, metavar="NAME|FILE",
                        help="sensor profile the shadow LQR and the logged signals go through: ideal, production, degraded or a YAML "
                             "file (default: none, the true state; ideal gives the same numbers through the sensors)")
    parser.add_argument("--out", required=True, help="output .npz dataset")


def run(args) -> int:
    from neurodob.config import check_range
    from neurodob.io import output
    from neurodob.road.geometry import load_road
    from neurodob.vehicle.plant_config import load_plant

    if args.duration is not None:
        check_range("--duration", args.duration, 0.0, 3600.0, lo_open=True)
    check_range("--seed", args.seed, 0, 2**63 - 1)
    with output(args.out, inputs=[args.road, args.driver, args.plant, args.sensors], what="--out") as out:
        from neurodob.controllers.driver import load_driver

        from neurodob.road.geometry import run_reach_m

        road = load_road(args.road, reach_m=run_reach_m(args.duration))   # a long road only as far as the run gets
        driver, plant = load_driver(args.driver), load_plant(args.plant)
        from neurodob.sensing import load_sensors

        sensors = None if args.sensors is None else load_sensors(args.sensors)
        # the simulator (numba, MuJoCo) after the files are read: a bad file costs no imports
        from neurodob.learning.dataset import MIN_ROWS, save_dataset
        from neurodob.sim.collect import collect

        if args.duration is not None:  # a dataset needs rows: refuse a run shorter than the minimum up front
            check_range("--duration", args.duration, MIN_ROWS * plant.simulation.control_timestep_s, 3600.0)
        columns, meta = collect(road, driver, plant, args.duration, args.seed, sensors=sensors)
        path = save_dataset(out.path, columns, meta)
    print(f"wrote {path}: {len(columns['time_s'])} samples, {meta['duration_s']:.1f} s of {meta['driver']} "
          f"on {meta['road']} ({meta['termination']})")
    return 0
