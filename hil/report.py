"""Outputs of the HIL run: ``summary.json``, ``timeseries.csv``, Fig. 8-11, ``report.md``.

Energies are the integrals of the plant's powers over the run (rectangle
rule at the plant step, exactly as :func:`pcs.plant.run.energy_totals`):
``E_tot = E_comp + E_EDF`` as the paper's Table I, ``E_all = E_comp + E_EDF
+ E_blower``.  The blower's electric power is the plant's cube law
``P_bl = 250 W · (W_bl / 0.15 kg/s)³`` (fan affinity law, power ∝ flow³ at
fixed system curve; 250 W at full flow from production HVAC blower data,
~20 A at 13 V; ``plant/params.py`` ``P_bl_max_W``).
"""

import json
import math

import numpy as np

from pcs.log import shown
from pcs.hil.comfort import COMFORT_KEYS, DEFAULT_COMFORT as COMFORT, comfort_series, comfort_summary
from pcs.plant.params import DEFAULT_PARAMS
from pcs.plant.run import e_all_kJ

__all__ = ["PAPER_TABLE_I", "TIMESERIES_FILES", "summarize", "write_timeseries", "write_figures", "write_report",
           "constraint_check", "SUMMARY_KEYS", "findings"]

#: Paper Table I (kJ), ACSim over SC03.
PAPER_TABLE_I = {
    "benchmark": {"E_DACE_kJ": 1378.4, "E_comp_kJ": 689.4, "E_EDF_kJ": 103.2, "E_tot_kJ": 792.6},
    "pcs-const": {"E_DACE_kJ": 1377.7, "E_comp_kJ": 653.4, "E_EDF_kJ": 100.6, "E_tot_kJ": 754.0},
    "pcs-speed": {"E_DACE_kJ": 1392.0, "E_comp_kJ": 647.2, "E_EDF_kJ": 100.6, "E_tot_kJ": 747.8},
}

#: Keys of every controller's entry in ``summary.json``.
SUMMARY_KEYS = (
    "E_DACE_kJ", "E_comp_kJ", "E_EDF_kJ", "E_blower_kJ", "E_tot_kJ", "E_tot_vs_benchmark_pct",
    "E_all_kJ", "E_all_vs_benchmark_pct", "E_DACE_vs_benchmark_pct", "T_cab_final_C",
    "T_cab_max_above_benchmark_C", "dacp_rmse_W", "constraint_violations", "solve_us_median", "solve_us_max",
) + COMFORT_KEYS

_LABELS = {"benchmark": "benchmark", "pcs-const": "PCS, β = 1", "pcs-speed": "PCS, speed-dependent β",
           "pcs-warm": "PCS + warm coil, β = 1", "pcs-warm-speed": "PCS + warm coil, speed-dependent β",
           "pcs-eco": "PCS economic (pcs-eco)"}
_COLORS = {"benchmark": "k", "pcs-const": "tab:blue", "pcs-speed": "tab:red", "pcs-warm": "tab:green",
           "pcs-warm-speed": "tab:orange", "pcs-eco": "tab:purple"}


def _energy(ts, key, dt):
    return float(np.sum(ts[key]) * dt / 1e3)


def constraint_check(run, calib, dt_s=DEFAULT_PARAMS.dt_s, tol=1e-6, tol_state_K=0.0, rate_limited=True):
    """Count constraint violations of one run at the control instants.

    Checked at every control step k (the control log of :class:`pcs.hil.log.ControlLog`):

    * commands: W_bl_min <= W_bl,cmd <= W_bl_max; |W_bl,cmd − W_bl,meas| <= ΔW_max;
      T_targ_min <= T_evap,targ <= T_targ_max (tolerance ``tol``);
    * plant state (from k >= 1): T_evap >= T_evap_min − ``tol_state_K``; for the
      PCS controllers also T_evap(k) <= T̄_evap(1|k−1) + ``tol_state_K``
      (the humidity requirement's bound of one step earlier, before the
      tightening by the coil-model error that the controller saw).

    ``rate_limited=False`` (the benchmark, which has no rate bound): the rate
    is reported as not applicable, its excursions counted apart
    (``dW_bl_rate_excursions``) and left out of ``total``.

    Returns
    -------
    (dict, float)
        ``total`` and the count per constraint; the largest excess of the plant's
        coil over the humidity requirement's bound, K (0 if none).
    """
    c = run["ctrl"]
    w_cmd = c["W_bl_cmd_kgps"]
    w_meas = c["W_bl_kgps"]
    tt = c["T_evap_targ_C"]
    te = c["T_evap_C"]
    w_lo, w_hi = calib["W_bl_min_kgps"], calib["W_bl_max_kgps"]
    t_lo, t_hi = calib["T_targ_min_C"], calib["T_targ_max_C"]
    out = {
        "W_bl_cmd_range": int(np.sum((w_cmd < w_lo - tol) | (w_cmd > w_hi + tol))),
        "dW_bl_rate": int(np.sum(np.abs(w_cmd - w_meas) > calib["dW_bl_max_kgps"] + tol)),
        "T_evap_targ_range": int(np.sum((tt < t_lo - tol) | (tt > t_hi + tol))),
        "T_evap_min": int(np.sum(te[1:] < calib["T_evap_min_C"] - tol_state_K)),
    }
    over = 0.0
    if "T_evap_bound_1_C" in c:  # the humidity requirement itself (the controller saw it tightened)
        out["T_evap_max"] = int(np.sum(te[1:] > c["T_evap_bound_1_C"][:-1] + tol_state_K))
        if te.size > 1:
            over = float(max(np.max(te[1:] - c["T_evap_bound_1_C"][:-1]), 0.0))
    if not rate_limited:
        out["dW_bl_rate_excursions"] = out.pop("dW_bl_rate")
    out["total"] = int(sum(v for k, v in out.items() if k != "dW_bl_rate_excursions"))
    if not rate_limited:
        out["dW_bl_rate"] = "not applicable (the benchmark has no rate limit)"
    return out, over


