"""The closed-loop section's units of work (picklable jobs, resolved in the worker) and their functions:
our learner on one driver and road (:class:`LearnJob`), one drive (:class:`DriveJob`), one local-linear
check (:class:`StabilityJob`); the drivers ours imitates and the seeded test roads."""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

__all__ = ["LearnJob", "DriveJob", "StabilityJob", "learn_job", "drive_job", "stability_job", "ours_drivers",
           "seeded_test_roads", "REPRO_RECIPES", "PERTURB_RAD"]

# the candidates the reproduction's learner chooses between (the (64, 64) MLP candidate of `neurodob learn`
# costs about a minute per model on two cores; tools/driver_families.py runs all three)
REPRO_RECIPES = ("linear", "linear-history")
# the perturbation floor: each driver's noise-free drive against the same drive with this much band-limited noise
# added at the wheel -- 0.1 mrad (1 Hz), a fifth of the production steering sensor's resolution (0.5 mrad) and
# a twentieth of the motor noise of the noisy built-in drivers (1.5-2 mrad): how far an imperceptible difference
# moves the drive. A driver whose drive moves that far is unpredictable to that precision by any model.
PERTURB_RAD = 1e-4
PERTURB_BANDWIDTH_HZ = 1.0


@dataclass(frozen=True)
class LearnJob:
    """``learn`` for one driver on one road with one seed; the selected model saved to ``out``."""

    driver: str
    road: str
    plant: str
    seed: int
    rounds: int
    duration_s: float | None
    out: str
    sensors: str | None = None


@dataclass(frozen=True)
class DriveJob:
    """One closed-loop drive of ``road``: ``kind`` is ``model`` (``model`` a checkpoint), ``driver``
    (``driver``'s drive; ``quiet``: with its noise off; ``perturb_rad``: plus a perturbation at the wheel,
    :class:`~neurodob.sim.aggregation.NoisyDriver`, seeded by ``seed``), or a registry controller name (``lqr``, ``lqr-ff``)."""

    road: str
    plant: str
    seed: int
    duration_s: float | None
    kind: str
    model: str | None = None
    driver: str | None = None
    quiet: bool = False
    sensors: str | None = None
    perturb_rad: float = 0.0   # ``driver`` only: band-limited noise of this std [rad] (1 Hz) added at the wheel


@dataclass(frozen=True)
class StabilityJob:
    """The local-linear check of ``model``: at the states of the datasets ``data`` and along a drive of ``road``."""

    model: str
    data: tuple[str, ...]
    road: str
    plant: str
    seed: int
    duration_s: float | None


def _cfg_road(plant: str, road: str):
    from neurodob.experiments.plants import plant_for
    from neurodob.road.geometry import load_road
    from neurodob.vehicle.plant_config import load_plant

    cfg, r = load_plant(plant), load_road(road)
    return cfg, r, plant_for(cfg, r)


def state_ranges(paths) -> dict:
    from neurodob.learning.dataset import load_dataset

    ey = np.concatenate([load_dataset(p)["e_y"] for p in paths])
    ep = np.concatenate([load_dataset(p)["e_psi"] for p in paths])
    return {"e_y_m": [float(ey.min()), float(ey.max())], "e_psi_rad": [float(ep.min()), float(ep.max())]}


def learn_job(job: LearnJob) -> dict:
    from neurodob.controllers.driver import load_driver
    from neurodob.experiments.plants import plant_for
    from neurodob.experiments.reproduce.jobs import sensors_of
    from neurodob.learning.train import save_checkpoint
    from neurodob.sim.aggregation import LearnConfig, learn

    cfg, road, _ = _cfg_road(job.plant, job.road)
    rounds_dir = Path(job.out).with_name(Path(job.out).name + ".rounds")
    ck = learn([road], load_driver(job.driver), cfg, rounds_dir,
               LearnConfig(rounds=job.rounds, duration_s=job.duration_s, recipes=REPRO_RECIPES),
               seed=job.seed, progress=False, plant_for=plant_for, sensors=sensors_of(job.sensors))
    save_checkpoint(ck, job.out)
    data = sorted(str(p) for p in rounds_dir.glob("round*_*.npz"))
    return {"path": job.out, "selected_round": ck["learn"]["selected_round"], "data": data,
            "recipe": ck["learn"]["recipe"] + (" → plain LQR" if (ck["learn"].get("plain_lqr") or {}).get("returned") else ""),
            "validation_roads": ck["learn"]["validation_roads"],
            "rounds": [{"round": r["round"], "rows": r["rows"],
                        "rmse_e_y_vs_driver_m": r["mean_rmse_e_y_vs_driver_m"]} for r in ck["learn"]["rounds"]],
            "training_states": state_ranges(data)}


