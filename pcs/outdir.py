"""Output folders the project owns.

A run writes into a temporary sibling folder that replaces the target only
when everything was written (:func:`atomic_dir`), or straight into a folder
it has claimed (:func:`claim_dir`). Either way a folder is replaced or
written into only if it is new, empty, or a pcs output: it carries the
marker file :data:`MARKER`, which every output folder gets, or it lies in
the project's own ignored ``out/`` folder. A folder of the user's (any
other content) is refused with an error naming it, and left as it was; so
is a target that exists and is a file, or one the user cannot write.

Output folders are made ``0755`` whatever the temporary folder's mode. The
temporary sibling is named ``.<name>.pcs-partial-<pid>-<random>``: a run
killed before the swap (SIGKILL, power loss) leaves it behind, and the next
run into the same target removes every such sibling whose process is gone.
"""

import contextlib
import os
import re
import shutil
import tempfile
from pathlib import Path

from pcs.errors import InputFileError

__all__ = ["atomic_dir", "atomic_file", "claim_dir", "check_target", "remove_stale_partials", "MARKER", "DIR_MODE"]

#: The file that marks a folder as a pcs output (safe to replace).
MARKER = ".pcs-output"


#: Mode of every output folder.
DIR_MODE = 0o755


def _writable_ancestor(path):
    p = Path(path).resolve()
    while not p.exists():
        p = p.parent
    return p


def check_target(target):
    """Raise :class:`InputFileError` unless ``target`` is absent, an empty folder or a pcs output folder, and
    the folder that will hold it is writable (checked before a run, not after it)."""
    target = Path(target)
    holder = _writable_ancestor(target.parent if target.exists() else target)
    if not os.access(holder, os.W_OK | os.X_OK):
        raise InputFileError(target, None, f"cannot write here ({holder} is not writable); choose another --out")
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
    target.chmod(DIR_MODE)
    (target / MARKER).write_text("written by pcs; the folder may be replaced by the next run\n")
    return target


@contextlib.contextmanager
def atomic_file(path):
    """Yield a temporary path beside ``path`` that replaces it on success (``os.replace``), so a file written
    into a claimed folder is never seen half-written; on an exception the temporary file is removed."""
    path = Path(path)
    tmp = path.with_name(f".{path.name}.pcs-partial-{os.getpid()}{path.suffix}")
    try:
        yield tmp
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            tmp.unlink()
        raise


@contextlib.contextmanager
def atomic_dir(target):
    """Yield a temporary folder that becomes ``target`` on success.

    On an exception the temporary folder is removed and ``target`` (if it
    existed) is left as it was. ``target`` must pass :func:`check_target`.
    """
    target = Path(target).resolve()
    check_target(target)
    target.parent.mkdir(parents=True, exist_ok=True)
    remove_stale_partials(target)
    tmp = Path(tempfile.mkdtemp(prefix=f".{target.name}.pcs-partial-{os.getpid()}-", dir=target.parent))
    try:
        tmp.chmod(DIR_MODE)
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


def _alive(pid):
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # someone else's process
        return True
    return True


def remove_stale_partials(target):
    """Remove the temporary siblings of ``target`` that runs killed before their swap left behind
    (``.<name>.pcs-partial-<pid>-*``, with or without ``-old``, whose process is gone); returns how many."""
    target = Path(target).resolve()
    pat = re.compile(rf"^\.{re.escape(target.name)}\.pcs-partial-(\d+)-")
    n = 0
    if not target.parent.is_dir():
        return 0
    for p in target.parent.iterdir():
        m = pat.match(p.name)
        if m and p.is_dir() and not _alive(int(m.group(1))):
            shutil.rmtree(p, ignore_errors=True)
            n += 1
    return n
