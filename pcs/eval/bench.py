"""``pcs bench``: per-step solve time of every backend over one closed loop,
and (``--instructions``) instruction counts under callgrind.

Each backend runs the same simplified-model closed loop (paper Sec. IV-A
scenario, four target segments, ``n_steps`` control steps) in the same
process run; the wall time of every ``step`` call is recorded (the cffi
call for C backends, the ``nlpsol`` call plus the Python step logic for
the reference).  The peer baseline, CasADi's own generated ``sqpmethod`` +
``qrqp`` for the same NLP (:mod:`pcs.peer`), is built in the same run with
the same flags.  Timing is on a shared machine: quote medians and worst
cases from one run, never assert them in tests.  Instruction counts do not
depend on machine load.
"""

import json
import platform

import numpy as np

from pcs.bindings.controller import BACKENDS, Controller, library_path
from pcs.eval.replay import callgrind_per_step
from pcs.eval.simple_loop import Scenario, run_simple_loop
from pcs.eval.worst_case import format_search, search_worst_case

__all__ = ["run_ipopt_instructions", "ipopt_linear_solver", "run_bench", "record_reference", "run_instructions", "run_c_timing", "available_backends", "format_table"]

#: The Python reference backend: the denominator of the ratios.
REFERENCE = "casadi"


def available_backends():
    """Backends that can run here (each needs its built library; ``casadi``: the callback backend's)."""
    return [b for b in BACKENDS if library_path(b).exists()]


def _stats(t_us, statuses, budget_s, iterations=None):
    t = np.asarray(t_us)
    st = np.asarray(statuses)
    extra = {} if iterations is None else {"iterations_median": float(np.median(iterations)),
                                           "iterations_max": int(np.max(iterations))}
    return {**extra,
        "median_us": float(np.median(t)),
        "p99_us": float(np.percentile(t, 99)),
        "max_us": float(t.max()),
        "n_steps": int(t.size),
        "worst_frac_of_budget": float(t.max() / 1e6 / budget_s),
        "statuses": {str(s): int((st == s).sum()) for s in np.unique(st)},
    }


def run_bench(backends=None, n_steps=240, problem=None, repeats=1, peer=True, scenario=None):
    """Time every backend over the same closed loop.

    Parameters
    ----------
    backends : list of str, optional
        Default: every available backend.
    n_steps : int
        Control steps per loop (>= 200 for the report).
    repeats : int
        Loops per backend; every step of every loop counts.
    peer : bool
        Also build and time the CasADi sqpmethod + qrqp peer baseline.

    Returns
    -------
    dict
        ``backends``: per backend ``median_us``, ``p99_us``, ``max_us``,
        ``n_steps``, ``worst_frac_of_budget``, ``statuses``;
        ``ratios_reference_over_backend``: the Python reference's median and
        worst over each backend's (how many times faster it is).
    """
    from pcs.design.problem import MpcProblem

    problem = problem or MpcProblem()
    backends = list(backends or available_backends())
    scenario = scenario or Scenario.for_steps(n_steps)
    out = {"budget_s": problem.Ts_s, "machine": platform.processor() or platform.machine(),
           "sqp_iterations": int(problem.calibration()["sqp_iter"]), "backends": {}}
    makers = [(name, lambda name=name: Controller(name, problem)) for name in backends]
    if peer:
        from pcs.eval.peer import PEER_NAME, PeerController, build_peer

        lib = build_peer(problem, int(problem.calibration()["sqp_iter"]))
        makers.append((PEER_NAME, lambda: PeerController(problem, lib_path=lib)))
    for name, make in makers:
        times, statuses, iters = [], [], []
        for _ in range(repeats):
            with make() as ctl:
                run = run_simple_loop(ctl, ctl.calib["gamma"], scenario, n_steps=n_steps, label=f"{name}, closed loop")
            times.append(run["solve_time_s"] * 1e6)
            statuses.append(run["status"])
            iters.append(run["iterations"])
        out["backends"][name] = _stats(np.concatenate(times), np.concatenate(statuses), problem.Ts_s,
                                       np.concatenate(iters))
    ref = out["backends"].get(REFERENCE)
    if ref:
        out["ratios_reference_over_backend"] = {
            name: {"median": ref["median_us"] / b["median_us"], "worst": ref["max_us"] / b["max_us"]}
            for name, b in out["backends"].items() if name != REFERENCE
        }
    return out


