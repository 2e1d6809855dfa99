"""``pcs simulate``: the HIL validation of paper Sec. IV-B on the plant (the project's main job).

Writes into ``--out DIR`` (atomically): ``summary.json``, ``timeseries.csv``,
``fig8_control.png``, ``fig9_beta.png``, ``fig10_energy.png``,
``fig11_solve_time.png`` and ``report.md``; with ``--faults SPEC`` also
``faults.json`` and ``faults.md`` (one faulted closed loop per fault against
the fault-free run: coil minimum, bounds, recovery, energy and comfort), whose
table is appended to ``report.md``.
"""

import json
import sys
import time
from pathlib import Path

from pcs.errors import BackendError, BuildError, PcsError

__all__ = ["register", "cmd_simulate", "check_backend", "simulate"]


def check_backend(backend):
    """Raise a clear error when ``backend`` cannot run here.

    Raises
    ------
    BackendError
        Unknown backend name.
    BuildError
        The backend's C library is not built (tells the user to run ``pcs build``).
    """
    from pcs.bindings.controller import BACKENDS, library_path

    if backend not in BACKENDS:
        raise BackendError(f"unknown backend {backend!r}; choose one of {', '.join(BACKENDS)}")
    lib = library_path(backend)
    if not lib.exists():
        raise BuildError(f"{lib} not found: the {backend!r} backend is not built; run `pcs build` "
                         f"(or choose another with --backend)")


def _parse_controllers(text):
    from pcs.hil.loop import CONTROLLERS

    names = [x.strip() for x in text.split(",") if x.strip()]
    if not names:
        raise PcsError("--controllers: empty list")
    for n in names:
        if n not in CONTROLLERS:
            raise PcsError(f"--controllers: unknown controller {n!r}; choose from {', '.join(CONTROLLERS)}")
    return names


class _Progress:
    """Terminal progress: one line per controller, updated in place on a TTY."""

    def __init__(self, stream=None, every=20):
        self.stream = stream or sys.stderr  # looked up now, not at import (it may have been replaced)
        self.every = every
        self.t0 = time.perf_counter()
        self.tty = hasattr(stream, "isatty") and stream.isatty()

    def __call__(self, name, k, n_k):
        if k % self.every and k != n_k - 1:
            return
        msg = f"pcs simulate: {name:9s} control step {k + 1:4d}/{n_k} ({time.perf_counter() - self.t0:5.1f} s)"
        if self.tty:
            self.stream.write("\r" + msg + ("\n" if k == n_k - 1 else ""))
        elif k == 0 or k == n_k - 1 or k % (self.every * 5) == 0:
            self.stream.write(msg + "\n")
        self.stream.flush()


def _faults_markdown(campaign, cycle_name):
    rows = ["# Fault injection (`pcs simulate --faults`)", "",
            f"Controller `{campaign['controller']}` on `{cycle_name}`; each fault in its own closed loop, "
            "compared with the fault-free run.  Coil: minimum plant evaporator wall; bounds: commands outside "
            "the target, rate or flow bounds; recovery: control steps after the fault's end until a fresh "
            "solution; comfort: cabin air vs the fault-free run; detected: the controller's plausibility monitor "
            "(`sensor_fault`) flagged the sensor, after how many seconds, and in how many steps in all "
            "(n/a: not a sensor fault).", "",
            "| fault | coil min degC | froze | bound viol. | fallbacks plan/rule/hold | recovered (steps) "
            "| dE_tot % | T_cab RMS dev K | T_cab max dev K | detected (s; steps) |",
            "|---|---|---|---|---|---|---|---|---|---|"]
    for o in campaign["outcomes"]:
        fb = o["fallback_steps"]
        if o.get("detected") is None:
            det = "n/a"
        elif o["detected"]:
            det = f"yes ({o['detect_s']:.0f} s; {o['flagged_steps']})"
        else:
            det = f"NO ({o['flagged_steps']})"
        rows.append(f"| `{o['fault']}` | {o['coil_min_C']:.2f} | {'YES' if o['coil_froze'] else 'no'} | "
                    f"{o['bound_violations']} | {fb['plan']}/{fb['safe_rule']}/{fb['hold']} | "
                    f"{ {True: 'yes', False: 'NO', None: 'n/a'}[o['recovered']] } ({o['recovery_steps']}) | {o['dE_tot_pct']:+.2f} | "
                    f"{o['T_cab_rms_dev_K']:.3f} | {o['T_cab_max_dev_K']:.3f} | {det} |")
    return "\n".join(rows) + "\n"


