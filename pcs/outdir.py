"""Output folders the project owns.

A run writes into a temporary sibling folder that replaces the target only
when everything was written (:func:`atomic_dir`), or straight into a folder
it has claimed (:func:`claim_dir`). Either way a folder is replaced or
written into only if it is new, empty, or a pcs output: it carries the
marker file :data:`MARKER`, which every output folder gets, or it lies in
the project's own ignored ``out/`` folder. A folder of the user's (any
other content) is refused with an error naming it, and left as it was; so
is a target that exists and is a file, or one the user cannot write.

``force=True`` (the commands' ``--force``) lets a run write into a folder
of the user's anyway, but it replaces only the files the command writes,
each one atomically (``os.replace``), and leaves every other file as it
was; it never marks such a folder as a pcs output, so a later run without
``--force`` still refuses it. A target that is a file is refused even then.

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

__all__ = ["add_force_argument", "atomic_dir", "atomic_file", "claim_dir", "check_target", "remove_stale_partials", "MARKER", "DIR_MODE"]

#: The file that marks a folder as a pcs output (safe to replace).
MARKER = ".pcs-output"


#: Mode of every output folder.
DIR_MODE = 0o755


def add_force_argument(parser):
    """Add ``--force`` to a command that writes an ``--out`` folder."""
    parser.add_argument("--force", action="store_true",
                        help="write into an --out folder pcs did not create: replace only the files this command "
                             "writes (each atomically) and leave every other file there as it was")


def _writable_ancestor(path):
    p = Path(path).resolve()
    while not p.exists():
        p = p.parent
    return p


def _foreign(target):
    """``target`` is a folder of the user's: it exists, holds something and is not a pcs output."""
    target = Path(target)
    return (target.is_dir() and not (target / MARKER).is_file() and any(target.iterdir())
            and not _in_project_out(target))


def check_target(target, force=False):
    """Raise :class:`InputFileError` unless ``target`` is absent, an empty folder or a pcs output folder (or,
    with ``force``, any folder), and the folder that will hold it is writable (checked before a run, not
    after it)."""
    target = Path(target)
    holder = _writable_ancestor(target.parent if target.exists() else target)
    if not os.access(holder, os.W_OK | os.X_OK):
        raise InputFileError(target, None, f"cannot write here ({holder} is not writable); choose another --out")
    if not target.exists():
        return
    if not target.is_dir():
        raise InputFileError(target, None, "the --out target exists and is not a folder; choose a new or empty folder")
    if force or not _foreign(target):
        return
    raise InputFileError(target, None, f"the folder holds files pcs did not write (no {MARKER}); choose a new "
                                       f"or empty --out folder, or add --force to replace only the files this "
                                       f"command writes; nothing was changed")


def _in_project_out(target):
    """Inside the project's own ignored ``out/`` (outputs of earlier versions carry no marker)."""
    from pcs.paths import project_root

    out = (project_root() / "out").resolve()
    t = Path(target).resolve()
    return t != out and out in t.parents


def claim_dir(target, force=False):
    """Create (or reuse) ``target`` as an output folder to write into; returns it as a Path. With ``force`` a
    folder of the user's is written into but neither re-moded nor marked (its files are the user's)."""
    target = Path(target)
    check_target(target, force)
    if _foreign(target):
        return target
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
def atomic_dir(target, force=False):
    """Yield a temporary folder that becomes ``target`` on success.

    On an exception the temporary folder is removed and ``target`` (if it
    existed) is left as it was. ``target`` must pass :func:`check_target`.
    With ``force`` and a folder of the user's as ``target``, each file
    written is moved into it (``os.replace``, one file at a time) and nothing
    else there is touched.
    """
    target = Path(target).resolve()
    check_target(target, force)
    merge = force and _foreign(target)
    target.parent.mkdir(parents=True, exist_ok=True)
    remove_stale_partials(target)
    tmp = Path(tempfile.mkdtemp(prefix=f".{target.name}.pcs-partial-{os.getpid()}-", dir=target.parent))
    try:
        tmp.chmod(DIR_MODE)
        yield tmp
        if not merge:
            (tmp / MARKER).write_text("written by pcs; the folder may be replaced by the next run\n")
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    if merge:
        try:
            _merge_into(tmp, target)
        finally:
            shutil.rmtree(tmp, ignore_errors=True)
        return
    old = None
    if target.exists():
        old = target.parent / (tmp.name + "-old")
        target.rename(old)
    tmp.rename(target)
    if old is not None:
        shutil.rmtree(old, ignore_errors=True)


def _merge_into(src, dst):
    """Move every file under ``src`` to the same relative place under ``dst`` (``os.replace``: each file is
    swapped whole); folders are created as needed, nothing else under ``dst`` is touched.

    Checked before anything moves: no place on the way is a symbolic link (it could lead out of ``dst``)
    or a file where a folder is needed, and no target is a folder or a link.
    """
    for root, _dirs, files in os.walk(src):
        rel = Path(root).relative_to(src)
        here = dst
        for part in rel.parts:
            here = here / part
            if here.is_symlink() or (here.exists() and not here.is_dir()):
                raise InputFileError(here, None, "--force: a link or a file stands where this command writes a "
                                                 "folder; nothing was changed")
        for name in files:
            target = dst / rel / name
            if target.is_symlink() or target.is_dir():
                raise InputFileError(target, None, "--force: a link or a folder stands where this command writes a "
                                                   "file; nothing was changed")
    for root, _dirs, files in os.walk(src):
        rel = Path(root).relative_to(src)
        (dst / rel).mkdir(parents=True, exist_ok=True)
        for name in sorted(files):
            os.replace(Path(root) / name, dst / rel / name)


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
