r"""Closed-loop data aggregation: train a learned compensation on the states its own closed loop visits.

Trained once on the driver's own drive (the paper's recipe), a model only ever sees the states the
driver visits; in closed loop LQR + model leaves them (covariate shift) and nothing tells it how the
driver would steer back. Aggregation collects those states and asks the driver.

Roads in three roles
--------------------
* **training** roads: the driver drives them and every round's data come from them;
* **validation** roads (``validation_roads``; default: ``LearnConfig.validation_roads`` seeded roads
  of each training road's family, :func:`neurodob.road.geometry.road_family`, seeds drawn from the
  learn seed): every choice is made on them -- the recipe, whether a round is kept, the returned
  round. The model drives each once (LQR + model alone) and is compared with the driver's noise-free
  drive of it (:func:`neurodob.sim.imitation.imitation_metrics`);
* **test** roads: never seen here; the caller reports on them.

Recipes (the model's form), chosen per driver on validation
-----------------------------------------------------------
:data:`RECIPES` (``LearnConfig.recipes`` names the candidates; ``--config`` replaces them with one, trained as given):

* ``linear``: a linear least-squares law (no hidden layer, fit in closed form) on the error state,
  delta_LQR, the curvature now and ahead at 0.25, 0.5, 1, 2 and 4 s (octaves: no driver's preview
  time is built in);
* ``linear-history``: the same plus a window of the past: the error state 0.1, 0.2 and 0.3 s ago and
  the command 0.01, 0.02, 0.05, 0.1 and 0.2 s ago (a delay, sampled perception, an integrating
  driver become representable);
* ``mlp``: a (64, 64) MLP on the residual of the ``linear`` law, same inputs (a deep path, folded for the
  100 Hz loop: a static nonlinear law, e.g. a driver's dead zone);
* ``mlp-history``: the same on the residual of the ``linear-history`` law, with its inputs.

Mirror symmetry is off by default (a real driver sits differently in left and right curves). It is
tried only where a test on the driver's own drives says it is symmetric (:func:`symmetry_test`: its
noise-free drive of each training road against its drive of the road's mirror image); then each
candidate is also trained mirrored, and validation chooses. Round 0 trains
every candidate on the driver's drive and keeps the one closest to the driver on validation; later
rounds train that one.

Rounds (``LearnConfig.rounds`` in all, at least 1)
--------------------------------------------------
* Round 0 -- the paper's recipe of data: the driver drives each training road (its own noise on),
  the LQR runs in shadow for delta_LQR.
* DAgger (Ross, Gordon and Bagnell 2011), round i >= 1: the policy
  ``pi_i = beta_i driver + (1 - beta_i) model_best`` drives each training road while the driver runs
  in shadow and labels every visited state with its own command; the data of all kept rounds are
  aggregated and model_i is trained on them from scratch. The mixture is taken per control step with
  probability ``beta_i = beta^i`` (``beta = 0``, the default: the model drives alone). Seeded.
* DART (Laskey et al. 2017), round i >= 1: the driver drives again, with noise injected into its
  steering; the label is the driver's own command (before the injected noise). The noise variance
  is the best model's mean squared error against the driver on the driver's last data, times
  ``dart_scale``, low-passed to ``dart_bandwidth_hz`` (first order; 0: white).
* A round is **kept** only if its model is closer to the driver on validation than the best so far;
  otherwise its data leave the aggregate and the next round starts again from the best model. The
  returned model is the best on validation, so it is never worse there than round 0.
* **Plain LQR competes** (``LearnConfig.lqr_competes``, on by default): after the rounds, LQR alone
  drives the validation roads; if it is closer to the driver than the best model, learning has not
  helped for this driver, and the returned checkpoint says so: its ``epsilon1_rad`` is 0 (the
  correction bounded to nothing, so the controller is exactly LQR), ``learn["model_path"]`` begins
  with ``none (plain LQR``, and ``learn["plain_lqr"]`` holds both distances.

Labelling: the driver in shadow is synchronised
-----------------------------------------------
After every step the shadow driver is told the command the plant actually got
(:meth:`neurodob.Driver.sync`), so its internal steering state -- the preview driver's arm (lag and
rate limit), the two-point driver's steering integrator, the intermittent driver's held adjustment,
the optimal-preview driver's arm -- sits where the wheel is, and its label is "what I would command
from here". Without it a driver that integrates a steering rate follows its own commands in shadow,
not the wheel the model turns, and its labels drift from anything the model can act on (the failure
measured before: every DAgger round worse). Delay buffers keep the demands the driver formed from
what it saw. Under DART the applied command is the noisy one. A plug-in driver that does not define
``sync`` labels with its own intention (the default does nothing). The shadow driver's motor noise
stays on (labels of a real driver are noisy too) and is seeded per round.

Outputs: every round's datasets (``round<i>_<road>.npz``) and model (``round<i>.pt``; round 0 also
``round0_<recipe>.pt`` per candidate) are written atomically into ``rounds_dir`` as soon as they
exist; :func:`learn` returns the selected checkpoint with a ``learn`` entry: method, roads by role,
the recipe chosen and every candidate's validation distance, the per-round table (``kept``), the
selected round.
"""
from __future__ import annotations

