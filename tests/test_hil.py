"""HIL closed loop (pcs.hil): compiled controller + physics plant, paper Sec. IV-B.

End-to-end runs use shortened cycles; the full SC03 run is in
``test_hil_bench.py`` and in the sqp-vs-ipopt comparison (which runs only
once ``libpcs_sqp.so`` is built).
"""

import json
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from pcs.bindings.controller import library_path
from pcs.hil.beta import BetaMap
from pcs.design.problem import MpcProblem
from pcs.hil.adapter import MpcAdapter
from pcs.hil.loop import HilConfig, run_hil
from pcs.hil.preview import PreviewBuilder, PreviewDegradation, TbarPolicy, benchmark_target, dew_point_C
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
    dt = np.diff(ts["t [s]"])
    assert np.allclose(dt, 0.1, atol=1e-6)
    assert len(ts["t [s]"]) == 900  # one row per plant step
    for name, s in summary["controllers"].items():
        for key, col in (("E_DACE_kJ", "DACP [W]"), ("E_comp_kJ", "P_comp [W]"), ("E_EDF_kJ", "P_EDF [W]"),
                         ("E_blower_kJ", "P_blower [W]"), ("E_all_kJ", "P_all [W]")):
            # trapezoid of the written (7-digit) powers against the summary: within 0.1 %
            e = np.trapezoid(ts[f"{name}:{col}"], ts["t [s]"]) / 1e3 + 0.05 * ts[f"{name}:{col}"][[0, -1]].sum() / 1e3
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
    t = ts["t [s]"]
    late = t >= 45.0  # after the first part of the pull-down
    err = ts["pcs-const:DACP [W]"][late] - ts["P_DACP_targ [W]"][late]
    assert abs(np.mean(err)) < 0.05 * np.mean(ts["P_DACP_targ [W]"][late])
    # the blower command respects the bounds and the rate at every control step
    w = ts["pcs-const:W_bl_cmd [kg/s]"][::30]
    assert w.min() >= 0.05 - 1e-9 and w.max() <= 0.15 + 1e-9
    # pcs-speed scales its target with β from the speed preview: β follows speed
    beta = ts["pcs-speed:ctrl.beta[0] (3 s ZOH) [-]"][::30]
    v = ts["speed [km/h]"][::30]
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
                            T_amb_C=35.0, RH_cab=0.3)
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


def test_tbar_from_dew_point_and_pull_down():
    pol = TbarPolicy()
    # cabin air at 30 degC, 40 % RH: dew point 15 degC -> bound capped at T_hi
    td = dew_point_C(30.0, 0.40)
    assert td == pytest.approx(15.0, abs=0.3)
    assert np.allclose(pol.preview(4.0, td, 10), pol.T_hi_C)
    # dry cabin: dew point 7 degC -> 2 K below it
    tb = pol.preview(4.0, 7.0, 10)
    assert tb.size == 11 and np.allclose(tb, 7.0 - pol.dew_margin_K)
    # very dry: never below T_lo
    assert np.allclose(pol.preview(2.0, 1.0, 10), pol.T_lo_C)
    # hot coil (soak): the bound only forbids warming the coil
    assert np.allclose(pol.preview(35.0, 19.0, 10), 35.0 + pol.pull_margin_K)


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
