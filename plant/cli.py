"""``pcs`` subcommands of the plant: plant-run, speed-sensitivity, identify, cop-study.

Each is a thin wrapper: the study function returns data; the wrapper writes
JSON, CSV and figures into ``--out DIR``.
"""

import csv
import json

import numpy as np

from pcs.argtypes import integer, number
from pcs.errors import PcsError
from pcs.log import shown
from pcs.paths import project_root, setup_caches

__all__ = ["register", "cmd_plant_run", "cmd_speed_sensitivity", "cmd_identify", "cmd_cop_study"]


def _plt():
    setup_caches()
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _out(args, default):
    from pcs.outdir import claim_dir

    return claim_dir(args.out or default, args.force)


def _dump(path, data):
    from pcs.outdir import atomic_file

    with atomic_file(path) as tmp, open(tmp, "w", encoding="utf-8") as fh:
        json.dump(data, fh, indent=2)
        fh.write("\n")


def _savefig(fig, path, dpi=120):
    """``fig.savefig`` through :func:`pcs.outdir.atomic_file` (no half-written figure), then close it."""
    import matplotlib.pyplot as plt

    from pcs.outdir import atomic_file

    with atomic_file(path) as tmp:
        fig.savefig(tmp, dpi=dpi)
    plt.close(fig)


def cmd_plant_run(args):
    """Benchmark ATC on a cycle: summary.json, timeseries.csv, plant_run.png."""
    from pcs.plant.benchmark import BenchmarkController
    from pcs.plant.cycles import load_cycle
    from pcs.plant.run import run_cycle

    from dataclasses import replace

    from pcs.plant.params import DEFAULT_PARAMS

    cycle = load_cycle(args.cycle)
    out = _out(args, f"out/plant-run-{cycle.name}")
    r = run_cycle(BenchmarkController(T_set_C=args.t_set), cycle, params=replace(DEFAULT_PARAMS, fluid=args.refrigerant))
    ts = r["ts"]
    summ = dict(r["totals"])
    summ.update({"cycle": cycle.name, "cycle_source": cycle.source, "T_set_C": args.t_set, "refrigerant": args.refrigerant,
                 "T_cab_end_C": float(ts["T_cab_C"][-1]), "p_high_max_MPa_g": float(ts["p_high_MPa_g"].max()),
                 "paper_benchmark_kJ": {"E_DACE": 1378.4, "E_comp": 689.4, "E_EDF": 103.2}})
    keys = list(ts)
    from pcs.outdir import atomic_file

    with atomic_file(out / "timeseries.csv") as tmp_csv, open(tmp_csv, "w", newline="", encoding="utf-8") as fh:
        w = csv.writer(fh)
        w.writerow(keys)
        cols = [ts[k] for k in keys]
        for i in range(0, len(ts["t_s"]), max(1, args.every)):
            w.writerow([f"{c[i]:.6g}" for c in cols])
    _dump(out / "summary.json", summ)  # last: a summary means the series beside it is complete
    plt = _plt()
    fig, ax = plt.subplots(4, 1, figsize=(8, 9), sharex=True)
    t = ts["t_s"]
    ax[0].plot(t, ts["speed_kmh"], "k")
    ax[0].set_ylabel("speed [km/h]")
    ax[1].plot(t, ts["T_cab_C"], label="T_cab")
    ax[1].plot(t, ts["T_discharge_C"], label="T_discharge")
    ax[1].plot(t, ts["T_evap_C"], label="T_evap")
    ax[1].set_ylabel("[°C]")
    ax[1].legend(loc="upper right")
    ax[2].plot(t, ts["DACP_W"] / 1e3, label="DACP")
    ax[2].plot(t, ts["P_comp_W"] / 1e3, label="P_comp")
    ax[2].plot(t, ts["P_EDF_W"] / 1e3, label="P_EDF")
    ax[2].set_ylabel("[kW]")
    ax[2].legend(loc="upper right")
    ax[3].plot(t, ts["W_bl_kgps"], label="W_bl [kg/s]")
    ax[3].plot(t, ts["p_high_MPa_g"] / 10, label="p_high/10 [MPa g]")
    ax[3].set_ylabel("W_bl [kg/s], p_high/10 [MPa g]")
    ax[3].legend(loc="upper right")
    ax[3].set_xlabel("time [s]")
    fig.suptitle(f"Benchmark ATC on {cycle.name}: E_DACE {summ['E_DACE_kJ']:.0f} kJ, "
                 f"E_comp {summ['E_comp_kJ']:.0f} kJ, E_EDF {summ['E_EDF_kJ']:.0f} kJ")
    fig.tight_layout()
    _savefig(fig, out / "plant_run.png")
    print(json.dumps({k: summ[k] for k in ("E_DACE_kJ", "E_comp_kJ", "E_EDF_kJ", "E_tot_kJ")}))
    print(f"wrote {shown(out)}")


