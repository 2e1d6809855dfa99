"""The Python reference solver: CasADi ``nlpsol('ipopt')`` on the same NLP.

This is the stack the paper used (MPCTools = CasADi + Ipopt), run straight
from Python.  Every compiled backend is compared against it.  It takes the
NLP from :func:`pcs.design.nlp.build_nlp`, so the equations are the same
ones the code generator exports.  Behind the controller interface
(backend ``casadi``) it is called by the C step shell through the callback
backend (:mod:`pcs.bindings.callback`): :meth:`ReferenceSolver.solve_packed`.
"""

import casadi as ca
import numpy as np

from pcs.design.nlp import build_nlp, cold_guess, nlp_bounds, pack_params
from pcs.design.status import STATUS_BY_NAME

__all__ = ["ReferenceSolver", "ipopt_status"]

_IPOPT_OK = {"Solve_Succeeded": "OK", "Solved_To_Acceptable_Level": "ACCEPTABLE",
             "Maximum_Iterations_Exceeded": "MAX_ITER"}


def ipopt_status(return_status):
    """The PCS_STATUS_* code of an Ipopt return status text."""
    return STATUS_BY_NAME[_IPOPT_OK.get(return_status, "SOLVER_FAILED")]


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
                "option_file_name": "",  # no ambient configuration: an ipopt.opt in the cwd is not read
            },
        }
        eco = float(self.calib.get("economic", 0.0)) != 0.0  # the variant the C would pick
        fn = self.nlp.functions
        f = fn["eco_nlp_f"](self.nlp.v, self.nlp.p) if eco else self.nlp.f
        self.solver = ca.nlpsol(
            "pcs_reference", "ipopt", {"x": self.nlp.v, "p": self.nlp.p, "f": f, "g": self.nlp.g}, opts,
        )
        self.lbv, self.ubv, self.lbg, self.ubg = nlp_bounds(problem, self.calib)
        self.predict = fn["eco_predict" if eco else "predict"]

    def initial_guess(self, T_targ_prev_C=None):
        """Cold-start guess: no blower move, target held at the previous target."""
        t = T_targ_prev_C
        if t is None:
            t = 0.5 * (self.calib["T_targ_min_C"] + self.calib["T_targ_max_C"])
        return cold_guess(t, self.lbv, self.ubv)

    def solve_packed(self, p, v0, bounds=None):
        """Solve from a packed parameter vector.

        Parameters
        ----------
        p : array
            NLP parameter vector (:func:`pcs.design.nlp.pack_params`).
        v0 : array of 2N
            Initial guess.
        bounds : (lbv, ubv, lbg, ubg), optional
            Default: the calibration's.

        Returns
        -------
        (numpy.ndarray, int, int, float)
            Plan v, PCS_STATUS_* code, iterations, objective (W).
        """
        lbv, ubv, lbg, ubg = bounds if bounds is not None else (self.lbv, self.ubv, self.lbg, self.ubg)
        sol = self.solver(x0=v0, p=p, lbx=lbv, ubx=ubv, lbg=lbg, ubg=ubg)
        stats = self.solver.stats()
        self.last_return_status = stats.get("return_status")
        return (np.asarray(sol["x"]).ravel(), ipopt_status(self.last_return_status),
                int(stats.get("iter_count", -1)), float(sol["f"]))

    def solve(self, meas, preview, v0=None, T_targ_prev_C=None):
        """Solve one case.

        Parameters
        ----------
        meas : mapping
            The measurement fields (``T_evap_C`` degC, ``W_bl_kgps`` kg/s,
            ``T_cab_C`` degC, ``T_amb_C`` degC, ``COP`` -).
        preview : mapping
            ``P_targ_W`` W, ``beta`` -, ``T_evap_max_C`` degC, N+1 values each.
        v0 : array of 2N, optional
            Initial guess (default :meth:`initial_guess`).
        T_targ_prev_C : float, optional
            The previous target (default: the middle of the target range).

        Returns
        -------
        dict
            ``v`` (plan), ``cost_W``, ``paper_cost_W``, ``status`` (code),
            ``ipopt_status``, ``iterations``, the predictions
            ``T_evap_pred_C``, ``W_bl_pred_kgps``, ``DACP_pred_W`` (the
            output fields' names), ``p``.
        """
        p = pack_params(self.problem, meas, preview, self.calib, T_targ_prev_C)
        if v0 is None:
            v0 = self.initial_guess(T_targ_prev_C)
        v, status, iterations, cost = self.solve_packed(p, v0)
        t_evap, w_bl, p_dacp, paper_cost, t_cab, p_elec, _ = self.predict(v, p)
        return {
            "v": v,
            "cost_W": cost,
            "paper_cost_W": float(paper_cost),
            "status": status,
            "ipopt_status": self.last_return_status,
            "iterations": iterations,
            "T_evap_pred_C": np.asarray(t_evap).ravel(),
            "W_bl_pred_kgps": np.asarray(w_bl).ravel(),
            "DACP_pred_W": np.asarray(p_dacp).ravel(),
            "T_cab_pred_C": np.asarray(t_cab).ravel(),
            "P_elec_pred_W": np.asarray(p_elec).ravel(),
            "p": p,
        }
