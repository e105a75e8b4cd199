"""``neurodob stability``: Theorem 1 for a model on a road, and the local-linear check beyond it.

Theorem 1 (:mod:`neurodob.learning.stability`): Schur check of ``Phi - Gamma K``, Lyapunov constants,
ultimate bound eta(eps1, eps2). It treats the compensation as a bounded disturbance, so it passes
every clamped model. Beside it, the local linear loop with the network's Jacobian and the plant's
actuator delay and lag (:mod:`neurodob.learning.safeguard`): ``local_spectral_radius_max`` and the
fraction of states with radius >= 1, over the training states stored in the checkpoint and along a
closed-loop run of LQR+NeuroDOB on the road, and with ``--driver D`` (a profile, a YAML file or a
plug-in ``FILE.py:Class``) over the states of that driver's own drive of the road: the states a model
trained on that driver is asked about. Exit code 1 when Theorem 1's loop is not Schur or any checked
state has a local radius >= 1.

The plant is ``--plant``, else the one the model's training data were collected on (a recorded plant
that does not load is an error naming the checkpoint, never a silent fallback), else ``default``.
"""
from __future__ import annotations

HELP = ("Theorem 1 for a trained model on a road (Schur check, ultimate bound eta), and the local spectral "
        "radius of the loop with the network's Jacobian and the actuator (training states, a closed-loop run)")


def configure(parser) -> None:
    parser.add_argument("--model", required=True, metavar="FILE", help="NeuroDOB checkpoint (its epsilon1)")
    parser.add_argument("--road", required=True, metavar="ROAD", help="road name or YAML (eps2 = V_x max|curvature|)")
    parser.add_argument("--plant", default=None, help="plant profile (default: the one the training data were collected on, else default)")
    parser.add_argument("--epsilon1", type=float, default=None, metavar="RAD", help="override the model's epsilon1")
    parser.add_argument("--duration", type=float, default=None, metavar="S",
                        help="closed-loop run for the local check [s] (default: the whole road)")
    parser.add_argument("--seed", type=int, default=0, metavar="N", help="seed of the closed-loop run")
    parser.add_argument("--driver", default=None, metavar="D",
                        help="also check the states of this driver's drive of the road: profile (D0 ... D9), YAML "
                             "file or plug-in FILE.py:Class (same duration and seed)")
    parser.add_argument("--json", action="store_true", help="print JSON")


def format_report(r: dict) -> str:
    lines = [f"closed loop Phi - Gamma K: spectral radius {r['spectral_radius']:.6f} "
             f"({'Schur' if r['schur'] else 'NOT Schur'})"]
    if not r["schur"]:
        return "\n".join(lines)
    lines += [
        f"Lyapunov (Q0 = I): lambda(P) in [{r['lambda_min_P']:.4g}, {r['lambda_max_P']:.4g}], residual {r['lyapunov_residual']:.1e}",
        f"alpha {r['alpha']:.4g}  beta {r['beta']:.4g}  gamma {r['gamma']:.4g}  delta {r['delta']:.4g}  "
        f"c1 {r['c1']:.4g}  c2 {r['c2']:.4g}",
        f"epsilon1 {r['epsilon1_rad']:.4g} rad, epsilon2 {r['epsilon2_radps']:.4g} rad/s "
        f"(V_x {r['speed_mps']:.3f} m/s x max|curvature| {r['max_abs_curvature_1pm']:.4g} 1/m)",
        f"ultimate bound on ||x|| (Lyapunov, Theorem 1): eta = {r['eta_lyapunov']:.4g}",
    ]
    if r["eta_l1"] is not None:
        p = r["l1_per_state"]
        lines.append(f"ultimate bound on ||x|| (reachable set, l1 gain, tighter): {r['eta_l1']:.4g}; per state: "
                     f"|e_y| <= {p['e_y']:.4g} m, |e_y_dot| <= {p['e_y_dot']:.4g} m/s, |e_psi| <= {p['e_psi']:.4g} rad, "
                     f"|e_psi_dot| <= {p['e_psi_dot']:.4g} rad/s")
    return "\n".join(lines)


def format_local(r: dict) -> str:
    """Text of the local-linear check."""
    loop = r["loop"]
    lines = [f"local linear loop (network Jacobian, actuator delay {loop['delay_s']:.3g} s = {loop['delay_steps']} "
             f"periods, lag {loop['lag_s']:.3g} s):"]
    parts = [("training", "training states"), ("closed_loop", f"closed-loop run of {r['road']}")]
    if r.get("driver") is not None:
        parts.append(("driver", f"drive of {r['driver_name']} on {r['road']}"))
    for key, what in parts:
        t = r[key]
        if t is None or not t.get("n_states"):
            lines.append(f"  {what}: not available" + (" (the checkpoint stores none; retrain to add them)"
                                                       if key == "training" else ""))
            continue
        lines.append(f"  {what}: local_spectral_radius_max {t['local_spectral_radius_max']:.6f}, "
                     f"fraction with radius >= 1: {t['fraction_radius_at_least_1']:.4f} of {t['n_states']}"
                     + (f" ({t['termination']})" if t.get("termination") else ""))
    return "\n".join(lines)


