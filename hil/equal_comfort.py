"""Energy at equal comfort: the yardstick the savings are judged by.

A controller that saves energy by cooling or drying the cabin less has not
saved anything.  For each non-benchmark controller, :func:`equal_comfort`
finds the constant scaling ``s`` of its cooling target (the benchmark's DACP
trajectory, P_DACP,targ x s) at which its comfort metric over the last 300 s
equals the benchmark's, by the secant method with bisection inside the
bracket once one is found -- a few closed-loop runs per controller -- and
reports E_all (compressor + front-end fan + blower) at equal comfort against
the benchmark's: interpolated linearly in the metric between the two runs
that bracket the benchmark's comfort (or the two nearest runs), so the
search's tolerance does not bias the energy.

Metrics (:data:`METRICS`): ``set`` (ASHRAE 55's Standard Effective
Temperature, the default: it weighs air and radiant temperature, humidity
and air speed, and was the stricter of the two indices measured here),
``pmv`` (ISO 7730), ``tcab`` (the cabin air temperature alone), and
``set-run``: SET over the *whole* run, pull-down included (the stricter
companion of ``set``: a controller may match the last 300 s and still give
comfort away before; it reports what a saving is worth when both are asked).
"""

import math
from dataclasses import replace

__all__ = ["METRICS", "TOLERANCES", "equal_comfort"]

#: Metric name -> summary key (last 300 s; ``set-run``: the whole run's mean SET).
METRICS = {"set": "SET_last300s_C", "pmv": "PMV_last300s", "tcab": "T_cab_last300s_C", "set-run": "SET_mean_C"}
#: Comfort matched within: SET and T_cab in K, PMV in votes.
TOLERANCES = {"set": 0.01, "pmv": 0.005, "tcab": 0.01, "set-run": 0.01}


#: The knob of a ceiling controller (pcs-eco): x = -offset of its comfort ceiling, K, searched in
#: OFFSET_BOUNDS_K with first step OFFSET_STEP_K (more x: a cooler ceiling, a lower metric, as the scaling).
OFFSET_BOUNDS_K = (-3.0, 3.0)
OFFSET_STEP_K = 0.5


def _knob(name):
    """(kind, start, (lo, hi) or None for the caller's bounds, first step) of a controller's comfort knob."""
    from pcs.hil.loop import CEILING_CONTROLLERS

    if name in CEILING_CONTROLLERS:
        return "offset", 0.0, OFFSET_BOUNDS_K, OFFSET_STEP_K
    return "scale", 1.0, None, 0.05


def _configured(config, name, x):
    return (replace(config, comfort_offset_K=-x) if _knob(name)[0] == "offset"
            else replace(config, target_scale=x))


def _run(name, cycle, config, p_targ_3s_W, x, comfort_ref_C=None):
    from pcs.hil.comfort import DEFAULT_COMFORT, comfort_series, comfort_summary
    from pcs.hil.loop import run_controller
    from pcs.plant.params import DEFAULT_PARAMS

    r = run_controller(name, cycle, _configured(config, name, x), p_targ_3s_W, comfort_ref_C=comfort_ref_C)
    s = comfort_summary(comfort_series(r["ts"], config.conditions, DEFAULT_COMFORT), r["ts"], DEFAULT_PARAMS.dt_s)
    return r, s


def _at_equal_comfort(hist, target):
    """Scale and energies at ``metric == target``: linear in the metric between the bracketing runs
    nearest to it, else between the two nearest runs; the nearest run alone when only one exists."""
    hist = [h for h in hist if all(math.isfinite(x) for x in h)] or hist  # a failed run is no point
    above = [h for h in hist if h[1] >= target]
    below = [h for h in hist if h[1] < target]
    if above and below:
        a, b = min(above, key=lambda h: h[1]), max(below, key=lambda h: h[1])
    else:
        near = sorted(hist, key=lambda h: abs(h[1] - target))[:2]
        if len(near) < 2 or abs(near[0][1] - near[1][1]) < 1e-12:
            return tuple(near[0])
        a, b = near
    t = (target - a[1]) / (b[1] - a[1])
    if not 0.0 <= t <= 1.0:  # extrapolation: only within one search step of the nearest run
        t = min(max(t, -1.0), 2.0)
    return tuple(a[i] + t * (b[i] - a[i]) for i in range(len(a)))


