"""The hindsight bound (pcs.hil.hindsight): the residual model reproduces a recorded run, the plan keeps the
controller's bounds and its comfort constraint, a looser constraint costs less, and the study runs end to end
on the plant (short runs)."""

import json
import math

import numpy as np
import pytest

from pcs.hil import hindsight as H
from pcs.hil.loop import HilConfig, run_controller
from pcs.plant.cycles import load_cycle
from pcs.plant.params import SC03_CONDITIONS

STRIDE = 30  # 3 s over the plant's 0.1 s


@pytest.fixture(scope="module")
def bench():
    config = HilConfig(duration_s=150.0)
    r = run_controller("benchmark", load_cycle("sc03"), config)
    return config, r, H._grid(r["ts"], STRIDE)


@pytest.fixture(scope="module")
def models():
    return H._Models()


def _calib(config):
    return H.plan_bounds(config)


def test_residuals_make_the_model_reproduce_the_recorded_run(bench, models):
    from pcs.design import model

    config, _, g = bench
    T_amb = config.conditions["T_amb_C"]
    res = H.residuals(g, models, T_amb)
    from dataclasses import replace

    # the controller's cabin model: sun, occupants and offset are the residuals' (as pcs-eco's observer supplies them)
    c = replace(models.cabin, c_sol=0.0, c_occ=0.0, c0=0.0, i_sol=0.0)
    mo = models.moisture
    for k in range(g["K"]):
        d = float(model.dacp(models.gamma, g["T_evap_C"][k], g["W_bl_kgps"][k], g["T_cab_C"][k]))
        tc, ti = c.step(g["T_cab_C"][k], g["T_int_C"][k], d, T_amb, 0.0, 0.0)
        assert tc + res["q_cab_K"][k] == pytest.approx(g["T_cab_C"][k + 1], abs=1e-9)
        assert ti + res["q_int_K"][k] == pytest.approx(g["T_int_C"][k + 1], abs=1e-9)
        m_c, _ = H._cond(mo, g["T_evap_C"][k], g["W_bl_kgps"][k], g["w_kgkg"][k], False)
        w1 = g["w_kgkg"][k] + 3.0 * (res["m_src_kgps"][k] - m_c) / mo.M_kg
        assert w1 == pytest.approx(g["w_kgkg"][k + 1], abs=1e-12)
        dW = g["W_bl_kgps"][k + 1] - g["W_bl_kgps"][k]
        te = float(model.t_evap_next(models.gamma, g["T_evap_C"][k], g["W_bl_kgps"][k], dW, g["T_targ_C"][k], T_amb))
        assert te + res["e_evap_K"][k] == pytest.approx(g["T_evap_C"][k + 1], abs=1e-9)


def _plan(bench, models, mode, delta):
    config, _, g = bench
    lin = H._linearise(g, config.conditions["solar_Wm2"])
    T_amb = config.conditions["T_amb_C"]
    return H.plan(H._state0(g), H.residuals(g, models, T_amb), lin, lin["SET_C"], g["speed_kmh"], T_amb, mode, delta,
                  models, _calib(config))


def test_the_plan_keeps_the_bounds_and_its_comfort_constraint(bench, models):
    config, _, g = bench
    c = _calib(config)
    p = _plan(bench, models, "every-step", 0.0)
    assert p["status"] == "Solve_Succeeded"
    assert np.all(p["T_targ_C"] >= c["T_targ_min_C"] - 1e-6) and np.all(p["T_targ_C"] <= c["T_targ_max_C"] + 1e-6)
    assert np.all(p["W_cmd_kgps"] >= c["W_bl_min_kgps"] - 1e-6) and np.all(p["W_cmd_kgps"] <= c["W_bl_max_kgps"] + 1e-6)
    W = np.r_[g["W_bl_kgps"][0], p["W_cmd_kgps"]]
    assert np.all(np.abs(np.diff(W)) <= c["dW_bl_max_kgps"] + 1e-6)
    lin = H._linearise(g, config.conditions["solar_Wm2"])
    # the predicted SET stays at or below the benchmark's wherever the slack is zero (and by at most the slack)
    assert np.all(p["SET_C"][1:] <= lin["SET_C"][1:] + p["slack_max_K"] + 1e-5)
    assert np.all(p["RH"][1:] <= 0.60 + 1e-6)
    assert np.all(np.isfinite(p["P_all_W"]))


