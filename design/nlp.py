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
``|dW_bl| <= dW_bl_max`` and ``T_targ_min <= T_targ <= T_targ_max``.  The
bounds are a CasADi function of the parameter vector too (``nlp_bounds``),
so the C (``pcs_init``) and Python evaluate the same expressions.

The parameter vector p is laid out by :func:`pcs.design.fields.param_layout`;
each parameter is used below by its field name.  The reference solver and the
code generator both take their CasADi functions from :func:`build_nlp`.
"""

from dataclasses import dataclass

import casadi as ca
import numpy as np

from pcs.design import fields as F
from pcs.design import model
from pcs.design.power import smax
from pcs.errors import ProblemError

__all__ = ["Nlp", "build_nlp", "VARIANT_FUNCS", "pack_params", "nlp_bounds", "g_scale", "shift_plan", "cold_guess", "INF"]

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
        ``predict(v,p)->(T_evap, W_bl, DACP, paper_cost, T_cab, P_elec, P_EDF)``,
        ``nlp_bounds(p)->(lbv, ubv, lbg, ubg)``,
        ``sqp_eval(v,p)->(f, grad_qp, H_qp, g, jac_qp_T)``: the SQP's QP data
        in its scaled variables x = D^-1 d (dense, column-major): the
        gradient D grad, the Gauss-Newton Hessian D H D bordered by the
        slack's zero row and column (nv + 1 square), the constraints, and
        their Jacobian scaled by D and by each row's unit of violation
        (:func:`g_scale`), transposed so each constraint's row is contiguous,
        ``sqp_sens(v,p)->(dgrad_dm, dg_dm)``: the objective gradient's and
        the constraints' first derivatives with respect to the measurement
        part of p (its first ``n_meas`` entries; dense, column-major, one
        column per measured value), for the feedback phase of the
        prepare/feedback split (the paper's rendering only),
        ``sqp_tail(v,p)->(grad_tail, H_tail)``: the objective's gradient and
        Gauss-Newton Hessian block in the last stage's two inputs (dense
        2 and 2 x 2), the SQP's warm start of the stage a shifted plan
        appends (the paper's rendering only).
    """

    v: ca.SX
    p: ca.SX
    f: ca.SX
    g: ca.SX
    functions: dict


#: The per-step functions generated twice: the paper's (economic = 0) and the economic mode's,
#: ``eco_<name>`` (CasADi name ``pcs_eco_<name>``); the C picks by the calibration.
VARIANT_FUNCS = ("nlp_f", "nlp_grad_f", "nlp_g", "nlp_jac_g", "nlp_hess_l", "predict", "sqp_eval")


def build_nlp(problem):
    """Build the NLP symbols and its CasADi functions, both variants.

    The paper's variant (calibration ``economic = 0``) has none of the
    economic mode's terms, so its per-step work is the paper problem's alone;
    the economic variant's functions are ``eco_<name>`` (:data:`VARIANT_FUNCS`).
    Both share the decision vector, the parameter layout, the constraints and
    their sparsity.

    Parameters
    ----------
    problem : MpcProblem

    Returns
    -------
    Nlp
        ``f`` and ``g`` of the paper's variant.
    """
    paper = _build(problem, economic=False)
    eco = _build(problem, economic=True)
    for key in ("nlp_jac_g", "nlp_hess_l"):
        if paper.functions[key].sparsity_out(0 if key == "nlp_hess_l" else 1) != \
                eco.functions[key].sparsity_out(0 if key == "nlp_hess_l" else 1):
            raise ProblemError(f"design/nlp.py: {key} has another sparsity in the economic mode")
    fn = dict(paper.functions)
    for key in VARIANT_FUNCS:
        fn["eco_" + key] = eco.functions[key]
    return Nlp(v=paper.v, p=paper.p, f=paper.f, g=paper.g, functions=fn)


