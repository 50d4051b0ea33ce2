"""Exceptions raised by rockdem.

Every error a user can cause is a :class:`RockdemError`; the CLI prints its message after
``error:`` and exits with code 2. Messages name the file, the key or block, the value found and
what was expected, so that one line is enough to fix the input.
"""

from __future__ import annotations


class RockdemError(Exception):
    """Base class of all errors rockdem raises on purpose."""


class SceneError(RockdemError):
    """Invalid scene input (file or Python constructors).

    Parameters
    ----------
    message : str
        What is wrong and what was expected.
    where : str, optional
        Location, e.g. ``"cases/slope.toml: [[block]] 'b3'.vertices"``; prefixed to the message.
    """

    def __init__(self, message: str, where: str | None = None):
        self.where = where
        self.detail = message
        super().__init__(f"{where}: {message}" if where else message)


class SolverError(RockdemError):
    """A solver cannot run the scene as declared (missing law, unsupported physics, ...)."""


class UnstableRunError(RockdemError):
    """A run became numerically unstable; the last good state has been written."""


class OutputError(RockdemError):
    """The output folder cannot be used or written (refused, locked, read-only, disk full).

    Parameters
    ----------
    message : str
        What is wrong and what to do.
    where : str, optional
        Location, e.g. ``"s.toml: output folder 'out/s'"``; prefixed to the message.
    """

    def __init__(self, message: str, where: str | None = None):
        self.where = where
        self.detail = message
        super().__init__(f"{where}: {message}" if where else message)


class RunInterrupted(KeyboardInterrupt):
    """A run stopped by Ctrl-C (SIGINT) at a chunk boundary.

    Attributes
    ----------
    message : str
        One line: where the run stopped, whether a checkpoint was written and how to resume.
    resumable : bool
        True if a checkpoint of the state at the interruption was written.
    """

    def __init__(self, message: str, resumable: bool):
        self.message = message
        self.resumable = resumable
        super().__init__(message)


class OutputWarning(UserWarning):
    """The outputs of a run will be large (or larger than the free disk space)."""