def test_the_whole_cycle_plan_converges_where_the_default_ipopt_cycled():
    """SC03 at 25 degC / 50 %, mode ``both``: with Ipopt's second-order corrections this first plan cycled to the
    iteration cap (dual infeasibility ~0.3 at 500 and at 3000 iterations); without them it converges."""
    config = HilConfig(conditions={**SC03_CONDITIONS, "T_amb_C": 25.0, "RH_amb": 0.5})
    g = H._grid(run_controller("benchmark", load_cycle("sc03"), config)["ts"], STRIDE)
    models = H._Models()
    lin = H._linearise(g, config.conditions["solar_Wm2"])
    end = (float(g["T_cab_C"][-1]), float(g["T_int_C"][-1]), float(g["w_kgkg"][-1]))
    p = H.plan(H._state0(g), H.residuals(g, models, 25.0), lin, lin["SET_C"], g["speed_kmh"], 25.0, "both", 0.0,
               models, _calib(config), config.humidity.RH_max, end_ref=end)
    assert p["status"] == "Solve_Succeeded"
    assert p["slack_max_K"] <= 1e-6 and max(p["end_slack"].values()) <= 1e-6


def test_a_looser_comfort_constraint_never_costs_more(bench, models):
    strict = _plan(bench, models, "every-step", 0.0)
    loose = _plan(bench, models, "every-step", 0.5)
    whole = _plan(bench, models, "run", 0.0)
    assert loose["E_all_kJ"] < strict["E_all_kJ"]
    # one mean over the run is a looser requirement than the same bound at every step
    assert whole["E_all_kJ"] <= strict["E_all_kJ"] + 1e-3


def test_unknown_mode_is_refused(bench, models):
    with pytest.raises(ValueError, match="unknown mode 'nope'"):
        _plan(bench, models, "nope", 0.0)


def test_the_study_matches_the_benchmark_s_comfort_on_the_plant():
    config = HilConfig(conditions={**SC03_CONDITIONS, "T_amb_C": 30.0, "RH_amb": 0.7}, duration_s=150.0)
    r = H.hindsight(load_cycle("sc03"), config, "both", learn=1)
    assert r["mode"] == "both" and r["learn"] == 1 and r["learning_converged"] is False  # one pass cannot agree
    # the one learning pass is the search's first point
    assert not any(x["learned"] for x in r["runs"])
    search = r["runs"]
    assert 1 <= len(search) <= H.MAX_RUNS + 1
    assert math.isfinite(r["E_all_equal_comfort_vs_benchmark_pct"])
    near = min(search, key=lambda x: abs(x["metric_K"]))
    # the metric is the larger of the two SET views' offsets, both measured on the plant
    assert near["metric_K"] == pytest.approx(max(near["SET_last300s_above_benchmark_K"],
                                                 near["SET_mean_above_benchmark_K"]))
    if r["converged"]:
        assert abs(near["metric_K"]) <= H.SET_TOL_K
    assert near["T_evap_min_C"] > 0.0
    cheap = r["cheapest_replay_at_equal_comfort"]
    at_or_below = [x for x in r["runs"] if x["metric_K"] <= 0.0]
    if at_or_below:
        assert cheap["E_all_vs_benchmark_pct"] == min(x["E_all_vs_benchmark_pct"] for x in at_or_below)
        assert r["runs"][cheap["run"]]["metric_K"] == cheap["metric_K"] <= 0.0
    else:
        assert cheap is None
    assert near["SET_above_benchmark_max_K"] >= near["SET_mean_above_benchmark_K"] - 1e-9
    s = r["series"]
    assert len(s["plan"]["t_s"]) == len(s["benchmark"]["t_s"]) == 50
    json.dumps(r)  # machine-readable as it is


@pytest.mark.parametrize("argv, message", [
    (["--climates", "35-40"], r"--climates: '35-40' is not T_AMB/RH"),
    (["--climates", "35/140"], r"--climates: '35/140' outside"),
    (["--modes", "every-step,sometimes"], r"--modes: unknown mode 'sometimes'"),
    (["--duration", "6"], r"--duration: at least 30 s"),
])
def test_cli_names_the_bad_value(tmp_path, argv, message):
    import argparse

    from pcs.errors import PcsError
    from pcs.hil.cli import register

    ap = argparse.ArgumentParser()
    register(ap.add_subparsers(dest="command"))
    args = ap.parse_args(["hindsight", "--cycles", "sc03", *argv, "--out", str(tmp_path / "o")])
    with pytest.raises(PcsError, match=message):
        args.func(args)
    assert not (tmp_path / "o").exists()


def test_the_end_condition_keeps_the_cabin_s_stored_coolness(bench, models):
    config, _, g = bench
    lin = H._linearise(g, config.conditions["solar_Wm2"])
    T_amb = config.conditions["T_amb_C"]
    end = (float(g["T_cab_C"][-1]), float(g["T_int_C"][-1]), float(g["w_kgkg"][-1]))
    args = (H._state0(g), H.residuals(g, models, T_amb), lin, lin["SET_C"], g["speed_kmh"], T_amb, "last300", 0.0,
            models, _calib(config))
    free = H.plan(*args)
    kept = H.plan(*args, end_ref=end)
    assert kept["status"] == "Solve_Succeeded" and max(kept["end_slack"].values()) <= 1e-6
    assert kept["T_cab_C"][-1] <= end[0] + 1e-6
    assert kept["E_all_kJ"] >= free["E_all_kJ"] - 1e-3  # a constraint more never costs less


