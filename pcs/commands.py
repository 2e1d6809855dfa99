"""Subcommands of the controller side: ``build``, ``mpc-solve``, ``simple-loop``, ``bench``."""

import json
import os
from pathlib import Path

from pcs.argtypes import integer
from pcs.bindings.controller import BACKENDS
from pcs.design.problem import MpcProblem
from pcs.eval.simple_loop import SCENARIOS
from pcs.log import get, shown
from pcs.outdir import add_force_argument, atomic_dir, check_target

__all__ = ["register"]

log = get("commands")


def _problem(args):
    return MpcProblem(gamma_preset=args.preset)


def cmd_build(args):
    """``pcs build``: CMake-build c_generated/, the callback backend and tests/c; the cffi callback module."""
    from pcs.bindings.callback import build_module
    from pcs.codegen.cli import cmake_build
    from pcs.errors import BuildError
    from pcs.paths import c_generated_dir

    if not (c_generated_dir() / "include" / "pcs_mpc.h").exists():
        raise BuildError("c_generated/ is empty: run `pcs codegen` first")
    from pcs.bindings.callback import callback_library_path

    out = cmake_build(options=args.cmake_option or ())
    # the cffi extension of the casadi backend, when the callback backend was built (PCS_BUILD_CALLBACK)
    cb = f"callback module {build_module().name}" if callback_library_path().exists() else "no callback backend"
    print(f"built into {shown(out)} (libraries in {shown(out / 'c_generated')}, test programs in "
          f"{shown(out / 'tests' / 'c')}, {cb})")
    return 0


def cmd_mpc_solve(args):
    from pcs.eval.cases import solve_cases

    n_err = 0
    for row in solve_cases(args.cases, args.backend, _problem(args)):
        n_err += "error" in row
        print(json.dumps(row), flush=True)
    if n_err:
        log.warning("%d malformed line(s)", n_err)
    return 1 if n_err else 0


def cmd_simple_loop(args):
    from pcs.bindings import Controller
    from pcs.eval.simple_loop import LOG_KEYS, plot_simple_loop, run_simple_loop, tracking_report

    check_target(args.out, args.force)

    problem = _problem(args)
    with Controller(args.backend, problem) as ctl:
        run = run_simple_loop(ctl, problem.gamma)
        report = tracking_report(run, ctl.calib)
    report.update({"backend": args.backend, "gamma_preset": args.preset,
                   "scenario": "T_cab 30 C, T_amb 35 C, COP 2, beta 1, targets 2000/1400/2300/1700 W"})
    with atomic_dir(args.out, args.force) as tmp:
        plot_simple_loop(run, ctl.calib, tmp / "fig7_simple_loop.png")
        (tmp / "summary.json").write_text(json.dumps(report, indent=2) + "\n")
        keys = ("t_s",) + LOG_KEYS
        with open(tmp / "timeseries.csv", "w") as fh:
            fh.write(",".join(keys) + "\n")
            for i in range(report["n_steps"]):
                fh.write(",".join(repr(float(run[k][i])) if k not in ("status", "iterations") else str(int(run[k][i]))
                                  for k in keys) + "\n")
    out = Path(args.out)
    print(f"simplified-model closed loop ({args.backend}): {report['n_steps']} steps, "
          f"max tracking error after 5 steps {100 * report['max_rel_err_after_settle']:.3f} %, "
          f"constraint violations {report['constraint_violations']}, "
          f"solve time median {report['solve_us_median']:.0f} us / max {report['solve_us_max']:.0f} us")
    print(f"wrote {shown(out / 'fig7_simple_loop.png')}, {shown(out / 'summary.json')}, "
          f"{shown(out / 'timeseries.csv')}")
    return 0 if report["constraint_violations"] == 0 else 1


