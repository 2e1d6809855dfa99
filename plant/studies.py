"""Studies on the plant: speed sensitivity (paper Fig. 3-4) and COP / eq. (4) (paper Fig. 6).

Speed sensitivity
    The benchmark ATC is run once over SC03 from the *stabilised* state
    :data:`SPEED_SOAK` (cabin soaked at ambient, coil already cold) and its
    command trajectory (blower, evaporator target) is replayed at constant
    vehicle speeds 0, 10, ..., 90 km/h.  With the same commands and a
    compressor loop that tracks its target, the DACP trajectories coincide
    (the maximum instantaneous deviation is reported); only the refrigerant
    side sees the speed, through ram air on the condenser.

COP and eq. (4)
    The controller obtains COP at each control step (3 s) from measurements
    only: ``COP(k) = mean DACP / mean P_comp`` over the previous 3 s sample
    (DACP from the T_cab, T_discharge and blower-flow sensors, eq. 0; P_comp
    from the compressor inverter's DC power).  It is held over the horizon,
    as the paper does, so eq. (4) predicts ``P_comp(t) = DACP(t) / COP(k)``
    for t in [k, k+1).  This is compared with the plant's compressor power
    along the SC03 benchmark run.
"""

import numpy as np

from pcs.plant.benchmark import BenchmarkController
from pcs.plant.cycles import constant_cycle, load_cycle
from pcs.plant.params import DEFAULT_PARAMS, SC03_SOAK, SoakState
from pcs.plant.plant import PlantCommand
from pcs.plant.run import run_cycle

__all__ = ["Replay", "speed_sensitivity", "cop_study", "SPEED_SOAK", "SPEEDS_KMH"]

#: Constant speeds of the study, km/h (paper: cases 1..10).
SPEEDS_KMH = tuple(range(0, 100, 10))

#: Start of the speed-sensitivity runs: cabin and interior soaked at ambient
#: (35/37 degC), A/C already running (coil at 3 degC, condenser at 45 degC).
SPEED_SOAK = SoakState(T_cab_C=35.0, T_int_C=37.0, T_evap_C=3.0, T_cond_C=45.0, RH_cab=0.30)


class Replay:
    """Replays a recorded command trajectory at the plant rate (0.1 s).

    Parameters
    ----------
    T_evap_targ_C, W_bl_cmd_kgps : numpy.ndarray
        Commands per plant step, degC and kg/s.
    """

    dt_s = DEFAULT_PARAMS.dt_s

    def __init__(self, T_evap_targ_C, W_bl_cmd_kgps):
        self.targ = np.asarray(T_evap_targ_C, dtype=float).tolist()
        self.w = np.asarray(W_bl_cmd_kgps, dtype=float).tolist()
        self.i = 0

    def step(self, measurement, preview=None):
        """Next recorded command."""
        i = min(self.i, len(self.targ) - 1)
        self.i += 1
        return PlantCommand(self.targ[i], self.w[i])


