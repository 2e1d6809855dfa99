"""The NLP of eq. (MPC-PCS), built once from an :class:`MpcProblem`.

Single shooting: the decision vector holds the inputs only, interleaved per
stage, ``v = [dW_bl(0), T_targ(0), dW_bl(1), T_targ(1), ...]`` (2 N_p
values); the states are eliminated with eq. (1)-(2).  Constraints ``g``:

====================  ===========  ===================================
block                 length       bounds
====================  ===========  ===================================
W_bl(1..N)            N            [W_bl_min, W_bl_max]
T_evap(1..N)          N            [T_evap_min, +inf]
T_evap(i) - Tbar(i)   N            [-inf, 0]  (preview, i = 1..N)
====================  ===========  ===================================

The time-varying bound T̄_evap(i) lives in ``g`` (not in the bounds) so the
bounds depend on the calibration only and a compiled solver can keep one
problem instance across control steps.  Decision-variable bounds are
``|dW_bl| <= dW_bl_max`` and ``T_targ_min <= T_targ <= T_targ_max``.

The reference solver and the code generator both take their CasADi
functions from :func:`build_nlp`.
"""

from dataclasses import dataclass

import casadi as ca
import numpy as np

from pcs.design import model

__all__ = ["Nlp", "build_nlp", "pack_params", "nlp_bounds", "shift_plan", "cold_guess"]

INF = 1e20  # Ipopt's default nlp_{lower,upper}_bound_inf


@dataclass
class Nlp:
    """CasADi symbols and functions of the NLP.

    Attributes
    ----------
    v, p : ca.SX
        Decision vector (2N) and parameter vector.
    f : ca.SX
        Objective, W (summed over the horizon).
    g : ca.SX
        Constraint vector (3N).
    functions : dict of str -> ca.Function
        ``nlp_f(v,p)->f``, ``nlp_grad_f(v,p)->(f,grad)``, ``nlp_g(v,p)->g``,
        ``nlp_jac_g(v,p)->(g,jac)``, ``nlp_hess_l(v,p,sigma,lam)->tril(H)``,
        ``predict(v,p)->(T_evap, W_bl, DACP, paper_cost)``,
        ``sqp_eval(v,p)->(f, grad, H_gn, g, jac_g_T)`` (dense, column-major;
        the Jacobian transposed so each constraint's row is contiguous).
    """

    v: ca.SX
    p: ca.SX
    f: ca.SX
    g: ca.SX
    functions: dict


def _split(problem, p):
    return {name: p[off:off + n] for name, (off, n) in problem.param_offsets.items()}


def build_nlp(problem):
    """Build the NLP symbols and its CasADi functions.

    Parameters
    ----------
    problem : MpcProblem

    Returns
    -------
    Nlp
    """
    n = problem.N
    v = ca.SX.sym("v", 2 * n)
    p = ca.SX.sym("p", problem.n_param)
    q = _split(problem, p)
    gamma = [q["gamma"][i] for i in range(7)]
    dw = [v[2 * i] for i in range(n)]
    tt = [v[2 * i + 1] for i in range(n)]
    t_evap, w_bl = model.simulate(gamma, q["T_evap0"], q["W_bl0"], dw, tt, q["T_amb"])
    p_dacp = [model.dacp(gamma, t_evap[i], w_bl[i], q["T_cab"], q["c_p"]) for i in range(n + 1)]

    paper_cost = 0
    err_kw = []
    for i in range(n + 1):
        err_kw.append((p_dacp[i] - q["beta"][i] * q["P_targ"][i]) / 1000.0)
        paper_cost += model.p_comp(p_dacp[i], q["COP"]) + q["alpha"] * err_kw[i] ** 2
    reg = 0
    moves_t = []
    for i in range(n):
        prev = q["T_targ_prev"] if i == 0 else tt[i - 1]
        moves_t.append(tt[i] - prev)
        reg += q["rho_dW"] * (dw[i] / q["dW_bl_max"]) ** 2
        reg += q["rho_dT"] * (moves_t[i] / q["T_targ_span"]) ** 2
        reg += q["kappa_T"] * (q["T_targ_max"] - tt[i])  # warm-coil incentive (0: the paper)
    f = paper_cost + reg

    g = ca.vertcat(
        *[w_bl[i] for i in range(1, n + 1)],
        *[t_evap[i] for i in range(1, n + 1)],
        *[t_evap[i] - q["T_evap_max"][i] for i in range(1, n + 1)],
    )
    sigma = ca.SX.sym("sigma")
    lam = ca.SX.sym("lam", g.numel())
    lag = sigma * f + ca.dot(lam, g)
    hess = ca.tril(ca.hessian(lag, v)[0])
    grad = ca.gradient(f, v)
    jac = ca.jacobian(g, v)

    # Gauss-Newton Hessian of f (for the SQP backend): the least-squares
    # terms exactly, the compressor-power term P_DACP/COP without its
    # curvature.  At a tracking optimum 1/COP + 2 alpha e/1e6 = 0 per stage,
    # so the neglected curvature vanishes there: GN is locally exact.
    j_e = ca.jacobian(ca.vertcat(*err_kw), v)
    j_w = ca.jacobian(ca.vertcat(*dw), v)
    j_t = ca.jacobian(ca.vertcat(*moves_t), v)
    h_gn = 2 * (
        q["alpha"] * ca.mtimes(j_e.T, j_e)
        + q["rho_dW"] / q["dW_bl_max"] ** 2 * ca.mtimes(j_w.T, j_w)
        + q["rho_dT"] / q["T_targ_span"] ** 2 * ca.mtimes(j_t.T, j_t)
    )

    # Common-subexpression elimination keeps the generated C small and fast.
    opt = {"cse": True}
    fn = {
        "sqp_eval": ca.Function(
            "pcs_sqp_eval", [v, p], [f, grad, ca.densify(h_gn), g, ca.densify(jac.T)],
            ["v", "p"], ["f", "grad", "H_gn", "g", "jac_g_T"], opt,
        ),
        "nlp_f": ca.Function("pcs_nlp_f", [v, p], [f], ["v", "p"], ["f"], opt),
        "nlp_grad_f": ca.Function("pcs_nlp_grad_f", [v, p], [f, grad], ["v", "p"], ["f", "grad"], opt),
        "nlp_g": ca.Function("pcs_nlp_g", [v, p], [g], ["v", "p"], ["g"], opt),
        "nlp_jac_g": ca.Function("pcs_nlp_jac_g", [v, p], [g, jac], ["v", "p"], ["g", "jac"], opt),
        "nlp_hess_l": ca.Function(
            "pcs_nlp_hess_l", [v, p, sigma, lam], [hess], ["v", "p", "sigma", "lam"], ["hess"], opt
        ),
        "predict": ca.Function(
            "pcs_predict", [v, p],
            [ca.vertcat(*t_evap), ca.vertcat(*w_bl), ca.vertcat(*p_dacp), paper_cost],
            ["v", "p"], ["T_evap", "W_bl", "DACP", "paper_cost"], opt,
        ),
    }
    return Nlp(v=v, p=p, f=f, g=g, functions=fn)


