"""The hindsight bound: the least energy at equal comfort with the whole cycle known in advance.

pcs-eco plans 30 s ahead and is judged over a whole drive cycle.  This study
asks what a controller with pcs-eco's levers (coil target, blower flow, the
front-end fan's duty request) and bounds could save on one cell if it knew
everything in advance -- the whole cycle's speed, the weather, the plant's
own disturbances -- at the comfort of the benchmark:

1. **The benchmark** runs on the plant; its 3-s states and its SET
   (pythermalcomfort, the report's assumptions) are the reference.
2. **The model** is pcs-eco's own (:mod:`pcs.design`: eq. 1-3 with the
   plant's γ, the two-node cabin, the moisture balance, the power model).
   Along a recorded run its one-step residuals -- the cabin's and the
   interior's heat gains, the moisture source, the coil's error -- are
   identified per step, with the ratio of the plant's electric power to the
   power model's (:func:`residuals`), so the model reproduces that run.
3. **The plan** minimises the model's electric energy over the whole cycle
   (one NLP, multiple shooting, CasADi + Ipopt) subject to the comfort
   constraint of the ``mode`` (SET linearised per step about the recorded
   run, :func:`pcs.hil.comfort.set_sensitivities`; soft, with an exact L1
   penalty), the cabin RH limit (``RH_max``), the controller's own bounds
   (coil target 3-10 degC as in the HIL runs, the blower's range and rate
   bound, the wall above ``T_evap_min``) and, by default, an **end
   condition**: cabin air and interior mass no warmer, the cabin no more
   humid than the benchmark's at the end (a controller does not know where
   the trip ends, and the cabin's stored coolness is not the trip's to spend).
4. **Replayed on the plant** open loop, with the fan duty of the priced map
   requested at each step as pcs-eco requests it (the plant's compressor
   loop tracks the coil target).  Each replay re-identifies the residuals
   along itself (iterative learning: the model is right where the plan
   goes); the learning passes stop when two agree, and then the constraint's
   offset ``delta_K`` is searched (secant, as :mod:`pcs.hil.equal_comfort`)
   until the plant's comfort metric equals the benchmark's.  E_all at equal
   comfort is interpolated linearly in the metric between the bracketing
   runs.

Modes (what "equal comfort" asks of the plan and of the plant):

* ``every-step``: SET at every control step at or below the benchmark's at
  the same time (no comfort moved in time); on the plant, the larger of the
  last-300-s and the whole-run SET offsets is matched to zero.
* ``both``: the last 300 s' mean SET and the whole run's, each at or below the
  benchmark's (the two views every report gives, at once); on the plant, the
  larger of the two offsets is matched to zero.
* ``run``: the whole run's mean SET (``--equal-comfort set-run``) alone.
* ``last300``: the last 300 s' mean SET (``--equal-comfort set``, the issue's
  yardstick) alone: what that yardstick by itself would allow.

The replayed plan is a feasible command sequence on the plant, found with
the controller's models: its saving is what hindsight reaches *with these
models*, not a proof of the plant's optimum (the model's own figure is
reported beside it).
"""

import math

import numpy as np

__all__ = ["MODES", "residuals", "plan", "plan_bounds", "replay", "hindsight", "hindsight_markdown", "plot_hindsight", "plot_series"]

#: Comfort modes of :func:`hindsight`.
MODES = ("every-step", "both", "run", "last300")

#: Plant metric matched within, K.
SET_TOL_K = 0.01

#: Runs of the offset search (beyond the learning passes), at most.
MAX_RUNS = 6

#: Move penalties of the plan (W per K² of coil-target move, W per (0.01 kg/s)² of flow move, per step):
#: small against the ~1-3 kW the plan minimises, enough to keep the plan from chattering.
RHO_DT_W_K2, RHO_DW_W = 2.0, 2.0

#: Move penalty of the plan's intake door (W per unit fresh-air fraction squared, per step): keeps the door from
#: chattering where the plan is indifferent to it.
RHO_DF_W = 2.0

#: Smoothing of the wet/dry switch of the plan's condensate, (kg/kg)^2 (error <= 5e-7 kg/kg; the controller's).
COND_SMOOTH_KG2 = 1e-12

#: Ipopt's iteration cap per plan (the plan's status reports a solve stopped there).
IPOPT_MAX_ITER = 500

#: Ipopt's options of the plan. ``max_soc`` 0: no second-order corrections. With Ipopt's default (4) the solves
#: cycled between a corrected and a plain step at mu 10^-2.5 (dual infeasibility ~0.3) until the cap, most of them
#: at 25 and 30 degC (3000 iterations did not help); without them 252 of the twelve-cell record's 254 solves
#: converge, on the test cell to the figure that turning Ipopt's NLP scaling off also reaches (docs/measurements.md
#: "The plan's solves converge").
IPOPT_OPTIONS = {"ipopt.print_level": 0, "print_time": False, "ipopt.tol": 1e-7, "ipopt.max_soc": 0}

#: The offset searched stays within +-this, K.
DELTA_MAX_K = 2.0

#: Learning passes stop when the replayed plan's E_all moves by at most this (points) and its metric by at most
#: LEARN_TOL_K between two passes.
LEARN_TOL_PCT, LEARN_TOL_K = 0.05, 0.003

#: Bounds of the learned power ratio (plant / model), -.
P_RATIO_BOUNDS = (0.5, 2.0)

#: Penalty of the comfort constraint's slack, kJ per K and row (exact: far above any multiplier measured).
RHO_SLACK_KJ_K = 1000.0

#: The last window of the comfort metrics, s (the report's).
WINDOW_S = 300.0


