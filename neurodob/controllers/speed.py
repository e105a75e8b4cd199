"""Longitudinal speed tracking through the acceleration command: ``SpeedTracking(lateral, plant_cfg)``.

A lateral controller (any :class:`~neurodob.controllers.base.Controller`) steers; this one adds the
longitudinal acceleration command (:mod:`neurodob.controllers.base`, "Longitudinal commands") so that the
car follows the plant's set speed without the plant's own speed hold: the constant ``speed.speed_mps``, or,
with ``speed.profile: curves``, the braking-into-curves profile of the road given at :meth:`reset`
(:class:`~neurodob.vehicle.speed_profile.SpeedProfile`, the same profile the plant's speed hold would follow).

Control law, per control period T_s, with V_set and a_ff = V_set dV_set/ds the profile's speed and
acceleration at the car's arc length ``obs[S]`` and V = ``obs[SPEED]``:

    e = V_set - V,   a = clip(a_ff + k_p e + k_i I, accel_min, accel_max),   I += e T_s (only while unclipped).

The plant turns the command into the force ``m a`` plus the rolling resistance and drag it meets
(:meth:`neurodob.vehicle.plant.Plant.step`), so the feed-forward tracks the profile's ramps and the
integral takes out what that model misses (grades, the tyres' slip losses). Defaults: k_p = 2 1/s,
k_i = 1 1/s^2 (k_i = k_p^2 / 4: critically damped, both poles at -1 1/s), limits [-8, 3] m/s^2
(:data:`ACCEL_RANGE_MPS2`, also the dm_control tasks' action bounds). Measured on map1 braking into curves
(top speed 25 m/s, 3 m/s^2 lateral limit; the speed 12-25 m/s), with LQR+FF steering: |V - V_set| at most
0.031 m/s (``default`` plant) and 0.034 m/s (``realistic``, through its driveline and brakes), against
0.029 and 0.048 m/s for the plant's own speed hold (``tests/test_speed_control.py`` holds it to 0.06 m/s).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from neurodob.config import Checked, bounded
from neurodob.controllers.base import Controller
from neurodob.errors import require_type
from neurodob.signals import SPEED, S
from neurodob.vehicle.plant_config import PlantConfig
from neurodob.vehicle.speed_profile import SpeedProfile

__all__ = ["ACCEL_RANGE_MPS2", "SpeedTracking", "SpeedTrackingConfig"]

# Longitudinal acceleration commands [m/s^2]: braking to -8 (near the friction limit of a dry road,
# mu g = 8.8 at mu 0.9; beyond comfort braking, about -3.5, as an emergency stop needs), accelerating to
# +3 (a mid-size car's 0-100 km/h in about 9 s).
ACCEL_RANGE_MPS2 = (-8.0, 3.0)


@dataclass(frozen=True)
class SpeedTrackingConfig(Checked):
    """Gains and limits of the speed-tracking law (module doc)."""

    kp_per_s: float = bounded(2.0, 0.0, 50.0)          # acceleration per speed error [(m/s^2)/(m/s)]
    ki_per_s2: float = bounded(1.0, 0.0, 100.0)        # acceleration per integrated speed error [(m/s^2)/m]
    accel_min_mps2: float = bounded(ACCEL_RANGE_MPS2[0], -20.0, 0.0)
    accel_max_mps2: float = bounded(ACCEL_RANGE_MPS2[1], 0.0, 20.0)


class SpeedTracking(Controller):
    """``lateral`` steers; the acceleration command follows the plant's set speed (module doc).

    Parameters
    ----------
    lateral : the steering controller (its ``step``, ``reset`` and ``run_info`` are passed through).
    plant_cfg : the :class:`~neurodob.vehicle.plant_config.PlantConfig` driven: its ``speed`` section (the set
        speed, and with ``profile: curves`` the profile's limits) and its control period (the integrator's step).
    config : :class:`SpeedTrackingConfig`.
    """

    longitudinal = True

    def __init__(self, lateral: Controller, plant_cfg: PlantConfig, config: SpeedTrackingConfig = SpeedTrackingConfig()):
        require_type(plant_cfg, PlantConfig, "SpeedTracking(plant_cfg)", "use neurodob.vehicle.plant_config.load_plant(name)")
        self.lateral = lateral
        self.speed_cfg = plant_cfg.speed
        self.config = config
        self.name = f"{getattr(lateral, 'name', type(lateral).__name__)}+speed"
        self._ts_s = float(plant_cfg.simulation.control_timestep_s)
        self._kp, self._ki = config.kp_per_s, config.ki_per_s2
        self._lo, self._hi = config.accel_min_mps2, config.accel_max_mps2
        self.profile: SpeedProfile | None = None
        self.reset()

    def reset(self, road=None, seed=None) -> None:
        """Reset the lateral controller, the integrator and the target: the road's profile with
        ``profile: curves`` (and a road), else the constant set speed."""
        self.lateral.reset(road, seed)
        self.profile = SpeedProfile(self.speed_cfg, road) if self.speed_cfg.profile == "curves" and road is not None else None
        self._integral_m = 0.0
        self.last_speed_set_mps = self.speed_cfg.speed_mps

    def step(self, obs: np.ndarray) -> float:
        """The lateral controller's road-wheel angle [rad]."""
        return self.lateral.step(obs)

    def attach_sensors(self, sensors) -> None:
        """Passed on to the lateral controller."""
        if hasattr(self.lateral, "attach_sensors"):
            self.lateral.attach_sensors(sensors)

    def speed_set_at(self, s_m: float) -> tuple[float, float]:
        """(set speed [m/s], its feed-forward acceleration [m/s^2]) at arc length ``s_m`` [m]."""
        if self.profile is None:
            return self.speed_cfg.speed_mps, 0.0
        return self.profile.at(s_m)

    def accel_cmd_mps2(self, obs: np.ndarray) -> float:
        """a_ff + k_p e + k_i I, clipped to the limits [m/s^2]; the integrator stops while clipped."""
        v_set, a_ff = self.speed_set_at(float(obs[S]))
        err = v_set - float(obs[SPEED])
        self.last_speed_set_mps = v_set
        a = a_ff + self._kp * err + self._ki * self._integral_m
        if a > self._hi:
            return self._hi
        if a < self._lo:
            return self._lo
        self._integral_m += err * self._ts_s
        return a

    def run_info(self) -> dict:
        """The lateral controller's counters, if it keeps any."""
        return self.lateral.run_info() if hasattr(self.lateral, "run_info") else {}
