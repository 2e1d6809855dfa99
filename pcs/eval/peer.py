"""The peer baseline of ``pcs bench``: CasADi's own code-generated
``sqpmethod`` + ``qrqp`` for the same NLP, compiled with the same flags as
the project's C (``-O3 -DNDEBUG``, CMake's Release) and called through cffi.

It is built in the benchmark run (into ``build/peer``; never committed):
the NLP comes from :func:`pcs.design.nlp.build_nlp`, so it solves exactly
the problem the project's backends solve, with hard state constraints
(qrqp has no slack handling), exact Hessian, ``max_iter = min_iter = K``,
no line search (``max_iter_ls = 0``), and qrqp capped at 100 iterations.
It is warm-started from the shifted previous plan, like the project's
backends.  The generated code keeps its memory in static pools (one
instance per process), which is one reason it is a baseline and not the
product.
"""

import subprocess
import time

import casadi as ca
import cffi
import numpy as np

from pcs.bindings.controller import StepResult
from pcs.design import fields as F
from pcs.design.status import FALLBACK_BY_NAME, STATUS_BY_NAME
from pcs.design.nlp import build_nlp, cold_guess, nlp_bounds, pack_params, shift_plan
from pcs.design.problem import MpcProblem
from pcs.errors import BuildError
from pcs.paths import build_dir

__all__ = ["build_peer", "PeerController", "PEER_NAME", "PEER_CFLAGS"]

PEER_NAME = "casadi-sqp-qrqp"
#: Same optimisation flags as CMAKE_C_FLAGS_RELEASE.
PEER_CFLAGS = ("-O3", "-DNDEBUG", "-fPIC", "-shared", "-std=c99")


def build_peer(problem, iterations, out_dir=None):
    """Generate and compile the peer solver; return the shared library path."""
    out_dir = out_dir or build_dir() / "peer"
    out_dir.mkdir(parents=True, exist_ok=True)
    nlp = build_nlp(problem)
    opts = {
        "qpsol": "qrqp",
        "qpsol_options": {"print_iter": False, "print_header": False, "error_on_fail": False, "max_iter": 100},
        "max_iter": iterations, "min_iter": iterations, "max_iter_ls": 0,
        "print_header": False, "print_iteration": False, "print_status": False, "print_time": False,
        "error_on_fail": False,
    }
    solver = ca.nlpsol("pcs_peer", "sqpmethod", {"x": nlp.v, "p": nlp.p, "f": nlp.f, "g": nlp.g}, opts)
    cg = ca.CodeGenerator("pcs_peer.c", {"with_header": True, "casadi_int": "int"})
    cg.add(solver)
    cg.generate(str(out_dir) + "/")
    lib = out_dir / f"libpcs_peer_{problem.digest()[:12]}_k{iterations}.so"  # one file per problem: dlopen caches by path
    cmd = ["cc", *PEER_CFLAGS, "-o", str(lib), str(out_dir / "pcs_peer.c"), "-lm"]
    proc = subprocess.run(cmd, capture_output=True, text=True)
    if proc.returncode != 0:
        raise BuildError(f"{' '.join(cmd)} failed:\n{proc.stderr[-3000:]}")
    return lib