def drive_job(job: DriveJob) -> dict:
    """Metrics and the trajectory (obs and commands, for the distances computed afterwards)."""
    from neurodob.controllers import load_driver, make_controller
    from neurodob.controllers.driver import make_driver
    from neurodob.experiments.reproduce.jobs import sensors_of
    from neurodob.sim.rollout import rollout, trajectory_metrics

    cfg, _, plant = _cfg_road(job.plant, job.road)
    if job.kind == "driver":
        ctrl = make_driver(load_driver(job.driver), cfg)
        ctrl = ctrl.quiet() if job.quiet else ctrl
        if job.perturb_rad > 0.0:
            from neurodob.sim.aggregation import NoisyDriver

            ctrl = NoisyDriver(ctrl, job.perturb_rad, PERTURB_BANDWIDTH_HZ, cfg.simulation.control_timestep_s,
                                sync=False)
    else:
        ctrl = make_controller("neurodob" if job.kind == "model" else job.kind, plant=cfg, model=job.model)
    traj = rollout(ctrl, plant=plant, duration_s=job.duration_s, seed=job.seed, record_qpos=False,
                   sensors=sensors_of(job.sensors))
    return {"job": job, "metrics": trajectory_metrics(traj), "trajectory": traj}


def stability_job(job: StabilityJob) -> dict:
    from neurodob.controllers.neurodob import NeuroDOBController
    from neurodob.learning.dataset import load_dataset, preprocess
    from neurodob.learning.safeguard import local_radii, radius_summary
    from neurodob.learning.train import load_checkpoint
    from neurodob.sim.safeguard import local_stability_along_run, plant_loop

    cfg, _, plant = _cfg_road(job.plant, job.road)
    loop = plant_loop(cfg)
    ckpt = load_checkpoint(job.model)
    ctl = NeuroDOBController.from_checkpoint(job.model, cfg)
    pre = preprocess([load_dataset(p) for p in job.data], ckpt["features"], z_max=None)
    S = pre.X[np.linspace(0, len(pre.X) - 1, min(len(pre.X), 2000)).round().astype(int)]
    training = radius_summary(local_radii(ctl.net, S, loop, ctl.epsilon1_rad))
    run = local_stability_along_run(ctl, plant, job.duration_s, job.seed, every=2, loop=loop)
    run.pop("radius_series")
    return {"training": training, "closed_loop": run}


def ours_drivers(c) -> tuple:
    """The drivers our learner imitates: the cases' driver (when it is not among them), the paper's personal
    drivers, then the other families'."""
    first = () if c.driver in c.drivers else (c.driver,)
    return first + tuple(c.drivers) + tuple(d for d in c.family_drivers if d not in c.drivers and d != c.driver)


def seeded_test_roads(c, out: Path) -> list[str]:
    """``c.closed_loop_test_roads`` seeded roads of the test road's family, written as road files under
    ``out/roads`` (their paths returned). Seeds from ``SeedSequence([base_seed, 0x74657374])`` ("test"),
    apart from the learner's validation roads ("val")."""
    import dataclasses

    from neurodob.io import atomic_write
    from neurodob.road.geometry import generate_road_spec, load_road, road_family, road_spec_to_yaml

    fam = road_family(load_road(c.personal_test_road))
    ss = np.random.SeedSequence([int(c.base_seed), 0x74657374])
    paths = []
    for j, child in enumerate(ss.spawn(c.closed_loop_test_roads)):
        name = f"{c.personal_test_road}_test{j}"
        spec = generate_road_spec(dataclasses.replace(fam, name=name), child)
        text = road_spec_to_yaml(spec, f"seeded test road {j} of {c.personal_test_road}'s family (closed-loop section)")
        paths.append(str(atomic_write(Path(out) / "roads" / f"{name}.yaml", lambda fh: fh.write(text), mode="w")))
    return paths
