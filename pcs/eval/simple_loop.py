"""Closed loop on the simplified model (paper Sec. IV-A, Fig. 7).

The compiled controller drives the control model itself, eq. (1)-(3)
(:class:`pcs.plant.simple.SimplifiedPlant`), with constant T_cab and COP,
beta = 1, and a stepped DACP target whose levels are reachable within the
bounds.  The loop has the shape every loop in this project has::

    command = controller.step(measurement, preview)
    measurement = plant.step(command, conditions)

Default scenario (documented choice): T_cab = 30 degC, T_amb = 35 degC,
COP = 2.0, paper gamma, start T_evap = 8 degC, W_bl = 0.10 kg/s; target
segments of 30 control steps (90 s) at 2000, 1400, 2300 and 1700 W; the
upper bound T̄_evap is 10 degC, lowered to 8 degC in the third segment to
show a time-varying bound.

The paper scenario (:class:`PaperScenario`, ``pcs bench --scenario paper``) is
the solver issue's loop on the exact paper problem: move penalties of 1e-3 on
the raw dW_bl [kg/s] and T_evap_targ [degC] changes (``rho_dW_W`` 2.5e-6,
``rho_dT_W`` 0.064 in the scaled calibration), T̄_evap 12 degC, T_amb 40 degC,
T_cab 30 degC, 250 steps; targets 2000 W (steps 0-19), 1500 W (20-49),
2100 W (50-79), then 1800 + 300 sin(2 pi k / 40) W.  The segment lengths are
this project's choice (the issue names the levels and the set-point changes at
k = 20 and 50).
"""

import math

from dataclasses import dataclass

import numpy as np

from pcs.plant.simple import SimplifiedPlant

__all__ = ["Scenario", "PaperScenario", "SCENARIOS", "scenario_named", "run_simple_loop", "tracking_report",
           "plot_simple_loop", "LOG_KEYS"]

#: Per-step series of :func:`run_simple_loop` (the names carry their units).
LOG_KEYS = ("T_evap_C", "W_bl_kgps", "dW_bl_kgps", "T_evap_targ_C", "DACP_W", "P_targ_W", "T_evap_max_C",
            "status", "iterations", "solve_time_s", "cost_W")