def simulate(cycle, controllers, config, out_dir, progress=None, faults=None, equal_comfort=None, force=False,
             extra_files=None, fmt="csv"):
    """Run the HIL loop and write every output into ``out_dir`` (atomically).

    Parameters
    ----------
    faults : list of pcs.hil.faults.Fault, optional
        Fault campaign on the first PCS controller of ``controllers``
        (``pcs-const`` if none): ``summary["faults"]``, ``faults.json``, ``faults.md``.
    equal_comfort : {"set", "pmv", "tcab", "set-run"}, optional
        Also find each PCS controller's E_all at the benchmark's comfort
        (:func:`pcs.hil.equal_comfort.equal_comfort`): ``summary["equal_comfort"]``,
        and the report's first table.
    force : bool
        Write into a folder of the user's, replacing only the files written
        (:func:`pcs.outdir.atomic_dir`).
    extra_files : dict, optional
        ``{name: text}`` written into the folder with the rest (``settings.toml``).
    fmt : {"csv", "mdf", "parquet"}
        Format of the time series (:func:`pcs.hil.report.write_timeseries`).

    Returns
    -------
    dict
        The summary (also written as ``summary.json``).
    """
    from pcs.design.presets import load_preset
    from pcs.hil.loop import run_hil
    from pcs.hil.report import TIMESERIES_FILES, summarize, write_figures, write_report, write_timeseries, findings
    from pcs.outdir import atomic_dir, check_target

    check_target(out_dir, force)  # before the runs: a folder it may not write is refused now, not after them
    check_backend(config.backend)
    load_preset(config.gamma_preset)  # fail early on a bad preset
    t0 = time.perf_counter()
    result = run_hil(cycle, controllers, config, progress=progress)
    wall = time.perf_counter() - t0
    calib = config.calibration()
    summary = summarize(result, calib)
    summary["wall_time_closed_loop_s"] = wall
    if equal_comfort:
        from pcs.hil.equal_comfort import equal_comfort as find_equal_comfort

        from pcs.log import get

        say = get("hil.simulate").info
        eq = find_equal_comfort(result, summary, equal_comfort, progress=say)
        summary["equal_comfort"] = eq
        for name, x in eq["controllers"].items():
            summary["controllers"][name]["E_all_equal_comfort_vs_benchmark_pct"] = x["E_all_equal_comfort_vs_benchmark_pct"]
            summary["controllers"][name]["equal_comfort_scale"] = x["scale"]
            summary["controllers"][name]["SET_mean_equal_comfort_above_benchmark_K"] = x["SET_mean_above_benchmark_K"]
    campaign = None
    if faults:
        from pcs.hil.loop import run_faults

        # the campaign's controller: the first of the paper's PCS controllers run (run_faults takes those)
        name = next((c for c in result["controllers"] if c in ("pcs-const", "pcs-speed")), "pcs-const")
        campaign = run_faults(cycle, faults, config, name, result["p_targ_3s_W"],
                              reference=result["runs"].get(name), progress=progress)
        summary["faults"] = {"controller": name, "outcomes": campaign["outcomes"]}
    with atomic_dir(out_dir, force) as tmp:
        tmp = Path(tmp)
        for name, text in (extra_files or {}).items():
            (tmp / name).write_text(text, encoding="utf-8")
        with open(tmp / "summary.json", "w", encoding="utf-8") as fh:
            json.dump(summary, fh, indent=2, default=str)
            fh.write("\n")
        write_timeseries(result, tmp / TIMESERIES_FILES[fmt], fmt)
        figs = write_figures(result, tmp, calib)
        write_report(summary, figs, tmp / "report.md", notes=findings(summary, result))
        if campaign is not None:
            md = _faults_markdown(campaign, cycle.name)
            (tmp / "faults.md").write_text(md, encoding="utf-8")
            with open(tmp / "faults.json", "w", encoding="utf-8") as fh:
                json.dump(summary["faults"], fh, indent=2)
                fh.write("\n")
            with open(tmp / "report.md", "a", encoding="utf-8") as fh:
                fh.write("\n" + md.replace("# Fault injection", "## Fault injection", 1))
    return summary


