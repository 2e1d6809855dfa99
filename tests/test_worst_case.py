"""The work bound per call (issue 14, item 6): no in-range input makes one call cost more than 500,000
instructions (callgrind, deterministic), the work units the C code pays bound its instructions, and a
call that runs out of units falls back with a command inside every bound."""

import re
import shutil

import numpy as np
import pytest

from pcs.bindings import Controller
from pcs.design.status import STATUS_BY_NAME
from pcs.eval.agreement import random_in_range_cases
from pcs.eval.replay import _replay_rows, callgrind_per_step, replay_inputs, write_replay
from pcs.eval.worst_case import search_worst_case
from pcs.paths import project_root

#: The bound the issue asks for, instructions per call.
BOUND = 500_000
#: Instructions of a call beyond 100 per work unit paid (the shell: checks, packing, monitor, output,
#: the fallback chain), most measured 12,498 over 2,540 replayed steps (docs/reliability.md, "The work
#: bound per call"); with
#: PCS_SQP_WORK_CALL = 4,500 units, 100 x 4,500 + SHELL_MAX stays under BOUND.
SHELL_MAX = 45_000


def _define(name, path="codegen/c/src/pcs_sqp.c"):
    text = (project_root() / path).read_text()
    return int(re.search(rf"^#define {name} (\d+)", text, re.M).group(1))


needs_valgrind = pytest.mark.skipif(shutil.which("valgrind") is None, reason="valgrind not installed")


@needs_valgrind
@pytest.mark.parametrize("backend", ["sqp", "sqp-float"])
def test_search_finds_no_call_above_the_bound(built_lib, backend):
    """Random pairs (a cold step, then a warm step from a plan that fits nothing) and two rounds of
    mutation towards the costliest: every call within 500,000 instructions; most random cold steps
    still get a fresh command."""
    res = search_worst_case(backend, n_random=150, rounds=2, n_mutate=100, seed=3)
    assert res["n_calls"] == 2 * (150 + 200)
    assert res["max_instructions"] <= BOUND, res["worst"]
    assert res["max_units"] <= _define("PCS_SQP_WORK_CALL")
    assert res["fallback_frac"]["cold"] < 0.3, res["fallback_frac"]


@needs_valgrind
def test_work_units_bound_the_instructions(built_lib, problem, tmp_path):
    """Per call, instructions <= 100 x the work units paid + the shell's part, on 200 steps over the input
    ranges each warm-started from the last (a plan that fits nothing), in both libraries; pcs_prepare and
    pcs_feedback of the same steps each within the bound."""
    cal = problem.calibration()
    cases = random_in_range_cases(problem, 200, seed=5)
    path = tmp_path / "seq.txt"
    write_replay([("#calib", tuple(cal["gamma"]))] + [(replay_inputs(m, p, problem.N), ()) for m, p in cases], path,
                 with_expected=False)
    for backend in ("sqp", "sqp-float"):
        counts = callgrind_per_step(backend, path)
        units = np.array([int(r[9]) for r in _replay_rows(backend, path)])
        assert counts.size == units.size == 200
        assert np.all(counts <= 100 * units + SHELL_MAX), (backend, int(np.max(counts - 100 * units)))
        assert counts.max() <= BOUND
        # the split: each of the two calls within the bound on its own
        for phase in ("prepare", "feedback"):
            assert callgrind_per_step(backend, path, mode="split", phase=phase).max() <= BOUND, (backend, phase)


def test_a_held_feasible_input_never_falls_back(built_lib, problem, tmp_path):
    """A jump to a feasible input, then that input held for 20 steps: every step a fresh solution within the
    bound (the bound binds only on inputs far outside the operating range: docs/reliability.md)."""
    from pcs.eval.agreement import random_feasible_cases

    cal = problem.calibration()
    cases = random_feasible_cases(problem, 80, seed=13)
    rows = []
    for a, b in zip(cases[0::2], cases[1::2]):
        rows += [("#calib", tuple(cal["gamma"])), (replay_inputs(*a, problem.N), ())]
        rows += [(replay_inputs(*b, problem.N), ())] * 20
    path = tmp_path / "held.txt"
    write_replay(rows, path, with_expected=False)
    out = _replay_rows("sqp", path)
    status = np.array([int(r[1]) for r in out])
    units = np.array([int(r[9]) for r in out])
    assert status.size == 40 * 21
    assert np.all(status <= STATUS_BY_NAME["ACCEPTABLE"]) and units.max() <= _define("PCS_SQP_WORK_CALL")


@pytest.mark.parametrize("K", [1, 4, 20])
def test_counters_stay_within_the_bound_whatever_k(built_lib, problem, K):
    """The code's own counters, no valgrind: with K up to PCS_SQP_MAX_ITER (20) every cold step on an
    in-range input pays at most PCS_SQP_WORK_CALL units; a step that runs out before one SQP iteration is
    complete reports WORK_BOUND with its fallback command, in bounds."""
    call = _define("PCS_SQP_WORK_CALL")
    assert 100 * call + SHELL_MAX <= BOUND  # the budget leaves the shell its part of the bound
    seen = set()
    with Controller("sqp", problem, {"sqp_iter": float(K)}) as c:
        for meas, preview in random_in_range_cases(problem, 120, seed=11):
            c.reset()
            r = c.step(meas, preview)
            seen.add(r.status)
            assert 0 < r.work_units <= call
            assert abs(r.dW_bl_kgps) <= c.calib["dW_bl_max_kgps"]
            assert c.calib["T_targ_min_C"] <= r.T_evap_targ_C <= c.calib["T_targ_max_C"]
            if r.status == STATUS_BY_NAME["WORK_BOUND"]:
                assert r.fallback != 0 and r.iterations == 0
    assert STATUS_BY_NAME["WORK_BOUND"] in seen and STATUS_BY_NAME["ACCEPTABLE"] in seen


def test_warm_up_is_not_bounded_and_starts_the_loop_warm(built_lib, problem):
    """pcs_warm_up has no deadline: on an input whose cold step runs out of units, it solves, and the step
    after it is a fresh solution within the bound."""
    call = _define("PCS_SQP_WORK_CALL")
    with Controller("sqp", problem) as c:
        for meas, preview in random_in_range_cases(problem, 120, seed=11):
            c.reset()
            if c.step(meas, preview).status == STATUS_BY_NAME["WORK_BOUND"]:
                break
        else:
            pytest.fail("no cold step ran out of units")
        assert c.warm_up(meas, preview) in ("OK", "ACCEPTABLE")
        r = c.step(meas, preview)
        assert r.status <= STATUS_BY_NAME["ACCEPTABLE"] and r.work_units <= call
