"""The errors softfix reports to users as one line (the CLI prints them without a traceback)."""


class SoftfixError(Exception):
    """Base class: a problem with the user's input or run directory, explained in the message."""


class ConfigError(SoftfixError):
    """A scene config that cannot be used: bad YAML, an unknown key, a wrong value, a missing file."""


class RunDirError(SoftfixError):
    """A run directory that lacks what a stage needs (e.g. no frames.parquet)."""


class StartInCollisionError(SoftfixError):
    """A start configuration that penetrates an obstacle deeper than a simulation explains."""


class GeometryWarning(UserWarning):
    """Geometry that loads but is probably not what the user meant (e.g. a hull far from its mesh)."""