def cmd_simulate(args):
    """``pcs simulate``: HIL run of the benchmark and the PCS controllers on a cycle."""
    t_start = time.perf_counter()
    from pcs.hil.beta import BetaMap
    from pcs.log import shown
    from pcs.hil.loop import HilConfig
    from pcs.hil.preview import PreviewDegradation
    from pcs.plant.cycles import load_cycle

    controllers = _parse_controllers(args.controllers)
    check_backend(args.backend)
    cycle = load_cycle(args.cycle)
    if args.preview_noise < 0:
        raise PcsError(f"--preview-noise: must be >= 0 km/h, got {args.preview_noise:g}")
    if args.preview_horizon is not None and args.preview_horizon < 0:
        raise PcsError(f"--preview-horizon: must be >= 0 steps, got {args.preview_horizon}")
    deg = PreviewDegradation(args.preview_noise, args.preview_horizon, args.seed)
    kw = {k: v for k, v in (("amplitude", args.beta_amplitude), ("v_mid_kmh", args.beta_v_mid),
                            ("v_scale_kmh", args.beta_v_scale)) if v is not None}
    try:
        beta = BetaMap(**kw)
    except ValueError as exc:
        raise PcsError(f"--beta-*: {exc}") from None
    from dataclasses import replace

    from pcs.hil.preview import HumidityPolicy
    from pcs.plant.params import DEFAULT_PARAMS, SC03_CONDITIONS

    cond = dict(SC03_CONDITIONS)
    for key, value, lo, hi, scale, flag, unit in (("T_amb_C", args.t_amb, -30.0, 55.0, 1.0, "--t-amb", "degC"),
                                                  ("RH_amb", args.rh_amb, 0.0, 100.0, 0.01, "--rh-amb", "%"),
                                                  ("solar_Wm2", args.solar, 0.0, 1400.0, 1.0, "--solar", "W/m2")):
        if value is not None:
            if not (lo <= value <= hi):
                raise PcsError(f"{flag}: {value:g} outside {lo:g}..{hi:g} {unit}")
            cond[key] = value * scale
    if args.occupants is not None and not 1 <= args.occupants <= 5:
        raise PcsError(f"--occupants: must be 1..5, got {args.occupants}")
    if args.rh_max is not None and not 10.0 <= args.rh_max <= 100.0:
        raise PcsError(f"--rh-max: must be 10..100 %, got {args.rh_max:g}")
    params = DEFAULT_PARAMS if args.occupants is None else replace(DEFAULT_PARAMS, n_occupants=args.occupants)
    params = replace(params, fluid=args.refrigerant)
    humidity = HumidityPolicy() if args.rh_max is None else HumidityPolicy(RH_max=args.rh_max / 100.0)
    if args.fmu is not None and not Path(args.fmu).is_file():
        raise PcsError(f"--fmu: {args.fmu}: no such file (write one with `pcs export-fmu FILE.fmu`)")
    config = HilConfig(backend=args.backend, gamma_preset=args.preset, beta_map=beta, degradation=deg,
                       duration_s=args.duration, bias_gain=args.bias_gain, conditions=cond, params=params,
                       humidity=humidity, fmu=args.fmu, split=args.split, fresh_air=args.fresh_air)
    if args.split and args.fmu is not None:
        raise PcsError("--split: not with --fmu (the FMU's doStep is one whole step)")
    from pcs.hil.faults import check_faults, parse_faults

    faults = parse_faults(args.faults)
    check_faults(faults, args.duration or cycle.duration_s)
    out = Path(args.out or f"out/simulate-{cycle.name}")
    progress = None if args.quiet else _Progress()
    from pcs.cli import build_parser
    from pcs.settings import settings_text

    settings = settings_text(build_parser().pcs_subparsers["simulate"], args, "simulate")
    summary = simulate(cycle, controllers, config, out, progress=progress, faults=faults,
                       equal_comfort=args.equal_comfort, force=args.force, extra_files={"settings.toml": settings},
                       fmt=args.format)
    keys = ("E_tot_kJ", "E_tot_vs_benchmark_pct", "E_all_kJ", "E_all_vs_benchmark_pct", "E_DACE_vs_benchmark_pct",
            "T_cab_final_C", "constraint_violations")
    eq = summary.get("equal_comfort")

    def knob(x):
        return f"ceiling {x['offset_K']:+.3f} K" if x.get("knob") == "offset" else f"target x{x['scale']:.4f}"

    if eq:
        print(f"energy at equal comfort ({eq['key']} = the benchmark's {eq['benchmark']:.3f}):")
        for name, x in eq["controllers"].items():
            print(f"  {name:14s} E_all_equal_comfort_vs_benchmark_pct={x['E_all_equal_comfort_vs_benchmark_pct']:+.2f} "
                  f"({knob(x)}, {'matched' if x['converged'] else 'NOT matched'}, "
                  f"residual {x['residual']:+.3f}, {x['runs']} runs; SET over the whole run "
                  f"{x['SET_mean_above_benchmark_K']:+.3f} K vs the benchmark's)")
        print("the paper's view, energy at the benchmark's delivered cooling (E_DACE):")
    for name, s in summary["controllers"].items():
        print(f"{name:10s} " + "  ".join(f"{k}={s[k]:.2f}" if isinstance(s[k], float) else f"{k}={s[k]}"
                                         for k in keys))
    for o in summary.get("faults", {}).get("outcomes", []):
        print(f"fault {o['fault']:22s} coil_min={o['coil_min_C']:.2f}C froze={o['coil_froze']} "
              f"bound_violations={o['bound_violations']} recovered={o['recovered']} "
              f"dE_tot={o['dE_tot_pct']:+.2f}% T_cab_rms_dev={o['T_cab_rms_dev_K']:.3f}K")
    print(f"closed loop {summary['wall_time_closed_loop_s']:.1f} s, whole command {time.perf_counter() - t_start:.1f} s "
          f"wall; report in {shown(out / 'report.md')}")
    bad = [o for o in summary.get("faults", {}).get("outcomes", [])
           if o["coil_froze"] or o["bound_violations"] or o["recovered"] is False]
    return 1 if bad else None


