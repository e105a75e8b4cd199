"""Three human-driver families from the literature, as surrogate drivers.

Each family is a steering law from a published model of human steering, with the same set of human
parts around it (every one switchable, 0 meaning off):

* ``two_point`` -- :class:`TwoPointDriver`, Salvucci & Gray (2004): a steering-*rate* law on the
  visual angles of a near and a far point; the driver integrates it.
* ``intermittent`` -- :class:`IntermittentDriver`, after Markkula et al. (2018): steering as a
  superposition of stereotyped (minimum-jerk) adjustments, each triggered when leaky accumulated
  evidence of a steering error crosses a threshold, its amplitude proportional to that error.
* ``optimal_preview`` -- :class:`OptimalPreviewDriver`, after MacAdam (1981): the constant steering
  angle that minimises the squared lateral path errors the driver predicts, with its own linear
  model of the car, at points over a preview window.

The human parts (:class:`HumanParts`, shared by the three configs), in the order the signal meets
them:

1. *aim line*: the driver aims ``lane_bias_m`` left of the lane centre (negative: right), and in a
   curve of curvature ``kappa`` a further ``cut_left_m_per_1pm * kappa`` (left curves) or
   ``cut_right_m_per_1pm * |kappa|`` (right curves) towards the inside, that share capped at
   ``cut_max_m``;
2. *satisficing dead zone*: the perceived lateral error from the aim line and the perceived heading
   error are shrunk by ``dead_zone_m`` / ``dead_zone_rad`` (an error inside the zone is seen as no
   error; outside, as its excess over the zone) -- the driver perceives its own pose moved onto the
   aim line accordingly, and every family's geometry is computed from that perceived pose;
3. *perception delay* ``delay_s``: the percepts (the family's visual angles, previewed errors...) reach
   the steering law after whole control periods; until the first one arrives the driver holds;
4. *perception sampling* ``sample_period_s``: the driver refreshes its percepts only every sample period
   and holds them in between; ``sample_jitter_s`` draws each interval with that standard deviation
   (a random part);
5. the family's steering law, then *neuromuscular lag* ``lag_s`` (first order,
   :class:`~neurodob.vehicle.actuator.SteeringChain`), band-limited *motor noise* ``noise_std_rad``
   (first order, corner ``noise_bandwidth_hz``; 0 = white) and the clip to ``max_steer_rad``.

All angles are road-wheel angles [rad]. Random parts (motor noise, sampling jitter, the intermittent
driver's accumulator noise) are seeded from the seed given to ``reset`` (:func:`~neurodob.seeding.seed_sequence`),
each from its own stream, so switching one off does not change the others. ``quiet()`` returns the same
driver with every random part off. :data:`FAMILIES` maps each ``model:`` value to its (config, driver)
classes for the driver loader. Profiles D4-D9 in ``neurodob/data/drivers`` use them (see its README).
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Literal

import numpy as np

from neurodob.config import Checked, bounded
from neurodob.controllers.base import Driver
from neurodob.controllers.track import Track
from neurodob.errors import ConfigError
from neurodob.seeding import seed_sequence
from neurodob.signals import N_OBS, check_observation, E_PSI, E_Y, PSI, S, SPEED, V_Y, X, Y, YAW_RATE
from neurodob.vehicle.actuator import SteeringChain
from neurodob.vehicle.bicycle import BicycleModel

__all__ = ["HumanParts", "TwoPointConfig", "TwoPointDriver", "IntermittentConfig", "IntermittentDriver",
           "OptimalPreviewConfig", "OptimalPreviewDriver", "FAMILIES"]

_BLOCK = 4096          # standard normals drawn at a time
_V_MIN = 0.1           # speed floor of the geometry [m/s]


# ----------------------------------------------------------------------------------------------
# Configs
# ----------------------------------------------------------------------------------------------
@dataclass(frozen=True, kw_only=True)
class HumanParts(Checked):
    """The human parts every family has (keyword fields, all optional; 0 = off)."""

    name: str = ""
    description: str = ""
    delay_s: float = bounded(0.0, 0.0, 1.0)  # perception delay [s], whole control periods
    sample_period_s: float = bounded(0.0, 0.0, 2.0)  # perception refreshed every this [s]; 0 = every period
    sample_jitter_s: float = bounded(0.0, 0.0, "sample_period_s")  # std of each sampling interval [s] (random)
    dead_zone_m: float = bounded(0.0, 0.0, 1.0)  # satisficing zone on the lateral error from the aim line [m]
    dead_zone_rad: float = bounded(0.0, 0.0, 0.2)  # satisficing zone on the heading error [rad]
    lane_bias_m: float = bounded(0.0, -1.0, 1.0)  # aim line left (+) / right (-) of the lane centre [m]
    cut_left_m_per_1pm: float = bounded(0.0, 0.0, 500.0)  # inward aim offset per unit curvature, left curves [m per 1/m]
    cut_right_m_per_1pm: float = bounded(0.0, 0.0, 500.0)  # the same in right curves [m per 1/m]
    cut_max_m: float = bounded(1.0, 0.0, 3.0)  # cap of the curve-cutting offset [m]
    lag_s: float = bounded(0.0, 0.0, 1.0)  # neuromuscular first-order lag time constant [s]
    noise_std_rad: float = bounded(0.0, 0.0, 0.1)  # motor noise standard deviation [rad] (random)
    noise_bandwidth_hz: float = bounded(2.0, 0.0, 50.0)  # corner of the first-order noise filter [Hz]; 0 = white
    max_steer_rad: float = bounded(0.5, 0.01, 1.0)  # road-wheel angle limit [rad]

    _RANDOM = ("noise_std_rad", "sample_jitter_s")  # fields quiet() sets to 0

    @property
    def noisy(self) -> bool:
        """True when a random part is on."""
        return any(getattr(self, f) > 0.0 for f in self._RANDOM)

    def quiet(self):
        """The same config with every random part off."""
        return dataclasses.replace(self, **{f: 0.0 for f in self._RANDOM})


@dataclass(frozen=True)
class TwoPointConfig(HumanParts):
    """Two-point visual control (Salvucci & Gray 2004): ``d delta/dt = k_far d theta_far/dt +
    k_near d theta_near/dt + k_I theta_near``, ``theta`` the angle of a point seen from the driver,
    measured from the car's heading."""

    model: Literal["two_point"]
    near_distance_m: float = bounded(5.0, 1.0, 30.0)  # near point, a fixed distance ahead along the road [m]
    far_time_s: float = bounded(1.0, 0.2, 5.0)  # far point, this time of travel ahead [s]
    min_far_m: float = bounded(10.0, "near_distance_m", 100.0, lo_open=True)  # shortest far-point distance [m]
    k_far_rad_per_rad: float = bounded(0.4, 0.0, 20.0)  # steer per far-angle change [rad/rad]
    k_near_rad_per_rad: float = bounded(0.15, 0.0, 20.0)  # steer per near-angle change [rad/rad]
    k_integral_1ps: float = bounded(0.25, 0.0, 20.0)  # steer rate per near angle [rad/s per rad]


