"""The lean closed-loop runner: any controller, one plant, one road, numpy arrays out.

No dm_control in the loop: per control step it costs the plant's physics plus one projection onto
the road, the controller's own step and one row copy into preallocated arrays. The dm_control
tasks in ``tasks/`` wrap the same :class:`~neurodob.vehicle.plant.Plant` for users of that API.
"""
from __future__ import annotations

import math
import numbers
import time
from dataclasses import dataclass, field

import numpy as np

from neurodob import signals as S
from neurodob.errors import InputError, require_type
from neurodob.road.geometry import Road
from neurodob.seeding import seed_sequence
from neurodob.sim.termination import (Termination, lane_departures, left_lane, plant_lane_limit_m,
                                      plant_road_limit_m)
from neurodob.vehicle.plant import Plant, PlantDivergence
from neurodob.vehicle.plant_config import PlantConfig

MIN_METRIC_STEPS = 2   # a run shorter than this many control steps has no steering rate: nothing to measure
MAX_DURATION_S = 1e5   # the longest run [s] (the CLI's --duration limit): its arrays are allocated up front


@dataclass
class Trajectory:
    """One closed-loop run. ``obs`` rows are the signals the controller saw at each step
    (:mod:`neurodob.signals` layout); the command in the same row was computed from them."""

    obs: np.ndarray                    # (T, N_OBS)
    steer_cmd_rad: np.ndarray          # (T,)
    tyre: np.ndarray                   # (T, 8, 4): rows neurodob.vehicle.tyre.STATE_ROWS (FL, FR, RL, RR)
    qpos: np.ndarray                   # (T, nq) for rendering afterwards
    shadow_steer_rad: dict = field(default_factory=dict)  # name -> (T,) commands of shadow controllers
    info: dict = field(default_factory=dict)
    accel_cmd_mps2: np.ndarray | None = None  # (T,) acceleration commands of a longitudinal controller
    #                                           (NaN: the speed hold's period); None for lateral-only ones
    sensing: dict | None = None  # with rollout(sensors=...): name -> (T, ...) arrays of neurodob.sensing.SensingLog

    def __len__(self) -> int:
        return len(self.steer_cmd_rad)

    def signal(self, name: str) -> np.ndarray:
        """Column ``name`` of :data:`neurodob.signals.OBS_NAMES` (e.g. ``"e_y"``)."""
        return self.obs[:, S.OBS_INDEX[name]]

    time_s = property(lambda self: self.obs[:, S.TIME])
    e_y_m = property(lambda self: self.obs[:, S.E_Y])
    e_psi_rad = property(lambda self: self.obs[:, S.E_PSI])
    steer_applied_rad = property(lambda self: self.obs[:, S.STEER_APPLIED])
    tyre_fy_n = property(lambda self: self.tyre[:, 1])

    def save_npz(self, path) -> None:
        """Write all arrays (and info as JSON) atomically."""
        import json

        from neurodob.io import atomic_write

        arrays = {"obs": self.obs, "steer_cmd_rad": self.steer_cmd_rad, "tyre": self.tyre, "qpos": self.qpos}
        if self.accel_cmd_mps2 is not None:
            arrays["accel_cmd_mps2"] = self.accel_cmd_mps2
        arrays.update({f"shadow__{k}": v for k, v in self.shadow_steer_rad.items()})
        arrays.update({f"sensing__{k}": v for k, v in (self.sensing or {}).items()})
        arrays["info"] = np.array(json.dumps(self.info, default=str))
        atomic_write(path, lambda fh: np.savez_compressed(fh, **arrays))


def rms(x: np.ndarray) -> float:
    return float(np.sqrt(np.mean(np.square(x)))) if len(x) else math.nan


LIMIT_CYCLE_HZ = 2.0  # steer_power_above_2hz_fraction: the share of the command's variance above this


def steer_power_above(u: np.ndarray, dt_s: float, f_hz: float = LIMIT_CYCLE_HZ) -> float:
    """Share of the variance of ``u`` above ``f_hz`` [Hz] (``dt_s`` the sample period [s]), from the
    periodogram of the mean-removed, Hann-windowed signal; 0 for a constant, NaN below 8 samples.
    Lateral driving lives below about 1 Hz: a loop that limit-cycles near 3 Hz puts most of its
    steering variance above 2 Hz."""
    u = np.asarray(u, float)
    if len(u) < 8:
        return math.nan
    if np.ptp(u) <= 1e-12 * max(1.0, float(np.max(np.abs(u)))):  # constant up to rounding
        return 0.0
    x = (u - u.mean()) * np.hanning(len(u))
    p = np.abs(np.fft.rfft(x)) ** 2
    f = np.fft.rfftfreq(len(u), dt_s)
    total = float(p[1:].sum())
    return float(p[f > f_hz].sum()) / total if total > 0 else 0.0


