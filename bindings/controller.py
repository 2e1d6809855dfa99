"""The compiled controller through cffi, and the Python reference behind
the same interface.

``Controller(backend)`` picks the optimiser by name:

* ``"ipopt"``  -- the generated C driving Debian's Ipopt (``libpcs_ipopt.so``);
* ``"sqp"``    -- the fixed-iteration SQP with the dense QP (same header,
  ``libpcs_sqp.so``): the allocation-free ECU route;
* ``"sqp-float"`` -- the same SQP built in single precision
  (``libpcs_sqp_float.so``, ``-DPCS_FLOAT``), as on an MCU without a
  double-precision FPU;
* ``"casadi"`` -- the Python reference (CasADi ``nlpsol('ipopt')``), with the
  same warm start, fallback and input checks as the C.

Every backend has the shape ``step(measurement, preview) -> StepResult``.
The C libraries are loaded from the CMake build tree
(``<root>/build/c_generated``, or ``PCS_BUILD_DIR``); ``pcs build`` makes them.
"""

import math
import time
from dataclasses import dataclass, field
from pathlib import Path

import cffi
import numpy as np

from pcs.design.nlp import shift_plan
from pcs.design.problem import CALIB_FIELDS, MpcProblem, check_calibration
from pcs.design.status import FALLBACK_BY_NAME, SAFE_RULE, STATUS_BY_NAME, STATUSES, status_message
from pcs.errors import BackendError, BuildError
from pcs.paths import build_dir, c_generated_dir

__all__ = ["Controller", "StepResult", "BACKENDS", "C_BACKENDS", "library_path", "load_ffi"]

C_BACKENDS = ("ipopt", "sqp", "sqp-float")
BACKENDS = C_BACKENDS + ("casadi",)

_MEAS_FIELDS = ("T_evap", "W_bl", "T_cab", "T_amb", "COP")
_PREVIEW_FIELDS = ("P_targ", "beta", "T_evap_max")
_FFI_CACHE = {}


@dataclass
class StepResult:
    """One control step's result (see ``pcs_output`` in ``pcs_mpc.h``).

    Attributes
    ----------
    dW_bl : float
        Command: blower flow increment, kg/s.
    T_evap_targ : float
        Command: evaporator temperature target, degC.
    status : int
        PCS_STATUS_* code (0 OK, 1 acceptable, >= 2 fallback).
    iterations : int
        Optimiser iterations.
    cost : float
        Objective at the solution (with move penalty), W.
    paper_cost : float
        The paper's objective along the returned plan, W.
    dW_plan, T_evap_targ_plan : ndarray (N,)
        Planned inputs, kg/s and degC.
    T_evap_pred, W_bl_pred, DACP_pred : ndarray (N+1,)
        Predictions along the plan, degC, kg/s, W.
    solve_time_s : float
        Wall time of the step call, s.
    message : str
        The status message.
    qp_iterations : int
        QP active-set changes (sqp backend).
    fallback : int
        Which command of the fallback chain was returned (``PCS_FALLBACK_*``,
        :data:`pcs.design.status.FALLBACKS`): 0 fresh solution, 1 shifted
        previous plan, 2 safe rule, 3 hold.
    """

    dW_bl: float
    T_evap_targ: float
    status: int
    iterations: int
    cost: float
    paper_cost: float
    dW_plan: np.ndarray
    T_evap_targ_plan: np.ndarray
    T_evap_pred: np.ndarray
    W_bl_pred: np.ndarray
    DACP_pred: np.ndarray
    solve_time_s: float = 0.0
    message: str = field(default="")
    qp_iterations: int = 0
    fallback: int = 0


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
    """Path of the shared library of a C backend."""
    d = Path(lib_dir) if lib_dir else build_dir() / "c_generated"
    return d / f"libpcs_{backend.replace('-', '_')}.so"


def _cdef_text(header):
    text = Path(header).read_text()
    try:
        start = text.index("PCS_CDEF_BEGIN")
        start = text.index("\n", start) + 1
        end = text.index("/* PCS_CDEF_END */")
    except ValueError as exc:
        raise BuildError(f"{header}: no PCS_CDEF_BEGIN/END section") from exc
    return text[start:end]


def load_ffi(header=None, real="double"):
    """Return a cffi FFI with ``pcs_mpc.h``'s declarations (cached).

    Parameters
    ----------
    header : path, optional
        Default ``c_generated/pcs_mpc.h``.
    real : {"double", "float"}
        The library's internal real type (``pcs_real``): "float" for a
        ``-DPCS_FLOAT`` build.
    """
    header = Path(header) if header else c_generated_dir() / "pcs_mpc.h"
    key = (str(header.resolve()), real)
    if key not in _FFI_CACHE:
        ffi = cffi.FFI()
        ffi.cdef(f"typedef {real} pcs_real;\n" + _cdef_text(header))
        _FFI_CACHE[key] = ffi
    return _FFI_CACHE[key]


