"""The one error type of voxwalk.

Every message names the input (file, field, frame) and what was expected, on one line, so the
CLI can print it as ``error: <message>`` and exit non-zero.
"""


class VoxwalkError(Exception):
    """A user-facing error: bad input, bad config, impossible request."""


class ConfigError(VoxwalkError):
    """A configuration value is missing, unknown, of the wrong type or impossible."""