def trajectory_metrics(traj: Trajectory) -> dict:
    """RMSE and max of e_y and e_psi, steering RMS and rate, the share of the steering command's
    variance above 2 Hz (:func:`steer_power_above`), steering RMSE against each shadow, and the lane departures
    (:func:`neurodob.sim.termination.lane_departures`: ``lane_departures``, ``time_out_of_lane_s``).

    Every value is finite: a run of fewer than :data:`MIN_METRIC_STEPS` steps raises :class:`InputError`.
    """
    dt = traj.info.get("control_timestep_s", 0.01)
    if len(traj) < MIN_METRIC_STEPS:
        raise InputError(f"the run lasted {len(traj)} control step(s) ({traj.info.get('termination')}); "
                         f"metrics need at least {MIN_METRIC_STEPS}")
    e_y, e_psi, u = traj.e_y_m, traj.e_psi_rad, traj.steer_applied_rad
    rate = np.diff(u) / dt if len(u) > 1 else np.zeros(0)
    out = {
        "rmse_e_y_m": rms(e_y),
        "max_abs_e_y_m": float(np.max(np.abs(e_y))) if len(e_y) else math.nan,
        "rmse_e_psi_rad": rms(e_psi),
        "max_abs_e_psi_rad": float(np.max(np.abs(e_psi))) if len(e_psi) else math.nan,
        "rmse_steer_rad": rms(traj.steer_cmd_rad),
        "rms_steer_rate_radps": rms(rate),
        "max_abs_steer_rate_radps": float(np.max(np.abs(rate))) if len(rate) else 0.0,
        "steer_power_above_2hz_fraction": steer_power_above(traj.steer_cmd_rad, dt),
        "duration_s": len(traj) * dt,
        "termination": traj.info.get("termination"),
    }
    if traj.info.get("lane_limit_m") is not None:   # lane departures (the runs of rollout; the lane's limit [m])
        out.update(lane_departures(e_y, traj.info["lane_limit_m"], dt,
                                   ended_at_lane_line=traj.info.get("termination") == Termination.LEFT_LANE))
    for name, sh in traj.shadow_steer_rad.items():
        out[f"rmse_steer_vs_{name}_rad"] = rms(traj.steer_cmd_rad - sh)
    if traj.info.get("realtime_factor") is not None:
        out["realtime_factor"] = traj.info["realtime_factor"]
    return out


def speed_metrics(traj: Trajectory, plant: Plant) -> dict:
    """RMS and largest |V_x - V_set| [m/s] over the run, V_set the set speed at the car's logged arc length
    (``speed.speed_mps``, or the plant's speed profile there): how well the speed hold, or a longitudinal
    controller's acceleration command, followed it."""
    prof = plant.speed_profile
    v = traj.signal("speed")
    v_set = (np.full(len(v), plant.cfg.speed.speed_mps) if prof is None
             else np.interp(traj.signal("s"), prof.s_m, prof.speed_mps))
    err = v - v_set
    return {"rmse_speed_error_mps": rms(err), "max_abs_speed_error_mps": float(np.max(np.abs(err))) if len(err) else math.nan}