def cmd_bench(args):
    from pcs.bindings.controller import library_path
    from pcs.eval.bench import dumps, format_table, record_reference, run_bench, run_c_timing, run_instructions

    check_target(args.out, args.force)

    from pcs.eval.simple_loop import scenario_named

    backends = args.backends.split(",") if args.backends else None
    scenario = scenario_named(args.scenario, args.steps)
    problem = _problem(args).with_calib(**scenario.calib)
    steps = args.steps if args.scenario == "loop" else scenario.n_steps
    result = run_bench(backends, n_steps=steps, problem=problem, repeats=args.repeats, peer=not args.no_peer,
                       scenario=scenario)
    result["scenario"] = {"name": args.scenario, "n_steps": steps, "calib": dict(scenario.calib),
                          "plant_conditions": dict(scenario.plant_conditions)}
    sqp = [b for b in (backends or ("sqp", "sqp-float")) if b.startswith("sqp") and library_path(b).exists()]
    # the compiled Ipopt under callgrind only when asked for by name (--backends ...,ipopt): ~1 min more
    ipopt = bool(args.instructions and backends and "ipopt" in backends and library_path("ipopt").exists())
    rows = record_reference(steps, problem, scenario) if (sqp or ipopt) else None  # one recording, every replay
    if sqp:
        result["c_timing"] = run_c_timing(sqp, n_steps=steps, problem=problem, rows=rows)
        ref = result["backends"].get("casadi")
        if ref:
            result["ratios_reference_over_c_timing"] = {
                name: {"median": ref["median_us"] / b["median_us"], "worst": ref["max_us"] / b["max_us"]}
                for name, b in result["c_timing"]["backends"].items()}
    if args.instructions and sqp:
        result["instructions"] = run_instructions(sqp, n_steps=steps, problem=problem, rows=rows)
    if ipopt:
        from pcs.eval.bench import run_ipopt_instructions

        log.info("instructions of the compiled Ipopt under callgrind (%d steps) ...", steps)
        result["instructions_ipopt"] = run_ipopt_instructions(rows)
    if args.cold and sqp:
        from pcs.eval.bench import run_cold

        log.info("%d cold in-range steps per sqp library ...", args.cold)
        result["cold"] = run_cold(sqp, args.cold, problem=problem, instructions=args.instructions)
    if args.eco and sqp:
        from pcs.eval.replay import record_eco

        log.info("recording pcs-eco's closed loop on SC03 (HIL) ...")
        eco_rows = record_eco("sc03")
        n = len(eco_rows) - 1
        result["eco"] = {"scenario": "pcs-eco on SC03, 35 degC / 40 %, the HIL's inputs replayed",
                         "c_timing": run_c_timing(sqp, n_steps=n, problem=problem, rows=eco_rows)}
        if args.instructions:
            result["eco"]["instructions"] = run_instructions(sqp, n_steps=n, problem=problem, rows=eco_rows)
    print(format_table(result))
    with atomic_dir(args.out, args.force) as tmp:
        (tmp / "bench.json").write_text(dumps(result))
    print(f"wrote {shown(Path(args.out) / 'bench.json')}")
    return 0


def register(sub):
    """Add the controller-side subcommands."""
    from pcs.design.presets import preset_names

    preset = os.environ.get("PCS_GAMMA_PRESET", "paper")

    def common(p, backend="sqp"):
        p.add_argument("--backend", default=backend, choices=BACKENDS,
                       help=f"optimiser: {', '.join(BACKENDS)} (default {backend}, the ECU route, as every command)")
        p.add_argument("--preset", default=preset,
                       help=f"gamma preset for the calibration: {', '.join(preset_names())} "
                            "(default: $PCS_GAMMA_PRESET or 'paper')")

    p = sub.add_parser("build", help="build c_generated/, the callback backend and tests/c with CMake into build/")
    p.add_argument("--cmake-option", action="append", metavar="-DNAME=VALUE", help="extra CMake option")
    p.set_defaults(func=cmd_build)

    p = sub.add_parser("mpc-solve", help="solve a batch of MPC cases (JSON Lines) and print one JSON line each")
    common(p)
    p.add_argument("--cases", required=True, help="JSONL file of cases (- reads standard input)")
    p.set_defaults(func=cmd_mpc_solve)

    p = sub.add_parser("simple-loop", help="closed loop on the simplified model (paper Sec. IV-A, Fig. 7)")
    common(p)
    p.add_argument("--out", default="out/simple-loop", help="output folder (default out/simple-loop)")
    add_force_argument(p)
    p.set_defaults(func=cmd_simple_loop)

    p = sub.add_parser("bench", help="time every backend over one closed loop; writes bench.json")
    p.add_argument("--backends", help=f"comma-separated, of {', '.join(BACKENDS)} (default: all built here)")
    p.add_argument("--steps", type=integer(1, 100000), default=240,
                   help="control steps per loop (default 240; the paper scenario has its own 250)")
    p.add_argument("--scenario", choices=SCENARIOS, default="loop",
                   help="loop: the simplified-model loop of four target segments (default); paper: the solver "
                        "issue's loop on the exact paper problem (move penalties 2.5e-6 / 0.064, T_evap bound 12 degC, "
                        "T_amb 40 degC, targets 2000/1500/2100 W then a sine, 250 steps)")
    p.add_argument("--repeats", type=integer(1, 100), default=1, help="loops per backend (default 1)")
    p.add_argument("--preset", default=preset, help=f"gamma preset: {', '.join(preset_names())} "
                                                    "(default: $PCS_GAMMA_PRESET or 'paper')")
    p.add_argument("--no-peer", action="store_true", help="skip the CasADi sqpmethod+qrqp peer baseline")
    p.add_argument("--instructions", action="store_true",
                   help="also count instructions per step of the sqp backends under valgrind's callgrind")
    p.add_argument("--cold", type=integer(1, 100000), default=None, metavar="N",
                   help="also replay N cold steps on inputs drawn over every field's range (fallback rates of the sqp "
                        "libraries, and with --instructions the worst case per step)")
    p.add_argument("--eco", action="store_true",
                   help="also time (and with --instructions count) pcs-eco's steps, replayed from its SC03 HIL run")
    p.add_argument("--out", default="out/bench", help="output folder (default out/bench)")
    add_force_argument(p)
    p.set_defaults(func=cmd_bench)
