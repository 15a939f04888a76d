"""The one error type of voxwalk.

Every message names the input (file, field, frame) and what was expected, on one line, so the
CLI can print it as ``error: <message>`` and exit non-zero.
"""


class VoxwalkError(Exception):
    """A user-facing error: bad input, bad config, impossible request. The message is kept on one
    line (a line break inside it, e.g. from a file name, becomes a space)."""

    def __init__(self, *args):
        if len(args) == 1 and isinstance(args[0], str):
            args = (" ".join(args[0].splitlines()),)
        super().__init__(*args)


class ConfigError(VoxwalkError):
    """A configuration value is missing, unknown, of the wrong type or impossible."""


class Interrupted(BaseException):
    """SIGINT or SIGTERM arrived: raised from the signal handler of the CLI (a BaseException, like
    KeyboardInterrupt, so that ``except Exception`` does not swallow it) so that every ``finally``
    and context manager removes its temporary outputs before the process exits with
    128 + the signal number (130 for SIGINT, 143 for SIGTERM)."""

    def __init__(self, signame: str, exit_code: int):
        super().__init__(signame)
        self.signame = signame
        self.exit_code = exit_code
