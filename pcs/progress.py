"""One progress display for every command that runs longer than a couple of seconds.

A command opens a reporting scope (:func:`reporting`); long loops inside it
(:func:`pcs.plant.run.run_cycle`, the benchmark's loops, the studies) ask
:func:`bar` for a progress bar and get one only inside such a scope, so
library calls and tests stay silent. Bars are tqdm's, written to stderr,
and silent when stderr is not a terminal or with ``quiet``.
"""

import contextlib
import contextvars
import sys

__all__ = ["reporting", "bar", "Bar"]

_SCOPE = contextvars.ContextVar("pcs_progress_scope", default=None)


@contextlib.contextmanager
def reporting(command, quiet=False, stream=None):
    """Within this block, :func:`bar` returns live bars labelled ``pcs COMMAND: ...``."""
    token = _SCOPE.set({"command": command, "quiet": quiet, "stream": stream})
    try:
        yield
    finally:
        _SCOPE.reset(token)


class Bar:
    """A progress bar (a no-op outside :func:`reporting`): ``update(n)``, ``close()``, a context manager."""

    def __init__(self, label, total, unit="step"):
        scope = _SCOPE.get()
        self._t = None
        if scope is not None and not scope["quiet"]:
            from tqdm import tqdm

            stream = scope["stream"] or sys.stderr
            self._t = tqdm(total=total, desc=f"pcs {scope['command']}: {label}", unit=unit, file=stream,
                           disable=None if not hasattr(stream, "isatty") else not stream.isatty(),
                           mininterval=0.5, leave=True, dynamic_ncols=True)

    def update(self, n=1):
        if self._t is not None:
            self._t.update(n)

    def close(self):
        if self._t is not None:
            self._t.close()
            self._t = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def bar(label, total, unit="step"):
    """A :class:`Bar` for ``total`` units of work labelled ``label``."""
    return Bar(label, total, unit)
