"""Named errors shared by every layer.

AlexError is what the CLI turns into one clear line and exit code 2; anything
else escaping to the top is a bug and keeps its traceback.
"""


class AlexError(Exception):
    """A user-facing error: the message says what went wrong and what to do."""


class ConfigError(AlexError):
    """A configuration or model file (TOML, .fis, calibration) is unusable."""


class OutputError(AlexError):
    """stdout (or another output) cannot take what a command writes: a full
    disk, /dev/full. It ends the command (exit 1) wherever it happens."""