def _grid(ts, stride):
    """The 3-s states of a plant-rate run: the first sample of every control interval (and the last sample)."""
    n = len(ts["t_s"])
    K = n // stride
    idx = np.r_[np.arange(K) * stride, n - 1]

    def at(key):
        return np.asarray(ts[key], dtype=float)[idx]

    from pcs.design.moisture import w_from_rh

    T_cab, RH = at("T_cab_C"), at("RH_cab")
    w = np.array([w_from_rh(t, h) for t, h in zip(T_cab, RH)])
    sp = np.asarray(ts["speed_kmh"], dtype=float)[:K * stride].reshape(K, stride).mean(axis=1)
    cmd = np.asarray(ts["T_evap_targ_cmd_C"], dtype=float)[idx[:K]]
    P = sum(np.asarray(ts[k], dtype=float)[:K * stride] for k in ("P_comp_W", "P_EDF_W", "P_blower_W"))
    f = np.asarray(ts["f_fresh"], dtype=float)[:K * stride].reshape(K, stride).mean(axis=1)
    return {"K": K, "T_evap_C": at("T_evap_C"), "W_bl_kgps": at("W_bl_kgps"), "T_cab_C": T_cab,
            "T_int_C": at("T_int_C"), "w_kgkg": w, "speed_kmh": sp, "T_targ_C": cmd,
            "P_all_W": P.reshape(K, stride).mean(axis=1), "f_fresh": f}


class _Models:
    def __init__(self):
        from pcs.design.cabin import load_cabin
        from pcs.design.moisture import load_moisture
        from pcs.design.power import load_power
        from pcs.design.presets import load_preset

        self.gamma = list(load_preset("plant"))
        self.cabin = load_cabin()
        self.moisture = load_moisture()
        self.power = load_power()


def _cond(mo, T_e, W, w, smooth):
    """Condensate (kg/s) and its latent heat (W) of the moisture model; ``smooth``: the NLP's CasADi form."""
    from pcs.design.moisture import condensation_smooth, latent_heat_W

    if smooth:
        return condensation_smooth(mo.k_eps, mo.a_eps, W, w, T_e, COND_SMOOTH_KG2)
    m = mo.condensation_kgps(W, w, T_e)
    return m, latent_heat_W(m, T_e)


def _coil(m, T_e, W, tc, w, f, T_amb_C, w_amb, smooth):
    """The coil with the intake door at ``f`` (0: recirculation): the coil's DACP (eq. 0/3 on the mixed inlet
    ``T_in = T_cab + f (T_amb - T_cab)``, the paper's fresh-air form at f = 1), the cabin's cooling
    ``c_p (T_cab - T_discharge) W``, the condensate of the mixed air (kg/s) and its latent heat (W); floats or
    CasADi symbols (``smooth``: the NLP's form). At f = 0 the four are the recirculation model's exactly."""
    from pcs.design import model
    from pcs.hil.estimator import cabin_cooling_W

    T_in = tc + f * (T_amb_C - tc)
    d = model.dacp(m.gamma, T_e, W, T_in)
    d_cab = cabin_cooling_W(tc, model.t_discharge(m.gamma, T_e, T_in), W)
    mc, ql = _cond(m.moisture, T_e, W, w + f * (w_amb - w), smooth)
    return d, d_cab, mc, ql


def _outside_w(w_amb, door_open, where):
    """The outside air's humidity ratio where a door is open (kg/kg); a run with fresh air and none given is an
    error (dry outside air would be a silent guess)."""
    if w_amb is None:
        if door_open:
            raise ValueError(f"hindsight.{where}: the intake door is open (f_fresh > 0) but w_amb, the outside "
                             "air's humidity ratio (kg/kg), is not given")
        return 0.0
    return float(w_amb)


def residuals(g, m, T_amb_C, Ts_s=3.0, w_amb=None):
    """Per-step residuals of the model along a recorded run (its 3-s grid): heat gains and moisture source.

    Returns
    -------
    dict
        ``q_cab_K``, ``q_int_K`` (K per step: what the cabin model leaves out: sun, occupants, shell) and
        ``m_src_kgps`` (the moisture source, kg/s), ``e_evap_K`` (the coil's: eq. 1's error with the run's
        own target commands) and ``p_ratio`` (the plant's electric power over the power model's, clipped to
        :data:`P_RATIO_BOUNDS`), one per control step. The run's intake door (``g["f_fresh"]``) is the model's
        (:func:`_coil`; ``w_amb``, the outside air's humidity ratio, kg/kg); the fresh air's moisture is not
        in ``m_src_kgps``.
    """
    from pcs.design import model

    K = g["K"]
    w_amb = _outside_w(w_amb, np.any(g["f_fresh"][:K] > 0.0), "residuals")
    q_cab, q_int, m_src, e_ev = np.empty(K), np.empty(K), np.empty(K), np.empty(K)
    c = m.cabin
    for k in range(K):
        dW = g["W_bl_kgps"][k + 1] - g["W_bl_kgps"][k]
        e_ev[k] = g["T_evap_C"][k + 1] - float(model.t_evap_next(m.gamma, g["T_evap_C"][k], g["W_bl_kgps"][k], dW,
                                                                  g["T_targ_C"][k], T_amb_C))
        f, w = g["f_fresh"][k], g["w_kgkg"][k]
        _, d_cab, mc, _ = _coil(m, g["T_evap_C"][k], g["W_bl_kgps"][k], g["T_cab_C"][k], w, f, T_amb_C, w_amb, False)
        tc = g["T_cab_C"][k] + c.c_amb * (T_amb_C - g["T_cab_C"][k]) + c.c_int * (g["T_int_C"][k] - g["T_cab_C"][k]) \
            - c.c_hvac * float(d_cab) / 1000.0
        ti = g["T_int_C"][k] + c.i_cab * (g["T_cab_C"][k] - g["T_int_C"][k])
        q_cab[k], q_int[k] = g["T_cab_C"][k + 1] - tc, g["T_int_C"][k + 1] - ti
        m_src[k] = m.moisture.M_kg * (g["w_kgkg"][k + 1] - w) / Ts_s + mc - f * g["W_bl_kgps"][k] * (w_amb - w)
    ratio = _power_ratio(g, _model_power(g, m, T_amb_C, w_amb))
    return {"q_cab_K": q_cab, "q_int_K": q_int, "m_src_kgps": m_src, "e_evap_K": e_ev, "p_ratio": ratio}


