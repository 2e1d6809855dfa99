"""What the ECU estimates from its sensors between control steps (do-mpc's estimator).

* :class:`CopEstimator` -- the COP the controller holds over its horizon
  (paper Sec. III: "updated based on current measurements at the beginning
  of each control iteration"), as the plant's COP study
  (``plant/studies.py``): ``COP(k) = mean DACP / mean P_comp`` over the
  previous control period, DACP from the T_cab / T_discharge / blower-flow
  sensors (eq. 0), P_comp from the inverter's DC power.  Clipped to
  [``cop_min``, ``cop_max``]; while the compressor was off (mean P_comp below
  ``p_on_W``) or DACP <= 0 the last valid value is held (``cop_default``
  before any).
* :class:`DacpBias` -- offset-free tracking: the filtered error of the model's
  DACP (eq. 0 with eq. 3) against the measured DACP at the measured state.
  Frozen while a sensor it needs is not finite, so a dropout cannot poison it.
* :class:`MoistureSource` -- the cabin's moisture source (occupants, leakage)
  from the humidity sensor and the identified moisture balance, for the
  humidity bound (:class:`pcs.hil.preview.HumidityPolicy`).
"""

import math

from pcs.design import model

__all__ = ["CopEstimator", "DacpBias", "MoistureSource", "CoilBias"]


class CopEstimator:
    """Window-mean COP estimate, updated once per control step.

    Parameters
    ----------
    cop_min, cop_max : float
        Clip of the estimate, - (inside the controller's accepted range).
    cop_default : float
        Held before the first valid window, -.
    p_on_W : float
        Mean compressor power below which the window is ignored, W.
    """

    def __init__(self, cop_min=0.5, cop_max=8.0, cop_default=2.0, p_on_W=50.0):
        self.cop_min, self.cop_max, self.p_on_W = cop_min, cop_max, p_on_W
        self.cop = cop_default
        self._sum_dacp = self._sum_pcomp = 0.0
        self._n = 0

    def add(self, m):
        """Accumulate one plant-rate measurement (``DACP_W``, ``P_comp_W``)."""
        self._sum_dacp += m.DACP_W
        self._sum_pcomp += m.P_comp_W
        self._n += 1

    def update(self):
        """Close the window: the COP for the coming control step, -."""
        if self._n:
            d, p = self._sum_dacp / self._n, self._sum_pcomp / self._n
            if p > self.p_on_W and d > 0.0:
                self.cop = min(max(d / p, self.cop_min), self.cop_max)
        self._sum_dacp = self._sum_pcomp = 0.0
        self._n = 0
        return self.cop


class DacpBias:
    """First-order filter of the model's DACP error, W.

    Parameters
    ----------
    gamma : sequence of 7
        The controller's model parameters.
    c_p_J_kgK : float
        Specific heat of air, J/(kg K).
    gain : float
        Filter gain per control step, 0..1 (0 disables the correction).
    """

    def __init__(self, gamma, c_p_J_kgK, gain=0.5):
        self.gamma = tuple(gamma)
        self.c_p_J_kgK = c_p_J_kgK
        self.gain = float(gain)
        self.bias_W = 0.0

    def update(self, m):
        """Filter in the error at measurement ``m``; return the bias (measured - model), W."""
        model_W = model.dacp(self.gamma, m.T_evap_C, m.W_bl_kgps, m.T_cab_C, self.c_p_J_kgK)
        if math.isfinite(model_W) and math.isfinite(m.DACP_W):
            self.bias_W += self.gain * ((m.DACP_W - model_W) - self.bias_W)
        return self.bias_W


class MoistureSource:
    """On-line estimate of the cabin's moisture source G (occupants, leakage), kg/s.

    From the identified balance ``M dw/dt = G - m_cond`` (:mod:`pcs.design.moisture`):
    at each control step, ``G_k = M (w_k - w_{k-1}) / Ts + m_cond(W, w, T_evap)_{k-1}``
    with the humidity ratio from the cabin T and RH sensors and the model's
    condensate of the previous step's state; filtered with ``gain`` per step.
    A step with a sensor that is not finite leaves the estimate unchanged.

    Parameters
    ----------
    model : pcs.design.moisture.MoistureModel
    Ts_s : float
        Control period, s.
    gain : float
        Filter gain per control step, 0..1.
    """

    def __init__(self, model, Ts_s, gain=0.3):
        self.model = model
        self.Ts_s = Ts_s
        self.gain = float(gain)
        self.G_kgps = 0.0
        self._prev = None

    def update(self, m):
        """Filter in measurement ``m`` (``T_cab_C``, ``RH_cab``, ``W_bl_kgps``, ``T_evap_C``); return G, kg/s."""
        from pcs.design.moisture import w_from_rh

        vals = (m.T_cab_C, m.RH_cab, m.W_bl_kgps, m.T_evap_C)
        if not all(math.isfinite(x) for x in vals):
            return self.G_kgps
        w = w_from_rh(m.T_cab_C, min(max(m.RH_cab, 1e-4), 1.0))
        if self._prev is not None:
            w0, W0, T0 = self._prev
            g = self.model.M_kg * (w - w0) / self.Ts_s + self.model.condensation_kgps(W0, w0, T0)
            self.G_kgps += self.gain * (g - self.G_kgps)
        self._prev = (w, m.W_bl_kgps, m.T_evap_C)
        return self.G_kgps


class CoilBias:
    """Offset-free tracking of the coil bound: the filtered error of the controller's one-step coil
    prediction, degC.

    ``e_k = T_evap(k) - T_evap_pred(1|k-1)``, filtered with ``gain``; only a plant
    warmer than its model tightens the bound the controller sees
    (``T̄ - max(bias, 0)``), so the plant's coil, not just the model's, stays
    under the humidity bound.  Frozen while the measurement or the prediction is
    not finite (a fallback's predictions), clipped to ``limit_K``.
    """

    def __init__(self, gain=0.5, limit_K=2.0):
        self.gain = float(gain)
        self.limit_K = float(limit_K)
        self.bias_K = 0.0
        self._pred = math.nan

    def update(self, T_evap_C):
        """Filter in the measured wall; return the tightening, K (>= 0)."""
        if math.isfinite(T_evap_C) and math.isfinite(self._pred):
            self.bias_K += self.gain * ((T_evap_C - self._pred) - self.bias_K)
            self.bias_K = min(max(self.bias_K, -self.limit_K), self.limit_K)
        return max(self.bias_K, 0.0)

    def predicted(self, T_evap_pred_1_C, valid=True):
        """The controller's prediction of the next wall temperature (``valid`` False or None: none;
        the C writes 0 predictions when its inputs were rejected)."""
        self._pred = float(T_evap_pred_1_C) if (valid and T_evap_pred_1_C is not None) else math.nan
