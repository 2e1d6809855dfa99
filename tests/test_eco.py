"""The economic mode (pcs.hil.eco, design/nlp.py economic = 1): pcs-eco's inputs, its optimiser against
the Python Ipopt reference, its comfort ceiling in the closed loop and its equal-comfort knob.

Tolerances: cost 1e-4 relative and the first blower move within 1e-3 of its range between the sqp
backend (K = 20) and the reference, as for the paper's problem (tests/test_sqp.py); SET tracked within
0.1 K of the benchmark's over the last 300 s of a short run; the comfort metrics by pythermalcomfort
directly.
"""

import math

import numpy as np
import pytest

from dataclasses import replace

from pcs.design import fields as F
from pcs.design.problem import MpcProblem
from pcs.design.reference import ReferenceSolver
from pcs.hil.comfort import DEFAULT_COMFORT, set_sensitivities
from pcs.hil.eco import ECO_CALIB, eco_calibration
from pcs.hil.loop import HilConfig, run_hil
from pcs.hil.report import summarize
from pcs.paths import setup_caches
from pcs.plant.cycles import load_cycle

setup_caches()


@pytest.fixture(scope="module")
def loop(built_lib):
    """SC03's first 330 s with the benchmark and pcs-eco (sqp): the hot-soak pull-down and 30 s of cruise."""
    cfg = HilConfig(backend="sqp", duration_s=330.0)
    r = run_hil(load_cycle("sc03"), ["benchmark", "pcs-eco"], cfg)
    return cfg, r, summarize(r, cfg.calibration())


def test_set_and_its_sensitivities_are_pythermalcomfort():
    from pythermalcomfort.models import set_tmp

    from pcs.design.moisture import rh_from_w, w_from_rh

    m = DEFAULT_COMFORT
    w = w_from_rh(28.0, 0.35)
    s0, s_t, s_r, s_w = (float(x[0]) for x in set_sensitivities(28.0, 38.0, w, 0.0))

    def ref(t, tr, ww):
        return float(set_tmp(tdb=t, tr=tr, v=m.v_air_ms, rh=100 * rh_from_w(t, ww), met=m.met, clo=m.clo,
                             position="sitting", limit_inputs=False, round_output=False).set)

    assert s0 == pytest.approx(ref(28.0, 38.0, w), abs=1e-9)
    assert s_t == pytest.approx((ref(28.1, 38.0, w) - ref(28.0, 38.0, w)) / 0.1, abs=1e-9)
    assert s_r == pytest.approx((ref(28.0, 38.1, w) - ref(28.0, 38.0, w)) / 0.1, abs=1e-9)
    assert s_w == pytest.approx((ref(28.0, 38.0, w + 1e-4) - ref(28.0, 38.0, w)) / 0.1, abs=1e-9)
    # a warm cabin: each sensitivity positive and the radiant one the larger (hot interior)
    assert 0.1 < s_t < s_r and s_w > 0.05


def test_the_paper_calibration_ignores_the_economic_inputs(built_lib):
    from pcs.bindings.controller import Controller

    meas = {"T_evap_C": 8.0, "W_bl_kgps": 0.1, "T_cab_C": 30.0, "T_amb_C": 35.0, "COP": 2.0}
    prev = {"P_targ_W": [2000.0] * 11, "beta": [1.0] * 11, "T_evap_max_C": [10.0] * 11}
    eco_m = {"T_int_C": 40.0, "q_cab_K": 0.08, "q_int_K": 0.02, "w_cab_kgkg": 0.012, "m_src_kgps": 1e-4,
             "SET_C": 33.0, "s_Tcab": 0.3, "s_Tint": 0.4, "s_w_K_gkg": 0.3}
    eco_p = {"speed_preview_kmh": list(np.linspace(0, 80, 11)), "SET_max_C": [32.0] * 11}
    a, b = Controller("sqp"), Controller("sqp")
    ra, rb = a.step(meas, prev), b.step({**meas, **eco_m}, {**prev, **eco_p})
    assert ra.status == rb.status == 0
    assert ra.dW_bl_kgps == rb.dW_bl_kgps and ra.T_evap_targ_C == rb.T_evap_targ_C and ra.cost_W == rb.cost_W
    # ... the economic one does not: the same inputs move its plan
    c = Controller("sqp", calib=eco_calibration() | {"rho_SET_W_K2": 1e5})
    rc = c.step({**meas, **eco_m}, {**prev, **eco_p})
    assert rc.status <= 1 and abs(rc.T_evap_targ_C - ra.T_evap_targ_C) + abs(rc.dW_bl_kgps - ra.dW_bl_kgps) > 1e-3