def plan(g0, res, lin, SET_ref, speed_kmh, T_amb_C, mode, delta_K, m, calib, RH_max=0.60, Ts_s=3.0, guess=None,
         end_ref=None, door=False, w_amb=None):
    """The whole-cycle plan of least model energy at the comfort constraint of ``mode`` (one Ipopt solve).

    Parameters
    ----------
    g0 : dict
        Initial state (``T_evap_C``, ``W_bl_kgps``, ``T_cab_C``, ``T_int_C``, ``w_kgkg``; floats).
    res : dict
        :func:`residuals` (one per step, K steps).
    lin : dict
        The SET linearisation per state 0..K: ``SET_C``, ``s_Tcab``, ``s_Tint``, ``s_w_K_gkg`` and the
        states it was taken at (``T_cab_C``, ``T_int_C``, ``w_kgkg``).
    SET_ref : numpy.ndarray
        The benchmark's SET at the states 0..K, degC.
    speed_kmh : numpy.ndarray
        Mean speed of each control interval, km/h.
    mode : str
        One of :data:`MODES`.
    delta_K : float
        Offset of the constraint over the benchmark's SET, K.
    m : _Models
    end_ref : (float, float, float), optional
        The cabin air and interior mass (degC) and the cabin's humidity ratio (kg/kg) the plan must leave at the
        end at the most (the benchmark's: the trip's end is no licence to spend the cabin's stored coolness or
        dryness); None: no end condition.
    calib : dict
        ``T_targ_min_C``, ``T_targ_max_C``, ``T_evap_min_C``, ``dW_bl_max_kgps``, ``W_bl_min_kgps``,
        ``W_bl_max_kgps``.
    door : bool
        The intake door's fresh-air fraction is a lever of the plan (0..1 per step, :func:`_coil`; ``w_amb``:
        the outside air's humidity ratio, kg/kg); False: recirculation throughout.

    Returns
    -------
    dict
        ``T_targ_C`` and ``W_cmd_kgps`` (the commands, one per step), ``f_fresh`` (the door, one per step), the predicted ``T_cab_C``, ``SET_C``,
        ``RH`` and ``P_all_W`` (per state / step), ``E_all_kJ`` (the model's), ``status``, ``x`` (the
        solution, the next solve's start).
    """
    import casadi as ca

    from pcs.design import model

    K = len(res["q_cab_K"])
    if K < 2:
        raise ValueError(f"hindsight: the run has {K} control step(s); at least 2 are needed")
    w_amb = _outside_w(w_amb, door, "plan")
    nx, nu = 5, 3 if door else 2
    X = ca.MX.sym("X", nx, K + 1)  # T_evap, W_bl, T_cab, T_int, w (g/kg)
    U = ca.MX.sym("U", nu, K)  # dW_bl, T_targ (, the door's fresh-air fraction)
    # one stage as a CasADi function, mapped over the horizon (a compact graph)
    x, u, pk = ca.SX.sym("x", nx), ca.SX.sym("u", nu), ca.SX.sym("p", 6)  # q_cab, q_int, m_src, speed, e_evap, p_ratio
    T_e, W, tc, ti, wg = x[0], x[1], x[2], x[3], x[4]
    f_d = u[2] if door else 0.0
    d, d_cab, mc, ql = _coil(m, T_e, W, tc, wg / 1000.0, f_d, T_amb_C, w_amb, True)
    P = pk[5] * m.power.P_total_W(d, ql, T_e, T_amb_C, pk[3], W)
    c = m.cabin
    nxt = ca.vertcat(model.t_evap_next(m.gamma, T_e, W, u[0], u[1], T_amb_C) + pk[4], W + u[0],
                     tc + c.c_amb * (T_amb_C - tc) + c.c_int * (ti - tc) - c.c_hvac * d_cab / 1000.0 + pk[0],
                     ti + c.i_cab * (tc - ti) + pk[1],
                     wg + 1000.0 * Ts_s * (pk[2] + f_d * W * (w_amb - wg / 1000.0) - mc) / m.moisture.M_kg)
    P_edf = m.power.P_EDF_W(d, ql, T_amb_C, pk[3], W)  # the priced fan map: the duty requested (as pcs-eco's)
    stage = ca.Function("stage", [x, u, pk], [nxt, P, P_edf]).map(K)
    Pk = ca.DM(np.vstack([res["q_cab_K"], res["q_int_K"], res["m_src_kgps"], speed_kmh[:K], res["e_evap_K"],
                          res["p_ratio"]]))
    nxt_all, P_all, _ = stage(X[:, :K], U, Pk)
    span_T = 1.0
    move_T = ca.horzcat(U[1, 0] - U[1, 0], U[1, 1:] - U[1, :-1])
    f = (ca.sum2(P_all) + RHO_DT_W_K2 * ca.sumsqr(move_T / span_T) + RHO_DW_W * ca.sumsqr(U[0, :] / 0.01)) * Ts_s / 1e3
    if door:
        f = f + RHO_DF_W * ca.sumsqr(U[2, 1:] - U[2, :-1]) * Ts_s / 1e3
    SET = (ca.DM(lin["SET_C"]).T + ca.DM(lin["s_Tcab"]).T * (X[2, :] - ca.DM(lin["T_cab_C"]).T)
           + ca.DM(lin["s_Tint"]).T * (X[3, :] - ca.DM(lin["T_int_C"]).T)
           + ca.DM(lin["s_w_K_gkg"]).T * (X[4, :] - 1000.0 * ca.DM(lin["w_kgkg"]).T))
    pws = 610.94 * ca.exp(17.625 * X[2, 1:] / (X[2, 1:] + 243.04))
    w_max_g = 1000.0 * 0.621945 * RH_max * pws / (101325.0 - RH_max * pws)
    x0 = ca.DM([g0["T_evap_C"], g0["W_bl_kgps"], g0["T_cab_C"], g0["T_int_C"], 1000.0 * g0["w_kgkg"]])
    cons, lbg, ubg = [], [], []

    def add(e, lo, hi):
        e = ca.vec(e)
        cons.append(e)
        lbg.append(np.full(e.numel(), lo))
        ubg.append(np.full(e.numel(), hi))

    add(X[:, 0] - x0, 0.0, 0.0)
    add(X[:, 1:] - nxt_all, 0.0, 0.0)
    add(X[1, 1:], calib["W_bl_min_kgps"], calib["W_bl_max_kgps"])
    add(X[0, 1:], calib["T_evap_min_C"], math.inf)
    add(X[4, 1:] - w_max_g, -math.inf, 0.0)
    ref = np.asarray(SET_ref, dtype=float)
    n_last = min(int(round(WINDOW_S / Ts_s)), K)  # a run shorter than the window: its whole length
    mean_run = ca.sum2(SET[0, 1:]) / K - float(np.mean(ref[1:]))
    mean_last = ca.sum2(SET[0, K + 1 - n_last:]) / n_last - float(np.mean(ref[K + 1 - n_last:]))
    if mode == "every-step":
        excess = SET[0, 1:] - ca.DM(ref[1:]).T
    elif mode == "both":
        excess = ca.vertcat(mean_run, mean_last)
    elif mode == "run":
        excess = mean_run
    elif mode == "last300":
        excess = mean_last
    else:
        raise ValueError(f"hindsight: unknown mode {mode!r}; choose from {', '.join(MODES)}")
    # the comfort constraint is soft (an exact L1 penalty, RHO_SLACK_KJ_K per K and row): where no plan in the
    # bounds can be as cool as the benchmark's record (the model's residual of its pull-down), the plan is
    # as cool as it can be there, and the slack says by how much
    n_c = excess.numel()
    rows, ub = [ca.vec(excess)], [np.full(n_c, float(delta_K))]
    if end_ref is not None:
        rows.append(ca.vertcat(X[2, K] - float(end_ref[0]), X[3, K] - float(end_ref[1]),
                               X[4, K] - 1000.0 * float(end_ref[2])))
        ub.append(np.zeros(3))
    rows = ca.vertcat(*rows)
    S = ca.MX.sym("S", rows.numel())
    cons.append(rows - S)
    lbg.append(np.full(rows.numel(), -math.inf))
    ubg.append(np.concatenate(ub))
    f = f + RHO_SLACK_KJ_K * ca.sum1(S)
    v = ca.veccat(X, U, S)
    lbx = np.full(v.numel(), -math.inf)
    ubx = np.full(v.numel(), math.inf)
    nX, nU = nx * (K + 1), nu * K
    lbx[nX:nX + nU:nu], ubx[nX:nX + nU:nu] = -calib["dW_bl_max_kgps"], calib["dW_bl_max_kgps"]
    lbx[nX + 1:nX + nU:nu], ubx[nX + 1:nX + nU:nu] = calib["T_targ_min_C"], calib["T_targ_max_C"]
    if door:
        lbx[nX + 2:nX + nU:nu], ubx[nX + 2:nX + nU:nu] = 0.0, 1.0
    lbx[nX + nU:] = 0.0
    if guess is None or len(guess) != v.numel():
        X0 = np.tile(np.asarray(x0).ravel()[:, None], (1, K + 1))
        U0 = np.vstack([np.zeros(K), np.full(K, calib["T_targ_min_C"])] + ([np.zeros(K)] if door else []))
        guess = np.concatenate([X0.ravel(order="F"), U0.ravel(order="F"), np.zeros(S.numel())])
    solver = ca.nlpsol("hindsight", "ipopt", {"x": v, "f": f, "g": ca.vertcat(*cons)},
                       {**IPOPT_OPTIONS, "ipopt.max_iter": IPOPT_MAX_ITER})
    sol = solver(x0=guess, lbx=lbx, ubx=ubx, lbg=np.concatenate(lbg), ubg=np.concatenate(ubg))
    xs = np.asarray(sol["x"]).ravel()
    Xs = xs[:nX].reshape(K + 1, nx).T
    Us = xs[nX:nX + nU].reshape(K, nu).T
    slack = xs[nX + nU:]
    end_slack = slack[n_c:]
    slack = slack[:n_c]
    _, Ps, Pe = stage(ca.DM(Xs[:, :K]), ca.DM(Us), Pk)
    u_fan = np.clip((np.maximum(np.asarray(Pe).ravel(), 0.0) / calib["P_EDF_max_W"]) ** (1.0 / 3.0), 0.0, 1.0)
    Ps = np.asarray(Ps).ravel()
    setv = np.asarray(ca.Function("s", [X], [SET])(ca.DM(Xs))).ravel()
    rh = np.array([_rh(t, wg / 1000.0) for t, wg in zip(Xs[2], Xs[4])])
    return {"T_targ_C": Us[1].copy(), "W_cmd_kgps": Xs[1, 1:].copy(),
            "f_fresh": np.clip(Us[2], 0.0, 1.0) if door else np.zeros(K),
            "u_fan_req": u_fan if calib.get("fan_request", True) else None, "T_cab_C": Xs[2].copy(), "SET_C": setv,
            "RH": rh, "P_all_W": Ps, "E_all_kJ": float(Ps.sum() * Ts_s / 1e3),
            "status": solver.stats()["return_status"], "x": xs, "slack_max_K": float(np.max(slack)),
            "end_slack": dict(zip(("T_cab_K", "T_int_K", "w_gkg"), (float(x) for x in end_slack)))}


