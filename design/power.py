"""The control side's model of the A/C's electric power, written once (the economic cost of ``pcs-eco``).

Three loads, each a static map of what the controller knows at a step
(3-s means):

    P_comp = Q_coil * (a0 + a1*T_evap + a2*T_amb + a3*v + a4*v**2 + a5*Q_coil)   [W]
    Q_coil = DACP + Q_latent + P_bl                                       [W]
    P_EDF  = smax(d_min, d0 + d1*Q_coil + d2*T_amb + d3*v) ** 3           [W]
    P_bl   = k_bl * W_bl**3                                               [W]

with ``v`` the vehicle speed in units of 100 km/h, ``Q_coil`` in kW inside the a5 term and
the EDF map, and ``smax`` a smooth maximum (so the same expressions are
differentiable CasADi graphs). The coil load is what the cabin receives
(DACP, measured after the blower), the condensate's latent heat and the
blower's own heat, which the coil removes too. The compressor term is that
load over a COP map of the coil temperature (a higher suction pressure),
the ambient (a hotter condenser) and the speed (ram air; the sign of each
coefficient is the fit's, reported with it); the EDF term is a duty map
whose cube is the fan power, with a fitted floor (see the record); the blower term
is the fan law.

The coefficients are identified on the plant by least squares
(``pcs identify --power``, :func:`pcs.plant.identify.identify_power`) and
stored in ``design/presets/power.json`` with their validation R².
Every function here takes floats, numpy arrays or CasADi symbols.
"""

from dataclasses import asdict, dataclass
from pathlib import Path

from pcs.design.presets import number_fields, read_model_file

__all__ = ["PowerModel", "load_power", "power_from_calibration", "POWER_PRESET", "smax"]

#: The identified model (``pcs identify --power --write-preset``).
POWER_PRESET = Path(__file__).resolve().parent / "presets" / "power.json"

#: Smoothing of :func:`smax`, in the units of its arguments squared.
SMAX_EPS = 1e-6


def smax(a, b, eps=SMAX_EPS):
    """Smooth maximum of ``a`` and ``b`` (error ≤ sqrt(eps)/2), for floats, arrays and CasADi symbols."""
    return 0.5 * (a + b + ((a - b) ** 2 + eps) ** 0.5)


@dataclass(frozen=True)
class PowerModel:
    """Identified electric-power model of the A/C (see the module docstring for the equations).

    Attributes
    ----------
    a : tuple of float
        Inverse-COP coefficients ``a0`` [-], ``a1`` [1/K], ``a2`` [1/K], ``a3``, ``a4`` [per (100 km/h)^k],
        ``a5`` [1/kW] (the COP falls with the load: a higher pressure ratio).
    d : tuple of float
        EDF cube-root-power map ``d0`` [W^(1/3)], ``d1`` [W^(1/3)/kW], ``d2`` [W^(1/3)/K],
        ``d3`` [W^(1/3) per 100 km/h].
    d_min : float
        Cube root of the EDF's power at its minimum duty, W^(1/3) (fitted with the map).
    k_bl : float
        Blower law, W/(kg/s)^3.
    """

    a: tuple
    d: tuple
    d_min: float
    k_bl: float

    def Q_coil_W(self, DACP_W, Q_latent_W, W_bl_kgps):
        """Coil load, W: delivered cooling, latent heat and the blower's heat (flow in kg/s)."""
        return DACP_W + Q_latent_W + self.P_blower_W(W_bl_kgps)

    def P_comp_W(self, DACP_W, Q_latent_W, T_evap_C, T_amb_C, speed_kmh, W_bl_kgps):
        """Compressor electric power, W (loads in W, temperatures in degC, speed in km/h, flow in kg/s)."""
        v = speed_kmh / 100.0
        a0, a1, a2, a3, a4, a5 = self.a
        q = self.Q_coil_W(DACP_W, Q_latent_W, W_bl_kgps)
        return q * (a0 + a1 * T_evap_C + a2 * T_amb_C + a3 * v + a4 * v * v + a5 * q / 1000.0)

    def P_EDF_W(self, DACP_W, Q_latent_W, T_amb_C, speed_kmh, W_bl_kgps):
        """Front-end (condenser) fan power, W."""
        d0, d1, d2, d3 = self.d
        x = (d0 + d1 * self.Q_coil_W(DACP_W, Q_latent_W, W_bl_kgps) / 1000.0 + d2 * T_amb_C
             + d3 * speed_kmh / 100.0)
        return smax(self.d_min, x) ** 3

    def P_blower_W(self, W_bl_kgps):
        """Blower power, W (flow in kg/s)."""
        return self.k_bl * W_bl_kgps ** 3

    def P_total_W(self, DACP_W, Q_latent_W, T_evap_C, T_amb_C, speed_kmh, W_bl_kgps):
        """Compressor + EDF + blower, W: the stage cost of ``pcs-eco``."""
        return (self.P_comp_W(DACP_W, Q_latent_W, T_evap_C, T_amb_C, speed_kmh, W_bl_kgps)
                + self.P_EDF_W(DACP_W, Q_latent_W, T_amb_C, speed_kmh, W_bl_kgps) + self.P_blower_W(W_bl_kgps))

    def to_dict(self):
        """The coefficients as a JSON-ready dict."""
        d = asdict(self)
        return {"a": list(d["a"]), "d": list(d["d"]), "d_min": d["d_min"], "k_bl": d["k_bl"]}


def power_from_calibration(c):
    """The power model of the calibration fields ``power_a``, ``power_d``, ``P_EDF_min_cbrt``, ``k_bl_W_kgps3``
    (a calibration dict, or the NLP's symbolic parameter slices: the same model either way)."""
    return PowerModel(a=[c["power_a"][i] for i in range(6)], d=[c["power_d"][i] for i in range(4)],
                      d_min=c["P_EDF_min_cbrt"], k_bl=c["k_bl_W_kgps3"])


def load_power(path=None):
    """Load the identified power model (default ``design/presets/power.json``).

    Raises
    ------
    ProblemError
        If the file is missing, is not JSON, or a coefficient is missing, of the wrong length or not finite;
        the message names the file and the field.
    """
    p = Path(path) if path is not None else POWER_PRESET
    data = read_model_file(p, "pcs identify --power --write-preset")
    return PowerModel(**number_fields(data, p, {"a": 6, "d": 4, "d_min": None, "k_bl": None}))
