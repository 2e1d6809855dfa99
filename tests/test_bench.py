"""Timing: pytest-benchmark of one step per backend, and ``pcs bench``'s report.

Speed is never asserted here (shared machines are noisy); these run the
benchmarks and check that the report is complete and consistent.
"""

import json

import pytest

from pcs.eval.bench import run_bench
from pcs.bindings import Controller

MEAS = {"T_evap_C": 5.0, "W_bl_kgps": 0.1, "T_cab_C": 30.0, "T_amb_C": 35.0, "COP": 2.0}
PREVIEW = {"P_targ_W": [2000.0] * 11, "beta": [1.0] * 11, "T_evap_max_C": [10.0] * 11}


@pytest.mark.parametrize("backend", ["ipopt", "casadi"])
def test_benchmark_one_step(benchmark, built_lib, problem, backend):
    with Controller(backend, problem) as c:
        res = benchmark(c.step, MEAS, PREVIEW)
    assert res.status == 0


def test_bench_report_has_every_field(built_lib, tmp_path):
    from pcs.cli import main

    assert main(["bench", "--steps", "12", "--out", str(tmp_path)]) == 0
    result = json.loads((tmp_path / "bench.json").read_text())
    assert set(result["backends"]) >= {"ipopt", "casadi"}
    for b in result["backends"].values():
        assert b["n_steps"] == 12
        assert b["median_us"] <= b["p99_us"] <= b["max_us"]
        assert b["worst_frac_of_budget"] == pytest.approx(b["max_us"] / 3e6)
    assert "ipopt" in result["ratios_reference_over_backend"]


def test_run_bench_counts_steps(built_lib):
    r = run_bench(["ipopt"], n_steps=8)
    assert r["backends"]["ipopt"]["n_steps"] == 8 and r["backends"]["ipopt"]["statuses"] == {"0": 8}


def test_bench_cold_reports_fallbacks_agreement_and_instructions(built_lib, tmp_path):
    """``pcs bench --cold N``: per SQP library the status counts of N cold and N sequenced in-range steps,
    their agreement, and (with --instructions) callgrind's worst case with its QP changes."""
    import shutil

    from pcs.cli import main

    argv = ["bench", "--backends", "sqp,sqp-float", "--no-peer", "--steps", "5", "--cold", "40", "--out", str(tmp_path)]
    if shutil.which("valgrind"):
        argv.insert(-2, "--instructions")
    assert main(argv) == 0
    cold = json.loads((tmp_path / "bench.json").read_text())["cold"]
    assert cold["n_cases"] == 40 and set(cold["backends"]) == {"sqp", "sqp-float"}
    for b in cold["backends"].values():
        for key in ("cold", "sequence"):
            assert sum(b[key]["status_count"].values()) == 40
            assert b[key]["solver_failed"] == 0
        if "instructions" in b:
            i = b["instructions"]
            assert i["median"] <= i["p99"] <= i["max"] == i["worst"][0]["instructions"]
            assert i["worst"][0]["qp_changes"] <= i["qp_changes_max"] <= 4 * 100  # K x PCS_QP_MAX_ITER
    assert 0 < cold["agreement"]["both_solved"] <= 40


def test_paper_scenario_is_the_solver_issue_s_loop():
    from pcs.eval.simple_loop import PaperScenario, scenario_named

    s = scenario_named("paper", 240)
    assert isinstance(s, PaperScenario) and s.n_steps == 250
    assert s.calib == {"rho_dW_W": 2.5e-6, "rho_dT_W": 0.064}
    assert s.plant_conditions == {"T_cab_C": 30.0, "T_amb_C": 40.0}
    assert [s.target_W(k) for k in (0, 19, 20, 49, 50, 79)] == [2000.0, 2000.0, 1500.0, 1500.0, 2100.0, 2100.0]
    assert s.target_W(80) == pytest.approx(1800.0) and s.target_W(90) == pytest.approx(2100.0)
    assert s.preview(0, 10)["T_evap_max_C"] == [12.0] * 11
    with pytest.raises(ValueError, match="unknown scenario"):
        scenario_named("nope", 10)


def test_bench_paper_scenario_reports_the_worst_step_with_its_counters(built_lib, tmp_path):
    """``pcs bench --scenario paper --instructions``: per SQP library the worst step's index, SQP
    iterations and QP active-set changes (the replay driver's counters), the warm-step maximum and the
    cold first step; the problem carries the scenario's move penalties."""
    import shutil

    from pcs.cli import main

    if not shutil.which("valgrind"):
        pytest.skip("valgrind not installed")
    assert main(["bench", "--backends", "sqp,sqp-float", "--no-peer", "--scenario", "paper", "--instructions",
                 "--out", str(tmp_path)]) == 0
    r = json.loads((tmp_path / "bench.json").read_text())
    assert r["scenario"]["name"] == "paper" and r["scenario"]["n_steps"] == 250
    assert r["scenario"]["calib"] == {"rho_dW_W": 2.5e-6, "rho_dT_W": 0.064}
    assert r["backends"]["sqp"]["n_steps"] == 250
    for name in ("sqp", "sqp-float"):  # the float library's step is pcs_step_f32: counted too
        b = r["instructions"]["backends"][name]
        assert b["n_steps"] == 250 and 10_000 < b["median"] <= b["p99"] <= b["max"]
        assert b["cold_first_step"] > b["median"]  # no plan yet: the most QP work of the loop's quiet start
        # (the cold first step may run K + 1: the cold start's allowance)
        assert 1 <= b["worst_step_sqp_iterations"] <= b["sqp_iterations_max"] <= b["sqp_iter"] + 1
        assert 0 <= b["worst_step_qp_changes"] <= b["qp_changes_max"] <= (b["sqp_iter"] + 1) * 100
        # the split's phases and the warm-up, counted per call (issue 11 items 2, 3; the float library's
        # pcs_feedback_f32 and pcs_prepare_f32 are counted too)
        fb, pr, wu = b["split"]["feedback"], b["split"]["prepare"], b["warm_up"]
        assert 1_000 < fb["median"] < b["median"] < pr["median"] and fb["median"] <= fb["p99"] <= fb["max"]
        assert fb["first_step"] > fb["warm_max"]  # nothing to prepare from: the whole cold solve
        assert wu["first_step"] < b["cold_first_step"]
        t = r["c_timing"]["backends"][name]
        assert 0 < t["feedback_median_us"] <= t["feedback_max_us"] and t["feedback_warm_max_us"] <= t["feedback_max_us"]


def test_bench_counts_the_compiled_ipopt_when_asked_for(built_lib, tmp_path):
    """``pcs bench --backends ipopt --instructions``: the compiled Ipopt's instructions per step under
    callgrind, its worst step's interior-point iterations and the KKT solver of the build (issue 11 item 5)."""
    import shutil

    from pcs.cli import main

    if not shutil.which("valgrind"):
        pytest.skip("valgrind not installed")
    assert main(["bench", "--backends", "ipopt", "--no-peer", "--steps", "60", "--instructions",
                 "--out", str(tmp_path)]) == 0
    r = json.loads((tmp_path / "bench.json").read_text())
    ip = r["instructions_ipopt"]
    assert ip["n_steps"] == 60 and 1_000_000 < ip["median"] <= ip["p99"] <= ip["max"]
    assert ip["linear_solver"] in ("dense", "mumps")
    assert 1 <= ip["worst_step_iterations"] <= ip["iterations_max"] and ip["iterations_median"] <= ip["iterations_max"]
    assert 0 < ip["c_median_us"] <= ip["c_p99_us"] <= ip["c_max_us"]
    assert "instructions" not in r  # no SQP library asked for