import dataclasses
import math
from pathlib import Path
from typing import Literal, Sequence

import numpy as np

from neurodob.config import Checked, bounded, to_dict
from neurodob.controllers.base import Controller, Driver
from neurodob.controllers.driver import driver_spec_types, make_driver
from neurodob.controllers.lqr import LQRController, speed_schedule
from neurodob.controllers.neurodob import NeuroDOBController
from neurodob.errors import ConfigError, require_type
from neurodob.learning.dataset import Dataset, preprocess, save_dataset
from neurodob.learning.runtime import FoldedMLP
from neurodob.learning.train import TrainConfig, save_checkpoint, train
from neurodob.road.geometry import Road, generate_road, road_family
from neurodob.seeding import seed_sequence
from neurodob.sim.collect import collect, trajectory_columns
from neurodob.sim.imitation import imitation_metrics
from neurodob.sim.rollout import rollout, trajectory_metrics
from neurodob.sim.safeguard import plant_loop
from neurodob.vehicle.bicycle import BicycleModel
from neurodob.vehicle.plant import Plant
from neurodob.vehicle.plant_config import PlantConfig

__all__ = ["LearnConfig", "learn", "RECIPES", "RECIPE", "validation_roads_for", "symmetry_test", "NoisyDriver"]

_STATE = ("e_y", "e_y_dot", "e_psi", "e_psi_dot")
_AHEAD = tuple(f"curvature_ahead_{t}s" for t in ("0.25", "0.5", "1", "2", "4"))
_HISTORY = (tuple(f"{x}_ago_{t}s" for t in ("0.1", "0.2", "0.3") for x in _STATE)
            + tuple(f"delta_cmd_ago_{t}s" for t in ("0.01", "0.02", "0.05", "0.1", "0.2")))
_LINEAR = TrainConfig(features=(*_STATE, "delta_lqr", "curvature", *_AHEAD), hidden_sizes=(), linear_skip=True,
                      mirror_symmetric=False, max_epochs=30, early_stop_patience=10)
# The candidate recipes of learn() (module docstring), by name; the first is the default of a single choice.
_MLP = dict(hidden_sizes=(64, 64), dropout=0.0, max_epochs=40, early_stop_patience=8)
RECIPES = {
    "linear": _LINEAR,
    "linear-history": dataclasses.replace(_LINEAR, features=_LINEAR.features + _HISTORY),
    "mlp": dataclasses.replace(_LINEAR, **_MLP),
    "mlp-history": dataclasses.replace(_LINEAR, features=_LINEAR.features + _HISTORY, **_MLP),
}
RECIPE = RECIPES["linear"]  # the linear least-squares law alone (what ``--recipe linear`` trains)


@dataclasses.dataclass(frozen=True)
class LearnConfig(Checked):
    """How :func:`learn` aggregates (module docstring); YAML keys are the field names."""

    rounds: int = bounded(3, 1, 50)                       # rounds in all, round 0 included
    method: Literal["dagger", "dart"] = "dagger"
    beta: float = bounded(0.0, 0.0, 1.0)                  # DAgger: beta_i = beta^i (i >= 1)
    dart_scale: float = bounded(1.0, 0.0, 100.0)          # DART: alpha
    dart_bandwidth_hz: float = bounded(1.0, 0.0, 50.0)    # DART: low-pass corner of the injected noise; 0 = white
    duration_s: float | None = bounded(None, 0.0, 3600.0, lo_open=True)  # per road and round; None: the whole road
    validation_roads: int = bounded(2, 1, 20)             # seeded family roads per training road (when none are given)
    recipes: tuple[str, ...] = tuple(RECIPES)             # candidate recipes, chosen on validation
    sync: bool = True                                     # synchronise the shadow driver to the applied command
    lqr_competes: bool = True                             # plain LQR is a candidate too (module docstring)

    def _check(self):
        if not self.recipes:
            raise ConfigError("at least one recipe is needed", field="recipes")
        for r in self.recipes:
            if r not in RECIPES:
                raise ConfigError(f"unknown recipe; allowed: {', '.join(RECIPES)}", field="recipes", value=r)
        object.__setattr__(self, "recipes", tuple(self.recipes))


