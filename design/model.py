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


def t_evap_next(gamma, T_evap_C, W_bl_kgps, dW_bl_kgps, T_evap_targ_C, T_amb_C):
    """Evaporator wall temperature one sample (3 s) later, eq. (1).

    Parameters
    ----------
    gamma : sequence of 7
        Model parameters g1..g7 (only g1..g4 are used here).
    T_evap_C : float or symbol
        Evaporator wall temperature at k, degC.
    W_bl_kgps : float or symbol
        Blower air mass flow at k, kg/s.
    dW_bl_kgps : float or symbol
        Blower flow increment applied at k, kg/s.
    T_evap_targ_C : float or symbol
        Evaporator temperature target at k, degC.
    T_amb_C : float or symbol
        Ambient temperature, degC.

    Returns
    -------
    float or symbol
        T_evap(k+1), degC.
    """
    g1, g2, g3, g4 = gamma[0], gamma[1], gamma[2], gamma[3]
    return (
        T_evap_C
        + g1 * (T_evap_C - T_evap_targ_C)
        + g2 * (T_evap_C - T_amb_C) * W_bl_kgps
        + g3 * (T_evap_C - T_amb_C) * dW_bl_kgps
        + g4
    )


def w_bl_next(W_bl_kgps, dW_bl_kgps):
    """Blower air flow one sample later, eq. (2), kg/s."""
    return W_bl_kgps + dW_bl_kgps


def t_discharge(gamma, T_evap_C, T_cab_C):
    """Discharge air temperature, eq. (3), degC."""
    return gamma[4] * T_evap_C + gamma[5] * T_cab_C + gamma[6]


def dacp(gamma, T_evap_C, W_bl_kgps, T_cab_C, c_p_J_kgK=CP_AIR):
    """Discharge air cooling power, eq. (0) with eq. (3), W.

    Parameters
    ----------
    gamma : sequence of 7
        Model parameters.
    T_evap_C : float or symbol
        Evaporator wall temperature, degC.
    W_bl_kgps : float or symbol
        Blower air mass flow, kg/s.
    T_cab_C : float or symbol
        Cabin air temperature, degC.
    c_p_J_kgK : float or symbol
        Specific heat of air, J/(kg K).
    """
    return c_p_J_kgK * (T_cab_C - t_discharge(gamma, T_evap_C, T_cab_C)) * W_bl_kgps


def p_comp(P_DACP_W, COP):
    """Compressor electric power estimate, eq. (4): P_DACP / COP, W."""
    return P_DACP_W / COP


def simulate(gamma, T_evap0_C, W_bl0_kgps, dW_bl_kgps, T_evap_targ_C, T_amb_C):
    """Roll eq. (1)-(2) forward over a sequence of inputs (numpy or CasADi).

    Parameters
    ----------
    gamma : sequence of 7
        Model parameters.
    T_evap0_C, W_bl0_kgps : float or symbol
        Initial state, degC and kg/s.
    dW_bl_kgps, T_evap_targ_C : sequence of length N
        Inputs, kg/s and degC.
    T_amb_C : float or symbol
        Ambient temperature, degC.

    Returns
    -------
    (list, list)
        T_evap(0..N) and W_bl(0..N), N+1 entries each.
    """
    T_evap_C, W_bl_kgps = [T_evap0_C], [W_bl0_kgps]
    for i in range(len(dW_bl_kgps)):
        T_evap_C.append(t_evap_next(gamma, T_evap_C[i], W_bl_kgps[i], dW_bl_kgps[i], T_evap_targ_C[i], T_amb_C))
        W_bl_kgps.append(w_bl_next(W_bl_kgps[i], dW_bl_kgps[i]))
    return T_evap_C, W_bl_kgps


def regressors_dtevap(T_evap_C, W_bl_kgps, dW_bl_kgps, T_evap_targ_C, T_amb_C):
    """Regressor row of eq. (1) for least squares: dT_evap = phi . [g1..g4].

    Returns
    -------
    tuple of 4
        (T_evap - T_targ, (T_evap - T_amb) W_bl, (T_evap - T_amb) dW_bl, 1).
    """
    return (
        T_evap_C - T_evap_targ_C,
        (T_evap_C - T_amb_C) * W_bl_kgps,
        (T_evap_C - T_amb_C) * dW_bl_kgps,
        1.0 + 0.0 * T_evap_C,
    )


def regressors_tdischarge(T_evap_C, T_cab_C):
    """Regressor row of eq. (3): T_discharge = phi . [g5, g6, g7]."""
    return (T_evap_C, T_cab_C, 1.0 + 0.0 * T_evap_C)
