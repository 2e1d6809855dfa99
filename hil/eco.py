"""The economic controller's inputs in the HIL loop (``pcs-eco``): cabin estimate, humidity, comfort ceiling.

``pcs-eco`` is the same generated controller as the others with the
calibration ``economic = 1`` (:mod:`pcs.design.nlp`): its cost is the
identified electric power (compressor, front-end fan, blower;
:mod:`pcs.design.power`) and its comfort requirement a constraint, a ceiling
on the occupants' Standard Effective Temperature, the yardstick's own metric,
linearised at the present state each step:

    SET(i) = SET(0) + s_Tcab (T_cab(i) - T_cab(0)) + s_Tint (T_int(i) - T_int(0)) + s_w (w(i) - w(0))

with T_cab, T_int and w predicted over the horizon by the identified cabin
(:mod:`pcs.design.cabin`) and moisture balance (:mod:`pcs.design.moisture`).
SET and its sensitivities come from pythermalcomfort (ASHRAE 55) at the
estimated state, mean radiant temperature = interior mass + the sun's rise
(:func:`pcs.hil.comfort.set_sensitivities`): humidity and radiant weigh far
more in a hot cabin (at 30 degC air, 50 degC radiant: 1.1 K of air per g/kg
and 1.4 K per K of interior) than near neutrality (0.4 and 1.1 at 24 / 28 degC),
so fixed weights would mislead the optimiser.

What the ECU side adds each control step (:class:`EcoInputs`):

* ``T_int_C``, ``q_cab_K``, ``q_int_K``: the interior mass and the heat gains
  per step, from :class:`pcs.hil.estimator.CabinObserver` (sun-load sensor,
  occupant count, the observer's offset);
* ``w_cab_kgkg`` from the cabin RH sensor, ``m_src_kgps`` from
  :class:`pcs.hil.estimator.MoistureSource`;
* ``speed_kmh``: the speed preview (perfect or degraded, as ``pcs-speed``'s);
* ``SET_C``, ``s_Tcab``, ``s_Tint``, ``s_w_K_gkg``: the present SET and its sensitivities;
* ``SET_max_C``: the ceiling, the benchmark's SET on the same cycle
  (:func:`comfort_reference`, estimated by the same observer from the same
  sensors) plus ``offset_K``, the knob the equal-comfort search moves
  (:mod:`pcs.hil.equal_comfort`).  The ceiling is soft: a quadratic penalty
  ``rho_SET_W_K2`` per stage on the predicted SET above it (so it is always
  feasible; a cabin behind its reference, as in a hot-soak pull-down, is
  pulled down as hard as the penalty says).
"""

import numpy as np

from pcs.design.cabin import load_cabin
from pcs.design.moisture import cabin_w, load_moisture
from pcs.design.power import load_power
from pcs.hil.comfort import set_sensitivities
from pcs.hil.estimator import CabinObserver

__all__ = ["ECO_CALIB", "eco_calibration", "EcoInputs", "comfort_reference"]

#: Calibration overrides of ``pcs-eco`` (on top of the HIL's): the economic cost, a DACP tracking weight
#: 1e4 times below the paper's (it only regularises: 2.5 W of cost at 0.5 kW off the benchmark's DACP) and
#: no warm-coil incentive (the power model prices the coil temperature itself).
ECO_CALIB = {"economic": 1.0, "alpha_W_kW2": 10.0, "kappa_T_W_K": 0.0, "rho_SET_W_K2": 1e5, "rho_dT_W": 300.0, "rho_dW_W": 300.0}


def eco_calibration(cabin=None, moisture=None, power=None):
    """The economic mode's calibration: :data:`ECO_CALIB` and the identified models' coefficients.

    Parameters
    ----------
    cabin, moisture, power : optional
        The identified models (default: the presets in ``design/presets/``).

    Returns
    -------
    dict
        Calibration fields (``economic``, ``cabin``, ``moisture``, ``power_a``, ``power_d``,
        ``P_EDF_min_cbrt``, ``k_bl_W_kgps3``, ...).
    """
    cab = cabin or load_cabin()
    mo = moisture or load_moisture()
    pw = power or load_power()
    return {**ECO_CALIB,
            "cabin": [cab.c_amb, cab.c_int, cab.c_hvac, cab.i_cab],
            "moisture": [mo.k_eps, mo.a_eps, mo.M_kg],
            "power_a": list(pw.a), "power_d": list(pw.d), "P_EDF_min_cbrt": pw.d_min, "k_bl_W_kgps3": pw.k_bl}


