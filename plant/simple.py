"""The simplified plant: the control model itself, eq. (1)-(3), as a plant
(paper Sec. IV-A, Fig. 7).

Sampled at the control period, with constant cabin and ambient temperature
and COP.  It shares the equations of :mod:`pcs.design.model` (written once)
and has the loop shape of every plant here: ``plant.step(command) ->
measurement``, the measurement carrying the controller's field names.
"""

from dataclasses import dataclass

from pcs.design import model

__all__ = ["SimpleMeasurement", "SimplifiedPlant"]


@dataclass
class SimpleMeasurement:
    """What the simplified plant reports: the controller's measurement fields.

    Attributes
    ----------
    T_evap_C : float
        Evaporator wall temperature, degC.
    W_bl_kgps : float
        Blower air flow, kg/s.
    T_cab_C, T_amb_C : float
        Cabin and ambient temperatures, degC.
    COP : float
        Coefficient of performance, -.
    """

    T_evap_C: float
    W_bl_kgps: float
    T_cab_C: float
    T_amb_C: float
    COP: float


class SimplifiedPlant:
    """Eq. (1)-(3) as a plant, sampled at the control period.

    Parameters
    ----------
    gamma : sequence of 7
        Model parameters.
    T_evap0_C : float
        Initial evaporator wall temperature, degC.
    W_bl0_kgps : float
        Initial blower flow, kg/s.
    T_cab_C, T_amb_C : float
        Cabin and ambient temperatures (constant), degC.
    COP : float
        Coefficient of performance (constant), -.
    """

    def __init__(self, gamma, T_evap0_C=8.0, W_bl0_kgps=0.10, T_cab_C=30.0, T_amb_C=35.0, COP=2.0):
        self.gamma = tuple(gamma)
        self.state = SimpleMeasurement(T_evap0_C, W_bl0_kgps, T_cab_C, T_amb_C, COP)

    def measure(self):
        """The current measurement."""
        return self.state

    def dacp_W(self):
        """DACP of the current state, W (eq. 0 with eq. 3)."""
        s = self.state
        return model.dacp(self.gamma, s.T_evap_C, s.W_bl_kgps, s.T_cab_C)

    def step(self, command, conditions=None):
        """Advance one control period with ``command.dW_bl_kgps``, ``command.T_evap_targ_C``."""
        s = self.state
        t_next = model.t_evap_next(self.gamma, s.T_evap_C, s.W_bl_kgps, command.dW_bl_kgps,
                                   command.T_evap_targ_C, s.T_amb_C)
        w_next = model.w_bl_next(s.W_bl_kgps, command.dW_bl_kgps)
        self.state = SimpleMeasurement(t_next, w_next, s.T_cab_C, s.T_amb_C, s.COP)
        return self.state