def _build(problem, economic):
    n = problem.N
    v = ca.SX.sym("v", 2 * n)
    p = ca.SX.sym("p", problem.n_param)
    q = {name: p[off:off + k] for name, (off, k) in problem.param_offsets.items()}
    gamma = [q["gamma"][i] for i in range(7)]
    dw = [v[2 * i] for i in range(n)]
    tt = [v[2 * i + 1] for i in range(n)]
    t_evap, w_bl = model.simulate(gamma, q["T_evap_C"], q["W_bl_kgps"], dw, tt, q["T_amb_C"])
    span = q["T_targ_max_C"] - q["T_targ_min_C"]

    reg = 0
    moves_t = []
    for i in range(n):
        prev = q["T_targ_prev_C"] if i == 0 else tt[i - 1]
        moves_t.append(tt[i] - prev)
        reg += q["rho_dW_W"] * (dw[i] / q["dW_bl_max_kgps"]) ** 2
        reg += q["rho_dT_W"] * (moves_t[i] / span) ** 2
        reg += q["kappa_T_W_K"] * (q["T_targ_max_C"] - tt[i])  # warm-coil incentive (0: the paper)

    # The economic rendering (economic = 1, pcs-eco): the cabin is predicted and
    # feeds the DACP, and the identified electric power replaces the paper's
    # P_DACP/COP.  The paper's rendering has none of these terms.
    if economic:
        t_cab, p_dacp, p_elec, comfort, edf_cbrt = _economic(q, t_evap, w_bl, gamma, n, problem.Ts_s)
    else:
        t_cab = [q["T_cab_C"]] * (n + 1)  # held over the horizon (the paper)
        edf_cbrt = [0] * (n + 1)  # the front-end fan is not priced
        p_dacp = [model.dacp(gamma, t_evap[i], w_bl[i], t_cab[i], q["c_p_J_kgK"]) for i in range(n + 1)]
        p_elec = [model.p_comp(p_dacp[i], q["COP"]) for i in range(n + 1)]  # the paper's eq. (4)
    paper_cost = 0
    err_kw = []
    for i in range(n + 1):
        err_kw.append((p_dacp[i] - q["beta"][i] * q["P_targ_W"][i]) / 1000.0)
        paper_cost += model.p_comp(p_dacp[i], q["COP"]) + q["alpha_W_kW2"] * err_kw[i] ** 2
    f = paper_cost + reg
    if economic:
        # The identified electric power replaces the paper's P_DACP/COP, and the comfort requirement
        # is a soft ceiling on the predicted SET, one quadratic penalty per stage (always feasible: a
        # cabin behind its reference is pulled down as hard as the weight says).
        e_elec = sum(p_elec)
        e_paper = sum(model.p_comp(p_dacp[i], q["COP"]) for i in range(n + 1))
        over = [smax(comfort[i] - q["SET_max_C"][i], 0, SMAX_EPS_K2) for i in range(1, n + 1)]
        f = f + (e_elec - e_paper) + q["rho_SET_W_K2"] * sum(o * o for o in over)
        # the economic steady-state coil target (pcs.hil.eco.economic_coil_target): what a warmer or colder
        # coil is worth once the cabin has settled, beyond the horizon
        econ = [tt[i] - q["T_coil_econ_C"][i] for i in range(n)]
        f = f + q["rho_Tecon_W_K2"] * sum(e * e for e in econ)

    g = ca.vertcat(
        *[w_bl[i] for i in range(1, n + 1)],
        *[t_evap[i] for i in range(1, n + 1)],
        *[t_evap[i] - q["T_evap_max_C"][i] for i in range(1, n + 1)],
    )
    one = ca.DM.ones(n)
    lbv = ca.vec(ca.vertcat(-q["dW_bl_max_kgps"] * one.T, q["T_targ_min_C"] * one.T))
    ubv = ca.vec(ca.vertcat(q["dW_bl_max_kgps"] * one.T, q["T_targ_max_C"] * one.T))
    lbg = ca.vertcat(q["W_bl_min_kgps"] * one, q["T_evap_min_C"] * one, -INF * one)
    ubg = ca.vertcat(q["W_bl_max_kgps"] * one, INF * one, ca.DM.zeros(n))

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
    # Economic mode: the generalised Gauss-Newton Hessian of the electric
    # energy's convex parts, the fan laws P_bl = k_bl W^3 and P_EDF = y^3
    # (y the EDF map's smooth maximum): 6 k_bl W grad(W) grad(W)' and
    # 6 y grad(y) grad(y)' per stage.  The compressor's bilinear
    # Q_coil * COP^-1(T_evap, ...) enters through its gradient only (its
    # curvature is indefinite); the QP stays convex (docs/design.md "pcs-eco").
    if economic:
        j_wb = ca.jacobian(ca.vertcat(*w_bl), v)
        j_y = ca.jacobian(ca.vertcat(*edf_cbrt), v)
        d_bl = ca.diag(ca.vertcat(*[6 * q["k_bl_W_kgps3"] * ca.fmax(w_bl[i], 0) for i in range(n + 1)]))
        d_y = ca.diag(ca.vertcat(*[6 * ca.fmax(edf_cbrt[i], 0) for i in range(n + 1)]))
        j_o = ca.jacobian(ca.vertcat(*over), v)
        j_c = ca.jacobian(ca.vertcat(*econ), v)

    def gauss_newton(scale):
        """The Gauss-Newton Hessian with every residual Jacobian J replaced by scale(J)."""
        je, jw, jt = scale(j_e), scale(j_w), scale(j_t)
        h = 2 * (
            q["alpha_W_kW2"] * ca.mtimes(je.T, je)
            + q["rho_dW_W"] / q["dW_bl_max_kgps"] ** 2 * ca.mtimes(jw.T, jw)
            + q["rho_dT_W"] / span ** 2 * ca.mtimes(jt.T, jt)
        )
        if economic:
            jwb, jy, jo, jc = scale(j_wb), scale(j_y), scale(j_o), scale(j_c)
            h = (h + ca.mtimes([jwb.T, d_bl, jwb]) + ca.mtimes([jy.T, d_y, jy])
                 + 2 * q["rho_SET_W_K2"] * ca.mtimes(jo.T, jo) + 2 * q["rho_Tecon_W_K2"] * ca.mtimes(jc.T, jc))
        return h

    h_gn = gauss_newton(lambda jm: jm)
    # The SQP's QP in its scaled variables x = D^-1 d (D: dW_bl_max for the blower's moves, the target
    # span for the coil's targets; pcs_sqp.c), rendered here so that the C fills no loops of its own:
    # the gradient D grad, the Hessian D H D from the residual Jacobians scaled by D (fewer products than
    # scaling H), bordered by the slack's zero row and column (the QP's n = nv + 1, written in place), and
    # each constraint's Jacobian row scaled by D and by its unit of violation (g_scale).
    d_sc = ca.vertcat(*[q["dW_bl_max_kgps"] if j % 2 == 0 else span for j in range(2 * n)])
    h_qp = ca.diagcat(gauss_newton(lambda jm: ca.mtimes(jm, ca.diag(d_sc))), ca.SX(1, 1))
    g_unit = ca.DM(g_scale(problem, g.numel()))
    jac_qp = ca.mtimes(ca.mtimes(ca.diag(1 / g_unit), jac), ca.diag(d_sc))

    # Sensitivities to the measurement (the first n_meas entries of p): the feedback phase of
    # the prepare/feedback split corrects the QP prepared at a predicted measurement to first
    # order (the real-time iteration's tangential predictor; docs/solver.md).  The paper's
    # rendering only: the economic mode does not split (not in VARIANT_FUNCS).
    n_meas = sum(k for name, (off, k) in problem.param_offsets.items() if F.field(name).role == F.MEASUREMENT)
    pm = p[:n_meas]
    d_grad = ca.jacobian(grad, pm)
    d_g = ca.jacobian(g, pm)

    # Common-subexpression elimination keeps the generated C small and fast.
    opt = {"cse": True}
    pre = "pcs_eco_" if economic else "pcs_"
    fn = {
        "sqp_eval": ca.Function(
            pre + "sqp_eval", [v, p], [f, d_sc * grad, ca.densify(h_qp), g, ca.densify(jac_qp.T)],
            ["v", "p"], ["f", "grad_qp", "H_qp", "g", "jac_qp_T"], opt,
        ),
        # The appended stage's warm start (the SQP backend, the paper's mode): the objective's gradient
        # and its Gauss-Newton block in the last stage's two inputs (docs/solver.md, "The appended stage").
        "sqp_tail": ca.Function(
            pre + "sqp_tail", [v, p], [ca.gradient(f, v[2 * n - 2:]), ca.densify(h_gn[2 * n - 2:, 2 * n - 2:])],
            ["v", "p"], ["grad_tail", "H_tail"], opt,
        ),
        "sqp_sens": ca.Function(
            pre + "sqp_sens", [v, p], [ca.densify(d_grad), ca.densify(d_g)],
            ["v", "p"], ["dgrad_dm", "dg_dm"], opt,
        ),
        "nlp_f": ca.Function(pre + "nlp_f", [v, p], [f], ["v", "p"], ["f"], opt),
        "nlp_grad_f": ca.Function(pre + "nlp_grad_f", [v, p], [f, grad], ["v", "p"], ["f", "grad"], opt),
        "nlp_g": ca.Function(pre + "nlp_g", [v, p], [g], ["v", "p"], ["g"], opt),
        "nlp_jac_g": ca.Function(pre + "nlp_jac_g", [v, p], [g, jac], ["v", "p"], ["g", "jac"], opt),
        "nlp_hess_l": ca.Function(
            pre + "nlp_hess_l", [v, p, sigma, lam], [hess], ["v", "p", "sigma", "lam"], ["hess"], opt
        ),
        "nlp_bounds": ca.Function(
            pre + "nlp_bounds", [p], [ca.densify(lbv), ca.densify(ubv), ca.densify(lbg), ca.densify(ubg)],
            ["p"], ["lbv", "ubv", "lbg", "ubg"], opt,
        ),
        "predict": ca.Function(
            pre + "predict", [v, p],
            [ca.vertcat(*t_evap), ca.vertcat(*w_bl), ca.vertcat(*p_dacp), paper_cost, ca.vertcat(*t_cab),
             ca.vertcat(*p_elec), ca.SX(ca.vertcat(*edf_cbrt)) ** 3],
            ["v", "p"], ["T_evap", "W_bl", "DACP", "paper_cost", "T_cab", "P_elec", "P_EDF"], opt,
        ),
    }
    return Nlp(v=v, p=p, f=f, g=g, functions=fn)