def test_the_fan_duty_request_is_the_priced_fan_map_at_the_first_predicted_stage(built_lib):
    """u_fan_req = cbrt(P_EDF(stage 1) / P_EDF_max_W) of the returned plan, P_EDF by the CasADi reference's
    own prediction (to 1e-9); 0 (no request) in the paper's mode, with edf_request = 0, on a held step and on a
    fallback to the shifted plan."""
    from pcs.bindings.controller import Controller
    from pcs.design.nlp import build_nlp

    # a cabin near comfort (a moderate coil load: the request inside the fan's range, not saturated)
    meas = {"T_evap_C": 8.0, "W_bl_kgps": 0.08, "T_cab_C": 26.0, "T_amb_C": 30.0, "COP": 2.0, "T_int_C": 31.0,
            "q_cab_K": 0.08, "q_int_K": 0.02, "w_cab_kgkg": 0.010, "m_src_kgps": 1e-4, "SET_C": 28.0,
            "s_Tcab": 0.3, "s_Tint": 0.4, "s_w_K_gkg": 0.3}
    prev = {"P_targ_W": [2000.0] * 11, "beta": [1.0] * 11, "T_evap_max_C": [10.0] * 11,
            "speed_preview_kmh": list(np.linspace(30, 80, 11)), "SET_max_C": [27.5] * 11}
    problem = MpcProblem()
    calib = {**problem.calibration(), **eco_calibration()}
    assert calib["edf_request"] == 1.0
    r = Controller("sqp", problem, calib).step(meas, prev)
    assert r.status <= 1, r.message
    v = np.ravel(np.column_stack([r.dW_plan_kgps, r.T_evap_targ_plan_C]))
    p = F.pack_params(problem.N, calib, meas, {k: np.asarray(x, dtype=float) for k, x in prev.items()},
                      {"T_targ_prev_C": 0.5 * (calib["T_targ_min_C"] + calib["T_targ_max_C"])})
    p_edf = np.asarray(build_nlp(problem).functions["eco_predict"](v, p)[6]).ravel()
    assert r.u_fan_req == pytest.approx(min(1.0, np.cbrt(p_edf[1] / calib["P_EDF_max_W"])), abs=1e-9)
    assert 0.3 < r.u_fan_req < 1.0
    assert Controller("sqp", problem, {**calib, "edf_request": 0.0}).step(meas, prev).u_fan_req == 0.0
    assert Controller("sqp", problem, {**calib, "economic": 0.0}).step(meas, prev).u_fan_req == 0.0
    held = Controller("sqp", problem, calib).step({**meas, "T_evap_C": float("nan")}, prev)
    assert held.status != 0 and held.u_fan_req == 0.0                   # invalid inputs: the hold
    ctl = Controller("sqp", problem, calib)
    assert ctl.step(meas, prev).u_fan_req > 0.3
    ctl.inject_solver_failure(1)
    fb = ctl.step(meas, prev)                                            # a fallback on valid inputs
    assert fb.fallback != 0 and fb.status > 1 and fb.u_fan_req == 0.0
    assert Controller("ipopt", problem, calib).step(meas, prev).u_fan_req == pytest.approx(r.u_fan_req, abs=1e-3)


def test_eco_calibration_is_the_identified_models():
    from pcs.design.cabin import load_cabin
    from pcs.design.power import load_power

    c = eco_calibration()
    cab, pw = load_cabin(), load_power()
    assert c["cabin"] == [cab.c_amb, cab.c_int, cab.c_hvac, cab.i_cab] and c["power_a"] == list(pw.a)
    assert c["economic"] == 1.0 and all(c[k] == v for k, v in ECO_CALIB.items())
    F.check_calibration({**MpcProblem().calibration(), **c})  # a valid calibration


