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

__all__ = ["ControlLog", "EXTRAS", "IN_MEMORY_MAX_STEPS"]

#: Control steps up to which :meth:`ControlLog.arrays` gives arrays in memory (1 h at the 3 s period, as
#: :data:`pcs.plant.run.SERIES_IN_MEMORY_MAX_STEPS` for the plant's series).
IN_MEMORY_MAX_STEPS = 1200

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
        k = self.n_steps
        for key, val in row.items():
            v = np.asarray(val)
            buf = self._cols.get(key)
            if (buf is None or k == buf.shape[0] or buf.shape[1:] != v.shape
                    or (v.dtype != buf.dtype and np.result_type(buf.dtype, v.dtype) != buf.dtype)):
                buf = self._grow(key, buf, v, k)
            buf[k] = v
        self.n_steps += 1

    def _grow(self, key, buf, v, k):
        """The buffer of ``key``, with room for step ``k`` and the dtype and shape of both (numpy's promotion,
        as one array of every step's values would have): one array per signal, not an object per step, so a
        10-hour run's log costs its values' bytes."""
        if buf is not None and buf.shape[1:] != v.shape:
            raise ValueError(f"ControlLog.record: {key!r} has shape {v.shape} at step {k}, {buf.shape[1:]} before")
        dtype = v.dtype if buf is None else np.result_type(buf.dtype, v.dtype)
        cap = max(64, 2 * k) if buf is None or k == buf.shape[0] else buf.shape[0]
        new = np.empty((cap,) + v.shape, dtype=dtype)
        if buf is not None:
            new[:k] = buf[:k]
        self._cols[key] = new
        return new

    def arrays(self):
        """``{name: numpy array}`` of every recorded signal (copies: the log may go on recording).

        A log longer than :data:`IN_MEMORY_MAX_STEPS` steps is handed over as a read-only
        :class:`pcs.plant.series.SeriesStore` on disk (a 10-hour run's PCS log is about 14 MB).
        """
        cols = {key: buf[:self.n_steps] for key, buf in self._cols.items()}
        if self.n_steps > IN_MEMORY_MAX_STEPS:
            from pcs.plant.series import SeriesStore

            return SeriesStore.of(cols)
        return {key: v.copy() for key, v in cols.items()}
