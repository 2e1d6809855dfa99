"""The ECU backend: fixed-iteration SQP with the dense QP, double and float.

Agreement with the Python Ipopt reference (issue acceptance): cost within
1e-4 relative, predicted DACP within 1 W and the first dW_bl within 1e-3 of
its range in >= 99 % of steps, on >= 1000 random feasible cases (cold
start) and along a >= 200-step closed loop (warm start), for the default K.
"""

import math
import subprocess

import numpy as np
import pytest

from pcs.eval.agreement import TOLERANCES, compare_cases, compare_closed_loop, random_feasible_cases, summarise
from pcs.bindings import Controller
from pcs.bindings.controller import library_path
from pcs.paths import build_dir
from pcs.design.status import STATUS_BY_NAME
from pcs.eval.simple_loop import run_simple_loop, tracking_report

MEAS = {"T_evap_C": 5.0, "W_bl_kgps": 0.1, "T_cab_C": 30.0, "T_amb_C": 35.0, "COP": 2.0}
PREVIEW = {"P_targ_W": [2000.0] * 11, "beta": [1.0] * 11, "T_evap_max_C": [10.0] * 11}


@pytest.fixture(scope="module")
def sqp(built_lib, problem):
    with Controller("sqp", problem) as c:
        yield c


def test_default_k_agrees_with_reference_on_1000_random_cases(sqp, problem):
    cases = random_feasible_cases(problem, 1000, seed=11)
    s = summarise(compare_cases(sqp, cases))
    assert s["n"] == 1000
    assert s["frac_within_all"] >= 0.99, s


def test_default_k_agrees_with_reference_along_closed_loop(sqp):
    s = summarise(compare_closed_loop(sqp, n_steps=240))
    assert s["n"] == 240
    assert s["frac_within_all"] >= 0.99, s


def test_more_iterations_agree_better(built_lib, problem):
    cases = random_feasible_cases(problem, 60, seed=5)
    frac = {}
    for k in (1, 4):
        with Controller("sqp", problem, {"sqp_iter": float(k)}) as c:
            frac[k] = summarise(compare_cases(c, cases))["frac_within_all"]
    assert frac[1] < 0.5 < 0.95 <= frac[4]


@pytest.mark.parametrize("backend", ["sqp", "sqp-float"])
def test_simplified_loop_tracks_and_holds_every_bound(built_lib, problem, backend):
    with Controller(backend, problem) as c:
        run = run_simple_loop(c, problem.gamma)
        rep = tracking_report(run, c.calib)
    assert rep["constraint_violations"] == 0
    assert rep["max_rel_err_after_settle"] < 0.01
    assert set(np.unique(run["status"])) <= {0, 1}  # fresh solutions (1: K reached first)


def _assert_in_bounds(res, calib, w=None):
    assert math.isfinite(res.dW_bl_kgps) and math.isfinite(res.T_evap_targ_C)
    assert abs(res.dW_bl_kgps) <= calib["dW_bl_max_kgps"] + 1e-7
    assert calib["T_targ_min_C"] - 1e-6 <= res.T_evap_targ_C <= calib["T_targ_max_C"] + 1e-6
    if w is not None:
        assert calib["W_bl_min_kgps"] - 1e-6 <= w + res.dW_bl_kgps <= calib["W_bl_max_kgps"] + 1e-6
    for arr in (res.dW_plan_kgps, res.T_evap_targ_plan_C, res.T_evap_pred_C, res.W_bl_pred_kgps, res.DACP_pred_W):
        assert np.all(np.isfinite(arr))
    assert np.all(np.abs(res.dW_plan_kgps) <= calib["dW_bl_max_kgps"] + 1e-7)
    assert np.all((res.T_evap_targ_plan_C >= calib["T_targ_min_C"] - 1e-6) & (res.T_evap_targ_plan_C <= calib["T_targ_max_C"] + 1e-6))


@pytest.mark.parametrize("backend", ["sqp", "sqp-float"])
def test_every_output_respects_every_actuator_bound(built_lib, problem, backend):
    rng = np.random.default_rng(7)
    specials = [float("nan"), float("inf"), -float("inf"), 1e300, -1e300, 5e-324, 0.0]
    with Controller(backend, problem) as c:
        for meas, preview in random_feasible_cases(problem, 150, seed=9):
            res = c.step(meas, preview)
            assert res.status in (0, 1)
            _assert_in_bounds(res, c.calib, meas["W_bl_kgps"])
        for _ in range(300):  # adversarial: wide ranges, specials
            meas = {k: float(rng.choice(specials)) if rng.random() < 0.2 else float(rng.uniform(-100, 100))
                    for k in MEAS}
            meas["W_bl_kgps"] = float(rng.uniform(-0.2, 0.4)) if rng.random() < 0.7 else meas["W_bl_kgps"]
            preview = {k: [float(rng.choice(specials)) if rng.random() < 0.05 else float(rng.uniform(-50, 5000))
                           for _ in range(11)] for k in PREVIEW}
            res = c.step(meas, preview)
            w_ok = math.isfinite(meas["W_bl_kgps"]) and 0.0 <= meas["W_bl_kgps"] <= 0.5
            _assert_in_bounds(res, c.calib, meas["W_bl_kgps"] if w_ok and 0.0 <= meas["W_bl_kgps"] <= 0.2 else None)
        assert c.step(MEAS, PREVIEW).status in (0, 1)  # and it recovers


