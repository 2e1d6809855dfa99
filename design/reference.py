"""The Python reference solver: CasADi ``nlpsol('ipopt')`` on the same NLP.

This is the stack the paper used (MPCTools = CasADi + Ipopt), run straight
from Python.  Every compiled backend is compared against it.  It takes the
NLP from :func:`pcs.design.nlp.build_nlp`, so the equations are the same
ones the code generator exports.
"""

import casadi as ca
import numpy as np

from pcs.design.nlp import build_nlp, cold_guess, nlp_bounds, pack_params
from pcs.design.status import STATUS_BY_NAME

__all__ = ["ReferenceSolver"]

_IPOPT_OK = {"Solve_Succeeded": "OK", "Solved_To_Acceptable_Level": "ACCEPTABLE",
             "Maximum_Iterations_Exceeded": "MAX_ITER"}


class ReferenceSolver:
    """Solve eq. (MPC-PCS) with CasADi's Ipopt from Python.

    Parameters
    ----------
    problem : MpcProblem
    calib : mapping, optional
        Calibration overrides (same keys as ``problem.calibration()``).
    """

    def __init__(self, problem, calib=None):
        self.problem = problem
        self.calib = dict(problem.calibration(), **(calib or {}))
        self.nlp = build_nlp(problem)
        opts = {
            "print_time": False,
            "ipopt": {
                "tol": problem.ipopt_tol,
                "max_iter": problem.ipopt_max_iter,
                "print_level": 0,
                "sb": "yes",
            },
        }
        self.solver = ca.nlpsol(
            "pcs_reference", "ipopt",
            {"x": self.nlp.v, "p": self.nlp.p, "f": self.nlp.f, "g": self.nlp.g}, opts,
        )
        self.lbv, self.ubv, self.lbg, self.ubg = nlp_bounds(problem, self.calib)
        self.predict = self.nlp.functions["predict"]

    def initial_guess(self, meas):
        """Cold-start guess: no blower move, target at the previous target."""
        t = meas.get("T_targ_prev")
        if t is None:
            t = 0.5 * (self.calib["T_targ_min"] + self.calib["T_targ_max"])
        return cold_guess(t, self.lbv, self.ubv)

    def solve(self, meas, preview, v0=None):
        """Solve one case.

        Parameters
        ----------
        meas : mapping
            ``T_evap`` degC, ``W_bl`` kg/s, ``T_cab`` degC, ``T_amb`` degC,
            ``COP`` -, optional ``T_targ_prev`` degC.
        preview : mapping
            ``P_targ`` W, ``beta`` -, ``T_evap_max`` degC, N+1 values each.
        v0 : array of 2N, optional
            Initial guess (default :meth:`initial_guess`).

        Returns
        -------
        dict
            ``v`` (plan), ``cost`` W, ``status`` (code), ``ipopt_status``,
            ``iterations``, ``T_evap``/``W_bl``/``DACP`` predictions.
        """
        p = pack_params(self.problem, meas, preview, self.calib)
        if v0 is None:
            v0 = self.initial_guess(meas)
        sol = self.solver(x0=v0, p=p, lbx=self.lbv, ubx=self.ubv, lbg=self.lbg, ubg=self.ubg)
        stats = self.solver.stats()
        name = _IPOPT_OK.get(stats.get("return_status"), "SOLVER_FAILED")
        v = np.asarray(sol["x"]).ravel()
        t_evap, w_bl, p_dacp, paper_cost = self.predict(v, p)
        return {
            "v": v,
            "cost": float(sol["f"]),
            "paper_cost": float(paper_cost),
            "status": STATUS_BY_NAME[name],
            "ipopt_status": stats.get("return_status"),
            "iterations": int(stats.get("iter_count", -1)),
            "T_evap": np.asarray(t_evap).ravel(),
            "W_bl": np.asarray(w_bl).ravel(),
            "DACP": np.asarray(p_dacp).ravel(),
            "p": p,
        }