class _Mixture(Controller):
    """DAgger's pi_i: the driver steps every period (its labels); its command is applied with
    probability ``beta``, else the model's; the driver is then synchronised to what was applied."""

    name = "dagger"
    perceives_road = True   # the driver reads the true state; the model reads the sensors (attach_sensors)

    def __init__(self, model: Controller, driver: Driver, beta: float, label_seed, sync: bool = True):
        self.model, self.driver, self.beta, self._label_seed = model, driver, float(beta), label_seed
        self._sync = sync
        self._seen = None
        self.labels: list[float] = []

    def attach_sensors(self, sensors) -> None:
        """With sensors in the loop: the model reads ``sensors.out``, the driver the true vector."""
        self._seen = sensors.out

    def reset(self, road=None, seed=None) -> None:
        s_model, s_mix = seed_sequence(seed).spawn(2)
        self.model.reset(road, s_model)
        self.driver.reset(road, self._label_seed)
        self._rng = np.random.default_rng(s_mix)
        self.labels = []

    def step(self, obs) -> float:
        ud = self.driver.step(obs)
        self.labels.append(ud)
        um = self.model.step(obs if self._seen is None else self._seen)
        u = ud if self.beta > 0.0 and (self.beta >= 1.0 or self._rng.random() < self.beta) else um
        if self._sync:
            self.driver.sync(u)
        return u


class NoisyDriver(Controller):
    """A driver whose command gets low-passed Gaussian noise of std ``sigma_rad`` (first order, corner
    ``bandwidth_hz``; 0: white) added at the wheel: DART's supervisor, and the reproduction's perturbation
    floor (a driver's drive against its drive with an imperceptible perturbation). ``sync``: the driver's
    internal steering state follows the perturbed command (DART); off, the perturbation acts at the wheel only.
    ``labels``: the driver's own commands, before the noise."""

    name = "dart"
    perceives_road = True   # the supervisor is the driver

    def __init__(self, driver: Driver, sigma_rad: float, bandwidth_hz: float, ts_s: float, sync: bool = True):
        self.driver, self.sigma = driver, float(sigma_rad)
        self._rho = math.exp(-2.0 * math.pi * bandwidth_hz * ts_s) if bandwidth_hz > 0 else 0.0
        self._sync = sync
        self.labels: list[float] = []

    def reset(self, road=None, seed=None) -> None:
        s_drv, s_noise = seed_sequence(seed).spawn(2)
        self.driver.reset(road, s_drv)
        self._rng = np.random.default_rng(s_noise)
        self._n = float(self._rng.standard_normal()) * self.sigma
        self.labels = []

    def step(self, obs) -> float:
        ud = self.driver.step(obs)
        self.labels.append(ud)
        self._n = self._rho * self._n + self.sigma * math.sqrt(1.0 - self._rho**2) * float(self._rng.standard_normal())
        u = ud + self._n
        if self._sync and self._n != 0.0:
            self.driver.sync(u)
        return u


def _int_seed(ss: np.random.SeedSequence) -> int:
    return int(ss.generate_state(1, np.uint64)[0] >> np.uint64(1))


def _metrics(traj, quiet_ref) -> dict:
    m = trajectory_metrics(traj)
    keep = ("rmse_e_y_m", "max_abs_e_y_m", "rms_steer_rate_radps", "steer_power_above_2hz_fraction", "termination")
    out = {k: m[k] for k in keep}
    out["termination"] = str(out["termination"])  # plain data: a checkpoint holds no enum (weights-only loading)
    out.update({k: v for k, v in imitation_metrics(traj, quiet_ref, quiet_ref).items()
                if k in ("rmse_e_y_vs_driver_m", "rmse_steer_vs_driver_own_rad")})
    return out


