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


@pytest.mark.parametrize("backend, tol", [("sqp", 1e-6), ("sqp-float", 1e-5)])
def test_simplified_loop_tracks_and_holds_every_bound(built_lib, problem, backend, tol):
    """Every state bound held to the QP's own accuracy: 1e-6 in double; in single precision the QP
    solves its rows to 1e-5 of a unit (QP_FEAS_TOL, pcs_qp.c), and the coil rides its 0 degC floor
    at -1.0e-6 K (measured since the scaled QP data come from the generated code, docs/solver.md)."""
    with Controller(backend, problem) as c:
        run = run_simple_loop(c, problem.gamma)
        rep = tracking_report(run, c.calib, tol=tol)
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
    # the next step starts from a plan made for a coil 35 K warmer: its first QP needs more than the call's
    # work bound (WORK_BOUND: the shifted plan, in bounds); the step after it solves
    statuses = [sqp.step(MEAS, PREVIEW).status for _ in range(3)]
    assert set(statuses) <= {0, 1, STATUS_BY_NAME["WORK_BOUND"]} and statuses[-1] in (0, 1), statuses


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
    for dependent ones).  Now it fails on none; it falls back for its own reasons (the QP change cap,
    MAX_ITER) on at most 1 % of them; the work bound's fallbacks (WORK_BOUND: the first QP from cold
    needs more changes than one call's units pay for, the same rule in both libraries) are no more
    frequent than the double library's; where both solve they agree within dW 1e-4 x range and DACP 1 W."""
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
    bound = STATUS_BY_NAME["WORK_BOUND"]
    fb = {b: float(np.mean((s > STATUS_BY_NAME["ACCEPTABLE"]) & (s != bound))) for b, s in st.items()}
    wb = {b: float(np.mean(s == bound)) for b, s in st.items()}
    assert fb["sqp-float"] <= fb["sqp"] + 0.01 and fb["sqp-float"] <= 0.01, fb  # issue 14, item 6: <= 1 %
    assert 0 < wb["sqp-float"] <= wb["sqp"] + 0.01 and wb["sqp"] < 0.3, wb
    both = (st["sqp"] <= 1) & (st["sqp-float"] <= 1)
    dw = np.abs([a.dW_bl_kgps - b.dW_bl_kgps for a, b in zip(out["sqp"], out["sqp-float"])])[both]
    dacp = np.abs([a.DACP_pred_W[1] - b.DACP_pred_W[1] for a, b in zip(out["sqp"], out["sqp-float"])])[both]
    assert np.mean((dw <= 1e-4 * 2 * problem.calibration()["dW_bl_max_kgps"]) & (dacp <= 1.0)) >= 0.99


def _paper_replay(tmp_path, ipopt_tol):
    """The solver issue's paper loop recorded from the reference solved to ``ipopt_tol``, as a replay file."""
    import dataclasses

    from pcs.design.problem import MpcProblem
    from pcs.eval.bench import record_reference
    from pcs.eval.replay import write_replay
    from pcs.eval.simple_loop import PaperScenario

    sc = PaperScenario()
    problem = dataclasses.replace(MpcProblem().with_calib(**sc.calib), ipopt_tol=ipopt_tol)
    path = tmp_path / f"paper-{ipopt_tol:g}.txt"
    write_replay(record_reference(sc.n_steps, problem, sc), path)
    return path


