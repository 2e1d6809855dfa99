"""The intake door's automatic policy: an enthalpy economizer (fresh air while it is the cheaper air to cool).

The plant's intake door (:attr:`pcs.plant.plant.PlantCommand.f_fresh`) mixes
outside air into the coil's inlet.  In recirculation the coil cools the cabin's
own air; with fresh air it cools the outside air, and the cabin's air leaves
through the vents.  For the same coil outlet the coil's load differs by
``W (h_amb - h_cab)``, so fresh air is the cheaper air to cool whenever the
outside air's enthalpy is below the cabin air's: after a hot soak, and in
mild weather, until the coil has pulled the cabin down (or dried it) past the
outside air.  This is the economizer of building HVAC (ASHRAE 90.1's
differential-enthalpy control), here on the door of a car's HVAC module.

The policy is a vehicle function below the climate controller, like the
plant's compressor and fan loops: :func:`pcs.hil.loop.run_controller` applies
it to every controller alike (``HilConfig.fresh_air``), so a comparison
between controllers is not a comparison of door policies.  It reads the cabin
sensors (temperature and RH) and the outside air's temperature and humidity
(an intake humidity sensor; here the run's conditions, exact).

Not modelled: CO2 and odour (recirculation's limits in service), the door
actuator's travel time (a few seconds), ram air through the intake at speed,
the cabin's pressurisation with fresh air (the plant's body leakage stays as in
recirculation).
"""

import math

from pcs.design.moisture import w_from_rh
from pcs.plant.cabin import h_moist

__all__ = ["Economizer", "FRESH_AIR_POLICIES"]

#: Intake policies of a HIL run: ``recirc`` (the paper's condition, the default) and ``economizer``.
FRESH_AIR_POLICIES = ("recirc", "economizer")


class Economizer:
    """Differential-enthalpy control of the intake door, with hysteresis.

    The door opens (``f_fresh`` 1) when the outside air's enthalpy is below
    the cabin air's by more than ``dh_open_J_kg`` and closes (0, recirculation)
    when the difference falls below ``dh_close_J_kg``.

    Parameters
    ----------
    RH_amb : float
        Outside air's relative humidity, 0..1.
    dh_open_J_kg, dh_close_J_kg : float
        Enthalpy differences (cabin minus outside, J per kg dry air) at which the door opens and closes;
        ``dh_open_J_kg >= dh_close_J_kg``.

    Notes
    -----
    The defaults, 1 kJ/kg to open and 0 to close, keep the door from chattering on sensor noise of about
    0.2 K (0.2 kJ/kg).  Measured on SC03 and HWFET with the benchmark (docs/measurements.md, "The fresh-air
    door"): opening and closing at a higher gap (3 or 8 kJ/kg) purges for a shorter time and saves less.
    """

    def __init__(self, RH_amb, dh_open_J_kg=1000.0, dh_close_J_kg=0.0):
        if not 0.0 <= RH_amb <= 1.0:
            raise ValueError(f"Economizer: RH_amb is {RH_amb!r}; give the outside air's RH as a fraction 0..1")
        for name, x in (("dh_open_J_kg", dh_open_J_kg), ("dh_close_J_kg", dh_close_J_kg)):
            if not math.isfinite(x):
                raise ValueError(f"Economizer: {name} is {x!r}; give a finite enthalpy difference, J/kg")
        if not dh_open_J_kg >= dh_close_J_kg:
            raise ValueError(f"Economizer: dh_open_J_kg {dh_open_J_kg!r} is below dh_close_J_kg {dh_close_J_kg!r}")
        self.RH_amb = float(RH_amb)
        self.dh_open_J_kg = float(dh_open_J_kg)
        self.dh_close_J_kg = float(dh_close_J_kg)
        self.open = False

    def reset(self):
        """Close the door (recirculation), as at key-on."""
        self.open = False

    def enthalpy_gap_J_kg(self, measurement):
        """Cabin air's enthalpy minus the outside air's, J per kg dry air (positive: fresh air is cheaper)."""
        T_cab, T_amb = measurement.T_cab_C, measurement.T_amb_C
        rh = min(max(measurement.RH_cab, 1e-4), 1.0)
        return h_moist(T_cab, w_from_rh(T_cab, rh)) - h_moist(T_amb, w_from_rh(T_amb, self.RH_amb))

    def door(self, measurement):
        """The door's fresh-air fraction for the next step, 0 or 1 (:class:`pcs.plant.plant.Measurement` in)."""
        gap = self.enthalpy_gap_J_kg(measurement)
        if self.open:
            self.open = gap > self.dh_close_J_kg
        else:
            self.open = gap > self.dh_open_J_kg
        return 1.0 if self.open else 0.0
