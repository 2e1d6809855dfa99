"""One log object per controller in the loop (do-mpc's data log).

A :class:`ControlLog` records, per control step, what crossed the
controller's interface -- under the field table's names
(:mod:`pcs.design.fields`: the measurement, preview and output fields) --
and the adapter's own signals (:data:`EXTRAS`).  ``arrays()`` gives one
numpy array per name (2-D, steps x stages, for the preview fields and the
vector outputs).
"""

import numpy as np

from pcs.design import fields as F

__all__ = ["ControlLog", "EXTRAS"]

#: The adapter's own signals (not crossing the controller's interface), with units in the names.
EXTRAS = {
    "t_s": "time of the control step, s",
    "solve_time_s": "wall time of the controller's step call, s",
    "W_bl_cmd_kgps": "blower flow command sent to the plant (measured flow + dW_bl_kgps), kg/s",
    "T_dew_cab_C": "cabin-air dew point from the RH sensor, degC",
    "speed_kmh": "vehicle speed at the control step, km/h",
    "speed_preview_kmh": "speed preview the adapter used, stages 0..N_p, km/h",
    "DACP_bias_W": "filtered model error of DACP (offset-free tracking), W",
    "P_targ_bench_W": "the benchmark's DACP at stage 0 before the bias correction, W",
    "moisture_source_kgps": "estimated cabin moisture source (occupants, leakage), kg/s",
    "T_evap_max_humidity_C": "the humidity policy's coil bound before the pull-down envelope, degC",
    "T_glass_C": "estimated windscreen inner-surface temperature, degC",
    "T_evap_bound_1_C": "the humidity requirement's coil bound at stage 1 (before the coil-model tightening), degC",
    "coil_bias_K": "tightening of the coil bound by the controller's coil-model error, K",
}


class ControlLog:
    """Per control step record of one controller."""

    def __init__(self):
        self._cols = {}
        self.n_steps = 0

    def record(self, t_s, meas=None, preview=None, result=None, **extras):
        """Append one control step.

        Parameters
        ----------
        t_s : float
            Time, s.
        meas, preview : mapping, optional
            What the controller was fed (field names).
        result : object, optional
            What it returned: its output fields (those it has) and ``solve_time_s`` (if it has one).
        **extras
            Keys of :data:`EXTRAS`.
        """
        unknown = sorted(set(extras) - set(EXTRAS))
        if unknown:
            raise KeyError(f"ControlLog.record: unknown signal {unknown[0]!r} (declare it in EXTRAS)")
        row = {"t_s": t_s}
        if meas is not None:
            row.update((name, meas[name]) for name in F.names(F.MEASUREMENT) if name in meas)
        if preview is not None:
            row.update((name, np.asarray(preview[name], dtype=float)) for name in F.names(F.PREVIEW)
                       if name in preview)
        if result is not None:
            row.update((name, getattr(result, name)) for name in F.names(F.OUTPUT) if hasattr(result, name))
            if hasattr(result, "solve_time_s"):
                row["solve_time_s"] = result.solve_time_s
        row.update(extras)
        if self.n_steps and set(row) != set(self._cols):
            raise KeyError(f"ControlLog.record: step {self.n_steps} has other signals than step 0")
        for key, val in row.items():
            self._cols.setdefault(key, []).append(val)
        self.n_steps += 1

    def arrays(self):
        """``{name: numpy array}`` of every recorded signal."""
        return {key: np.asarray(val) for key, val in self._cols.items()}
