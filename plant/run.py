"""Run a controller in closed loop with the plant over a drive cycle.

The controller is any object with ``step(measurement, preview) -> PlantCommand``
and an optional ``dt_s`` (control interval, s; default: every plant step).
It is called at t = 0, dt_s, 2 dt_s, ... with the latest measurement; the
command is held in between (zero-order hold).  ``preview`` is a
:class:`Preview` of the cycle's speed over the coming control intervals
(connected-vehicle speed preview, paper Sec. IV).
"""

import operator
from dataclasses import dataclass, fields

import numpy as np

from pcs.plant.params import DEFAULT_PARAMS, SC03_CONDITIONS, SC03_SOAK
from pcs.plant.plant import Conditions, Measurement, Plant
from pcs.plant.series import SeriesStore

__all__ = ["Preview", "run_cycle", "energy_totals", "e_all_kJ", "MEASUREMENT_FIELDS", "SERIES_IN_MEMORY_MAX_STEPS"]


def e_all_kJ(e):
    """Every electric load of the A/C, kJ: the paper's E_tot (compressor + EDF) plus the blower."""
    return e["E_tot_kJ"] + e["E_blower_kJ"]

#: Names of the :class:`Measurement` fields, in order (the time-series keys).
MEASUREMENT_FIELDS = tuple(f.name for f in fields(Measurement))
_GETTER = operator.attrgetter(*MEASUREMENT_FIELDS)
#: The commands recorded beside the measurements (held between control steps), and the test rig's heater.
_COMMAND_FIELDS = ("T_evap_targ_cmd_C", "W_bl_cmd_kgps", "Q_aux_W")

#: Plant steps up to which a run's series are kept in memory (1 h at the 0.1 s step); a longer run keeps
#: them in a :class:`pcs.plant.series.SeriesStore` on disk, so its memory does not grow with its length.
SERIES_IN_MEMORY_MAX_STEPS = 36000
#: Plant steps written to the store at a time.
_DISK_BLOCK = 4096


@dataclass(frozen=True)
class Preview:
    """Vehicle speed preview.

    Attributes
    ----------
    t_s : float
        Time of the first entry, s.
    dt_s : float
        Spacing of the entries (the controller's interval), s.
    speed_kmh : numpy.ndarray
        Speed at t_s, t_s + dt_s, ..., km/h (up to the horizon; shorter
        near the end of the cycle).
    """

    t_s: float
    dt_s: float
    speed_kmh: np.ndarray


def energy_totals(ts, dt_s=DEFAULT_PARAMS.dt_s):
    """Energy totals of a time series (kJ) and averages (W).

    Parameters
    ----------
    ts : dict of numpy.ndarray
        Time series from :func:`run_cycle`.
    dt_s : float
        Plant step, s.

    Returns
    -------
    dict
        ``E_DACE_kJ`` (integral of DACP), ``E_comp_kJ``, ``E_EDF_kJ``,
        ``E_blower_kJ``, ``E_tot_kJ`` (= compressor + EDF, as the paper's
        Table I), ``E_all_kJ`` (:func:`e_all_kJ`), ``duration_s``, and average powers ``*_avg_W``.
    """
    e = {
        "E_DACE_kJ": float(np.sum(ts["DACP_W"]) * dt_s / 1e3),
        "E_comp_kJ": float(np.sum(ts["P_comp_W"]) * dt_s / 1e3),
        "E_EDF_kJ": float(np.sum(ts["P_EDF_W"]) * dt_s / 1e3),
        "E_blower_kJ": float(np.sum(ts["P_blower_W"]) * dt_s / 1e3),
    }
    e["E_tot_kJ"] = e["E_comp_kJ"] + e["E_EDF_kJ"]
    e["E_all_kJ"] = e_all_kJ(e)
    dur = len(ts["t_s"]) * dt_s
    e["duration_s"] = dur
    for k in ("DACE", "comp", "EDF", "blower"):
        e[f"{'DACP' if k == 'DACE' else 'P_' + k}_avg_W"] = e[f"E_{k}_kJ"] * 1e3 / dur
    return e


