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
from pcs.eval.simple_loop import Scenario, run_simple_loop

__all__ = ["run_bench", "record_reference", "run_instructions", "run_c_timing", "available_backends", "format_table"]

#: The Python reference backend: the denominator of the ratios.
REFERENCE = "casadi"


def available_backends():
    """Backends that can run here (each needs its built library; ``casadi``: the callback backend's)."""
    return [b for b in BACKENDS if library_path(b).exists()]


def _stats(t_us, statuses, budget_s):
    t = np.asarray(t_us)
    st = np.asarray(statuses)
    return {
        "median_us": float(np.median(t)),
        "p99_us": float(np.percentile(t, 99)),
        "max_us": float(t.max()),
        "n_steps": int(t.size),
        "worst_frac_of_budget": float(t.max() / 1e6 / budget_s),
        "statuses": {str(s): int((st == s).sum()) for s in np.unique(st)},
    }


def run_bench(backends=None, n_steps=240, problem=None, repeats=1, peer=True):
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
    scenario = Scenario.for_steps(n_steps)
    out = {"budget_s": problem.Ts_s, "machine": platform.processor() or platform.machine(),
           "sqp_iterations": int(problem.calibration()["sqp_iter"]), "backends": {}}
    makers = [(name, lambda name=name: Controller(name, problem)) for name in backends]
    if peer:
        from pcs.eval.peer import PEER_NAME, PeerController, build_peer

        lib = build_peer(problem, int(problem.calibration()["sqp_iter"]))
        makers.append((PEER_NAME, lambda: PeerController(problem, lib_path=lib)))
    for name, make in makers:
        times, statuses = [], []
        for _ in range(repeats):
            with make() as ctl:
                run = run_simple_loop(ctl, ctl.calib["gamma"], scenario, n_steps=n_steps)
            times.append(run["solve_time_s"] * 1e6)
            statuses.append(run["status"])
        out["backends"][name] = _stats(np.concatenate(times), np.concatenate(statuses), problem.Ts_s)
    ref = out["backends"].get(REFERENCE)
    if ref:
        out["ratios_reference_over_backend"] = {
            name: {"median": ref["median_us"] / b["median_us"], "worst": ref["max_us"] / b["max_us"]}
            for name, b in out["backends"].items() if name != REFERENCE
        }
    return out


def record_reference(n_steps=240, problem=None):
    """The reference's closed-loop inputs, recorded once for the C replays."""
    from pcs.design.problem import MpcProblem
    from pcs.eval.replay import record_loop

    with Controller(REFERENCE, problem or MpcProblem()) as ref:
        return record_loop(ref, n_steps)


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
    from pcs.eval.replay import MCU_HZ, callgrind_per_step, static_footprint, write_replay

    problem = problem or MpcProblem()
    rows = rows or record_reference(n_steps, problem)
    out = {"mcu_hz": MCU_HZ, "n_steps": n_steps, "backends": {}}
    if iterations is None:
        iterations = int(problem.calibration()["sqp_iter"])
    with tempfile.TemporaryDirectory(prefix="pcs-replay-") as tmp:
        path = Path(tmp) / "replay.txt"
        write_replay(rows, path)
        for name in backends:
            counts = callgrind_per_step(name, path, iterations)
            out["backends"][name] = {
                "sqp_iter": iterations,
                "median": int(np.median(counts)), "p99": int(np.percentile(counts, 99)), "max": int(counts.max()),
                "worst_step": int(np.argmax(counts)),
                "mcu_us_median": float(np.median(counts) / MCU_HZ * 1e6),
                "mcu_us_max": float(counts.max() / MCU_HZ * 1e6),
                "footprint_bytes": static_footprint(name),
                "n_steps": int(counts.size),
            }
    return out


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
            out["backends"][name] = {
                "median_us": float(np.median(best) / 1e3), "p99_us": float(np.percentile(best, 99) / 1e3),
                "max_us": float(best.max() / 1e3), "raw_max_us": float(raw.max() / 1e3),
                "worst_step": int(np.argmax(best)), "n_steps": int(best.size),
            }
    return out


def format_table(result):
    """A small text table of a :func:`run_bench` result."""
    lines = [f"{'backend':16s} {'median us':>10s} {'p99 us':>10s} {'max us':>10s} {'steps':>6s} {'max/Ts':>9s}"]
    for name, b in result["backends"].items():
        lines.append(f"{name:16s} {b['median_us']:10.1f} {b['p99_us']:10.1f} {b['max_us']:10.1f} "
                     f"{b['n_steps']:6d} {b['worst_frac_of_budget']:9.2e}")
    for name, r in result.get("ratios_reference_over_backend", {}).items():
        lines.append(f"reference/{name}: median x{r['median']:.1f}, worst x{r['worst']:.1f}")
    for name, b in result.get("c_timing", {}).get("backends", {}).items():
        lines.append(f"{name} (timed in C, per-step min of {result['c_timing']['repeats']} runs): median "
                     f"{b['median_us']:.1f} us, p99 {b['p99_us']:.1f} us, max {b['max_us']:.1f} us "
                     f"(one run's raw max {b['raw_max_us']:.1f} us)")
    for name, b in result.get("instructions", {}).get("backends", {}).items():
        fp = b["footprint_bytes"]
        lines.append(f"{name}: instructions/step median {b['median']}, max {b['max']} "
                     f"(300 MHz MCU: {b['mcu_us_median']:.0f} / {b['mcu_us_max']:.0f} us); "
                     f"text {fp.get('text', 0)} B, data {fp.get('data', 0)} B, bss {fp.get('bss', 0)} B")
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