def run(args) -> int:
    from neurodob.io import json_text

    from neurodob.config import check_range
    from neurodob.road.geometry import load_road
    from neurodob.vehicle.plant_config import load_plant

    if args.duration is not None:
        check_range("--duration", args.duration, 0.0, 1e5, lo_open=True)
    check_range("--seed", args.seed, 0, 2**63 - 1)
    from neurodob.learning.stability import EPSILON1_MAX_RAD

    if args.epsilon1 is not None:
        check_range("--epsilon1", args.epsilon1, 0.0, EPSILON1_MAX_RAD, lo_open=True)
    road = load_road(args.road)   # the YAML files before torch and the simulator are imported
    given_plant = None if args.plant is None else load_plant(args.plant)
    drv_spec = None
    if args.driver is not None:
        from neurodob.controllers.driver import load_driver

        drv_spec = load_driver(args.driver)
    from neurodob.controllers.lqr import design_lqr
    from neurodob.controllers.neurodob import NeuroDOBController
    from neurodob.learning.runtime import FoldedMLP
    from neurodob.learning.safeguard import radius_summary, local_radii
    from neurodob.learning.stability import stability_report
    from neurodob.learning.train import load_checkpoint
    from neurodob.commands.common import data_plant
    from neurodob.sim.safeguard import local_stability_along_run, plant_loop
    from neurodob.vehicle.bicycle import BicycleModel
    from neurodob.vehicle.plant import Plant

    ckpt = load_checkpoint(args.model)
    plant_cfg = data_plant(ckpt, source=args.model) if given_plant is None else given_plant
    model = BicycleModel.from_plant(plant_cfg)
    K = design_lqr(model)
    eps1 = float(ckpt["epsilon1_rad"] if args.epsilon1 is None else args.epsilon1)
    kmax = float(road.max_abs_curvature_1pm)
    rep = stability_report(model, K, eps1, model.vx_mps * kmax)
    rep.update(model_file=str(args.model), road=road.name, plant=plant_cfg.name, speed_mps=model.vx_mps,
               max_abs_curvature_1pm=kmax)
    loop = plant_loop(plant_cfg)
    net = FoldedMLP.from_checkpoint(ckpt)
    training = None
    if ckpt.get("stability_states") is not None:
        states = ckpt["stability_states"]
        states = states.numpy() if hasattr(states, "numpy") else states
        training = radius_summary(local_radii(net, states, loop, eps1))
    ctl = NeuroDOBController(net, loop.K, eps1, ts_s=model.ts_s)
    plant = Plant(plant_cfg, road=road)
    run_rep = local_stability_along_run(ctl, plant, args.duration, args.seed, loop=loop)
    run_rep.pop("radius_series")
    local = {"loop": loop.describe(), "training": training, "closed_loop": run_rep, "road": road.name}
    parts = [("training", training), ("closed_loop", run_rep)]
    if drv_spec is not None:
        local["driver"] = _driver_states(drv_spec, plant, net, ctl, loop, eps1, args.duration, args.seed)
        local["driver_name"] = str(args.driver)
        parts.append(("driver", local["driver"]))
    rep["local"] = local
    for key, part in parts:
        rep[f"local_spectral_radius_max_{key}"] = None if part is None else part["local_spectral_radius_max"]
        rep[f"fraction_radius_at_least_1_{key}"] = None if part is None else part["fraction_radius_at_least_1"]
    print(json_text(rep, indent=2) if args.json else format_report(rep) + "\n" + format_local(local))
    flagged = any(p and p.get("fraction_radius_at_least_1") for _, p in parts)
    return 0 if rep["schur"] and not flagged else 1


def _driver_states(spec, plant, net, ctl, loop, eps1: float, duration_s, seed: int) -> dict:
    """:func:`~neurodob.learning.safeguard.radius_summary` over the states of driver ``spec``'s own drive of
    ``plant``'s road (the LQR in shadow, as when data are collected), plus its ``termination``."""
    from neurodob.controllers.driver import make_driver
    from neurodob.controllers.lqr import LQRController
    from neurodob.learning.features import feature_matrix
    from neurodob.learning.safeguard import local_radii, radius_summary
    from neurodob.sim.collect import trajectory_columns
    from neurodob.sim.rollout import rollout
    from neurodob.vehicle.bicycle import BicycleModel

    drv = make_driver(spec, plant.cfg)
    traj = rollout(drv, plant=plant, duration_s=duration_s, seed=seed,
                   shadow={"lqr": LQRController(BicycleModel.from_plant(plant.cfg))}, record_qpos=False)
    cols = trajectory_columns(traj, traj.shadow_steer_rad["lqr"], traj.steer_cmd_rad)
    S = feature_matrix(cols, ctl.features, dt_s=plant.control_timestep_s)
    out = radius_summary(local_radii(net, S, loop, eps1))
    out["termination"] = traj.info["termination"]
    return out