def test_state_constraints_are_soft(sqp):
    """T_evap far above its bound: Ipopt finds the problem infeasible; the SQP's
    slack keeps every QP feasible, and the actuator bounds stay hard."""
    sqp.reset()
    res = sqp.step(dict(MEAS, T_evap_C=40.0), dict(PREVIEW, T_evap_max_C=[1.0] * 11))
    assert res.status == STATUS_BY_NAME["ACCEPTABLE"]  # a fresh solution with a softened state bound
    assert res.T_evap_targ_C == pytest.approx(2.0)  # coldest target: pull the coil down
    _assert_in_bounds(res, sqp.calib, MEAS["W_bl_kgps"])
    assert sqp.step(MEAS, PREVIEW).status in (0, 1)


def test_c_replay_matches_reference(built_lib, problem, tmp_path):
    """Python writes the reference run; the C replay driver checks against it."""
    from pcs.eval.replay import record_loop, write_replay

    with Controller("casadi", problem) as ref:
        rows = record_loop(ref, 60)
    path = tmp_path / "golden.txt"
    write_replay(rows, path)
    exe = build_dir() / "tests" / "c" / "pcs_sqp_replay"
    proc = subprocess.run([str(exe), str(path)], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert len(proc.stdout.splitlines()) == 60


def test_instruction_counts_are_deterministic(built_lib, problem, tmp_path):
    from pcs.eval.replay import callgrind_per_step, record_loop, write_replay

    with Controller("casadi", problem) as ref:
        rows = record_loop(ref, 8)
    path = tmp_path / "r.txt"
    write_replay(rows, path, with_expected=False)
    a = callgrind_per_step("sqp", path)
    b = callgrind_per_step("sqp", path)
    assert len(a) == 8 and np.all(a > 1000)
    np.testing.assert_array_equal(a, b)


def test_tolerances_are_the_issue_s():
    assert TOLERANCES == {"cost_rel": 1e-4, "dacp_W": 1.0, "dw_frac": 1e-3}


@pytest.mark.parametrize("backend", ["sqp", "sqp-float"])
def test_zero_move_penalties_still_solve(built_lib, problem, backend):
    """The paper's problem exactly (rho = 0): the Levenberg term keeps each QP convex."""
    with Controller(backend, problem, {"rho_dW_W": 0.0, "rho_dT_W": 0.0}) as c:
        for _ in range(4):
            res = c.step(MEAS, PREVIEW)
            assert res.status in (0, 1)
        np.testing.assert_allclose(res.DACP_pred_W[2:], 2000.0 - 2.5, atol=1.0)


@pytest.mark.parametrize("backend", ["sqp", "ipopt"])
def test_null_argument_hold_respects_the_workspace_calibration(built_lib, problem, backend):
    calib = {"T_targ_min_C": 2.0, "T_targ_max_C": 6.0, "dW_bl_max_kgps": 0.01, "W_bl_min_kgps": 0.08}
    with Controller(backend, problem, calib) as c:
        m = c.ffi.new("pcs_measurement *")
        m.W_bl_kgps = 0.02
        out = c.ffi.new("pcs_output *")
        assert c.lib.pcs_step(c.ws, m, c.ffi.NULL, out) == STATUS_BY_NAME["NULL_ARGUMENT"]
        assert out.T_evap_targ_C == 6.0 and abs(out.dW_bl_kgps) <= 0.01 + 1e-12


def test_numeric_strings_are_bad_inputs(sqp):
    assert sqp.step(dict(MEAS, T_cab_C="30"), PREVIEW).status == STATUS_BY_NAME["BAD_MEASUREMENT"]
    res = sqp.step(MEAS, dict(PREVIEW, beta=["1"] * 11))
    assert res.status == STATUS_BY_NAME["BAD_PREVIEW"] and "not a sequence of numbers" in res.message


def test_sqp_float_does_not_fail_where_double_solves_on_random_in_range_cold_steps(built_lib, problem):
    """Issue 14, item 6: on cold steps drawn over every input's whole range, the float library used to
    report SOLVER_FAILED on ~20 % (its QP took true steps along a new constraint, |J2' n|^2 of 1e-7..1e-6,
    for dependent ones).  Now it fails on none, and falls back (the QP change cap, MAX_ITER) no more often
    than the double library; where both solve they agree within dW 1e-4 x range and DACP 1 W."""
    from pcs.design.status import STATUS_BY_NAME
    from pcs.eval.agreement import random_in_range_cases

    cases = random_in_range_cases(problem, 300, seed=21)
    out = {}
    for backend in ("sqp", "sqp-float"):
        with Controller(backend, problem) as c:
            rows = []
            for meas, preview in cases:
                c.reset()
                rows.append(c.step(meas, preview))
            out[backend] = rows
    st = {b: np.array([r.status for r in rows]) for b, rows in out.items()}
    assert np.sum(st["sqp-float"] == STATUS_BY_NAME["SOLVER_FAILED"]) == 0
    fb = {b: float(np.mean(s > STATUS_BY_NAME["ACCEPTABLE"])) for b, s in st.items()}
    assert fb["sqp-float"] <= fb["sqp"] + 0.01 and fb["sqp-float"] <= 0.03, fb
    both = (st["sqp"] <= 1) & (st["sqp-float"] <= 1)
    dw = np.abs([a.dW_bl_kgps - b.dW_bl_kgps for a, b in zip(out["sqp"], out["sqp-float"])])[both]
    dacp = np.abs([a.DACP_pred_W[1] - b.DACP_pred_W[1] for a, b in zip(out["sqp"], out["sqp-float"])])[both]
    assert np.mean((dw <= 1e-4 * 2 * problem.calibration()["dW_bl_max_kgps"]) & (dacp <= 1.0)) >= 0.99
