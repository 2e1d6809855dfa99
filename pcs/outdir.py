"""Output folders the project owns.

A run writes into a temporary sibling folder that replaces the target only
when everything was written (:func:`atomic_dir`), or straight into a folder
it has claimed (:func:`claim_dir`). Either way a folder is replaced or
written into only if it is new, empty, or a pcs output: it carries the
marker file :data:`MARKER`, which every output folder gets, or it lies in
the project's own ignored ``out/`` folder. A folder of the user's (any
other content) is refused with an error naming it, and left as it was.
"""

import contextlib
import shutil
import tempfile
from pathlib import Path

from pcs.errors import InputFileError

__all__ = ["atomic_dir", "claim_dir", "check_target", "MARKER"]

#: The file that marks a folder as a pcs output (safe to replace).
MARKER = ".pcs-output"


def check_target(target):
    """Raise :class:`InputFileError` unless ``target`` is absent, an empty folder or a pcs output folder."""
    target = Path(target)
    if not target.exists():
        return
    if not target.is_dir():
        raise InputFileError(target, None, "the --out target exists and is not a folder; choose a new or empty folder")
    if (target / MARKER).is_file() or not any(target.iterdir()) or _in_project_out(target):
        return
    raise InputFileError(target, None, f"the folder holds files pcs did not write (no {MARKER}); choose a new "
                                       f"or empty --out folder, nothing was changed")


def _in_project_out(target):
    """Inside the project's own ignored ``out/`` (outputs of earlier versions carry no marker)."""
    from pcs.paths import project_root

    out = (project_root() / "out").resolve()
    t = Path(target).resolve()
    return t != out and out in t.parents


def claim_dir(target):
    """Create (or reuse) ``target`` as an output folder to write into; returns it as a Path."""
    target = Path(target)
    check_target(target)
    target.mkdir(parents=True, exist_ok=True)
    (target / MARKER).write_text("written by pcs; the folder may be replaced by the next run\n")
    return target


@contextlib.contextmanager
def atomic_dir(target):
    """Yield a temporary folder that becomes ``target`` on success.

    On an exception the temporary folder is removed and ``target`` (if it
    existed) is left as it was. ``target`` must pass :func:`check_target`.
    """
    target = Path(target).resolve()
    check_target(target)
    target.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{target.name}-", dir=target.parent))
    try:
        yield tmp
        (tmp / MARKER).write_text("written by pcs; the folder may be replaced by the next run\n")
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    old = None
    if target.exists():
        old = target.parent / (tmp.name + "-old")
        target.rename(old)
    tmp.rename(target)
    if old is not None:
        shutil.rmtree(old, ignore_errors=True)
