"""The Python reference optimiser behind the C step shell (backend ``casadi``).

``libpcs_callback.so`` (``bindings/c/``, built by ``pcs build``) is the
controller's C step shell -- input checks, warm start, fallback chain,
clipping, outputs, counters -- with the optimiser left open.  This module
compiles a small cffi extension in API mode (``_pcs_callback_<digest>``,
into ``build/python/``) that links it and declares the optimiser as
``extern "Python"``; :class:`CallbackSolver` is that optimiser: CasADi's
``nlpsol('ipopt')`` (:class:`pcs.design.reference.ReferenceSolver`) on the
parameter vector and bounds the C packed.  So the ``casadi`` backend runs
exactly the validation and fallback of ``sqp`` and ``ipopt``; only the
optimiser differs.
"""

import hashlib
import importlib.machinery
import importlib.util
import os
import sys
import tempfile
import threading
from pathlib import Path

import numpy as np

from pcs.design.status import STATUS_BY_NAME
from pcs.errors import BuildError
from pcs.paths import build_dir, c_generated_dir, project_root

__all__ = ["callback_library_path", "load_module", "build_module", "CallbackSolver"]

_SOLVER_FAILED = STATUS_BY_NAME["SOLVER_FAILED"]
_EXTERN = ('extern "Python" int pcs_py_solve(void *user, const double *p, const double *lbv, const double *ubv, '
           'const double *lbg, const double *ubg, double *v, int *iterations, double *cost);')
_MODULES = {}


def callback_library_path(lib_dir=None):
    """Path of ``libpcs_callback.so`` (default: in the CMake build tree)."""
    d = build_dir() / "bindings" / "c" if lib_dir is None else Path(lib_dir)
    return d / "libpcs_callback.so"


def _headers():
    inc = c_generated_dir() / "include"
    cb = project_root() / "bindings" / "c"
    return inc, cb, [inc / "pcs_config.h", inc / "pcs_mpc.h", cb / "pcs_callback.h"]


def _cdef():
    from pcs.bindings.controller import cdef_text, real_typedef

    _, _, headers = _headers()
    return real_typedef("double") + "".join(cdef_text(h) for h in headers) + _EXTERN + "\n"


def _module_name(lib):
    """The extension's name: a hash of the public headers and of the library it links (its rpath)."""
    _, _, headers = _headers()
    h = hashlib.sha256()
    for p in headers:
        h.update(p.read_bytes())
    h.update(_EXTERN.encode())
    h.update(str(lib.parent.resolve()).encode())
    return f"_pcs_callback_{h.hexdigest()[:12]}"


def _built(out_dir, name):
    """The compiled extension of this interpreter, if present."""
    for suffix in importlib.machinery.EXTENSION_SUFFIXES:
        path = out_dir / f"{name}{suffix}"
        if path.is_file():
            return path
    return None


def build_module(lib_dir=None, out_dir=None, quiet=True):
    """Compile the API-mode cffi extension that links ``libpcs_callback.so``.

    Parameters
    ----------
    lib_dir : path, optional
        Folder of ``libpcs_callback.so`` (default: the CMake build tree).
    out_dir : path, optional
        Where the extension goes (default ``build/python``).

    Returns
    -------
    pathlib.Path
        The extension module file.

    Raises
    ------
    BuildError
        The callback library is missing or the compiler failed.
    """
    import cffi

    lib = callback_library_path(lib_dir)
    if not lib.exists():
        raise BuildError(f"{lib} not found: run `pcs build` (backend 'casadi' runs behind the C step shell)")
    out_dir = build_dir() / "python" if out_dir is None else Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    inc, cb, _ = _headers()
    name = _module_name(lib)
    ffi = cffi.FFI()
    ffi.cdef(_cdef())
    ffi.set_source(name, '#include "pcs_mpc.h"\n#include "pcs_callback.h"\n',
                   include_dirs=[str(inc), str(cb)], libraries=["pcs_callback"],
                   library_dirs=[str(lib.parent.resolve())], runtime_library_dirs=[str(lib.parent.resolve())])
    # compiled in a private folder and moved into place: a concurrent reader never sees half a file
    with tempfile.TemporaryDirectory(prefix=f".{name}-", dir=out_dir) as tmp:
        try:
            path = Path(ffi.compile(tmpdir=tmp, verbose=not quiet))
        except Exception as exc:  # cffi raises distutils/setuptools errors
            raise BuildError(f"building the callback extension {name} failed: {exc}") from exc
        target = out_dir / path.name
        os.replace(path, target)
    return target


def load_module(lib_dir=None):
    """The compiled extension (``ffi``, ``lib``) for the library in ``lib_dir``; built on first use,
    cached per process."""
    name = _module_name(callback_library_path(lib_dir))
    if name in _MODULES:
        return _MODULES[name]
    out_dir = build_dir() / "python"
    path = _built(out_dir, name) or build_module(lib_dir, out_dir)
    spec = importlib.util.spec_from_file_location(name, path)
    mod = importlib.util.module_from_spec(spec)
    sys.modules[name] = mod
    spec.loader.exec_module(mod)

    @mod.ffi.def_extern(name="pcs_py_solve", error=_SOLVER_FAILED)
    def _solve(user, p, lbv, ubv, lbg, ubg, v, iterations, cost):
        return mod.ffi.from_handle(user).solve(p, lbv, ubv, lbg, ubg, v, iterations, cost)

    _MODULES[name] = mod
    return mod


#: One lock for every callback controller's solve in the process (see :meth:`CallbackSolver.solve`).
_SOLVE_LOCK = threading.Lock()


class CallbackSolver:
    """The optimiser the C calls back: CasADi ``nlpsol('ipopt')`` on the packed problem.

    Parameters
    ----------
    ffi : cffi.FFI
        The extension's FFI.
    reference : pcs.design.reference.ReferenceSolver
    n_param, n_v, n_g : int
        Sizes of the arrays the C passes (``pcs_callback_sizes``).
    """

    def __init__(self, ffi, reference, n_param, n_v, n_g):
        self.ffi = ffi
        self.reference = reference
        self.n = (n_param, n_v, n_g)
        self.last_error = None

    def _array(self, ptr, n):
        return np.frombuffer(self.ffi.buffer(ptr, 8 * n), dtype=np.float64).copy()

    def solve(self, p, lbv, ubv, lbg, ubg, v, iterations, cost):
        """``pcs_solve_fn``: solve from the warm start in ``v``; write the solution back.

        Solves of all callback controllers are serialised by one process-wide lock (:data:`_SOLVE_LOCK`):
        CasADi's Ipopt and its MUMPS keep global state, so two in two threads would corrupt it.
        """
        n_param, n_v, n_g = self.n
        try:
            bounds = (self._array(lbv, n_v), self._array(ubv, n_v), self._array(lbg, n_g), self._array(ubg, n_g))
            with _SOLVE_LOCK:
                x, status, it, f = self.reference.solve_packed(self._array(p, n_param), self._array(v, n_v), bounds)
        except BaseException as exc:  # nothing may cross into C: a failed solve; Controller.step re-raises
            self.last_error = exc      # interrupts and names any other error in the step's message
            return _SOLVER_FAILED
        self.ffi.memmove(v, np.ascontiguousarray(x, dtype=np.float64).tobytes(), 8 * n_v)
        iterations[0] = it
        cost[0] = f
        return status