def cmd_speed_sensitivity(args):
    """Paper Fig. 3-4: speed_sensitivity.json, fig3_speed_traces.png, fig4_energy.png."""
    from pcs.plant.studies import speed_sensitivity

    out = _out(args, "out/speed-sensitivity")
    r = speed_sensitivity()
    data = {k: r[k] for k in ("speeds_kmh", "E_comp_kJ", "E_EDF_kJ", "E_tot_kJ", "DACP_max_dev_pct",
                              "E_DACE_kJ", "E_tot_drop_pct", "DACP_max_dev_pct_each")}
    data["paper_drop_pct"] = 13.6
    _dump(out / "speed_sensitivity.json", data)
    plt = _plt()
    fig, ax = plt.subplots(3, 1, figsize=(8, 8), sharex=True)
    for v, s in r["series"].items():
        ax[0].plot(s["t_s"], s["DACP_W"] / 1e3, lw=0.8, label=f"{v:.0f} km/h")
        ax[1].plot(s["t_s"], s["P_comp_W"] / 1e3, lw=0.8)
        ax[2].plot(s["t_s"], s["P_EDF_W"] / 1e3, lw=0.8)
    ax[0].set_ylabel("DACP [kW]")
    ax[0].legend(ncol=5, fontsize=7)
    ax[1].set_ylabel("P_comp [kW]")
    ax[2].set_ylabel("P_EDF [kW]")
    ax[2].set_xlabel("time [s]")
    fig.suptitle(f"Same DACP (max dev {r['DACP_max_dev_pct']:.2f} %) at constant speeds")
    fig.tight_layout()
    _savefig(fig, out / "fig3_speed_traces.png")
    fig, ax = plt.subplots(figsize=(6, 4))
    idx = np.arange(1, len(r["speeds_kmh"]) + 1)
    ax.bar(idx, r["E_comp_kJ"], label="E_comp")
    ax.bar(idx, r["E_EDF_kJ"], bottom=r["E_comp_kJ"], label="E_EDF")
    ax.set_xticks(idx, [f"{v:.0f}" for v in r["speeds_kmh"]])
    ax.set_xlabel("vehicle speed [km/h]")
    ax.set_ylabel("energy [kJ]")
    ax.set_title(f"E_tot falls {r['E_tot_drop_pct']:.1f} % from 0 to 90 km/h (paper 13.6 %)")
    ax.legend()
    fig.tight_layout()
    _savefig(fig, out / "fig4_energy.png")
    print(json.dumps({k: data[k] for k in ("E_tot_kJ", "E_tot_drop_pct", "DACP_max_dev_pct")}))
    print(f"wrote {shown(out)}")


