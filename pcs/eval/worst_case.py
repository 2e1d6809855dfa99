"""Search for the input that makes one controller call do the most work (issue 14, item 6).

The sqp backend bounds the work of every ``pcs_step``, ``pcs_prepare`` and
``pcs_feedback`` call by a budget of work units (``PCS_SQP_WORK_CALL`` in
``pcs_sqp.c``; docs/reliability.md, "The work bound per call"): each evaluation,
pass of the QP's dual method and active-set change is paid for before it runs.
This module tries to find an in-range input that costs more instructions than
the bound claims, counting them with callgrind (deterministic).

A case is two steps on a freshly initialised workspace: a cold step on one
input, then a warm step on another, warm-started from the first step's plan
(so both the cold start and a warm start from a plan that fits nothing are
searched).  Inputs are drawn uniformly over every field's range
(:func:`pcs.eval.agreement.random_in_range_cases`); then, for a few rounds, the
costliest cases are mutated (fields redrawn, or set to an end of their range)
and kept when they cost more.
"""

import tempfile
from pathlib import Path

import numpy as np

from pcs.design import fields as F
from pcs.eval.agreement import random_in_range_cases
from pcs.eval.replay import _replay_rows, callgrind_per_step, replay_inputs, write_replay

__all__ = ["search_worst_case", "format_search"]


def _mutate(rng, case, problem):
    """A copy of ``case`` (measurement, preview) with some fields redrawn or set to an end of their range."""
    meas, preview = dict(case[0]), {k: list(v) for k, v in case[1].items()}
    c = problem.calibration()
    N1 = problem.N + 1
    for f in F.of_role(F.MEASUREMENT):
        if f.neutral is None and rng.random() < 0.3:
            lo, hi = f.range
            meas[f.name] = float(rng.choice([lo, hi])) if rng.random() < 0.5 else float(rng.uniform(lo, hi))
    ranges = {"P_targ_W": F.field("P_targ_W").range, "beta": F.field("beta").range,
              "T_evap_max_C": (c["T_evap_min_C"], F.field("T_evap_max_C").range[1])}
    for name, (lo, hi) in ranges.items():
        if rng.random() < 0.3:
            if rng.random() < 0.5:
                preview[name] = [float(rng.choice([lo, hi]))] * N1
            else:
                preview[name] = rng.uniform(lo, hi, N1).tolist()
    return meas, preview


def _costs(backend, pairs, problem, tmp):
    """Instructions (callgrind, inside pcs_step), status and work units of both steps of every pair."""
    cal = problem.calibration()
    calib = ("#calib", tuple(cal["gamma"]))
    rows = []
    for a, b in pairs:
        rows += [calib, (replay_inputs(*a, problem.N), ()), (replay_inputs(*b, problem.N), ())]
    path = Path(tmp) / "search.txt"
    write_replay(rows, path, with_expected=False)
    counts = callgrind_per_step(backend, path)
    out = _replay_rows(backend, path)
    status = np.array([int(r[1]) for r in out])
    units = np.array([int(r[9]) for r in out])
    if counts.size != 2 * len(pairs) or status.size != counts.size:
        raise RuntimeError(f"worst-case search: {counts.size} counted steps for {len(pairs)} pairs")
    return counts.reshape(-1, 2), status.reshape(-1, 2), units.reshape(-1, 2)


def search_worst_case(backend="sqp", n_random=500, rounds=3, n_mutate=200, seed=0, problem=None, progress=None):
    """Random and mutated in-range inputs, the most instructions one call took, and what the steps returned.

    Parameters
    ----------
    backend : str
        A library with a replay driver (``sqp``, ``sqp-float``).
    n_random : int
        Random pairs (cold step, warm step) drawn first.
    rounds, n_mutate : int
        Rounds of mutation, each of ``n_mutate`` mutants of the costliest pairs so far.
    seed : int
    progress : callable, optional
        Called with a line of text after each batch.

    Returns
    -------
    dict
        ``max_instructions`` (over every counted call), ``median_instructions``, ``n_calls``,
        ``worst`` (the costliest pair's inputs, instructions, statuses and work units),
        ``status_count`` (per status code over every call), ``fallback_frac`` (cold and warm steps of
        the random pairs),
        ``max_units`` (work units paid) and ``history`` (the maximum after each batch).
    """
    from pcs.design.problem import MpcProblem
    from pcs.design.status import STATUSES

    problem = problem or MpcProblem()
    rng = np.random.default_rng(seed)
    draws = random_in_range_cases(problem, 2 * n_random, seed)
    pairs = [(draws[2 * i], draws[2 * i + 1]) for i in range(n_random)]
    with tempfile.TemporaryDirectory(prefix="pcs-search-") as tmp:
        cost, status, units = _costs(backend, pairs, problem, tmp)
        history = [int(cost.max())]
        if progress:
            progress(f"{backend}: {n_random} random pairs, most instructions in one call {history[-1]:,}")
        for r in range(rounds):
            order = np.argsort(cost.max(axis=1))[::-1][:max(1, n_mutate // 10)]
            parents = [pairs[i] for i in order]
            mutants = []
            for k in range(n_mutate):
                a, b = parents[k % len(parents)]
                which = rng.integers(3)
                mutants.append((_mutate(rng, a, problem) if which != 1 else a,
                                _mutate(rng, b, problem) if which != 0 else b))
            c2, s2, u2 = _costs(backend, mutants, problem, tmp)
            pairs += mutants
            cost, status, units = np.vstack([cost, c2]), np.vstack([status, s2]), np.vstack([units, u2])
            history.append(int(cost.max()))
            if progress:
                progress(f"{backend}: mutation round {r + 1}/{rounds}, most instructions in one call {history[-1]:,}")
    w = int(np.argmax(cost.max(axis=1)))
    flat = status.ravel()
    return {
        "backend": backend, "seed": seed, "n_calls": int(cost.size),
        "max_instructions": int(cost.max()), "median_instructions": int(np.median(cost)),
        "max_units": int(units.max()),
        "status_count": {n: int(np.sum(flat == c)) for c, n, _ in STATUSES if np.any(flat == c)},
        # over the random pairs only (the mutants are drawn towards the costliest inputs)
        "fallback_frac": {"cold": float(np.mean(status[:n_random, 0] > 1)),
                          "warm": float(np.mean(status[:n_random, 1] > 1))},
        "worst": {"instructions": [int(x) for x in cost[w]], "status": [int(x) for x in status[w]],
                  "units": [int(x) for x in units[w]], "inputs": [list(p) for p in pairs[w]]},
        "history": history,
    }


def format_search(res):
    """One line per search result."""
    fb = res["fallback_frac"]
    return (f"{res['backend']}: worst-case search over {res['n_calls']} calls: most instructions in one call "
            f"{res['max_instructions']:,} (median {res['median_instructions']:,}), most work units "
            f"{res['max_units']}; fallback of the random pairs: cold {100 * fb['cold']:.1f} %, warm from an unrelated plan "
            f"{100 * fb['warm']:.1f} %; by round {res['history']}")
