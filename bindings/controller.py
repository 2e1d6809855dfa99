"""The compiled controller through cffi, every backend behind one C step shell.

``Controller(backend)`` picks the optimiser by name:

* ``"sqp"``    -- the fixed-iteration SQP with the dense QP (``libpcs_sqp.so``):
  the allocation-free ECU route;
* ``"sqp-float"`` -- the same SQP built in single precision
  (``libpcs_sqp_float.so``, ``-DPCS_FLOAT``), as on an MCU without a
  double-precision FPU;
* ``"ipopt"``  -- the generated C driving Debian's Ipopt (``libpcs_ipopt.so``);
* ``"casadi"`` -- the Python reference (CasADi ``nlpsol('ipopt')``) as the
  optimiser of the callback backend (``libpcs_callback.so``,
  :mod:`pcs.bindings.callback`): the same C input checks, warm start,
  fallback chain and clipping as the others.

Every backend has the shape ``step(measurement, preview) -> StepResult``.
The records are filled and read by walking the field table
(:mod:`pcs.design.fields`); nothing here names a field.  The C libraries are
loaded from the CMake build tree (``<root>/build``, or ``PCS_BUILD_DIR``);
``pcs build`` makes them.
"""

import math
import re
import time
from dataclasses import field as dc_field
from dataclasses import make_dataclass
from pathlib import Path

import cffi
import numpy as np

from pcs.design import fields as F
from pcs.design.problem import MpcProblem, check_calibration
from pcs.design.status import STATUS_BY_NAME, status_message
from pcs.errors import BackendError, BuildError, ProblemError
from pcs.paths import build_dir, c_generated_dir

#: status code -> name (pcs.design.status)
STATUS_NAMES = {code: name for name, code in STATUS_BY_NAME.items()}

__all__ = ["Controller", "StepResult", "BACKENDS", "C_BACKENDS", "library_path", "load_ffi", "real_type",
           "real_typedef", "calibration_as_held", "held_value", "api_symbol", "REAL_BYTES", "open_library", "PrecisionLib", "FLOAT_SUFFIX", "cdef_text",
           "header_digest", "fill_calibration", "config_tag", "init_workspace"]

C_BACKENDS = ("ipopt", "sqp", "sqp-float")
BACKENDS = C_BACKENDS + ("casadi",)

_FFI_CACHE = {}


def _step_result_class():
    rows = []
    lines = ["One control step's result: the output fields of the field table", "(``pcs_output``), plus the "
             "wall time and the status message.", "", "Attributes", "----------"]
    for f in F.of_role(F.OUTPUT):
        kind = "numpy.ndarray" if f.length != 1 else ("int" if f.ctype == "int32_t" else "float")
        default = None if f.length != 1 else (0 if f.ctype == "int32_t" else 0.0)
        rows.append((f.name, object, dc_field(default=default)))
        unit = f", {f.unit}" if f.unit != "-" else ""
        lines += [f"{f.name} : {kind}", f"    {f.doc}{unit}."]
    rows += [("solve_time_s", float, dc_field(default=0.0)), ("message", str, dc_field(default=""))]
    lines += ["solve_time_s : float", "    Wall time of the step call, s.", "message : str",
              "    The status message (and why an input was rejected by the bindings)."]
    cls = make_dataclass("StepResult", rows)
    cls.__doc__ = "\n".join(lines)
    cls.__module__ = __name__
    return cls


#: The result of ``Controller.step``: one attribute per output field of the table.
StepResult = _step_result_class()


def _is_real(x):
    return isinstance(x, (int, float, np.integer, np.floating)) and not isinstance(x, (bool, np.bool_))


def _as_float(x):
    """``float(x)`` for a real number; NaN for anything else (None, strings such as "30", ...)."""
    if not _is_real(x):
        return math.nan
    try:
        return float(x)
    except OverflowError:  # an int beyond double range
        return math.nan


def _as_vector(x):
    """1-D float array of ``x``, or None when it is not a sequence of real numbers."""
    if isinstance(x, np.ndarray):
        if x.dtype.kind not in "iuf":
            return None
        return x.astype(float).ravel()
    if isinstance(x, (str, bytes)) or not hasattr(x, "__len__"):
        return None
    if not all(_is_real(v) for v in x):
        return None
    try:
        return np.asarray(x, dtype=float).ravel()
    except (TypeError, ValueError, OverflowError):
        return None


