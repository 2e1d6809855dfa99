"""``pcs bench``: per-step solve time of every backend over one closed loop.

Each backend runs the same simplified-model closed loop (paper Sec. IV-A
scenario, repeated to at least ``n_steps`` control steps) in the same
process run; the wall time of every ``step`` call is recorded (the cffi
call for C backends, the ``nlpsol`` call plus the Python step logic for
the reference).  Timing is on a shared machine: quote medians and worst
cases from one run, never assert them in tests.
"""

import json
import platform

import numpy as np

from pcs.bindings.controller import BACKENDS, Controller, library_path
from pcs.simple_loop import Scenario, run_simple_loop

__all__ = ["run_bench", "available_backends", "BUDGET_S"]

#: The control period, s: the budget of one step.
BUDGET_S = 3.0


def available_backends():
    """Backends that can run here (C ones need their built library)."""
    return [b for b in BACKENDS if b == "casadi" or library_path(b).exists()]


def run_bench(backends=None, n_steps=240, problem=None, repeats=1):
    """Time every backend over the same closed loop.

    Parameters
    ----------
    backends : list of str, optional
        Default: every available backend.
    n_steps : int
        Control steps per loop (>= 200 for the report).
    repeats : int
        Loops per backend; every step of every loop counts.

    Returns
    -------
    dict
        ``backends``: per backend ``median_us``, ``p99_us``, ``max_us``,
        ``n_steps``, ``worst_frac_of_budget``, ``statuses``; ``ratios``:
        the reference's median and worst over each backend's.
    """
    backends = backends or available_backends()
    scenario = Scenario(segment_steps=max(1, -(-n_steps // 4)))
    out = {"budget_s": BUDGET_S, "machine": platform.processor() or platform.machine(), "backends": {}}
    for name in backends:
        times, statuses = [], []
        for _ in range(repeats):
            with Controller(name, problem) as ctl:
                run = run_simple_loop(ctl, ctl.calib["gamma"], scenario, n_steps=n_steps)
            times.append(run["solve_time_s"])
            statuses.append(run["status"])
        t = np.concatenate(times) * 1e6
        st = np.concatenate(statuses)
        out["backends"][name] = {
            "median_us": float(np.median(t)),
            "p99_us": float(np.percentile(t, 99)),
            "max_us": float(t.max()),
            "n_steps": int(t.size),
            "worst_frac_of_budget": float(t.max() / 1e6 / BUDGET_S),
            "statuses": {str(s): int((st == s).sum()) for s in np.unique(st)},
        }
    ref = out["backends"].get("casadi")
    if ref:
        out["ratios_reference_over_backend"] = {
            name: {"median": ref["median_us"] / b["median_us"], "worst": ref["max_us"] / b["max_us"]}
            for name, b in out["backends"].items() if name != "casadi"
        }
    return out


def format_table(result):
    """A small text table of a :func:`run_bench` result."""
    lines = [f"{'backend':8s} {'median us':>10s} {'p99 us':>10s} {'max us':>10s} {'steps':>6s} {'max/3s':>9s}"]
    for name, b in result["backends"].items():
        lines.append(f"{name:8s} {b['median_us']:10.1f} {b['p99_us']:10.1f} {b['max_us']:10.1f} "
                     f"{b['n_steps']:6d} {b['worst_frac_of_budget']:9.2e}")
    for name, r in result.get("ratios_reference_over_backend", {}).items():
        lines.append(f"reference/{name}: median x{r['median']:.2f}, worst x{r['worst']:.2f}")
    return "\n".join(lines)


def dumps(result):
    """JSON text of a bench result."""
    return json.dumps(result, indent=2, sort_keys=True) + "\n"