def _as_mapping(obj, names, what):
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
            raise ValueError(f"{what}: missing field {name!r}") from None
    return out


class Controller:
    """The PCS controller, backend chosen by name.

    Parameters
    ----------
    backend : {"ipopt", "sqp", "sqp-float", "casadi"}
    problem : MpcProblem, optional
        Problem description (default ``MpcProblem()``).  For the C backends
        the sizes are those the library was generated with; the problem's
        calibration (gamma, weights, bounds) is passed at init.
    calib : mapping, optional
        Calibration overrides (keys of ``problem.calibration()``).
    lib_dir : path, optional
        Folder of the built libraries.

    Raises
    ------
    BackendError
        Unknown backend.
    BuildError
        Library not built, or built for another horizon.
    ValueError
        Calibration rejected by the controller (names the reason).
    """

    def __init__(self, backend="ipopt", problem=None, calib=None, lib_dir=None):
        if backend not in BACKENDS:
            raise BackendError(f"unknown backend {backend!r}; choose one of {', '.join(BACKENDS)}")
        self.backend = backend
        self.problem = problem or MpcProblem()
        self.calib = dict(self.problem.calibration(), **(calib or {}))
        check_calibration(self.calib, self.problem.ranges)  # names the field; same rules as pcs_init
        self.N = self.problem.N
        if backend == "casadi":
            self._impl = _ReferenceBackend(self.problem, self.calib)
        else:
            self._impl = _CBackend(backend, self.problem, self.calib, lib_dir)

    def step(self, meas, preview):
        """One control step.

        Parameters
        ----------
        meas : mapping or object
            ``T_evap`` degC, ``W_bl`` kg/s, ``T_cab`` degC, ``T_amb`` degC, ``COP`` -.
        preview : mapping or object
            ``P_targ`` W, ``beta`` -, ``T_evap_max`` degC: N+1 values each.

        Returns
        -------
        StepResult

        Any value is accepted: a measurement that is not a finite number
        in its range gives ``BAD_MEASUREMENT``, a preview value that is not,
        or a preview of the wrong length (the C never sees it: the preview
        is replaced by NaN), gives ``BAD_PREVIEW``; both with a fallback
        command (``StepResult.fallback``) and the reason in ``message``.

        Raises
        ------
        ValueError
            A missing field (names it): a programming error, not an input value.
        """
        m = _as_mapping(meas, _MEAS_FIELDS, "measurement")
        pv = _as_mapping(preview, _PREVIEW_FIELDS, "preview")
        problems = []
        for name in _PREVIEW_FIELDS:
            arr = _as_vector(pv[name])
            if arr is None:
                problems.append(f"preview field {name!r}: not a sequence of numbers")
                arr = np.full(self.N + 1, math.nan)
            elif arr.size != self.N + 1:
                problems.append(f"preview field {name!r}: expected {self.N + 1} values (N_p + 1), got {arr.size}")
                arr = np.full(self.N + 1, math.nan)
            pv[name] = arr
        for name in _MEAS_FIELDS:
            m[name] = _as_float(m[name])
        res = self._impl.step(m, pv)
        if problems:
            res.message = f"{res.message}: {'; '.join(problems)}"
        return res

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
        self._impl.inject_solver_failure(int(n_steps))

    def reset(self):
        """Forget the previous plan (next step cold-starts)."""
        self._impl.reset()

    def stats(self):
        """Counters since init, as a dict."""
        return self._impl.stats()

    def close(self):
        """Release the backend (idempotent)."""
        self._impl.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


