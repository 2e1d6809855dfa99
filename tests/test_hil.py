"""HIL closed loop (pcs.hil): compiled controller + physics plant, paper Sec. IV-B.

End-to-end runs use shortened cycles; the full SC03 run is in
``test_hil_bench.py`` and in the sqp-vs-ipopt comparison (which runs only
once ``libpcs_sqp.so`` is built).
"""

import json
import subprocess
import sys
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from pcs.bindings.controller import library_path
from pcs.hil.beta import BetaMap
from pcs.design.problem import MpcProblem
from pcs.hil.adapter import MpcAdapter
from pcs.hil.loop import HilConfig, run_hil
from pcs.hil.preview import HumidityPolicy, PreviewBuilder, PreviewDegradation, benchmark_target, dew_point_C
from pcs.hil.report import SUMMARY_KEYS
from pcs.plant.cycles import load_cycle

SQP = library_path("sqp").exists()
#: The backend the end-to-end tests use: sqp once built, else ipopt.
BACKEND = "sqp" if SQP else "ipopt"


@pytest.fixture(scope="module")
def sim(tmp_path_factory, built_lib):
    """`pcs simulate`-equivalent on the first 90 s of SC03 (hot-soak pull-down included)."""
    from pcs.hil.cli import simulate

    out = tmp_path_factory.mktemp("hil") / "sim"
    cfg = HilConfig(backend=BACKEND, duration_s=90.0)
    summary = simulate(load_cycle("sc03"), ["benchmark", "pcs-const", "pcs-speed"], cfg, out)
    return out, summary


def _csv(path):
    with open(path, encoding="utf-8") as fh:
        header = fh.readline().rstrip("\n").split(",")
    data = np.loadtxt(path, delimiter=",", skiprows=1)
    return {h: data[:, j] for j, h in enumerate(header)}


def test_outputs_written(sim):
    out, _ = sim
    for name in ("summary.json", "timeseries.csv", "report.md", "fig8_control.png", "fig9_beta.png",
                 "fig10_energy.png", "fig11_solve_time.png"):
        assert (out / name).is_file(), name
        assert (out / name).stat().st_size > 200
    text = (out / "report.md").read_text()
    assert "Table I" in text and "792.6" in text and "fig11_solve_time.png" in text
    assert not any(p.name.startswith(".sim-") for p in out.parent.iterdir())  # atomic: no leftovers


def test_summary_keys_and_consistency(sim):
    out, summary = sim
    on_disk = json.loads((out / "summary.json").read_text())
    assert set(on_disk["controllers"]) == {"benchmark", "pcs-const", "pcs-speed"}
    for name, s in on_disk["controllers"].items():
        for key in SUMMARY_KEYS:
            assert key in s, (name, key)
        assert s["E_tot_kJ"] == pytest.approx(s["E_comp_kJ"] + s["E_EDF_kJ"], rel=1e-12)
        assert s["E_all_kJ"] == pytest.approx(s["E_tot_kJ"] + s["E_blower_kJ"], rel=1e-12)
        b = on_disk["controllers"]["benchmark"]
        assert s["E_tot_vs_benchmark_pct"] == pytest.approx((s["E_tot_kJ"] / b["E_tot_kJ"] - 1) * 100, abs=1e-9)
        assert s["E_all_vs_benchmark_pct"] == pytest.approx((s["E_all_kJ"] / b["E_all_kJ"] - 1) * 100, abs=1e-9)
    pcs = on_disk["controllers"]["pcs-const"]
    assert 0 < pcs["solve_us_median"] <= pcs["solve_us_max"] < 3e6
    assert pcs["n_control_steps"] == 30


def test_energies_are_integrals_of_the_powers(sim):
    out, summary = sim
    ts = _csv(out / "timeseries.csv")
    dt = np.diff(ts["t_s"])
    assert np.allclose(dt, 0.1, atol=1e-6)
    assert len(ts["t_s"]) == 900  # one row per plant step
    for name, s in summary["controllers"].items():
        for key, col in (("E_DACE_kJ", "DACP_W"), ("E_comp_kJ", "P_comp_W"), ("E_EDF_kJ", "P_EDF_W"),
                         ("E_blower_kJ", "P_blower_W"), ("E_all_kJ", "P_all_W")):
            # trapezoid of the written (7-digit) powers against the summary: within 0.1 %
            e = np.trapezoid(ts[f"{name}.{col}"], ts["t_s"]) / 1e3 + 0.05 * ts[f"{name}.{col}"][[0, -1]].sum() / 1e3
            assert e == pytest.approx(s[key], rel=1e-3), (name, key)