def test_cli_writes_the_study(tmp_path):
    import argparse

    from pcs.hil.cli import register

    ap = argparse.ArgumentParser()
    register(ap.add_subparsers(dest="command"))
    out = tmp_path / "hs"
    args = ap.parse_args(["hindsight", "--cycles", "sc03", "--climates", "35/40", "--modes", "run",
                          "--duration", "90", "--learn", "1", "--out", str(out)])
    assert args.func(args) == 0
    for name in ("hindsight.json", "hindsight.md", "hindsight.png", "hindsight_series.png"):
        assert (out / name).is_file(), name
    res = json.loads((out / "hindsight.json").read_text())
    assert [r["mode"] for r in res] == ["run"] and res[0]["keep_end"] is True
    assert "| sc03 | 35 °C / 40 % | run |" in (out / "hindsight.md").read_text()


@pytest.fixture(scope="module")
def mild_economizer():
    """The benchmark at 25 degC / 50 % with the intake economizer: its door opens on the soaked cabin."""
    from pcs.design.moisture import w_from_rh

    config = HilConfig(conditions={**SC03_CONDITIONS, "T_amb_C": 25.0, "RH_amb": 0.5}, duration_s=150.0,
                       fresh_air="economizer")
    r = run_controller("benchmark", load_cycle("sc03"), config)
    return config, r, H._grid(r["ts"], STRIDE), w_from_rh(25.0, 0.5)


def test_the_residuals_reproduce_a_run_with_the_door_open(mild_economizer, models):
    """With fresh air the model's coil sees the mixed inlet (eq. 3 on T_in, the paper's fresh-air DACP), the cabin
    its own cooling c_p (T_cab - T_discharge) W, and the cabin's moisture the exchange with outside: written out
    here from eq. 0/3 and the cabin model, the residuals close the recorded run exactly."""
    from pcs.design import model

    config, _, g, w_amb = mild_economizer
    assert g["f_fresh"][0] == 1.0 and g["f_fresh"][-1] == 0.0
    res = H.residuals(g, models, 25.0, w_amb=w_amb)
    c, mo = models.cabin, models.moisture
    for k in range(g["K"]):
        f, w, tc0, W = g["f_fresh"][k], g["w_kgkg"][k], g["T_cab_C"][k], g["W_bl_kgps"][k]
        T_in = (1.0 - f) * tc0 + f * 25.0
        T_dis = float(model.t_discharge(models.gamma, g["T_evap_C"][k], T_in))
        cooling = model.CP_AIR * (tc0 - T_dis) * W  # what the cabin gets
        tc = tc0 + c.c_amb * (25.0 - tc0) + c.c_int * (g["T_int_C"][k] - tc0) - c.c_hvac * cooling / 1000.0
        assert tc + res["q_cab_K"][k] == pytest.approx(g["T_cab_C"][k + 1], abs=1e-9)
        m_c, _ = H._cond(mo, g["T_evap_C"][k], W, (1.0 - f) * w + f * w_amb, False)  # the mixed air condenses
        w1 = w + 3.0 * (res["m_src_kgps"][k] + f * W * (w_amb - w) - m_c) / mo.M_kg
        assert w1 == pytest.approx(g["w_kgkg"][k + 1], abs=1e-12)
    # a run with the door open and no outside humidity is refused, not read as dry outside air
    with pytest.raises(ValueError, match="w_amb"):
        H.residuals(g, models, 25.0)


def test_the_door_as_a_lever_purges_the_soaked_cabin_and_never_costs_more(mild_economizer, models):
    config, _, g, w_amb = mild_economizer
    lin = H._linearise(g, config.conditions["solar_Wm2"])
    res = H.residuals(g, models, 25.0, w_amb=w_amb)
    p = {door: H.plan(H._state0(g), res, lin, lin["SET_C"], g["speed_kmh"], 25.0, "every-step", 0.0, models,
                      _calib(config), door=door, w_amb=w_amb) for door in (False, True)}
    assert p[True]["status"] == "Solve_Succeeded"
    f = p[True]["f_fresh"]
    assert np.all((f >= 0.0) & (f <= 1.0)) and np.mean(f[:10]) > 0.5  # outside air at 25 degC, the cabin at 45
    assert p[True]["E_all_kJ"] <= p[False]["E_all_kJ"] + 1e-3