def record_reference(n_steps=240, problem=None, scenario=None):
    """The reference's closed-loop inputs, recorded once for the C replays (``scenario``: default the
    stretched :class:`Scenario`)."""
    from pcs.design.problem import MpcProblem
    from pcs.eval.replay import record_loop

    with Controller(REFERENCE, problem or MpcProblem()) as ref:
        return record_loop(ref, n_steps, scenario)


def run_instructions(backends=("sqp", "sqp-float"), n_steps=240, problem=None, iterations=None, rows=None):
    """Instructions per control step under callgrind, and static footprint.

    The inputs of the reference's closed loop are recorded and replayed
    through each backend's ``pcs_<backend>_replay`` driver; only the
    instructions inside ``pcs_step`` are counted.

    Returns
    -------
    dict
        Per backend: ``median``, ``p99``, ``max`` instructions per step,
        ``mcu_us_median``/``mcu_us_max`` (at 300 MHz, one instruction per
        cycle), ``footprint_bytes`` (``text``, ``data``, ``bss``, ``rodata``
        of the shared library), ``n_steps``.
    """
    import tempfile
    from pathlib import Path

    from pcs.design.problem import MpcProblem
    from pcs.eval.replay import MCU_HZ, replay_iterations, static_footprint, write_replay

    problem = problem or MpcProblem()
    rows = rows or record_reference(n_steps, problem)
    out = {"mcu_hz": MCU_HZ, "n_steps": n_steps, "backends": {}}
    if iterations is None:
        iterations = _recorded_sqp_iter(rows, problem)
    with tempfile.TemporaryDirectory(prefix="pcs-replay-") as tmp:
        path = Path(tmp) / "replay.txt"
        write_replay(rows, path)
        from pcs.progress import bar

        progress = bar("instructions under callgrind", len(backends), unit="library")
        for name in backends:
            counts = callgrind_per_step(name, path, iterations)
            its, qps = replay_iterations(name, path, iterations)
            stats = _count_stats(counts)
            w = stats["worst_step"]
            out["backends"][name] = {
                "sqp_iter": iterations, **stats,
                "worst_step_sqp_iterations": int(its[w]), "worst_step_qp_changes": int(qps[w]),
                "cold_first_step": stats["first_step"],
                "sqp_iterations_median": float(np.median(its)), "sqp_iterations_max": int(its.max()),
                "qp_changes_median": float(np.median(qps)), "qp_changes_max": int(qps.max()),
                "mcu_us_median": float(np.median(counts) / MCU_HZ * 1e6),
                "mcu_us_max": float(counts.max() / MCU_HZ * 1e6),
                "footprint_bytes": static_footprint(name),
                "n_steps": int(counts.size),
                "split": _split_instructions(name, path, iterations),
                "warm_up": _warm_up_instructions(name, path, iterations),
            }
            progress.update(1)
    return out


def _recorded_sqp_iter(rows, problem):
    """The SQP cap of the replayed controller: its recorded calibration's (the rows' ``#calfull`` line, e.g.
    pcs-eco's 4), else the problem's."""
    from pcs.eval.replay import calibration_from_values

    calib = problem.calibration()
    if rows and rows[0][0] == "#calfull":
        calib = calibration_from_values(rows[0][1], calib)
    return int(calib["sqp_iter"])


def _count_stats(counts):
    """Median, p99, max, the worst step, the warm steps' (k >= 1) max and its step, the first step."""
    w = int(np.argmax(counts))
    warm = counts[1:] if counts.size > 1 else counts
    return {"median": int(np.median(counts)), "p99": int(np.percentile(counts, 99)), "max": int(counts.max()),
            "worst_step": w, "warm_max": int(warm.max()), "warm_worst_step": int(np.argmax(warm)) + (counts.size > 1),
            "first_step": int(counts[0])}


def ipopt_linear_solver():
    """The Ipopt backend's KKT solver in this build: ``"dense"`` (pcs_kkt.c) or ``"mumps"`` (CMake's cache)."""
    from pcs.paths import build_dir

    cache = build_dir() / "CMakeCache.txt"
    text = cache.read_text() if cache.exists() else ""
    return "dense" if "PCS_IPOPT_KKT:INTERNAL=dense" in text else "mumps"