def test_every_constraint_held(sim):
    _, summary = sim
    for name in ("pcs-const", "pcs-speed"):
        s = summary["controllers"][name]
        assert s["constraint_violations"] == 0, s["constraint_violations_by_kind"]
        assert set(s["statuses"]) <= {"0", "1"}, s["statuses"]


def test_closed_loop_tracks_the_benchmark_dacp(sim):
    out, summary = sim
    ts = _csv(out / "timeseries.csv")
    t = ts["t_s"]
    late = t >= 45.0  # after the first part of the pull-down
    err = ts["pcs-const.DACP_W"][late] - ts["P_DACP_targ_W"][late]
    assert abs(np.mean(err)) < 0.05 * np.mean(ts["P_DACP_targ_W"][late])
    # the blower command respects the bounds and the rate at every control step
    w = ts["pcs-const.W_bl_cmd_kgps"][::30]
    assert w.min() >= 0.05 - 1e-9 and w.max() <= 0.15 + 1e-9
    # pcs-speed scales its target with β from the speed preview: β follows speed
    beta = ts["pcs-speed.ctrl.beta.stage0"][::30]
    v = ts["speed_kmh"][::30]
    assert np.all(np.diff(beta[np.argsort(v)]) >= -1e-12)


def test_cop_estimate_is_the_3s_mean_ratio():
    """The adapter's COP(k) = mean DACP / mean P_comp over the previous 3 s."""
    seen = []

    class FakeController:
        N = 10
        problem = MpcProblem()
        calib = dict(problem.calibration(), gamma=[-0.34, -0.1, -1.6, -0.25, 0.88, 0.094, 1.98])

        def step(self, meas, preview):
            seen.append((meas, preview))
            return SimpleNamespace(dW_bl_kgps=0.0, T_evap_targ_C=5.0, status=0, iterations=1, solve_time_s=1e-4,
                                   DACP_pred_W=np.zeros(11))

    ad = MpcAdapter(FakeController(), np.full(400, 2000.0))
    pv = SimpleNamespace(speed_kmh=np.full(301, 40.0))
    rng = np.random.default_rng(1)
    dacp, pc = rng.uniform(1500, 2500, 61), rng.uniform(700, 1200, 61)
    for i in range(61):
        m = SimpleNamespace(DACP_W=dacp[i], P_comp_W=pc[i], T_evap_C=4.0, W_bl_kgps=0.1, T_cab_C=30.0,
                            T_amb_C=35.0, RH_cab=0.3, speed_kmh=40.0)
        ad.step(m, pv)
    assert len(seen) == 3  # t = 0, 3, 6 s
    assert seen[0][0]["COP"] == 2.0  # nothing measured yet
    # call i sees the measurement of plant step i-1: the window of control step 1 is calls 1..30
    assert seen[1][0]["COP"] == pytest.approx(dacp[1:31].mean() / pc[1:31].mean(), rel=1e-12)
    assert seen[2][0]["COP"] == pytest.approx(dacp[31:61].mean() / pc[31:61].mean(), rel=1e-12)
    assert len(seen[1][1]["P_targ_W"]) == 11 and len(seen[1][1]["T_evap_max_C"]) == 11


def test_benchmark_target_is_the_centred_3s_mean():
    d = np.arange(90, dtype=float)  # 9 s at 0.1 s
    p = benchmark_target(d, 0.1, 3.0)
    assert p.size == 3
    assert p[0] == pytest.approx(np.mean(d[0:15]))
    assert p[1] == pytest.approx(np.mean(d[15:45]))  # centred on t = 3 s
    assert benchmark_target(np.full(600, 1234.5), 0.1, 3.0) == pytest.approx(np.full(20, 1234.5))


