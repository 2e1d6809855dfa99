"""The occupants' comfort in every HIL result (pcs.hil.comfort) and the equal-comfort yardstick
(pcs.hil.equal_comfort): metrics against pythermalcomfort on hand-made cases, the fog margin by hand,
ISO 7730's range flagged, and the search on a short cycle."""

import math

import numpy as np
import pytest

from pcs.hil.comfort import COMFORT_KEYS, DEFAULT_COMFORT, ComfortModel, comfort_series, comfort_summary
from pcs.paths import setup_caches

setup_caches()


def _ts(n=3000, T_cab=25.0, T_int=25.0, RH=0.5, T_amb=30.0, speed=0.0, W=0.1, latent=100.0):
    return {"t_s": np.arange(n) * 0.1, "T_cab_C": np.full(n, T_cab), "T_int_C": np.full(n, T_int),
            "RH_cab": np.full(n, RH), "W_bl_kgps": np.full(n, W), "T_amb_C": np.full(n, T_amb),
            "speed_kmh": np.full(n, speed), "Q_latent_W": np.full(n, latent)}


def test_library_is_the_pinned_one_and_matches_its_documented_values():
    from pythermalcomfort.models import pmv_ppd_iso, set_tmp

    assert set_tmp(tdb=25, tr=25, v=0.1, rh=50, met=1.2, clo=0.5).set == pytest.approx(24.3, abs=0.05)
    r = pmv_ppd_iso(tdb=25, tr=25, vr=0.1, rh=50, met=1.2, clo=0.5)
    assert r.pmv == pytest.approx(0.08, abs=0.01) and r.ppd == pytest.approx(5.1, abs=0.1)


def test_metrics_are_pythermalcomfort_on_the_stated_assumptions():
    from pythermalcomfort.models import pmv_ppd_iso, set_tmp
    from pythermalcomfort.clothing import clo_dynamic_iso
    from pythermalcomfort.environment import v_relative

    m = DEFAULT_COMFORT
    s = comfort_series(_ts(), {"solar_Wm2": 0.0})
    vr = v_relative(m.v_air_ms, m.met)
    pmv = pmv_ppd_iso(tdb=25.0, tr=25.0, vr=vr, rh=50.0, met=m.met, clo=clo_dynamic_iso(m.clo, m.met, m.v_air_ms),
                      limit_inputs=False, round_output=False)
    st = set_tmp(tdb=25.0, tr=25.0, v=m.v_air_ms, rh=50.0, met=m.met, clo=m.clo, position="sitting",
                 limit_inputs=False, round_output=False)
    assert s["PMV"] == pytest.approx(float(pmv.pmv), abs=1e-9)
    assert s["SET_C"] == pytest.approx(float(st.set), abs=1e-9)
    assert s["T_r_C"] == pytest.approx(25.0) and np.all(s["PMV_valid"]) and np.all(s["SET_valid"])
    # pinned: 25 degC air and radiant, 50 % RH, 0.2 m/s, met 1.2, clo 0.6 seated (values of the pinned
    # pythermalcomfort 4.8.1; a neutral occupant: PMV ~ -0.1, SET ~ the air temperature)
    assert s["PMV"][0] == pytest.approx(-0.0973, abs=0.002)
    assert s["SET_C"][0] == pytest.approx(25.078, abs=0.01)
    # PPD from PMV by ISO 7730's formula
    p = float(s["PMV"][0])
    assert s["PPD_pct"][0] == pytest.approx(100.0 - 95.0 * math.exp(-0.03353 * p ** 4 - 0.2179 * p ** 2), abs=1e-6)


def test_sun_raises_the_radiant_temperature_and_the_set():
    dark = comfort_series(_ts(), {"solar_Wm2": 0.0})
    sun = comfort_series(_ts(), {"solar_Wm2": 850.0})
    d_mrt = float(sun["T_r_C"][0] - dark["T_r_C"][0])
    assert d_mrt == pytest.approx(9.07, abs=0.02)  # SolarCal, a quarter of the body sunlit through side glazing
    half = comfort_series(_ts(), {"solar_Wm2": 425.0})
    assert float(half["T_r_C"][0] - 25.0) == pytest.approx(d_mrt / 2.0, rel=1e-9)  # linear in the irradiance
    assert sun["SET_C"][0] > dark["SET_C"][0] + 1.0


def test_fog_margin_by_hand():
    from pcs.plant.cabin import t_dew, w_from_rh

    s = comfort_series(_ts(T_cab=20.0, RH=0.6, T_amb=5.0, speed=36.0), {"solar_Wm2": 0.0})
    h_out = 5.7 + 3.8 * 10.0
    t_glass = (8.0 * 20.0 + h_out * 5.0) / (8.0 + h_out)
    assert s["T_glass_C"][0] == pytest.approx(t_glass, abs=1e-9)
    assert s["fog_margin_K"][0] == pytest.approx(t_glass - t_dew(w_from_rh(20.0, 0.6)), abs=1e-6)
    assert s["fog_margin_K"][0] < 0.0  # cold glass, humid cabin: this windscreen fogs


def test_hot_cabin_is_outside_iso_7730_and_flagged():
    s = comfort_series(_ts(T_cab=35.0, T_int=40.0), {"solar_Wm2": 850.0})
    assert not np.any(s["PMV_valid"]) and np.all(np.abs(s["PMV"]) > 2.0)
    summ = comfort_summary(s, _ts(T_cab=35.0, T_int=40.0), 0.1)
    assert summ["PMV_valid_frac_last300s"] == 0.0 and summ["SET_valid_frac_last300s"] == 0.0


