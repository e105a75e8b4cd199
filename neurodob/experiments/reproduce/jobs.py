"""The reproduction's jobs: one small frozen dataclass per unit of work (picklable: it crosses to a worker
process) and one top-level function that runs it. Names (road, plant, driver) are resolved in the worker,
once per job; plants come from the experiments' one cache (:mod:`neurodob.experiments.plants`)."""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field


@dataclass(frozen=True)
class CollectJob:
    """``driver`` on ``road`` in ``plant`` for ``duration_s`` [s] (None: the whole road), saved to ``out``."""

    road: str
    driver: str
    plant: str
    duration_s: float | None
    seed: int
    out: str
    sensors: str | None = None


@dataclass(frozen=True)
class TrainJob:
    """A NeuroDOB network trained on the dataset files ``data`` (only the first ``time_fraction`` of each
    when given), with the paper's five inputs plus ``extra_features``, saved to ``out``."""

    data: tuple[str, ...]
    seed: int
    max_epochs: int
    out: str
    time_fraction: float | None = None
    extra_features: tuple[str, ...] = ()


@dataclass(frozen=True)
class EvalJob:
    """One closed-loop run of ``controller`` on ``road`` (``model``: the checkpoint for ``neurodob``), with
    ``shadow_drivers`` steering in shadow; ``keep``: return the trajectory (for figures and the video)."""

    case: str
    road: str
    controller: str
    plant: str
    driver: str
    seed: int
    duration_s: float | None
    model: str | None = None
    shadow_drivers: tuple[str, ...] = ()
    keep: bool = False
    sensors: str | None = None


@dataclass(frozen=True)
class EvalResult:
    """What an :class:`EvalJob` gives back: its job, the :func:`trajectory_metrics` and, if kept, the run."""

    job: EvalJob
    metrics: dict
    trajectory: object = field(default=None, compare=False)  # neurodob.sim.rollout.Trajectory or None


@dataclass(frozen=True)
class PersonalJob:
    """The network ``model`` replayed open loop on each held-out dataset of ``logs``."""

    model: str
    logs: tuple[str, ...]


def cpu_time_s() -> float:
    """CPU time [s] of this process and its finished children (user + system)."""
    import resource

    own, kids = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return own.ru_utime + own.ru_stime + kids.ru_utime + kids.ru_stime


def sensors_of(name: str | None):
    """The :class:`~neurodob.sensing.SensorConfig` a job's ``sensors`` names (None: the true state)."""
    if name is None:
        return None
    from neurodob.sensing import load_sensors

    return load_sensors(name)


def _plant(plant: str, road: str):
    """The :class:`Plant` for a (plant profile, road name) pair, names resolved here, plant from the cache."""
    from neurodob.experiments.plants import plant_for
    from neurodob.road.geometry import load_road
    from neurodob.vehicle.plant_config import load_plant

    return plant_for(load_plant(plant), load_road(road))


def collect_job(job: CollectJob) -> str:
    from neurodob.controllers.driver import load_driver
    from neurodob.learning.dataset import save_dataset
    from neurodob.sim.collect import collect

    cols, meta = collect(None, load_driver(job.driver), _plant(job.plant, job.road), job.duration_s, job.seed,
                         sensors=sensors_of(job.sensors))
    return str(save_dataset(job.out, cols, meta))


def train_job(job: TrainJob) -> dict:
    """Train and save; returns the JSON record ``{"path", "epochs", "best_val_loss", "epsilon1_rad"}``."""
    from neurodob.learning.dataset import Dataset, load_dataset
    from neurodob.learning.train import TrainConfig, save_checkpoint, train

    datasets = []
    for p in job.data:
        ds = load_dataset(p)
        if job.time_fraction is not None:  # the first part of a log
            t = ds["time_s"]
            keep = t <= t[0] + job.time_fraction * (t[-1] - t[0])
            ds = Dataset({k: v[keep] for k, v in ds.columns.items()}, ds.metadata, ds.path)
        datasets.append(ds)
    cfg = TrainConfig(max_epochs=job.max_epochs, seed=job.seed)
    if job.extra_features:
        cfg = dataclasses.replace(cfg, features=cfg.features + tuple(job.extra_features))
    ckpt = train(datasets, cfg, seed=job.seed, progress=False)
    save_checkpoint(ckpt, job.out)
    m = ckpt.get("metrics", {})
    return {"path": job.out, "epochs": m.get("epochs"), "best_val_loss": m.get("best_val_loss"),
            "epsilon1_rad": ckpt.get("epsilon1_rad")}


def _make(name: str, plant_cfg, model: str | None, driver):
    from neurodob.controllers import load_driver, make_controller

    return make_controller(name, plant=plant_cfg, driver=load_driver(driver) if name == "driver" else None,
                           model=model if name == "neurodob" else None)


def eval_job(job: EvalJob) -> EvalResult:
    from neurodob.sim.rollout import rollout, trajectory_metrics

    plant = _plant(job.plant, job.road)
    ctrl = _make(job.controller, plant.cfg, job.model, job.driver)
    shadow = {d: _make("driver", plant.cfg, None, d) for d in job.shadow_drivers}
    traj = rollout(ctrl, plant=plant, duration_s=job.duration_s, seed=job.seed, shadow=shadow,
                   record_qpos=job.keep, sensors=sensors_of(job.sensors))
    return EvalResult(job, trajectory_metrics(traj), traj if job.keep else None)


def personal_job(job: PersonalJob) -> list[float]:
    """Steering RMSE [rad] of one model against each driver's held-out log (open loop)."""
    from neurodob.learning.dataset import load_dataset
    from neurodob.learning.logs import replay
    from neurodob.learning.runtime import BoundedCompensation

    comp = BoundedCompensation.from_checkpoint(job.model)
    return [replay(load_dataset(p), comp)["rmse_steer_neurodob_rad"] for p in job.logs]