def test_beta_map_below_one_slow_above_one_fast():
    b = BetaMap()
    v = np.linspace(0, 120, 121)
    beta = b(v)
    assert np.all(np.diff(beta) > 0)
    assert beta[0] < 1 - 0.9 * b.amplitude and beta[-1] > 1 + 0.9 * b.amplitude and b.amplitude > 0
    assert b(b.v_mid_kmh) == pytest.approx(1.0)
    assert np.all(np.abs(beta - 1) <= b.amplitude)
    assert np.all(BetaMap(amplitude=0.0)(v) == 1.0)
    with pytest.raises(ValueError, match="amplitude"):
        BetaMap(amplitude=1.5)


def test_humidity_bound_binds_in_a_humid_cabin_and_frees_a_dry_one():
    from pcs.design.moisture import coil_bound_C, load_moisture, w_from_rh

    model = load_moisture()
    assert dew_point_C(30.0, 0.40) == pytest.approx(15.0, abs=0.3)
    G = 4 * 45.0 / 2.45e6  # four occupants
    # the default 60 % limit: a 24 degC / 65 % cabin needs only a ~13 degC coil, above the bound's cap
    default = HumidityPolicy()
    assert default.base_C(model, 24.0, 0.65, G, 0.10, 25.0) == default.T_hi_C == 12.0
    # a 40 % limit on a 24 degC / 50 % cabin: more condensation needed -> a colder coil
    pol = HumidityPolicy(RH_max=0.40)
    humid = pol.base_C(model, 24.0, 0.50, G, 0.10, 25.0)
    expected = coil_bound_C(model, w_from_rh(24.0, 0.50), w_from_rh(24.0, 0.40), G, 0.10, pol.tau_s)
    assert humid == pytest.approx(min(max(expected - pol.coil_margin_K, pol.T_lo_C), pol.T_hi_C))
    assert pol.T_lo_C <= humid < 9.0
    # the same cabin at 30 % RH: no condensation needed, the coil may run warm
    assert pol.base_C(model, 24.0, 0.30, G, 0.10, 25.0) == pol.T_hi_C
    # a cold windscreen tightens it (dew point 3 K below the glass)
    assert default.base_C(model, 24.0, 0.55, G, 0.10, 14.0) < default.base_C(model, 24.0, 0.55, G, 0.10, 25.0)
    # a sensor dropout leaves the coil free (the MPC's inputs are checked elsewhere)
    assert pol.base_C(model, float("nan"), 0.5, G, 0.1, 25.0) == pol.T_hi_C


def test_pull_down_envelope_comes_down_and_never_ratchets_up():
    pol = HumidityPolicy()
    env = pol.envelope_C(None, 10.0, 40.0)  # hot soak: from the wall + margin
    assert env == pytest.approx(40.5)
    walls = [39.0, 38.8, 38.9, 39.5, 36.0]
    seen = [env]
    for wall in walls:
        env = pol.envelope_C(env, 10.0, wall)
        seen.append(env)
    assert all(b <= a - pol.pull_rate_K + 1e-12 or b == 10.0 for a, b in zip(seen, seen[1:]))  # always down
    assert seen[-1] <= walls[-1] + pol.pull_margin_K  # never above the wall + margin
    tb = pol.preview(10.0, env, 10)
    assert tb.size == 11 and np.all(np.diff(tb) <= 0) and tb[-1] >= 10.0
    # below the humidity bound the envelope is the bound, and a higher bound applies at once
    assert pol.envelope_C(8.0, 9.0, 5.0) == 9.0 and pol.envelope_C(9.0, 12.0, 5.0) == 12.0


