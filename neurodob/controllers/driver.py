"""Surrogate human drivers: a preview path follower with the human parts added.

The steering law (``model: preview``) looks at the road ahead at one (far) or two (near and far)
preview points ``T`` seconds ahead along the road (distance ``D = max(V_x T, min_preview_m)``) and
steers onto the arc through the car that reaches the point, pure-pursuit style, with the driver's
internal model of the car's steady yaw gain:

    alpha    = angle of the previewed point seen from the CG, measured from the CG's direction of
               travel (heading psi plus sideslip atan(v_y / V_x))
    c_i      = 2 sin(alpha) / l_d          curvature of the arc through the car to point i [1/m]
    c        = (1 - w_near) c_far + w_near c_near
    c        = c - w_ff c_road + w_ff kappa(s + V_x T_ff)    optional curvature feed-forward: a share
               w_ff of the curve is taken from the curvature ahead, and the preview then corrects only
               the car's deviation from the road (c_road: the same preview arc drawn from the road's
               own point at the car's station)
    delta_0  = gain (L + K_us V_x^2) c                        demanded road-wheel angle [rad]

On a constant-radius curve every preview point lies on the arc the car is on, so c = kappa and with
``gain = 1`` the driver holds the lane centre exactly (the MacAdam / CarSim idea of steering from the
predicted path error, in its simplest geometric form). Then the human parts, in this order:

1. curve cutting: each previewed point is moved towards the inside of the curve by
   ``cut_gain_m_per_1pm * kappa`` (capped at ``cut_max_m``), so the car runs on an inner line;
2. reaction (transport) delay ``delay_s``, a buffer of whole control periods;
3. neuromuscular lag, first order with time constant ``lag_s``, whose output moves at most
4. ``steer_rate_limit_radps`` (0 = none) -- delay, lag and rate limit are
   :class:`neurodob.vehicle.actuator.SteeringChain`, the same chain as the plant's steering actuator;
5. motor noise: band-limited (first-order, ``noise_bandwidth_hz``) Gaussian noise with standard
   deviation ``noise_std_rad``, seeded by the seed given to :meth:`PreviewDriver.reset`;
6. clip to ``max_steer_rad``.

All angles are road-wheel angles. Profiles live in ``neurodob/data/drivers`` (see its README).
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from collections.abc import Mapping
from typing import Any, Literal

import numpy as np

from neurodob.vehicle.bicycle import BicycleModel
from neurodob.config import DATA_DIR, Checked, bounded, load_config_file, resolve_named_file
from neurodob.vehicle.actuator import SteeringChain
from neurodob.controllers.base import Driver
from neurodob.controllers.track import Track
from neurodob.seeding import seed_sequence
from neurodob.errors import ConfigError
from neurodob.signals import N_OBS, check_observation, PSI, S, SPEED, V_Y, X, Y

__all__ = ["DriverConfig", "PluginDriverConfig", "PreviewDriver", "load_driver", "make_driver", "driver_names",
           "driver_spec_types", "DRIVER_DIR"]

DRIVER_DIR = DATA_DIR / "drivers"
_NOISE_BLOCK = 4096


@dataclass(frozen=True)
class DriverConfig(Checked):
    """A preview driver profile. The first six keys are required in a driver file."""

    model: Literal["preview"]
    preview_time_s: float = bounded(lo=0.1, hi=5.0)  # far preview time T [s]
    delay_s: float = bounded(lo=0.0, hi=1.0)  # reaction (transport) delay [s]
    lag_s: float = bounded(lo=0.0, hi=1.0)  # neuromuscular first-order lag time constant [s]; 0 = none
    gain: float = bounded(lo=0.0, hi=5.0, lo_open=True)  # multiplier on the geometric steering demand [-]
    noise_std_rad: float = bounded(lo=0.0, hi=0.1)  # motor noise standard deviation at the road wheel [rad]
    name: str = ""
    description: str = ""
    near_preview_time_s: float = bounded(0.0, 0.0, "preview_time_s")  # second, near preview point [s]; 0 = single-point model
    near_weight: float = bounded(0.0, 0.0, 1.0, hi_open=True)  # weight of the near point's demand in [0, 1)
    curvature_ff_weight: float = bounded(0.0, 0.0, 1.0)  # share of the curve taken from its curvature ahead, [0, 1]
    curvature_ff_time_s: float = bounded(0.0, 0.0, 5.0)  # where that curvature is read, ahead of the car [s]
    cut_gain_m_per_1pm: float = bounded(0.0, 0.0, 500.0)  # inward target offset per unit curvature [m per 1/m]
    cut_max_m: float = bounded(1.0, 0.0, 3.0)  # cap of that offset [m]
    steer_rate_limit_radps: float = bounded(0.0, 0.0, 10.0)  # road-wheel rate limit [rad/s]; 0 = none
    noise_bandwidth_hz: float = bounded(2.0, 0.0, 50.0)  # corner of the first-order noise filter [Hz]; 0 = white
    max_steer_rad: float = bounded(0.5, 0.01, 1.0)  # road-wheel angle limit [rad]
    min_preview_m: float = bounded(2.0, 0.5, 50.0)  # shortest preview distance (low speed) [m]

    def _check(self):
        if self.near_weight > 0.0 and self.near_preview_time_s <= 0.0:
            raise ConfigError("needs near_preview_time_s > 0", field="near_weight", value=self.near_weight)


@dataclass(frozen=True)
class PluginDriverConfig(Checked):
    """A driver of the user's own (``model: plugin``): ``entry`` names a subclass of :class:`neurodob.Driver`,
    built as ``Class(plant_config, **params)`` (:mod:`neurodob.plugins`; a plug-in file is code and runs as
    such). ``base_dir`` is the folder a relative ``FILE.py`` entry is taken from (the YAML file's own
    folder; filled in by :func:`load_driver`); ``source`` the file that named it (for errors)."""

    model: Literal["plugin"]
    entry: str
    params: Any = None  # keyword arguments of the constructor: a mapping of names to values
    name: str = ""
    description: str = ""
    base_dir: str = ""
    source: str = ""

    def _check(self):
        if self.params is not None and (not isinstance(self.params, Mapping)
                                        or not all(isinstance(k, str) for k in self.params)):
            raise ConfigError("expected a mapping of keyword arguments", field="params", value=self.params)
        from neurodob.plugins import is_entry

        if not is_entry(self.entry):
            raise ConfigError("expected FILE.py:Class or package.module:Class", field="entry", value=self.entry)


def driver_names() -> list[str]:
    """Built-in driver profiles (``neurodob/data/drivers/*.yaml``)."""
    return sorted(p.stem for p in DRIVER_DIR.glob("*.yaml"))


def _families() -> dict:
    """``model:`` value -> (config class, driver class) of every built-in family."""
    from neurodob.controllers import humans

    return {"preview": (DriverConfig, PreviewDriver), **humans.FAMILIES}


def driver_spec_types() -> tuple:
    """The driver specification types :func:`load_driver` returns (one per family, and plug-ins)."""
    return tuple(c for c, _ in _families().values()) + (PluginDriverConfig,)


def load_driver(spec):
    """A driver specification: a built-in name (``D0`` ... ``D9``), a YAML path or a plug-in entry.

    A YAML file's ``model:`` key selects the family (``preview``, ``two_point``, ``intermittent``,
    ``optimal_preview``; see ``neurodob/data/drivers/README.md``) or ``plugin`` (``entry:
    FILE.py:Class`` relative to the YAML file, ``params:`` its keyword arguments). ``FILE.py:Class`` or
    ``package.module:Class`` on its own is a plug-in without parameters. Errors name the file and field.
    Returns the family's config (or a :class:`PluginDriverConfig`); :func:`make_driver` builds the driver.
    """
    if isinstance(spec, driver_spec_types()):
        return spec
    from neurodob.plugins import is_entry, load_class

    if is_entry(spec) and not str(spec).endswith((".yaml", ".yml")):
        cfg = PluginDriverConfig(model="plugin", entry=str(spec), name=str(spec).rpartition(":")[2])
        load_class(cfg.entry, Driver)  # fails here, at the edge, naming the entry
        return cfg
    path = resolve_named_file(str(spec), DRIVER_DIR, "driver")
    from neurodob.config import load_yaml

    data = load_yaml(path, "driver")
    families = _families()
    model = data.get("model", "preview") if isinstance(data, Mapping) else "preview"
    if not isinstance(model, str):
        raise ConfigError(f"expected a name, got {type(model).__name__}", field="model", value=model, file=path)
    if model == "plugin":
        cfg = load_config_file(PluginDriverConfig, path, "driver", data=data,
                               prepare=lambda d: {"name": path.stem, **d, "base_dir": str(path.parent),
                                                  "source": str(path)})
        load_class(cfg.entry, Driver, cfg.base_dir, path)
        return cfg
    if model not in families:
        raise ConfigError(f"unknown driver model; allowed: {', '.join([*families, 'plugin'])}", field="model",
                          value=model, file=path)
    return load_config_file(families[model][0], path, "driver", data=data, prepare=lambda d: {"name": path.stem, **d})


def make_driver(spec, plant) -> "Driver":
    """The :class:`neurodob.Driver` of specification ``spec`` (from :func:`load_driver`) for ``plant`` (a
    :class:`~neurodob.vehicle.plant_config.PlantConfig`): built-in families design on its nominal
    bicycle model, a plug-in is constructed as ``Class(plant, **params)``."""
    if isinstance(spec, PluginDriverConfig):
        from neurodob.plugins import construct, load_class

        source = spec.source or None
        cls = load_class(spec.entry, Driver, spec.base_dir or None, source)
        drv = construct(cls, spec.entry, source, plant, **dict(spec.params or {}))
        if spec.name and getattr(drv, "name", None) in (None, "driver"):
            drv.name = f"driver:{spec.name}"
        return drv
    for cfg_cls, drv_cls in _families().values():
        if isinstance(spec, cfg_cls):
            return drv_cls(spec, BicycleModel.from_plant(plant))
    raise ConfigError(f"not a driver specification: {type(spec).__name__} (use neurodob.controllers.load_driver)")


class PreviewDriver(Driver):
    """Preview path follower with delay, lag, rate limit, noise and curve cutting."""

    def __init__(self, config: DriverConfig, model: BicycleModel):
        self.config = config
        self.model = model
        self.name = f"driver:{config.name}" if config.name else "driver"
        ts = model.ts_s
        self._ts = ts
        self._L = model.wheelbase_m
        self._kus = model.understeer_gradient
        self._gain = config.gain
        self._t_far = config.preview_time_s
        self._t_near = config.near_preview_time_s
        self._w_near = config.near_weight
        self._w_ff = config.curvature_ff_weight
        self._t_ff = config.curvature_ff_time_s
        self._cut = config.cut_gain_m_per_1pm
        self._cut_max = config.cut_max_m
        self._dmin = config.min_preview_m
        self._arm = SteeringChain(config.delay_s, config.lag_s, config.steer_rate_limit_radps, ts)
        self._umax = config.max_steer_rad
        sigma = config.noise_std_rad
        if config.noise_bandwidth_hz > 0.0:
            rho = math.exp(-2.0 * math.pi * config.noise_bandwidth_hz * ts)
        else:
            rho = 0.0
        self._rho = rho
        self._w_scale = sigma * math.sqrt(1.0 - rho * rho)
        self._sigma = sigma
        self.noisy = sigma > 0.0
        self._road = None
        self.reset(None, 0)

    def quiet(self) -> "PreviewDriver":
        """The same driver without motor noise."""
        return PreviewDriver(dataclasses.replace(self.config, noise_std_rad=0.0), self.model)

    def sync(self, applied_steer_rad: float) -> None:
        """The arm (lag and rate-limit state) at the wheel's commanded angle less this period's noise;
        the reaction-delay buffer keeps the demands the driver has already formed. The driver's own last
        command leaves it as it is (so that a driver synchronised to itself is exactly the driver, clip included)."""
        u = float(applied_steer_rad)
        if u != self._last:
            self._arm.output = u - self._noise

    # -- state ------------------------------------------------------------------------------------
    def reset(self, road=None, seed=None) -> None:
        """Attach ``road`` (needed before :meth:`step`), clear buffers and filters, re-seed the noise."""
        self._road = road
        if road is not None:
            self._track = Track(road)
            self._length = self._track.length_m
            xe, ye, he, _ = self._track.sample(self._length)
            self._end = (xe, ye, he)
        self._arm.reset()
        self._rng = np.random.default_rng(seed_sequence(seed))
        self._noise = 0.0
        if self._sigma > 0.0:
            # stationary start: the first sample already has the profile's standard deviation
            self._noise = float(self._rng.standard_normal()) * self._sigma
        self._wblock = []
        self._iw = 0
        self.demand_rad = 0.0
        self._last = math.nan

    # -- geometry ---------------------------------------------------------------------------------
    def _target(self, sp: float) -> tuple[float, float, float, float]:
        """Road point at arc length ``sp`` [m] and the aim point (shifted inwards when cutting)."""
        if sp <= self._length:
            px, py, h, k = self._track.sample(sp)
            if self._cut > 0.0:
                off = self._cut * k
                m = self._cut_max
                off = m if off > m else (-m if off < -m else off)
                return px, py, px - off * math.sin(h), py + off * math.cos(h)
            return px, py, px, py
        xe, ye, he = self._end                      # past the end: the road continues straight
        d = sp - self._length
        px, py = xe + d * math.cos(he), ye + d * math.sin(he)
        return px, py, px, py

    @staticmethod
    def _arc(px, py, x, y, c, s) -> float:
        """Curvature [1/m] of the arc through (x, y) with direction (c, s) that reaches (px, py)."""
        dx, dy = px - x, py - y
        lx = c * dx + s * dy
        ly = -s * dx + c * dy
        d2 = lx * lx + ly * ly
        return 0.0 if d2 < 1e-6 else 2.0 * ly / d2

    # -- control ----------------------------------------------------------------------------------
    def step(self, obs) -> float:
        """Road-wheel angle [rad] the driver applies this period."""
        if type(obs) is not np.ndarray or len(obs) != N_OBS:  # one line for a wrong vector, not an IndexError
            obs = check_observation(obs, f"{type(self).__name__}.step(obs)")
        if self._road is None:
            raise ConfigError("a preview driver needs a road: call reset(road, seed) before step()")
        obs = obs.tolist()  # python floats: numpy scalar arithmetic would double the cost
        s, x, y, v = obs[S], obs[X], obs[Y], obs[SPEED]
        vt = v if v > 0.1 else 0.1
        chi = obs[PSI] + math.atan2(obs[V_Y], vt)        # direction of travel of the CG
        c, sn = math.cos(chi), math.sin(chi)
        w_ff = self._w_ff
        if w_ff > 0.0:                                  # the road's own arc from the car's station
            rx, ry, hr, _ = self._track.sample(s if s < self._length else self._length)
            rc, rs = math.cos(hr), math.sin(hr)
        d = vt * self._t_far
        qx, qy, px, py = self._target(s + (d if d > self._dmin else self._dmin))
        curv = self._arc(px, py, x, y, c, sn)
        if w_ff > 0.0:
            curv -= w_ff * self._arc(qx, qy, rx, ry, rc, rs)
        if self._w_near > 0.0:
            d = vt * self._t_near
            qx, qy, px, py = self._target(s + (d if d > self._dmin else self._dmin))
            near = self._arc(px, py, x, y, c, sn)
            if w_ff > 0.0:
                near -= w_ff * self._arc(qx, qy, rx, ry, rc, rs)
            curv += self._w_near * (near - curv)
        if w_ff > 0.0:
            sf = s + vt * self._t_ff
            curv += w_ff * (self._track.sample(sf)[3] if sf <= self._length else 0.0)
        u = self._gain * (self._L + self._kus * vt * vt) * curv
        self.demand_rad = u
        u = self._arm.step(u)  # reaction delay, neuromuscular lag, steering-rate limit
        if self._sigma > 0.0:
            self._noise = self._rho * self._noise + self._w_scale * self._white()
            u += self._noise
        m = self._umax
        u = m if u > m else (-m if u < -m else u)
        self._last = u
        return u

    def _white(self) -> float:
        if self._iw >= len(self._wblock):
            self._wblock = self._rng.standard_normal(_NOISE_BLOCK).tolist()
            self._iw = 0
        w = self._wblock[self._iw]
        self._iw += 1
        return w