def symmetry_test(driver, plant: PlantConfig, roads: Sequence[Road], duration_s=None, seed: int = 0,
                  tolerance: float = 0.05, plant_for=None) -> dict:
    """Is the driver symmetric? Its quiet drive of each road against its drive of the road's mirror image.

    A driver that steers the same in left and right curves and keeps no lane bias drives the mirrored
    road (:func:`~neurodob.road.geometry.mirror_road`) as the mirror image of its drive: ``e_y`` negated,
    aligned by arc length. ``asymmetry`` is RMS(e_y + e_y_mirrored) / RMS(e_y) over the roads; the driver
    counts as symmetric below ``tolerance`` (5 %: a lane bias of a twentieth of its excursions, or curve
    cutting that differs by as much between the sides, is enough to say no). Returns ``{"symmetric",
    "asymmetry", "tolerance"}``.
    """
    from neurodob.road.geometry import mirror_road

    quiet = make_driver(driver, plant).quiet()
    num = den = 0.0
    for road in roads:
        drives = []
        for r in (road, mirror_road(road)):
            p = (plant_for or Plant)(plant, r)
            drives.append(rollout(quiet, plant=p, duration_s=duration_s, seed=seed, record_qpos=False))
        a, b = drives
        sb = b.obs[:, 9]
        mask = (a.obs[:, 9] >= sb[0]) & (a.obs[:, 9] <= sb[-1])
        ey_b = np.interp(a.obs[mask, 9], sb, b.e_y_m)
        num += float(np.sum((a.e_y_m[mask] + ey_b) ** 2))
        den += float(np.sum(a.e_y_m[mask] ** 2))
    asym = math.sqrt(num / den) if den > 0 else 0.0
    return {"symmetric": asym < tolerance, "asymmetry": asym, "tolerance": tolerance}


def validation_roads_for(roads: Sequence[Road], n: int, seed: int) -> list[Road]:
    """``n`` seeded roads of each training road's family (:func:`~neurodob.road.geometry.road_family`).

    Their seeds come from ``SeedSequence([seed, 0x76616c])`` ("val"), so they differ from the
    reproduction's seeded test roads; the same seed gives the same roads."""
    ss = np.random.SeedSequence([int(seed), 0x76616C])
    out = []
    for road, child in zip(roads, ss.spawn(len(roads))):
        fam = road_family(road)
        for j, s in enumerate(child.spawn(n)):
            out.append(generate_road(dataclasses.replace(fam, name=f"{road.name}_val{j}"), s))
    return out


class _Validator:
    """The validation roads' plants and the driver's quiet drive of each (computed once)."""

    def __init__(self, roads, driver, plant: PlantConfig, duration_s, run_seed, plant_for, sensors=None):
        self.plant = plant
        self.sensors = sensors
        self.duration_s = duration_s
        self.run_seed = run_seed
        self.plants = {r.name: (plant_for or Plant)(plant, r) for r in roads}
        quiet = make_driver(driver, plant).quiet()
        self.quiet = {n: rollout(quiet, plant=p, duration_s=duration_s, seed=run_seed, record_qpos=False)
                      for n, p in self.plants.items()}

    def __call__(self, ckpt_path, epsilon1_rad: float | None = None) -> tuple[float, dict]:
        """(mean e_y distance to the driver [m], per-road metrics) of the model at ``ckpt_path``
        (``epsilon1_rad = 0``: its correction bounded to nothing, i.e. plain LQR)."""
        per = {}
        for n, p in self.plants.items():
            ctl = NeuroDOBController.from_checkpoint(ckpt_path, self.plant, epsilon1_rad=epsilon1_rad)
            traj = rollout(ctl, plant=p, duration_s=self.duration_s, seed=self.run_seed, record_qpos=False,
                           sensors=self.sensors)
            per[n] = _metrics(traj, self.quiet[n])
        d = [v["rmse_e_y_vs_driver_m"] for v in per.values()]
        dist = float(np.mean(d)) if all(math.isfinite(x) for x in d) else math.inf
        if any(v["termination"] != "end_of_road" and v["termination"] != "time_limit" for v in per.values()):
            dist = math.inf  # a model that leaves the road is never chosen
        return dist, per