@dataclass(frozen=True)
class IntermittentConfig(HumanParts):
    """Intermittent adjustments on accumulated steering-error evidence (after Markkula et al. 2018)."""

    model: Literal["intermittent"]
    far_time_s: float = bounded(1.2, 0.2, 5.0)  # far aim point, this time of travel ahead [s]
    near_time_s: float = bounded(0.0, 0.0, "far_time_s")  # near aim point [s]; 0 = far point only
    near_weight: float = bounded(0.0, 0.0, 1.0, hi_open=True)  # weight of the near point's arc in [0, 1)
    min_preview_m: float = bounded(2.0, 0.5, 50.0)  # shortest aim distance [m]
    threshold_rad: float = bounded(0.002, 0.0, 0.1, lo_open=True)  # steering error below which no adjustment fires [rad]
    accumulation_time_s: float = bounded(0.3, 0.01, 5.0)  # leak time constant of the evidence accumulator [s]
    accumulator_noise_per_sqrt_s: float = bounded(0.0, 0.0, 10.0)  # accumulator noise density [1/sqrt(s)] (random)
    adjustment_duration_s: float = bounded(0.4, 0.05, 2.0)  # duration of one minimum-jerk adjustment [s]
    adjustment_gain: float = bounded(1.0, 0.0, 2.0, lo_open=True)  # adjustment amplitude per unit error [-]

    _RANDOM = ("noise_std_rad", "sample_jitter_s", "accumulator_noise_per_sqrt_s")

    def _check(self):
        if self.near_weight > 0.0 and self.near_time_s <= 0.0:
            raise ConfigError("needs near_time_s > 0", field="near_weight", value=self.near_weight)