def pack_params(problem, meas, preview, calib=None):
    """Assemble the NLP parameter vector p.

    Parameters
    ----------
    problem : MpcProblem
    meas : mapping
        ``T_evap`` degC, ``W_bl`` kg/s, ``T_cab`` degC, ``T_amb`` degC,
        ``COP`` -, ``T_targ_prev`` degC (optional; default: the middle of
        the target range).
    preview : mapping
        ``P_targ`` W, ``beta`` -, ``T_evap_max`` degC, N+1 values each.
    calib : mapping, optional
        Calibration overrides (``gamma``, ``c_p``, ``alpha``, ...); default
        ``problem.calibration()``.

    Returns
    -------
    numpy.ndarray
    """
    c = problem.calibration()
    if calib:
        c.update(calib)
    t_prev = meas.get("T_targ_prev")
    if t_prev is None:
        t_prev = 0.5 * (c["T_targ_min"] + c["T_targ_max"])
    values = {
        "T_evap0": meas["T_evap"], "W_bl0": meas["W_bl"], "T_cab": meas["T_cab"],
        "T_amb": meas["T_amb"], "COP": meas["COP"], "T_targ_prev": t_prev,
        "P_targ": preview["P_targ"], "beta": preview["beta"], "T_evap_max": preview["T_evap_max"],
        "gamma": c["gamma"], "c_p": c["c_p"], "alpha": c["alpha"], "rho_dW": c["rho_dW"],
        "rho_dT": c["rho_dT"], "dW_bl_max": c["dW_bl_max"],
        "T_targ_span": c["T_targ_max"] - c["T_targ_min"],
        "kappa_T": c["kappa_T"], "T_targ_max": c["T_targ_max"],
    }
    out = np.empty(problem.n_param)
    for name, (off, length) in problem.param_offsets.items():
        val = np.atleast_1d(np.asarray(values[name], dtype=float))
        if val.size != length:
            raise ValueError(f"field {name!r}: expected {length} values, got {val.size}")
        out[off:off + length] = val
    return out


def nlp_bounds(problem, calib=None):
    """Return (lbv, ubv, lbg, ubg) from the calibration, numpy arrays."""
    c = problem.calibration()
    if calib:
        c.update(calib)
    n = problem.N
    lbv = np.tile([-c["dW_bl_max"], c["T_targ_min"]], n)
    ubv = np.tile([c["dW_bl_max"], c["T_targ_max"]], n)
    lbg = np.concatenate([np.full(n, c["W_bl_min"]), np.full(n, c["T_evap_min"]), np.full(n, -INF)])
    ubg = np.concatenate([np.full(n, c["W_bl_max"]), np.full(n, INF), np.zeros(n)])
    return lbv, ubv, lbg, ubg


def shift_plan(plan, lbv, ubv):
    """Shift a plan one stage (repeat the last stage) and clip it to bounds.

    Parameters
    ----------
    plan : array of 2N
        Previous plan [dW_bl(0), T_targ(0), ...].
    lbv, ubv : array of 2N
        Decision-variable bounds.
    """
    plan = np.asarray(plan, dtype=float)
    out = np.concatenate([plan[2:], plan[-2:]])
    return np.clip(out, lbv, ubv)


def cold_guess(t_targ_prev, lbv, ubv):
    """Initial plan without a previous one: no blower move, target held, clipped.

    Parameters
    ----------
    t_targ_prev : float
        Target to hold, degC.
    lbv, ubv : array of 2N
        Decision-variable bounds.
    """
    return np.clip(np.tile([0.0, t_targ_prev], len(lbv) // 2), lbv, ubv)
