"""The compiled Ipopt backend against the Python reference, and its contract."""

import math

import numpy as np
import pytest

from pcs.bindings import Controller
from pcs.design.status import STATUS_BY_NAME
from pcs.errors import BackendError

MEAS = {"T_evap_C": 5.0, "W_bl_kgps": 0.1, "T_cab_C": 30.0, "T_amb_C": 35.0, "COP": 2.0}
PREVIEW = {"P_targ_W": [2000.0] * 11, "beta": [1.0] * 11, "T_evap_max_C": [10.0] * 11}


@pytest.fixture(scope="module")
def pair(built_lib, problem):
    with Controller("ipopt", problem) as c, Controller("casadi", problem) as r:
        yield c, r


def assert_command_in_bounds(res, calib, w_meas=None):
    assert math.isfinite(res.dW_bl_kgps) and math.isfinite(res.T_evap_targ_C)
    assert abs(res.dW_bl_kgps) <= calib["dW_bl_max_kgps"] + 1e-12
    assert calib["T_targ_min_C"] <= res.T_evap_targ_C <= calib["T_targ_max_C"]
    if w_meas is not None:
        assert calib["W_bl_min_kgps"] - 1e-9 <= w_meas + res.dW_bl_kgps <= calib["W_bl_max_kgps"] + 1e-9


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
        worst_cost = max(worst_cost, abs(a.cost_W - b.cost_W) / abs(b.cost_W))
        worst_dacp = max(worst_dacp, np.abs(a.DACP_pred_W - b.DACP_pred_W).max())
        assert_command_in_bounds(a, calib, meas["W_bl_kgps"])
        # every predicted state inside its bounds
        assert a.T_evap_pred_C[1:].min() >= calib["T_evap_min_C"] - 1e-6
        assert a.T_evap_pred_C[1:].max() <= preview["T_evap_max_C"][1] + 1e-6
        assert a.W_bl_pred_kgps[1:].min() >= calib["W_bl_min_kgps"] - 1e-6
        assert a.W_bl_pred_kgps[1:].max() <= calib["W_bl_max_kgps"] + 1e-6
        assert np.all(np.abs(a.dW_plan_kgps) <= calib["dW_bl_max_kgps"] + 1e-9)
    assert worst_cost <= 1e-6, worst_cost
    assert worst_dacp <= 0.1, worst_dacp


def test_warm_started_sequence_matches_reference(pair):
    c, r = pair
    c.reset()
    r.reset()
    for k in range(10):
        pv = dict(PREVIEW, P_targ_W=[2000.0 if k + i < 5 else 1600.0 for i in range(11)])
        a, b = c.step(MEAS, pv), r.step(MEAS, pv)
        assert a.cost_W == pytest.approx(b.cost_W, rel=1e-6)
        np.testing.assert_allclose(a.DACP_pred_W, b.DACP_pred_W, atol=0.1)


@pytest.mark.parametrize("field", ["T_evap_C", "W_bl_kgps", "T_cab_C", "T_amb_C", "COP"])
@pytest.mark.parametrize("value", [float("nan"), float("inf"), -float("inf"), 1e300, -1e300])
def test_bad_measurement_gives_status_and_safe_command(pair, field, value):
    c, _ = pair
    res = c.step(dict(MEAS, **{field: value}), PREVIEW)
    assert res.status == STATUS_BY_NAME["BAD_MEASUREMENT"]
    assert_command_in_bounds(res, c.calib, MEAS["W_bl_kgps"] if field != "W_bl_kgps" else None)
    assert all(math.isfinite(x) for x in np.concatenate([res.dW_plan_kgps, res.T_evap_targ_plan_C, res.DACP_pred_W]))
    # the next valid call solves normally
    assert c.step(MEAS, PREVIEW).status == 0