class EcoInputs:
    """The economic mode's measurement and preview fields, one control step at a time.

    Parameters
    ----------
    comfort_ref_C : numpy.ndarray
        The benchmark's SET at t = 0, Ts, 2 Ts, ... (:func:`comfort_reference`), degC.
    solar_Wm2 : float
        Sun-load sensor, W/m².
    n_occupants : int
        Occupants (seat sensors).
    offset_K : float
        Added to the ceiling, K of SET.
    cabin : pcs.design.cabin.CabinModel, optional
    """

    def __init__(self, comfort_ref_C, solar_Wm2, n_occupants, offset_K=0.0, cabin=None):
        self.ref = np.asarray(comfort_ref_C, dtype=float)
        self.solar, self.n_occ = float(solar_Wm2), float(n_occupants)
        self.offset_K = float(offset_K)
        self.cabin = cabin or load_cabin()
        self.observer = CabinObserver(self.cabin)
        self._sum = 0.0
        self._n = 0
        self._dacp_last = 0.0

    def add(self, m):
        """Accumulate one plant-rate measurement (the DACP of the control period)."""
        self._sum += m.DACP_W
        self._n += 1

    def update(self, m, m_src_kgps):
        """Close the control period: the measurement fields of the economic mode (dict)."""
        if self._n:
            self._dacp_last = self._sum / self._n
        self._sum, self._n = 0.0, 0
        c = self.cabin
        T_cab, T_int, d = self.observer.update(m.T_cab_C, self._dacp_last, m.T_amb_C, self.solar, self.n_occ)
        G = self.solar / 1000.0
        w = float(cabin_w(m.T_cab_C, m.RH_cab))
        st, s_t, s_r, s_w = (float(x[0]) for x in set_sensitivities(m.T_cab_C, T_int, w, self.solar))
        return {"SET_C": st, "s_Tcab": s_t, "s_Tint": s_r, "s_w_K_gkg": s_w,
                "T_int_C": float(T_int),
                "q_cab_K": float(c.c_sol * G + c.c_occ * self.n_occ + c.c0 + d),
                "q_int_K": float(c.i_sol * G),
                "w_cab_kgkg": w,
                "m_src_kgps": float(np.clip(m_src_kgps, -0.01, 0.01))}

    def ceiling(self, k, N):
        """``SET_max_C(i|k)``, i = 0..N: the benchmark's SET ahead (held after its end) plus the offset."""
        idx = np.minimum(np.arange(k, k + N + 1), self.ref.size - 1)
        return self.ref[idx] + self.offset_K


def comfort_reference(ts, stride, solar_Wm2, n_occupants, cabin=None):
    """The benchmark's SET at the control instants, estimated as the controller estimates its own.

    Parameters
    ----------
    ts : dict of numpy.ndarray
        The benchmark's plant-rate series (``T_cab_C``, ``RH_cab``, ``DACP_W``, ``T_amb_C``).
    stride : int
        Plant steps per control step.
    solar_Wm2, n_occupants : float
        As :class:`EcoInputs`.

    Returns
    -------
    numpy.ndarray
        One value per control step, degC.
    """
    cab = cabin or load_cabin()
    obs = CabinObserver(cab)
    T_cab, RH, dacp, T_amb = (np.asarray(ts[k], dtype=float) for k in ("T_cab_C", "RH_cab", "DACP_W", "T_amb_C"))
    n = T_cab.size
    tc_k, ti_k, w_k = [], [], []
    last = 0.0
    for k0 in range(0, n, stride):
        if k0 > 0:
            last = float(dacp[k0 - stride + 1:k0 + 1].mean())  # the window the adapter averages
        _, ti, _ = obs.update(T_cab[k0], last, T_amb[k0], solar_Wm2, n_occupants)
        tc_k.append(T_cab[k0])
        ti_k.append(ti)
        w_k.append(cabin_w(T_cab[k0], RH[k0]))
    return set_sensitivities(np.asarray(tc_k), np.asarray(ti_k), np.asarray(w_k), solar_Wm2)[0]
