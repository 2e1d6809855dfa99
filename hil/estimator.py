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
"""

import math

from pcs.design import model

__all__ = ["CopEstimator", "DacpBias"]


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