def speed_sensitivity(speeds_kmh=SPEEDS_KMH, duration_s=None, params=DEFAULT_PARAMS, soak=SPEED_SOAK):
    """Energy of the same cooling at constant vehicle speeds.

    Parameters
    ----------
    speeds_kmh : sequence of float
        Constant speeds, km/h (the first is the DACP reference).
    duration_s : float, optional
        Length of each run, s (default: the SC03 duration, 600 s).
    params : PlantParams
        Plant parameters.
    soak : SoakState
        Initial state.

    Returns
    -------
    dict
        ``speeds_kmh``, ``E_comp_kJ``, ``E_EDF_kJ``, ``E_tot_kJ``,
        ``E_DACE_kJ`` (lists), ``DACP_max_dev_pct`` (max over speeds and time
        of |DACP - DACP_ref| / DACP_ref, %), ``E_tot_drop_pct`` (first to
        last speed), and ``series`` (time, DACP, P_comp, P_EDF per speed).
    """
    sc03 = load_cycle("sc03")
    bench = run_cycle(BenchmarkController(), sc03, params=params, soak=soak, duration_s=duration_s)
    T = len(bench["ts"]["t_s"]) * params.dt_s
    out = {"speeds_kmh": [float(v) for v in speeds_kmh], "E_comp_kJ": [], "E_EDF_kJ": [], "E_tot_kJ": [],
           "E_DACE_kJ": [], "DACP_max_dev_pct_each": [], "series": {}}
    ref = None
    for v in speeds_kmh:
        r = run_cycle(Replay(bench["ts"]["T_evap_targ_cmd_C"], bench["ts"]["W_bl_cmd_kgps"]),
                      constant_cycle(v, T), params=params, soak=soak, duration_s=T)
        ts, tot = r["ts"], r["totals"]
        if ref is None:
            ref = ts["DACP_W"]
        ok = ref > 100.0
        dev = float(np.max(np.abs(ts["DACP_W"][ok] - ref[ok]) / ref[ok]) * 100.0)
        for k in ("E_comp_kJ", "E_EDF_kJ", "E_tot_kJ", "E_DACE_kJ"):
            out[k].append(tot[k])
        out["DACP_max_dev_pct_each"].append(dev)
        out["series"][float(v)] = {"t_s": ts["t_s"], "DACP_W": ts["DACP_W"], "P_comp_W": ts["P_comp_W"],
                                   "P_EDF_W": ts["P_EDF_W"], "p_high_MPa_g": ts["p_high_MPa_g"]}
    out["DACP_max_dev_pct"] = max(out["DACP_max_dev_pct_each"])
    out["E_tot_drop_pct"] = (1.0 - out["E_tot_kJ"][-1] / out["E_tot_kJ"][0]) * 100.0
    return out


def cop_study(cycle="sc03", params=DEFAULT_PARAMS, soak=SC03_SOAK, Ts_s=None, duration_s=None):
    """Eq. (4) along the benchmark run: COP from measurements, P_comp estimate vs plant.

    Parameters
    ----------
    cycle : str
        Drive cycle name or CSV path.
    params : PlantParams
        Plant parameters.
    soak : SoakState
        Initial state.
    Ts_s : float, optional
        Control step at which COP is updated, s (default: the controller's, ``MpcProblem().Ts_s``).
    duration_s : float, optional
        Simulated time, s.

    Returns
    -------
    dict
        ``t_s``, ``P_comp_W`` (plant), ``P_comp_est_W`` (eq. 4), ``COP_ctrl``
        (held COP used), ``DACP_W`` arrays; ``rmse_W``, ``mae_W``,
        ``mean_abs_pct_err`` (where P_comp > 200 W), ``E_comp_kJ``,
        ``E_comp_est_kJ``, ``energy_err_pct``.
    """
    if Ts_s is None:
        from pcs.design.problem import MpcProblem

        Ts_s = MpcProblem().Ts_s
    r = run_cycle(BenchmarkController(), load_cycle(cycle), params=params, soak=soak, duration_s=duration_s)
    ts = r["ts"]
    dt = params.dt_s
    stride = int(round(Ts_s / dt))
    n = len(ts["t_s"])
    dacp, pc = ts["DACP_W"], ts["P_comp_W"]
    cop = np.full(n, np.nan)
    est = np.full(n, np.nan)
    for k in range(1, n // stride + 1):
        a, b = (k - 1) * stride, k * stride
        c = np.mean(dacp[a:b]) / max(np.mean(pc[a:b]), 1.0)
        sl = slice(b, min(b + stride, n))
        cop[sl] = c
        est[sl] = dacp[sl] / c
    ok = ~np.isnan(est)
    err = est[ok] - pc[ok]
    big = pc[ok] > 200.0
    return {
        "t_s": ts["t_s"], "P_comp_W": pc, "P_comp_est_W": est, "COP_ctrl": cop, "DACP_W": dacp,
        "rmse_W": float(np.sqrt(np.mean(err ** 2))), "mae_W": float(np.mean(np.abs(err))),
        "mean_abs_pct_err": float(np.mean(np.abs(err[big]) / pc[ok][big]) * 100.0),
        "E_comp_kJ": float(np.sum(pc[ok]) * dt / 1e3), "E_comp_est_kJ": float(np.sum(est[ok]) * dt / 1e3),
        "energy_err_pct": float((np.sum(est[ok]) / np.sum(pc[ok]) - 1.0) * 100.0),
        "Ts_s": Ts_s, "cycle": r["cycle"],
    }