def library_path(backend, lib_dir=None):
    """Path of the shared library of a backend (``casadi``: the callback backend)."""
    if backend == "casadi":
        from pcs.bindings.callback import callback_library_path

        return callback_library_path(Path(lib_dir) if lib_dir else None)
    d = Path(lib_dir) if lib_dir else build_dir() / "c_generated"
    return d / f"libpcs_{backend.replace('-', '_')}.so"


def cdef_text(header):
    """The declarations between ``PCS_CDEF_BEGIN`` and ``PCS_CDEF_END`` of a header."""
    text = Path(header).read_text()
    try:
        start = text.index("PCS_CDEF_BEGIN")
        start = text.index("\n", start) + 1
        end = text.index("/* PCS_CDEF_END */")
    except ValueError as exc:
        raise BuildError(f"{header}: no PCS_CDEF_BEGIN/END section") from exc
    return text[start:end]


def header_digest(include_dir=None):
    """``PCS_DIGEST`` of the public headers (the problem ``c_generated/`` was rendered from)."""
    inc = Path(include_dir) if include_dir else c_generated_dir() / "include"
    m = re.search(r'#define PCS_DIGEST "([0-9a-f]{64})"', (inc / "pcs_config.h").read_text())
    if m is None:
        raise BuildError(f"{inc / 'pcs_config.h'}: no PCS_DIGEST: run `pcs codegen`")
    return m.group(1)


def fill_calibration(c_calib, calib):
    """Write a calibration mapping into a cffi ``pcs_calibration`` (int32_t fields as integers)."""
    for f in F.of_role(F.CALIBRATION):
        if f.length != 1:
            getattr(c_calib, f.name)[0:len(calib[f.name])] = [float(x) for x in calib[f.name]]
        elif f.ctype == "int32_t":
            setattr(c_calib, f.name, int(calib[f.name]))
        else:
            setattr(c_calib, f.name, float(calib[f.name]))


def config_tag(lib, backend):
    """``PCS_CONFIG_TAG`` as a C caller of ``backend``'s library computes it from the headers: API major
    version, the generated header's tag, and the real size (4 for the ``-float`` backends, else 8)."""
    return ((lib.PCS_API_VERSION_MAJOR << 28) | (REAL_BYTES[real_type(backend)] << 24)
            | (lib.PCS_HEADER_TAG & 0xFFFFFF))


def init_workspace(ffi, lib, ws, calib, backend):
    """``pcs_init(ws, calib)`` as the header's macro does it (``pcs_init_checked`` with the caller's
    configuration tag and workspace size); returns the status."""
    return lib.pcs_init_checked(ws, calib, config_tag(lib, backend), ffi.sizeof("pcs_workspace"))


#: sizeof(pcs_real) per real type.
REAL_BYTES = {"double": 8, "float": 4}


def real_type(backend):
    """The C type of ``pcs_real`` in ``backend``'s library: "float" for the ``-float`` backends
    (built with ``-DPCS_FLOAT``), else "double"."""
    return "float" if backend.endswith("-float") else "double"


def api_symbol(name, backend):
    """The library symbol of API function ``name`` in ``backend``'s library (``pcs_step_f32`` in the
    float build: pcs_mpc.h)."""
    return name + FLOAT_SUFFIX if real_type(backend) == "float" else name


def held_value(x, real):
    """A real number as a library of that real type holds it (``float``: rounded to single precision,
    beyond its range +-inf); anything else unchanged."""
    if real != "float" or not _is_real(x):
        return x
    with np.errstate(over="ignore"):
        return float(np.float32(_as_float(x)))


def calibration_as_held(calib, real):
    """``calib`` with its ``pcs_real`` values as a library of that real type holds them.

    For ``real="float"`` every real number of a ``pcs_real`` field is rounded to
    single precision (beyond float's range: +-inf, which the rules reject), so
    that the Python check of the rules and the contract's bounds are the
    library's own; other values are left for :func:`check_calibration` to
    report.  ``real="double"``: ``calib`` unchanged.
    """
    if real == "double":
        return calib
    out = dict(calib)
    for f in F.of_role(F.CALIBRATION):
        if f.ctype != "pcs_real" or f.name not in out:
            continue
        x = out[f.name]
        if f.length == 1:
            out[f.name] = held_value(x, real)
        elif isinstance(x, (list, tuple, np.ndarray)) and all(_is_real(v) for v in x):
            out[f.name] = [held_value(v, real) for v in x]
    return out


