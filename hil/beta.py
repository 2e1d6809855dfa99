"""Speed-dependent β of the ``pcs-speed`` controller (paper Sec. IV-B, Fig. 9).

The paper scales the DACP target by β(i|k) from the vehicle-speed preview:
below 1 at low speed (where the A/C is least efficient: little ram air on
the condenser, high head pressure), above 1 at high speed, so that cooling
load is shifted to where it is cheap.  The paper's map is heuristic and not
given numerically; the one used here is a smooth, monotone map

    β(v) = 1 + a · tanh((v − v₀) / s),

clipped to [1 − a, 1 + a], with ``v`` the previewed speed in km/h.

Defaults and how they were tuned (``docs`` of the choice, measured in
``out/`` runs recorded in the HIL report):

* ``v₀ = 35 km/h``: near the SC03 mean running speed (SC03: 0–88 km/h,
  mean 34.8 km/h over the cycle), so the scaling is roughly energy-neutral
  over the cycle (the paper's pcs-speed gives +1.0 % E_DACE);
* ``s = 15 km/h``: the map saturates between standstill and ~60 km/h, the
  range where this plant's E_tot falls most with speed (the plant's speed
  study: −14.4 % from 0 to 90 km/h);
* ``a = 0.10``: ±10 % of the target; larger amplitudes moved more DACE out
  of the idle phases but degraded comfort tracking (DACP RMSE) without
  further E_tot gains on this plant (see the report's tuning note).
"""

from dataclasses import dataclass

import numpy as np

__all__ = ["BetaMap", "DEFAULT_BETA_MAP"]


@dataclass(frozen=True)
class BetaMap:
    """β as a function of vehicle speed.

    Attributes
    ----------
    amplitude : float
        a, maximum deviation from 1, - (0 gives β = 1 everywhere).
    v_mid_kmh : float
        v₀, speed at which β = 1, km/h.
    v_scale_kmh : float
        s, width of the transition, km/h.
    """

    amplitude: float = 0.10
    v_mid_kmh: float = 35.0
    v_scale_kmh: float = 15.0

    def __post_init__(self):
        if not (0.0 <= self.amplitude < 1.0):
            raise ValueError(f"BetaMap field 'amplitude': must be in [0, 1), got {self.amplitude!r}")
        if not self.v_scale_kmh > 0.0:
            raise ValueError(f"BetaMap field 'v_scale_kmh': must be > 0, got {self.v_scale_kmh!r}")

    def __call__(self, speed_kmh):
        """β for speed(s) ``speed_kmh`` (km/h); returns an array of the same shape."""
        v = np.asarray(speed_kmh, dtype=float)
        return 1.0 + self.amplitude * np.tanh((v - self.v_mid_kmh) / self.v_scale_kmh)

    def describe(self):
        """One-line text of the map (for the report)."""
        return (f"β(v) = 1 + {self.amplitude:g}·tanh((v − {self.v_mid_kmh:g} km/h) / {self.v_scale_kmh:g} km/h)")


#: The map of the ``pcs-speed`` controller.
DEFAULT_BETA_MAP = BetaMap()
