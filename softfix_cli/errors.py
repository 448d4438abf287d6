"""The errors softfix reports to users as one line (the CLI prints them without a traceback), and
the signals that stop it as Ctrl-C does."""

import signal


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


class Stopped(KeyboardInterrupt):
    """A signal asking softfix to stop (SIGTERM: `kill`, a cluster's scheduler, a shutdown),
    raised where Ctrl-C raises KeyboardInterrupt, so that every stage stops for it as for Ctrl-C
    (one code path): finished work is stored, worker processes are stopped, one line is said."""

    def __init__(self, signum: int) -> None:
        super().__init__(signum)
        self.signum = signum


def stop_on_sigterm() -> None:
    """Make SIGTERM raise `Stopped` in this (the main) thread from now on."""

    def stop(signum: int, _frame: object) -> None:
        raise Stopped(signum)

    signal.signal(signal.SIGTERM, stop)


def interruption(exc: BaseException | None) -> tuple[str, int]:
    """How an interruption (Ctrl-C, or `Stopped`) is said, and its exit code: 128 + the signal's
    number, as a shell reports a process the signal ended (130 for SIGINT, 143 for SIGTERM)."""
    signum = int(getattr(exc, "signum", signal.SIGINT))
    what = "interrupted" if signum == signal.SIGINT else f"stopped by {signal.Signals(signum).name}"
    return what, 128 + signum