def _dacp_rmse(run, p_targ_3s_W, dt_s, Ts_s):
    from pcs.hil.preview import benchmark_target

    d = benchmark_target(run["ts"]["DACP_W"], dt_s, Ts_s)
    n = min(d.size, p_targ_3s_W.size)
    return float(np.sqrt(np.mean((d[:n] - p_targ_3s_W[:n]) ** 2)))


def comfort_of(result):
    """The comfort series of every controller of a run (computed once, kept in ``result["comfort"]``)."""
    if "comfort" not in result:
        cond = result["config"].conditions
        result["comfort"] = {name: comfort_series(result["runs"][name]["ts"], cond, COMFORT)
                             for name in result["controllers"]}
    return result["comfort"]


def summarize(result, calib):
    """``summary.json`` content of a :func:`pcs.hil.loop.run_hil` result.

    Parameters
    ----------
    result : dict
        From :func:`~pcs.hil.loop.run_hil`.
    calib : mapping
        The controller's bounds (``HilConfig.calibration()``).

    Returns
    -------
    dict
        ``controllers``: per controller the :data:`SUMMARY_KEYS` (kJ, %, degC,
        W, µs) plus details; ``cycle``, ``settings``, ``paper_table_I``.
    """
    dt = DEFAULT_PARAMS.dt_s
    Ts_s = result["config"].problem.Ts_s
    runs = result["runs"]
    bench = runs["benchmark"]["ts"]
    comfort = comfort_of(result)
    e_b = {}
    out = {}
    for name in result["controllers"]:
        ts = runs[name]["ts"]
        e = {k: _energy(ts, f, dt) for k, f in (("E_DACE_kJ", "DACP_W"), ("E_comp_kJ", "P_comp_W"),
                                                 ("E_EDF_kJ", "P_EDF_W"), ("E_blower_kJ", "P_blower_W"))}
        e["E_tot_kJ"] = e["E_comp_kJ"] + e["E_EDF_kJ"]
        e["E_all_kJ"] = e_all_kJ(e)
        if name == "benchmark":
            e_b = e
        s = dict(e)
        for key in ("E_tot", "E_all", "E_DACE"):
            s[f"{key}_vs_benchmark_pct"] = (e[f"{key}_kJ"] / e_b[f"{key}_kJ"] - 1.0) * 100.0
        s["T_cab_final_C"] = float(ts["T_cab_C"][-1])
        s["T_cab_final_above_benchmark_C"] = float(ts["T_cab_C"][-1] - bench["T_cab_C"][-1])
        s["T_cab_max_above_benchmark_C"] = float(np.max(ts["T_cab_C"] - bench["T_cab_C"]))
        s["dacp_rmse_W"] = _dacp_rmse(runs[name], result["p_targ_3s_W"], dt, Ts_s)
        cc, over = constraint_check(runs[name], calib, rate_limited=name != "benchmark")
        if name == "benchmark":
            s["benchmark_rate_excursions"] = cc["dW_bl_rate_excursions"]
        s["constraint_violations"] = cc["total"]
        s["T_evap_max_overshoot_K"] = over
        s["constraint_violations_by_kind"] = cc
        c = runs[name]["ctrl"]
        if name == "benchmark":
            s["solve_us_median"] = s["solve_us_max"] = None
            s["solve_note"] = "the benchmark ATC solves nothing (a blower-level schedule)"
        else:
            st = c["solve_time_s"] * 1e6
            s["solve_us_median"] = float(np.median(st))
            s["solve_us_max"] = float(st.max())
            s["solve_us_p99"] = float(np.percentile(st, 99))
            s["n_control_steps"] = int(st.size)
            s["statuses"] = {str(int(v)): int(np.sum(c["status"] == v)) for v in np.unique(c["status"])}
            s["iterations_max"] = int(c["iterations"].max())
            s["mean_T_evap_targ_C"] = float(np.mean(c["T_evap_targ_C"]))
            s["mean_W_bl_cmd_kgps"] = float(np.mean(c["W_bl_cmd_kgps"]))
            s["mean_COP_est"] = float(np.mean(c["COP"]))
        s["mean_T_evap_C"] = float(np.mean(ts["T_evap_C"]))
        s["T_evap_lowest_C"] = float(np.min(ts["T_evap_C"]))  # the plant's coil (freeze protection)
        s["mean_W_bl_kgps"] = float(np.mean(ts["W_bl_kgps"]))
        s["fresh_air_s"] = float(np.sum(ts["f_fresh"]) * dt)  # the intake door's fresh-air time (0: recirculation)
        s.update(comfort_summary(comfort[name], ts, dt, COMFORT))
        out[name] = s
    for name, s in out.items():
        b_ = out["benchmark"]
        s["E_latent_vs_benchmark_pct"] = (s["E_latent_kJ"] / b_["E_latent_kJ"] - 1.0) * 100.0
        s["SET_last300s_above_benchmark_K"] = s["SET_last300s_C"] - b_["SET_last300s_C"]
        s["PMV_last300s_above_benchmark"] = s["PMV_last300s"] - b_["PMV_last300s"]
    cfg = result["config"]
    cyc = result["cycle"]
    return {
        "cycle": cyc.name, "cycle_source": cyc.source, "duration_s": float(len(bench["t_s"]) * dt),
        "plant_dt_s": dt, "control_period_s": Ts_s,
        "settings": {
            "backend": cfg.backend if cfg.fmu is None else f"fmu ({shown(cfg.fmu)})",
            "step": "pcs_prepare + pcs_feedback" if cfg.split else "pcs_step",
            "gamma_preset": cfg.gamma_preset, "beta_map": cfg.beta_map.describe(),
            "T_evap_max_policy": cfg.humidity.describe(),
            "speed_preview": cfg.degradation.describe(), "conditions": cfg.conditions,
            "refrigerant": cfg.params.fluid, "occupants": cfg.params.n_occupants, "fresh_air": cfg.fresh_air,
            "dacp_bias_gain": cfg.bias_gain, "calib_overrides": cfg.calib,
            "comfort_model": COMFORT.to_dict(),
        },
        "controllers": out,
        "paper_table_I": PAPER_TABLE_I,
    }


