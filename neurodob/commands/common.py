"""Helpers shared by several commands (not a command itself)."""
from __future__ import annotations

__all__ = ["data_plant", "datasets_plant"]


def data_plant(meta: dict, source=None, choose: str | None = "--plant P"):
    """The :class:`~neurodob.vehicle.plant_config.PlantConfig` training data were collected on: a
    checkpoint's or dataset's ``plant_config`` (a dict), else its ``plant`` profile name, else ``default``
    (data that record no plant at all, from before plants were recorded).

    A recorded plant that does not load is an error, never a silent fallback to ``default``: a
    ``plant_config`` that fails its checks, or a ``plant`` name that is no profile, raises one
    :class:`~neurodob.errors.ConfigError` naming ``source`` (the checkpoint or dataset file, where given)
    and the field. ``choose``: the command's option that picks the plant instead (named in the message), or
    None for a command without one.
    """
    from neurodob.config import from_dict
    from neurodob.errors import ConfigError, NeurodobError
    from neurodob.vehicle.plant_config import PlantConfig, load_plant

    hint = "; its data were collected on a plant that does not load here" + (
        f" (give {choose} to choose one)" if choose else "")
    pc = meta.get("plant_config")
    if pc is not None:
        if not isinstance(pc, dict):
            raise ConfigError(f"expected a mapping, got {type(pc).__name__}{hint}", field="plant_config", file=source)
        try:
            return from_dict(PlantConfig, pc)
        except NeurodobError as exc:
            raise ConfigError(f"{exc}{hint}", field="plant_config", file=source) from None
    name = meta.get("plant")
    if name is None:
        return load_plant("default")
    if not isinstance(name, str):
        raise ConfigError(f"expected a plant profile name, got {type(name).__name__}{hint}", field="plant",
                          file=source)
    try:
        return load_plant(name)
    except NeurodobError as exc:
        raise ConfigError(f"{exc}{hint}", field="plant", value=name, file=source) from None


def datasets_plant(datasets, choose: str | None = None):
    """The one :class:`~neurodob.vehicle.plant_config.PlantConfig` several datasets were collected on
    (:func:`data_plant` of each, naming its file): ``default`` when none records a plant; datasets recorded on
    different plants are one :class:`~neurodob.errors.ConfigError` naming two of the files, never the default
    plant in their place. ``choose``: as in :func:`data_plant`."""
    from neurodob.errors import ConfigError

    found = []   # (plant config, file) of the datasets that record a plant
    for d in datasets:
        meta = d.metadata
        if meta.get("plant_config") is not None or meta.get("plant") is not None:
            found.append((data_plant(meta, source=d.path, choose=choose), d.path))
    if not found:
        return data_plant({}, choose=choose)
    cfg, first = found[0]
    for other, path in found[1:]:
        if other != cfg:
            raise ConfigError(f"was collected on plant {other.name!r}, {first} on {cfg.name!r}: the datasets of one model "
                              "must share their plant" + (f" (or give {choose})" if choose else ""),
                              field="plant", file=path)
    return cfg
