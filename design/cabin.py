"""The control side's model of the cabin's heat balance, written once (the comfort state of ``pcs-eco``).

Two nodes, cabin air ``T_cab`` and interior mass ``T_int`` (seats, trim,
dashboard), one control sample ``Ts`` (3 s) per step:

    T_cab+ = T_cab + c_amb (T_amb - T_cab) + c_int (T_int - T_cab) + c_sol G + c_occ n_occ + c0 - c_hvac DACP
    T_int+ = T_int + i_cab (T_cab - T_int) + i_sol G

with ``G`` the solar irradiance in kW/m², ``n_occ`` the occupants and
``DACP`` the delivered cooling in kW (the paper's eq. 0, from the coil model
of :mod:`pcs.design.model`). The coefficients are per step (K per step per
unit of the regressor): shell and leakage conductance, air–interior
convection, solar gain on each node, occupant heat and the HVAC's cooling
over the air node's capacity. In the vehicle ``T_int`` is not measured: an
estimator carries it (the model is observable from ``T_cab``).

Identified on the plant by least squares of the one-step increments
(``pcs identify --cabin``, :func:`pcs.plant.identify.identify_cabin`) and
stored in ``design/presets/cabin.json`` with the validation R² of the
increments and the RMSE of a free-running simulation. Every function here
takes floats, numpy arrays or CasADi symbols.
"""

from dataclasses import dataclass
from pathlib import Path

from pcs.design.presets import number_fields, read_model_file

__all__ = ["CabinModel", "load_cabin", "CABIN_PRESET"]

#: The identified model (``pcs identify --cabin --write-preset``).
CABIN_PRESET = Path(__file__).resolve().parent / "presets" / "cabin.json"

_FIELDS = ("c_amb", "c_int", "c_sol", "c_occ", "c0", "c_hvac", "i_cab", "i_sol")


@dataclass(frozen=True)
class CabinModel:
    """Identified two-node cabin model (see the module docstring for the equations).

    Attributes
    ----------
    c_amb, c_int : float
        Air node: conductance to ambient and to the interior mass, per step [-].
    c_sol : float
        Solar gain of the air node, K per step per kW/m².
    c_occ, c0 : float
        Occupant heat, K per step per occupant, and the remaining constant, K per step.
    c_hvac : float
        Cooling of the air node, K per step per kW of DACP.
    i_cab : float
        Interior mass: convection to the air, per step [-].
    i_sol : float
        Solar gain of the interior mass, K per step per kW/m².
    """

    c_amb: float
    c_int: float
    c_sol: float
    c_occ: float
    c0: float
    c_hvac: float
    i_cab: float
    i_sol: float

    def step(self, T_cab_C, T_int_C, DACP_W, T_amb_C, solar_Wm2, n_occupants):
        """One control sample later: ``(T_cab, T_int)``, degC (DACP in W, solar in W/m²)."""
        G = solar_Wm2 / 1000.0
        T_cab_next = (T_cab_C + self.c_amb * (T_amb_C - T_cab_C) + self.c_int * (T_int_C - T_cab_C)
                      + self.c_sol * G + self.c_occ * n_occupants + self.c0 - self.c_hvac * DACP_W / 1000.0)
        T_int_next = T_int_C + self.i_cab * (T_cab_C - T_int_C) + self.i_sol * G
        return T_cab_next, T_int_next

    def simulate(self, T_cab0_C, T_int0_C, DACP_W, T_amb_C, solar_Wm2, n_occupants):
        """Free run over the sequences ``DACP_W`` and ``T_amb_C`` (numpy); returns the ``T_cab`` sequence, degC.

        The first value is ``T_cab0_C``; the result has one value per input sample.
        """
        import numpy as np

        n = len(DACP_W)
        out = np.empty(n)
        tc, ti = float(T_cab0_C), float(T_int0_C)
        for k in range(n):
            out[k] = tc
            tc, ti = self.step(tc, ti, float(DACP_W[k]), float(T_amb_C[k]), solar_Wm2, n_occupants)
        return out

    def to_dict(self):
        """The coefficients as a JSON-ready dict."""
        return {k: getattr(self, k) for k in _FIELDS}


def load_cabin(path=None):
    """Load the identified cabin model (default ``design/presets/cabin.json``).

    Raises
    ------
    ProblemError
        If the file is missing, is not JSON, or a coefficient is missing or not a finite number; the
        message names the file and the field.
    """
    p = Path(path) if path is not None else CABIN_PRESET
    data = read_model_file(p, "pcs identify --cabin --write-preset")
    return CabinModel(**number_fields(data, p, dict.fromkeys(_FIELDS)))