@dataclass(frozen=True)
class OptimalPreviewConfig(HumanParts):
    """Optimal preview (MacAdam 1981): the constant steer minimising predicted lateral path errors."""

    model: Literal["optimal_preview"]
    preview_time_s: float = bounded(1.2, 0.2, 5.0)  # length T of the preview window [s]
    n_preview_points: int = bounded(10, 1, 50)  # error points, evenly over (0, T]
    gain: float = bounded(1.0, 0.0, 5.0, lo_open=True)  # multiplier on the optimal steer [-]


# ----------------------------------------------------------------------------------------------
# Shared parts
# ----------------------------------------------------------------------------------------------
def _substream(seed, key: int) -> np.random.Generator:
    """A generator on child ``key`` of the seed's sequence (like ``spawn``, without mutating it)."""
    ss = seed_sequence(seed)
    return np.random.default_rng(np.random.SeedSequence(ss.entropy, spawn_key=tuple(ss.spawn_key) + (key,),
                                                        pool_size=ss.pool_size))


class _Normals:
    """Standard normals from a generator, drawn in blocks (python floats)."""

    def __init__(self, rng: np.random.Generator):
        self._rng = rng
        self._block: list = []
        self._i = 0

    def __call__(self) -> float:
        if self._i >= len(self._block):
            self._block = self._rng.standard_normal(_BLOCK).tolist()
            self._i = 0
        w = self._block[self._i]
        self._i += 1
        return w


def _shrink(e: float, zone: float) -> float:
    """Soft dead zone: 0 inside ``[-zone, zone]``, the excess outside."""
    return e - zone if e > zone else (e + zone if e < -zone else 0.0)


class _Scene:
    """The road as the driver sees it: its aim line (bias, asymmetric cutting) and its perceived pose
    (dead zones)."""

    def __init__(self, cfg: HumanParts):
        self._bias = cfg.lane_bias_m
        self._cut_l, self._cut_r, self._cut_max = cfg.cut_left_m_per_1pm, cfg.cut_right_m_per_1pm, cfg.cut_max_m
        self._dz_m, self._dz_rad = cfg.dead_zone_m, cfg.dead_zone_rad
        self._dz = self._dz_m > 0.0 or self._dz_rad > 0.0

    def attach(self, road) -> None:
        self.track = Track(road)
        self.length = self.track.length_m
        xe, ye, he, _ = self.track.sample(self.length)
        self._end = (xe, ye, he)

    def offset(self, k: float) -> float:
        """Aim line's offset from the lane centre [m, left +] where the curvature is ``k`` [1/m]."""
        c = self._cut_l * k if k > 0.0 else self._cut_r * k
        m = self._cut_max
        c = m if c > m else (-m if c < -m else c)
        return self._bias + c

    def target(self, sp: float) -> tuple[float, float]:
        """World point [m] of the aim line at arc length ``sp`` (the road runs on straight past its end)."""
        if sp <= self.length:
            px, py, h, k = self.track.sample(sp)
            off = self.offset(k)
            return px - off * math.sin(h), py + off * math.cos(h)
        xe, ye, he = self._end
        d = sp - self.length
        b = self._bias
        return xe + d * math.cos(he) - b * math.sin(he), ye + d * math.sin(he) + b * math.cos(he)

    def pose(self, o: list) -> tuple[float, float, float]:
        """Perceived ``(x [m], y [m], psi [rad])``: the real pose, moved by the dead zones."""
        x, y, psi = o[X], o[Y], o[PSI]
        if self._dz:
            s = o[S]
            _, _, h, k = self.track.sample(s if s < self.length else self.length)
            e = o[E_Y] - self.offset(k)
            d = _shrink(e, self._dz_m) - e
            x -= d * math.sin(h)
            y += d * math.cos(h)
            ep = o[E_PSI]
            psi += _shrink(ep, self._dz_rad) - ep
        return x, y, psi


