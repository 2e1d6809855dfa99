"""Closed loop on the simplified model (paper Sec. IV-A, Fig. 7).

The compiled controller drives the control model itself, eq. (1)-(3), as
the plant, with constant T_cab and COP, beta = 1, and a stepped DACP target
whose levels are reachable within the bounds.  The loop has the shape every
loop in this project has::

    command = controller.step(measurement, preview)
    measurement = plant.step(command, conditions)

Default scenario (documented choice): T_cab = 30 degC, T_amb = 35 degC,
COP = 2.0, paper gamma, start T_evap = 8 degC, W_bl = 0.10 kg/s; target
segments of 30 control steps (90 s) at 2000, 1400, 2300 and 1700 W; the
upper bound T̄_evap is 10 degC, lowered to 8 degC in the third segment to
show a time-varying bound.
"""

from dataclasses import dataclass

import numpy as np

from pcs.design import model

__all__ = ["SimplifiedPlant", "Scenario", "run_simple_loop", "tracking_report", "plot_simple_loop"]


@dataclass
class SimpleMeasurement:
    """What the simplified plant reports (degC, kg/s, -)."""

    T_evap: float
    W_bl: float
    T_cab: float
    T_amb: float
    COP: float


class SimplifiedPlant:
    """Eq. (1)-(3) as a plant, sampled at the control period.

    Parameters
    ----------
    gamma : sequence of 7
        Model parameters.
    T_evap0 : float
        Initial evaporator wall temperature, degC.
    W_bl0 : float
        Initial blower flow, kg/s.
    T_cab, T_amb : float
        Cabin and ambient temperatures (constant), degC.
    COP : float
        Coefficient of performance (constant), -.
    """

    def __init__(self, gamma, T_evap0=8.0, W_bl0=0.10, T_cab=30.0, T_amb=35.0, COP=2.0):
        self.gamma = tuple(gamma)
        self.state = SimpleMeasurement(T_evap0, W_bl0, T_cab, T_amb, COP)

    def measure(self):
        """The current measurement."""
        return self.state

    def dacp(self):
        """DACP of the current state, W (eq. 0 with eq. 3)."""
        s = self.state
        return model.dacp(self.gamma, s.T_evap, s.W_bl, s.T_cab)

    def step(self, command, conditions=None):
        """Advance one control period with ``command.dW_bl``, ``command.T_evap_targ``."""
        s = self.state
        t_next = model.t_evap_next(self.gamma, s.T_evap, s.W_bl, command.dW_bl, command.T_evap_targ, s.T_amb)
        w_next = model.w_bl_next(s.W_bl, command.dW_bl)
        self.state = SimpleMeasurement(t_next, w_next, s.T_cab, s.T_amb, s.COP)
        return self.state


