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


# -- the step in two phases (pcs_prepare / pcs_feedback) and pcs_warm_up: the API's contract --------------

FALLBACK_PLAN = 1


@pytest.mark.parametrize("backend", ["sqp", "sqp-float", "ipopt"])
def test_prepare_says_what_it_prepared_and_feedback_always_answers(built_lib, problem, backend):
    """pcs_prepare's status: NOT_PREPARED with nothing to predict from (after init) or with a backend
    that does not split (ipopt), OK once a step has run (sqp); pcs_feedback then returns a fresh
    solution either way, within the bounds."""
    with Controller(backend, problem) as c:
        assert c.prepare(PREVIEW) == "NOT_PREPARED"  # no earlier measurement
        first = c.feedback(MEAS)
        assert first.status == STATUS_BY_NAME["OK"] and first.fallback == 0
        assert_command_in_bounds(first, c.calib, MEAS["W_bl_kgps"])
        meas = dict(MEAS, W_bl_kgps=MEAS["W_bl_kgps"] + first.dW_bl_kgps, T_evap_C=float(first.T_evap_pred_C[1]))
        assert c.prepare(PREVIEW) == ("NOT_PREPARED" if backend == "ipopt" else "OK")
        second = c.feedback(meas)
        assert second.status <= STATUS_BY_NAME["ACCEPTABLE"] and second.fallback == 0
        assert_command_in_bounds(second, c.calib, meas["W_bl_kgps"])
        assert c.stats()["n_steps"] == 2


@pytest.mark.parametrize("backend", ["sqp", "ipopt"])
def test_feedback_without_prepare_falls_back_and_says_so(built_lib, problem, backend):
    """A preparation serves one step: pcs_feedback without a pcs_prepare since the last step returns
    NOT_PREPARED with the fallback chain's command (the shifted plan), and the next prepared step solves."""
    with Controller(backend, problem) as c:
        c.step(MEAS, PREVIEW)
        res = c.feedback(MEAS)
        assert res.status == STATUS_BY_NAME["NOT_PREPARED"] and res.fallback == FALLBACK_PLAN
        assert "pcs_prepare" in res.message
        assert_command_in_bounds(res, c.calib, MEAS["W_bl_kgps"])
        assert c.prepare(PREVIEW) == "NOT_PREPARED"  # the unprepared step made no prediction to start from
        assert c.feedback(MEAS).fallback == 0  # the whole step
        assert c.prepare(PREVIEW) == ("NOT_PREPARED" if backend == "ipopt" else "OK")
        assert c.feedback(MEAS).fallback == 0
        res = c.feedback(MEAS)  # the preparation was used up
        assert res.status == STATUS_BY_NAME["NOT_PREPARED"] and res.fallback == FALLBACK_PLAN


def test_a_bad_preview_given_to_prepare_is_reported_by_both_phases(built_lib, problem):
    with Controller("sqp", problem) as c:
        c.step(MEAS, PREVIEW)
        bad = dict(PREVIEW, beta=[1.0] * 10 + [float("nan")])
        assert c.prepare(bad) == "BAD_PREVIEW"
        res = c.feedback(MEAS)
        assert res.status == STATUS_BY_NAME["BAD_PREVIEW"] and res.fallback == FALLBACK_PLAN
        assert_command_in_bounds(res, c.calib, MEAS["W_bl_kgps"])


def test_a_bad_measurement_after_prepare_falls_back_and_the_next_prepare_has_nothing_to_predict_from(built_lib,
                                                                                                    problem):
    with Controller("sqp", problem) as c:
        c.step(MEAS, PREVIEW)
        assert c.prepare(PREVIEW) == "OK"
        res = c.feedback(dict(MEAS, T_evap_C=float("nan")))
        assert res.status == STATUS_BY_NAME["BAD_MEASUREMENT"] and res.fallback == FALLBACK_PLAN
        assert c.prepare(PREVIEW) == "NOT_PREPARED"
        assert c.feedback(MEAS).status == STATUS_BY_NAME["OK"]


