"""Paper Sec. IV-A: the compiled controller on the simplified model."""

import json

import numpy as np
import pytest

from pcs.bindings import Controller
from pcs.eval.simple_loop import Scenario, run_simple_loop, tracking_report


@pytest.fixture(scope="module")
def loop(built_lib, problem):
    with Controller("ipopt", problem) as c:
        run = run_simple_loop(c, problem.gamma)
        return run, c.calib


def test_every_constraint_at_every_step(loop):
    run, calib = loop
    rep = tracking_report(run, calib)
    assert rep["constraint_violations"] == 0
    assert run["T_evap_C"][1:].min() >= calib["T_evap_min_C"] - 1e-6
    assert np.all(run["T_evap_C"][1:] <= run["T_evap_max_C"][:-1] + 1e-6)
    assert run["W_bl_kgps"].min() >= calib["W_bl_min_kgps"] - 1e-9
    assert run["W_bl_kgps"].max() <= calib["W_bl_max_kgps"] + 1e-9
    assert np.abs(run["dW_bl_kgps"]).max() <= calib["dW_bl_max_kgps"] + 1e-12
    assert set(np.unique(run["status"])) <= {0, 1}


def test_tracks_target_within_one_percent_after_five_steps(loop):
    run, calib = loop
    rep = tracking_report(run, calib, settle_steps=5)
    assert len(rep["max_rel_err_per_segment"]) == 4
    assert rep["max_rel_err_after_settle"] < 0.01


def test_tracking_check_can_fail():
    """The report flags a run that does not track."""
    run = {"DACP_W": np.full(10, 1000.0), "P_targ_W": np.full(10, 2000.0), "segment_steps": 10,
           "T_evap_C": np.full(10, 5.0), "T_evap_max_C": np.full(10, 10.0), "W_bl_kgps": np.full(10, 0.1),
           "dW_bl_kgps": np.zeros(10), "T_evap_targ_C": np.full(10, 5.0), "status": np.zeros(10, int),
           "iterations": np.zeros(10, int), "solve_time_s": np.zeros(10)}
    calib = {"T_evap_min_C": 0.0, "W_bl_min_kgps": 0.05, "W_bl_max_kgps": 0.15, "dW_bl_max_kgps": 0.05,
             "T_targ_min_C": 2.0, "T_targ_max_C": 10.0}
    assert tracking_report(run, calib)["max_rel_err_after_settle"] == pytest.approx(0.5)


def test_scenario_levels_are_reachable(problem):
    """Each level is a steady state of the model inside the bounds."""
    from pcs.design import model

    g = problem.gamma
    for level in Scenario().levels_W:
        ok = False
        for w in np.linspace(0.05, 0.15, 41):
            for tt in np.linspace(2, 10, 33):
                te = (g[0] * tt + g[1] * 35.0 * w - g[3]) / (g[0] + g[1] * w)  # fixed point of eq. (1)
                if 0.0 <= te <= 8.0 and abs(model.dacp(g, te, w, 30.0) - level) < 0.02 * level:
                    ok = True
        assert ok, level


def test_cli_writes_figure_and_summary(built_lib, tmp_path):
    from pcs.cli import main

    out = tmp_path / "sl"
    assert main(["simple-loop", "--out", str(out)]) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["constraint_violations"] == 0 and summary["n_steps"] == 120
    assert (out / "fig7_simple_loop.png").stat().st_size > 10_000
    lines = (out / "timeseries.csv").read_text().splitlines()
    assert lines[0].startswith("t_s,T_evap_C") and len(lines) == 121