def register(sub):
    """Add ``simulate`` to the ``pcs`` parser's subparsers."""
    from pcs.argtypes import integer, number
    from pcs.plant.cycles import DURATION_MAX_S
    from pcs.outdir import add_force_argument


    p = sub.add_parser("simulate", help="HIL validation (paper Sec. IV-B): PCS vs benchmark on the plant, Table I, Fig. 8-11")
    from pcs.bindings.controller import BACKENDS
    from pcs.hil.faults import FAULT_KINDS
    from pcs.hil.equal_comfort import METRICS as EQUAL_COMFORT_METRICS
    from pcs.hil.loop import CONTROLLERS
    from pcs.plant.cycles import bundled_cycles

    p.add_argument("--config", default=None, metavar="FILE",
                   help="settings file (a run's settings.toml): its options first, the flags typed here override them")
    p.add_argument("--cycle", default="sc03",
                   help=f"bundled cycle ({', '.join(bundled_cycles())}) or a time_s,speed_kmh CSV")
    p.add_argument("--controllers", default="benchmark,pcs-const,pcs-speed",
                   help=f"comma-separated: {', '.join(CONTROLLERS)} (the "
                        "benchmark always runs: it gives the target and pcs-eco's SET reference)")
    p.add_argument("--backend", default="sqp", choices=BACKENDS,
                   help=f"controller backend: {', '.join(BACKENDS)} (default sqp)")
    p.add_argument("--fmu", default=None, metavar="FILE.fmu",
                   help="run the PCS controllers as this exported FMU (`pcs export-fmu`) through FMPy instead of "
                        "the --backend library")
    p.add_argument("--split", action="store_true",
                   help="run each PCS step in its two phases, pcs_prepare then pcs_feedback (docs/solver.md); "
                        "the solve times reported are pcs_feedback's")
    p.add_argument("--out", default=None, help="output folder (default out/simulate-CYCLE)")
    add_force_argument(p)
    from pcs.design.presets import preset_names

    p.add_argument("--preset", default="plant",
                   help=f"gamma preset of the controller model: {', '.join(preset_names())} (default: plant)")
    p.add_argument("--duration", type=number(0.0, DURATION_MAX_S, lo_open=True), default=None,
                   help="simulated time, s (default: the cycle's)")
    p.add_argument("--preview-noise", type=number(0.0, 100.0), default=0.0,
                   help="degraded speed preview: std of Gaussian noise on future speeds, km/h (default 0: perfect)")
    p.add_argument("--preview-horizon", type=integer(0, 100), default=None,
                   help="degraded speed preview: future control steps known (default: the full horizon N_p)")
    p.add_argument("--seed", type=integer(0, 2**32 - 1), default=0, help="seed of the preview noise")
    p.add_argument("--beta-amplitude", type=number(-1.0, 1.0), default=None, help="β map amplitude a (default 0.05)")
    p.add_argument("--beta-v-mid", type=number(0.0, 250.0), default=None, help="β map mid speed v0, km/h (default 35)")
    p.add_argument("--beta-v-scale", type=number(0.0, 250.0, lo_open=True), default=None, help="β map width s, km/h (default 15)")
    p.add_argument("--bias-gain", type=number(0.0, 1.0), default=0.5,
                   help="DACP model-error filter gain, 0..1 (0 disables)")
    p.add_argument("--faults", default=None, metavar="SPEC",
                   help=f"fault campaign: comma-separated KIND@T0[+DURATION][=VALUE] (kinds: {', '.join(FAULT_KINDS)}) "
                        "or 'all'; see pcs.hil.faults")
    p.add_argument("--equal-comfort", nargs="?", const="set", default=None, choices=tuple(EQUAL_COMFORT_METRICS),
                   help="also report E_all at the benchmark's comfort: scale each PCS controller's cooling target "
                        "until its SET (default), PMV or cabin temperature over the last 300 s equals the "
                        "benchmark's (a few runs per controller); set-run: SET over the whole run")
    p.add_argument("--t-amb", type=number(-30.0, 55.0), default=None, help="ambient temperature, degC (default SC03's 35)")
    p.add_argument("--rh-amb", type=number(0.0, 100.0), default=None, help="ambient relative humidity, %% (default 40)")
    p.add_argument("--solar", type=number(0.0, 1400.0), default=None, help="solar irradiance, W/m2 (default 850)")
    p.add_argument("--occupants", type=integer(1, 5), default=None, help="occupants in the cabin, 1..5 (default 1, SC03's driver)")
    from pcs.plant.params import REFRIGERANTS

    p.add_argument("--refrigerant", default=REFRIGERANTS[0], choices=REFRIGERANTS,
                   help=f"refrigerant of the plant: {', '.join(REFRIGERANTS)} (default {REFRIGERANTS[0]})")
    p.add_argument("--rh-max", type=number(10.0, 100.0), default=None, help="cabin humidity limit of the coil bound, %% (default 60)")
    from pcs.plant.intake import FRESH_AIR_POLICIES

    p.add_argument("--fresh-air", default="recirc", choices=FRESH_AIR_POLICIES,
                   help="the intake door's policy, the same for every controller: recirc (default, the paper's "
                        "condition) or economizer (fresh air while the outside air's enthalpy is below the cabin's; "
                        "pcs.plant.intake)")
    p.add_argument("--format", default="csv", choices=("csv", "mdf", "parquet"),
                   help="format of the time series: csv (timeseries.csv, default), mdf (MDF4, timeseries.mf4, for "
                        "measurement tools) or parquet (timeseries.parquet)")
    p.add_argument("-q", "--quiet", action="store_true",
                   help="no progress on the terminal, only warnings and errors (logging WARNING)")
    p.set_defaults(func=cmd_simulate)

    q = sub.add_parser("eco-levers", help="where pcs-eco's saving comes from: each lever switched off, E_all at "
                                          "equal SET, per cycle (levers.json, levers.md, levers.png)")
    q.add_argument("--cycles", default="sc03,udds,hwfet",
                   help=f"comma-separated, of the bundled cycles {', '.join(bundled_cycles())} (default sc03,udds,hwfet)")
    q.add_argument("--t-amb", type=number(-30.0, 55.0), default=35.0, help="ambient temperature, degC (default 35)")
    q.add_argument("--rh-amb", type=number(0.0, 100.0), default=40.0, help="ambient relative humidity, %% (default 40)")
    q.add_argument("--out", default="out/eco-levers", help="output folder (default out/eco-levers)")
    add_force_argument(q)
    q.set_defaults(func=cmd_eco_levers)

    q = sub.add_parser("steady-comfort", help="steady-state power at the benchmark's steady SET: per coil target, "
                                              "the blower flow of equal SET and its power, on the plant and in "
                                              "pcs-eco's model (steady.json, steady.md, steady.png)")
    q.add_argument("--t-amb", type=number(-30.0, 55.0), default=35.0, help="ambient temperature, degC (default 35)")
    q.add_argument("--rh-amb", type=number(0.0, 100.0), default=40.0, help="ambient relative humidity, %% (default 40)")
    q.add_argument("--speed", type=number(0.0, 200.0), default=40.0, help="constant vehicle speed, km/h (default 40)")
    q.add_argument("--levels", default="0.07,0.09",
                   help="the references' blower flows (the benchmark's levels, 3 degC coil), kg/s, comma-separated "
                        "(default 0.07,0.09)")
    q.add_argument("--coils", default="3,5,7,9", help="coil targets tried, degC, comma-separated (default 3,5,7,9)")
    q.add_argument("--hold", type=number(600.0, 86400.0), default=10800.0,
                   help="hold of each reference from a soak near comfort, s (default 10800)")
    q.add_argument("--settle", type=number(600.0, 86400.0), default=7200.0,
                   help="hold of each alternative from the reference's end state, s (default 7200)")
    q.add_argument("--out", default="out/steady-comfort", help="output folder (default out/steady-comfort)")
    add_force_argument(q)
    q.set_defaults(func=cmd_steady_comfort)

    q = sub.add_parser("hindsight", help="the hindsight bound: E_all at equal comfort of the best whole-cycle plan "
                                         "(the whole cycle known in advance), replayed on the plant, per cycle, "
                                         "climate and comfort mode (hindsight.json, hindsight.md, hindsight.png, "
                                         "hindsight_series.png)")
    q.add_argument("--cycles", default="sc03,udds,hwfet",
                   help=f"comma-separated, bundled cycles ({', '.join(bundled_cycles())}) or time_s,speed_kmh CSV "
                        "files (default sc03,udds,hwfet)")
    q.add_argument("--climates", default="35/40,30/70,43/20,25/50",
                   help="comma-separated T_AMB/RH pairs, degC / %% (default 35/40,30/70,43/20,25/50: the twelve cells)")
    q.add_argument("--modes", default="every-step,both,last300",
                   help="comma-separated comfort modes: every-step, both, run, last300 (default every-step,both,last300; "
                        "see pcs.hil.hindsight)")
    q.add_argument("--learn", type=integer(0, 20), default=8,
                   help="learning passes before the offset search, at most: each replays the plan and re-identifies "
                        "the model's residuals along it, until two passes agree (default 8)")
    q.add_argument("--coast", action="store_true",
                   help="let the plan end the trip warmer than the benchmark (spend the cabin's stored coolness "
                        "at the end; default: cabin air and interior mass end no warmer, the cabin no more humid)")
    q.add_argument("--no-fan-request", action="store_true",
                   help="leave the front-end fan on the vehicle's map (default: request the priced map's duty, as "
                        "pcs-eco does)")
    q.add_argument("--duration", type=number(0.0, DURATION_MAX_S, lo_open=True), default=None,
                   help="simulated time, s (default: each cycle's)")
    q.add_argument("--door", action="store_true",
                   help="the intake door's fresh-air fraction is a lever of the plan (default: recirculation)")
    from pcs.plant.intake import FRESH_AIR_POLICIES

    q.add_argument("--fresh-air", default="recirc", choices=FRESH_AIR_POLICIES,
                   help="the benchmark's intake door: recirc (default) or economizer (pcs.plant.intake)")
    q.add_argument("--out", default="out/hindsight", help="output folder (default out/hindsight)")
    add_force_argument(q)
    q.set_defaults(func=cmd_hindsight)