class _Senses:
    """Perception delay (whole periods) then sample-and-hold (optionally jittered intervals)."""

    def __init__(self, cfg: HumanParts, ts: float):
        self._ts = ts
        self._n_delay = int(round(cfg.delay_s / ts))
        self._period = cfg.sample_period_s
        self._jitter = cfg.sample_jitter_s
        self._n_sample = max(1, int(round(self._period / ts))) if self._period > 0.0 else 1
        self.reset(None)

    def reset(self, seed) -> None:
        self._buf = [None] * self._n_delay
        self._i = 0
        self._held = None
        self._left = 0
        self._gauss = _Normals(_substream(seed, 1)) if self._jitter > 0.0 else None

    def _interval(self) -> int:
        if self._gauss is None:
            return self._n_sample
        n = int(round((self._period + self._jitter * self._gauss()) / self._ts))
        return n if n > 1 else 1

    def see(self, p):
        """The percept the steering law gets this period (None: nothing has arrived yet)."""
        if self._n_delay:
            buf, i = self._buf, self._i
            p, buf[i] = buf[i], p
            self._i = i + 1 if i + 1 < self._n_delay else 0
            if p is None:
                return None
        if self._left <= 0:
            self._held = p
            self._left = self._interval()
        self._left -= 1
        return self._held


class _Motor:
    """Neuromuscular lag, band-limited motor noise, steering limit."""

    def __init__(self, cfg: HumanParts, ts: float):
        self._arm = SteeringChain(0.0, cfg.lag_s, 0.0, ts)
        sigma = cfg.noise_std_rad
        rho = math.exp(-2.0 * math.pi * cfg.noise_bandwidth_hz * ts) if cfg.noise_bandwidth_hz > 0.0 else 0.0
        self._sigma, self._rho = sigma, rho
        self._w = sigma * math.sqrt(1.0 - rho * rho)
        self._umax = cfg.max_steer_rad
        self.reset(None)

    def reset(self, seed) -> None:
        self._arm.reset()
        self.noise = 0.0
        if self._sigma > 0.0:
            self._gauss = _Normals(_substream(seed, 0))
            self.noise = self._gauss() * self._sigma   # stationary start

    def out(self, u: float) -> float:
        u = self._arm.step(u)
        if self._sigma > 0.0:
            self.noise = self._rho * self.noise + self._w * self._gauss()
            u += self.noise
        m = self._umax
        return m if u > m else (-m if u < -m else u)

    def sync(self, applied_steer_rad: float) -> float:
        """Arm at the applied angle less this period's noise; returns that arm angle [rad]."""
        a = float(applied_steer_rad) - self.noise
        self._arm.output = a
        return a


def _local(px: float, py: float, x: float, y: float, c: float, s: float) -> tuple[float, float]:
    """Point (px, py) in the frame at (x, y) with direction (c, s): (ahead, left) [m]."""
    dx, dy = px - x, py - y
    return c * dx + s * dy, -s * dx + c * dy


