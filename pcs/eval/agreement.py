"""Agreement of a compiled backend with the Python Ipopt reference.

Two protocols, both against :class:`pcs.design.reference.ReferenceSolver`
(CasADi ``nlpsol('ipopt')``, tolerance 1e-8):

* **random feasible cases**, each solved from a cold start (no previous
  plan): cases are feasible by construction (a random input sequence inside
  the input bounds whose states respect the state bounds; its DACP,
  perturbed by up to 10 %, is the target);
* **closed loop**: the backend drives the simplified model (paper
  Sec. IV-A scenario) with its warm start; at every step the reference
  solves the very same problem (same measurement, previews and previous
  target).

Per step: cost relative difference, max |ΔDACP| over the horizon (W), and
|ΔW_bl(0) difference| / (2 ΔW_max) (fraction of the move's range).  T_evap,targ
is not compared: the optimum is flat along it.
"""

import numpy as np

from pcs.design import fields as F
from pcs.design import model
from pcs.design.reference import ReferenceSolver
from pcs.eval.simple_loop import Scenario
from pcs.plant.simple import SimplifiedPlant

__all__ = ["random_in_range_cases", "random_feasible_cases", "compare_cases", "compare_closed_loop", "summarise", "TOLERANCES"]

#: Acceptance of the SQP backend (issue: cost 1e-4 relative, DACP 1 W,
#: first dW_bl 1e-3 of its range, in >= 99 % of steps).
TOLERANCES = {"cost_rel": 1e-4, "dacp_W": 1.0, "dw_frac": 1e-3}


def random_feasible_cases(problem, n, seed=0):
    """Return ``n`` (measurement, preview) pairs feasible by construction."""
    rng = np.random.default_rng(seed)
    c = problem.calibration()
    N = problem.N
    cases = []
    while len(cases) < n:
        meas = {
            "T_evap_C": rng.uniform(1.0, 9.0), "W_bl_kgps": rng.uniform(0.06, 0.14),
            "T_cab_C": rng.uniform(22.0, 40.0), "T_amb_C": rng.uniform(25.0, 45.0), "COP": rng.uniform(1.5, 4.0),
        }
        dw = rng.uniform(-0.02, 0.02, N)
        tt = rng.uniform(c["T_targ_min_C"], c["T_targ_max_C"], N)
        te, wb = model.simulate(c["gamma"], meas["T_evap_C"], meas["W_bl_kgps"], dw, tt, meas["T_amb_C"])
        te, wb = np.array(te), np.array(wb)
        if (te[1:].min() < c["T_evap_min_C"] + 0.05 or wb[1:].min() < c["W_bl_min_kgps"]
                or wb[1:].max() > c["W_bl_max_kgps"]):
            continue
        tbar = rng.uniform(max(te.max(), 0.0) + 0.2, 16.0)
        dacp = np.array([model.dacp(c["gamma"], te[i], wb[i], meas["T_cab_C"]) for i in range(N + 1)])
        preview = {
            "P_targ_W": (dacp * rng.uniform(0.9, 1.1, N + 1)).tolist(),
            "beta": rng.uniform(0.9, 1.1, N + 1).tolist(),
            "T_evap_max_C": [tbar] * (N + 1),
        }
        cases.append((meas, preview))
    return cases


def random_in_range_cases(problem, n, seed=0):
    """Return ``n`` (measurement, preview) pairs drawn uniformly over each field's whole physical range.

    Unlike :func:`random_feasible_cases` nothing makes them feasible or typical: the measurements
    (the paper's five) anywhere in their ranges; each preview either one value for the horizon or one
    per stage, ``T_evap_max_C`` kept at or above ``T_evap_min_C`` (the only preview rule), so that
    every case passes the input checks and reaches the optimiser.
    """
    rng = np.random.default_rng(seed)
    c = problem.calibration()
    N = problem.N

    def stages(lo, hi):
        return (rng.uniform(lo, hi, N + 1) if rng.random() < 0.5 else np.full(N + 1, rng.uniform(lo, hi))).tolist()

    cases = []
    for _ in range(n):
        meas = {f.name: float(rng.uniform(*f.range)) for f in F.of_role(F.MEASUREMENT) if f.neutral is None}
        preview = {"P_targ_W": stages(*F.field("P_targ_W").range), "beta": stages(*F.field("beta").range),
                   "T_evap_max_C": stages(c["T_evap_min_C"], F.field("T_evap_max_C").range[1])}
        cases.append((meas, preview))
    return cases


def _metrics(res, ref, dw_range):
    return (
        abs(res.cost_W - ref["cost_W"]) / abs(ref["cost_W"]),
        float(np.abs(res.DACP_pred_W - ref["DACP_pred_W"]).max()),
        abs(res.dW_bl_kgps - ref["v"][0]) / dw_range,
    )


def compare_cases(controller, cases, reference=None):
    """Cold-start agreement on independent cases.

    Returns
    -------
    numpy.ndarray, shape (n, 3)
        Per case: cost relative difference, max |ΔDACP| (W), |ΔdW_bl(0)| / range.
    """
    ref = reference or ReferenceSolver(controller.problem, controller.calib)
    rng = 2 * controller.calib["dW_bl_max_kgps"]
    out = []
    for meas, preview in cases:
        controller.reset()
        res = controller.step(meas, preview)
        out.append(_metrics(res, ref.solve(meas, preview), rng))
    return np.asarray(out)


def compare_closed_loop(controller, n_steps=240, reference=None):
    """Warm-started agreement along the simplified-model closed loop.

    Returns
    -------
    numpy.ndarray, shape (n_steps, 3)
    """
    ref = reference or ReferenceSolver(controller.problem, controller.calib)
    c = controller.calib
    rng = 2 * c["dW_bl_max_kgps"]
    scenario = Scenario.for_steps(n_steps)
    plant = SimplifiedPlant(c["gamma"])
    N = controller.N
    controller.reset()
    t_prev = 0.5 * (c["T_targ_min_C"] + c["T_targ_max_C"])
    out = []
    for k in range(n_steps):
        meas = plant.measure()
        preview = scenario.preview(k, N)
        res = controller.step(meas, preview)
        out.append(_metrics(res, ref.solve(vars(meas), preview, T_targ_prev_C=t_prev), rng))
        t_prev = res.T_evap_targ_C
        plant.step(res)
    return np.asarray(out)


def summarise(metrics, tol=None):
    """Distribution of the three metrics and the share of steps within all tolerances."""
    tol = tol or TOLERANCES
    m = np.asarray(metrics)
    ok = (m[:, 0] <= tol["cost_rel"]) & (m[:, 1] <= tol["dacp_W"]) & (m[:, 2] <= tol["dw_frac"])
    out = {"n": int(len(m)), "frac_within_all": float(ok.mean())}
    for j, name in enumerate(("cost_rel", "dacp_W", "dw_frac")):
        col = m[:, j]
        out[name] = {"median": float(np.median(col)), "p99": float(np.percentile(col, 99)),
                     "max": float(col.max()), "worst_case": int(np.argmax(col))}
    return out
