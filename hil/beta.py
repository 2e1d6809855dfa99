"""Speed-dependent β of the ``pcs-speed`` controller (paper Sec. IV-B, Fig. 9).

The paper scales the DACP target by β(i|k) from the vehicle-speed preview:
below 1 at low speed (where the A/C is least efficient: little ram air on
the condenser, high head pressure), above 1 at high speed, so that cooling
load is shifted to where it is cheap.  The paper's map is heuristic and not
given numerically; the one used here is a smooth, monotone map

    β(v) = 1 + a · tanh((v − v₀) / s),

clipped to [1 − a, 1 + a], with ``v`` the previewed speed in km/h.

Defaults and how they were tuned (SC03, sqp backend, perfect preview,
evaporator target 3-10 degC; ΔE_tot of pcs-speed vs the benchmark, with
pcs-const at −4.50 % / ΔE_DACE −0.82 % for reference):

* shape: ``v₀ = 35 km/h`` is near SC03's mean speed (34.8 km/h), so the
  scaling is roughly neutral in cooling energy over the cycle (the paper's
  pcs-speed gives +1.0 % E_DACE); ``s = 15 km/h`` saturates the map
  between standstill and ~60 km/h, where this plant's E_tot falls most with
  speed (plant speed study: −14.4 % from 0 to 90 km/h);
* amplitude sweep at v₀ = 35: a = 0.05 → −0.90 % (ΔE_DACE −0.66 %),
  a = 0.10 → −0.41 % (−0.52 %), a = 0.15 → +0.43 % (−0.37 %);
* mid-speed sweep at a = 0.10: v₀ = 30 → +1.30 % (ΔE_DACE +0.62 %),
  40 → −2.22 % (−1.76 %), 45 → −4.09 % (−3.07 %): the apparent savings at
  high v₀ are less cooling (the cabin ends 0.4-0.6 K warmer), not load
  shifting;
* chosen: a = 0.05, v₀ = 35 km/h, s = 15 km/h, the best E_tot among the
  settings that keep E_DACE within 1 % of pcs-const.  No setting tried
  beats pcs-const on this plant; the HIL report explains why.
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

    amplitude: float = 0.05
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
