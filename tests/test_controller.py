"""The compiled Ipopt backend against the Python reference, and its contract."""

import math

import numpy as np
import pytest

from pcs.bindings import Controller
from pcs.design.status import STATUS_BY_NAME
from pcs.errors import BackendError

MEAS = {"T_evap": 5.0, "W_bl": 0.1, "T_cab": 30.0, "T_amb": 35.0, "COP": 2.0}
PREVIEW = {"P_targ": [2000.0] * 11, "beta": [1.0] * 11, "T_evap_max": [10.0] * 11}


@pytest.fixture(scope="module")
def pair(built_lib, problem):
    with Controller("ipopt", problem) as c, Controller("casadi", problem) as r:
        yield c, r


def assert_command_in_bounds(res, calib, w_meas=None):
    assert math.isfinite(res.dW_bl) and math.isfinite(res.T_evap_targ)
    assert abs(res.dW_bl) <= calib["dW_bl_max"] + 1e-12
    assert calib["T_targ_min"] <= res.T_evap_targ <= calib["T_targ_max"]
    if w_meas is not None:
        assert calib["W_bl_min"] - 1e-9 <= w_meas + res.dW_bl <= calib["W_bl_max"] + 1e-9


def test_compiled_matches_reference_on_random_feasible_cases(pair, feasible_cases):
    c, r = pair
    calib = c.calib
    assert len(feasible_cases) >= 200
    worst_cost, worst_dacp = 0.0, 0.0
    for meas, preview in feasible_cases:
        c.reset()
        r.reset()
        a, b = c.step(meas, preview), r.step(meas, preview)
        assert a.status == 0 and b.status == 0
        worst_cost = max(worst_cost, abs(a.cost - b.cost) / abs(b.cost))
        worst_dacp = max(worst_dacp, np.abs(a.DACP_pred - b.DACP_pred).max())
        assert_command_in_bounds(a, calib, meas["W_bl"])
        # every predicted state inside its bounds
        assert a.T_evap_pred[1:].min() >= calib["T_evap_min"] - 1e-6
        assert a.T_evap_pred[1:].max() <= preview["T_evap_max"][1] + 1e-6
        assert a.W_bl_pred[1:].min() >= calib["W_bl_min"] - 1e-6
        assert a.W_bl_pred[1:].max() <= calib["W_bl_max"] + 1e-6
        assert np.all(np.abs(a.dW_plan) <= calib["dW_bl_max"] + 1e-9)
    assert worst_cost <= 1e-6, worst_cost
    assert worst_dacp <= 0.1, worst_dacp


def test_warm_started_sequence_matches_reference(pair):
    c, r = pair
    c.reset()
    r.reset()
    for k in range(10):
        pv = dict(PREVIEW, P_targ=[2000.0 if k + i < 5 else 1600.0 for i in range(11)])
        a, b = c.step(MEAS, pv), r.step(MEAS, pv)
        assert a.cost == pytest.approx(b.cost, rel=1e-6)
        np.testing.assert_allclose(a.DACP_pred, b.DACP_pred, atol=0.1)


@pytest.mark.parametrize("field", ["T_evap", "W_bl", "T_cab", "T_amb", "COP"])
@pytest.mark.parametrize("value", [float("nan"), float("inf"), -float("inf"), 1e300, -1e300])
def test_bad_measurement_gives_status_and_safe_command(pair, field, value):
    c, _ = pair
    res = c.step(dict(MEAS, **{field: value}), PREVIEW)
    assert res.status == STATUS_BY_NAME["BAD_MEASUREMENT"]
    assert_command_in_bounds(res, c.calib, MEAS["W_bl"] if field != "W_bl" else None)
    assert all(math.isfinite(x) for x in np.concatenate([res.dW_plan, res.T_evap_targ_plan, res.DACP_pred]))
    # the next valid call solves normally
    assert c.step(MEAS, PREVIEW).status == 0


@pytest.mark.parametrize("field", ["P_targ", "beta", "T_evap_max"])
def test_bad_preview_gives_status_and_safe_command(pair, field):
    c, _ = pair
    bad = list(PREVIEW[field])
    bad[3] = float("nan")
    res = c.step(MEAS, dict(PREVIEW, **{field: bad}))
    assert res.status == STATUS_BY_NAME["BAD_PREVIEW"]
    assert_command_in_bounds(res, c.calib, MEAS["W_bl"])
    assert c.step(MEAS, PREVIEW).status == 0


def test_upper_bound_below_lower_bound_is_a_bad_preview(pair):
    c, _ = pair
    res = c.step(MEAS, dict(PREVIEW, T_evap_max=[-1.0] * 11))
    assert res.status == STATUS_BY_NAME["BAD_PREVIEW"]