class _HumanDriver(Driver):
    """A steering law wrapped in the human parts: subclasses give ``_perceive`` and ``_decide``."""

    def __init__(self, config: HumanParts, bike: BicycleModel):
        self.config = config
        self.model = bike
        self.name = f"driver:{config.name}" if config.name else f"driver:{config.model}"
        self._ts = bike.ts_s
        self._scene = _Scene(config)
        self._senses = _Senses(config, self._ts)
        self._motor = _Motor(config, self._ts)
        self.noisy = config.noisy
        self._road = None

    def quiet(self):
        """The same driver with every random part off."""
        return type(self)(self.config.quiet(), self.model)

    def reset(self, road=None, seed=None) -> None:
        """Attach ``road`` (needed before :meth:`step`), clear all state, re-seed the random parts."""
        self._road = road
        if road is not None:
            self._scene.attach(road)
        self._senses.reset(seed)
        self._motor.reset(seed)
        self._reset_law(seed)

    def step(self, obs) -> float:
        """Road-wheel angle [rad] the driver applies this period."""
        if type(obs) is not np.ndarray or len(obs) != N_OBS:  # one line for a wrong vector, not an IndexError
            obs = check_observation(obs, f"{type(self).__name__}.step(obs)")
        if self._road is None:
            raise ConfigError(f"a {self.config.model} driver needs a road: call reset(road, seed) before step()")
        o = obs.tolist()
        return self._motor.out(self._decide(self._senses.see(self._perceive(o))))

    def sync(self, applied_steer_rad: float) -> None:
        """Internal steering state (arm, and the law's own state) at the wheel's commanded angle."""
        self._sync_law(self._motor.sync(applied_steer_rad))

    # -- the law -----------------------------------------------------------------------------------
    def _reset_law(self, seed) -> None:
        raise NotImplementedError

    def _perceive(self, o: list):
        raise NotImplementedError

    def _decide(self, p) -> float:
        raise NotImplementedError

    def _sync_law(self, arm_rad: float) -> None:
        raise NotImplementedError


# ----------------------------------------------------------------------------------------------
# Two-point visual control
# ----------------------------------------------------------------------------------------------
class TwoPointDriver(_HumanDriver):
    """Two-point visual control model of steering.

    Salvucci, D. D. & Gray, R. (2004). A two-point visual control model of steering. *Perception*
    33(10), 1233-1248. The driver looks at a near point a fixed distance ``near_distance_m`` ahead on
    its aim line (lane position) and a far point ``far_time_s`` of travel ahead (at least ``min_far_m``:
    the upcoming road), and steers by the *rate* law

        d delta / dt = k_far d theta_far / dt + k_near d theta_near / dt + k_I theta_near

    with ``theta`` the visual angle of each point measured from the car's heading. In discrete time
    each period adds ``k_far dtheta_far + k_near dtheta_near + k_I theta_near T_s`` to an internal
    steering integrator (clipped at ``max_steer_rad``), which :meth:`sync` sets. The ``k_I`` term
    drives the near angle to zero, so on a straight there is no steady lateral error; in a curve of
    curvature ``kappa`` it settles with the near point dead ahead: ``kappa D_near^2 / 2`` inside the
    aim line, plus ``D_near`` times the angle by which the heading points out of the curve (the
    sideslip; 0.19 m in all on a 100 m radius at 50 km/h with a 5 m near point) -- the model's own
    corner cutting. The paper's gains act on its simulator's steering
    angle; here they are road-wheel gains [rad/rad] for this car.

    Parameters
    ----------
    config : :class:`TwoPointConfig`.
    bike : :class:`~neurodob.vehicle.bicycle.BicycleModel` (its control period ``ts_s`` is used).
    """

    def __init__(self, config: TwoPointConfig, bike: BicycleModel):
        super().__init__(config, bike)
        self._dn = config.near_distance_m
        self._tf = config.far_time_s
        self._dfmin = config.min_far_m
        self._kf, self._kn = config.k_far_rad_per_rad, config.k_near_rad_per_rad
        self._ki_ts = config.k_integral_1ps * self._ts
        self._umax = config.max_steer_rad
        self.reset(None, 0)

    def _reset_law(self, seed) -> None:
        self._delta = 0.0
        self._prev = None

    def _perceive(self, o: list) -> tuple[float, float]:
        x, y, psi = self._scene.pose(o)
        c, sn = math.cos(psi), math.sin(psi)
        s = o[S]
        v = o[SPEED]
        d = (v if v > _V_MIN else _V_MIN) * self._tf
        lx, ly = _local(*self._scene.target(s + self._dn), x, y, c, sn)
        near = math.atan2(ly, lx)
        lx, ly = _local(*self._scene.target(s + (d if d > self._dfmin else self._dfmin)), x, y, c, sn)
        return near, math.atan2(ly, lx)

    def _decide(self, p) -> float:
        if p is None:
            return self._delta
        near, far = p
        prev = self._prev
        if prev is None:
            prev = p
        u = self._delta + self._kf * (far - prev[1]) + self._kn * (near - prev[0]) + self._ki_ts * near
        m = self._umax
        self._delta = m if u > m else (-m if u < -m else u)
        self._prev = p
        return self._delta

    def _sync_law(self, arm_rad: float) -> None:
        self._delta = arm_rad