def run_cycle(controller, cycle, params=DEFAULT_PARAMS, soak=SC03_SOAK, conditions=None,
              preview_horizon=20, plant=None, duration_s=None, aux_heater=None):
    """Simulate ``controller`` on ``plant`` over ``cycle``.

    Parameters
    ----------
    controller : object
        ``step(measurement, preview) -> PlantCommand``; ``dt_s`` attribute optional.
    cycle : Cycle
        Drive cycle (speed vs time).
    params : PlantParams
        Plant parameters (ignored if ``plant`` is given).
    soak : SoakState
        Initial state (ignored if ``plant`` is given).
    conditions : dict, optional
        ``T_amb_C``, ``RH_amb``, ``solar_Wm2`` (default SC03: 35 degC, 40 %, 850 W/m2).
    preview_horizon : int
        Number of control intervals in the speed preview.
    plant : Plant, optional
        An existing plant to continue from.
    duration_s : float, optional
        Simulated time, s (default: the cycle's duration).
    aux_heater : callable, optional
        ``f(measurement) -> W`` test-rig cabin heater (identification).

    Returns
    -------
    dict
        ``ts``: a mapping of numpy arrays, one per :class:`Measurement` field
        (a dict; above :data:`SERIES_IN_MEMORY_MAX_STEPS` steps a read-only
        :class:`~pcs.plant.series.SeriesStore` on disk)
        (plus ``T_evap_targ_cmd_C``, ``W_bl_cmd_kgps``, ``Q_aux_W``);
        ``totals``: :func:`energy_totals`; ``plant``: the plant at the end;
        ``cycle``: the cycle's name.
    """
    cond = dict(SC03_CONDITIONS)
    if conditions:
        cond.update(conditions)
    if plant is None:
        plant = Plant(params, soak)
    dt = plant.dt
    T = cycle.duration_s if duration_s is None else float(duration_s)
    n = int(round(T / dt))
    t_fine = np.arange(n) * dt
    speeds = cycle.speed_at(t_fine)
    c_dt = getattr(controller, "dt_s", dt) or dt
    stride = max(1, int(round(c_dt / dt)))
    span = stride * preview_horizon
    C = Conditions(0.0, cond["T_amb_C"], cond["RH_amb"], cond["solar_Wm2"], 0.0)
    # one preallocated column per plant step (8 bytes per signal): no Python object is kept per step; a run
    # longer than SERIES_IN_MEMORY_MAX_STEPS writes its series to disk a block at a time (pcs.plant.series)
    names = MEASUREMENT_FIELDS + _COMMAND_FIELDS
    nm = len(MEASUREMENT_FIELDS)
    store = SeriesStore(names, n) if n > SERIES_IN_MEMORY_MAX_STEPS else None
    width = _DISK_BLOCK if store is not None else max(n, 1)
    arr = np.zeros((len(names), min(width, n)))  # one contiguous row per signal: in memory, the series are its views
    # the first measurement: a zero-length look at the soak state
    from pcs.plant.plant import PlantCommand
    cmd = PlantCommand(3.0, params.W_bl_min_kgps if plant is None else plant.p.W_bl_min_kgps)
    m = None
    step = plant.step
    from pcs.progress import bar

    progress = bar(f"{cycle.name}, {T:.0f} s of plant time", n, unit="plant step")
    for start in range(0, n, width):  # one block of steps (in memory: the whole run), then it goes to the store
        block = arr[:, :min(width, n - start)]
        block[nm + 2] = 0.0  # the heater's column (not written without a heater)
        for j, speed in enumerate(speeds[start:start + width].tolist()):  # Python floats a block at a time
            i = start + j
            if i % 1000 == 999:
                progress.update(1000)
            C.speed_kmh = speed
            if m is None:
                m = _initial_measurement(plant, C)
            if i % stride == 0:
                pv = Preview(i * dt, stride * dt, speeds[i:i + span:stride])
                cmd = controller.step(m, pv)
            if aux_heater is not None:
                q = aux_heater(m)
                C.Q_cabin_aux_W = q
                block[nm + 2, j] = q
            m = step(cmd, C)
            block[:nm, j] = _GETTER(m)
            block[nm, j] = cmd.T_evap_targ_C
            block[nm + 1, j] = cmd.W_bl_cmd_kgps
        if store is not None:
            store.write_block(start, block)
    progress.update(n % 1000)
    progress.close()
    ts = store if store is not None else {name: arr[k] for k, name in enumerate(names)}
    return {"ts": ts, "totals": energy_totals(ts, dt), "plant": plant, "cycle": cycle.name}


def _initial_measurement(plant, cond):
    """Sensors of the current state without advancing the plant (a probe step on a copy)."""
    import copy

    probe = copy.copy(plant)
    probe.ledger = dict(plant.ledger)
    probe.ref = copy.copy(plant.ref)
    probe._cyc = copy.copy(plant._cyc)
    from pcs.plant.plant import PlantCommand

    return probe.step(PlantCommand(3.0, plant.W_bl), cond)