def rollout(controller, road: Road | None = None, plant: Plant | PlantConfig | None = None,
            duration_s: float | None = None, seed=0, shadow: dict | tuple = (), record_qpos: bool = True,
            preview_m: float | None = None, sensors=None, kernel: bool | None = None,
            end_at_lane_departure: bool = False) -> Trajectory:
    """Drive ``controller`` on ``road`` and return the :class:`Trajectory`.

    The run ends (``info["termination"]``, a :class:`~neurodob.sim.termination.Termination`) when the car leaves
    the road (``off_road``: two lane widths out, :func:`~neurodob.sim.termination.road_limit_m`) -- or, with
    ``end_at_lane_departure``, when its body crosses a lane line (``left_lane``, the dm_control task's rule,
    :func:`~neurodob.sim.termination.lane_limit_m`) --, at the end of the road (``end_of_road``), or after
    ``duration_s`` (``time_limit``); the state beyond the limit is not logged (every ``obs`` row is one the
    controller acted on). ``info["lane_limit_m"]`` is the lane's limit either way: :func:`trajectory_metrics`
    counts the lane departures of a run that goes on.

    Parameters
    ----------
    controller : object with ``reset(road, seed)`` and ``step(obs) -> steer [rad]``; when its
        ``longitudinal`` attribute is True, also ``accel_cmd_mps2(obs) -> [m/s^2] or None``, passed to
        the plant each period (:mod:`neurodob.controllers.base`) and logged in ``accel_cmd_mps2``.
    road : the :class:`~neurodob.road.geometry.Road` (``load_road("map1")``), or None for open ground;
        leave it out when ``plant`` is a :class:`Plant` (its road is used).
    plant : a :class:`Plant` (reset and reused: building one costs ~0.5 s) or a :class:`PlantConfig`
        (``load_plant("default")``); required.
    duration_s : simulated time [s]; default: until the end of the road.
    seed : int or SeedSequence; spawns the plant's, the controller's and each shadow's seeds.
    shadow : ``{name: controller}`` run on the same observations without acting (e.g. the driver,
        to compare steering as the paper does); their commands land in ``shadow_steer_rad``.
    preview_m : distance of ``curvature_preview`` ahead of the car [m]; default 1 s of travel.
    sensors : None (the controller reads the true signals), or a :class:`~neurodob.sensing.config.SensorConfig`
        (``neurodob.sensing.load_sensors(name)``): the controller and the shadows read what those sensors and
        their estimator deliver (:class:`~neurodob.sensing.sensors.Sensors`, seeded from ``seed``) -- except a
        :class:`neurodob.Driver`, a human who perceives the road itself --, ``obs`` and every metric stay the
        true state, and ``sensing`` records the measured and estimated e_y
        (:func:`neurodob.sensing.sensing_metrics`) and ``seen_obs``, the vector the controllers read.
    kernel : None (default): the whole loop in one compiled call (:mod:`neurodob.sim.kernel`) when the run
        qualifies (:func:`neurodob.sim.kernel.compiled_reason`), else the Python loop; False: the Python loop
        (the reference); True: compiled, or :class:`InputError` saying why not. Both give the same trajectory
        (tests/test_kernel.py); ``info["step_kernel"]`` says which ran (``compiled`` or ``python``), and
        ``$NEURODOB_KERNEL=0`` sends every run to the Python loop.
    """
    require_type(plant, (Plant, PlantConfig), "rollout(plant)",
                 "pass a Plant or a PlantConfig (neurodob.vehicle.plant_config.load_plant(name))")
    if isinstance(plant, Plant):
        if road is not None and road is not plant.road:
            raise ValueError("rollout: road given together with a Plant on another road; leave road out")
    else:
        require_type(road, (Road, type(None)), "rollout(road)", "use neurodob.road.geometry.load_road(name)")
        plant = Plant(plant, road=road)
    road = plant.road
    shadow = dict(shadow)
    ss = seed_sequence(seed)
    s_plant, s_ctrl, *s_shadow = ss.spawn(2 + len(shadow))
    plant.reset(seed=s_plant)
    controller.reset(road, s_ctrl)
    for sh, s in zip(shadow.values(), s_shadow):
        sh.reset(road, s)
    dt = plant.control_timestep_s
    if duration_s is None:
        if road is None:
            raise ValueError("duration_s is required without a road")
        duration_s = plant.road_time_s()
    if isinstance(duration_s, bool) or not isinstance(duration_s, numbers.Real) or not 0.0 < duration_s <= MAX_DURATION_S:
        raise InputError(f"rollout(duration_s) = {duration_s!r} is out of range; allowed (0, {MAX_DURATION_S:g}] s")
    n = int(round(duration_s / dt))
    if n < 1:
        raise InputError(f"duration_s = {duration_s:g} is shorter than one control period ({dt:g} s)")
    if preview_m is None:
        preview_m = plant.preview_m
    obs_log = np.zeros((n, S.N_OBS))
    cmd_log = np.zeros(n)
    tyre_log = np.zeros((n,) + plant.tyre_state.shape)
    qpos_log = np.zeros((n, plant.model.nq)) if record_qpos else np.zeros((0, plant.model.nq))
    sh_names = list(shadow)
    sh_ctrls = list(shadow.values())
    sh_logs = [np.zeros(n) for _ in sh_ctrls]
    longitudinal = bool(getattr(controller, "longitudinal", False))
    accel_log = np.full(n, math.nan) if longitudinal else None
    step_accel = controller.accel_cmd_mps2 if longitudinal else None
    lane_limit = plant_lane_limit_m(plant)   # |e_y| [m] beyond which the car has left its lane (inf: no road)
    # where this run ends: the lane's limit, or the road's (the same test, neurodob.sim.termination.left_lane)
    end_limit, beyond = ((lane_limit, Termination.LEFT_LANE) if end_at_lane_departure
                         else (plant_road_limit_m(plant), Termination.OFF_ROAD))
    obs = plant.observation(preview_m=preview_m)
    seen = obs   # what the controller reads: the true vector itself, or the sensors' output
    sense = None
    if sensors is not None:
        from neurodob.sensing import SensorConfig, Sensors
        from neurodob.vehicle.bicycle import BicycleModel

        require_type(sensors, SensorConfig, "rollout(sensors)", "use neurodob.sensing.load_sensors(name)")
        sens = Sensors(sensors, BicycleModel.from_plant(plant.cfg), dt, preview_m)
        tracker = plant.tracker
        sens.reset(ss.spawn(1)[0], obs, tracker.curvature_ahead if tracker is not None else None, log_steps=n)
        for c in (controller, *sh_ctrls):
            if hasattr(c, "attach_sensors"):
                c.attach_sensors(sens)
        sense = sens.step
        seen = sens.out
    # a human driver perceives the road as it is (its own perception model is part of the driver): a controller
    # whose perceives_road is True (every neurodob.Driver) reads the true vector, every other one the sensors
    reads = [obs if getattr(c, "perceives_road", False) else seen for c in (controller, *sh_ctrls)]
    own = reads[0]
    sh_reads = reads[1:]
    tstate = plant.tyre_state
    qpos = plant.data.qpos
    step_ctrl = controller.step
    step_plant = plant.step
    observe = plant.observation
    termination = Termination.TIME_LIMIT
    k = 0
    why_python = "kernel=False" if kernel is False else None
    if kernel is not False:
        from neurodob.sim.kernel import compiled_reason, run_compiled

        why_python = compiled_reason(controller, plant, shadow, sensors)
        if kernel is True and why_python is not None:
            raise InputError(f"rollout(kernel=True): this run cannot be compiled: {why_python}")
    t0 = time.perf_counter()
    try:
        if why_python is None:
            k, termination = run_compiled(controller, plant, n, preview_m, end_limit, beyond, obs, obs_log, cmd_log,
                                          tyre_log, qpos_log, record_qpos)
            n = k   # the Python loop below has nothing left to do
            if sh_ctrls:   # shadows never act: stepped now on the observations they would have seen, in order
                live = np.empty(S.N_OBS)
                for i in range(k):
                    live[:] = obs_log[i]
                    for j in range(len(sh_ctrls)):
                        sh_logs[j][i] = sh_ctrls[j].step(live)
        while k < n:
            if sense is not None:
                sense(obs)   # its log keeps what the controllers read (seen_obs)
            u = step_ctrl(own)
            a = None
            if longitudinal:
                a = step_accel(own)
                if a is not None:
                    accel_log[k] = a
            for j in range(len(sh_ctrls)):
                sh_logs[j][k] = sh_ctrls[j].step(sh_reads[j])
            obs_log[k] = obs
            cmd_log[k] = u
            tyre_log[k] = tstate
            if record_qpos:
                qpos_log[k] = qpos
            k += 1
            step_plant(u, a)
            observe(obs, preview_m)
            if left_lane(obs[S.E_Y], end_limit):   # the precedence of neurodob.sim.termination
                termination = beyond
                break
            if plant.road_done:
                termination = Termination.END_OF_ROAD
                break
    except PlantDivergence as exc:
        from neurodob.sim.divergence import divergence_hint

        raise PlantDivergence(f"{exc}{divergence_hint(plant)}") from None
    wall = time.perf_counter() - t0
    info = {
        "road": road.name if road is not None else None,
        "plant": plant.cfg.name,
        "controller": getattr(controller, "name", type(controller).__name__),
        "control_timestep_s": dt,
        "termination": termination,
        "lane_limit_m": lane_limit,
        "wall_time_s": wall,
        "realtime_factor": (k * dt) / wall if wall > 0 else None,
        "steps": k,
        "step_kernel": "python" if why_python is not None else "compiled",
    }
    if sense is not None:
        info["sensors"] = sensors.name
    for c in (controller, *sh_ctrls):  # per-run counters a controller keeps (e.g. NeuroDOB's non-finite inputs)
        if hasattr(c, "run_info"):
            info.update(c.run_info())
    return Trajectory(obs_log[:k], cmd_log[:k], tyre_log[:k], qpos_log[:k] if record_qpos else qpos_log,
                      {nm: lg[:k] for nm, lg in zip(sh_names, sh_logs)}, info,
                      accel_log[:k] if longitudinal else None,
                      sens.log.arrays(k) if sense is not None else None)