def real_typedef(real="double"):
    """The cffi declaration of ``pcs_real`` (the header's ``#ifdef PCS_FLOAT`` choice, made here)."""
    if real not in ("double", "float"):
        raise ValueError(f"pcs_real is double or float, got {real!r}")
    return f"typedef {real} pcs_real;\n"


#: Suffix of the float build's function names (pcs_mpc.h).
FLOAT_SUFFIX = "_f32"

_FUNC = re.compile(r"\b(pcs_[a-z0-9_]+)(\s*\()")


def _api_functions(text):
    """Names of the functions declared in a cdef text."""
    return sorted(set(m.group(1) for m in _FUNC.finditer(re.sub(r"/\*.*?\*/", "", text, flags=re.S))))


class PrecisionLib:
    """A cffi library of the float build seen under the API's plain names: ``lib.pcs_step`` is the
    library's ``pcs_step_f32`` (pcs_mpc.h gives the float build's functions that suffix, so that a
    caller of the other precision cannot link it); constants pass through."""

    def __init__(self, raw, functions):
        self._raw = raw
        self._functions = frozenset(functions)

    def __getattr__(self, name):
        if name in self._functions:
            return getattr(self._raw, name + FLOAT_SUFFIX)
        return getattr(self._raw, name)


def open_library(backend, path=None):
    """``(ffi, lib)`` of a compiled backend's library: the FFI of its ``pcs_real`` and its functions
    under the API's plain names (:class:`PrecisionLib` for the float build).

    Parameters
    ----------
    backend : {"ipopt", "sqp", "sqp-float"}
    path : path, optional
        Default :func:`library_path`.
    """
    real = real_type(backend)
    ffi = load_ffi(real=real)
    raw = ffi.dlopen(str(path or library_path(backend)))
    if real == "float":
        return ffi, PrecisionLib(raw, ffi._pcs_functions)
    return ffi, raw


def load_ffi(include_dir=None, real="double"):
    """Return a cffi FFI with the API's declarations (``pcs_config.h``, ``pcs_mpc.h``; cached).

    Parameters
    ----------
    include_dir : path, optional
        Default ``c_generated/include``.
    real : {"double", "float"}
        ``pcs_real`` of the library the FFI is for (:func:`real_type`).
    """
    inc = Path(include_dir) if include_dir else c_generated_dir() / "include"
    key = (str(inc.resolve()), real)
    if key not in _FFI_CACHE:
        ffi = cffi.FFI()
        api = cdef_text(inc / "pcs_mpc.h")
        functions = _api_functions(api)
        if real == "float":  # the float build's symbols (pcs_mpc.h)
            api = _FUNC.sub(lambda m: m.group(1) + FLOAT_SUFFIX + m.group(2), api)
        ffi.cdef(real_typedef(real) + cdef_text(inc / "pcs_config.h") + api)
        ffi._pcs_functions = functions
        _FFI_CACHE[key] = ffi
    return _FFI_CACHE[key]


def _as_mapping(obj, names, what, N):
    """The named fields of ``obj`` (a mapping or an object); a field left out that has a ``neutral``
    value in the field table (the economic mode's inputs) gets it, N+1 times for a preview."""
    if isinstance(obj, dict):
        get = obj.__getitem__
    else:
        def get(name):
            return getattr(obj, name)
    out = {}
    for name in names:
        try:
            out[name] = get(name)
        except (KeyError, AttributeError):
            neutral = F.neutral_value(name, N)
            if neutral is None:
                raise ValueError(f"{what}: missing field {name!r}") from None
            out[name] = neutral
    return out