def test_paper_loop_agrees_with_a_converged_reference(built_lib, tmp_path):
    """Issue 11, the paper loop (250 steps, rho_dW 2.5e-6): every replayed step's first dW_bl within 1e-3
    of its range and DACP within 1 W of the Python Ipopt reference solved to 1e-10.  At Ipopt's 1e-8 the
    reference stops early along the cost's flat direction (its first dW_bl up to 3e-4 kg/s off, the SQP's
    cost lower in every step: docs/solver.md), so that tolerance cannot judge dW_bl on this problem."""
    path = _paper_replay(tmp_path, 1e-10)
    proc = subprocess.run([str(build_dir() / "tests" / "c" / "pcs_sqp_replay"), str(path)], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert len(proc.stdout.splitlines()) == 250


@pytest.mark.parametrize("loop, budget_warm, budget_median", [("paper", 80_000, 62_000), ("bench", 105_000, 62_000)])
def test_replayed_loops_stay_within_their_instruction_budgets(built_lib, tmp_path, loop, budget_warm, budget_median):
    """Issue 11, items 1 and 5: the per-step work along both loops, counted by callgrind (deterministic),
    stays within the budgets of docs/solver.md: measured 75,298 / 58,250 on the paper loop and 102,508 /
    57,997 on pcs bench's loop, worst warm step / median, with the compilers of Debian 12, since the QP's
    data come from the generated code and CasADi's helpers are inlined; the bench loop's worst warm step
    within the issue's target of 105,000, both under acados SQP-RTI + DAQP's 218,525 on the paper loop
    (the solver issue's figure), the cold first step (106,868 and 106,525) under 112,000."""
    import shutil

    from pcs.design.problem import MpcProblem
    from pcs.eval.bench import record_reference
    from pcs.eval.replay import callgrind_per_step, write_replay

    if not shutil.which("valgrind"):
        pytest.skip("valgrind not installed")
    if loop == "paper":
        path = _paper_replay(tmp_path, 1e-8)
    else:
        path = tmp_path / "bench.txt"
        write_replay(record_reference(240, MpcProblem()), path)
    counts = callgrind_per_step("sqp", path)
    assert counts.size in (240, 250)
    warm = counts[1:].max()
    assert warm <= budget_warm and np.median(counts) <= budget_median, (int(warm), float(np.median(counts)))
    assert counts[0] <= 112_000, int(counts[0])


def test_qp_warm_start_by_fixing_bounds_gives_the_qp_s_solution(built_lib):
    """The QP's warm start fixes the warm set's simple bounds and solves the smaller QP; the result is the
    QP's solution (checked against qpOASES, CasADi's conic interface) whether the warm set is the previous
    QP's active set, a wrong one (every lower bound: their multipliers are negative and they are freed),
    random ones (a few input bounds, the slack's and some of the active rows: a bound freed after a reduced
    pass is added to that pass's problem in place, its factorisation bordered, n_extended counts them) or
    empty (cold).  The reduced passes work in the thin basis (L^-1 N = Q R), the whole QP in the full one
    (J = L^-T, formed at its first change): both kinds of answer, with active-set changes, are among them."""
    import casadi as ca

    from pcs.eval.qp_compare import _load_qp, _qp_lib, collect_qps

    ctl, qps = collect_qps(60)
    ffi, lib = _qp_lib()
    n, m = lib.PCS_QP_N, lib.PCS_QP_M1
    S = ca.conic("S", "qpoases", {"h": ca.Sparsity.dense(n, n), "a": ca.Sparsity.dense(m, n)},
                 {"printLevel": "none", "error_on_fail": False})
    w = ffi.new("pcs_qp_workspace *")
    fixed_used, extended, bordered_answers, prev = 0, 0, 0, []
    thin_changes, full_changes = 0, 0
    rng = np.random.default_rng(3)
    for qp in qps:
        C = qp["C"].copy()
        for r, length in enumerate(qp["row_len"]):
            C[r, length:n - 1] = 0.0  # columns the solver never reads
        ref = S(h=qp["H"], g=qp["g"], a=C, lbx=np.where(qp["lb"] <= -1e19, -np.inf, qp["lb"]),
                ubx=np.where(qp["ub"] >= 1e19, np.inf, qp["ub"]), lba=np.where(qp["b"] <= -1e19, -np.inf, qp["b"]),
                uba=np.inf)
        x_ref = np.array(ref["x"]).ravel()
        rows = [p for p in qp["active"] if p >= 2 * n]
        inputs = [p for p in range(2 * n) if p % n != n - 1]    # the input bounds, lower and upper
        rand = [[int(p) for p in rng.choice(inputs, int(rng.integers(1, 6)), replace=False)] + [n - 1] + rows[:3]
                for _ in range(3)]
        for warm in (prev, list(range(n)), [], *rand):
            _load_qp(ffi, w, qp, warm)
            assert lib.pcs_qp_solve(w, lib.PCS_QP_MAX_ITER) == 0
            x = np.frombuffer(ffi.buffer(w.x, 8 * n), dtype=np.float64)
            assert np.abs(x - x_ref).max() <= 1e-6
            H_after = np.frombuffer(ffi.buffer(w.H, 8 * n * n), dtype=np.float64).reshape(n, n).T
            np.testing.assert_array_equal(H_after, qp["H"])  # the QP's data are not modified
            fixed_used += int(w.n_fixed > 0)
            extended += w.n_extended
            bordered_answers += int(w.n_extended > 0 and w.n_fixed > 0)   # a bordered reduced pass was the answer
            if w.n_fixed > 0:
                assert w.full == 0      # a reduced pass answered: the thin basis
                thin_changes += int(w.iterations > 0)
            elif not warm and w.iterations > 0:
                assert w.full == 1      # a cold whole QP that changed its active set: the full basis
                full_changes += 1
        prev = qp["active"]
    ctl.close()
    assert fixed_used >= 50  # the reduced QP was the one solved in most warm solves
    assert extended >= 100, extended   # and bordered in place after freeing bounds (measured: 267)
    assert bordered_answers >= 50, bordered_answers   # solves answered by a bordered pass (measured: 99)
    assert thin_changes >= 80 and full_changes >= 40, (thin_changes, full_changes)  # measured: 112, 61


# -- the step in two phases (issue 11 items 2 and 3) -------------------------------------------------------

@pytest.mark.parametrize("mode", ["split", "warm"])
def test_split_and_warm_up_agree_with_a_converged_reference_along_both_loops(built_lib, tmp_path, mode):
    """Every replayed step of the paper loop (reference solved to 1e-10) and of pcs bench's loop, run as
    pcs_prepare + pcs_feedback, or with pcs_warm_up before the first step: the first dW_bl within 1e-3
    of its range and DACP within 1 W of the reference (the replay driver's check, exit 0).  sqp-float on
    pcs bench's loop only: on the paper loop's flat direction (rho_dW 2.5e-6) single precision misses the
    dW_bl tolerance in pcs_step as well (108 of 250 steps)."""
    from pcs.design.problem import MpcProblem
    from pcs.eval.bench import record_reference
    from pcs.eval.replay import write_replay

    bench = tmp_path / "bench.txt"
    write_replay(record_reference(240, MpcProblem()), bench)
    for path, n, libs in ((_paper_replay(tmp_path, 1e-10), 250, ("pcs_sqp_replay",)),
                          (bench, 240, ("pcs_sqp_replay", "pcs_sqp_float_replay"))):
        for lib in libs:
            proc = subprocess.run([str(build_dir() / "tests" / "c" / lib), str(path), "-", mode], capture_output=True,
                                  text=True)
            assert proc.returncode == 0, (lib, path.name, proc.stderr[-2000:])
            rows = [line.split() for line in proc.stdout.splitlines()]
            assert len(rows) == n
            if mode == "split":  # really split: every step but the first (nothing to predict from) was prepared
                prepared = [int(r[8]) for r in rows]
                assert prepared[0] == STATUS_BY_NAME["NOT_PREPARED"] and set(prepared[1:]) == {STATUS_BY_NAME["OK"]}
            else:  # warmed up: the first step is a warm one (no more SQP iterations than the warm steps need)
                assert int(rows[0][2]) <= int(max(int(r[2]) for r in rows[1:])), rows[0]
            assert "pcs_warm_up returned" not in proc.stderr


@pytest.mark.parametrize("loop, feedback_max, first_after_warm_up", [("paper", 50_000, 60_000),
                                                                     ("bench", 50_000, 60_000)])
def test_feedback_and_the_warmed_up_first_step_stay_within_their_budgets(built_lib, tmp_path, loop, feedback_max,
                                                                         first_after_warm_up):
    """Issue 11 items 2 and 3, counted by callgrind (deterministic): pcs_feedback's worst warm step within
    the issue's 50,000 instructions on both loops, in both libraries (measured: paper loop 23,516, bench
    loop 33,948, float 39,785 at its step 50; the bench loop's was 61,258 before the feedback's QP solved
    its rows to 1e-6: docs/solver.md), and after pcs_warm_up the first step costs what a warm step costs
    (measured 46,061 against a cold first step's 141,818)."""
    import shutil

    from pcs.design.problem import MpcProblem
    from pcs.eval.bench import record_reference
    from pcs.eval.replay import callgrind_per_step, write_replay

    if not shutil.which("valgrind"):
        pytest.skip("valgrind not installed")
    if loop == "paper":
        path = _paper_replay(tmp_path, 1e-8)
    else:
        path = tmp_path / "bench.txt"
        write_replay(record_reference(240, MpcProblem()), path)
    fb = callgrind_per_step("sqp", path, mode="split", phase="feedback")
    assert fb[1:].max() <= feedback_max, int(fb[1:].max())
    fb_float = callgrind_per_step("sqp-float", path, mode="split", phase="feedback")
    assert fb_float[1:].max() <= feedback_max, int(fb_float[1:].max())
    step = callgrind_per_step("sqp", path)
    warm = callgrind_per_step("sqp", path, mode="warm")
    assert warm[0] <= first_after_warm_up and warm[0] < step[0] / 2, (int(warm[0]), int(step[0]))
    assert np.median(fb) < np.median(step) / 3


def test_feedback_corrects_the_prepared_solve_for_the_measurement(built_lib, problem):
    """The feedback phase's first-order correction: when the measurement differs from the prediction the
    preparation used (a coil 0.4 K warmer, 3 g/s more air, a cabin 1 K warmer), the split's command is
    within the agreement tolerances of pcs_step's, and much closer to it than the uncorrected prepared
    solve (the same split fed its own prediction)."""
    rng = 2 * problem.calibration()["dW_bl_max_kgps"]
    with Controller("sqp", problem) as full, Controller("sqp", problem, split=True) as split, \
            Controller("sqp", problem, split=True) as blind:
        meas = dict(MEAS)
        for k in range(6):
            pv = dict(PREVIEW, P_targ_W=[2000.0 + 50 * k] * 11)
            a, b, c = full.step(meas, pv), split.step(meas, pv), blind.step(meas, pv)
            # what the split controllers predict for the next step (the blind one is fed exactly that)
            predicted = dict(meas, T_evap_C=float(c.T_evap_pred_C[1]), W_bl_kgps=float(c.W_bl_pred_kgps[1]))
            meas = dict(predicted, T_evap_C=predicted["T_evap_C"] + 0.4, W_bl_kgps=predicted["W_bl_kgps"] + 0.003,
                        T_cab_C=meas["T_cab_C"] + 1.0)
        pv = dict(PREVIEW, P_targ_W=[2300.0] * 11)
        blind.prepare(pv)
        a, b, c = full.step(meas, pv), split.step(meas, pv), blind.feedback(predicted)
        assert b.status <= STATUS_BY_NAME["ACCEPTABLE"] and b.fallback == 0
        err, err_blind = abs(a.dW_bl_kgps - b.dW_bl_kgps), abs(a.dW_bl_kgps - c.dW_bl_kgps)
        assert err <= 1e-3 * rng and abs(a.DACP_pred_W[1] - b.DACP_pred_W[1]) <= 1.0, (err, a.DACP_pred_W[1],
                                                                                       b.DACP_pred_W[1])
        assert err <= 0.1 * err_blind, (err, err_blind)