def plan_bounds(config, fan_request=True):
    """The plan's bounds and fan settings from a HIL configuration: pcs-eco's calibration within the plant's range."""
    c = config.calibration(eco=True)
    p = config.params
    return {"T_targ_min_C": c["T_targ_min_C"], "T_targ_max_C": c["T_targ_max_C"], "T_evap_min_C": c["T_evap_min_C"],
            "dW_bl_max_kgps": c["dW_bl_max_kgps"], "W_bl_min_kgps": max(c["W_bl_min_kgps"], p.W_bl_min_kgps),
            "W_bl_max_kgps": min(c["W_bl_max_kgps"], p.W_bl_max_kgps), "P_EDF_max_W": c["P_EDF_max_W"],
            "fan_request": bool(fan_request)}


def _rh(T_C, w):
    from pcs.design.moisture import rh_from_w

    return rh_from_w(T_C, w)


class _Schedule:
    """Open-loop replay of a plan: one command per control interval (the plant's loops do the rest)."""

    def __init__(self, T_targ_C, W_cmd_kgps, Ts_s, u_fan_req=None, f_fresh=None):
        self.T, self.W, self.dt_s, self.k = list(T_targ_C), list(W_cmd_kgps), Ts_s, 0
        self.u = None if u_fan_req is None else list(u_fan_req)
        self.f = [0.0] * len(self.T) if f_fresh is None else [float(x) for x in f_fresh]  # plan() clipped it

    def step(self, measurement, preview=None):
        from pcs.plant.plant import PlantCommand

        k = min(self.k, len(self.T) - 1)
        self.k += 1
        return PlantCommand(float(self.T[k]), float(self.W[k]), None if self.u is None else float(self.u[k]),
                            self.f[k])