@pytest.mark.parametrize("field", ["P_targ_W", "beta", "T_evap_max_C"])
def test_bad_preview_gives_status_and_safe_command(pair, field):
    c, _ = pair
    bad = list(PREVIEW[field])
    bad[3] = float("nan")
    res = c.step(MEAS, dict(PREVIEW, **{field: bad}))
    assert res.status == STATUS_BY_NAME["BAD_PREVIEW"]
    assert_command_in_bounds(res, c.calib, MEAS["W_bl_kgps"])
    assert c.step(MEAS, PREVIEW).status == 0


def test_upper_bound_below_lower_bound_is_a_bad_preview(pair):
    c, _ = pair
    res = c.step(MEAS, dict(PREVIEW, T_evap_max_C=[-1.0] * 11))
    assert res.status == STATUS_BY_NAME["BAD_PREVIEW"]


def test_infeasible_case_falls_back_within_bounds(pair):
    c, _ = pair
    c.step(MEAS, PREVIEW)
    # T_evap far above its bound: no input can bring it under T̄ in one step
    res = c.step(dict(MEAS, T_evap_C=40.0), dict(PREVIEW, T_evap_max_C=[1.0] * 11))
    assert res.status in (STATUS_BY_NAME["SOLVER_FAILED"], STATUS_BY_NAME["MAX_ITER"])
    assert_command_in_bounds(res, c.calib, MEAS["W_bl_kgps"])
    assert c.step(MEAS, PREVIEW).status == 0


def test_measured_flow_outside_bounds_is_driven_back(pair):
    c, _ = pair
    res = c.step(dict(MEAS, W_bl_kgps=0.3), PREVIEW)
    assert res.dW_bl_kgps == pytest.approx(-c.calib["dW_bl_max_kgps"])


def test_preview_of_wrong_length_is_a_clear_status(pair):
    c, _ = pair
    res = c.step(MEAS, dict(PREVIEW, beta=[1.0] * 10))
    assert res.status == STATUS_BY_NAME["BAD_PREVIEW"]
    assert "preview field 'beta': expected 11 values" in res.message
    with pytest.raises(ValueError, match="missing field 'COP'"):
        c.step({k: v for k, v in MEAS.items() if k != "COP"}, PREVIEW)


def test_inconsistent_calibration_is_rejected(built_lib, problem):
    """The bindings name the field; the C's pcs_init applies the same rules."""
    from pcs.bindings.controller import init_workspace, library_path, load_ffi

    with pytest.raises(ValueError, match="calibration field 'W_bl_min_kgps' = 0.2"):
        Controller("ipopt", problem, {"W_bl_min_kgps": 0.2})
    with pytest.raises(ValueError, match="calibration field 'c_p_J_kgK' = 0.0: must be > 0"):
        Controller("casadi", problem, {"c_p_J_kgK": 0.0})
    with pytest.raises(ValueError, match="calibration field 'T_targ_mn': unknown"):
        Controller("sqp", problem, {"T_targ_mn": 5.0})
    with pytest.raises(ValueError, match="calibration field 'gamma': expected 7 values, got 6"):
        Controller("sqp", problem, {"gamma": [0.1] * 6})
    ffi = load_ffi()
    lib = ffi.dlopen(str(library_path("sqp")))
    ws, calib = ffi.new("pcs_workspace *"), ffi.new("pcs_calibration *")
    for field, value in (("W_bl_min_kgps", 0.2), ("c_p_J_kgK", 0.0), ("T_targ_min_C", 0.0), ("alpha_W_kW2", float("nan"))):
        lib.pcs_default_calibration(calib)
        setattr(calib, field, value)
        assert init_workspace(ffi, lib, ws, calib, "sqp") == STATUS_BY_NAME["BAD_CALIBRATION"], field
    lib.pcs_default_calibration(calib)
    calib.gamma[2] = 1e4  # |gamma| <= 1e3: the model cannot overflow
    assert init_workspace(ffi, lib, ws, calib, "sqp") == STATUS_BY_NAME["BAD_CALIBRATION"]
    lib.pcs_default_calibration(calib)
    assert init_workspace(ffi, lib, ws, calib, "sqp") == 0
    lib.pcs_get_calibration(ws, calib)
    assert init_workspace(ffi, lib, ws, calib, "sqp") == 0  # re-init from its own calibration
    for bad, field in ((("W_bl_min_kgps", 0.2), "W_bl_min_kgps"), (("alpha_W_kW2", float("nan")), "alpha_W_kW2")):
        lib.pcs_default_calibration(calib)
        setattr(calib, *bad)
        assert ffi.string(lib.pcs_calibration_field_name(lib.pcs_check_calibration(calib))).decode() == field
    lib.pcs_free(ws)