def run_ipopt_instructions(rows):
    """Instructions per ``pcs_step`` of the compiled Ipopt backend under callgrind, and its interior-point
    iterations, on the reference's recorded closed loop (issue 11 items 4 and 5).

    Returns
    -------
    dict
        ``median``, ``p99``, ``max``, ``worst_step`` (and the other :func:`_count_stats` keys),
        ``worst_step_iterations``, ``iterations_median``/``iterations_max``, ``c_median_us``/``c_p99_us``/
        ``c_max_us`` (timed in C by the replay driver, per-step minimum of ``c_repeats`` runs),
        ``linear_solver``, ``n_steps``.
    """
    import tempfile
    from pathlib import Path

    from pcs.eval.replay import replay_iterations, replay_times_ns, write_replay

    with tempfile.TemporaryDirectory(prefix="pcs-replay-") as tmp:
        path = Path(tmp) / "replay.txt"
        write_replay(rows, path)
        counts = callgrind_per_step("ipopt", path)
        its, _ = replay_iterations("ipopt", path)
        best, _ = replay_times_ns("ipopt", path, repeats=3)
    stats = _count_stats(counts)
    us = best / 1e3
    return {**stats, "worst_step_iterations": int(its[stats["worst_step"]]),
            "iterations_median": float(np.median(its)), "iterations_max": int(its.max()),
            "c_median_us": float(np.median(us)), "c_p99_us": float(np.percentile(us, 99)),
            "c_max_us": float(us.max()), "c_repeats": 3,
            "linear_solver": ipopt_linear_solver(), "n_steps": int(counts.size)}


def _split_instructions(name, path, iterations):
    """Instructions of ``pcs_prepare`` and of ``pcs_feedback`` per replayed step (the split, issue 11 item 2)."""
    return {phase: _count_stats(callgrind_per_step(name, path, iterations, mode="split", phase=phase))
            for phase in ("prepare", "feedback")}


def _warm_up_instructions(name, path, iterations):
    """Instructions of ``pcs_step`` per replayed step with ``pcs_warm_up`` before the first (issue 11 item 3)."""
    return _count_stats(callgrind_per_step(name, path, iterations, mode="warm"))


def run_c_timing(backends=("sqp", "sqp-float"), n_steps=240, problem=None, repeats=5, rows=None):
    """Per-step time measured in C on the replayed closed loop.

    Returns
    -------
    dict
        Per backend: ``median_us``, ``p99_us``, ``max_us`` of the per-step
        minimum over ``repeats`` runs, and ``raw_max_us`` of one run.
    """
    import tempfile
    from pathlib import Path

    from pcs.design.problem import MpcProblem
    from pcs.eval.replay import replay_times_ns, write_replay

    problem = problem or MpcProblem()
    rows = rows or record_reference(n_steps, problem)
    out = {"repeats": repeats, "n_steps": n_steps, "backends": {}}
    with tempfile.TemporaryDirectory(prefix="pcs-replay-") as tmp:
        path = Path(tmp) / "replay.txt"
        write_replay(rows, path)
        for name in backends:
            best, raw = replay_times_ns(name, path, repeats)
            fb, _ = replay_times_ns(name, path, repeats, mode="split")
            out["backends"][name] = {
                "median_us": float(np.median(best) / 1e3), "p99_us": float(np.percentile(best, 99) / 1e3),
                "max_us": float(best.max() / 1e3), "raw_max_us": float(raw.max() / 1e3),
                "worst_step": int(np.argmax(best)), "n_steps": int(best.size),
                "feedback_median_us": float(np.median(fb) / 1e3), "feedback_max_us": float(fb.max() / 1e3),
                "feedback_warm_max_us": float(fb[1:].max() / 1e3) if fb.size > 1 else float(fb.max() / 1e3),
            }
    return out


