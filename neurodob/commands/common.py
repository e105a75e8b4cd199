"""Helpers shared by several commands (not a command itself)."""
from __future__ import annotations

__all__ = ["data_plant"]


def data_plant(meta: dict, source=None):
    """The :class:`~neurodob.vehicle.plant_config.PlantConfig` training data were collected on: a
    checkpoint's or dataset's ``plant_config`` (a dict), else its ``plant`` profile name, else ``default``
    (data that record no plant at all, from before plants were recorded).

    A recorded plant that does not load is an error, never a silent fallback to ``default``: a
    ``plant_config`` that fails its checks, or a ``plant`` name that is no profile, raises one
    :class:`~neurodob.errors.ConfigError` naming ``source`` (the checkpoint or dataset file, where given)
    and the field. Use ``--plant`` to choose the plant yourself.
    """
    from neurodob.config import from_dict
    from neurodob.errors import ConfigError, NeurodobError
    from neurodob.vehicle.plant_config import PlantConfig, load_plant

    hint = "; its data were collected on a plant that does not load here (give --plant P to choose one)"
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