def test_uninitialised_workspace_holds_safely(built_lib):
    from pcs.bindings.controller import library_path, load_ffi

    ffi = load_ffi()
    lib = ffi.dlopen(str(library_path("ipopt")))
    ws, m, pv, out = (ffi.new(t) for t in ("pcs_workspace *", "pcs_measurement *", "pcs_preview *", "pcs_output *"))
    m.W_bl_kgps = 0.1
    assert lib.pcs_step(ws, m, pv, out) == STATUS_BY_NAME["NOT_INITIALISED"]
    assert out.dW_bl_kgps == 0.0 and out.T_evap_targ_C == 10.0
    assert lib.pcs_step(ffi.NULL, m, pv, out) == STATUS_BY_NAME["NULL_ARGUMENT"]
    assert lib.pcs_step(ws, m, pv, ffi.NULL) == STATUS_BY_NAME["NULL_ARGUMENT"]
    assert ffi.string(lib.pcs_status_message(99)) == b"unknown status"


def test_controllers_coexist(built_lib, problem):
    """Two workspaces with different calibrations do not share state."""
    with Controller("ipopt", problem) as a, Controller("ipopt", problem, {"T_targ_max_C": 6.0}) as b:
        ra = a.step(MEAS, PREVIEW)
        rb = b.step(MEAS, PREVIEW)
        ra2 = a.step(MEAS, PREVIEW)
        assert rb.T_evap_targ_C <= 6.0 and rb.T_evap_targ_plan_C.max() <= 6.0
        assert ra.status == rb.status == ra2.status == 0
        assert a.stats()["n_steps"] == 2 and b.stats()["n_steps"] == 1


def test_unknown_backend():
    with pytest.raises(BackendError, match="unknown backend 'nope'"):
        Controller("nope")


def test_a_library_built_from_other_headers_is_refused(built_lib, problem, monkeypatch):
    """The library's own pcs_problem_digest() is checked against PCS_DIGEST of c_generated/include."""
    import pcs.bindings.controller as bc
    from pcs.errors import BuildError

    assert Controller("sqp", problem).lib.PCS_NP == 10  # the real headers pass
    monkeypatch.setattr(bc, "header_digest", lambda include_dir=None: "0" * 64)
    with pytest.raises(BuildError, match="built from another problem"):
        Controller("sqp", problem)


def test_python_optimiser_errors_reach_the_caller(built_lib, problem, monkeypatch):
    """An exception in the callback becomes a failed solve (fallback) named in the message;
    an interrupt is raised again once the C step has finished."""
    from pcs.design.reference import ReferenceSolver

    with Controller("casadi", problem) as c:
        assert c.step(MEAS, PREVIEW).status == 0

        def boom(self, *args, **kw):
            raise RuntimeError("nlpsol exploded")

        monkeypatch.setattr(ReferenceSolver, "solve_packed", boom)
        res = c.step(MEAS, PREVIEW)
        assert res.status == STATUS_BY_NAME["SOLVER_FAILED"] and res.fallback == 1
        assert "RuntimeError: nlpsol exploded" in res.message

        def interrupt(self, *args, **kw):
            raise KeyboardInterrupt

        monkeypatch.setattr(ReferenceSolver, "solve_packed", interrupt)
        with pytest.raises(KeyboardInterrupt):
            c.step(MEAS, PREVIEW)
        monkeypatch.undo()
        assert c.step(MEAS, PREVIEW).status == 0  # and the next step solves normally