def replay(p, cycle, config):
    """The plan ``p`` on the plant: ``{ts, totals, comfort}`` (comfort: :func:`pcs.hil.comfort.comfort_summary`)."""
    from pcs.hil.comfort import comfort_series, comfort_summary
    from pcs.plant.params import DEFAULT_PARAMS, SC03_SOAK
    from pcs.plant.run import run_cycle

    r = run_cycle(_Schedule(p["T_targ_C"], p["W_cmd_kgps"], config.problem.Ts_s, p.get("u_fan_req"), p.get("f_fresh")),
                  cycle, params=config.params,
                  soak=SC03_SOAK, conditions=config.conditions, duration_s=config.duration_s)
    cs = comfort_series(r["ts"], config.conditions)
    s = comfort_summary(cs, r["ts"], DEFAULT_PARAMS.dt_s)
    return {"ts": r["ts"], "totals": r["totals"], "comfort": s, "comfort_series": cs}


def _metric(mode, s, b):
    d300 = s["SET_last300s_C"] - b["SET_last300s_C"]
    drun = s["SET_mean_C"] - b["SET_mean_C"]
    return {"every-step": max(d300, drun), "both": max(d300, drun), "run": drun, "last300": d300}[mode]


def _linearise(g, solar):
    from pcs.hil.comfort import set_sensitivities

    s0, sT, sR, sW = set_sensitivities(g["T_cab_C"], g["T_int_C"], g["w_kgkg"], solar)
    return {"SET_C": s0, "s_Tcab": sT, "s_Tint": sR, "s_w_K_gkg": sW, "T_cab_C": g["T_cab_C"],
            "T_int_C": g["T_int_C"], "w_kgkg": g["w_kgkg"]}