def test_infeasible_case_falls_back_within_bounds(pair):
    c, _ = pair
    c.step(MEAS, PREVIEW)
    # T_evap far above its bound: no input can bring it under T̄ in one step
    res = c.step(dict(MEAS, T_evap=40.0), dict(PREVIEW, T_evap_max=[1.0] * 11))
    assert res.status in (STATUS_BY_NAME["SOLVER_FAILED"], STATUS_BY_NAME["MAX_ITER"])
    assert_command_in_bounds(res, c.calib, MEAS["W_bl"])
    assert c.step(MEAS, PREVIEW).status == 0


def test_measured_flow_outside_bounds_is_driven_back(pair):
    c, _ = pair
    res = c.step(dict(MEAS, W_bl=0.3), PREVIEW)
    assert res.dW_bl == pytest.approx(-c.calib["dW_bl_max"])


def test_preview_of_wrong_length_is_a_clear_status(pair):
    c, _ = pair
    res = c.step(MEAS, dict(PREVIEW, beta=[1.0] * 10))
    assert res.status == STATUS_BY_NAME["BAD_PREVIEW"]
    assert "preview field 'beta': expected 11 values" in res.message
    with pytest.raises(ValueError, match="missing field 'COP'"):
        c.step({k: v for k, v in MEAS.items() if k != "COP"}, PREVIEW)


def test_inconsistent_calibration_is_rejected(built_lib, problem):
    """The bindings name the field; the C's pcs_init applies the same rules."""
    from pcs.bindings.controller import library_path, load_ffi

    with pytest.raises(ValueError, match="calibration field 'W_bl_min' = 0.2"):
        Controller("ipopt", problem, {"W_bl_min": 0.2})
    with pytest.raises(ValueError, match="calibration field 'c_p' = 0.0: must be > 0"):
        Controller("casadi", problem, {"c_p": 0.0})
    with pytest.raises(ValueError, match="calibration field 'T_targ_mn': unknown"):
        Controller("sqp", problem, {"T_targ_mn": 5.0})
    with pytest.raises(ValueError, match="calibration field 'gamma': expected 7 values, got 6"):
        Controller("sqp", problem, {"gamma": [0.1] * 6})
    ffi = load_ffi()
    lib = ffi.dlopen(str(library_path("sqp")))
    ws, calib = ffi.new("pcs_workspace *"), ffi.new("pcs_calibration *")
    for field, value in (("W_bl_min", 0.2), ("c_p", 0.0), ("T_targ_min", 0.0), ("alpha", float("nan"))):
        lib.pcs_default_calibration(calib)
        setattr(calib, field, value)
        assert lib.pcs_init(ws, calib) == STATUS_BY_NAME["BAD_CALIBRATION"], field
    lib.pcs_default_calibration(calib)
    calib.gamma[2] = 1e4  # |gamma| <= 1e3: the model cannot overflow
    assert lib.pcs_init(ws, calib) == STATUS_BY_NAME["BAD_CALIBRATION"]
    lib.pcs_default_calibration(calib)
    assert lib.pcs_init(ws, calib) == 0
    assert lib.pcs_init(ws, ffi.addressof(ws, "calib")) == 0  # re-init from its own calibration
    lib.pcs_free(ws)


def test_uninitialised_workspace_holds_safely(built_lib):
    from pcs.bindings.controller import library_path, load_ffi

    ffi = load_ffi()
    lib = ffi.dlopen(str(library_path("ipopt")))
    ws, m, pv, out = (ffi.new(t) for t in ("pcs_workspace *", "pcs_measurement *", "pcs_preview *", "pcs_output *"))
    m.W_bl = 0.1
    assert lib.pcs_step(ws, m, pv, out) == STATUS_BY_NAME["NOT_INITIALISED"]
    assert out.dW_bl == 0.0 and out.T_evap_targ == 10.0
    assert lib.pcs_step(ffi.NULL, m, pv, out) == STATUS_BY_NAME["NULL_ARGUMENT"]
    assert lib.pcs_step(ws, m, pv, ffi.NULL) == STATUS_BY_NAME["NULL_ARGUMENT"]
    assert ffi.string(lib.pcs_status_message(99)) == b"unknown status"


def test_controllers_coexist(built_lib, problem):
    """Two workspaces with different calibrations do not share state."""
    with Controller("ipopt", problem) as a, Controller("ipopt", problem, {"T_targ_max": 6.0}) as b:
        ra = a.step(MEAS, PREVIEW)
        rb = b.step(MEAS, PREVIEW)
        ra2 = a.step(MEAS, PREVIEW)
        assert rb.T_evap_targ <= 6.0 and rb.T_evap_targ_plan.max() <= 6.0
        assert ra.status == rb.status == ra2.status == 0
        assert a.stats()["n_steps"] == 2 and b.stats()["n_steps"] == 1


def test_unknown_backend():
    with pytest.raises(BackendError, match="unknown backend 'nope'"):
        Controller("nope")