def test_summary_over_the_last_300_s():
    ts = _ts(n=6000)
    ts["T_cab_C"] = np.linspace(35.0, 25.0, 6000)
    ts["RH_cab"] = np.linspace(0.3, 0.5, 6000)
    s = comfort_series(ts, {"solar_Wm2": 0.0})
    out = comfort_summary(s, ts, 0.1)
    assert set(out) == set(COMFORT_KEYS)
    assert out["RH_cab_final_pct"] == pytest.approx(50.0) and out["RH_cab_max_pct"] == pytest.approx(50.0)
    assert out["E_latent_kJ"] == pytest.approx(100.0 * 600.0 / 1e3)
    assert out["T_cab_last300s_C"] == pytest.approx(np.mean(ts["T_cab_C"][-3000:]))
    last = s["t_s"] >= 300.0
    assert out["SET_last300s_C"] == pytest.approx(float(np.mean(s["SET_C"][last])))
    assert out["SET_mean_C"] == pytest.approx(float(np.mean(s["SET_C"])))     # the whole run, pull-down included
    assert out["SET_mean_C"] > out["SET_last300s_C"] + 0.9     # measured: 1.00 K warmer (a linear cooldown)
    short = comfort_summary(s, ts, 0.1, ComfortModel(window_s=60.0))
    assert short["T_cab_last300s_C"] == pytest.approx(np.mean(ts["T_cab_C"][-600:]))
    assert short["SET_last300s_C"] < out["SET_last300s_C"]  # the later window of a cooling cabin is cooler


def test_equal_comfort_search_on_a_short_cycle(built_lib):
    """pcs-warm dries and cools less: it needs a larger target for the benchmark's SET, and pays for it."""
    from pcs.bindings.controller import library_path
    from pcs.hil.equal_comfort import TOLERANCES, equal_comfort
    from pcs.hil.loop import HilConfig, run_hil
    from pcs.hil.report import summarize
    from pcs.plant.cycles import load_cycle

    backend = "sqp" if library_path("sqp").exists() else "ipopt"
    cfg = HilConfig(backend=backend, duration_s=420.0)  # longer than the 300 s window
    r = run_hil(load_cycle("sc03"), ["pcs-const", "pcs-warm"], cfg)
    summary = summarize(r, cfg.calibration())
    eq = equal_comfort(r, summary, "set")
    w = eq["controllers"]["pcs-warm"]
    assert w["converged"] and abs(w["metric"] - eq["benchmark"]) <= TOLERANCES["set"]
    assert w["scale"] > 1.0 and 1 <= w["runs"] <= 6
    above = [h for h in w["history"] if h[1] >= eq["benchmark"]]
    below = [h for h in w["history"] if h[1] < eq["benchmark"]]
    assert above and below  # bracketed: the energy at equal comfort is interpolated, not the nearest run
    assert min(h[2] for h in above + below) <= w["E_all_kJ"] <= max(h[2] for h in above + below)
    # the whole run's SET at equal comfort, interpolated between the same runs as the energy
    b_mean = summary["controllers"]["benchmark"]["SET_mean_C"]
    means = [h[5] - b_mean for h in above + below]
    assert min(means) - 1e-12 <= w["SET_mean_above_benchmark_K"] <= max(means) + 1e-12
    assert w["E_all_equal_comfort_vs_benchmark_pct"] > summary["controllers"]["pcs-warm"]["E_all_vs_benchmark_pct"]
    assert summary["controllers"]["pcs-warm"]["SET_last300s_C"] > eq["benchmark"]  # warmer before the search
    with pytest.raises(ValueError, match="unknown metric 'ppd'"):
        equal_comfort(r, summary, "ppd")
    assert math.isfinite(eq["controllers"]["pcs-const"]["E_all_equal_comfort_vs_benchmark_pct"])
    # the whole run's SET as the metric (set-run): matched on SET_mean_C, and then its mean offset is ~0
    er = equal_comfort(r, summary, "set-run", max_runs=4)
    x = er["controllers"]["pcs-warm"]
    assert er["key"] == "SET_mean_C" and er["benchmark"] == pytest.approx(b_mean)
    assert x["converged"] and abs(x["SET_mean_above_benchmark_K"]) <= TOLERANCES["set-run"]
    assert x["scale"] > 1.0
    # and the report renders it (its headline table and its closing line say which SET was matched)
    from pcs.hil.report import equal_comfort_table

    summary["equal_comfort"] = er
    text = equal_comfort_table(summary)
    assert "`SET_mean_C` equals the benchmark's" in text and "over the whole run (`set-run`)" in text


def test_comfort_series_in_blocks_equals_one_call(monkeypatch):
    """Issue 14, item 5: a long run's comfort is evaluated a block at a time (bounded memory); the blocks give
    the values of one call, including a block boundary that falls between decimated samples."""
    import pcs.hil.comfort as C

    n = 2345
    rng = np.random.default_rng(3)
    ts = _ts(n)
    ts["T_cab_C"] = 22.0 + 8.0 * rng.random(n)
    ts["RH_cab"] = 0.2 + 0.5 * rng.random(n)
    whole = comfort_series(ts, {"solar_Wm2": 400.0})
    monkeypatch.setattr(C, "_BLOCK", 7)
    blocks = comfort_series(ts, {"solar_Wm2": 400.0})
    assert whole["t_s"].size == -(-n // 10) and set(whole) == set(blocks)
    for key in whole:
        np.testing.assert_allclose(blocks[key], whole[key], rtol=0, atol=1e-12, err_msg=key)
