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

_STATE = {"proc": None, "to": None, "back": None}
_LOCK = threading.Lock()
_HEADER = struct.Struct("<Q")


def in_process():
    """True when ``PCS_ISOLATE=0``: :func:`call` runs the function in this process."""
    return os.environ.get("PCS_ISOLATE", "1").strip() == "0"


def _send(fh, obj):
    _send_bytes(fh, pickle.dumps(obj, protocol=pickle.HIGHEST_PROTOCOL))


def _send_bytes(fh, data):
    fh.write(_HEADER.pack(len(data)))
    fh.write(data)
    fh.flush()


def _receive_bytes(fh):
    head = fh.read(_HEADER.size)
    if len(head) < _HEADER.size:
        raise EOFError
    (size,) = _HEADER.unpack(head)
    data = fh.read(size)
    if len(data) < size:
        raise EOFError
    return data


def _receive(fh):
    return pickle.loads(_receive_bytes(fh))


def _start():
    """Start the helper (under ``_LOCK``)."""
    down_r, down_w = os.pipe()  # caller -> helper
    up_r, up_w = os.pipe()      # helper -> caller
    try:
        code = ("import json, os, sys; sys.path[:] = json.loads(os.environ.pop('PCS_ISOLATE_PATH')); "
                f"from pcs.isolate import _serve; _serve({down_r}, {up_w})")
        env = dict(os.environ, PCS_ISOLATE_PATH=json.dumps([str(p) for p in sys.path]))
        proc = subprocess.Popen([sys.executable, "-c", code], pass_fds=(down_r, up_w), env=env,
                                stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, close_fds=True)
    except (OSError, ValueError, TypeError) as exc:
        for fd in (down_w, up_r):
            os.close(fd)
        raise PcsError(f"could not start the helper process ({sys.executable}): {exc}") from None
    finally:
        os.close(down_r)
        os.close(up_w)
    _STATE.update(proc=proc, to=os.fdopen(down_w, "wb"), back=os.fdopen(up_r, "rb"))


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
    # pickled before the helper is touched: an argument that does not pickle raises here, the helper unharmed
    request = pickle.dumps((func.__module__, func.__qualname__, args, kwargs), protocol=pickle.HIGHEST_PROTOCOL)
    with _LOCK:
        if _STATE["proc"] is None:  # (a forked child starts its own: _after_fork_in_child)
            _start()
        try:
            _send_bytes(_STATE["to"], request)
            ok, value = _receive(_STATE["back"])
        except (EOFError, BrokenPipeError, OSError):
            _stop()
            raise PcsError(f"the helper process running {name} died (out of memory, or killed); run again, "
                           "or set PCS_ISOLATE=0 to run it in this process") from None
        except BaseException:  # interrupted mid-call: the pipe's next message would be this call's reply
            _stop(kill=True)
            raise
    if not ok:
        raise value
    return value


def _close_pipes():
    """Close this process's ends of the pipes (under ``_LOCK``)."""
    for fh in (_STATE["to"], _STATE["back"]):
        if fh is not None:
            try:
                fh.close()
            except OSError:
                pass
    _STATE.update(to=None, back=None)


def _stop(kill=False):
    """Close the pipes and wait for the helper, or kill it at once (under ``_LOCK``)."""
    proc, _STATE["proc"] = _STATE["proc"], None
    _close_pipes()
    if proc is None:
        return
    if kill:
        proc.kill()
    try:
        proc.wait(timeout=10)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait()


def shutdown():
    """Stop the helper process (started again on the next :func:`call`)."""
    with _LOCK:
        _stop()


def _portable(exc):
    """``exc`` if it comes back whole through pickle, else a :class:`PcsError` with its type and text (an
    exception whose ``__init__`` takes other arguments than its ``args`` does not)."""
    try:
        back = pickle.loads(pickle.dumps(exc, protocol=pickle.HIGHEST_PROTOCOL))
        if type(back) is type(exc) and str(back) == str(exc):
            return exc
    except Exception:  # noqa: BLE001 - any failure to round-trip is answered the same way
        pass
    return PcsError(f"{type(exc).__name__}: {exc}")


def _serve(fd_in, fd_out):
    """The helper's loop: one call per message until the caller closes the pipe.

    Ctrl-C on the terminal reaches the caller, which decides; the helper ignores it.
    """
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)
    down = os.fdopen(fd_in, "rb")
    up = os.fdopen(fd_out, "wb")
    while True:
        try:
            data = _receive_bytes(down)
        except EOFError:
            return
        module = qualname = "?"
        try:
            module, qualname, args, kwargs = pickle.loads(data)
            func = importlib.import_module(module)
            for part in qualname.split("."):
                func = getattr(func, part)
            reply = (True, func(*args, **kwargs))
        except BaseException as exc:  # noqa: BLE001 - handed back to the caller, who raises it
            reply = (False, _portable(exc))
        try:
            _send(up, reply)
        except (pickle.PicklingError, TypeError, AttributeError) as exc:  # a result that does not pickle
            _send(up, (False, PcsError(f"{module}.{qualname}: its result does not pickle ({exc})")))
        except BrokenPipeError:
            return


def _after_fork_in_child():
    """A forked child starts its own helper: a fresh lock (the parent's may be held by a thread the child
    does not have) and its copies of the parent's pipes closed (so that the parent's helper still sees the
    end of its pipe when the parent exits)."""
    global _LOCK
    _LOCK = threading.Lock()
    _close_pipes()
    _STATE["proc"] = None


atexit.register(shutdown)
os.register_at_fork(after_in_child=_after_fork_in_child)