class Controller:
    """The PCS controller, backend chosen by name.

    Parameters
    ----------
    backend : {"ipopt", "sqp", "sqp-float", "casadi"}
    problem : MpcProblem, optional
        Problem description (default ``MpcProblem()``).  The sizes are those
        the library was generated with; the problem's calibration (gamma,
        weights, bounds) is passed at init.
    calib : mapping, optional
        Calibration overrides (keys: the calibration fields of
        :mod:`pcs.design.fields`).
    lib_dir : path, optional
        Folder of the built library.
    split : bool
        :meth:`step` runs the step in its two phases, ``pcs_prepare`` then ``pcs_feedback``
        (:meth:`prepare`, :meth:`feedback`), instead of ``pcs_step``: the same inputs, the
        prepared solve corrected for the measurement's difference from its prediction
        (docs/solver.md, "Prepare and feedback"); ``StepResult.solve_time_s`` is then the time
        of ``pcs_feedback``, the latency from measurement to command.

    Raises
    ------
    BackendError
        Unknown backend.
    BuildError
        Library not built, built from other headers (its ``pcs_problem_digest``
        differs from ``PCS_DIGEST`` of ``c_generated/include``), or ``pcs_init``
        failed for another reason than the calibration.
    ProblemError
        Calibration rejected (names the field and the rule).
    """

    def __init__(self, backend="ipopt", problem=None, calib=None, lib_dir=None, split=False):
        if backend not in BACKENDS:
            raise BackendError(f"unknown backend {backend!r}; choose one of {', '.join(BACKENDS)}")
        self.backend = backend
        self.split = bool(split)
        self.problem = problem or MpcProblem()
        # the calibration as the library holds it (float in the -float builds), checked by the rules
        # pcs_init applies (names the field)
        self.calib = calibration_as_held(dict(self.problem.calibration(), **(calib or {})), real_type(backend))
        check_calibration(self.calib)
        self.N = self.problem.N
        self._closed = True
        self._solver = None
        if backend == "casadi":
            from pcs.bindings.callback import load_module

            mod = load_module(lib_dir)
            self.ffi, self.lib = mod.ffi, mod.lib
        else:
            path = library_path(backend, lib_dir)
            if not path.exists():
                raise BuildError(f"{path} not found: run `pcs build` (backend {backend!r})")
            self.ffi, self.lib = open_library(backend, path)
        self._np_real = np.dtype(np.float32 if real_type(backend) == "float" else np.float64)
        ffi, lib = self.ffi, self.lib
        built = ffi.string(lib.pcs_problem_digest()).decode()
        if built != header_digest():
            raise BuildError(f"the {backend!r} library was built from another problem than c_generated/include "
                             f"(digest {built[:12]} vs {header_digest()[:12]}): run `pcs build`")
        if lib.pcs_sizeof_workspace() != ffi.sizeof("pcs_workspace"):
            raise BuildError(f"the {backend!r} library does not match c_generated/include (workspace size): "
                             f"run `pcs build`")
        if lib.PCS_NP != self.N:  # the headers' horizon: the library's too (same digest)
            raise BuildError(f"the {backend!r} library was generated for N_p = {lib.PCS_NP}, problem has N = {self.N}")
        if lib.pcs_sizeof_real() != REAL_BYTES[real_type(backend)]:
            raise BuildError(f"the {backend!r} library has a {lib.pcs_sizeof_real()}-byte internal real: run `pcs build`")
        self.ws = ffi.new("pcs_workspace *")
        self.c_calib = ffi.new("pcs_calibration *")
        fill_calibration(self.c_calib, self.calib)
        rc = init_workspace(ffi, lib, self.ws, self.c_calib, backend)
        if rc == STATUS_BY_NAME["BAD_CONFIG"]:
            raise BuildError(f"pcs_init ({backend}): the library's build configuration (tag "
                             f"{lib.pcs_config_tag():#010x}) is not c_generated/include's "
                             f"({config_tag(lib, backend):#010x}): run `pcs build`")
        if rc != STATUS_BY_NAME["OK"]:
            bad = lib.pcs_check_calibration(self.c_calib)
            if rc == STATUS_BY_NAME["BAD_CALIBRATION"] and bad >= 0:
                name = ffi.string(lib.pcs_calibration_field_name(bad)).decode()
                raise ProblemError(f"calibration field {name!r}: rejected by pcs_init ({backend}) although the "
                                   f"Python check accepted it")
            raise BuildError(f"pcs_init ({backend}) failed: {status_message(rc)}"
                             + (" (the library's generated code has another precision: run `pcs build`)"
                                if rc == STATUS_BY_NAME["BAD_CALIBRATION"] else ""))
        self._closed = False
        if backend == "casadi":
            self._attach_reference()
        self.meas = ffi.new("pcs_measurement *")
        self.preview = ffi.new("pcs_preview *")
        self.out = ffi.new("pcs_output *")
        self._meas_names = F.names(F.MEASUREMENT)
        self._preview_names = F.names(F.PREVIEW)
        self._outputs = [(f.name, F.length(f, self.N) if f.length != 1 else None) for f in F.of_role(F.OUTPUT)]

    def _attach_reference(self):
        from pcs.bindings.callback import CallbackSolver
        from pcs.design.reference import ReferenceSolver

        sizes = [self.ffi.new("int *") for _ in range(3)]
        self.lib.pcs_callback_sizes(*sizes)
        self._solver = CallbackSolver(self.ffi, ReferenceSolver(self.problem, self.calib), *(s[0] for s in sizes))
        self._handle = self.ffi.new_handle(self._solver)
        self._cb = self.ffi.new("pcs_callback *")
        self._cb.solve = self.lib.pcs_py_solve
        self._cb.user = self._handle
        if self.lib.pcs_callback_attach(self.ws, self._cb) != 0:
            raise BuildError("pcs_callback_attach failed")

    def step(self, meas, preview):
        """One control step.

        Parameters
        ----------
        meas : mapping or object
            The measurement fields by name (``T_evap_C`` degC, ``W_bl_kgps``
            kg/s, ``T_cab_C`` degC, ``T_amb_C`` degC, ``COP`` -).
        preview : mapping or object
            The preview fields (``P_targ_W`` W, ``beta`` -, ``T_evap_max_C``
            degC): N+1 values each.

        Returns
        -------
        StepResult

        Any value is accepted: a measurement that is not a finite number
        in its range gives ``BAD_MEASUREMENT``, a preview value that is not,
        or a preview of the wrong length (the C sees NaN instead), gives
        ``BAD_PREVIEW``; both with a fallback command
        (``StepResult.fallback``) and the reason in ``message``.

        Raises
        ------
        ValueError
            A missing field (names it): a programming error, not an input value.
        """
        if self.split:
            self.prepare(preview)
            return self.feedback(meas)
        self._prepare_problems = []  # a step uses up a preparation
        problems = self._fill_preview(preview)
        self._fill_meas(meas)
        return self._call(lambda: self.lib.pcs_step(self.ws, self.meas, self.preview, self.out), problems)

    def prepare(self, preview):
        """The preparation phase of a step (``pcs_prepare``): everything that needs no measurement.

        Parameters
        ----------
        preview : mapping or object
            The preview fields of the coming step, as for :meth:`step`.

        Returns
        -------
        str
            The status name: ``"OK"`` (prepared), ``"NOT_PREPARED"`` (nothing to predict the
            measurement from, or a backend without the split: :meth:`feedback` then solves the
            whole step), ``"BAD_PREVIEW"`` (kept: :meth:`feedback` falls back and says so).
        """
        self._prepare_problems = self._fill_preview(preview)
        rc = self.lib.pcs_prepare(self.ws, self.preview)
        return STATUS_NAMES.get(rc, str(rc))

    def feedback(self, meas):
        """The feedback phase (``pcs_feedback``): the command for ``meas`` from the prepared step.

        Parameters
        ----------
        meas : mapping or object
            The measurement fields, as for :meth:`step`.

        Returns
        -------
        StepResult
            As :meth:`step`; ``NOT_PREPARED`` with a fallback command without a :meth:`prepare`
            since the last step.
        """
        problems = list(getattr(self, "_prepare_problems", []))
        self._prepare_problems = []
        self._fill_meas(meas)
        return self._call(lambda: self.lib.pcs_feedback(self.ws, self.meas, self.out), problems)

    def warm_up(self, meas, preview):
        """Solve the first step ahead of its deadline (``pcs_warm_up``); the next step is warm.

        Returns
        -------
        str
            The status name (``"OK"`` or ``"ACCEPTABLE"``: warmed up; otherwise as after :meth:`reset`).
        """
        self._prepare_problems = []
        self._fill_preview(preview)
        self._fill_meas(meas)
        rc, _, _ = self._run(lambda: self.lib.pcs_warm_up(self.ws, self.meas, self.preview))
        return STATUS_NAMES.get(rc, str(rc))

    def _fill_preview(self, preview):
        ffi, c_prev = self.ffi, self.preview
        pv = _as_mapping(preview, self._preview_names, "preview", self.N)
        problems = []
        n_prev = self.N + 1
        with np.errstate(over="ignore"):  # -float backends: beyond float's range is +-inf, which pcs_step rejects
            for name in self._preview_names:
                arr = _as_vector(pv[name])
                if arr is None:
                    problems.append(f"preview field {name!r}: not a sequence of numbers")
                    arr = np.full(n_prev, math.nan)
                elif arr.size != n_prev:
                    problems.append(f"preview field {name!r}: expected {n_prev} values (N_p + 1), got {arr.size}")
                    arr = np.full(n_prev, math.nan)
                arr = np.ascontiguousarray(arr, self._np_real)
                ffi.memmove(getattr(c_prev, name), ffi.from_buffer(arr), arr.nbytes)
        return problems

    def _fill_meas(self, meas):
        m = _as_mapping(meas, self._meas_names, "measurement", self.N)
        for name in self._meas_names:
            setattr(self.meas, name, _as_float(m[name]))

    def _run(self, run):
        """Run one C call; returns (its result, its wall time s, the Python optimiser's error or None)."""
        if self._solver is not None:
            self._solver.last_error = None
        t0 = time.perf_counter()
        rc = run()
        dt = time.perf_counter() - t0
        error = self._solver.last_error if self._solver is not None else None
        if isinstance(error, (KeyboardInterrupt, SystemExit)):
            raise error  # the C call has finished; the interrupt goes on
        return rc, dt, error

    def _call(self, run, problems):
        ffi, out = self.ffi, self.out
        _, dt, error = self._run(run)
        values = {}
        for name, n in self._outputs:
            if n is None:
                values[name] = getattr(out, name)
            else:
                values[name] = np.frombuffer(ffi.buffer(getattr(out, name), self._np_real.itemsize * n),
                                             dtype=self._np_real).astype(np.float64)
        msg = ffi.string(self.lib.pcs_status_message(out.status)).decode()
        if error is not None:
            problems.append(f"the Python optimiser raised {type(error).__name__}: {error}")
        if problems:
            msg = f"{msg}: {'; '.join(problems)}"
        return StepResult(**values, solve_time_s=dt, message=msg)

    def inject_solver_failure(self, n_steps):
        """Fault injection (tests only): the next ``n_steps`` optimiser calls fail.

        The C's ``pcs_inject_solver_failure``: each of the next ``n_steps``
        steps with valid inputs reports ``SOLVER_FAILED`` without running
        the optimiser, so the fallback chain runs.  ``n_steps <= 0`` clears.

        Parameters
        ----------
        n_steps : int
            Number of optimiser calls to fail.
        """
        if self.lib.pcs_inject_solver_failure(self.ws, int(n_steps)) != 0:
            raise BuildError("pcs_inject_solver_failure: not available (the library was built without "
                             "-DPCS_TEST_HOOKS: `pcs build` builds with it, c_generated/ alone does not)")

    def reset(self):
        """Forget the previous plan (next step cold-starts)."""
        self._prepare_problems = []
        self.lib.pcs_reset(self.ws)

    def stats(self):
        """Counters since init (``pcs_stats``), as a dict."""
        s = self.ffi.new("pcs_stats *")
        self.lib.pcs_get_stats(self.ws, s)
        return {"n_steps": s.n_steps, "n_fallback": s.n_fallback, "status_count": list(s.status_count),
                "last_status": s.last_status, "max_iterations": s.max_iterations}

    def close(self):
        """Release the backend (idempotent)."""
        if not self._closed:
            self.lib.pcs_free(self.ws)
            self._closed = True

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def __del__(self):
        try:
            self.close()
        except Exception:  # interpreter shutdown
            pass