def test_a_step_rejected_after_prepare_drops_the_preparation_too(built_lib, problem):
    """A pcs_step rejected for a NULL argument after pcs_prepare uses the preparation up like any step, and
    its active set with it (API 3.4.1): the next valid step gives the command of a controller that was never
    prepared."""
    with Controller("sqp", problem) as a, Controller("sqp", problem) as b:
        a.step(MEAS, PREVIEW)
        b.step(MEAS, PREVIEW)
        pv = dict(PREVIEW, P_targ_W=[1900.0] * 11)
        b.prepare(dict(PREVIEW, P_targ_W=[1000.0] * 11))  # another preview, then a rejected step
        assert b.lib.pcs_step(b.ws, b.meas, b.ffi.NULL, b.out) == STATUS_BY_NAME["NULL_ARGUMENT"]
        ra, rb = a.step(MEAS, pv), b.step(MEAS, pv)
        assert rb.status == ra.status == STATUS_BY_NAME["OK"]
        assert abs(ra.dW_bl_kgps - rb.dW_bl_kgps) <= 1e-9 and abs(ra.T_evap_targ_C - rb.T_evap_targ_C) <= 1e-9


def test_step_after_prepare_ignores_the_preparation(built_lib, problem):
    """pcs_step after pcs_prepare solves the whole step itself: the same command as without the
    preparation (the warm start it leaves differs, the optimum does not)."""
    with Controller("sqp", problem) as a, Controller("sqp", problem) as b:
        for k in range(3):
            pv = dict(PREVIEW, P_targ_W=[2000.0 - 100 * k] * 11)
            b.prepare(dict(PREVIEW, P_targ_W=[1000.0] * 11))  # another preview: ignored
            ra, rb = a.step(MEAS, pv), b.step(MEAS, pv)
            assert rb.fallback == 0
            assert abs(ra.dW_bl_kgps - rb.dW_bl_kgps) <= 1e-6 and abs(ra.T_evap_targ_C - rb.T_evap_targ_C) <= 1e-6
            assert abs(ra.DACP_pred_W[1] - rb.DACP_pred_W[1]) <= 1e-3


@pytest.mark.parametrize("backend", ["sqp", "sqp-float", "ipopt"])
def test_warm_up_solves_ahead_and_the_first_step_is_warm(built_lib, problem, backend):
    """pcs_warm_up solves the first step's problem before its deadline: no step is counted, no command
    is sent, and the first step starts from its plan (sqp: one SQP iteration confirms it), with the
    command of a cold first step within the agreement tolerances."""
    with Controller(backend, problem) as cold, Controller(backend, problem) as warm:
        assert warm.warm_up(MEAS, PREVIEW) in ("OK", "ACCEPTABLE")
        assert warm.stats()["n_steps"] == 0
        a, b = cold.step(MEAS, PREVIEW), warm.step(MEAS, PREVIEW)
        assert b.status <= STATUS_BY_NAME["ACCEPTABLE"] and b.fallback == 0
        rng = 2 * warm.calib["dW_bl_max_kgps"]
        assert abs(a.dW_bl_kgps - b.dW_bl_kgps) <= 1e-3 * rng and abs(a.DACP_pred_W[1] - b.DACP_pred_W[1]) <= 1.0
        if backend == "sqp":
            assert b.iterations < a.iterations and b.iterations <= 2, (a.iterations, b.iterations)


def test_warm_up_on_bad_inputs_leaves_a_reset_workspace(built_lib, problem):
    with Controller("sqp", problem) as c:
        c.step(MEAS, PREVIEW)
        assert c.warm_up(dict(MEAS, COP=float("inf")), PREVIEW) == "BAD_MEASUREMENT"
        assert c.warm_up(MEAS, dict(PREVIEW, beta=[-1.0] * 11)) == "BAD_PREVIEW"
        res = c.step(MEAS, PREVIEW)  # a cold step, as after pcs_reset
        with Controller("sqp", problem) as fresh:
            ref = fresh.step(MEAS, PREVIEW)
        assert res.iterations == ref.iterations and abs(res.dW_bl_kgps - ref.dW_bl_kgps) <= 1e-12


def test_the_economic_mode_does_not_split(built_lib, problem):
    """The economic mode's steps need the line search: pcs_prepare prepares nothing (NOT_PREPARED) and
    pcs_feedback solves the whole step, with pcs_step's command."""
    from pcs.hil.eco import eco_calibration

    calib = eco_calibration()
    with Controller("sqp", problem, calib) as a, Controller("sqp", problem, calib, split=True) as b:
        for _ in range(3):
            ra, rb = a.step(MEAS, PREVIEW), b.step(MEAS, PREVIEW)
            assert b.prepare(PREVIEW) == "NOT_PREPARED"
            assert rb.dW_bl_kgps == ra.dW_bl_kgps and rb.T_evap_targ_C == ra.T_evap_targ_C
            b.feedback(MEAS)
            a.step(MEAS, PREVIEW)
