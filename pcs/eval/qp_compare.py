"""Measure the SQP's QP solver against DAQP on the very QPs the SQP solves.

Usage (DAQP is a measurement-only dependency: ``pip install daqp==0.11.0``)::

    .venv/bin/python -m pcs.eval.qp_compare [--steps 240]

The ``sqp`` backend drives the simplified-model closed loop; after each
control step the last QP it solved is read back from the workspace (the
Hessian's upper triangle survives the in-place Cholesky factorisation).
Each QP is then re-solved (a) by this project's Goldfarb-Idnani solver
(``pcs_qp_solve``, through cffi), cold and with the previous QP's active set
as warm start, and (b) by DAQP 0.11 (dense dual active-set, cold; its own C
timers ``setup_time + solve_time``).  Times are the minimum of ``repeats``
solves of each QP.  Printed: agreement of the solutions and the time
distribution of each.
"""

import argparse
import json
import time

import numpy as np

from pcs.bindings import Controller
from pcs.eval.simple_loop import Scenario
from pcs.plant.simple import SimplifiedPlant

__all__ = ["collect_qps", "compare", "main"]


def collect_qps(n_steps=240):
    """Run the sqp closed loop; return the last QP of every step (dicts)."""
    ctl = Controller("sqp")
    ffi, lib = _qp_lib()
    ws = ffi.cast("pcs_workspace *", ctl.ffi.cast("uintptr_t", ctl.ws))
    n = lib.PCS_QP_N
    m1 = lib.PCS_QP_M1
    scen = Scenario.for_steps(n_steps)
    plant = SimplifiedPlant(ctl.calib["gamma"])
    qps = []
    for k in range(n_steps):
        meas = plant.measure()
        preview = scen.preview(k, ctl.N)
        res = ctl.step(meas, preview)
        qp = lib.pcs_sqp_last_qp(ws)
        H = np.frombuffer(ffi.buffer(qp.H, 8 * n * n), dtype=np.float64).reshape(n, n).T.copy()  # not modified by the solve
        qps.append({
            "H": H,
            "g": np.frombuffer(ffi.buffer(qp.g, 8 * n), dtype=np.float64).copy(),
            "lb": np.frombuffer(ffi.buffer(qp.lb, 8 * n), dtype=np.float64).copy(),
            "ub": np.frombuffer(ffi.buffer(qp.ub, 8 * n), dtype=np.float64).copy(),
            "C": np.frombuffer(ffi.buffer(qp.C, 8 * m1 * n), dtype=np.float64).reshape(m1, n).copy(),
            "b": np.frombuffer(ffi.buffer(qp.b, 8 * m1), dtype=np.float64).copy(),
            "row_len": list(qp.row_len),
            "x": np.frombuffer(ffi.buffer(qp.x, 8 * n), dtype=np.float64).copy(),
            "active": list(qp.active)[:qp.n_active],
            "iterations": qp.iterations,
        })
        plant.step(res)
    return ctl, qps


_QP_FFI = {}


def _qp_lib():
    """cffi handle on the sqp library with the private QP declarations (an evaluation tool may look inside)."""
    if not _QP_FFI:
        import cffi

        from pcs.bindings.controller import cdef_text, library_path, real_typedef
        from pcs.paths import c_generated_dir

        inc, src = c_generated_dir() / "include", c_generated_dir() / "src"
        ffi = cffi.FFI()
        ffi.cdef(real_typedef("double") + cdef_text(inc / "pcs_config.h") + cdef_text(inc / "pcs_mpc.h")
                 + cdef_text(src / "pcs_problem.h") + cdef_text(src / "pcs_qp.h")
                 + "int pcs_qp_solve(pcs_qp_workspace *qp, int max_iter);\n"
                 + "pcs_qp_workspace *pcs_sqp_last_qp(pcs_workspace *ws);\n")
        _QP_FFI["ffi"], _QP_FFI["lib"] = ffi, ffi.dlopen(str(library_path("sqp")))
    return _QP_FFI["ffi"], _QP_FFI["lib"]