@dataclass
class Scenario:
    """Targets of the simplified-model loop.

    Attributes
    ----------
    levels_W : tuple of float
        DACP target of each segment, W.
    segment_steps : int
        Control steps per segment.
    t_evap_max : tuple of float
        Upper bound T̄_evap per segment, degC.
    """

    levels_W: tuple = (2000.0, 1400.0, 2300.0, 1700.0)
    segment_steps: int = 30
    t_evap_max: tuple = (10.0, 10.0, 8.0, 10.0)

    @property
    def n_steps(self):
        """Control steps of all segments."""
        return self.segment_steps * len(self.levels_W)

    @classmethod
    def for_steps(cls, n_steps):
        """The default scenario stretched so its segments cover ``n_steps``."""
        return cls(segment_steps=max(1, -(-n_steps // 4)))

    def target(self, k):
        """DACP target at control step k (held after the last segment), W."""
        return self.levels_W[min(k // self.segment_steps, len(self.levels_W) - 1)]

    def bound(self, k):
        """T̄_evap at control step k, degC."""
        return self.t_evap_max[min(k // self.segment_steps, len(self.t_evap_max) - 1)]

    def preview(self, k, N):
        """The controller's previews at step k over stages 0..N (beta = 1)."""
        return {
            "P_targ": [self.target(k + i) for i in range(N + 1)],
            "beta": [1.0] * (N + 1),
            "T_evap_max": [self.bound(k + i) for i in range(N + 1)],
        }


def run_simple_loop(controller, gamma, scenario=None, n_steps=None):
    """Run the compiled (or reference) controller on the simplified plant.

    Returns
    -------
    dict of numpy arrays
        Per control step k: ``t_s``, ``T_evap``, ``W_bl``, ``dW_bl``,
        ``T_evap_targ``, ``DACP``, ``P_targ``, ``T_evap_max``, ``status``,
        ``iterations``, ``solve_time_s``, ``cost``.
    """
    scenario = scenario or Scenario()
    n_steps = n_steps or scenario.n_steps
    N = controller.N
    plant = SimplifiedPlant(gamma)
    rows = {k: [] for k in ("T_evap", "W_bl", "dW_bl", "T_evap_targ", "DACP", "P_targ", "T_evap_max",
                            "status", "iterations", "solve_time_s", "cost")}
    for k in range(n_steps):
        meas = plant.measure()
        preview = scenario.preview(k, N)
        res = controller.step(meas, preview)
        rows["T_evap"].append(meas.T_evap)
        rows["W_bl"].append(meas.W_bl)
        rows["DACP"].append(plant.dacp())
        rows["P_targ"].append(preview["P_targ"][0])
        rows["T_evap_max"].append(preview["T_evap_max"][0])
        rows["dW_bl"].append(res.dW_bl)
        rows["T_evap_targ"].append(res.T_evap_targ)
        rows["status"].append(res.status)
        rows["iterations"].append(res.iterations)
        rows["solve_time_s"].append(res.solve_time_s)
        rows["cost"].append(res.cost)
        plant.step(res)
    out = {k: np.asarray(v) for k, v in rows.items()}
    out["t_s"] = np.arange(n_steps) * 3.0
    out["segment_steps"] = scenario.segment_steps
    return out


def tracking_report(run, calib, settle_steps=5):
    """Tracking and constraint figures of a simple-loop run.

    Parameters
    ----------
    run : dict
        From :func:`run_simple_loop`.
    calib : mapping
        Bounds (``T_evap_min``, ``W_bl_min``, ...).
    settle_steps : int
        Steps at the start of each segment excluded from the tracking check.

    Returns
    -------
    dict
        ``max_rel_err_after_settle`` (per segment and overall, -),
        ``constraint_violations`` (count of steps with any bound violated,
        1e-6 tolerance), ``statuses`` (count per status), solve times.
    """
    tol = 1e-6
    seg = run["segment_steps"]
    n = len(run["DACP"])
    errs = []
    for start in range(0, n, seg):
        sl = slice(start + settle_steps, min(start + seg, n))
        e = np.abs(run["DACP"][sl] - run["P_targ"][sl]) / np.abs(run["P_targ"][sl])
        errs.append(float(e.max()) if e.size else 0.0)
    viol = (
        (run["T_evap"][1:] < calib["T_evap_min"] - tol)
        | (run["T_evap"][1:] > run["T_evap_max"][:-1] + 1e-3)
        | (run["W_bl"][1:] < calib["W_bl_min"] - tol)
        | (run["W_bl"][1:] > calib["W_bl_max"] + tol)
    )
    viol_u = (
        (np.abs(run["dW_bl"]) > calib["dW_bl_max"] + tol)
        | (run["T_evap_targ"] < calib["T_targ_min"] - tol)
        | (run["T_evap_targ"] > calib["T_targ_max"] + tol)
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
    ax[0].plot(t, run["DACP"] / 1000, label="P_DACP")
    ax[0].plot(t, run["P_targ"] / 1000, "k--", label="P_DACP,targ")
    ax[0].set_ylabel("DACP [kW]")
    ax[0].legend(loc="best", fontsize=8)
    ax[1].plot(t, run["T_evap"])
    ax[1].plot(t, run["T_evap_max"], "r:", t, np.full_like(t, calib["T_evap_min"]), "r:")
    ax[1].set_ylabel("T_evap [°C]")
    ax[2].plot(t, run["W_bl"])
    ax[2].axhline(calib["W_bl_min"], color="r", ls=":")
    ax[2].axhline(calib["W_bl_max"], color="r", ls=":")
    ax[2].set_ylabel("W_bl [kg/s]")
    ax[3].step(t, run["dW_bl"], where="post")
    ax[3].axhline(calib["dW_bl_max"], color="r", ls=":")
    ax[3].axhline(-calib["dW_bl_max"], color="r", ls=":")
    ax[3].set_ylabel("ΔW_bl [kg/s]")
    ax[4].step(t, run["T_evap_targ"], where="post")
    ax[4].axhline(calib["T_targ_min"], color="r", ls=":")
    ax[4].axhline(calib["T_targ_max"], color="r", ls=":")
    ax[4].set_ylabel("T_evap,targ [°C]")
    ax[4].set_xlabel("time [s]")
    fig.suptitle("PCS on the simplified model (paper Sec. IV-A, Fig. 7)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
