"""The benchmark automatic climate control ("Ford benchmark case" stand-in).

A production-style ATC: the blower level is scheduled on the cabin
temperature error (high during the pull-down, stepping down with hysteresis
near the set point), the evaporator target is fixed low (3 degC) for
dehumidification, and the plant's own compressor PI and front-end fan loops do
the rest.  Its DACP trajectory over SC03 is the P_DACP,targ the MPC tracks.
"""

from pcs.plant.plant import PlantCommand

__all__ = ["BenchmarkController"]


class BenchmarkController:
    """Blower-level schedule on cabin temperature error, fixed evaporator target.

    Parameters
    ----------
    T_set_C : float
        Cabin set point, degC.
    T_evap_targ_C : float
        Fixed evaporator target, degC.
    W_levels_kgps : sequence of float
        Discrete blower levels, kg/s, lowest first.
    err_lo_K, err_hi_K : float
        Cabin error (T_cab - T_set, K) at which the schedule reaches the lowest
        and the highest level; linear in between.
    hyst_K : float
        Hysteresis on the level changes, K of cabin error.
    dt_s : float
        Control interval, s (runs at the plant rate, 0.1 s).
    """

    def __init__(self, T_set_C=23.0, T_evap_targ_C=3.0, W_levels_kgps=(0.07, 0.09, 0.11, 0.13, 0.15),
                 err_lo_K=5.0, err_hi_K=17.0, hyst_K=0.5, dt_s=0.1):
        self.T_set_C = float(T_set_C)
        self.T_evap_targ_C = float(T_evap_targ_C)
        self.levels = tuple(float(w) for w in W_levels_kgps)
        self.err_lo_K = float(err_lo_K)
        self.err_hi_K = float(err_hi_K)
        self.hyst_K = float(hyst_K)
        self.dt_s = float(dt_s)
        self.level = None

    def reset(self):
        """Forget the blower level (next step starts from the schedule)."""
        self.level = None

    def _continuous_index(self, err):
        n = len(self.levels) - 1
        x = (err - self.err_lo_K) / (self.err_hi_K - self.err_lo_K)
        return min(max(x, 0.0), 1.0) * n

    def step(self, measurement, preview=None):
        """Return the command for the next interval.

        Parameters
        ----------
        measurement : Measurement
            Plant sensors (uses ``T_cab_C``, degC).
        preview : object, optional
            Speed preview (unused by the benchmark).

        Returns
        -------
        PlantCommand
        """
        err = measurement.T_cab_C - self.T_set_C
        c = self._continuous_index(err)
        n = len(self.levels) - 1
        if self.level is None:
            self.level = min(n, int(round(c)))
        else:
            h = self.hyst_K * n / (self.err_hi_K - self.err_lo_K)
            while self.level < n and c > self.level + 0.5 + h:
                self.level += 1
            while self.level > 0 and c < self.level - 0.5 - h:
                self.level -= 1
        return PlantCommand(self.T_evap_targ_C, self.levels[self.level])