def test_sqp_agrees_with_the_reference_along_the_eco_loop(loop, built_lib):
    from pcs.bindings.controller import Controller

    cfg, r, _ = loop
    c = r["runs"]["pcs-eco"]["ctrl"]
    calib = {**cfg.calibration(eco=True), "sqp_iter": 20.0}
    ref = ReferenceSolver(cfg.problem, calib)
    checked = 0
    mid = 0.5 * (calib["T_targ_min_C"] + calib["T_targ_max_C"])  # a fresh workspace's previous target
    for k in (15, 40, 70, 100):
        meas = {n: float(c[n][k]) for n in F.names(F.MEASUREMENT)}
        prev = {n: np.asarray(c[n][k], dtype=float) for n in F.names(F.PREVIEW)}
        want = ref.solve(meas, prev, T_targ_prev_C=mid)
        if want["status"] != 0:
            continue
        # From the reference's start: pcs_warm_up (unbounded, 20 iterations), then the step (K = 20). A cold
        # step alone is cut short by the economic mode's work bound per call at pull-down steps (measured
        # with the fan-request power model: k = 15 stops after 10 iterations at +0.55 % of the optimum).
        ctl = Controller("sqp", cfg.problem, calib)
        assert ctl.warm_up(meas, prev) in ("OK", "ACCEPTABLE")
        got = ctl.step(meas, prev)
        assert got.status <= 1, got.message
        assert got.cost_W == pytest.approx(want["cost_W"], rel=1e-4)
        assert abs(got.dW_bl_kgps - want["v"][0]) <= 1e-3 * 2 * calib["dW_bl_max_kgps"]
        checked += 1
    assert checked >= 3


def test_pcs_eco_keeps_the_contract_and_tracks_the_benchmarks_set(loop):
    cfg, r, s = loop
    e = s["controllers"]["pcs-eco"]
    assert e["constraint_violations"] == 0
    assert e["RH_cab_max_pct"] <= 100 * cfg.humidity.RH_max and e["fog_margin_min_K"] >= cfg.humidity.fog_margin_K
    c = r["runs"]["pcs-eco"]["ctrl"]
    assert np.all(np.isin(c["status"], (0, 1)))  # fresh solutions all along
    ts = r["runs"]["pcs-eco"]["ts"]
    assert ts["T_evap_C"].min() > 0.0
    # the comfort ceiling binds: SET within 0.1 K of the benchmark's (the reference) over the last 300 s
    ref, own = r["comfort_ref_C"], c["SET_C"]
    tail = slice(len(own) - 100, len(own))
    assert np.max(np.abs(own[tail] - ref[tail])) < 0.1
    assert abs(e["SET_last300s_C"] - s["controllers"]["benchmark"]["SET_last300s_C"]) < 0.1


def test_equal_comfort_moves_the_ceiling_of_pcs_eco(loop):
    from pcs.hil.equal_comfort import equal_comfort

    cfg, r, s = loop
    r2 = dict(r, config=replace(cfg, duration_s=330.0))
    # a target 0.2 K of SET cooler than the benchmark: the search must lower pcs-eco's ceiling to meet it
    s2 = {"controllers": {k: dict(v) for k, v in s["controllers"].items()}}
    s2["controllers"]["benchmark"]["SET_last300s_C"] -= 0.2
    eq = equal_comfort(r2, s2, "set", max_runs=4)
    x = eq["controllers"]["pcs-eco"]
    assert x["knob"] == "offset" and x["converged"], x["history"]
    assert -0.4 < x["offset_K"] < -0.05
    assert math.isfinite(x["E_all_equal_comfort_vs_benchmark_pct"])