@pytest.mark.parametrize("rh_max", [0.40, 1.0])
def test_humidity_bound_binds_in_the_closed_loop(built_lib, rh_max):
    """Humid 30 degC / 70 %, four occupants: with the limit the cabin stays under it, without it it does not."""
    from dataclasses import replace

    from pcs.hil.report import summarize
    from pcs.plant.params import DEFAULT_PARAMS

    cfg = HilConfig(backend=BACKEND, conditions={"T_amb_C": 30.0, "RH_amb": 0.70, "solar_Wm2": 200.0},
                    params=replace(DEFAULT_PARAMS, n_occupants=4), humidity=HumidityPolicy(RH_max=rh_max))
    r = run_hil(load_cycle("udds"), ["pcs-warm"], cfg)
    s = summarize(r, cfg.calibration())["controllers"]["pcs-warm"]
    c = r["runs"]["pcs-warm"]["ctrl"]
    if rh_max < 1.0:
        assert s["RH_cab_final_pct"] <= 100 * rh_max + 0.5, s["RH_cab_final_pct"]
        assert np.mean(c["T_evap_max_humidity_C"] < 10.0) > 0.1  # the bound binds
        assert s["T_evap_max_overshoot_K"] < 0.05  # the plant's coil follows it within 0.05 K
    else:
        assert s["RH_cab_final_pct"] > 40.5  # without the limit this cabin would exceed 40 %
        assert np.all(c["T_evap_max_humidity_C"] == HumidityPolicy().T_hi_C)
    assert s["fog_margin_min_K"] >= 3.0 and r["runs"]["pcs-warm"]["ts"]["T_evap_C"].min() >= 0.0


def test_degraded_preview():
    problem = MpcProblem()

    def builder(degradation=None):
        return PreviewBuilder(np.zeros(5), problem, 30, degradation=degradation)

    pv = SimpleNamespace(speed_kmh=np.arange(301) * 0.1)  # speed = t [km/h]
    perfect = builder().speeds(pv)
    assert perfect == pytest.approx(np.arange(11) * 3.0)
    short = builder(PreviewDegradation(horizon_steps=3)).speeds(pv)
    assert short[:4] == pytest.approx(perfect[:4]) and np.all(short[4:] == perfect[3])
    noisy = builder(PreviewDegradation(noise_kmh=5.0, seed=3)).speeds(pv)
    assert noisy[0] == perfect[0] and np.std(noisy[1:] - perfect[1:]) > 1.0 and np.all(noisy >= 0)
    # near the end of the cycle the preview is padded with the last speed
    end = builder().speeds(SimpleNamespace(speed_kmh=np.array([5.0, 6.0])))
    assert end.size == 11 and end[0] == 5.0 and np.all(end[1:] == 5.0)


@pytest.mark.parametrize("cycle", ["udds", "hwfet", "csv"])
def test_other_cycles(cycle, tmp_path, built_lib):
    if cycle == "csv":
        p = tmp_path / "ramp.csv"
        p.write_text("time_s,speed_kmh\n0,0\n20,60\n40,60\n60,0\n")
        cyc = load_cycle(p)
    else:
        cyc = load_cycle(cycle)
    cfg = HilConfig(backend=BACKEND, duration_s=45.0)
    r = run_hil(cyc, ["pcs-const"], cfg)
    from pcs.hil.report import summarize

    s = summarize(r, cfg.calibration())["controllers"]
    assert s["pcs-const"]["constraint_violations"] == 0
    assert 0 < s["pcs-const"]["E_tot_kJ"] < 2 * s["benchmark"]["E_tot_kJ"]
    assert np.all(np.isfinite(r["runs"]["pcs-const"]["ts"]["T_cab_C"]))


def test_missing_sqp_library_is_a_build_error(monkeypatch, tmp_path, capsys):
    import pcs.bindings.controller as ctl
    from pcs.cli import main
    from pcs.errors import BuildError
    from pcs.hil.cli import check_backend

    monkeypatch.setattr(ctl, "library_path", lambda backend, lib_dir=None: tmp_path / f"libpcs_{backend}.so")
    with pytest.raises(BuildError, match="pcs build"):
        check_backend("sqp")
    rc = main(["simulate", "--cycle", "sc03", "--out", str(tmp_path / "o"), "--quiet"])
    assert rc == 2
    assert "pcs build" in capsys.readouterr().err
    assert not (tmp_path / "o").exists()


