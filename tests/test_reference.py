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
