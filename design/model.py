"""The control-oriented model of the paper, written once.

Equations (numbers are the paper's, Wang et al., CCTA 2019):

* eq. (0)  DACP:             P_DACP = c_p (T_cab - T_discharge) W_bl
* eq. (1)  evaporator wall:  T_evap(k+1) = T_evap + g1 (T_evap - T_targ)
                                         + g2 (T_evap - T_amb) W_bl
                                         + g3 (T_evap - T_amb) dW_bl + g4
* eq. (2)  blower:           W_bl(k+1) = W_bl + dW_bl
* eq. (3)  discharge air:    T_discharge = g5 T_evap + g6 T_cab + g7
* eq. (4)  compressor power: P_comp = P_DACP / COP

Every function here is generic: it works on CasADi symbols (``SX``/``MX``),
on CasADi numbers (``DM``) and on numpy arrays / Python floats alike, so
the MPC, the reference solver, the simplified-model plant and the system
identification share these very lines.

Units: temperatures in degC, air mass flow in kg/s, powers in W,
c_p in J/(kg K), gamma as in the paper (g1, g5, g6 dimensionless; g2, g3 in
s/kg; g4, g7 in degC).
"""

__all__ = [
    "CP_AIR",
    "t_evap_next",
    "w_bl_next",
    "t_discharge",
    "dacp",
    "p_comp",
    "simulate",
    "regressors_dtevap",
    "regressors_tdischarge",
]

#: Specific heat of air at constant pressure, J/(kg K) (paper, below eq. 4).
CP_AIR = 1008.0


def t_evap_next(gamma, t_evap, w_bl, dw_bl, t_evap_targ, t_amb):
    """Evaporator wall temperature one sample (3 s) later, eq. (1).

    Parameters
    ----------
    gamma : sequence of 7
        Model parameters g1..g7 (only g1..g4 are used here).
    t_evap : float or symbol
        Evaporator wall temperature at k, degC.
    w_bl : float or symbol
        Blower air mass flow at k, kg/s.
    dw_bl : float or symbol
        Blower flow increment applied at k, kg/s.
    t_evap_targ : float or symbol
        Evaporator temperature target at k, degC.
    t_amb : float or symbol
        Ambient temperature, degC.

    Returns
    -------
    float or symbol
        T_evap(k+1), degC.
    """
    g1, g2, g3, g4 = gamma[0], gamma[1], gamma[2], gamma[3]
    return (
        t_evap
        + g1 * (t_evap - t_evap_targ)
        + g2 * (t_evap - t_amb) * w_bl
        + g3 * (t_evap - t_amb) * dw_bl
        + g4
    )


def w_bl_next(w_bl, dw_bl):
    """Blower air flow one sample later, eq. (2), kg/s."""
    return w_bl + dw_bl


def t_discharge(gamma, t_evap, t_cab):
    """Discharge air temperature, eq. (3), degC."""
    return gamma[4] * t_evap + gamma[5] * t_cab + gamma[6]


def dacp(gamma, t_evap, w_bl, t_cab, c_p=CP_AIR):
    """Discharge air cooling power, eq. (0) with eq. (3), W.

    Parameters
    ----------
    gamma : sequence of 7
        Model parameters.
    t_evap : float or symbol
        Evaporator wall temperature, degC.
    w_bl : float or symbol
        Blower air mass flow, kg/s.
    t_cab : float or symbol
        Cabin air temperature, degC.
    c_p : float or symbol
        Specific heat of air, J/(kg K).
    """
    return c_p * (t_cab - t_discharge(gamma, t_evap, t_cab)) * w_bl


def p_comp(p_dacp, cop):
    """Compressor electric power estimate, eq. (4): P_DACP / COP, W."""
    return p_dacp / cop


def simulate(gamma, t_evap0, w_bl0, dw_bl, t_evap_targ, t_amb):
    """Roll eq. (1)-(2) forward over a sequence of inputs (numpy or CasADi).

    Parameters
    ----------
    gamma : sequence of 7
        Model parameters.
    t_evap0, w_bl0 : float or symbol
        Initial state, degC and kg/s.
    dw_bl, t_evap_targ : sequence of length N
        Inputs, kg/s and degC.
    t_amb : float or symbol
        Ambient temperature, degC.

    Returns
    -------
    (list, list)
        T_evap(0..N) and W_bl(0..N), N+1 entries each.
    """
    t_evap, w_bl = [t_evap0], [w_bl0]
    for i in range(len(dw_bl)):
        t_evap.append(t_evap_next(gamma, t_evap[i], w_bl[i], dw_bl[i], t_evap_targ[i], t_amb))
        w_bl.append(w_bl_next(w_bl[i], dw_bl[i]))
    return t_evap, w_bl


def regressors_dtevap(t_evap, w_bl, dw_bl, t_evap_targ, t_amb):
    """Regressor row of eq. (1) for least squares: dT_evap = phi . [g1..g4].

    Returns
    -------
    tuple of 4
        (T_evap - T_targ, (T_evap - T_amb) W_bl, (T_evap - T_amb) dW_bl, 1).
    """
    return (
        t_evap - t_evap_targ,
        (t_evap - t_amb) * w_bl,
        (t_evap - t_amb) * dw_bl,
        1.0 + 0.0 * t_evap,
    )


def regressors_tdischarge(t_evap, t_cab):
    """Regressor row of eq. (3): T_discharge = phi . [g5, g6, g7]."""
    return (t_evap, t_cab, 1.0 + 0.0 * t_evap)