def test_pcs_eco_steps_replay_identically_in_c(tmp_path, built_lib):
    """The HIL's inputs of pcs-eco, replayed through the C replay driver with the whole calibration
    (``#calfull``), give the logged commands (the driver checks dW_bl to 1e-3 of its range, DACP(1) to 1 W)."""
    import subprocess

    from pcs.eval.replay import _replay_exe, record_eco, write_replay

    rows = record_eco("sc03", duration_s=120.0)
    assert rows[0][0] == "#calfull" and len(rows) == 41
    path = tmp_path / "eco.txt"
    write_replay(rows, path)
    proc = subprocess.run([str(_replay_exe("sqp")), str(path)], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr[-2000:]
    lines = proc.stdout.splitlines()
    assert len(lines) == 40 and all(int(line.split()[1]) <= 1 for line in lines)  # fresh solutions


def test_lever_table_and_figure(tmp_path):
    from pcs.hil.eco import LEVERS, lever_markdown, plot_levers

    res = {"metric": "set", "conditions": {"T_amb_C": 35.0, "RH_amb": 0.4},
           "cycles": {"sc03": {lab: {"E_all_equal_comfort_vs_benchmark_pct": -1.0 + 0.1 * j, "offset_K": 0.0,
                                     "converged": True, "E_all_vs_benchmark_pct": 0.0}
                               for j, (lab, _, _) in enumerate(LEVERS)}}}
    md = lever_markdown(res)
    assert md.count("\n") == len(LEVERS) + 1 and "(lever worth -0.10)" in md
    plot_levers(res, tmp_path / "levers.png")
    assert (tmp_path / "levers.png").stat().st_size > 10000


def _coil_target_case(T0, W0):
    """pcs-eco's model at its own steady state under the command (T0, W0) at 35 degC, 40 km/h, one
    occupant's moisture: the state, the heat gains and the sensitivities the coil target is given."""
    from pcs.design import model
    from pcs.design.cabin import load_cabin
    from pcs.design.moisture import load_moisture
    from pcs.design.presets import load_preset

    cab, mo, gamma = load_cabin(), load_moisture(), list(load_preset("plant"))
    c = replace(cab, c_sol=0.0, c_occ=0.0, c0=0.0, i_sol=0.0)  # the controller's cabin model
    q_cab, q_int, src = cab.c_sol * 0.85 + cab.c_occ + cab.c0, cab.i_sol * 0.85, 1.2e-5
    tc, ti, w = 28.0, 33.0, 0.007
    for _ in range(30000):  # the model's own iteration (the target uses its closed-form fixed point)
        d = model.dacp(gamma, T0, W0, tc)
        m_c = mo.condensation_kgps(W0, w, T0)
        tc, ti = c.step(tc, ti, d, 35.0, 0.0, 0.0)
        tc, ti = tc + q_cab, ti + q_int
        w += 3.0 * (src - m_c) / mo.M_kg
    return {"T_cab_C": tc, "T_int_C": ti, "w_cab_gkg": 1000.0 * w, "T_coil_C": T0, "W_bl_kgps": W0,
            "q": (q_cab, q_int, src), "gamma": gamma}


def _coil_target(T0, W0):
    """The economic coil target at the model's steady state under (T0, W0) (:func:`_coil_target_case`)."""
    from pcs.design.cabin import load_cabin
    from pcs.design.moisture import load_moisture
    from pcs.design.power import load_power
    from pcs.hil.eco import economic_coil_target

    ref = _coil_target_case(T0, W0)
    q_cab, q_int, src = ref["q"]
    _, s_t, s_r, s_w = (float(x[0]) for x in set_sensitivities(ref["T_cab_C"], ref["T_int_C"],
                                                                ref["w_cab_gkg"] / 1000.0, 850.0))
    return ref, economic_coil_target(T0, W0, 35.0, 40.0, q_cab, q_int, src, s_t, s_r, s_w, ref["gamma"],
                                     load_cabin(), load_moisture(), load_power())


def test_the_economic_coil_target_is_the_model_s_steady_optimum_at_equal_set():
    """At the benchmark's lowest level the target is a warmer coil whose steady SET (the model rolled by
    pcs.hil.steady.model_steady, an independent iteration) equals the present command's, for less power."""
    from pcs.hil.steady import model_steady

    ref, x = _coil_target(3.0, 0.07)
    assert 4.0 < x["T_coil_econ_C"] < 10.0 and x["W_bl_kgps"] > 0.07
    assert x["P_W"] < 0.99 * x["P_present_W"]
    m = model_steady(ref, x["T_coil_econ_C"], x["W_bl_kgps"], 40.0, {"T_amb_C": 35.0, "solar_Wm2": 850.0},
                     steps=30000)
    # the grid point's flow at the refined target: SET equal within 0.02 K, the power saving within 0.3 points
    assert abs(m["dSET_K"]) < 0.02
    assert m["P_all_vs_reference_pct"] == pytest.approx(100.0 * (x["P_W"] / x["P_present_W"] - 1.0), abs=0.3)


def test_the_economic_coil_target_keeps_a_cold_coil_at_full_flow():
    """In the pull-down (full flow) no warmer coil can hold the SET: the target stays at the command."""
    _, x = _coil_target(3.0, 0.15)
    assert x["T_coil_econ_C"] <= 3.25
    assert x["P_W"] <= x["P_present_W"] + 1e-6


def test_the_economic_coil_target_is_finite_on_implausible_inputs():
    """A NaN reading (a faulted sensor) gives no pull anywhere: the target is the command, inside the range."""
    from pcs.design.cabin import load_cabin
    from pcs.design.moisture import load_moisture
    from pcs.design.power import load_power
    from pcs.design.presets import load_preset
    from pcs.hil.eco import economic_coil_target

    args = dict(gamma=list(load_preset("plant")), cabin=load_cabin(), moisture=load_moisture(), power=load_power())
    for bad in range(8):
        vals = [35.0, 40.0, 0.05, 0.02, 1.2e-5, 0.25, 0.3, 0.2]
        vals[bad] = math.nan
        x = economic_coil_target(4.0, 0.07, *vals, **args)
        assert x["T_coil_econ_C"] == 4.0 and x["feasible"] == 0
    x = economic_coil_target(math.nan, math.nan, 35.0, 40.0, 0.05, 0.02, 1.2e-5, 0.25, 0.3, 0.2, **args)
    assert 2.0 <= x["T_coil_econ_C"] <= 10.0 and math.isfinite(x["T_coil_econ_C"])


def test_with_the_economizer_pcs_eco_follows_the_benchmark_s_pull_down(built_lib):
    """SC03 at 25 degC / 50 %, the first 240 s, every controller with the intake economizer: the cabin observer
    takes the cabin's cooling c_p (T_cab - T_discharge) W (pcs.hil.estimator.cabin_cooling_W), not the fresh-air
    DACP, so pcs-eco does not read the purge as a free heat sink (with the DACP its door stayed open ~345 s on
    the whole cycle, its flow fell to 0.05 kg/s and its SET ran ~1 K above the benchmark's at 240-300 s)."""
    from pcs.hil.comfort import comfort_series
    from pcs.hil.estimator import cabin_cooling_W
    from pcs.plant.params import SC03_CONDITIONS

    cond = {**SC03_CONDITIONS, "T_amb_C": 25.0, "RH_amb": 0.5}
    cfg = HilConfig(backend="sqp", duration_s=240.0, conditions=cond, fresh_air="economizer")
    r = run_hil(load_cycle("sc03"), ["benchmark", "pcs-eco"], cfg)
    b, e = r["runs"]["benchmark"]["ts"], r["runs"]["pcs-eco"]["ts"]
    # recirculation: the cabin's cooling is the DACP, bit for bit; fresh air: the DACP is the coil's side
    shut, warm = b["f_fresh"] == 0.0, (b["f_fresh"] == 1.0) & (b["T_cab_C"] > b["T_amb_C"])
    cool = cabin_cooling_W(b["T_cab_C"], b["T_discharge_C"], b["W_bl_kgps"])
    assert np.array_equal(cool[shut], b["DACP_W"][shut])
    assert np.any(warm) and np.all(cool[warm] > b["DACP_W"][warm])  # a cabin warmer than the outside air
    assert np.sum(e["f_fresh"]) * 0.1 < 1.3 * np.sum(b["f_fresh"]) * 0.1
    s_b, s_e = (comfort_series(ts, cond)["SET_C"] for ts in (b, e))
    assert np.max(s_e[-60:] - s_b[-60:]) < 0.3
