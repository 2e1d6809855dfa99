"""The command line's messages: Python's :mod:`logging`, one logger tree ``pcs``.

Results (JSON lines, tables) go to stdout with ``print``; everything a person
reads while a command runs (what it is doing, where it wrote, warnings) goes
through a ``pcs.*`` logger to stderr, one line each, prefixed ``pcs COMMAND:``.

Levels, set once per command by :func:`configure` from ``-q/--quiet`` and
``-v/--verbose``:

========== ============ =======================================================
flag       level        shows
========== ============ =======================================================
``-q``     WARNING      warnings and errors only (no progress bars either)
(none)     INFO         what the command is doing and where it wrote
``-v``     DEBUG        also the effective arguments, tool output (CMake), timings
========== ============ =======================================================

Library code only logs; nothing is printed unless a command configured the
handler, so tests and notebooks stay quiet.
"""

import contextlib
import logging
import os
import sys

__all__ = ["configure", "command", "get", "shown", "level_for"]

_ROOT = "pcs"


class _StderrHandler(logging.StreamHandler):
    """A stream handler that writes to the *current* ``sys.stderr`` (looked up per record).

    Binding the stream at configuration time would keep writing to a stream a
    test harness or caller has since replaced.
    """

    def __init__(self):
        super().__init__(sys.stderr)

    @property
    def stream(self):
        return sys.stderr

    @stream.setter
    def stream(self, value):  # StreamHandler.__init__ assigns it; the property ignores it
        pass


class _Format(logging.Formatter):
    def __init__(self, command):
        super().__init__()
        self.command = command

    def format(self, record):
        text = record.getMessage()
        if record.exc_info:
            text += "\n" + self.formatException(record.exc_info)
        tag = f"{record.levelname.lower()}: " if record.levelno >= logging.WARNING else ""
        return f"pcs {self.command}: {tag}{text}"


def level_for(verbose=False, quiet=False):
    """The logging level of a command run with ``--verbose`` / ``--quiet`` (quiet wins)."""
    if quiet:
        return logging.WARNING
    return logging.DEBUG if verbose else logging.INFO


def _remove_handler(root):
    for h in list(root.handlers):
        if isinstance(h, _StderrHandler):
            root.removeHandler(h)


def configure(command, verbose=False, quiet=False):
    """Send the ``pcs`` loggers to stderr, labelled ``pcs COMMAND:``; returns the level set.

    Idempotent: a second call replaces the handler (one per process).
    """
    root = logging.getLogger(_ROOT)
    _remove_handler(root)
    handler = _StderrHandler()
    handler.setFormatter(_Format(command))
    root.addHandler(handler)
    level = level_for(verbose, quiet)
    root.setLevel(level)
    root.propagate = False
    return level


@contextlib.contextmanager
def command(name, verbose=False, quiet=False):
    """:func:`configure` for the block, then the library is silent again (as before the block)."""
    root = logging.getLogger(_ROOT)
    before = (root.level, root.propagate)
    configure(name, verbose, quiet)
    try:
        yield
    finally:
        _remove_handler(root)
        root.setLevel(before[0])
        root.propagate = before[1]


def get(name):
    """The logger ``pcs.<name>`` (``name`` may already start with ``pcs.``)."""
    return logging.getLogger(name if name == _ROOT or name.startswith(_ROOT + ".") else f"{_ROOT}.{name}")


def shown(path):
    """``path`` as a message shows it: relative to the working directory (never absolute)."""
    try:
        return os.path.relpath(os.fspath(path))
    except ValueError:  # another drive (Windows): nothing relative exists
        return os.fspath(path)