# ----------------------------------------------------------------------------------------------
# Intermittent adjustments
# ----------------------------------------------------------------------------------------------
def _min_jerk(tau: float) -> float:
    """Minimum-jerk step 0 -> 1 over ``tau`` in [0, 1]."""
    return tau * tau * tau * (10.0 + tau * (-15.0 + 6.0 * tau))


class IntermittentDriver(_HumanDriver):
    """Intermittent steering: discrete adjustments on accumulated evidence of a steering error.

    After Markkula, G., Boer, E., Romano, R. & Merat, N. (2018). Sustained sensorimotor control as
    intermittent decisions about prediction errors: computational framework and application to ground
    vehicle steering. *Biological Cybernetics* 112, 181-207. The framework's three parts, here:

    * *perceptual error*: the steering the road ahead calls for, ``delta_aim = (L + K_us V^2) c`` with
      ``c`` the curvature of the arc from the car's direction of travel through the far aim point
      (blended with a near one by ``near_weight``), less the steering the driver has already committed
      to -- the prediction of the adjustments issued so far (each is predicted to cancel its share of
      the error, the framework's prediction primitive): ``eps = delta_aim - delta_planned``;
    * *evidence accumulation*: a leaky accumulator ``dA/dt = (eps / threshold - A) / tau`` plus noise of
      density ``accumulator_noise_per_sqrt_s`` (a random part); for a constant error it tends to
      ``eps / threshold``, so an error below ``threshold_rad`` never fires;
    * *motor primitive*: when ``|A| >= 1`` an adjustment of amplitude ``adjustment_gain * eps`` starts,
      a minimum-jerk step of ``adjustment_duration_s`` (bell-shaped steering rate, zero outside), and
      ``A`` resets. Adjustments superpose; the steering rate is zero between them.

    :meth:`sync` moves the steering baseline so the current value is the applied angle (ongoing
    adjustments go on from there), and the committed steering with it. ``adjustments`` lists
    ``(period index, amplitude [rad])`` of every adjustment issued since the last :meth:`reset`.

    Parameters
    ----------
    config : :class:`IntermittentConfig`.
    bike : :class:`~neurodob.vehicle.bicycle.BicycleModel` (``ts_s``, ``wheelbase_m``, ``understeer_gradient``).
    """

    def __init__(self, config: IntermittentConfig, bike: BicycleModel):
        super().__init__(config, bike)
        self._L, self._kus = bike.wheelbase_m, bike.understeer_gradient
        self._tf, self._tn, self._wn = config.far_time_s, config.near_time_s, config.near_weight
        self._dmin = config.min_preview_m
        self._inv_th = 1.0 / config.threshold_rad
        self._leak = 1.0 - math.exp(-self._ts / config.accumulation_time_s)
        self._acc_sigma = config.accumulator_noise_per_sqrt_s * math.sqrt(self._ts)
        self._dur_steps = config.adjustment_duration_s / self._ts
        self._g = config.adjustment_gain
        self.reset(None, 0)

    def _reset_law(self, seed) -> None:
        self._k = 0
        self._acc = 0.0
        self._base = 0.0          # completed adjustments (and sync shifts) [rad]
        self._planned = 0.0       # baseline plus every issued adjustment's amplitude [rad]
        self._active: list = []   # [start step, amplitude]
        self._current = 0.0
        self.adjustments: list = []   # (step, amplitude [rad]) of every adjustment issued since reset
        self._gauss = _Normals(_substream(seed, 2)) if self._acc_sigma > 0.0 else None

    def _arc(self, sp: float, x: float, y: float, c: float, s: float) -> float:
        lx, ly = _local(*self._scene.target(sp), x, y, c, s)
        d2 = lx * lx + ly * ly
        return 0.0 if d2 < 1e-6 else 2.0 * ly / d2

    def _perceive(self, o: list) -> float:
        x, y, psi = self._scene.pose(o)
        v = o[SPEED]
        vt = v if v > _V_MIN else _V_MIN
        chi = psi + math.atan2(o[V_Y], vt)
        c, sn = math.cos(chi), math.sin(chi)
        s = o[S]
        d = vt * self._tf
        curv = self._arc(s + (d if d > self._dmin else self._dmin), x, y, c, sn)
        if self._wn > 0.0:
            d = vt * self._tn
            curv += self._wn * (self._arc(s + (d if d > self._dmin else self._dmin), x, y, c, sn) - curv)
        return (self._L + self._kus * vt * vt) * curv

    def _decide(self, p) -> float:
        k = self._k
        self._k = k + 1
        if p is not None:
            err = p - self._planned
            self._acc += self._leak * (err * self._inv_th - self._acc)
            if self._gauss is not None:
                self._acc += self._acc_sigma * self._gauss()
            if self._acc >= 1.0 or self._acc <= -1.0:
                amp = self._g * err
                self._active.append([k, amp])
                self.adjustments.append((k, amp))
                self._planned += amp
                self._acc = 0.0
        u = self._base
        if self._active:
            n = self._dur_steps
            keep = []
            for a in self._active:
                tau = (k - a[0] + 1) / n
                if tau >= 1.0:
                    self._base += a[1]
                    u += a[1]
                else:
                    u += a[1] * _min_jerk(tau)
                    keep.append(a)
            self._active = keep
        self._current = u
        return u

    def _sync_law(self, arm_rad: float) -> None:
        shift = arm_rad - self._current
        self._base += shift
        self._planned += shift
        self._current = arm_rad