def hindsight(cycle, config, mode="every-step", learn=8, max_runs=MAX_RUNS, keep_end=True, fan_request=True,
              progress=None, bench=None, door=False):
    """E_all at equal comfort of the best whole-cycle plan, on the plant and in pcs-eco's model.

    Parameters
    ----------
    cycle : pcs.plant.cycles.Cycle
    config : pcs.hil.loop.HilConfig
        Conditions, plant, duration, humidity limit (``config.humidity.RH_max``), the controller's bounds.
    mode : str
        One of :data:`MODES`.
    learn : int
        Learning passes before the offset search, at most: each replays the plan at offset 0 and re-identifies
        the model's residuals along it; they stop once two passes agree (:data:`LEARN_TOL_PCT`,
        :data:`LEARN_TOL_K`). Every run of the search re-identifies them too.
    max_runs : int
        Plant runs of the offset search, at most.
    keep_end : bool
        The plan leaves the cabin air and the interior mass at the end no warmer, and the cabin no more humid,
        than the benchmark's (default; a controller does not know where the trip ends); False lets it coast on
        the stored coolness and dryness.
    fan_request : bool
        Request the front-end fan's duty of the priced fan map at each step, as pcs-eco does (default); False
        leaves the vehicle's own fan map.
    progress : callable, optional
        ``progress(text)`` after each plant run.
    bench : dict, optional
        The benchmark's run on this cycle and config (:func:`pcs.hil.loop.run_controller`), when the caller
        has it (several modes of one cell); default: run it here.
    door : bool
        The intake door is a lever of the plan (its fresh-air fraction per step, :func:`plan`); False (default):
        recirculation, the paper's condition. The benchmark's door is ``config.fresh_air``'s.

    Returns
    -------
    dict
        ``mode``, ``cycle``, ``conditions``, ``benchmark`` (E_all, SET views, RH max), ``runs`` (per plant run:
        ``delta_K``, ``metric_K``, ``E_all_kJ``, ``E_all_vs_benchmark_pct``, ``model_E_all_vs_benchmark_pct``,
        SET views, ``RH_cab_max_pct``, ``fog_margin_min_K``, ``T_evap_min_C``, ``status``), and at equal
        comfort ``E_all_equal_comfort_vs_benchmark_pct``, ``delta_K``, ``converged`` (nearest run within
        :data:`SET_TOL_K`), ``model_E_all_vs_benchmark_pct`` (the model's saving at the nearest run), and
        ``cheapest_replay_at_equal_comfort``: of all the plant runs (learning passes included) whose metric is at
        or below the benchmark's, the cheapest (``run``: its index in ``runs``, from 0; ``learned``, ``metric_K``,
        ``E_all_vs_benchmark_pct``), or None. The learning passes need not improve monotonically: a plan can
        exploit what the model learned from the pass before, so a pass can be cheaper than the last. (The last
        learning pass is the search's first point, so it counts as a search run, ``learned`` False.)
    """
    from pcs.design.moisture import w_from_rh
    from pcs.hil.equal_comfort import _at_equal_comfort
    from pcs.hil.loop import run_controller
    from pcs.hil.comfort import comfort_series, comfort_summary
    from pcs.plant.params import DEFAULT_PARAMS, SC03_CONDITIONS

    if mode not in MODES:
        raise ValueError(f"hindsight: unknown mode {mode!r}; choose from {', '.join(MODES)}")
    say = progress or (lambda text: None)
    Ts = config.problem.Ts_s
    stride = int(round(Ts / DEFAULT_PARAMS.dt_s))
    T_amb = float(config.conditions["T_amb_C"])
    solar = float(config.conditions.get("solar_Wm2", 0.0))
    calib = plan_bounds(config, fan_request)
    RH_max = config.humidity.RH_max
    w_amb = w_from_rh(T_amb, float(config.conditions.get("RH_amb", SC03_CONDITIONS["RH_amb"])))
    m = _Models()
    bench = bench or run_controller("benchmark", cycle, config)
    b_series = comfort_series(bench["ts"], config.conditions)
    bs = comfort_summary(b_series, bench["ts"], DEFAULT_PARAMS.dt_s)
    gb = _grid(bench["ts"], stride)
    lin_b = _linearise(gb, solar)
    SET_ref = lin_b["SET_C"]
    E_b = bench["totals"]["E_all_kJ"]
    say(f"benchmark: E_all {E_b:.1f} kJ, SET last 300 s {bs['SET_last300s_C']:.3f} degC, "
        f"whole run {bs['SET_mean_C']:.3f} degC")
    g_fit, lin = gb, lin_b
    end_ref = (float(gb["T_cab_C"][-1]), float(gb["T_int_C"][-1]), float(gb["w_kgkg"][-1])) if keep_end else None
    m_bench = None
    runs, hist, series = [], [], []
    guess = None

    def one(delta, record):
        nonlocal guess, g_fit, lin
        pl = plan(_state0(gb), residuals(g_fit, m, T_amb, Ts, w_amb), lin, SET_ref, gb["speed_kmh"], T_amb, mode,
                  delta, m, calib, RH_max, Ts, guess, end_ref, door, w_amb)
        guess = pl["x"]
        r = replay(pl, cycle, config)
        g_fit = _grid(r["ts"], stride)  # every run teaches the model the plant along its path (iterative learning)
        lin = _linearise(g_fit, solar)
        s = r["comfort"]
        e = r["totals"]["E_all_kJ"]
        row = {"delta_K": float(delta), "metric_K": _metric(mode, s, bs), "E_all_kJ": e,
               "E_all_vs_benchmark_pct": 100.0 * (e / E_b - 1.0),
               "model_E_all_vs_benchmark_pct": 100.0 * (pl["E_all_kJ"] / m_bench - 1.0),
               "SET_last300s_above_benchmark_K": s["SET_last300s_C"] - bs["SET_last300s_C"],
               "SET_mean_above_benchmark_K": s["SET_mean_C"] - bs["SET_mean_C"],
               "RH_cab_max_pct": s["RH_cab_max_pct"], "fog_margin_min_K": s["fog_margin_min_K"],
               "T_evap_min_C": float(np.min(r["ts"]["T_evap_C"])), "status": pl["status"],
               "SET_above_benchmark_max_K": _set_above_max(r["comfort_series"], b_series),
               "slack_max_K": pl["slack_max_K"], "end_slack": pl["end_slack"],
               "T_cab_end_above_benchmark_K": float(r["ts"]["T_cab_C"][-1] - bench["ts"]["T_cab_C"][-1]),
               "T_int_end_above_benchmark_K": float(r["ts"]["T_int_C"][-1] - bench["ts"]["T_int_C"][-1]),
               "RH_end_above_benchmark_pct": 100.0 * float(r["ts"]["RH_cab"][-1] - bench["ts"]["RH_cab"][-1]),
               "fresh_air_s": float(np.sum(r["ts"]["f_fresh"]) * DEFAULT_PARAMS.dt_s), "learned": not record}
        runs.append(row)
        say(f"{mode}: offset {delta:+.3f} K -> plant SET {row['metric_K']:+.4f} K vs the benchmark, E_all "
            f"{row['E_all_vs_benchmark_pct']:+.2f} % (model {row['model_E_all_vs_benchmark_pct']:+.2f} %), "
            f"{pl['status']}, slack {pl['slack_max_K']:.3f} K")
        if record:
            hist.append((float(delta), row["metric_K"], e, row["model_E_all_vs_benchmark_pct"]))
            series.append(_series(r, pl, stride))
        return r, pl, row

    # the model's energy of the benchmark, with the power ratio learned along it (the plant's, except where the
    # ratio is clipped: the compressor's start, which no static power model has)
    P_b = _model_power(gb, m, T_amb, w_amb)
    m_bench = float(np.sum(_power_ratio(gb, P_b) * P_b) * Ts / 1e3)
    prev, last, learned = None, None, False
    for _ in range(int(learn)):  # until the replayed plan stops changing (energy and comfort), at most ``learn``
        last = one(0.0, False)
        row = last[2]
        now = (row["E_all_vs_benchmark_pct"], row["metric_K"])
        if prev is not None and abs(now[0] - prev[0]) <= LEARN_TOL_PCT and abs(now[1] - prev[1]) <= LEARN_TOL_K:
            learned = True
            break
        prev = now
    # offset search: secant on delta (more delta: a warmer cabin, a higher metric); the last learning pass, at
    # offset 0, is its first point
    x, f_prev, x_prev = 0.0, None, None
    lo = hi = None
    for i in range(int(max_runs) + 1):
        if i == 0 and last is not None:
            r0, pl0, row = last
            row["learned"] = False
            hist.append((0.0, row["metric_K"], row["E_all_kJ"], row["model_E_all_vs_benchmark_pct"]))
            series.append(_series(r0, pl0, stride))
        elif i == 0:
            continue
        else:
            _, _, row = one(x, True)
        f = row["metric_K"]
        if (f > 0 and lo is not None and x <= lo) or (f <= 0 and hi is not None and x >= hi):
            lo = hi = None  # the learned model moved the root outside the bracket: start a new one here
        if f > 0:
            hi = x if hi is None or x < hi else hi
        else:
            lo = x if lo is None or x > lo else lo
        if abs(f) <= SET_TOL_K:
            break
        slope = (f - f_prev) / (x - x_prev) if f_prev is not None and x != x_prev else 0.0
        # the secant where the metric rises with the offset (as it should); else a unit step (the plant's SET
        # follows the constraint about one to one)
        x_new = x - f / slope if slope > 0.05 else x - f
        x_new = min(max(x_new, -DELTA_MAX_K), DELTA_MAX_K)
        if lo is not None and hi is not None and not (lo < x_new < hi):
            x_new = 0.5 * (lo + hi)
        if abs(x_new - x) < 1e-9:
            break  # at the offset's limit: no new information
        x_prev, f_prev, x = x, f, x_new
    # every replay is a command sequence run on the plant: the cheapest one at or below the benchmark's comfort
    # (any pass, learning or search) is a saving the plant gives at no comfort cost, without interpolation
    feasible = [i for i, x in enumerate(runs) if x["metric_K"] <= 0.0]
    i_cheap = min(feasible, key=lambda i: runs[i]["E_all_kJ"]) if feasible else None
    cheapest = None if i_cheap is None else {"run": i_cheap, "learned": runs[i_cheap]["learned"],
                                             "metric_K": runs[i_cheap]["metric_K"],
                                             "E_all_vs_benchmark_pct": runs[i_cheap]["E_all_vs_benchmark_pct"]}
    i_best = min(range(len(hist)), key=lambda i: abs(hist[i][1]))
    best = hist[i_best]
    delta, metric, e_all, model_pct = _at_equal_comfort([h[:4] for h in hist], 0.0)
    return {"mode": mode, "cycle": cycle.name, "conditions": dict(config.conditions), "learn": int(learn),
            "learning_converged": learned, "keep_end": bool(keep_end), "fan_request": bool(fan_request),
            "door": bool(door), "benchmark_fresh_air": config.fresh_air,
            "set_tolerance_K": SET_TOL_K, "RH_max": RH_max,
            "benchmark": {"E_all_kJ": E_b, "SET_last300s_C": bs["SET_last300s_C"], "SET_mean_C": bs["SET_mean_C"],
                          "RH_cab_max_pct": bs["RH_cab_max_pct"], "model_E_all_kJ": m_bench,
                          "fresh_air_s": float(np.sum(bench["ts"]["f_fresh"]) * DEFAULT_PARAMS.dt_s)},
            "runs": runs, "delta_K": delta, "converged": abs(best[1]) <= SET_TOL_K,
            "E_all_equal_comfort_vs_benchmark_pct": 100.0 * (e_all / E_b - 1.0),
            "model_E_all_vs_benchmark_pct": model_pct, "cheapest_replay_at_equal_comfort": cheapest,
            "series": {"benchmark": _series({"ts": bench["ts"], "comfort_series": b_series}, None, stride),
                       "plan": series[i_best]}}


