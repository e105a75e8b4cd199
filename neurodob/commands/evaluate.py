"""``neurodob evaluate``: one closed-loop run of a controller on a road; prints tracking metrics.

With ``--driver D`` and a controller other than ``driver``, the driver runs in shadow on the same
states (it sees every observation but does not act), and ``rmse_steer_vs_driver_rad`` compares the
controller's steering with the driver's, as the paper compares steering against its driver.

With ``--driver D`` (any controller, the driver itself included) the driver also drives the same road,
plant and seed itself, with and without its motor noise, and the run is compared with those drives
along the road (:mod:`neurodob.sim.imitation`): ``rmse_e_y_vs_driver_m`` and
``rmse_steer_vs_driver_own_rad`` against the quiet drive, the ``..._noisy_...`` keys against the noisy
one, and the driver's own noisy-to-quiet distance (``driver_noisy_vs_quiet_*``) as the floor. Every
run reports ``steer_power_above_2hz_fraction``, a limit-cycle detector, and the speed's distance to the set
speed (``rmse_speed_error_mps``, ``max_abs_speed_error_mps``). ``--speed-tracking`` lets
:class:`neurodob.controllers.speed.SpeedTracking` command the acceleration (the plant's speed hold then rests).
"""
from __future__ import annotations

HELP = "one closed-loop run of a controller on a road; prints e_y / e_psi / steering metrics"

_KEYS = ("rmse_e_y_m", "max_abs_e_y_m", "rmse_e_psi_rad", "max_abs_e_psi_rad", "rmse_steer_rad",
         "rms_steer_rate_radps", "steer_power_above_2hz_fraction", "rmse_steer_vs_driver_rad",
         "rmse_e_y_vs_driver_m", "rmse_steer_vs_driver_own_rad", "rmse_e_y_vs_driver_noisy_m",
         "rmse_steer_vs_driver_noisy_own_rad", "driver_noisy_vs_quiet_e_y_m", "driver_noisy_vs_quiet_steer_rad",
         "driver_rms_steer_rate_radps", "driver_quiet_rms_steer_rate_radps", "rmse_speed_error_mps",
         "max_abs_speed_error_mps", "rmse_estimate_e_y_m", "rmse_measurement_e_y_m", "lane_lost_fraction",
         "nees_mean", "nees_dof", "duration_s", "realtime_factor")


def configure(parser) -> None:
    """Add the command's arguments to ``parser``."""
    parser.add_argument("--road", required=True, metavar="ROAD",
                        help="built-in road name (map1, map2, ...) or a road YAML file")
    parser.add_argument("--controller", required=True, metavar="NAME",
                        help="lqr, lqr-ff, dob, dob-known-curvature, lqr-ff-dob, preview, preview-dob, driver, neurodob, "
                             "or a plug-in FILE.py:Class / package.module:Class (a neurodob.Controller)")
    parser.add_argument("--driver", default=None, metavar="D",
                        help="driver profile (D0 ... D9), YAML file or plug-in FILE.py:Class: the controller for --controller driver, "
                             "else run in shadow for rmse_steer_vs_driver_rad")
    parser.add_argument("--model", default=None, metavar="FILE", help="NeuroDOB checkpoint (--controller neurodob)")
    parser.add_argument("--plant", default="default", metavar="P", help="plant profile or YAML file (default: default)")
    parser.add_argument("--speed-profile", choices=["constant", "curves"], default=None,
                        help="override the plant's speed profile: constant, or braking into curves (speed.profile)")
    parser.add_argument("--lat-accel-limit", type=float, default=None, metavar="A",
                        help="lateral-acceleration limit of the curves profile [m/s^2] (speed.lat_accel_limit_mps2)")
    parser.add_argument("--speed-tracking", action="store_true",
                        help="the speed follows the set speed through an acceleration command (SpeedTracking) "
                             "instead of the plant's speed hold")
    parser.add_argument("--duration", type=float, default=None, metavar="S",
                        help="simulated time [s] (default: until the end of the road)")
    parser.add_argument("--seed", type=int, default=0, metavar="N", help="seed of plant, controller and driver noise")
    parser.add_argument("--sensors", default=None, metavar="NAME|FILE",
                        help="sensor profile the controllers read through: ideal, production, degraded or a YAML "
                             "file (default: none, the true state; ideal gives the same numbers through the sensors)")
    parser.add_argument("--json", action="store_true", help="print one JSON object instead of text")