def run_cold(backends=("sqp", "sqp-float"), n_cases=1000, seed=7, problem=None, instructions=False):
    """Cold steps on inputs drawn over every field's whole range (the worst case per step, issue 14 item 6).

    Each case (:func:`pcs.eval.agreement.random_in_range_cases`) is replayed in C on a freshly
    initialised workspace (``#calib`` before each line of the replay file), so every step is a cold
    start. Also replays them as one warm-started sequence.

    Returns
    -------
    dict
        Per backend: ``status_count`` (per status code), ``fallback_frac`` and ``solver_failed``, for
        ``cold`` and for ``sequence``; with ``instructions``, the callgrind instructions of the cold
        steps (``median``, ``p99``, ``max``), their QP changes (``qp_changes_max``) and the steps at the
        worst. Also ``agreement``: where both ``sqp`` and ``sqp-float`` solve, the fraction within 1e-4
        of the dW_bl range and 1 W of DACP, and the worst DACP difference.
    """
    import tempfile
    from pathlib import Path

    from pcs.design.problem import MpcProblem
    from pcs.design.status import STATUSES
    from pcs.eval.agreement import random_in_range_cases
    from pcs.eval.replay import _replay_rows, replay_inputs, write_replay

    problem = problem or MpcProblem()
    cal = problem.calibration()
    N = problem.N
    cases = random_in_range_cases(problem, n_cases, seed)

    calib = ("#calib", tuple(cal["gamma"]))
    steps = [(replay_inputs(m, p, N), ()) for m, p in cases]
    out = {"n_cases": n_cases, "seed": seed, "scenario": "inputs uniform over every field's range",
           "backends": {}}
    runs = {}
    with tempfile.TemporaryDirectory(prefix="pcs-cold-") as tmp:
        cold, seq = Path(tmp) / "cold.txt", Path(tmp) / "seq.txt"
        write_replay([row for step in steps for row in (calib, step)], cold, with_expected=False)  # cold: re-init
        write_replay([calib] + steps, seq, with_expected=False)
        for name in backends:
            b = {}
            for key, path in (("cold", cold), ("sequence", seq)):
                rows = np.array([[float(x) for x in r[:7]] for r in _replay_rows(name, path)])
                st = rows[:, 1].astype(int)
                b[key] = {"status_count": {n: int(np.sum(st == c)) for c, n, _ in STATUSES},
                          "fallback_frac": float(np.mean(st > 1)), "solver_failed": int(np.sum(st == 3))}
                if key == "cold":
                    runs[name] = rows
            if instructions:
                counts = callgrind_per_step(name, cold)
                worst = np.argsort(counts)[-3:][::-1]
                b["instructions"] = {"median": int(np.median(counts)), "p99": int(np.percentile(counts, 99)),
                                     "max": int(counts.max()), "qp_changes_max": int(runs[name][:, 3].max()),
                                     "worst": [{"case": int(i), "instructions": int(counts[i]),
                                                "iterations": int(runs[name][i, 2]),
                                                "qp_changes": int(runs[name][i, 3])} for i in worst]}
                # the work bound per call: random and mutated in-range inputs against it (pcs.eval.worst_case)
                b["search"] = search_worst_case(name, n_random=500, rounds=3, n_mutate=300, seed=seed, problem=problem)
            out["backends"][name] = b
    if "sqp" in runs and "sqp-float" in runs:
        d, f = runs["sqp"], runs["sqp-float"]
        both = (d[:, 1] <= 1) & (f[:, 1] <= 1)
        dw, dacp = np.abs(d[both, 4] - f[both, 4]), np.abs(d[both, 6] - f[both, 6])
        within = (dw <= 1e-4 * 2 * cal["dW_bl_max_kgps"]) & (dacp <= 1.0)
        out["agreement"] = {"both_solved": int(both.sum()), "frac_within": float(np.mean(within)) if both.any() else 0.0,
                            "max_dDACP_W": float(dacp.max()) if both.any() else 0.0}
    return out