@dataclass
class Scenario:
    """Targets of the simplified-model loop.

    Attributes
    ----------
    levels_W : tuple of float
        DACP target of each segment, W.
    segment_steps : int
        Control steps per segment.
    T_evap_max_C : tuple of float
        Upper bound T̄_evap per segment, degC.
    """

    levels_W: tuple = (2000.0, 1400.0, 2300.0, 1700.0)
    segment_steps: int = 30
    T_evap_max_C: tuple = (10.0, 10.0, 8.0, 10.0)
    #: The simplified plant's constant conditions (SimplifiedPlant keywords).
    plant_conditions = {}
    #: Calibration overrides the scenario's problem takes (none: the problem's own).
    calib = {}

    @property
    def n_steps(self):
        """Control steps of all segments."""
        return self.segment_steps * len(self.levels_W)

    @classmethod
    def for_steps(cls, n_steps):
        """The default scenario stretched so its segments cover ``n_steps``."""
        return cls(segment_steps=max(1, -(-n_steps // 4)))

    def target_W(self, k):
        """DACP target at control step k (held after the last segment), W."""
        return self.levels_W[min(k // self.segment_steps, len(self.levels_W) - 1)]

    def bound_C(self, k):
        """T̄_evap at control step k, degC."""
        return self.T_evap_max_C[min(k // self.segment_steps, len(self.T_evap_max_C) - 1)]

    def preview(self, k, N):
        """The controller's preview fields at step k over stages 0..N (beta = 1)."""
        return {
            "P_targ_W": [self.target_W(k + i) for i in range(N + 1)],
            "beta": [1.0] * (N + 1),
            "T_evap_max_C": [self.bound_C(k + i) for i in range(N + 1)],
        }


class PaperScenario(Scenario):
    """The solver issue's loop on the exact paper problem (module doc): its own targets, bound, plant
    conditions and calibration, :class:`Scenario`'s preview."""

    n_steps = 250  # a class attribute: it shadows Scenario's property
    plant_conditions = {"T_cab_C": 30.0, "T_amb_C": 40.0}
    calib = {"rho_dW_W": 2.5e-6, "rho_dT_W": 0.064}

    def target_W(self, k):
        """DACP target at control step k, W."""
        if k < 20:
            return 2000.0
        if k < 50:
            return 1500.0
        if k < 80:
            return 2100.0
        return 1800.0 + 300.0 * math.sin(2.0 * math.pi * k / 40.0)

    def bound_C(self, k):
        """T̄_evap at control step k, degC."""
        return 12.0


#: The loops ``pcs bench --scenario`` knows.
SCENARIOS = ("loop", "paper")


def scenario_named(name, n_steps):
    """``"loop"``: :class:`Scenario` stretched over ``n_steps``; ``"paper"``: :class:`PaperScenario`."""
    if name == "loop":
        return Scenario.for_steps(n_steps)
    if name == "paper":
        return PaperScenario()
    raise ValueError(f"unknown scenario {name!r}; choose one of {', '.join(SCENARIOS)}")


def run_simple_loop(controller, gamma, scenario=None, n_steps=None, label=None):
    """Run a controller (any backend) on the simplified plant.

    Parameters
    ----------
    controller : object
        ``step(measurement, preview) -> StepResult``, with ``N`` and ``problem``.
    gamma : sequence of 7
        The plant's model parameters.
    scenario : Scenario, optional
    n_steps : int, optional
        Default: the scenario's.

    Returns
    -------
    dict of numpy arrays
        Per control step k: ``t_s`` and :data:`LOG_KEYS`; ``segment_steps``.
    """
    scenario = scenario or Scenario()
    n_steps = n_steps or scenario.n_steps
    N = controller.N
    plant = SimplifiedPlant(gamma, **scenario.plant_conditions)
    rows = {k: [] for k in LOG_KEYS}
    from pcs.progress import bar

    progress = bar(label or "simplified-model closed loop", n_steps, unit="control step")
    for k in range(n_steps):
        progress.update(1)
        meas = plant.measure()
        preview = scenario.preview(k, N)
        res = controller.step(meas, preview)
        for key, val in (("T_evap_C", meas.T_evap_C), ("W_bl_kgps", meas.W_bl_kgps), ("DACP_W", plant.dacp_W()),
                         ("P_targ_W", preview["P_targ_W"][0]), ("T_evap_max_C", preview["T_evap_max_C"][0]),
                         ("dW_bl_kgps", res.dW_bl_kgps), ("T_evap_targ_C", res.T_evap_targ_C),
                         ("status", res.status), ("iterations", res.iterations),
                         ("solve_time_s", res.solve_time_s), ("cost_W", res.cost_W)):
            rows[key].append(val)
        plant.step(res)
    progress.close()
    out = {k: np.asarray(v) for k, v in rows.items()}
    out["t_s"] = np.arange(n_steps) * controller.problem.Ts_s
    out["segment_steps"] = scenario.segment_steps
    return out


def tracking_report(run, calib, settle_steps=5, tol=1e-6):
    """Tracking and constraint figures of a simple-loop run.

    Parameters
    ----------
    run : dict
        From :func:`run_simple_loop`.
    calib : mapping
        Bounds (``T_evap_min_C``, ``W_bl_min_kgps``, ...).
    settle_steps : int
        Steps at the start of each segment excluded from the tracking check.
    tol : float
        A bound counts as violated beyond it, in the bound's own unit (K, kg/s).

    Returns
    -------
    dict
        ``max_rel_err_after_settle`` (per segment and overall, -),
        ``constraint_violations`` (count of steps with any bound violated
        beyond ``tol``), ``statuses`` (count per status), solve times.
    """
    seg = run["segment_steps"]
    n = len(run["DACP_W"])
    errs = []
    for start in range(0, n, seg):
        sl = slice(start + settle_steps, min(start + seg, n))
        e = np.abs(run["DACP_W"][sl] - run["P_targ_W"][sl]) / np.abs(run["P_targ_W"][sl])
        errs.append(float(e.max()) if e.size else 0.0)
    te, wb = run["T_evap_C"], run["W_bl_kgps"]
    viol = (
        (te[1:] < calib["T_evap_min_C"] - tol)
        | (te[1:] > run["T_evap_max_C"][:-1] + 1e-3)
        | (wb[1:] < calib["W_bl_min_kgps"] - tol)
        | (wb[1:] > calib["W_bl_max_kgps"] + tol)
    )
    viol_u = (
        (np.abs(run["dW_bl_kgps"]) > calib["dW_bl_max_kgps"] + tol)
        | (run["T_evap_targ_C"] < calib["T_targ_min_C"] - tol)
        | (run["T_evap_targ_C"] > calib["T_targ_max_C"] + tol)
    )
    st = run["solve_time_s"] * 1e6
    return {
        "n_steps": n,
        "max_rel_err_after_settle": max(errs),
        "max_rel_err_per_segment": errs,
        "constraint_violations": int(viol.sum() + viol_u.sum()),
        "statuses": {str(s): int((run["status"] == s).sum()) for s in np.unique(run["status"])},
        "solve_us_median": float(np.median(st)),
        "solve_us_max": float(st.max()),
        "iterations_max": int(run["iterations"].max()),
    }


def plot_simple_loop(run, calib, path):
    """Write a figure like the paper's Fig. 7 (bounds dotted) to ``path``."""
    from pcs.paths import setup_caches

    setup_caches()
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t = run["t_s"]
    fig, ax = plt.subplots(5, 1, figsize=(7.5, 9.5), sharex=True)
    ax[0].plot(t, run["DACP_W"] / 1000, label="P_DACP")
    ax[0].plot(t, run["P_targ_W"] / 1000, "k--", label="P_DACP,targ")
    ax[0].set_ylabel("DACP [kW]")
    ax[0].legend(loc="best", fontsize=8)
    ax[1].plot(t, run["T_evap_C"])
    ax[1].plot(t, run["T_evap_max_C"], "r:", t, np.full_like(t, calib["T_evap_min_C"]), "r:")
    ax[1].set_ylabel("T_evap [°C]")
    ax[2].plot(t, run["W_bl_kgps"])
    ax[2].axhline(calib["W_bl_min_kgps"], color="r", ls=":")
    ax[2].axhline(calib["W_bl_max_kgps"], color="r", ls=":")
    ax[2].set_ylabel("W_bl [kg/s]")
    ax[3].step(t, run["dW_bl_kgps"], where="post")
    ax[3].axhline(calib["dW_bl_max_kgps"], color="r", ls=":")
    ax[3].axhline(-calib["dW_bl_max_kgps"], color="r", ls=":")
    ax[3].set_ylabel("ΔW_bl [kg/s]")
    ax[4].step(t, run["T_evap_targ_C"], where="post")
    ax[4].axhline(calib["T_targ_min_C"], color="r", ls=":")
    ax[4].axhline(calib["T_targ_max_C"], color="r", ls=":")
    ax[4].set_ylabel("T_evap,targ [°C]")
    ax[4].set_xlabel("time [s]")
    fig.suptitle("PCS on the simplified model (paper Sec. IV-A, Fig. 7)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
