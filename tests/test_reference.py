"""The Python reference (CasADi nlpsol + Ipopt) solves the paper's problem."""

import numpy as np
import pytest

from pcs.design.nlp import build_nlp, nlp_bounds, pack_params
from pcs.design.problem import MpcProblem
from pcs.design.reference import ReferenceSolver

MEAS = {"T_evap_C": 5.0, "W_bl_kgps": 0.1, "T_cab_C": 30.0, "T_amb_C": 35.0, "COP": 2.0}
PREVIEW = {"P_targ_W": [2000.0] * 11, "beta": [1.0] * 11, "T_evap_max_C": [10.0] * 11}


def test_tracking_offset_matches_the_alpha_unit_choice():
    # d/dDACP [DACP/COP + alpha (e/1000)^2] = 0  ->  e = -1e6 / (2 alpha COP) = -2.5 W
    sol = ReferenceSolver(MpcProblem()).solve(MEAS, PREVIEW)
    assert sol["status"] == 0
    np.testing.assert_allclose(sol["DACP_pred_W"][2:], 2000.0 - 2.5, atol=0.05)


def test_solution_respects_bounds(problem):
    s = ReferenceSolver(problem)
    sol = s.solve(MEAS, PREVIEW)
    lbv, ubv, lbg, ubg = nlp_bounds(problem)
    assert np.all(sol["v"] >= lbv - 1e-8) and np.all(sol["v"] <= ubv + 1e-8)
    assert np.all(sol["T_evap_pred_C"][1:] >= -1e-8) and np.all(sol["T_evap_pred_C"][1:] <= 10.0 + 1e-8)
    assert np.all(sol["W_bl_pred_kgps"][1:] >= 0.05 - 1e-8) and np.all(sol["W_bl_pred_kgps"][1:] <= 0.15 + 1e-8)


def test_move_penalty_changes_the_paper_cost_very_little():
    base = ReferenceSolver(MpcProblem(calib={"rho_dW_W": 0.0, "rho_dT_W": 0.0})).solve(MEAS, PREVIEW)
    reg = ReferenceSolver(MpcProblem()).solve(MEAS, PREVIEW)
    assert reg["paper_cost_W"] >= base["paper_cost_W"] - 1e-6 * abs(base["paper_cost_W"])
    assert reg["paper_cost_W"] - base["paper_cost_W"] < 1e-4 * base["paper_cost_W"]


def test_gradient_and_hessian_are_consistent(problem):
    nlp = build_nlp(problem)
    p = pack_params(problem, MEAS, PREVIEW)
    v = np.tile([0.01, 5.0], problem.N)
    f, g = (np.asarray(a).ravel() for a in nlp.functions["nlp_grad_f"](v, p))
    eps = 1e-6
    for i in (0, 1, 7):
        e = np.zeros_like(v)
        e[i] = eps
        fd = (float(nlp.functions["nlp_f"](v + e, p)) - float(nlp.functions["nlp_f"](v - e, p))) / (2 * eps)
        assert g[i] == pytest.approx(fd, rel=1e-5, abs=1e-3)


def test_sqp_eval_returns_the_qp_data_in_its_scaled_variables(problem):
    """sqp_eval renders the SQP's QP in x = D^-1 d (D: dW_bl_max for the moves, the target span for the
    targets): the gradient D grad, the Gauss-Newton Hessian D H D bordered by the slack's zero row and
    column, each constraint's Jacobian row scaled by D and its unit of violation (docs/solver.md)."""
    from pcs.design.nlp import g_scale

    nlp = build_nlp(problem)
    fn = nlp.functions
    p = pack_params(problem, MEAS, PREVIEW)
    v = np.tile([0.004, 6.0], problem.N)
    cal = problem.calibration()
    d = np.tile([cal["dW_bl_max_kgps"], cal["T_targ_max_C"] - cal["T_targ_min_C"]], problem.N)
    f, grad_qp, h_qp, g, jac_qp_t = (np.asarray(a) for a in fn["sqp_eval"](v, p))
    f_ref, grad = (np.asarray(a).ravel() for a in fn["nlp_grad_f"](v, p))
    g_ref, jac = (np.asarray(a) for a in fn["nlp_jac_g"](v, p))
    assert f.item() == pytest.approx(f_ref.item(), rel=1e-12)
    np.testing.assert_allclose(grad_qp.ravel(), d * grad, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(g.ravel(), g_ref.ravel(), rtol=1e-12)
    unit = np.asarray(g_scale(problem, jac.shape[0]))
    np.testing.assert_allclose(jac_qp_t.T, jac / unit[:, None] * d[None, :], rtol=1e-12, atol=1e-12)
    nv = problem.nv
    assert h_qp.shape == (nv + 1, nv + 1)
    assert not h_qp[nv].any() and not h_qp[:, nv].any()
    h = h_qp[:nv, :nv]
    np.testing.assert_allclose(h, h.T, rtol=1e-12, atol=1e-12 * np.abs(h).max())
    assert np.linalg.eigvalsh(h).min() > 0
    _, h_tail = (np.asarray(a) for a in fn["sqp_tail"](v, p))  # the unscaled Gauss-Newton block of the last stage
    np.testing.assert_allclose(h[nv - 2:, nv - 2:], d[nv - 2:, None] * h_tail * d[None, nv - 2:], rtol=1e-10)
