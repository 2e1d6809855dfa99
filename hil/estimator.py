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
* :class:`CabinObserver` -- the cabin state of the economic controller: the
  interior-mass temperature (no sensor in a car) and a heat-offset
  disturbance, from the cabin-air sensor and the identified two-node cabin
  model (:mod:`pcs.design.cabin`), by a steady-state Kalman filter.
"""

import math

import numpy as np

from pcs.design import model
from pcs.design.moisture import cabin_w

__all__ = ["CopEstimator", "DacpBias", "MoistureSource", "CoilBias", "CabinObserver", "cabin_cooling_W"]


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
        vals = (m.T_cab_C, m.RH_cab, m.W_bl_kgps, m.T_evap_C)
        if not all(math.isfinite(x) for x in vals):
            return self.G_kgps
        w = cabin_w(m.T_cab_C, m.RH_cab)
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


def cabin_cooling_W(T_cab_C, T_discharge_C, W_bl_kgps):
    """The cooling the HVAC supply gives the cabin, W: ``c_p (T_cab - T_discharge) W_bl`` from the cabin, discharge
    and blower-flow sensors (floats, numpy arrays or CasADi symbols: the hindsight plan's model uses it too).

    In recirculation it is the DACP (eq. 0). With the intake door open the DACP is the paper's fresh-air form,
    ``c_p (T_amb - T_discharge) W_bl``, the coil's side; the cabin's heat balance (:class:`CabinObserver`, the
    economic mode's) needs this one, or it reads the fresh air's cooling as a heat gain that the flow does not
    change.
    """
    return model.CP_AIR * (T_cab_C - T_discharge_C) * W_bl_kgps


class CabinObserver:
    """Steady-state Kalman filter of the two-node cabin model with a heat-offset state.

    States ``x = (T_cab, T_int, d)``: the cabin model of :mod:`pcs.design.cabin` with ``d`` (K per step)
    added to the air node, a random walk that takes up what the model misses (duct exchange, sun,
    occupants), so that the prediction is offset-free. Measurement: the cabin-air sensor. One
    :meth:`update` per control step, after the step's inputs are known.

    Parameters
    ----------
    model : pcs.design.cabin.CabinModel
        The identified cabin model.
    q_K : tuple of 3 float
        Process noise standard deviations per step: T_cab, T_int (K) and the offset d (K per step).
    r_K : float
        Cabin-air sensor noise standard deviation, K.
    """

    def __init__(self, model, q_K=(0.02, 0.1, 0.0002), r_K=0.05):
        m = model
        self.model = m
        self.A = np.array([[1.0 - m.c_amb - m.c_int, m.c_int, 1.0],
                           [m.i_cab, 1.0 - m.i_cab, 0.0],
                           [0.0, 0.0, 1.0]])
        self.C = np.array([1.0, 0.0, 0.0])
        Q = np.diag(np.square(q_K))
        R = float(r_K) ** 2
        P = np.eye(3)
        for _ in range(5000):                     # the filter's Riccati recursion to its fixed point
            Pp = self.A @ P @ self.A.T + Q
            K = Pp @ self.C / (self.C @ Pp @ self.C + R)
            P_new = Pp - np.outer(K, self.C @ Pp)
            if np.max(np.abs(P_new - P)) < 1e-14:
                break
            P = P_new
        self.K = K
        self.x = None

    def reset(self, T_cab_C, T_int_C=None):
        """Start from a measured cabin (the interior assumed at the cabin's temperature unless given)."""
        self.x = np.array([float(T_cab_C), float(T_cab_C if T_int_C is None else T_int_C), 0.0])

    def update(self, T_cab_meas_C, DACP_W, T_amb_C, solar_Wm2, n_occupants):
        """Predict over the last step's inputs, then correct with the new cabin-air measurement.

        A measurement that is not finite is skipped (prediction only). Returns the estimate
        ``(T_cab, T_int, d)``.
        """
        if self.x is None:
            self.reset(T_cab_meas_C)
            return tuple(self.x)
        tc, ti = self.model.step(self.x[0], self.x[1], DACP_W, T_amb_C, solar_Wm2, n_occupants)
        x = self.x.copy()
        x[0], x[1] = tc + x[2], ti
        if math.isfinite(T_cab_meas_C):
            x = x + self.K * (T_cab_meas_C - x[0])
        self.x = x
        return tuple(x)

    def predict(self, DACP_W, T_amb_C, solar_Wm2, n_occupants):
        """One step ahead of the current estimate (offset included): ``(T_cab, T_int)``, degC."""
        tc, ti = self.model.step(self.x[0], self.x[1], DACP_W, T_amb_C, solar_Wm2, n_occupants)
        return tc + self.x[2], ti