def equal_comfort(result, summary, metric="set", max_runs=6, scale_bounds=(0.7, 1.6), progress=None):
    """E_all at equal comfort for every PCS controller of a :func:`pcs.hil.loop.run_hil` result.

    Parameters
    ----------
    result : dict
        From :func:`pcs.hil.loop.run_hil` (its runs at scaling 1 are the first point).
    summary : dict
        :func:`pcs.hil.report.summarize` of ``result``.
    metric : {"set", "pmv", "tcab"}
    max_runs : int
        Closed-loop runs per controller beyond the one at scaling 1.
    scale_bounds : (float, float)
        Range of the scaling searched, - (the target-scaling controllers; ``pcs-eco``'s ceiling offset is
        searched in :data:`OFFSET_BOUNDS_K`).
    progress : callable, optional
        ``progress(text)`` after each run.

    Returns
    -------
    dict
        ``metric``, ``key``, ``tolerance``, ``benchmark`` (its metric), and per
        controller: ``scale`` (the target scaling at equal comfort, interpolated),
        ``knob`` (``scale`` or ``offset``: ``pcs-eco`` moves its comfort ceiling; ``offset_K`` then holds
        the ceiling's offset at equal comfort, and ``scale`` the searched variable, minus that offset),
        ``metric`` and ``residual`` of the nearest run, ``converged`` (nearest run
        within the tolerance), ``runs``, ``E_all_kJ``,
        ``E_all_equal_comfort_vs_benchmark_pct``, ``E_tot_equal_comfort_vs_benchmark_pct``,
        ``E_DACE_vs_benchmark_pct`` at equal comfort (interpolated), ``SET_mean_above_benchmark_K`` (the
        whole run's mean SET at equal comfort, interpolated, minus the benchmark's: the comfort given up
        outside the matched window), ``nearest_run`` and the search's ``history``
        [(scale, metric, E_all_kJ, E_tot_kJ, E_DACE_kJ, SET_mean_C), ...].
    """
    if metric not in METRICS:
        raise ValueError(f"--equal-comfort: unknown metric {metric!r}; choose from {', '.join(METRICS)}")
    key, tol = METRICS[metric], TOLERANCES[metric]
    cfg, cycle = result["config"], result["cycle"]
    ctrl = summary["controllers"]
    b = ctrl["benchmark"]
    target = b[key]
    out = {"metric": metric, "key": key, "tolerance": tol, "benchmark": target, "controllers": {}}
    for name in result["controllers"]:
        if name == "benchmark":
            continue
        kind, x0, bounds, step0 = _knob(name)
        lo_b, hi_b = bounds or scale_bounds
        s0 = ctrl[name]
        hist = [(x0, s0[key], s0["E_all_kJ"], s0["E_tot_kJ"], s0["E_DACE_kJ"], s0["SET_mean_C"])]
        f0 = s0[key] - target
        lo = hi = None  # bracket: f(lo) > 0 > f(hi) (more cooling, lower metric)

        def note(s, f):
            nonlocal lo, hi
            if f > 0:
                lo = s if lo is None or s > lo else lo
            else:
                hi = s if hi is None or s < hi else hi

        note(x0, f0)
        x_prev, f_prev = x0, f0
        x = x0 + (step0 if f0 > 0 else -step0)
        runs = 0
        while abs(hist[-1][1] - target) > tol and runs < max_runs:
            x = min(max(x, lo_b), hi_b)
            if any(abs(x - h[0]) < 1e-9 for h in hist):
                break  # at a limit of the scaling range (or a repeat): no new information
            r, s = _run(name, cycle, cfg, result["p_targ_3s_W"], x, result.get("comfort_ref_C"))
            e = r["totals"]
            hist.append((x, s[key], e["E_all_kJ"], e["E_tot_kJ"], e["E_DACE_kJ"], s["SET_mean_C"]))
            runs += 1
            f = s[key] - target
            note(x, f)
            if progress is not None:
                what = f"ceiling offset {-x:+.3f} K" if kind == "offset" else f"scale {x:.4f}"
                progress(f"equal comfort ({metric}) {name}: {what} -> {key} {s[key]:.3f} (target {target:.3f})")
            if abs(f) <= tol:
                break
            slope = (f - f_prev) / (x - x_prev) if x != x_prev else 0.0
            x_new = x - f / slope if slope < 0 else x + (step0 if f > 0 else -step0)
            if lo is not None and hi is not None and not (min(lo, hi) < x_new < max(lo, hi)):
                x_new = 0.5 * (lo + hi)  # bisection inside the bracket
            x_prev, f_prev, x = x, f, x_new
        best = min(hist, key=lambda h: abs(h[1] - target))
        scale, m, e_all, e_tot, e_dace, set_mean = _at_equal_comfort(hist, target)
        out["controllers"][name] = {
            "knob": kind, "scale": scale, "metric": best[1], "residual": best[1] - target, "converged": abs(best[1] - target) <= tol,
            "runs": runs, "E_all_kJ": e_all, "nearest_run": list(best),
            "E_all_equal_comfort_vs_benchmark_pct": (e_all / b["E_all_kJ"] - 1.0) * 100.0,
            "E_tot_equal_comfort_vs_benchmark_pct": (e_tot / b["E_tot_kJ"] - 1.0) * 100.0,
            "E_DACE_vs_benchmark_pct": (e_dace / b["E_DACE_kJ"] - 1.0) * 100.0,
            "SET_mean_above_benchmark_K": set_mean - b["SET_mean_C"],
            "history": [list(h) for h in hist],
        }
        if kind == "offset":
            out["controllers"][name]["offset_K"] = -scale
        if not (math.isfinite(m) and math.isfinite(e_all) and math.isfinite(set_mean)):
            out["controllers"][name]["converged"] = False
    return out