def _set_above_max(cs, bs):
    """The largest excess of a run's SET over the benchmark's at the same time, K (the 1-s comfort series)."""
    a, b = np.asarray(cs["SET_C"], dtype=float), np.asarray(bs["SET_C"], dtype=float)
    n = min(a.size, b.size)
    return float(np.max(a[:n] - b[:n]))


def _series(r, pl, stride):
    """A run's 3-s series for the figure and the JSON: time, coil target, flow, cabin, SET, power."""
    ts = r["ts"]
    n = len(ts["t_s"]) // stride * stride

    def mean3(key):
        return np.round(np.asarray(ts[key], dtype=float)[:n].reshape(-1, stride).mean(axis=1), 5).tolist()

    cs = r["comfort_series"]
    per = max(1, int(round(stride * (len(cs["SET_C"]) / max(len(ts["t_s"]), 1)))))
    set3 = np.asarray(cs["SET_C"], dtype=float)
    m = set3.size // per * per
    out = {"t_s": np.round(np.asarray(ts["t_s"], dtype=float)[:n:stride], 3).tolist(),
           "T_evap_targ_C": mean3("T_evap_targ_cmd_C"), "W_bl_kgps": mean3("W_bl_kgps"), "T_cab_C": mean3("T_cab_C"),
           "RH_cab": mean3("RH_cab"), "f_fresh": mean3("f_fresh"),
           "P_all_W": np.round((np.asarray(ts["P_comp_W"], dtype=float) + np.asarray(ts["P_EDF_W"], dtype=float)
                                + np.asarray(ts["P_blower_W"], dtype=float))[:n].reshape(-1, stride).mean(axis=1),
                               3).tolist(),
           "SET_C": np.round(set3[:m].reshape(-1, per).mean(axis=1), 5).tolist()}
    if pl is not None:
        out["SET_model_C"] = np.round(pl["SET_C"][:len(out["t_s"])], 5).tolist()
    return out


def _state0(g):
    return {k: float(g[k][0]) for k in ("T_evap_C", "W_bl_kgps", "T_cab_C", "T_int_C", "w_kgkg")}


def _power_ratio(g, P_model_W):
    """The learned power ratio along a recorded run (:func:`residuals`' ``p_ratio``): the plant's electric
    power over the power model's ``P_model_W`` (:func:`_model_power`) at its states, clipped."""
    return np.clip(g["P_all_W"] / np.maximum(P_model_W, 1.0), P_RATIO_BOUNDS[0], P_RATIO_BOUNDS[1])


def _model_power(g, m, T_amb_C, w_amb=None):
    """The power model's electric power at a recorded run's 3-s states, W (one per control step)."""
    w_amb = _outside_w(w_amb, np.any(g["f_fresh"][:g["K"]] > 0.0), "_model_power")
    out = np.empty(g["K"])
    for k in range(g["K"]):
        d, _, _, ql = _coil(m, g["T_evap_C"][k], g["W_bl_kgps"][k], g["T_cab_C"][k], g["w_kgkg"][k], g["f_fresh"][k],
                            T_amb_C, w_amb, False)
        out[k] = float(m.power.P_total_W(d, ql, g["T_evap_C"][k], T_amb_C, g["speed_kmh"][k], g["W_bl_kgps"][k]))
    return out


