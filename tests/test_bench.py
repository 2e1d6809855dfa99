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
