"""Cabin thermal/moisture model and moist-air helpers (psychrometrics).

Two thermal nodes: cabin air with fast furnishings (``T_cab``) and the
interior mass (``T_int``), plus the cabin humidity ratio ``w_cab``.

Heat flows into the air node (W):

* shell conduction ``UA_amb (T_solair - T_cab)`` with the sol-air temperature
  ``T_solair = T_amb + k_sol G`` of the opaque body,
* transmitted solar ``f_air tauA G`` (rest ``(1 - f_air) tauA G`` heats the
  interior mass), interior convection ``hA_int (T_int - T_cab)``,
* occupants' sensible heat, recirculation-mode body leakage
  ``m_inf c_p (T_amb - T_cab)``, an optional test-rig heater,
* the HVAC supply ``W_bl c_p (T_discharge - T_cab) = -DACP`` (eq. 0).

Moisture: occupants' water, leakage of ambient air, condensate removed at the
evaporator; ``moisture_buffer`` multiplies the air's moisture capacity
(hygroscopic textiles).

Psychrometrics (saturation pressure, humidity ratio, dew point) are written
once, in :mod:`pcs.design.moisture` (Magnus form, Alduchov & Eskridge 1996),
shared with the controller side; enthalpy helpers are here.
"""


from pcs.design.moisture import P_ATM, p_ws, rh_from_w, t_dew, w_from_rh

__all__ = ["P_ATM", "H_FG0", "CP_V", "p_ws", "w_from_rh", "rh_from_w", "h_moist", "t_from_hw",
           "t_dew"]

#: Latent heat of vaporization of water at 0 degC, J/kg.
H_FG0 = 2501.0e3
#: Specific heat of water vapour, J/(kg K).
CP_V = 1860.0


def h_moist(T_C, w):
    """Moist-air enthalpy, J per kg dry air, at ``T_C`` degC and humidity ratio ``w``."""
    return 1006.0 * T_C + w * (H_FG0 + CP_V * T_C)


def t_from_hw(h, w):
    """Temperature (degC) of moist air from enthalpy (J/kg dry air) and ``w`` (kg/kg)."""
    return (h - H_FG0 * w) / (1006.0 + CP_V * w)


def cabin_fluxes(p, T_cab, T_int, T_amb, G, Q_aux):
    """Heat flows (W) into the cabin air and interior-mass nodes, except the HVAC's.

    Parameters
    ----------
    p : PlantParams
        Plant parameters.
    T_cab, T_int : float
        Cabin air and interior mass temperature, degC.
    T_amb : float
        Ambient temperature, degC.
    G : float
        Solar irradiance, W/m2.
    Q_aux : float
        Test-rig heater in the cabin, W (0 in a vehicle).

    Returns
    -------
    tuple of float
        (Q_shell, Q_solar_air, Q_int, Q_occ, Q_inf, Q_solar_int), W: shell
        conduction, solar on the air node, interior-to-air convection,
        occupants, leakage air (all into the air node), solar on the interior.
    """
    q_sol = p.glazing_tauA_m2 * G
    Q_shell = p.UA_amb_W_K * (T_amb + p.solair_K_per_Wm2 * G - T_cab)
    Q_int = p.hA_int_W_K * (T_int - T_cab)
    Q_occ = p.n_occupants * p.Q_occ_sens_W
    Q_inf = p.m_inf_kgps * p.cp_air_J_kgK * (T_amb - T_cab)
    return Q_shell, p.f_solar_air * q_sol, Q_int, Q_occ + Q_aux, Q_inf, (1.0 - p.f_solar_air) * q_sol


__all__.append("cabin_fluxes")
