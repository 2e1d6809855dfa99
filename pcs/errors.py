"""The project's domain exceptions.

Every error raised on bad user input is one of these, and its message names
what was wrong and where (file, line, field).
"""

__all__ = ["PcsError", "ProblemError", "InputFileError", "BuildError", "BackendError"]


class PcsError(Exception):
    """Base class of every error this project raises on purpose."""


class ProblemError(PcsError, ValueError):
    """An MPC problem description (bounds, weights, parameters) is inconsistent."""


class InputFileError(PcsError, ValueError):
    """A user-supplied file (cases, drive cycle, ...) is missing or malformed.

    Parameters
    ----------
    path : str
        The file.
    line : int or None
        1-based line number, when the problem is on one line.
    message : str
        What is wrong (the field, the value).
    """

    def __init__(self, path, line, message):
        self.path = str(path)
        self.line = line
        self.message = message
        where = f"{self.path}:{line}" if line is not None else self.path
        super().__init__(f"{where}: {message}")


class BuildError(PcsError, RuntimeError):
    """Code generation or the CMake build failed, or the built library is missing."""


class BackendError(PcsError, ValueError):
    """An unknown backend name, or a backend that cannot run here."""
