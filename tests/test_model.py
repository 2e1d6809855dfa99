"""eq. (0)-(4): the same lines on numpy and CasADi, and their physics."""

import casadi as ca
import numpy as np
import pytest

from pcs.design import model
from pcs.design.presets import PAPER_GAMMA


def test_numpy_and_casadi_agree():
    x = ca.SX.sym("x", 5)
    sym = model.t_evap_next(PAPER_GAMMA, x[0], x[1], x[2], x[3], x[4])
    f = ca.Function("f", [x], [sym])
    vals = [5.0, 0.1, 0.02, 3.0, 35.0]
    assert float(f(vals)) == pytest.approx(model.t_evap_next(PAPER_GAMMA, *vals), rel=1e-15)


def test_equation_1_by_hand():
    g = PAPER_GAMMA
    t, w, dw, tt, ta = 5.0, 0.1, 0.02, 3.0, 35.0
    expect = t + g[0] * (t - tt) + g[1] * (t - ta) * w + g[2] * (t - ta) * dw + g[3]
    assert model.t_evap_next(g, t, w, dw, tt, ta) == pytest.approx(expect)
    assert model.w_bl_next(w, dw) == pytest.approx(0.12)


def test_dacp_and_compressor_power():
    g = PAPER_GAMMA
    t_dis = g[4] * 5.0 + g[5] * 30.0 + g[6]
    assert model.t_discharge(g, 5.0, 30.0) == pytest.approx(t_dis)
    p = model.dacp(g, 5.0, 0.1, 30.0)
    assert p == pytest.approx(1008.0 * (30.0 - t_dis) * 0.1)
    assert model.p_comp(p, 2.0) == pytest.approx(p / 2.0)


def test_more_air_at_fixed_target_warms_the_coil():
    # gamma2 < 0 and T_evap < T_amb: more air flow raises T_evap(k+1)
    lo = model.t_evap_next(PAPER_GAMMA, 5.0, 0.06, 0.0, 3.0, 35.0)
    hi = model.t_evap_next(PAPER_GAMMA, 5.0, 0.14, 0.0, 3.0, 35.0)
    assert hi > lo


def test_regressors_reproduce_the_model():
    g = np.array(PAPER_GAMMA)
    t, w, dw, tt, ta, tc = 4.0, 0.09, -0.01, 6.0, 33.0, 28.0
    phi = np.array(model.regressors_dtevap(t, w, dw, tt, ta))
    assert phi @ g[:4] == pytest.approx(model.t_evap_next(g, t, w, dw, tt, ta) - t)
    phi = np.array(model.regressors_tdischarge(t, tc))
    assert phi @ g[4:] == pytest.approx(model.t_discharge(g, t, tc))


def test_simulate_rolls_forward():
    te, wb = model.simulate(PAPER_GAMMA, 5.0, 0.1, [0.01, 0.01], [4.0, 4.0], 35.0)
    assert len(te) == 3 and wb[-1] == pytest.approx(0.12)
    assert te[1] == pytest.approx(model.t_evap_next(PAPER_GAMMA, 5.0, 0.1, 0.01, 4.0, 35.0))
