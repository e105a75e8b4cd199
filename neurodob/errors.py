"""Exceptions with one-line messages that the command line prints as they are."""


class NeurodobError(Exception):
    """Base class: the message is one line a user can act on; the CLI exits non-zero with it."""


class ConfigError(NeurodobError, ValueError):
    """A configuration file or value is invalid (names the file/field and the allowed range)."""


class InputError(NeurodobError, ValueError):
    """A runtime input (command, observation, file) is invalid."""