def cmd_eco_levers(args):
    from pcs.hil.eco import LEVERS, lever_study, lever_markdown, plot_levers
    from pcs.outdir import atomic_dir, check_target

    check_target(args.out, args.force)

    cycles = [c.strip() for c in args.cycles.split(",") if c.strip()]
    from pcs.log import get

    say = get("hil.eco").info
    res = lever_study(cycles, {"T_amb_C": args.t_amb, "RH_amb": args.rh_amb / 100.0}, progress=say)
    with atomic_dir(args.out, args.force) as tmp:
        (tmp / "levers.json").write_text(json.dumps(res, indent=2) + "\n")
        (tmp / "levers.md").write_text(lever_markdown(res) + "\n")
        plot_levers(res, tmp / "levers.png")
    print(lever_markdown(res))
    from pcs.log import shown

    print(f"wrote {shown(Path(args.out) / 'levers.json')}, levers.md, levers.png "
          f"({len(LEVERS)} variants x {len(cycles)} cycles)")
    return 0


def _parts(text):
    """The non-empty, stripped items of a comma-separated option."""
    return [part.strip() for part in text.split(",") if part.strip()]


def _floats(flag, text):
    from pcs.errors import PcsError

    out = []
    for part in _parts(text):
        try:
            out.append(float(part))
        except ValueError:
            raise PcsError(f"{flag}: {part!r} is not a number") from None
    return out


