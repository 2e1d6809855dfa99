"""Moist air and the cabin's moisture balance, written once: the psychrometrics the plant
(:mod:`pcs.plant.cabin`) and the controller side share, and the control side's model of
dehumidification.

Recirculated cabin air of humidity ratio ``w`` (kg/kg) over a wet coil at
``T_evap``: the coil condenses

    m_cond = W_bl * eps(W_bl) * max(w - w_sat(T_evap), 0)          [kg/s]
    eps(W) = 1 - exp(-k_eps * W**a_eps)                             [-]

(the coil's moisture effectiveness, Lewis number 1; ``a_eps`` is the
exponent of NTU ~ UA(W)/W), and the cabin's moisture store ``M`` (air plus
what the textiles buffer, kg) follows

    M dw/dt = G - m_cond

with ``G`` the moisture source (occupants, leakage of outside air), kg/s.
``k_eps``, ``a_eps`` and ``M`` are identified on the plant (``pcs identify
--moisture``, :func:`pcs.plant.identify.identify_moisture`) and stored in
``design/presets/moisture.json``; ``G`` changes with the occupants and the
weather and is estimated on line (:class:`pcs.hil.estimator.MoistureSource`).

:func:`coil_bound_C` inverts the balance: the warmest coil that removes the
moisture needed to bring ``w`` to (or keep it at) ``w_max`` within ``tau_s``.
"""

import math
from dataclasses import asdict, dataclass
from pathlib import Path

from pcs.design.presets import number_fields, read_model_file

__all__ = ["MoistureModel", "load_moisture", "MOISTURE_PRESET", "P_ATM", "H_FG0_J_KG", "CP_V_J_KGK", "p_ws", "w_sat",
           "w_from_rh", "rh_from_w", "t_dew", "coil_bound_C", "cabin_w", "latent_heat_W", "condensation_smooth"]

#: The identified model (``pcs identify --moisture --write-preset``).
MOISTURE_PRESET = Path(__file__).resolve().parent / "presets" / "moisture.json"

#: Standard atmospheric pressure, Pa.
P_ATM = 101325.0

#: Latent heat of condensation at 0 degC and the vapour's heat capacity, J/kg and J/(kg K).
H_FG0_J_KG, CP_V_J_KGK = 2.501e6, 1860.0


def latent_heat_W(m_cond_kgps, T_evap_C):
    """Latent heat of a condensate flow on a coil at ``T_evap_C``, W (floats, arrays or CasADi symbols)."""
    return m_cond_kgps * (H_FG0_J_KG + CP_V_J_KGK * T_evap_C)


def condensation_smooth(k_eps, a_eps, W_bl_kgps, w, T_evap_C, eps_w=1e-12):
    """:meth:`MoistureModel.condensation_kgps` as a smooth CasADi expression, and its latent heat.

    The flow floor and the wet/dry switch are smooth maxima (``eps_w``, (kg/kg)^2), and the coil
    temperature of the Magnus form is clipped to -50..60 degC, so the expression is finite and
    differentiable for any plan (the economic NLP's and the hindsight plan's).

    Returns
    -------
    (m_cond, Q_latent)
        kg/s and W.
    """
    import casadi as ca

    from pcs.design.power import smax

    w_b = smax(W_bl_kgps, 1e-4, 1e-12)
    eps = 1 - ca.exp(-k_eps * w_b ** a_eps)
    t_e = ca.fmin(ca.fmax(T_evap_C, -50.0), 60.0)  # the Magnus form's range (finite for any plan)
    pws = 610.94 * ca.exp(17.625 * t_e / (t_e + 243.04))
    w_s = 0.621945 * pws / (101325.0 - pws)
    m_cond = w_b * eps * smax(w - w_s, 0, eps_w)
    return m_cond, latent_heat_W(m_cond, T_evap_C)


def p_ws(T_C):
    """Saturation pressure of water vapour over liquid, Pa, at ``T_C`` degC (Magnus form,
    Alduchov & Eskridge 1996: 610.94 exp(17.625 T / (T + 243.04)), -40..50 degC within 0.4 %)."""
    return 610.94 * math.exp(17.625 * T_C / (T_C + 243.04))


def w_from_rh(T_C, rh, p=P_ATM):
    """Humidity ratio, kg water / kg dry air, from temperature (degC) and RH (0..1)."""
    pw = rh * p_ws(T_C)
    return 0.621945 * pw / (p - pw)


def rh_from_w(T_C, w, p=P_ATM):
    """Relative humidity (0..1) from temperature (degC) and humidity ratio (kg/kg)."""
    pw = w * p / (0.621945 + w)
    return pw / p_ws(T_C)


def w_sat(T_C, p=P_ATM):
    """Saturation humidity ratio at ``T_C`` degC, kg/kg."""
    return w_from_rh(T_C, 1.0, p)


def cabin_w(T_C, rh):
    """Humidity ratio of the cabin air from its sensors, kg/kg (the RH reading clipped to 1e-4..1)."""
    return w_from_rh(T_C, min(max(rh, 1e-4), 1.0))


def t_dew(w, p=P_ATM):
    """Dew point (degC) of air with humidity ratio ``w`` (kg/kg)."""
    pw = w * p / (0.621945 + w)
    a = math.log(pw / 610.94)
    return 243.04 * a / (17.625 - a)


@dataclass(frozen=True)
class MoistureModel:
    """The identified moisture balance.

    Attributes
    ----------
    k_eps : float
        Effectiveness coefficient, (kg/s)^-a_eps.
    a_eps : float
        Exponent of the effectiveness' NTU in the flow, -.
    M_kg : float
        Effective moisture store of the cabin, kg of dry air.
    """

    k_eps: float
    a_eps: float
    M_kg: float

    def eps(self, W_bl_kgps):
        """The coil's moisture effectiveness at a blower flow, -."""
        return 1.0 - math.exp(-self.k_eps * max(W_bl_kgps, 1e-4) ** self.a_eps)

    def condensation_kgps(self, W_bl_kgps, w, T_evap_C):
        """Condensate of a wet coil, kg/s (0 on a dry coil)."""
        return W_bl_kgps * self.eps(W_bl_kgps) * max(w - w_sat(T_evap_C), 0.0)

    def to_dict(self):
        return asdict(self)


def load_moisture(path=None):
    """The identified :class:`MoistureModel` (default ``design/presets/moisture.json``).

    Raises
    ------
    ProblemError
        Missing or malformed file (names it and the field).
    """
    path = Path(path) if path else MOISTURE_PRESET
    data = read_model_file(path, "pcs identify --moisture --write-preset")
    return MoistureModel(**number_fields(data, path, dict.fromkeys(("k_eps", "a_eps", "M_kg"))))


def coil_bound_C(model, w, w_max, G_kgps, W_bl_kgps, tau_s):
    """The warmest coil wall that holds the cabin at ``w_max`` by the moisture balance, degC.

    Needed condensation: ``G + M (w - w_max) / tau`` (the source, plus the
    excess removed within ``tau``); the coil's saturation humidity that gives
    it at flow ``W_bl``: ``w - m_req / (W eps(W))``.  Returns ``+inf`` when no
    condensation is needed and ``-inf`` when none is enough.
    """
    m_req = G_kgps + model.M_kg * (w - w_max) / tau_s
    if m_req <= 0.0:
        return math.inf
    w_coil = w - m_req / (max(W_bl_kgps, 1e-4) * model.eps(W_bl_kgps))
    if w_coil <= 1e-5:
        return -math.inf
    return t_dew(w_coil)