class _CBackend:
    def __init__(self, backend, problem, calib, lib_dir):
        path = library_path(backend, lib_dir)
        if not path.exists():
            raise BuildError(f"{path} not found: run `pcs build` (backend {backend!r})")
        self.ffi = load_ffi(real="float" if backend.endswith("-float") else "double")
        self.lib = self.ffi.dlopen(str(path))
        if self.lib.pcs_sizeof_workspace() != self.ffi.sizeof("pcs_workspace"):
            raise BuildError(f"{path} does not match c_generated/pcs_mpc.h (workspace size): run `pcs build`")
        if self.lib.PCS_NP != problem.N:
            raise BuildError(f"{path} was generated for N_p = {self.lib.PCS_NP}, problem has N = {problem.N}")
        self.ws = self.ffi.new("pcs_workspace *")
        self.c_calib = self.ffi.new("pcs_calibration *")
        for name, length in CALIB_FIELDS:
            if length > 1:
                for i, x in enumerate(calib[name]):
                    getattr(self.c_calib, name)[i] = float(x)
            else:
                setattr(self.c_calib, name, float(calib[name]))
        rc = self.lib.pcs_init(self.ws, self.c_calib)
        if rc != 0:
            raise ValueError(f"pcs_init rejected the calibration: {status_message(rc)}")
        self.meas = self.ffi.new("pcs_measurement *")
        self.preview = self.ffi.new("pcs_preview *")
        self.out = self.ffi.new("pcs_output *")
        self.n = problem.N
        self._closed = False

    def step(self, m, pv):
        ffi, c_meas, c_prev, out = self.ffi, self.meas, self.preview, self.out
        for name, value in m.items():
            setattr(c_meas, name, value)
        for name, arr in pv.items():
            ffi.memmove(getattr(c_prev, name), arr.astype(np.float64).tobytes(), 8 * arr.size)
        t0 = time.perf_counter()
        self.lib.pcs_step(self.ws, c_meas, c_prev, out)
        dt = time.perf_counter() - t0
        n = self.n

        def arr(name, k):
            return np.frombuffer(ffi.buffer(getattr(out, name), 8 * k), dtype=np.float64).copy()

        return StepResult(
            dW_bl=out.dW_bl, T_evap_targ=out.T_evap_targ, status=out.status, iterations=out.iterations,
            cost=out.cost, paper_cost=out.paper_cost,
            dW_plan=arr("dW_plan", n), T_evap_targ_plan=arr("T_evap_targ_plan", n),
            T_evap_pred=arr("T_evap_pred", n + 1), W_bl_pred=arr("W_bl_pred", n + 1),
            DACP_pred=arr("DACP_pred", n + 1), solve_time_s=dt, qp_iterations=out.qp_iterations,
            message=ffi.string(self.lib.pcs_status_message(out.status)).decode(), fallback=out.fallback,
        )

    def inject_solver_failure(self, n_steps):
        if self.lib.pcs_inject_solver_failure(self.ws, n_steps) != 0:
            raise BuildError("pcs_inject_solver_failure: not available (built with -DPCS_NO_FAULT_INJECTION?)")

    def reset(self):
        self.lib.pcs_reset(self.ws)

    def stats(self):
        s = self.ffi.new("pcs_stats *")
        self.lib.pcs_get_stats(self.ws, s)
        return {
            "n_steps": s.n_steps, "n_fallback": s.n_fallback,
            "status_count": list(s.status_count), "last_status": s.last_status,
            "max_iterations": s.max_iterations,
        }

    def close(self):
        if not self._closed:
            self.lib.pcs_free(self.ws)
            self._closed = True

    def __del__(self):
        try:
            self.close()
        except Exception:  # interpreter shutdown
            pass