def cmd_steady_comfort(args):
    from pcs.hil.steady import plot_steady, steady_markdown, steady_study
    from pcs.log import get, shown
    from pcs.outdir import atomic_dir, check_target

    check_target(args.out, args.force)
    levels, coils = _floats("--levels", args.levels), _floats("--coils", args.coils)
    say = get("hil.steady").info
    res = steady_study({"T_amb_C": args.t_amb, "RH_amb": args.rh_amb / 100.0}, args.speed, levels, coils,
                       hold_s=args.hold, settle_s=args.settle, progress=say)
    md = steady_markdown(res)
    with atomic_dir(args.out, args.force) as tmp:
        (tmp / "steady.json").write_text(json.dumps(res, indent=2) + "\n")
        (tmp / "steady.md").write_text(md + "\n")
        plot_steady(res, tmp / "steady.png")
    print(md)
    print(f"wrote {shown(Path(args.out) / 'steady.json')}, steady.md, steady.png "
          f"({len(levels)} references x {len(coils)} coil targets)")
    return 0


def _climates(text):
    from pcs.errors import PcsError

    out = []
    for part in _parts(text):
        try:
            t, rh = (float(x) for x in part.split("/"))
        except ValueError:
            raise PcsError(f"--climates: {part!r} is not T_AMB/RH (e.g. 35/40)") from None
        if not (-30.0 <= t <= 55.0 and 0.0 <= rh <= 100.0):
            raise PcsError(f"--climates: {part!r} outside -30..55 degC / 0..100 %")
        out.append((t, rh))
    if not out:
        raise PcsError("--climates: give at least one T_AMB/RH pair")
    return out