def hindsight_markdown(results):
    """A table of hindsight results (one row per cell and mode)."""
    lines = ["| cycle | climate | mode | E_all at equal comfort (plant) | model's saving | offset | "
             "SET last 300 s / whole run vs benchmark | SET above benchmark at most | end: T_cab / T_int / RH vs "
             "benchmark | RH max | fog margin min | coil min | runs (plans converged) | cheapest replay at or below "
             "the benchmark's comfort (run, its metric) |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in results:
        c = r["conditions"]
        near = min((x for x in r["runs"] if not x["learned"]), key=lambda x: abs(x["metric_K"]))
        flag = "" if r["converged"] else " (not matched)"
        mode = r["mode"] + ("" if r.get("keep_end", True) else ", coasting")
        lines.append(f"| {r['cycle']} | {c['T_amb_C']:g} °C / {100 * c['RH_amb']:g} % | {mode} | "
                     f"**{r['E_all_equal_comfort_vs_benchmark_pct']:+.2f} %**{flag} | "
                     f"{r['model_E_all_vs_benchmark_pct']:+.2f} % | {r['delta_K']:+.3f} K | "
                     f"{near['SET_last300s_above_benchmark_K']:+.3f} / {near['SET_mean_above_benchmark_K']:+.3f} K | "
                     f"{near['SET_above_benchmark_max_K']:+.3f} K | "
                     f"{near['T_cab_end_above_benchmark_K']:+.2f} / {near['T_int_end_above_benchmark_K']:+.2f} K / "
                     f"{near['RH_end_above_benchmark_pct']:+.1f} % | "
                     f"{near['RH_cab_max_pct']:.1f} % | {near['fog_margin_min_K']:.1f} K | {near['T_evap_min_C']:.2f} °C | "
                     f"{len(r['runs'])} ({sum(x['status'] == 'Solve_Succeeded' for x in r['runs'])}) | "
                     f"{_cheapest_cell(r)} |")
    return "\n".join(lines)


def _cheapest_cell(r):
    """The markdown cell of a result's cheapest replay at equal comfort (run numbered from 1)."""
    if "cheapest_replay_at_equal_comfort" not in r:
        return "n/a"  # a result written before the field existed
    c = r["cheapest_replay_at_equal_comfort"]
    if c is None:
        return "none"
    return f"{c['E_all_vs_benchmark_pct']:+.2f} % (run {c['run'] + 1}{', learning' if c['learned'] else ''}, " \
           f"{c['metric_K']:+.4f} K)"


def plot_series(results, path):
    """SET, coil target and blower flow of the benchmark and of the replayed plan over time, one row per mode of
    the first cell (cycle and climate) of ``results``: how each mode spends the comfort it is given."""
    from pcs.paths import setup_caches

    setup_caches()
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    first = (results[0]["cycle"], results[0]["conditions"]["T_amb_C"], results[0]["conditions"]["RH_amb"])
    results = [r for r in results if (r["cycle"], r["conditions"]["T_amb_C"], r["conditions"]["RH_amb"]) == first]
    n = len(results)
    fig, axes = plt.subplots(n, 3, figsize=(10.0, 2.0 * n + 0.6), squeeze=False)
    for row, r in zip(axes, results):
        b, p = r["series"]["benchmark"], r["series"]["plan"]
        tb, tp = np.asarray(b["t_s"]) / 60.0, np.asarray(p["t_s"]) / 60.0
        c = r["conditions"]
        title = f"{r['cycle']} {c['T_amb_C']:g} °C/{100 * c['RH_amb']:g} %, {r['mode']}"
        row[0].plot(np.arange(len(b["SET_C"])) * 3.0 / 60.0, b["SET_C"], "k-", lw=0.8, label="benchmark")
        row[0].plot(np.arange(len(p["SET_C"])) * 3.0 / 60.0, p["SET_C"], "C1-", lw=0.8, label="plan on the plant")
        row[0].set_ylabel("SET [°C]")
        row[0].set_title(title, fontsize=8)
        row[1].plot(tb, b["T_evap_targ_C"], "k-", lw=0.8)
        row[1].plot(tp, p["T_evap_targ_C"], "C1-", lw=0.8)
        row[1].set_ylabel("coil target [°C]")
        row[2].plot(tb, b["W_bl_kgps"], "k-", lw=0.8)
        row[2].plot(tp, p["W_bl_kgps"], "C1-", lw=0.8)
        row[2].set_ylabel("blower [kg/s]")
        row[0].legend(fontsize=6)
    for ax in axes[-1]:
        ax.set_xlabel("time [min]")
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def plot_hindsight(results, path):
    """E_all at equal comfort per cell, one panel per mode: the replayed plan on the plant and the model's figure."""
    from pcs.paths import setup_caches

    setup_caches()
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    modes = [m for m in MODES if any(r["mode"] == m for r in results)]
    fig, axes = plt.subplots(len(modes), 1, figsize=(8.0, 2.4 * len(modes) + 0.4), squeeze=False)
    for ax, mode in zip(axes[:, 0], modes):
        rs = [r for r in results if r["mode"] == mode]
        xs = np.arange(len(rs))
        ax.bar(xs - 0.2, [r["E_all_equal_comfort_vs_benchmark_pct"] for r in rs], 0.4, label="plan on the plant")
        ax.bar(xs + 0.2, [r["model_E_all_vs_benchmark_pct"] for r in rs], 0.4, label="pcs-eco's model")
        ax.axhline(-2.6, color="r", lw=0.8, ls="--", label="issue 10's bar (-2.6 %)")
        ax.axhline(0.0, color="k", lw=0.6)
        ax.set_xticks(xs)
        ax.set_xticklabels([f"{r['cycle']}\n{r['conditions']['T_amb_C']:g}/{100 * r['conditions']['RH_amb']:g}"
                            for r in rs], fontsize=7)
        ax.set_ylabel("E_all vs bench. [%]", fontsize=8)
        ax.set_title(f"mode {mode}" + ("" if all(r.get("keep_end", True) for r in rs) else ", coasting"), fontsize=9)
    axes[0, 0].legend(fontsize=7)
    fig.suptitle("hindsight: the whole cycle known in advance, at the benchmark's SET", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