def format_table(result):
    """A small text table of a :func:`run_bench` result."""
    lines = [f"{'backend':16s} {'median us':>10s} {'p99 us':>10s} {'max us':>10s} {'steps':>6s} {'max/Ts':>9s} "
             f"{'iterations med/max':>19s}"]
    for name, b in result["backends"].items():
        it = f"{b['iterations_median']:.0f}/{b['iterations_max']}" if "iterations_median" in b else "-"
        lines.append(f"{name:16s} {b['median_us']:10.1f} {b['p99_us']:10.1f} {b['max_us']:10.1f} "
                     f"{b['n_steps']:6d} {b['worst_frac_of_budget']:9.2e} {it:>19s}")
    for name, r in result.get("ratios_reference_over_backend", {}).items():
        lines.append(f"reference/{name}: median x{r['median']:.1f}, worst x{r['worst']:.1f}")
    for name, b in result.get("c_timing", {}).get("backends", {}).items():
        lines.append(f"{name} (timed in C, per-step min of {result['c_timing']['repeats']} runs): median "
                     f"{b['median_us']:.1f} us, p99 {b['p99_us']:.1f} us, max {b['max_us']:.1f} us "
                     f"(one run's raw max {b['raw_max_us']:.1f} us)")
        if "feedback_median_us" in b:
            lines.append(f"{name} pcs_feedback alone (timed in C, same runs' method): median "
                         f"{b['feedback_median_us']:.1f} us, max {b['feedback_max_us']:.1f} us (warm steps "
                         f"{b['feedback_warm_max_us']:.1f} us)")
    ip = result.get("instructions_ipopt")
    if ip:
        lines.append(f"ipopt ({ip['linear_solver']} KKT solver): instructions/step median {ip['median']}, p99 "
                     f"{ip['p99']}, max {ip['max']} (step {ip['worst_step']}, {ip['worst_step_iterations']} "
                     f"interior-point iterations); iterations median/max {ip['iterations_median']:g}/"
                     f"{ip['iterations_max']}; timed in C (per-step min of {ip['c_repeats']} runs): median "
                     f"{ip['c_median_us']:.0f} us, p99 {ip['c_p99_us']:.0f} us, max {ip['c_max_us']:.0f} us")
    for name, b in result.get("instructions", {}).get("backends", {}).items():
        fp = b["footprint_bytes"]
        lines.append(f"{name}: instructions/step median {b['median']}, p99 {b['p99']}, max {b['max']} "
                     f"(300 MHz MCU: {b['mcu_us_median']:.0f} / {b['mcu_us_max']:.0f} us); "
                     f"text {fp.get('text', 0)} B, data {fp.get('data', 0)} B, bss {fp.get('bss', 0)} B")
        if "worst_step_sqp_iterations" in b:
            lines.append(f"{name}: worst step {b['worst_step']} ({b['worst_step_sqp_iterations']} SQP iterations, "
                         f"{b['worst_step_qp_changes']} QP active-set changes); warm steps max {b['warm_max']} "
                         f"(step {b['warm_worst_step']}), cold first step {b['cold_first_step']}; SQP iterations "
                         f"median/max {b['sqp_iterations_median']:.0f}/{b['sqp_iterations_max']}, QP changes "
                         f"median/max {b['qp_changes_median']:.0f}/{b['qp_changes_max']}")
        if "split" in b:
            pr, fb = b["split"]["prepare"], b["split"]["feedback"]
            lines.append(f"{name}: split, pcs_feedback instructions median {fb['median']}, p99 {fb['p99']}, warm max "
                         f"{fb['warm_max']} (step {fb['warm_worst_step']}), first step {fb['first_step']}; pcs_prepare "
                         f"median {pr['median']}, max {pr['max']}")
        if "warm_up" in b:
            wu = b["warm_up"]
            lines.append(f"{name}: after pcs_warm_up, first step {wu['first_step']} instructions (cold: "
                         f"{b['cold_first_step']}); every step max {wu['max']}")
    cold = result.get("cold", {})
    for name, b in cold.get("backends", {}).items():
        for key in ("cold", "sequence"):
            c = b[key]
            lines.append(f"{name} {cold['n_cases']} in-range {key} steps: fallback {100 * c['fallback_frac']:.1f} % "
                         f"(SOLVER_FAILED {c['solver_failed']}, MAX_ITER {c['status_count']['MAX_ITER']}, "
                         f"WORK_BOUND {c['status_count'].get('WORK_BOUND', 0)})")
        if "instructions" in b:
            i = b["instructions"]
            lines.append(f"{name} cold in-range: instructions/step median {i['median']}, p99 {i['p99']}, max {i['max']} "
                         f"(QP changes max {i['qp_changes_max']})")
        if "search" in b:
            lines.append(format_search(b["search"]))
    if "agreement" in cold:
        a = cold["agreement"]
        lines.append(f"sqp-float vs sqp where both solve ({a['both_solved']}): {100 * a['frac_within']:.1f} % within "
                     f"dW 1e-4 x range and DACP 1 W, worst dDACP {a['max_dDACP_W']:.2f} W")
    eco = result.get("eco", {})
    for name, b in eco.get("c_timing", {}).get("backends", {}).items():
        lines.append(f"pcs-eco {name} (timed in C, {b['n_steps']} HIL steps): median {b['median_us']:.1f} us, "
                     f"p99 {b['p99_us']:.1f} us, max {b['max_us']:.1f} us")
    for name, b in eco.get("instructions", {}).get("backends", {}).items():
        lines.append(f"pcs-eco {name}: instructions/step median {b['median']}, max {b['max']}")
    return "\n".join(lines)


def dumps(result):
    """JSON text of a bench result."""
    return json.dumps(result, indent=2, sort_keys=True) + "\n"