def cmd_hindsight(args):
    from pcs.errors import PcsError
    from pcs.hil.hindsight import MODES, hindsight, hindsight_markdown, plot_hindsight, plot_series
    from pcs.hil.loop import HilConfig, run_controller
    from pcs.log import get, shown
    from pcs.outdir import atomic_dir, check_target
    from pcs.plant.cycles import load_cycle
    from pcs.plant.params import SC03_CONDITIONS
    from pcs.progress import bar

    check_target(args.out, args.force)
    cycles = [load_cycle(c) for c in _parts(args.cycles)]
    if not cycles:
        raise PcsError("--cycles: give at least one cycle")
    climates = _climates(args.climates)
    if args.duration is not None and args.duration < 30.0:
        raise PcsError(f"--duration: at least 30 s (ten control steps) for a plan, got {args.duration:g}")
    modes = _parts(args.modes)
    for m in modes:
        if m not in MODES:
            raise PcsError(f"--modes: unknown mode {m!r}; choose from {', '.join(MODES)}")
    if not modes:
        raise PcsError("--modes: give at least one mode")
    say = get("hil.hindsight").info
    results = []
    with bar("hindsight cells", len(cycles) * len(climates) * len(modes), unit="cell") as b:
        for cyc in cycles:
            for t, rh in climates:
                config = HilConfig(conditions={**SC03_CONDITIONS, "T_amb_C": t, "RH_amb": rh / 100.0},
                                   duration_s=args.duration, fresh_air=args.fresh_air)
                bench = run_controller("benchmark", cyc, config)  # one benchmark run per cell, for every mode
                for m in modes:
                    results.append(hindsight(cyc, config, m, learn=args.learn, keep_end=not args.coast,
                                             fan_request=not args.no_fan_request, progress=say,
                                             bench=bench, door=args.door))
                    b.update(1)
    md = hindsight_markdown(results)
    with atomic_dir(args.out, args.force) as tmp:
        (tmp / "hindsight.json").write_text(json.dumps(results, indent=2) + "\n")
        (tmp / "hindsight.md").write_text(md + "\n")
        plot_hindsight(results, tmp / "hindsight.png")
        plot_series(results, tmp / "hindsight_series.png")
    print(md)
    print(f"wrote {shown(Path(args.out) / 'hindsight.json')}, hindsight.md, hindsight.png, hindsight_series.png "
          f"({len(results)} cells x modes)")
    return 0