#: Smoothing of the comfort penalty's hinge, K^2 (error <= 0.5 mK).
SMAX_EPS_K2 = 1e-6


def _economic(q, t_evap, w_bl, gamma, n, Ts_s):
    """Cabin, humidity and comfort predictions and the electric power of the economic mode.

    The cabin (design/cabin.py) and the moisture balance (design/moisture.py)
    are rolled over the horizon with the DACP of each stage, which uses the
    predicted cabin; the electric power (design/power.py) of each stage.

    Returns
    -------
    (list, list, list, list, list)
        T_cab(0..N), DACP(0..N), P_elec(0..N), the predicted SET (0..N, linearised at the present
        state) and the EDF's cube-root power y(0..N) (for the SQP's Hessian).
    """
    from pcs.design.cabin import CabinModel
    from pcs.design.moisture import condensation_smooth
    from pcs.design.power import power_from_calibration

    c = q["cabin"]
    cab = CabinModel(c_amb=c[0], c_int=c[1], c_sol=0, c_occ=0, c0=0, c_hvac=c[2], i_cab=c[3], i_sol=0)
    mo = q["moisture"]
    pm = power_from_calibration(q)
    t_cab, t_int, w = [q["T_cab_C"]], [q["T_int_C"]], [q["w_cab_kgkg"]]
    dacp, p_elec, edf_cbrt = [], [], []
    for i in range(n + 1):
        d_i = model.dacp(gamma, t_evap[i], w_bl[i], t_cab[i], q["c_p_J_kgK"])
        m_cond, q_lat = condensation_smooth(mo[0], mo[1], w_bl[i], w[i], t_evap[i])
        v_i = q["speed_preview_kmh"][i]
        dacp.append(d_i)
        p_elec.append(pm.P_total_W(d_i, q_lat, t_evap[i], q["T_amb_C"], v_i, w_bl[i]))
        edf_cbrt.append(pm.P_EDF_W(d_i, q_lat, q["T_amb_C"], v_i, w_bl[i]) ** (1.0 / 3.0))
        if i == n:
            break
        tc, ti = cab.step(t_cab[i], t_int[i], d_i, q["T_amb_C"], 0.0, 0.0)
        t_cab.append(tc + q["q_cab_K"])
        t_int.append(ti + q["q_int_K"])
        w.append(w[i] + Ts_s * (q["m_src_kgps"] - m_cond) / mo[2])
    comfort = [q["SET_C"] + q["s_Tcab"] * (t_cab[i] - t_cab[0]) + q["s_Tint"] * (t_int[i] - t_int[0])
               + 1000.0 * q["s_w_K_gkg"] * (w[i] - w[0]) for i in range(n + 1)]
    return t_cab, dacp, p_elec, comfort, edf_cbrt