def _identify_moisture(args):
    """``pcs identify --moisture``: the cabin moisture balance (design/moisture.py) -> moisture.json."""
    from pcs.design.moisture import MOISTURE_PRESET
    from pcs.plant.identify import identify_moisture, write_moisture_preset

    out = _out(args, "out/identify-moisture")
    r = identify_moisture()
    data = {"model": r["model"].to_dict(), "fitted_source": r["source"], "r2_condensate_validation":
            r["r2_condensate"], "r2_dw_dt_validation": r["r2_dw_dt"], "settings": r["settings"]}
    _dump(out / "moisture.json", data)
    if args.write_preset:
        write_moisture_preset(r, MOISTURE_PRESET)
        print("wrote preset design/presets/moisture.json")
    print(json.dumps({k: data[k] for k in ("model", "r2_condensate_validation", "r2_dw_dt_validation")}))
    return 0


def _identify_model(args, out, name, identify, write, preset):
    """Shared part of ``pcs identify --power`` / ``--cabin``: run (progress per run), write ``NAME.json`` into
    ``out`` (the folder the caller claimed before any run) and, with ``--write-preset``, the preset; returns
    the result."""
    from pcs.log import get

    log = get("plant.identify")
    say = lambda i, n, label: log.info("--%s: run %d/%d (%s)", name, i, n, label)  # noqa: E731
    r = identify(progress=say)
    data = {"model": r["model"].to_dict(), "validation": r["validation"], "ident_fit": r["ident_fit"],
            "settings": r["settings"]}
    _dump(out / f"{name}.json", data)
    if args.write_preset:
        write(r, preset)
        print(f"wrote preset design/presets/{name}.json")
    print(json.dumps({"model": data["model"], "validation": data["validation"]}))
    return r


def _identify_power(args):
    """``pcs identify --power``: the electric-power model of pcs-eco (design/power.py) -> power.json, figure."""
    import functools

    from pcs.design.power import POWER_PRESET
    from pcs.log import get
    from pcs.plant.identify import (edf_study, identify_power, power_predictions, power_steady_points,
                                    steady_compressor_rms, write_power_preset)

    out = _out(args, "out/identify-power")      # refuse a bad --out before minutes of study, not after them
    # The front-end fan's duty first: pcs-eco requests the duty of least compressor + fan power, so the power
    # model is identified with the plant's fan following that map (docs/design.md "pcs-eco").
    log = get("plant.identify")
    say = lambda i, n, label: log.info("--power: fan duty study, run %d/%d (%s)", i, n, label)  # noqa: E731
    study = edf_study(progress=say)
    pts = study["points"]
    _dump(out / "edf.json", {"map": study["map"].to_dict(), "worth": study["worth"],
                             "worth_all": study["worth_all"], "points": {k: v.tolist() for k, v in pts.items()}})
    plt = _plt()
    fig, ax = plt.subplots(1, 2, figsize=(11, 4))
    u_map = study["map"].duty(pts["Q_coil_W"], pts["T_amb_C"], pts["speed_kmh"])
    ax[0].plot(pts["u_opt"], u_map, ".", label="pcs-eco's map")
    ax[0].plot(pts["u_opt"], pts["u_map"], "x", ms=4, label="plant's head-pressure map")
    ax[0].plot([0.3, 1.0], [0.3, 1.0], "k--", lw=1)
    ax[0].set_xlabel("duty of least compressor + fan power [-]")
    ax[0].set_ylabel("duty [-]")
    ax[0].legend(fontsize=8)
    labels = [f"{w['speed_kmh']:g} km/h\n{w['T_amb_C']:g}/{w['T_cab_C']:g} °C" for w in study["worth"]]
    x = np.arange(len(labels))
    ax[1].bar(x - 0.2, [w["opt_vs_plant_pct"] for w in study["worth"]], 0.4, label="optimal duty")
    ax[1].bar(x + 0.2, [w["map_vs_plant_pct"] for w in study["worth"]], 0.4, label="pcs-eco's map")
    ax[1].set_xticks(x)
    ax[1].set_xticklabels(labels, fontsize=7)
    ax[1].set_ylabel("compressor + fan power vs the plant's map [%]")
    ax[1].legend(fontsize=8)
    fig.suptitle("Front-end fan duty study (steady points on the plant)")
    fig.tight_layout()
    _savefig(fig, out / "fig_edf_duty.png")

    r = _identify_model(args, out, "power", functools.partial(identify_power, edf_map=study["map"]),
                        write_power_preset, POWER_PRESET)
    print(json.dumps({"edf_map": study["map"].to_dict(), "edf_worth_all": study["worth_all"]}))
    log.info("--power: steady-state check of the compressor map's structure (192 points) ...")
    steady = steady_compressor_rms(power_steady_points(), r["model"].k_bl)
    _dump(out / "steady.json", steady)
    print(json.dumps({"steady_compressor_rms_W": steady}))
    fig, ax = plt.subplots(1, 3, figsize=(12, 4))
    g, preds = power_predictions(r["model"], r["valid_samples"])
    for a, (k, pred) in zip(ax, preds.items()):
        a.plot(g[k], pred, ".", ms=3)
        lo, hi = float(min(g[k].min(), pred.min())), float(max(g[k].max(), pred.max()))
        a.plot([lo, hi], [lo, hi], "k--", lw=1)
        a.set_xlabel(f"plant {k} [W] (3-s means)")
        a.set_ylabel("model [W]")
        a.set_title(f"{k}: R² {r['validation']['r2_' + k]:.3f}")
    fig.suptitle("Power model vs plant on the validation runs")
    fig.tight_layout()
    _savefig(fig, out / "fig_power_validation.png")
    print(f"wrote {shown(out)}")
    return 0


