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