def evaluate(road, controller: str, driver=None, model=None, plant="default", duration_s=None, seed: int = 0,
             speed_profile: str | None = None, lat_accel_limit_mps2: float | None = None,
             speed_tracking: bool = False, sensors=None) -> dict:
    """Run once and return the metrics of :func:`neurodob.sim.rollout.trajectory_metrics` plus the run's settings.

    ``sensors``: a sensor profile name or file (None: the controller reads the true state); the run then
    also reports :func:`neurodob.sensing.sensing_metrics` (estimate and camera against the truth, NEES)."""
    from neurodob.config import check_range
    from neurodob.vehicle.plant_config import load_plant
    from neurodob.road.geometry import load_road, run_reach_m

    if duration_s is not None:
        check_range("--duration", duration_s, 0.0, 1e5, lo_open=True)
    check_range("--seed", seed, 0, 2**63 - 1)
    road_obj = load_road(road, reach_m=run_reach_m(duration_s))   # a long road only as far as the run can get
    cfg = load_plant(plant)
    from neurodob.controllers.driver import load_driver

    drv = None if driver is None else load_driver(driver)
    from neurodob.sensing import load_sensors

    sens = None if sensors is None else load_sensors(sensors)
    # the simulator (numba, MuJoCo) after the road, plant and driver files are read: a bad file costs no imports
    from neurodob.controllers import make_controller
    from neurodob.sim.imitation import imitation_metrics, reference_drives
    from neurodob.sim.rollout import MIN_METRIC_STEPS, rollout, speed_metrics, trajectory_metrics
    from neurodob.vehicle.plant import Plant

    if speed_profile is not None:
        cfg = cfg.replace(**{"speed.profile": speed_profile})
    if lat_accel_limit_mps2 is not None:
        cfg = cfg.replace(**{"speed.lat_accel_limit_mps2": lat_accel_limit_mps2})
    min_s = MIN_METRIC_STEPS * cfg.simulation.control_timestep_s
    if duration_s is not None and duration_s < min_s - 1e-12:  # refused before the run: nothing to measure
        check_range("--duration", duration_s, min_s, 1e5)
    ctrl = make_controller(controller, plant=cfg, driver=drv, model=model)
    if speed_tracking:
        from neurodob.controllers.speed import SpeedTracking

        ctrl = SpeedTracking(ctrl, cfg)
    shadow = {}
    if drv is not None and controller != "driver":
        shadow["driver"] = make_controller("driver", plant=cfg, driver=drv)
    plant_obj = Plant(cfg, road=road_obj)
    traj = rollout(ctrl, plant=plant_obj, duration_s=duration_s, seed=seed, shadow=shadow, record_qpos=False,
                   sensors=sens)
    out = trajectory_metrics(traj)
    if sens is not None:
        from neurodob.sensing import sensing_metrics

        out.update(sensing_metrics(traj))
    out.update(speed_metrics(traj, plant_obj))
    if drv is not None:
        out.update(imitation_metrics(traj, *reference_drives(drv, plant_obj, duration_s, seed)))
    out.update({"road": road_obj.name, "controller": getattr(ctrl, "name", controller), "plant": cfg.name,
                "driver": None if driver is None else str(driver), "seed": seed,
                "sensors": None if sens is None else sens.name})
    return out


def format_metrics(res: dict) -> str:
    """Text report of :func:`evaluate`'s result."""
    head = (f"{res['controller']} on {res['road']} (plant {res['plant']}, seed {res['seed']}"
            + (f", driver {res['driver']}" if res.get("driver") else "") + f"): "
            f"{res['duration_s']:.1f} s, {res.get('termination')}")
    lines = [head]
    for k in _KEYS:
        if k in res and res[k] is not None:
            lines.append(f"  {k:26s} {res[k]:.6g}")
    return "\n".join(lines)


def run(args) -> int:
    """Entry point of ``neurodob evaluate``."""
    from neurodob.errors import ConfigError
    from neurodob.io import json_text

    if args.model is not None and args.controller != "neurodob":
        raise ConfigError(f"--model applies only to --controller neurodob, not {args.controller!r}")
    res = evaluate(args.road, args.controller, driver=args.driver, model=args.model, plant=args.plant,
                   duration_s=args.duration, seed=args.seed, speed_profile=args.speed_profile,
                   lat_accel_limit_mps2=args.lat_accel_limit, speed_tracking=args.speed_tracking,
                   sensors=args.sensors)
    print(json_text(res, indent=2, sort_keys=True) if args.json else format_metrics(res))
    return 0