# ----------------------------------------------------------------------------------------------
# Optimal preview
# ----------------------------------------------------------------------------------------------
class OptimalPreviewDriver(_HumanDriver):
    """Optimal preview control: the constant steer minimising the predicted lateral path errors.

    After MacAdam, C. C. (1981). Application of an optimal preview control for simulation of
    closed-loop automobile driving. *IEEE Transactions on Systems, Man, and Cybernetics* 11(6),
    393-399. The driver carries its own linear model of the car (built here from the bicycle's mass,
    yaw inertia, axle distances and cornering stiffnesses, independent of the project's LQR/preview
    controllers): in the car's heading frame, states ``z = (y, psi, v_y, r)``,

        dy/dt = v_y + V psi,  dpsi/dt = r,  d(v_y, r)/dt = A(V) (v_y, r) + B delta,

    discretised exactly over the window. From the perceived ``v_y`` and ``r`` (``y = psi = 0`` now) it
    predicts the lateral position at ``n_preview_points`` times ``t_j = j T / n`` over the window
    ``T = preview_time_s`` for a steer held constant, ``y_j = F_j (v_y, r) + G_j delta``, and compares
    it with the aim line's lateral position ``l_j`` at arc length ``s + V t_j`` seen from the car. The
    steer minimising ``sum_j (l_j - y_j)^2`` (MacAdam's uniform weighting) has the closed form

        delta = gain * sum_j G_j (l_j - F_j (v_y, r)) / sum_j G_j^2.

    A longer window averages over more of the road: smoother steering, and turning in earlier (once
    the curve enters the window). The gains are cached per speed (0.25 m/s bins).

    Parameters
    ----------
    config : :class:`OptimalPreviewConfig`.
    bike : :class:`~neurodob.vehicle.bicycle.BicycleModel` (``ts_s`` and the vehicle numbers).
    """

    def __init__(self, config: OptimalPreviewConfig, bike: BicycleModel):
        super().__init__(config, bike)
        n = config.n_preview_points
        self._times = [config.preview_time_s * (j + 1) / n for j in range(n)]
        self._gain = config.gain
        self._cache: dict = {}
        self.reset(None, 0)

    def gains(self, v_mps: float) -> tuple[list, float, float]:
        """``(a_j, b_vy, b_r)`` at speed ``v_mps`` [m/s]: ``delta = gain (sum_j a_j l_j - b_vy v_y - b_r r)``."""
        key = int(round(max(v_mps, 1.0) * 4.0))
        hit = self._cache.get(key)
        if hit is None:
            hit = self._cache[key] = self._design(key / 4.0)
        return hit

    def _design(self, v: float) -> tuple[list, float, float]:
        from scipy.linalg import expm

        b = self.model
        m, iz, lf, lr, cf, cr = b.mass_kg, b.yaw_inertia_kgm2, b.lf_m, b.lr_m, b.caf_npr, b.car_npr
        M = np.zeros((5, 5))
        M[0, 1], M[0, 2], M[1, 3] = v, 1.0, 1.0
        M[2, 2] = -2.0 * (cf + cr) / (m * v)
        M[2, 3] = -v - 2.0 * (cf * lf - cr * lr) / (m * v)
        M[3, 2] = -2.0 * (cf * lf - cr * lr) / (iz * v)
        M[3, 3] = -2.0 * (cf * lf * lf + cr * lr * lr) / (iz * v)
        M[2, 4], M[3, 4] = 2.0 * cf / m, 2.0 * cf * lf / iz
        F, G = [], []
        for t in self._times:        # (z, delta) held: exp(M t) maps (0, 0, v_y, r, delta) to y(t)
            row = expm(M * t)[0]
            F.append((row[2], row[3]))
            G.append(row[4])
        den = sum(g * g for g in G)
        a = [g / den for g in G]
        return a, sum(aj * f[0] for aj, f in zip(a, F)), sum(aj * f[1] for aj, f in zip(a, F))

    def _reset_law(self, seed) -> None:
        self._u = 0.0

    def _perceive(self, o: list) -> tuple:
        x, y, psi = self._scene.pose(o)
        c, sn = math.cos(psi), math.sin(psi)
        v = o[SPEED]
        vt = v if v > _V_MIN else _V_MIN
        s = o[S]
        target, times = self._scene.target, self._times
        lat = [_local(*target(s + vt * t), x, y, c, sn)[1] for t in times]
        return lat, o[V_Y], o[YAW_RATE], vt

    def _decide(self, p) -> float:
        if p is None:
            return self._u
        lat, vy, r, v = p
        a, bv, br = self.gains(v)
        u = 0.0
        for aj, lj in zip(a, lat):
            u += aj * lj
        self._u = self._gain * (u - bv * vy - br * r)
        return self._u

    def _sync_law(self, arm_rad: float) -> None:
        return None


FAMILIES = {
    "two_point": (TwoPointConfig, TwoPointDriver),
    "intermittent": (IntermittentConfig, IntermittentDriver),
    "optimal_preview": (OptimalPreviewConfig, OptimalPreviewDriver),
}