def _identify_cabin(args):
    """``pcs identify --cabin``: the two-node cabin model of pcs-eco (design/cabin.py) -> cabin.json, figure."""
    import numpy as np

    from pcs.design.cabin import CABIN_PRESET
    from pcs.plant.identify import identify_cabin, write_cabin_preset

    out = _out(args, "out/identify-cabin")
    r = _identify_model(args, out, "cabin", identify_cabin, write_cabin_preset, CABIN_PRESET)
    plt = _plt()
    runs = r["valid_runs"]
    fig, ax = plt.subplots(1, len(runs), figsize=(6 * len(runs), 4), squeeze=False)
    for a, s, spec in zip(ax[0], runs, r["settings"]["runs_valid"]):
        t = np.arange(len(s["T_cab_C"])) * r["settings"]["Ts_s"]
        free = r["model"].simulate(s["T_cab_C"][0], s["T_int_C"][0], s["DACP_W"], s["T_amb_C"], s["solar_Wm2"],
                                   s["n_occupants"])
        a.plot(t, s["T_cab_C"], "k", label="plant T_cab")
        a.plot(t, free, "r--", label="model, free run")
        a.set_title(f"{spec[0]} {spec[1]:g} °C, {spec[3]:g} W/m², {spec[4]} occupant(s)")
        a.set_xlabel("time [s]")
        a.set_ylabel("[°C]")
        a.legend(fontsize=8)
    fig.suptitle(f"Cabin model vs plant on the validation runs: free-run RMSE "
                 f"{r['validation']['freerun_rmse_T_cab_K']:.2f} K")
    fig.tight_layout()
    _savefig(fig, out / "fig_cabin_validation.png")
    print(f"wrote {shown(out)}")
    return 0