class PeerController:
    """The peer solver behind the ``step(meas, preview)`` interface.

    Parameters
    ----------
    problem : MpcProblem, optional
    iterations : int, optional
        SQP iterations K (default: the problem's).
    """

    def __init__(self, problem=None, iterations=None, lib_path=None):
        self.problem = problem or MpcProblem()
        self.calib = self.problem.calibration()
        self.N = self.problem.N
        self.iterations = iterations or int(self.calib["sqp_iter"])
        path = lib_path or build_peer(self.problem, self.iterations)
        self.ffi = cffi.FFI()
        self.ffi.cdef(
            "int pcs_peer(const double** arg, double** res, int* iw, double* w, int mem);"
            "int pcs_peer_work(int *sz_arg, int* sz_res, int *sz_iw, int *sz_w);"
        )
        self.lib = self.ffi.dlopen(str(path))
        sz = [self.ffi.new("int *") for _ in range(4)]
        self.lib.pcs_peer_work(*sz)
        self.arg = self.ffi.new("const double *[]", max(sz[0][0], 8))
        self.res = self.ffi.new("double *[]", max(sz[1][0], 6))
        self.iw = self.ffi.new("int[]", max(sz[2][0], 1))
        self.w = self.ffi.new("double[]", max(sz[3][0], 1))
        self.lbv, self.ubv, self.lbg, self.ubg = nlp_bounds(self.problem)
        self.predict = build_nlp(self.problem).functions["predict"]
        nv, ng = self.problem.nv, len(self.lbg)
        self._bufs = {name: self.ffi.new("double[]", n) for name, n in
                      (("x0", nv), ("p", self.problem.n_param), ("lbx", nv), ("ubx", nv), ("lbg", ng),
                       ("ubg", ng), ("x", nv), ("f", 1), ("g", ng), ("lam_x", nv), ("lam_g", ng),
                       ("lam_p", self.problem.n_param))}
        for name, arr in (("lbx", self.lbv), ("ubx", self.ubv), ("lbg", self.lbg), ("ubg", self.ubg)):
            self._bufs[name][0:len(arr)] = list(arr)
        b = self._bufs
        for i, name in enumerate(("x0", "p", "lbx", "ubx", "lbg", "ubg")):
            self.arg[i] = b[name]
        self.arg[6] = self.ffi.NULL
        self.arg[7] = self.ffi.NULL
        for i, name in enumerate(("x", "f", "g", "lam_x", "lam_g", "lam_p")):
            self.res[i] = b[name]
        self.reset()

    def reset(self):
        """Forget the previous plan."""
        self.plan = None
        self.t_prev = 0.5 * (self.calib["T_targ_min_C"] + self.calib["T_targ_max_C"])

    def step(self, meas, preview):
        """One control step; same fields as :class:`pcs.bindings.StepResult`."""
        m = meas if isinstance(meas, dict) else {k: getattr(meas, k) for k in F.names(F.MEASUREMENT) if hasattr(meas, k)}
        p = pack_params(self.problem, m, preview, T_targ_prev_C=self.t_prev)
        if self.plan is None:
            v0 = cold_guess(self.t_prev, self.lbv, self.ubv)
        else:
            v0 = shift_plan(self.plan, self.lbv, self.ubv)
        b = self._bufs
        b["x0"][0:len(v0)] = list(v0)
        b["p"][0:len(p)] = list(p)
        t0 = time.perf_counter()
        rc = self.lib.pcs_peer(self.arg, self.res, self.iw, self.w, 0)
        dt = time.perf_counter() - t0
        v = np.frombuffer(self.ffi.buffer(b["x"], 8 * len(v0)), dtype=np.float64).copy()
        ok = rc == 0 and np.all(np.isfinite(v))
        v = np.clip(v if ok else v0, self.lbv, self.ubv)
        self.plan = v
        self.t_prev = float(v[1])
        t_evap, w_bl, dacp, paper = (np.asarray(a).ravel() for a in self.predict(v, p)[:4])
        return StepResult(
            dW_bl_kgps=float(v[0]), T_evap_targ_C=float(v[1]), status=STATUS_BY_NAME["OK" if ok else "SOLVER_FAILED"],
            fallback=FALLBACK_BY_NAME["NONE" if ok else "PLAN"], iterations=self.iterations,
            cost_W=float(b["f"][0]), paper_cost_W=float(paper[0]), dW_plan_kgps=v[0::2], T_evap_targ_plan_C=v[1::2],
            T_evap_pred_C=t_evap, W_bl_pred_kgps=w_bl, DACP_pred_W=dacp, solve_time_s=dt,
        )

    def close(self):
        pass

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