def _load_qp(ffi, w, qp, warm):
    """Write a collected QP (a dict of :func:`collect_qps`) and a warm set into a ``pcs_qp_workspace``.
    Every field is written each time: the solve rewrites the warm set (it drops the bounds it frees)."""
    n = len(qp["g"])
    ffi.memmove(w.H, qp["H"].T.astype(np.float64).tobytes(), 8 * n * n)
    for name in ("g", "lb", "ub", "C", "b"):
        ffi.memmove(getattr(w, name), qp[name].astype(np.float64).tobytes(), qp[name].nbytes)
    for i, v in enumerate(qp["row_len"]):
        w.row_len[i] = v
    w.n_warm = len(warm)
    for i, v in enumerate(warm):
        w.warm[i] = v


def _solve_own(ctl, qp, warm, repeats):
    ffi, lib = _qp_lib()
    n = lib.PCS_QP_N
    w = ffi.new("pcs_qp_workspace *")
    best = float("inf")
    for _ in range(repeats):
        _load_qp(ffi, w, qp, warm)
        t0 = time.perf_counter()
        rc = lib.pcs_qp_solve(w, lib.PCS_QP_MAX_ITER)
        best = min(best, time.perf_counter() - t0)
    x = np.frombuffer(ffi.buffer(w.x, 8 * n), dtype=np.float64).copy()
    return x, rc, best, w.iterations


def _solve_daqp(qp, repeats):
    import daqp

    inf = 1e30
    ub = np.where(qp["ub"] >= 1e19, inf, qp["ub"])
    lb = np.where(qp["lb"] <= -1e19, -inf, qp["lb"])
    bu = np.concatenate([ub, np.full(len(qp["b"]), inf)])
    bl = np.concatenate([lb, qp["b"]])
    sense = np.zeros(len(bu), dtype=np.int32)
    best, out = float("inf"), None
    for _ in range(repeats):
        x, fval, flag, info = daqp.solve(qp["H"].copy(), qp["g"].copy(), qp["C"].copy(), bu.copy(), bl.copy(), sense.copy())
        best = min(best, info["solve_time"] + info["setup_time"])
        out = (np.asarray(x), flag, info["iterations"])
    return out[0], out[1], best, out[2]


def compare(n_steps=240, repeats=20):
    """Return a dict with per-solver agreement and time statistics (µs)."""
    ctl, qps = collect_qps(n_steps)
    rows = {"own_cold": [], "own_warm": [], "daqp": []}
    dx = {"own_cold": [], "own_warm": [], "daqp": []}
    prev_active = []
    for qp in qps:
        for name, fn in (("own_cold", lambda q: _solve_own(ctl, q, [], repeats)),
                         ("own_warm", lambda q: _solve_own(ctl, q, prev_active, repeats)),
                         ("daqp", lambda q: _solve_daqp(q, repeats))):
            x, rc, t, it = fn(qp)
            rows[name].append((t * 1e6, it))
            dx[name].append(float(np.abs(x - qp["x"]).max()))
        prev_active = qp["active"]
    out = {"n_qps": len(qps), "repeats": repeats}
    for name in rows:
        t = np.array([r[0] for r in rows[name]])
        it = np.array([r[1] for r in rows[name]])
        out[name] = {"median_us": float(np.median(t)), "p99_us": float(np.percentile(t, 99)),
                     "max_us": float(t.max()), "iterations_median": float(np.median(it)),
                     "iterations_max": int(it.max()), "max_abs_dx": float(max(dx[name]))}
    ctl.close()
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--steps", type=int, default=240)
    ap.add_argument("--repeats", type=int, default=20)
    args = ap.parse_args(argv)
    print(json.dumps(compare(args.steps, args.repeats), indent=2))


if __name__ == "__main__":
    main()