def cmd_identify(args):
    """Paper Sec. III-B / Fig. 5: identify.json, fig5_validation.png; optional preset."""
    from pcs.plant.identify import identify, write_preset

    chosen = [f"--{k}" for k in ("moisture", "power", "cabin") if getattr(args, k)]
    if len(chosen) > 1:
        raise PcsError(f"{' and '.join(chosen)}: choose one model to identify")
    if args.cabin:
        if args.free_cabin:
            raise PcsError("--free-cabin: not with --cabin (the cabin identification always runs the cabin free)")
        return _identify_cabin(args)
    if args.power:
        if args.free_cabin:
            raise PcsError("--free-cabin: not with --power (the power identification runs drive cycles)")
        return _identify_power(args)
    if args.moisture:
        if args.free_cabin:
            raise PcsError("--free-cabin: not with --moisture (the moisture identification holds the cabin at 26 degC)")
        return _identify_moisture(args)
    out = _out(args, "out/identify")
    r = identify(hold_cabin=not args.free_cabin)
    keys = ("gamma", "r2_dTevap", "r2_Tdischarge", "frac_at_limits", "nrmse_dTevap", "nrmse_Tdischarge",
            "freerun_rmse_Tevap_K", "T_cab_range_C", "gamma5_plus_gamma6", "ident", "settings")
    data = {k: r[k] for k in keys}
    data["paper_gamma"] = [-0.084, -0.487, -1.121, -1.730, 0.729, 0.690, -11.457]
    _dump(out / "identify.json", data)
    if args.write_preset:
        p = project_root() / "design" / "presets" / "plant.json"
        p.parent.mkdir(parents=True, exist_ok=True)
        write_preset(r, p)
        print(f"wrote preset {shown(p)}")
    v = r["valid_series"]
    s = r["s_valid"]
    plt = _plt()
    fig, ax = plt.subplots(3, 1, figsize=(8, 8), sharex=True)
    t = v["t_s"]
    ax[0].plot(t, s["T_evap_C"][20:], "k", label="plant T_evap")
    ax[0].plot(t, v["freerun_T_evap_C"], "r--", label="eq. (1) free run")
    ax[0].plot(t, s["T_evap_targ_C"][20:], "g:", label="T_evap,targ")
    ax[0].set_ylabel("[°C]")
    ax[0].legend(fontsize=8)
    ax[1].plot(t[:-1], v["meas_dT_evap_K"], "k", label="plant ΔT_evap")
    ax[1].plot(t[:-1], v["pred_dT_evap_K"], "r--", label=f"eq. (1), R² {r['r2_dTevap']:.3f}")
    ax[1].set_ylabel("ΔT_evap [K / 3 s]")
    ax[1].legend(fontsize=8)
    ax[2].plot(t, v["meas_T_discharge_C"], "k", label="plant T_discharge")
    ax[2].plot(t, v["pred_T_discharge_C"], "r--", label=f"eq. (3), R² {r['r2_Tdischarge']:.3f}")
    ax[2].set_ylabel("[°C]")
    ax[2].set_xlabel("time [s] (validation run)")
    ax[2].legend(fontsize=8)
    fig.suptitle("Control model vs plant on validation data (cf. paper Fig. 5)")
    fig.tight_layout()
    _savefig(fig, out / "fig5_validation.png")
    print(json.dumps({k: data[k] for k in ("gamma", "r2_dTevap", "r2_Tdischarge", "frac_at_limits")}))
    print(f"wrote {shown(out)}")


def cmd_cop_study(args):
    """Paper Fig. 6: cop_study.json, fig6_pcomp_estimate.png."""
    from pcs.plant.studies import cop_study

    out = _out(args, "out/cop-study")
    c = cop_study(cycle=args.cycle)
    data = {k: v for k, v in c.items() if not isinstance(v, np.ndarray)}
    _dump(out / "cop_study.json", data)
    plt = _plt()
    fig, ax = plt.subplots(3, 1, figsize=(8, 7), sharex=True)
    ax[0].plot(c["t_s"], c["P_comp_W"] / 1e3, "k", label="plant P_comp")
    ax[0].plot(c["t_s"], c["P_comp_est_W"] / 1e3, "r--", label="eq. (4): DACP / COP(k)")
    ax[0].set_ylabel("[kW]")
    ax[0].legend(fontsize=8)
    ax[1].plot(c["t_s"], c["P_comp_est_W"] - c["P_comp_W"], "b")
    ax[1].set_ylabel("error [W]")
    ax[2].plot(c["t_s"], c["COP_ctrl"], "g")
    ax[2].set_ylabel("COP = DACP/P_comp (3 s)")
    ax[2].set_xlabel("time [s]")
    fig.suptitle(f"Eq. (4) on the benchmark run: energy error {c['energy_err_pct']:+.2f} %, "
                 f"RMSE {c['rmse_W']:.0f} W")
    fig.tight_layout()
    _savefig(fig, out / "fig6_pcomp_estimate.png")
    print(json.dumps(data))
    print(f"wrote {shown(out)}")