def test_bad_inputs_name_the_field(tmp_path, capsys):
    from pcs.cli import main

    bad = tmp_path / "bad.csv"
    bad.write_text("time_s,speed_kmh\n0,0\n1,fast\n")
    assert main(["simulate", "--cycle", str(bad), "--backend", "ipopt", "--out", str(tmp_path / "o"), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert f"{bad}:3" in err and "speed_kmh" in err
    assert main(["simulate", "--controllers", "benchmark,mpc", "--backend", "ipopt", "--quiet"]) == 2
    assert "mpc" in capsys.readouterr().err
    for flags, name in ((["--rh-amb", "150"], "--rh-amb"), (["--occupants", "9"], "--occupants"),
                        (["--rh-max", "5"], "--rh-max"), (["--t-amb", "80"], "--t-amb")):
        with pytest.raises(SystemExit) as exc:  # validated by argparse before anything runs
            main(["simulate", "--backend", "ipopt", "--quiet", "--out", str(tmp_path / "o"), *flags])
        assert exc.value.code == 2 and f"argument {name}" in capsys.readouterr().err
    assert not (tmp_path / "o").exists()


@pytest.mark.skipif(not SQP, reason="libpcs_sqp.so not built yet (pcs build)")
def test_sqp_and_ipopt_agree_on_sc03(built_lib):
    """Full SC03: E_tot of the sqp and ipopt backends within 0.5 % for both PCS controllers."""
    cyc = load_cycle("sc03")
    e = {}
    for backend in ("sqp", "ipopt"):
        r = run_hil(cyc, ["pcs-const", "pcs-speed"], HilConfig(backend=backend))
        e[backend] = {n: r["runs"][n]["totals"]["E_tot_kJ"] for n in ("pcs-const", "pcs-speed")}
    for n in ("pcs-const", "pcs-speed"):
        assert e["sqp"][n] == pytest.approx(e["ipopt"][n], rel=5e-3), (n, e)


def test_warm_coil_extension_saves_energy_and_keeps_cooling(built_lib):
    """Beyond the paper: the warm-coil incentive (kappa_T) on a shortened SC03."""
    from pcs.hil.loop import HilConfig, run_hil
    from pcs.plant.cycles import load_cycle

    backend = "sqp" if library_path("sqp").exists() else "ipopt"
    r = run_hil(load_cycle("sc03"), controllers=("benchmark", "pcs-const", "pcs-warm"),
                config=HilConfig(backend=backend, duration_s=300.0))
    e = {n: r["runs"][n]["totals"] for n in r["runs"]}
    assert e["pcs-warm"]["E_tot_kJ"] < e["pcs-const"]["E_tot_kJ"] < e["benchmark"]["E_tot_kJ"]
    assert abs(e["pcs-warm"]["E_DACE_kJ"] / e["benchmark"]["E_DACE_kJ"] - 1) < 0.03
    te = r["runs"]["pcs-warm"]["ts"]["T_evap_C"]
    assert te[-1000:].mean() > r["runs"]["pcs-const"]["ts"]["T_evap_C"][-1000:].mean()  # the coil is warmer
    if backend == "sqp":  # the pull-down's steps at 96-105 s ran out of work units (status 12) until the QP's
        # warm start dropped its negative multipliers' constraints in place instead of starting cold
        st = r["runs"]["pcs-warm"]["ctrl"]["status"]
        assert not np.any(st == 12), np.flatnonzero(st == 12)


def _axes_report(fig):
    """(y label, has content) of every visible axes of a figure."""
    out = []
    for ax in fig.axes:
        if not ax.get_visible():
            continue
        content = bool(ax.lines or ax.images or ax.collections or ax.patches or ax.texts)
        out.append((ax.get_ylabel(), content))
    return out


def test_every_hil_figure_has_labels_and_content(built_lib, tmp_path, monkeypatch):
    """Issue 13, item 6: each figure of a short run, read from the matplotlib objects before it is closed:
    every panel has a y label and something drawn (Fig. 9's right panel says why it is empty without
    pcs-speed); Fig. 10's power panel names both lines and keeps one legend of controllers."""
    import pcs.hil.report as report

    cfg = HilConfig(backend=BACKEND, duration_s=60.0)
    r = run_hil(load_cycle("sc03"), ["pcs-const"], cfg)
    figs = {}
    real = report._save

    def keep(plt, fig, title, path):
        figs[path.name] = _axes_report(fig)
        if path.name == "fig10_energy.png":
            figs["fig10_legends"] = [ax.get_legend() is not None for ax in fig.axes]
        real(plt, fig, title, path)

    monkeypatch.setattr(report, "_save", keep)
    report.write_figures(r, tmp_path, cfg.calibration())
    assert {"fig8_control.png", "fig9_beta.png", "fig10_energy.png", "fig12_comfort.png"} <= set(figs)
    for name, axes in figs.items():
        if name == "fig10_legends":
            continue
        for ylabel, content in axes:
            assert content, (name, ylabel)
            assert ylabel.strip() and ylabel.strip() != "[W]", (name, ylabel)
    assert figs["fig10_energy.png"][1][0] == "P_EDF (—), P_blower (--) [W]"
    assert figs["fig10_legends"] == [True, False, False, False]


def test_plant_run_figure_has_every_label(tmp_path, monkeypatch):
    import pcs.plant.cli as pc
    from pcs.cli import main

    seen = {}
    real = pc._savefig

    def keep(fig, path, dpi=120):
        seen[path.name] = _axes_report(fig)
        real(fig, path, dpi)

    monkeypatch.setattr(pc, "_savefig", keep)
    assert main(["plant-run", "--cycle", "sc03", "--out", str(tmp_path / "pr")]) == 0
    assert all(y.strip() and c for y, c in seen["plant_run.png"]), seen


def test_timeseries_as_csv_mdf4_and_parquet_agree(built_lib, tmp_path):
    """Issue 13, item 5: the same columns in each format; MDF4 read back with asammdf (master t_s, units
    from the names), Parquet with pyarrow, both against the CSV (7 digits)."""
    import pyarrow.parquet as pq
    from asammdf import MDF

    from pcs.hil.report import TIMESERIES_FILES, write_timeseries

    r = run_hil(load_cycle("sc03"), ["pcs-const"], HilConfig(backend=BACKEND, duration_s=30.0))
    for fmt, name in TIMESERIES_FILES.items():
        write_timeseries(r, tmp_path / name, fmt)
    csv = _csv(tmp_path / "timeseries.csv")
    table = pq.read_table(tmp_path / "timeseries.parquet")
    assert table.column_names == list(csv)
    with MDF(tmp_path / "timeseries.mf4") as mdf:
        for col in ("pcs-const.T_cab_C", "benchmark.P_comp_W", "pcs-const.ctrl.COP", "pcs-const.comfort.SET_C"):
            sig = mdf.get(col)
            np.testing.assert_allclose(sig.timestamps, csv["t_s"], rtol=1e-6, atol=1e-9)
            np.testing.assert_allclose(sig.samples, csv[col], rtol=1e-6, atol=1e-9)
            np.testing.assert_allclose(table.column(col).to_numpy(), csv[col], rtol=1e-6, atol=1e-9)
        assert mdf.get("pcs-const.T_cab_C").unit == "degC" and mdf.get("benchmark.P_comp_W").unit == "W"


def test_a_long_run_on_disk_gives_the_results_in_memory(built_lib, tmp_path, monkeypatch):
    """Issue 14, item 5: a run whose series and control log are kept on disk (the path of a run longer than
    an hour, forced here on 60 s) gives the summary and the time-series file of the same run in memory,
    written in small blocks (CSV, MDF4, Parquet) or in one: every value equal but the measured solve times."""
    import pyarrow.parquet as pq
    from asammdf import MDF

    import pcs.hil.log as L
    import pcs.hil.report as R
    import pcs.plant.run as PR
    from pcs.plant.series import SeriesStore

    cfg = HilConfig(backend=BACKEND, duration_s=60.0)
    cyc = load_cycle("sc03")
    mem = run_hil(cyc, ["pcs-const"], cfg)
    monkeypatch.setattr(PR, "SERIES_IN_MEMORY_MAX_STEPS", 0)
    monkeypatch.setattr(L, "IN_MEMORY_MAX_STEPS", 0)
    disk = run_hil(cyc, ["pcs-const"], cfg)
    assert isinstance(disk["runs"]["pcs-const"]["ts"], SeriesStore)
    assert isinstance(disk["runs"]["pcs-const"]["ctrl"], SeriesStore)
    assert disk["runs"]["pcs-const"]["ctrl"]["status"].dtype == mem["runs"]["pcs-const"]["ctrl"]["status"].dtype
    calib = cfg.calibration()
    s_mem, s_disk = R.summarize(mem, calib), R.summarize(disk, calib)
    timed = ("solve_us_median", "solve_us_max", "solve_us_p99")
    for name in s_mem["controllers"]:
        a, b = s_mem["controllers"][name], s_disk["controllers"][name]
        assert {k: v for k, v in a.items() if k not in timed} == {k: v for k, v in b.items() if k not in timed}
    for fmt, file in R.TIMESERIES_FILES.items():
        R.write_timeseries(mem, tmp_path / f"mem-{file}", fmt)
    monkeypatch.setattr(R, "_CSV_ROWS", 97)
    monkeypatch.setattr(R, "_BINARY_ROWS", 101)
    for fmt, file in R.TIMESERIES_FILES.items():
        R.write_timeseries(disk, tmp_path / f"disk-{file}", fmt)
    a, b = _csv(tmp_path / "mem-timeseries.csv"), _csv(tmp_path / "disk-timeseries.csv")
    assert list(a) == list(b) and len(a["t_s"]) == 600
    for col in a:
        if not col.endswith("solve_time_s"):
            np.testing.assert_array_equal(a[col], b[col], err_msg=col)
    pa, pb = pq.read_table(tmp_path / "mem-timeseries.parquet"), pq.read_table(tmp_path / "disk-timeseries.parquet")
    assert pa.column_names == pb.column_names and pb.num_rows == 600
    with MDF(tmp_path / "mem-timeseries.mf4") as ma, MDF(tmp_path / "disk-timeseries.mf4") as mb:
        for col in pa.column_names[1:]:
            if not col.endswith("solve_time_s"):
                np.testing.assert_array_equal(pa.column(col).to_numpy(), pb.column(col).to_numpy(), err_msg=col)
                sa, sb = ma.get(col), mb.get(col)
                np.testing.assert_array_equal(sa.samples, sb.samples, err_msg=col)
                np.testing.assert_array_equal(sa.timestamps, sb.timestamps, err_msg=col)
    assert R.write_figures(disk, tmp_path, calib)


_RSS_PROBE = """
import resource, subprocess, sys
r = subprocess.run(sys.argv[1:], stdout=subprocess.DEVNULL)
print(r.returncode, resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss)
"""


def test_a_two_hour_run_stays_under_300_mb_in_every_process(built_lib, tmp_path):
    """Issue 14, item 5: ``pcs simulate`` on two hours of SC03 (twice the in-memory limit of the series, so
    they stream to disk) peaks under 300 MB in each of its processes (the largest of the command and its
    comfort helper, as the kernel's ``ru_maxrss`` of the children reports it).  Before the streaming, one
    hour took 429 MB; docs/reliability.md has the 10-hour figures."""
    d = np.loadtxt(Path(__file__).parents[1] / "plant" / "cycles" / "sc03.csv", delimiter=",", skiprows=1)
    t = np.concatenate([d[:, 0]] + [d[1:, 0] + k * d[-1, 0] for k in range(1, 12)])
    v = np.concatenate([d[:, 1]] + [d[1:, 1]] * 11)
    cyc = tmp_path / "sc03x12.csv"
    np.savetxt(cyc, np.c_[t, v], delimiter=",", header="time_s,speed_kmh", comments="", fmt="%g")
    pcs = Path(sys.executable).with_name("pcs")
    r = subprocess.run([sys.executable, "-c", _RSS_PROBE, str(pcs), "simulate", "--cycle", str(cyc), "--controllers",
                        "benchmark,pcs-const", "--backend", BACKEND, "--out", str(tmp_path / "out"), "--quiet"],
                       capture_output=True, text=True, timeout=600)
    rc, kb = (int(x) for x in r.stdout.split())
    assert rc == 0, r.stderr[-2000:]
    assert kb < 300 * 1024, f"peak RSS {kb / 1024:.0f} MB"
    assert json.loads((tmp_path / "out" / "summary.json").read_text())["duration_s"] == pytest.approx(12 * d[-1, 0], abs=1.0)
