"""Atomic output folders: a run writes into a temporary sibling folder that
replaces the target only when everything was written."""

import contextlib
import shutil
import tempfile
from pathlib import Path

__all__ = ["atomic_dir"]


@contextlib.contextmanager
def atomic_dir(target):
    """Yield a temporary folder that becomes ``target`` on success.

    On an exception the temporary folder is removed and ``target`` (if it
    existed) is left as it was.
    """
    target = Path(target).resolve()
    target.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{target.name}-", dir=target.parent))
    try:
        yield tmp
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
