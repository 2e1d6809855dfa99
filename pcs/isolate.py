"""Run a function in a helper process, so that its imports stay out of the caller's memory.

Issue 14, item 5 (bounded resources): pythermalcomfort imports numba, llvmlite
and scipy, about 170 MB of resident memory that stays for the life of the
process.  The comfort indices (:mod:`pcs.hil.comfort`) are therefore computed
in one helper process: a fresh interpreter (nothing of the caller's memory is
copied, and the caller's ``__main__`` is not run again, so a script without an
``if __name__ == "__main__"`` guard works), started on first use and kept for
the rest of the command, so that the import and numba's compilation are paid
once.  The caller sends a module-level function by name with its arguments
(pickled, through a pair of pipes) and gets the return value back, or the
exception it raised.  The helper keeps no state between calls, so its results
are those of the same function called in the caller's process
(``tests/test_isolate.py``).  It writes nothing to standard output (its own is
``/dev/null``); its warnings go to the caller's standard error.  It exits when
the caller closes the pipe, at the caller's exit, or when the caller dies.

``PCS_ISOLATE=0`` in the environment runs every call in the caller's process
instead (for debugging with a debugger or a profiler).
"""

import atexit
import importlib
import json
import os
import pickle
import struct
import subprocess
import sys
import threading

from pcs.errors import PcsError

__all__ = ["call", "shutdown", "in_process"]

_STATE = {"proc": None, "pid": None, "to": None, "back": None}
_LOCK = threading.Lock()
_HEADER = struct.Struct("<Q")


def in_process():
    """True when ``PCS_ISOLATE=0``: :func:`call` runs the function in this process."""
    return os.environ.get("PCS_ISOLATE", "1").strip() == "0"


def _send(fh, obj):
    data = pickle.dumps(obj, protocol=pickle.HIGHEST_PROTOCOL)
    fh.write(_HEADER.pack(len(data)))
    fh.write(data)
    fh.flush()


def _receive(fh):
    head = fh.read(_HEADER.size)
    if len(head) < _HEADER.size:
        raise EOFError
    (size,) = _HEADER.unpack(head)
    data = fh.read(size)
    if len(data) < size:
        raise EOFError
    return pickle.loads(data)


def _start():
    """Start the helper (under ``_LOCK``)."""
    down_r, down_w = os.pipe()  # caller -> helper
    up_r, up_w = os.pipe()      # helper -> caller
    code = ("import json, os, sys; sys.path[:] = json.loads(os.environ.pop('PCS_ISOLATE_PATH')); "
            f"from pcs.isolate import _serve; _serve({down_r}, {up_w})")
    env = dict(os.environ, PCS_ISOLATE_PATH=json.dumps([p for p in sys.path]))
    try:
        proc = subprocess.Popen([sys.executable, "-c", code], pass_fds=(down_r, up_w), env=env,
                                stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, close_fds=True)
    finally:
        os.close(down_r)
        os.close(up_w)
    _STATE.update(proc=proc, pid=os.getpid(), to=os.fdopen(down_w, "wb"), back=os.fdopen(up_r, "rb"))


def call(func, *args, **kwargs):
    """``func(*args, **kwargs)`` run in the helper process; its return value.

    Parameters
    ----------
    func : callable
        A module-level function (sent by name); its arguments and result must pickle.

    Raises
    ------
    Exception
        What ``func`` raised in the helper.
    PcsError
        The helper process died (it is started again on the next call).
    """
    if in_process():
        return func(*args, **kwargs)
    name = f"{func.__module__}.{func.__qualname__}"
    with _LOCK:
        if _STATE["proc"] is None or _STATE["pid"] != os.getpid():  # a forked child starts its own helper
            _start()
        try:
            _send(_STATE["to"], (func.__module__, func.__qualname__, args, kwargs))
            ok, value = _receive(_STATE["back"])
        except (EOFError, BrokenPipeError, OSError):
            _stop()
            raise PcsError(f"the helper process running {name} died (out of memory, or killed); run again, "
                           "or set PCS_ISOLATE=0 to run it in this process") from None
        except BaseException:  # interrupted mid-call: the pipe's next message would be this call's reply
            _stop()
            raise
    if not ok:
        raise value
    return value


def _stop():
    """Close the pipes and wait for the helper (under ``_LOCK``)."""
    proc, to, back = _STATE["proc"], _STATE["to"], _STATE["back"]
    _STATE.update(proc=None, to=None, back=None)
    if proc is None or _STATE["pid"] != os.getpid():
        return
    for fh in (to, back):
        try:
            fh.close()
        except OSError:
            pass
    try:
        proc.wait(timeout=10)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait()


def shutdown():
    """Stop the helper process (started again on the next :func:`call`)."""
    with _LOCK:
        _stop()


def _serve(fd_in, fd_out):
    """The helper's loop: one call per message until the caller closes the pipe."""
    down = os.fdopen(fd_in, "rb")
    up = os.fdopen(fd_out, "wb")
    while True:
        try:
            module, qualname, args, kwargs = _receive(down)
        except EOFError:
            return
        try:
            func = importlib.import_module(module)
            for part in qualname.split("."):
                func = getattr(func, part)
            reply = (True, func(*args, **kwargs))
        except BaseException as exc:  # noqa: BLE001 - handed back to the caller, who raises it
            reply = (False, exc)
        try:
            _send(up, reply)
        except (pickle.PicklingError, TypeError, AttributeError):
            _send(up, (False, PcsError(f"{module}.{qualname}: {reply[1]!r} (not picklable)")))
        except BrokenPipeError:
            return


atexit.register(shutdown)