def learn(roads: Sequence[Road], driver, plant: PlantConfig, rounds_dir: str | Path,
          config: LearnConfig = LearnConfig(), train_config: TrainConfig | None = None, seed: int = 0,
          progress: bool = True, plant_for=None, validation_roads: Sequence[Road] | None = None,
          sensors=None) -> dict:
    """Aggregate over ``config.rounds`` rounds on ``roads``; returns the selected checkpoint dict.

    ``roads`` are the training :class:`~neurodob.road.geometry.Road` objects, ``driver`` a driver
    specification (:func:`neurodob.controllers.load_driver`: any family or a plug-in), ``plant`` a
    ``PlantConfig``; ``rounds_dir`` receives every round's data and model. ``train_config`` replaces
    the candidate recipes by one network (e.g. the paper's); ``validation_roads`` replaces the seeded
    family roads. Seeds: one integer -> ``SeedSequence(seed)``: the run seed of every closed-loop drive
    (the same plant disturbances in every round), one child per round for the driver's noise and the
    mixture; training uses ``seed`` in every round. ``plant_for(cfg, road)`` gives the :class:`Plant`
    to drive (default: a new one per road; the experiments pass their cache). ``sensors`` (a
    :class:`~neurodob.sensing.SensorConfig`, optional): the model and the shadow LQR read them in every drive
    and the data log what they delivered (what a car logs); the driver perceives the road itself; every
    distance is measured on the true state.
    """
    from tqdm.auto import tqdm

    from neurodob.learning.train import load_checkpoint

    roads = list(roads)
    for r in roads:
        require_type(r, Road, "learn(roads)", "use neurodob.road.geometry.load_road(name)")
    require_type(driver, driver_spec_types(), "learn(driver)", "use neurodob.controllers.load_driver(name)")
    require_type(plant, PlantConfig, "learn(plant)", "use neurodob.vehicle.plant_config.load_plant(name)")
    if not roads:
        raise ConfigError("at least one road is needed", field="--road")
    names = [r.name for r in roads]
    if len(set(names)) != len(names):
        raise ConfigError(f"road {names[0]!r} is given twice", field="--road")
    c = config
    val_roads = list(validation_roads) if validation_roads else validation_roads_for(roads, c.validation_roads, seed)
    val_names = [r.name for r in val_roads]
    clash = sorted(set(val_names) & set(names))
    if clash or len(set(val_names)) != len(val_names):
        raise ConfigError(f"validation road {(clash or val_names)[0]!r} is also a training road or given twice",
                          field="--validation-road")
    candidates = {"config": train_config} if train_config is not None else {r: RECIPES[r] for r in c.recipes}
    out = Path(rounds_dir)
    ss = np.random.SeedSequence(seed)
    run_ss, *round_ss = ss.spawn(1 + c.rounds)
    run_seed = _int_seed(run_ss)
    bike = BicycleModel.from_plant(plant)
    loop = plant_loop(plant)
    plants = {r.name: (plant_for or Plant)(plant, r) for r in roads}
    validate = _Validator(val_roads, driver, plant, c.duration_s, run_seed, plant_for, sensors)
    lqr = LQRController(bike, schedule_mps=speed_schedule(plant))  # the shadow LQR of collect(): scheduled when the speed varies
    data: list[Dataset] = []
    table: list[dict] = []
    best = None                # (validation distance, round, checkpoint dict)
    recipe_scores: dict = {}
    chosen = None
    bar = tqdm(range(c.rounds), desc=f"learn {getattr(driver, 'name', '') or 'driver'}", unit="round",
               disable=None if progress else True)
    for i in bar:
        sigma = None
        new: list[Dataset] = []
        for road in roads:
            p = plants[road.name]
            if i == 0:
                cols, meta = collect(None, driver, p, c.duration_s, _int_seed(round_ss[0]), sensors=sensors)
                meta["round"] = 0
            else:
                model_path = out / f"round{best[1]}.pt"
                if c.method == "dagger":
                    pol = _Mixture(NeuroDOBController.from_checkpoint(model_path, plant), make_driver(driver, plant),
                                   c.beta ** i, round_ss[i], c.sync)
                    seed_i = run_seed
                else:
                    sigma = _dart_sigma(best[2], data, c.dart_scale)
                    pol = NoisyDriver(make_driver(driver, plant), sigma, c.dart_bandwidth_hz, bike.ts_s, c.sync)
                    seed_i = _int_seed(round_ss[i])
                traj = rollout(pol, plant=p, duration_s=c.duration_s, seed=seed_i, shadow={"lqr": lqr},
                               record_qpos=False, sensors=sensors)
                cols = trajectory_columns(traj, traj.shadow_steer_rad["lqr"], np.array(pol.labels), traj.steer_cmd_rad)
                meta = {"source": f"neurodob learn ({c.method} round {i})", "road": road.name,
                        "driver": getattr(driver, "name", ""), "plant": plant.name, "plant_config": plant.to_dict(),
                        "seed": seed_i, "termination": traj.info["termination"], "round": i, "method": c.method,
                        "beta": c.beta ** i if c.method == "dagger" else None, "dart_sigma_rad": sigma,
                        "sync": c.sync, "sensors": None if sensors is None else sensors.name}
            path = save_dataset(out / f"round{i}_{road.name}.npz", cols, meta)
            new.append(Dataset(cols, meta, str(path)))
        pool = data + new
        if i == 0:
            # a training config of the caller's own is trained as given; the built-in recipes get mirrored twins
            # where the driver's mirror test passes, and validation chooses
            symmetry = None if train_config is not None else symmetry_test(driver, plant, roads, c.duration_s,
                                                                           run_seed, plant_for=plant_for)
            if symmetry is not None and symmetry["symmetric"]:
                candidates.update({f"{n}+mirror": dataclasses.replace(tc, mirror_symmetric=True)
                                   for n, tc in list(candidates.items()) if not tc.mirror_symmetric})
            for name, tc in candidates.items():
                ck = train(pool, tc, seed=seed, progress=False, loop=loop)
                cpath = save_checkpoint(ck, out / f"round0_{name}.pt")
                dist, per = validate(cpath)
                recipe_scores[name] = {"validation_rmse_e_y_vs_driver_m": dist, "validation": per}
                if chosen is None or dist < recipe_scores[chosen]["validation_rmse_e_y_vs_driver_m"]:
                    chosen, ckpt, val = name, ck, (dist, per)
        else:
            ckpt = train(pool, candidates[chosen], seed=seed, progress=False, loop=loop)
        ckpt_path = save_checkpoint(ckpt, out / f"round{i}.pt")
        dist, per = val if i == 0 else validate(ckpt_path)
        kept = i == 0 or dist < best[0]
        if kept:
            best = (dist, i, ckpt)
            data = pool
        row = {"round": i, "rows": int(sum(len(d) for d in pool)), "epochs": ckpt["metrics"]["epochs"],
               "best_val_loss": ckpt["metrics"]["best_val_loss"], "validation": per,
               "mean_rmse_e_y_vs_driver_m": dist, "kept": kept, "dart_sigma_rad": sigma, "recipe": chosen,
               "local_stability": {k: v for k, v in ckpt["local_stability"].items() if k != "loop"}}
        table.append(row)
        bar.set_postfix(rows=row["rows"], validation=f"{dist:.4f} m", kept=kept)
    bar.close()
    pick = best[1]
    result = load_checkpoint(out / f"round{pick}.pt")
    tc = candidates[chosen]
    path_name = "linear" if not tc.hidden_sizes else f"mlp{tuple(tc.hidden_sizes)} on a linear path" \
        if tc.linear_skip else f"mlp{tuple(tc.hidden_sizes)}"
    plain = None
    if c.lqr_competes:
        lqr_dist, lqr_per = validate(out / f"round{pick}.pt", epsilon1_rad=0.0)
        plain = {"validation_rmse_e_y_vs_driver_m": lqr_dist, "validation": lqr_per, "returned": lqr_dist < best[0]}
        if plain["returned"]:  # no learned model beats plain LQR on validation: return LQR (epsilon1 = 0)
            result["epsilon1_rad"] = 0.0
            path_name = f"none (plain LQR: closer to the driver on validation than the best {path_name} model)"
    result["learn"] = {"config": to_dict(c), "train_config": to_dict(tc), "recipe": chosen,
                       "model_path": path_name, "history_inputs": any("_ago_" in f for f in tc.features),
                       "recipes": recipe_scores, "plain_lqr": plain, "symmetry_test": symmetry, "roads": names,
                       "sensors": None if sensors is None else sensors.name, "validation_roads": val_names,
                       "driver": getattr(driver, "name", ""), "seed": seed, "rounds": table, "selected_round": pick,
                       "rounds_dir": str(out)}
    return result


def _dart_sigma(ckpt: dict, data: Sequence[Dataset], scale: float) -> float:
    """sqrt(alpha * mean squared error) of the model against the driver on the last driver-driven data."""
    last = [d for d in data if d.metadata.get("round") == max(dd.metadata.get("round", 0) for dd in data)]
    pre = preprocess(last, ckpt["features"], z_max=None)
    err = FoldedMLP.from_checkpoint(ckpt).batch(pre.X) - pre.y
    return float(math.sqrt(scale * float(np.mean(err**2))))