def _held(values, stride):
    """A column of control-step ``values`` held over the plant steps (zero-order hold, the last value held
    past the end): ``f(a, b)`` gives rows a..b-1."""
    v = np.asarray(values, dtype=float)

    def rows(a, b):
        return v[np.minimum(np.arange(a, b) // stride, v.size - 1)]

    return rows


def _signal(ts, key):
    """A plant-rate column of ``ts``: ``f(a, b)`` gives rows a..b-1 (read a block at a time, so a series kept
    on disk is never mapped whole)."""
    def rows(a, b):
        return np.array(ts[key][a:b], dtype=float)

    return rows


def _p_all(ts):
    """The column of every electric load (compressor + front-end fan + blower), W, as :func:`_signal`."""
    def rows(a, b):
        return (np.array(ts["P_comp_W"][a:b], dtype=float) + ts["P_EDF_W"][a:b]) + ts["P_blower_W"][a:b]

    return rows


#: The control log's signals in ``timeseries.csv`` (log name, preview stage or None), as
#: ``<controller>.ctrl.<name>`` or ``<controller>.ctrl.<name>.stage<i>``: what the controller was fed and
#: returned, by the field table's names (unit suffixes included), held between control steps.
_CTRL_COLUMNS = (("COP", None), ("beta", 0), ("P_targ_W", 0), ("P_targ_bench_W", None), ("DACP_bias_W", None),
                 ("T_evap_max_C", 0), ("T_dew_cab_C", None), ("DACP_pred_W", 1), ("status", None),
                 ("fallback", None), ("iterations", None), ("solve_time_s", None),
                 ("T_evap_max_humidity_C", None), ("T_evap_bound_1_C", None), ("coil_bias_K", None),
                 ("moisture_source_kgps", None), ("T_glass_C", None))


#: Comfort series in ``timeseries.csv``, as ``<controller>.comfort.<key>``.
_COMFORT_COLUMNS = ("PMV", "PPD_pct", "SET_C", "T_r_C", "T_dew_cab_C", "T_glass_C", "fog_margin_K")


def timeseries_columns(result, dt_s=DEFAULT_PARAMS.dt_s):
    """Columns of ``timeseries.csv``: ``(n, [(header, rows), ...])``, one row per plant step.

    ``rows(a, b)`` gives a column's rows a..b-1 as a float array: the writers
    fetch a block of rows at a time, so that no column is held whole (a long
    run's series stay on disk, :class:`pcs.plant.series.SeriesStore`).

    One convention for every CSV the project writes: a column is named ``name_unit`` by the field
    table's names (``T_cab_C``, ``P_comp_W``, ``W_bl_kgps``; ``RH_cab`` and ``PMV`` are fractions or
    indices without a unit), prefixed ``<controller>.`` for a controller's signals, ``.comfort.`` for
    its comfort indices and ``.ctrl.`` for its control log (held between control steps).
    """
    runs = result["runs"]
    bench = runs["benchmark"]["ts"]
    n = len(bench["t_s"])
    stride = int(round(result["config"].problem.Ts_s / dt_s))
    cols = [("t_s", _signal(bench, "t_s")), ("speed_kmh", _signal(bench, "speed_kmh")),
            ("P_DACP_targ_W", _held(result["p_targ_3s_W"], stride))]
    for name in result["controllers"]:
        ts = runs[name]["ts"]
        for key in ts:
            if key in ("t_s", "speed_kmh", "Q_aux_W"):
                continue
            cols.append((f"{name}.{key}", _signal(ts, key)))
        cols.append((f"{name}.P_all_W", _p_all(ts)))
        cs = comfort_of(result)[name]
        every = int(round((cs["t_s"][1] - cs["t_s"][0]) / dt_s)) if cs["t_s"].size > 1 else 1
        for key in _COMFORT_COLUMNS:
            cols.append((f"{name}.comfort.{key}", _held(cs[key], every)))
        c = runs[name]["ctrl"]
        for key, stage in _CTRL_COLUMNS:
            if key in c and len(c[key]):
                label = key if stage is None else f"{key}.stage{stage}"
                vals = c[key] if stage is None else c[key][:, stage]
                cols.append((f"{name}.ctrl.{label}", _held(vals, stride)))
    return n, cols


#: Rows of ``timeseries.csv`` formatted at a time.
_CSV_ROWS = 4096
#: Rows of the MDF4 and Parquet files written at a time (a Parquet row group each): 8192 rows of the
#: default run's 137 columns are 9 MB, and asammdf and pyarrow copy a block once or twice.
_BINARY_ROWS = 8192


#: ``--format`` of the HIL time series: file name of each.
TIMESERIES_FILES = {"csv": "timeseries.csv", "mdf": "timeseries.mf4", "parquet": "timeseries.parquet"}


def _unit_of(name):
    """The unit a column's name ends in (``T_cab_C`` -> degC), for MDF's channel units."""
    base = name.rsplit(".", 1)[-1]
    for suffix, unit in (("_MPa_g", "MPa(g)"), ("_kgps", "kg/s"), ("_kmh", "km/h"), ("_rpm", "rpm"), ("_pct", "%"),
                         ("_kgkg", "kg/kg"), ("_C", "degC"), ("_W", "W"), ("_K", "K"), ("_s", "s")):
        if base.endswith(suffix):
            return unit
    return ""


def write_timeseries(result, path, fmt="csv"):
    """Write the time series (one row per plant step; the units are the names' suffixes).

    Parameters
    ----------
    fmt : {"csv", "mdf", "parquet"}
        CSV; MDF4 (asammdf: one channel group, master ``t_s``, each channel with its unit), the format
        measurement tools in the field read; or Parquet (pyarrow), one float64 column each.
    """
    n, cols = timeseries_columns(result)
    names = [h for h, _ in cols]

    def blocks(rows):
        for i in range(0, n, rows):   # a block of rows at a time: memory does not grow with the run
            yield [c(i, min(i + rows, n)) for _, c in cols]

    if fmt == "mdf":
        from asammdf import MDF, Signal

        mdf = MDF(version="4.10")
        for i, arrays in enumerate(blocks(_BINARY_ROWS)):
            if i == 0:
                mdf.append([Signal(a, arrays[0], name=h, unit=_unit_of(h)) for h, a in zip(names[1:], arrays[1:])],
                           comment="pcs simulate: HIL time series")
            else:
                mdf.extend(0, [(a, None) for a in arrays])
        mdf.save(path, overwrite=True)
        mdf.close()
        return
    if fmt == "parquet":
        import pyarrow as pa
        import pyarrow.parquet as pq

        schema = pa.schema([(h, pa.float64()) for h in names])
        with pq.ParquetWriter(path, schema) as writer:
            for arrays in blocks(_BINARY_ROWS):
                writer.write_table(pa.table(dict(zip(names, arrays)), schema=schema))
        return
    if fmt != "csv":
        raise ValueError(f"write_timeseries: unknown format {fmt!r}; choose from {', '.join(TIMESERIES_FILES)}")
    with open(path, "w", encoding="utf-8") as fh:
        fh.write(",".join(names) + "\n")
        for arrays in blocks(_CSV_ROWS):
            np.savetxt(fh, np.column_stack(arrays), delimiter=",", fmt="%.7g")


def _plt():
    from pcs.paths import setup_caches

    setup_caches()
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _save(plt, fig, title, path):
    """Title, lay out, write (PNG, 110 dpi) and close one figure."""
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    import gc

    from pcs.memory import release_freed_heap

    gc.collect()  # a figure is a web of reference cycles: free it now, not at the collector's next pass
    release_freed_heap()  # and give its buffers back (pcs.memory)


#: Most points per plant-rate line in a figure; longer runs are thinned by a whole stride (SC03's 6000
#: plant steps are drawn whole), so a 10-hour run's figures cost what a 1-hour run's do.
_PLOT_POINTS = 6000


def write_figures(result, out_dir, calib):
    """Fig. 8-11 like the paper's, as PNG files in ``out_dir``; returns their names."""
    plt = _plt()
    full = result["runs"]
    names = result["controllers"]
    k = max(1, -(-len(full["benchmark"]["ts"]["t_s"]) // _PLOT_POINTS))
    # thinned copies: a series kept on disk is read once here and not held mapped while the figures draw
    runs = {n: dict(r, ts={key: np.array(r["ts"][key][::k]) for key in r["ts"]}) for n, r in full.items()}
    bt = runs["benchmark"]["ts"]
    t = bt["t_s"]
    files = {}

    # Fig. 8: key control variables vs benchmark
    fig, ax = plt.subplots(5, 1, figsize=(8, 11), sharex=True)
    ax[0].plot(t, bt["speed_kmh"], "k")
    ax[0].set_ylabel("speed [km/h]")
    Ts_s = result["config"].problem.Ts_s
    tk = np.arange(result["p_targ_3s_W"].size) * Ts_s
    ax[1].plot(tk, result["p_targ_3s_W"] / 1e3, "k--", lw=1.2, label=f"P_DACP,targ (benchmark, {Ts_s:g} s)")
    for name in names:
        if name == "benchmark":
            continue
        ts = runs[name]["ts"]
        ax[1].plot(t, ts["DACP_W"] / 1e3, color=_COLORS[name], lw=0.8, label=_LABELS[name])
    ax[1].set_ylabel("P_DACP [kW]")
    ax[1].legend(fontsize=7, loc="upper right")
    for name in names:
        ts = runs[name]["ts"]
        ax[2].plot(t, ts["W_bl_kgps"], color=_COLORS[name], lw=0.9, label=_LABELS[name])
        ax[3].plot(t, ts["T_evap_C"], color=_COLORS[name], lw=0.9)
        c = runs[name]["ctrl"]
        ax[4].step(c["t_s"], c["T_evap_targ_C"], where="post", color=_COLORS[name], lw=0.9)
        if "T_evap_max_C" in c and name == "pcs-const":
            ax[3].step(c["t_s"], c["T_evap_max_C"][:, 0], where="post", color="r", ls=":", lw=1,
                       label="T̄_evap (pcs-const)")
    for lim in (calib["W_bl_min_kgps"], calib["W_bl_max_kgps"]):
        ax[2].axhline(lim, color="r", ls=":", lw=0.8)
    ax[2].set_ylabel("W_bl [kg/s]")
    ax[2].legend(fontsize=7, loc="upper right")
    ax[3].axhline(calib["T_evap_min_C"], color="r", ls=":", lw=0.8)
    ax[3].set_ylim(-1, 16)
    ax[3].set_ylabel("T_evap [°C]")
    if ax[3].get_legend_handles_labels()[0]:
        ax[3].legend(fontsize=7, loc="upper right")
    for lim in (calib["T_targ_min_C"], calib["T_targ_max_C"]):
        ax[4].axhline(lim, color="r", ls=":", lw=0.8)
    ax[4].set_ylabel("T_evap,targ [°C]")
    ax[4].set_xlabel("time [s]")
    _save(plt, fig, f"Fig. 8 — PCS vs benchmark on the plant, {result['cycle'].name} (key control variables)",
          out_dir / "fig8_control.png")
    files["fig8"] = "fig8_control.png"

    # Fig. 9: beta vs speed
    cfg = result["config"]
    fig, ax = plt.subplots(1, 2, figsize=(9, 3.6))
    v = np.linspace(0, max(100.0, float(bt["speed_kmh"].max())), 200)
    ax[0].plot(v, cfg.beta_map(v), "k")
    ax[0].axhline(1.0, color="0.6", lw=0.8)
    ax[0].set_xlabel("vehicle speed [km/h]")
    ax[0].set_ylabel("β [-]")
    ax[0].set_title(cfg.beta_map.describe(), fontsize=8)
    if "pcs-speed" in runs:
        c = runs["pcs-speed"]["ctrl"]
        ax[0].plot(c["speed_kmh"], c["beta"][:, 0], "r.", ms=3, label="β(0|k) used")
        ax[0].legend(fontsize=7)
        ax[1].step(c["t_s"], c["beta"][:, 0], where="post", color="r")
        ax2 = ax[1].twinx()
        ax2.plot(t, bt["speed_kmh"], color="0.6", lw=0.8)
        ax2.set_ylabel("speed [km/h]", color="0.4")
    else:  # only pcs-speed uses the map: say so rather than leave the panel blank
        ax[1].text(0.5, 0.5, "β(0|k) along the run: pcs-speed was not run\n(pcs-const and the others use β = 1)",
                   ha="center", va="center", fontsize=9, transform=ax[1].transAxes)
        ax[1].set_xticks([])
        ax[1].set_yticks([])
    ax[1].set_xlabel("time [s]")
    ax[1].set_ylabel("β(0|k) [-]")
    _save(plt, fig, "Fig. 9 — speed-dependent β", out_dir / "fig9_beta.png")
    files["fig9"] = "fig9_beta.png"

    # Fig. 10: energies and temperatures
    dt = DEFAULT_PARAMS.dt_s
    fig, ax = plt.subplots(4, 1, figsize=(8, 10), sharex=True)
    for name in names:
        ts = runs[name]["ts"]
        col = _COLORS[name]
        ax[0].plot(t, ts["P_comp_W"] / 1e3, color=col, lw=0.8, label=_LABELS[name])
        ax[1].plot(t, ts["P_EDF_W"], color=col, lw=0.8)
        ax[1].plot(t, ts["P_blower_W"], color=col, lw=0.8, ls="--")
        ax[2].plot(t, ts["T_cab_C"], color=col, lw=0.9)
        ax[2].plot(t, ts["T_discharge_C"], color=col, lw=0.6, ls="--")
        fts = full[name]["ts"]  # the energies sum every plant step, then are thinned
        # thinned copies: a line would otherwise keep the whole plant-rate sum alive
        ax[3].plot(t, np.array((np.cumsum(fts["P_comp_W"] + fts["P_EDF_W"]) * dt / 1e3)[::k]), color=col, lw=1.0)
        ax[3].plot(t, np.array((np.cumsum(fts["P_comp_W"] + fts["P_EDF_W"] + fts["P_blower_W"]) * dt / 1e3)[::k]),
                   color=col, lw=0.8, ls="--")
    ax[0].set_ylabel("P_comp [kW]")
    ax[0].legend(fontsize=7, title="colour: controller (all panels)", title_fontsize=7)
    ax[1].set_ylabel("P_EDF (—), P_blower (--) [W]")
    ax[2].set_ylabel("T_cab (—), T_discharge (--) [°C]")
    ax[3].set_ylabel("E_tot (—), E_all (--) [kJ]")
    ax[3].set_xlabel("time [s]")
    _save(plt, fig, "Fig. 10 — A/C energy and temperatures", out_dir / "fig10_energy.png")
    files["fig10"] = "fig10_energy.png"

    # Fig. 11: solve time of every control iteration
    fig, ax = plt.subplots(figsize=(8, 3.8))
    for name in names:
        if name == "benchmark":
            continue
        c = runs[name]["ctrl"]
        ax.semilogy(c["t_s"], c["solve_time_s"], ".", ms=3, color=_COLORS[name],
                    label=f"{_LABELS[name]} (max {c['solve_time_s'].max() * 1e3:.1f} ms)")
    ax.axhline(Ts_s, color="r", ls="--", label=f"{Ts_s:g} s control period")
    ax.set_xlabel("time [s]")
    ax.set_ylabel("solve time [s]")
    ax.set_title(f"Fig. 11 — solve time per control iteration ({cfg.backend} backend)")
    ax.legend(fontsize=7)
    fig.tight_layout()
    files["fig11"] = "fig11_solve_time.png"
    fig.savefig(out_dir / files["fig11"], dpi=110)
    plt.close(fig)

    # Fig. 12: the occupants' comfort (beyond the paper)
    comfort = comfort_of(result)
    fig, ax = plt.subplots(5, 1, figsize=(8, 11), sharex=True)
    for name in names:
        kc = max(1, -(-comfort[name]["t_s"].size // _PLOT_POINTS))  # thinned as the plant-rate lines
        cs = {key: v[::kc] for key, v in comfort[name].items()}
        ts, col = runs[name]["ts"], _COLORS[name]
        ax[0].plot(t, ts["T_cab_C"], color=col, lw=0.9, label=_LABELS[name])
        ax[0].plot(cs["t_s"], cs["T_dew_cab_C"], color=col, lw=0.7, ls="--")
        ax[1].plot(t, ts["RH_cab"] * 100.0, color=col, lw=0.9)
        ax[2].plot(cs["t_s"], cs["SET_C"], color=col, lw=0.9)
        ax[3].plot(cs["t_s"], cs["PMV"], color=col, lw=0.9)
        ax[4].plot(cs["t_s"], cs["fog_margin_K"], color=col, lw=0.9)
    ax[0].set_ylabel("T_cab (—), T_dew (--) [°C]")
    ax[0].legend(fontsize=7)
    ax[1].set_ylabel("cabin RH [%]")
    ax[2].set_ylabel("SET [°C]")
    ax[3].axhspan(-2.0, 2.0, color="0.9", zorder=0, label="ISO 7730 range |PMV| ≤ 2")
    ax[3].set_ylabel("PMV [-]")
    ax[3].legend(fontsize=7, loc="upper right")
    ax[4].axhline(0.0, color="r", ls=":", lw=0.8)
    ax[4].set_ylabel("fog margin [K]")
    ax[4].set_xlabel("time [s]")
    _save(plt, fig, "Fig. 12 — occupants' comfort: cabin air, humidity, SET, PMV, windscreen fog margin",
          out_dir / "fig12_comfort.png")
    files["fig12"] = "fig12_comfort.png"
    return files


def _ordering_line(c, names, title, where=""):
    """One report line: does E_tot (and E_all) fall along ``names``?"""
    parts = []
    for key, label in (("E_tot_kJ", ""), ("E_all_kJ", "with the blower (E_all): ")):
        e = [c[n][key] for n in names]
        holds = all(a > b for a, b in zip(e, e[1:]))
        parts.append(f"{label}**{'holds' if holds else 'does not hold'}**{where if not label else ''} "
                     f"({' / '.join(f'{x:.1f}' for x in e)} kJ)")
    order = " > ".join(f"E_tot({n})" for n in names)
    return f"{title} {order}: {parts[0]}; {parts[1]}."


def _fmt(x, nd=1):
    return "—" if x is None or (isinstance(x, float) and math.isnan(x)) else f"{x:.{nd}f}"


def table_i(summary):
    """Table I (markdown): this plant's numbers beside the paper's."""
    rows = ["| | E_DACE [kJ] | E_comp [kJ] | E_EDF [kJ] | E_tot [kJ] | E_blower [kJ] | E_all [kJ] | T_cab final [°C] |",
            "|---|---|---|---|---|---|---|---|"]
    for name, s in summary["controllers"].items():
        p = PAPER_TABLE_I.get(name)
        dace = f"{s['E_DACE_kJ']:.1f} ({s['E_DACE_vs_benchmark_pct']:+.1f} %)"
        tot = f"{s['E_tot_kJ']:.1f} ({s['E_tot_vs_benchmark_pct']:+.1f} %)"
        alle = f"{s['E_all_kJ']:.1f} ({s['E_all_vs_benchmark_pct']:+.1f} %)"
        rows.append(f"| **{_LABELS[name]}** — this plant | {dace} | {s['E_comp_kJ']:.1f} | {s['E_EDF_kJ']:.1f} | "
                    f"{tot} | {s['E_blower_kJ']:.1f} | {alle} | {s['T_cab_final_C']:.2f} |")
        if p:
            pb = PAPER_TABLE_I["benchmark"]
            pd = (p["E_DACE_kJ"] / pb["E_DACE_kJ"] - 1) * 100
            pt = (p["E_tot_kJ"] / pb["E_tot_kJ"] - 1) * 100
            rows.append(f"| {_LABELS[name]} — paper (ACSim) | {p['E_DACE_kJ']:.1f} ({pd:+.1f} %) | {p['E_comp_kJ']:.1f} | "
                        f"{p['E_EDF_kJ']:.1f} | {p['E_tot_kJ']:.1f} ({pt:+.1f} %) | not reported | not reported | "
                        f"{'< 1 °C above benchmark' if name == 'pcs-const' else '—'} |")
    return "\n".join(rows)


def equal_comfort_table(summary):
    """The headline (markdown): E_all of each controller at the benchmark's comfort."""
    eq = summary.get("equal_comfort")
    if not eq:
        return ("Not computed in this run (`pcs simulate --equal-comfort set|pmv|tcab|set-run`). Without it, the savings "
                "below compare controllers that deliver *different* comfort: read them with the comfort table.")
    unit = "" if eq["metric"] == "pmv" else "°C"  # SET (both views) and T_cab in degC, PMV in votes
    rows = [f"Each PCS controller's cooling target (the benchmark's DACP) scaled until its `{eq['key']}` equals the "
            f"benchmark's {eq['benchmark']:.3f}{unit} (within {eq['tolerance']:g}); pcs-eco's comfort ceiling moved "
            "instead (an offset, K); E_all = compressor + front-end fan + blower.", "",
            "| | E_all at equal comfort vs benchmark | target scaling (ceiling offset) | comfort reached | runs | E_tot at equal comfort "
            "| E_DACE at equal comfort | E_all at the paper's target (scaling 1) | SET over the whole run vs benchmark |",
            "|---|---|---|---|---|---|---|---|---|"]
    c = summary["controllers"]
    for name, x in eq["controllers"].items():
        ok = "" if x["converged"] else " (**not matched**)"
        knob = f"ceiling {x['offset_K']:+.3f} K" if x.get("knob") == "offset" else f"×{x['scale']:.4f}"
        rows.append(f"| {_LABELS[name]} | **{x['E_all_equal_comfort_vs_benchmark_pct']:+.2f} %** | {knob} | "
                    f"{x['metric']:.3f} ({x['residual']:+.3f}){ok} | {x['runs']} | "
                    f"{x['E_tot_equal_comfort_vs_benchmark_pct']:+.2f} % | {x['E_DACE_vs_benchmark_pct']:+.2f} % | "
                    f"{c[name]['E_all_vs_benchmark_pct']:+.2f} % | {x['SET_mean_above_benchmark_K']:+.3f} K |")
    if eq["metric"] == "set-run":
        rows += ["", "The search matches the mean SET over the whole run (`set-run`), so the last column is ~0 "
                 "by construction; the comfort of the last 300 s is in the comfort table."]
    else:
        rows += ["", "The search matches the last 300 s only. The last column is the mean SET over the whole run at "
                 "equal comfort (interpolated as the energies are) minus the benchmark's: a positive value is "
                 "comfort given up elsewhere in the run, mostly in the pull-down, which the headline cannot see."]
    return "\n".join(rows)


def comfort_table(summary):
    """The occupants' comfort per controller (markdown), with the assumptions and ISO 7730's range."""
    rows = ["| | E_all vs benchmark | cabin RH final / max [%] | max dew point [°C] | latent heat removed [kJ] "
            "| T_cab last 300 s [°C] | SET last 300 s [°C] | PMV / PPD last 300 s | min fog margin [K] |",
            "|---|---|---|---|---|---|---|---|---|"]
    for name, x in summary["controllers"].items():
        lat = f"{x['E_latent_kJ']:.1f}" + ("" if name == "benchmark" else f" ({x['E_latent_vs_benchmark_pct']:+.1f} %)")
        set_ = f"{x['SET_last300s_C']:.2f}" + ("" if name == "benchmark"
                                                else f" ({x['SET_last300s_above_benchmark_K']:+.2f} K)")
        pmv = f"{x['PMV_last300s']:.2f} / {x['PPD_last300s']:.0f} %"
        if x["PMV_valid_frac_last300s"] < 1.0:
            pmv += f" ({100 * (1 - x['PMV_valid_frac_last300s']):.0f} % outside ISO 7730)"
        rows.append(f"| {_LABELS[name]} | {x['E_all_vs_benchmark_pct']:+.2f} % | {x['RH_cab_final_pct']:.1f} / "
                    f"{x['RH_cab_max_pct']:.1f} | {x['T_dew_cab_max_C']:.1f} | {lat} | {x['T_cab_last300s_C']:.2f} | "
                    f"{set_} | {pmv} | {x['fog_margin_min_K']:.1f} |")
    model = summary["settings"]["comfort_model"]
    worst_pmv = min(x["PMV_valid_frac_last300s"] for x in summary["controllers"].values())
    worst_set = min(x["SET_valid_frac_last300s"] for x in summary["controllers"].values())
    rows += ["", "Comfort by pythermalcomfort (PMV/PPD: ISO 7730; SET: ASHRAE 55) from the plant's cabin air "
             "temperature and RH; assumptions: " + COMFORT.__class__(**model).describe() + ". The fog margin is "
             "the windscreen's inner-surface temperature (a steady glass node between cabin and outside air) minus "
             "the cabin dew point; fog forms below 0 K."]
    if worst_pmv < 1.0:
        rows += ["", f"**PMV outside ISO 7730.** In the last 300 s, up to {100 * (1 - worst_pmv):.0f} % of the samples "
                 "have |PMV| > 2 or an input outside ISO 7730's range (air 10–30 °C, radiant 10–40 °C): there PMV "
                 "and PPD are extrapolations of Fanger's model, shown for the comparison between controllers only."]
    if worst_set < 1.0:
        rows += ["", f"**SET outside ASHRAE 55's input range.** Up to {100 * (1 - worst_set):.0f} % of the last "
                 "300 s has air or mean radiant temperature outside 10–40 °C (the sun on the occupant raises the "
                 "radiant temperature); the SET there is the model's extrapolation, the same for every controller."]
    return "\n".join(rows)


def write_report(summary, figures, path, notes=""):
    """Write ``report.md``: Table I with the paper's numbers, the figures, and the findings.

    Parameters
    ----------
    summary : dict
        From :func:`summarize`.
    figures : dict
        From :func:`write_figures`.
    path : path
        Target file.
    notes : str
        Extra markdown (the findings, measured elsewhere) appended at the end.
    """
    s = summary
    c = s["controllers"]
    lines = [f"# HIL validation on the plant — paper Sec. IV-B, cycle {s['cycle']}", "",
             f"Cycle `{s['cycle_source']}`, {s['duration_s']:.0f} s; plant at {s['plant_dt_s']} s, controller every "
             f"{s['control_period_s']:.0f} s (ZOH); backend `{s['settings']['backend']}`; γ preset "
             f"`{s['settings']['gamma_preset']}`; speed preview {s['settings']['speed_preview']}.", "",
             "## Energy at equal comfort", "", equal_comfort_table(s), "",
             "## Comfort", "", comfort_table(s), "",
             "## Table I (the paper's view: energy at equal delivered cooling, E_DACE)", "", table_i(s), "",
             "E_tot = E_comp + E_EDF as in the paper; E_all adds the HVAC blower "
             "(P_bl = 250 W·(W_bl/0.15 kg/s)³, fan affinity law; `plant/params.py` `P_bl_max_W`).", ""]
    lines += ["## Checks", "", "| | ΔE_tot vs benchmark | ΔE_all vs benchmark | ΔE_DACE | T_cab final − benchmark | "
              "max T_cab − benchmark | DACP RMSE vs target | violations | solve median / max |",
              "|---|---|---|---|---|---|---|---|---|"]
    for name, x in c.items():
        solve = ("—" if x["solve_us_median"] is None
                 else f"{x['solve_us_median'] / 1e3:.2f} / {x['solve_us_max'] / 1e3:.2f} ms")
        lines.append(f"| {_LABELS[name]} | {x['E_tot_vs_benchmark_pct']:+.2f} % | {x['E_all_vs_benchmark_pct']:+.2f} % | "
                     f"{x['E_DACE_vs_benchmark_pct']:+.2f} % | {x['T_cab_final_above_benchmark_C']:+.2f} K | "
                     f"{x['T_cab_max_above_benchmark_C']:+.2f} K | {x['dacp_rmse_W']:.0f} W | "
                     f"{x['constraint_violations']} | {solve} |")
    names = list(c)
    for names, title, where in ((("benchmark", "pcs-const", "pcs-speed"), "Paper ordering", " on this plant"),
                                (("benchmark", "pcs-warm", "pcs-warm-speed"),
                                 "Beyond the paper (warm-coil incentive kappa_T_W_K): ordering", "")):
        if all(n in c for n in names):
            lines += ["", _ordering_line(c, names, title, where)]
    if "pcs-const" in c:
        x = c["pcs-const"]
        ok_d = abs(x["E_DACE_vs_benchmark_pct"]) <= 1.5
        ok_t = x["T_cab_final_above_benchmark_C"] < 1.0
        lines.append(f"pcs-const: E_DACE within ±1.5 % of the benchmark: **{'yes' if ok_d else 'no'}** "
                     f"({x['E_DACE_vs_benchmark_pct']:+.2f} %); final cabin less than 1 °C above: "
                     f"**{'yes' if ok_t else 'no'}** ({x['T_cab_final_above_benchmark_C']:+.2f} K).")
    lines += ["", "## Figures", ""]
    caps = {"fig12": "Fig. 12 — the occupants' comfort",
            "fig8": "Fig. 8 — key control variables vs benchmark", "fig9": "Fig. 9 — β vs speed",
            "fig10": "Fig. 10 — energies and temperatures",
            "fig11": f"Fig. 11 — solve time vs the {s['control_period_s']:g} s budget"}
    for key, fname in figures.items():
        lines += [f"![{caps[key]}]({fname})", "", f"*{caps[key]}*", ""]
    lines += ["## Settings", "", "```json", json.dumps(s["settings"], indent=2, default=str), "```", ""]
    if notes:
        lines += [notes, ""]
    del names
    with open(path, "w", encoding="utf-8") as fh:
        fh.write("\n".join(lines))


def _phase_energy(ts, t_split_s, dt_s=DEFAULT_PARAMS.dt_s):
    """E_tot and E_DACE (kJ) before and after ``t_split_s``."""
    i = int(round(t_split_s / dt_s))
    p = ts["P_comp_W"] + ts["P_EDF_W"]
    return {"E_tot_early_kJ": float(p[:i].sum() * dt_s / 1e3), "E_tot_late_kJ": float(p[i:].sum() * dt_s / 1e3),
            "E_DACE_early_kJ": float(ts["DACP_W"][:i].sum() * dt_s / 1e3),
            "E_DACE_late_kJ": float(ts["DACP_W"][i:].sum() * dt_s / 1e3)}


def findings(summary, result, t_split_s=120.0):
    """Markdown: what matches the paper, what differs and why (numbers from this run)."""
    c = summary["controllers"]
    runs = result["runs"]
    lines = ["## What matches the paper, what differs, and why", ""]
    if "benchmark" not in c:
        return ""
    b = c["benchmark"]
    pb = PAPER_TABLE_I["benchmark"]
    lines.append(f"* **Benchmark.** E_DACE {b['E_DACE_kJ']:.0f} kJ (paper {pb['E_DACE_kJ']:.0f}), E_tot "
                 f"{b['E_tot_kJ']:.0f} kJ (paper {pb['E_tot_kJ']:.0f}): the plant was calibrated towards the paper's "
                 f"benchmark row (`docs/plant.md`); the benchmark ATC is not tuned here.")
    ph = {n: _phase_energy(runs[n]["ts"], t_split_s) for n in c}
    for name in ("pcs-const", "pcs-speed"):
        if name not in c:
            continue
        x = c[name]
        d_early = ph[name]["E_tot_early_kJ"] - ph["benchmark"]["E_tot_early_kJ"]
        d_late = ph[name]["E_tot_late_kJ"] - ph["benchmark"]["E_tot_late_kJ"]
        dd_early = ph[name]["E_DACE_early_kJ"] - ph["benchmark"]["E_DACE_early_kJ"]
        dd_late = ph[name]["E_DACE_late_kJ"] - ph["benchmark"]["E_DACE_late_kJ"]
        lines.append(
            f"* **{_LABELS[name]}.** ΔE_tot {x['E_tot_vs_benchmark_pct']:+.2f} % (E_all {x['E_all_vs_benchmark_pct']:+.2f} %), "
            f"ΔE_DACE {x['E_DACE_vs_benchmark_pct']:+.2f} %. Of the E_tot difference, {d_early:+.1f} kJ fall in the "
            f"first {t_split_s:.0f} s (pull-down; ΔE_DACE there {dd_early:+.1f} kJ) and {d_late:+.1f} kJ after "
            f"(ΔE_DACE {dd_late:+.1f} kJ). Mean wall temperature {x['mean_T_evap_C']:.2f} °C (benchmark "
            f"{b['mean_T_evap_C']:.2f} °C), mean blower flow {x['mean_W_bl_kgps']:.4f} kg/s (benchmark "
            f"{b['mean_W_bl_kgps']:.4f}), latent heat removed {x['E_latent_kJ']:.0f} kJ (benchmark {b['E_latent_kJ']:.0f}); "
            f"blower energy {x['E_blower_kJ']:.1f} kJ (benchmark {b['E_blower_kJ']:.1f}).")
    n_late = int(round(200.0 / DEFAULT_PARAMS.dt_s))
    w_late = {n: float(np.mean(runs[n]["ts"]["W_bl_kgps"][-n_late:])) for n in c}
    t_late = {n: float(np.mean(runs[n]["ts"]["T_evap_C"][-n_late:])) for n in c}
    lines.append("* **Air flow towards the end of the cycle** (paper: the MPC reduces W_bl there). Mean W_bl over the "
                 "last 200 s: " + ", ".join(f"{_LABELS[n]} {w_late[n]:.4f} kg/s" for n in c) + "; mean T_evap: "
                 + ", ".join(f"{_LABELS[n]} {t_late[n]:.2f} °C" for n in c) + ".")
    if all(n in c for n in ("benchmark", "pcs-const", "pcs-speed")):
        e = [c[n]["E_tot_kJ"] for n in ("benchmark", "pcs-const", "pcs-speed")]
        if e[0] > e[1] > e[2]:
            lines.append("* **Ordering.** The paper's ordering holds on this plant.")
        else:
            lines.append("* **Ordering.** The paper's ordering does not hold in this run (an analysis of why, "
                         "measured on SC03, is in the project's docs/measurements.md).")
    return "\n".join(lines)