def g_scale(problem, n_g):
    """Unit of violation per constraint row, in the row's own unit: ``sqp.W_unit_kgps`` for the N blower-flow
    rows, 1 degC for the coil's; the SQP's QP measures each row's violation in it (its slack, its
    tolerances)."""
    n = problem.N
    return [problem.sqp.W_unit_kgps] * n + [1.0] * (n_g - n)


def _calibration(problem, calib):
    c = problem.calibration()
    if calib:
        c.update(calib)
    return c


def pack_params(problem, meas, preview, calib=None, T_targ_prev_C=None):
    """Assemble the NLP parameter vector p (:func:`pcs.design.fields.pack_params`).

    Parameters
    ----------
    problem : MpcProblem
    meas : mapping
        The measurement fields (``T_evap_C``, ``W_bl_kgps``, ``T_cab_C``,
        ``T_amb_C``, ``COP``).
    preview : mapping
        The preview fields (``P_targ_W``, ``beta``, ``T_evap_max_C``), N+1 values each.
    calib : mapping, optional
        Calibration overrides; default ``problem.calibration()``.
    T_targ_prev_C : float, optional
        The previous target, degC (default: the middle of the target range,
        as after ``pcs_reset``).

    Returns
    -------
    numpy.ndarray
    """
    c = _calibration(problem, calib)
    if T_targ_prev_C is None:
        T_targ_prev_C = 0.5 * (c["T_targ_min_C"] + c["T_targ_max_C"])
    return F.pack_params(problem.N, c, meas, preview, {"T_targ_prev_C": T_targ_prev_C})


_BOUNDS = {}


def nlp_bounds(problem, calib=None):
    """Return (lbv, ubv, lbg, ubg) of the calibration, numpy arrays.

    Evaluates the NLP's ``nlp_bounds`` function (the one the C evaluates at
    ``pcs_init``) on the packed calibration.
    """
    key = problem.N  # the bounds' expressions depend on the horizon only
    if key not in _BOUNDS:
        _BOUNDS[key] = build_nlp(problem).functions["nlp_bounds"]
    c = _calibration(problem, calib)
    p = np.zeros(problem.n_param)
    for name, (off, n) in problem.param_offsets.items():
        if F.field(name).role == F.CALIBRATION:
            p[off:off + n] = np.atleast_1d(c[name])
    return tuple(np.asarray(x).ravel() for x in _BOUNDS[key](p))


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


def cold_guess(T_targ_prev_C, lbv, ubv):
    """Initial plan without a previous one: no blower move, target held, clipped.

    Parameters
    ----------
    T_targ_prev_C : float
        Target to hold, degC.
    lbv, ubv : array of 2N
        Decision-variable bounds.
    """
    return np.clip(np.tile([0.0, T_targ_prev_C], len(lbv) // 2), lbv, ubv)