def register(sub):
    """Add the plant's subcommands to the ``pcs`` parser's subparsers."""
    from pcs.outdir import add_force_argument
    from pcs.plant.cycles import bundled_cycles

    p = sub.add_parser("plant-run", help="benchmark ATC on a drive cycle (summary.json, timeseries.csv, figure)")
    p.add_argument("--cycle", default="sc03",
                   help=f"bundled cycle ({', '.join(bundled_cycles())}) or a time_s,speed_kmh CSV")
    p.add_argument("--out", default=None, help="output folder (default out/plant-run-CYCLE)")
    add_force_argument(p)
    from pcs.plant.params import REFRIGERANTS

    p.add_argument("--refrigerant", default=REFRIGERANTS[0], choices=REFRIGERANTS,
                   help=f"refrigerant of the plant: {', '.join(REFRIGERANTS)} (default {REFRIGERANTS[0]})")
    p.add_argument("--t-set", type=number(15.0, 35.0), default=23.0, help="cabin set point, degC")
    p.add_argument("--every", type=integer(1, 100000), default=1, help="write every n-th 0.1 s sample to the CSV")
    p.set_defaults(func=cmd_plant_run)

    p = sub.add_parser("speed-sensitivity", help="paper Fig. 3-4: energy at constant speeds 0..90 km/h")
    p.add_argument("--out", default=None, help="output folder (default out/speed-sensitivity)")
    add_force_argument(p)
    p.set_defaults(func=cmd_speed_sensitivity)

    p = sub.add_parser("identify", help="paper Sec. III-B: identify gamma of eq. (1), (3) on the plant "
                                        "(--moisture: the cabin moisture balance of the humidity bound; --power: the electric-power model; --cabin: the cabin model)")
    p.add_argument("--moisture", action="store_true",
                   help="identify the cabin moisture balance instead (design/moisture.py; design/presets/moisture.json)")
    p.add_argument("--power", action="store_true",
                   help="identify the electric-power model of pcs-eco instead (design/power.py; "
                        "design/presets/power.json)")
    p.add_argument("--cabin", action="store_true",
                   help="identify the two-node cabin model of pcs-eco instead (design/cabin.py; "
                        "design/presets/cabin.json)")
    p.add_argument("--out", default=None, help="output folder (default out/identify, out/identify-moisture, "
                                               "out/identify-power, out/identify-cabin)")
    add_force_argument(p)
    p.add_argument("--write-preset", action="store_true",
                   help="write design/presets/plant.json (with --moisture: moisture.json, --power: power.json, "
                        "--cabin: cabin.json)")
    p.add_argument("--free-cabin", action="store_true", help="let the cabin run free (for comparison)")
    p.set_defaults(func=cmd_identify)

    p = sub.add_parser("cop-study", help="paper Fig. 6: eq. (4) compressor-power estimate vs the plant")
    p.add_argument("--cycle", default="sc03",
                   help=f"bundled cycle ({', '.join(bundled_cycles())}) or a time_s,speed_kmh CSV")
    p.add_argument("--out", default=None, help="output folder (default out/cop-study)")
    add_force_argument(p)
    p.set_defaults(func=cmd_cop_study)
