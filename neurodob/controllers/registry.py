"""The controller registry: ``--controller`` names resolved to controller objects, once, at the edge.

Names (the ``--controller`` values): ``lqr`` (the paper's -K x), ``lqr-ff`` (with Rajamani's
curvature feed-forward), ``dob`` (LQR + conventional DOB in the paper's form: the curve is part of the
disturbance), ``dob-known-curvature`` (LQR + a DOB whose residual knows the curve), ``lqr-ff-dob``
(LQR+FF + a DOB whose residual knows the curve), ``preview`` (optimal discrete preview control: the
LQR augmented with the curvature of the next N control steps), ``preview-dob`` (preview + the DOB,
residual knowing the curve), ``driver`` (a surrogate
human driver profile, ``--driver``), ``neurodob`` (LQR + learned compensation, ``--model``).
Every controller designs on the nominal model ``BicycleModel.from_plant(plant)``; none sees the
plant's mismatch knobs.
"""
from __future__ import annotations

from neurodob.controllers.base import Controller
from neurodob.controllers.dob import DOBConfig, DOBController, DisturbanceObserver
from neurodob.controllers.driver import driver_names, load_driver, make_driver
from neurodob.controllers.preview import (PREVIEW_DOB_CONFIG, PREVIEW_DOB_WEIGHTS, PREVIEW_WEIGHTS, PreviewConfig,
                                          PreviewController)
from neurodob.controllers.lqr import LQRController, LQRFeedforwardController, LQRWeights, speed_schedule
from neurodob.config import from_dict
from neurodob.errors import ConfigError
from neurodob.vehicle.bicycle import BicycleModel
from neurodob.vehicle.plant_config import PlantConfig, load_plant

__all__ = ["make_controller", "controller_names"]

_NAMES = ("lqr", "lqr-ff", "dob", "dob-known-curvature", "lqr-ff-dob", "preview", "preview-dob", "driver",
          "neurodob")
_DOB_NAMES = ("dob", "dob-known-curvature", "lqr-ff-dob", "preview-dob")


def controller_names() -> list[str]:
    """The names :func:`make_controller` accepts."""
    return list(_NAMES)


def _plant_config(plant) -> PlantConfig:
    """``plant`` itself when it is a :class:`PlantConfig`, else the profile it names (resolved here, once)."""
    return plant if isinstance(plant, PlantConfig) else load_plant(plant)


def _options(cls, value, section: str, default=None):
    """``value`` as a ``cls`` (a frozen config dataclass): itself, ``default`` (or ``cls()``) for None, or
    a mapping checked by :func:`neurodob.config.from_dict` (errors name ``section``)."""
    if value is None:
        return cls() if default is None else default
    if isinstance(value, cls):
        return value
    return from_dict(cls, value, section)


def make_controller(name: str, plant=None, driver=None, model=None, **kwargs) -> Controller:
    """Build controller ``name`` for ``plant`` (a :class:`PlantConfig`; a profile name or path is resolved once).

    Parameters
    ----------
    name : one of :func:`controller_names`, or a plug-in ``FILE.py:Class`` / ``package.module:Class`` (a
        subclass of :class:`neurodob.Controller`, constructed as ``Class(plant_config, **kwargs)``: a sweep or
        robustness entry's ``options`` are its keyword arguments; a plug-in file is code and runs as such).
    plant : the :class:`PlantConfig` the controller designs for (its nominal vehicle, speed, control
        period), or a profile name / YAML path resolved once here (None = ``default``).
    driver : a driver specification (:func:`~neurodob.controllers.driver.load_driver`), or a built-in
        name / YAML path / plug-in entry (``driver`` only; default ``D0``).
    model : NeuroDOB checkpoint file (``neurodob`` only, required).
    kwargs : ``weights`` (:class:`~neurodob.controllers.lqr.LQRWeights` or a mapping) for the LQR-based ones
        (default: the paper's Bryson weights; ``preview`` / ``preview-dob``: their own tuned ``PREVIEW_WEIGHTS`` /
        ``PREVIEW_DOB_WEIGHTS``),
        ``dob`` (:class:`DOBConfig` or a mapping) for ``dob``, ``dob-known-curvature`` and ``lqr-ff-dob``,
        ``preview`` (:class:`~neurodob.controllers.preview.PreviewConfig` or a mapping) for ``preview``
        and ``preview-dob`` (default: ``PreviewConfig()`` / ``PREVIEW_DOB_CONFIG``).
    """
    from neurodob.plugins import is_entry

    if is_entry(name):  # a user's own controller: FILE.py:Class or package.module:Class
        if model is not None:
            raise ConfigError(f"controller {name!r}: a plug-in takes no --model (give its own parameters as options)")
        from neurodob.plugins import construct, load_class

        return construct(load_class(name, Controller), name, None, _plant_config(plant), **kwargs)
    if name not in _NAMES:
        raise ConfigError(f"unknown controller {name!r}; available: {', '.join(_NAMES)} "
                          f"(or a plug-in FILE.py:Class / package.module:Class)")
    allowed = {"lqr": {"weights"}, "lqr-ff": {"weights"}, "preview": {"weights", "preview"}, "driver": set(), "neurodob": {"weights", "epsilon1_rad"},
               **{n: {"weights", "dob"} for n in _DOB_NAMES}, "preview-dob": {"weights", "preview", "dob"}}[name]
    extra = sorted(set(kwargs) - allowed)
    if extra:
        raise ConfigError(f"controller {name!r}: unknown option {extra[0]!r}; allowed: "
                          f"{', '.join(sorted(allowed)) or 'none'}")
    if name == "neurodob":
        if model is None:
            raise ConfigError("--controller neurodob needs --model FILE")
        from neurodob.controllers.neurodob import NeuroDOBController  # numba kernels: loaded on demand

        opts = {}
        if "weights" in kwargs:
            opts["lqr_weights"] = _options(LQRWeights, kwargs["weights"], "lqr")
        if "epsilon1_rad" in kwargs:
            opts["epsilon1_rad"] = kwargs["epsilon1_rad"]
        return NeuroDOBController.from_checkpoint(model, _plant_config(plant), **opts)
    cfg = _plant_config(plant)
    bike = BicycleModel.from_plant(cfg)
    if name == "driver":
        return make_driver(load_driver(driver or "D0"), cfg)
    schedule = speed_schedule(cfg)  # the model-based controllers schedule over speed when the plant's varies
    if name.startswith("preview"):
        w = kwargs.get("weights")
        dob = name == "preview-dob"
        base = PreviewController(bike, _options(LQRWeights, w, "lqr", PREVIEW_DOB_WEIGHTS if dob else PREVIEW_WEIGHTS),
                                 _options(PreviewConfig, kwargs.get("preview"), "preview",
                                          PREVIEW_DOB_CONFIG if dob else None), schedule)
    else:
        weights = _options(LQRWeights, kwargs.get("weights"), "lqr")
        base = (LQRFeedforwardController if name.startswith("lqr-ff") else LQRController)(bike, weights, schedule)
    if name in _DOB_NAMES:
        return DOBController(base, _options(DOBConfig, kwargs.get("dob"), "dob"), known_curvature=name != "dob",
                             name=name)
    return base