class _ReferenceBackend:
    """The Python reference behind the Controller interface.

    Mirrors the C's step logic (input checks, warm start from the shifted
    previous plan, fallback, final clip) so that the two are comparable
    step by step.  The optimiser itself is CasADi's ``nlpsol('ipopt')``.
    """

    def __init__(self, problem, calib):
        from pcs.design.reference import ReferenceSolver

        self.problem = problem
        self.calib = calib
        self.solver = ReferenceSolver(problem, calib)
        self.n = problem.N
        self._counts = [0] * len(STATUSES)
        self._fallback = 0
        self._inject = 0
        self.reset()

    def reset(self):
        c = self.calib
        self.plan = None
        self.run = 0
        self.t_prev = 0.5 * (c["T_targ_min"] + c["T_targ_max"])

    def inject_solver_failure(self, n_steps):
        self._inject = max(int(n_steps), 0)

    def _safe_rule(self, m):
        """Python twin of the C's safe rule (``safe_rule_plan``): inputs (dW, T_targ) per stage."""
        c, r, sr = self.calib, self.problem.ranges, SAFE_RULE

        def ok(x, rng):
            return math.isfinite(x) and rng[0] <= x <= rng[1]

        t_targ = min(max(sr["T_evap_targ_C"], c["T_targ_min"]), c["T_targ_max"])
        dw = np.zeros(self.n)
        if ok(m["W_bl"], r.W_bl) and ok(m["T_cab"], r.T_cab):
            x = (m["T_cab"] - sr["T_set_C"] - sr["err_lo_K"]) / (sr["err_hi_K"] - sr["err_lo_K"])
            goal = sr["W_lo_kgps"] + (sr["W_hi_kgps"] - sr["W_lo_kgps"]) * min(max(x, 0.0), 1.0)
            goal = min(max(goal, c["W_bl_min"]), c["W_bl_max"])
            w = m["W_bl"]
            for i in range(self.n):
                dw[i] = min(max(goal - w, -c["dW_bl_max"]), c["dW_bl_max"])
                w += dw[i]
        v = np.empty(2 * self.n)
        v[0::2] = dw
        v[1::2] = t_targ
        return v

    def _inputs_ok(self, m, pv):
        r = self.problem.ranges

        def ok(x, rng):
            return math.isfinite(x) and rng[0] <= x <= rng[1]

        if not all(ok(m[name], getattr(r, name)) for name in ("T_evap", "W_bl", "T_cab", "T_amb", "COP")):
            return STATUS_BY_NAME["BAD_MEASUREMENT"]
        for name in ("P_targ", "beta", "T_evap_max"):
            if not all(ok(x, getattr(r, name)) for x in pv[name]):
                return STATUS_BY_NAME["BAD_PREVIEW"]
        if np.any(pv["T_evap_max"][1:] < self.calib["T_evap_min"]):
            return STATUS_BY_NAME["BAD_PREVIEW"]
        return STATUS_BY_NAME["OK"]

    def step(self, m, pv):
        s, c = self.solver, self.calib
        if self.plan is None:
            v0 = s.initial_guess({"T_targ_prev": self.t_prev})
        else:
            v0 = shift_plan(self.plan, s.lbv, s.ubv)
        t0 = time.perf_counter()
        status = self._inputs_ok(m, pv)
        res = None
        if status == 0 and self._inject > 0:
            self._inject -= 1
            status = STATUS_BY_NAME["SOLVER_FAILED"]
        elif status == 0:
            res = s.solve(dict(m, T_targ_prev=self.t_prev), pv, v0=v0)
            status = res["status"]
            v = res["v"]
            if status <= 1 and not (np.all(np.isfinite(v)) and np.all(v >= s.lbv - 1e-7) and np.all(v <= s.ubv + 1e-7)):
                status = STATUS_BY_NAME["SOLVER_FAILED"]
        dt = time.perf_counter() - t0
        fallback = FALLBACK_BY_NAME["NONE"]
        if status <= 1:
            v = res["v"]
            self.run = 0
        else:
            self.run = min(self.run + 1, self.n)
            if self.plan is not None and self.run < self.n:
                v, fallback = v0, FALLBACK_BY_NAME["PLAN"]
            else:
                v, fallback = self._safe_rule(m), FALLBACK_BY_NAME["SAFE_RULE"]
        v = np.clip(v, s.lbv, s.ubv)
        dw = v[0::2].copy()
        tt = v[1::2].copy()
        w_ok = math.isfinite(m["W_bl"]) and self.problem.ranges.W_bl[0] <= m["W_bl"] <= self.problem.ranges.W_bl[1]
        dw[0] = _safe_dw(c, m["W_bl"], w_ok, dw[0])
        v[0] = dw[0]
        if status <= 3 and res is not None:
            t_evap, w_bl, dacp, paper = (np.asarray(a).ravel() for a in s.predict(v, res["p"]))
            paper = float(paper[0])
        else:
            t_evap = w_bl = dacp = np.zeros(self.n + 1)
            paper = 0.0
        self.plan = v
        self.t_prev = float(tt[0])
        self._counts[status] += 1
        self._fallback += status >= 2
        return StepResult(
            dW_bl=float(dw[0]), T_evap_targ=float(tt[0]), status=status,
            iterations=res["iterations"] if res else 0,
            cost=res["cost"] if res else 0.0, paper_cost=float(paper),
            dW_plan=dw, T_evap_targ_plan=tt, T_evap_pred=t_evap, W_bl_pred=w_bl, DACP_pred=dacp,
            solve_time_s=dt, message=status_message(status), fallback=fallback,
        )

    def stats(self):
        return {"n_steps": sum(self._counts), "n_fallback": self._fallback,
                "status_count": list(self._counts)}

    def close(self):
        pass


def _safe_dw(c, w, w_trusted, dw):
    """Python twin of the C's final clip of the blower move (kg/s)."""
    lo, hi = -c["dW_bl_max"], c["dW_bl_max"]
    if not math.isfinite(dw) or not w_trusted:
        return 0.0 if not w_trusted else float(np.clip(0.0, lo, hi))
    lo = max(lo, c["W_bl_min"] - w)
    hi = min(hi, c["W_bl_max"] - w)
    if lo > hi:
        return c["dW_bl_max"] if w < c["W_bl_min"] else -c["dW_bl_max"]
    return float(np.clip(dw, lo, hi))
