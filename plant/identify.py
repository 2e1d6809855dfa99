"""System identification of the control model, eq. (1) and (3), on the plant (paper Sec. III-B).

Experiment (designed as a test engineer would, so the data is informative):

* inputs: smooth random multisines, held at the 3 s sample (like the MPC):
  blower command 0.06..0.12 kg/s and evaporator target 2.5..11.5 degC,
  periods 90..600 s, random phases (seeded); larger blower swings (0.045..0.135
  kg/s) were seen to add PI-loop transients eq. (1) cannot follow (R^2 0.87);
* the cabin is held in a realistic 28..32 degC band by the climate chamber's
  cabin heater (a PI on T_cab, :class:`CabinHeater`): a free-running cabin
  overcools and pins the compressor at its minimum speed, which hides the
  dynamics eq. (1) describes;
* 35 degC, 40 % RH, 850 W/m2, constant 40 km/h;
* separate seeds (and a separate run) for identification and validation.

Fit: linear least squares on the regressors of :mod:`pcs.design.model`
(``regressors_dtevap``, ``regressors_tdischarge``), so the equations exist
once.  Metrics on the validation run: R^2 and NRMSE (RMSE over the range)
of the one-step prediction of ΔT_evap(k) = T_evap(k+1) - T_evap(k) and of
T_discharge(k); also a free-run simulation of T_evap (eq. 1-2 rolled out
from the first sample, :func:`pcs.design.model.simulate`) for the figure.
"""

import json
from dataclasses import dataclass

import numpy as np

from pcs.design import model
from pcs.design.problem import MpcProblem
from pcs.plant.cycles import constant_cycle
from pcs.plant.params import DEFAULT_PARAMS, SC03_CONDITIONS, SoakState
from pcs.plant.plant import PlantCommand
from pcs.plant.run import run_cycle

__all__ = ["Multisine", "CabinHeater", "excite", "samples", "fit", "metrics", "identify", "write_preset",
           "TS_S", "IDENT_SOAK", "power_samples", "fit_power", "power_predictions", "power_r2", "identify_power", "write_power_preset",
           "power_steady_points", "steady_compressor_rms", "EdfMap", "edf_duty_points", "fit_edf_map",
           "EDF_DUTIES", "edf_map_power", "duty_power", "edf_study",
           "EDF_STUDY_COILS_C", "EDF_STUDY_FLOWS_KGPS",
           "POWER_RUNS_IDENT", "POWER_RUNS_VALID", "cabin_samples", "fit_cabin", "cabin_validation", "identify_cabin",
           "write_cabin_preset", "CABIN_RUNS_IDENT", "CABIN_RUNS_VALID"]

#: Sample time of the control model, s (paper Sec. III-B).
TS_S = MpcProblem().Ts_s  # the control model's sampling time is the controller's period

#: Initial state of the identification runs: cabin already in its band.
IDENT_SOAK = SoakState(T_cab_C=30.0, T_int_C=31.0, T_evap_C=7.0, T_cond_C=45.0, RH_cab=0.35)


class Multisine:
    """Random-phase multisine input source, commands held for ``TS_S``.

    Parameters
    ----------
    seed : int
        Random seed.
    W_mean_kgps, W_amp_kgps : float
        Blower command centre and peak deviation, kg/s.
    T_mean_C, T_amp_C : float
        Evaporator target centre and peak deviation, degC.
    n_sines : int
        Sines per input.
    period_range_s : (float, float)
        Range of the random periods, s.
    edf_map : EdfMap, optional
        Request the front-end fan's duty from this map at the measured coil load (None: the plant's
        head-pressure map).
    """

    dt_s = TS_S

    def __init__(self, seed, W_mean_kgps=0.09, W_amp_kgps=0.03, T_mean_C=7.0, T_amp_C=4.5,
                 n_sines=3, period_range_s=(90.0, 600.0), edf_map=None):
        rng = np.random.default_rng(seed)
        self.edf_map = edf_map
        self._w = self._make(rng, W_mean_kgps, W_amp_kgps, n_sines, period_range_s)
        self._t = self._make(rng, T_mean_C, T_amp_C, n_sines, period_range_s)
        self.k = 0

    @staticmethod
    def _make(rng, mean, amp, n, pr):
        periods = np.exp(rng.uniform(np.log(pr[0]), np.log(pr[1]), n))
        phases = rng.uniform(0, 2 * np.pi, n)
        weights = rng.uniform(0.5, 1.0, n)
        weights *= amp / weights.sum()
        return mean, 2 * np.pi / periods, phases, weights

    @staticmethod
    def _eval(spec, t):
        mean, om, ph, wt = spec
        return mean + float(np.sum(wt * np.sin(om * t + ph)))

    def step(self, measurement, preview=None):
        """Command for the next 3 s (kg/s, degC), ignoring the measurement (but for the fan request of
        ``edf_map``: the map's duty at the measured coil load, ambient and speed)."""
        t = self.k * self.dt_s
        self.k += 1
        u = None
        if self.edf_map is not None:
            m = measurement
            u = self.edf_map.duty(m.DACP_W + m.Q_latent_W + m.P_blower_W, m.T_amb_C, m.speed_kmh)
        return PlantCommand(self._eval(self._t, t), self._eval(self._w, t), u)


class CabinHeater:
    """Climate-chamber cabin heater: PI on T_cab toward a slowly swinging set point, 0..Q_max W.

    The set point swings by ``swing_K`` around ``T_set_C`` (so that T_cab,
    a regressor of eq. 3, varies inside the 28..32 degC band).

    Parameters
    ----------
    T_set_C : float
        Cabin temperature to hold, degC.
    Kp_W_K, Ki_W_Ks : float
        PI gains, W/K and W/(K s).
    Q_max_W : float
        Heater capacity, W.
    swing_K, swing_period_s : float
        Amplitude (K) and period (s) of the set-point swing.
    dt_s : float
        Plant step, s.
    """

    def __init__(self, T_set_C=30.0, Kp_W_K=800.0, Ki_W_Ks=20.0, Q_max_W=5000.0, dt_s=0.1,
                 swing_K=1.5, swing_period_s=1100.0):
        self.T_set_C, self.Kp, self.Ki, self.Q_max, self.dt = T_set_C, Kp_W_K, Ki_W_Ks, Q_max_W, dt_s
        self.swing_K, self.om = swing_K, 2 * np.pi / swing_period_s
        self.I = 1500.0

    def __call__(self, m):
        T_set = self.T_set_C + self.swing_K * np.sin(self.om * m.t_s)
        e = T_set - m.T_cab_C
        q = self.I + self.Kp * e
        if 0.0 < q < self.Q_max or (q <= 0.0 < e) or (q >= self.Q_max > 0 > e):
            self.I += self.Ki * e * self.dt
        return min(max(q, 0.0), self.Q_max)


def excite(seed, duration_s, params=DEFAULT_PARAMS, speed_kmh=40.0, hold_cabin=True, soak=IDENT_SOAK):
    """Run one excitation experiment on the plant.

    Parameters
    ----------
    seed : int
        Seed of the multisines.
    duration_s : float
        Length, s.
    params : PlantParams
        Plant parameters.
    speed_kmh : float
        Constant vehicle speed, km/h.
    hold_cabin : bool
        Use the cabin heater to hold 28..32 degC (``False``: free-running cabin).
    soak : SoakState
        Initial state.

    Returns
    -------
    dict
        :func:`pcs.plant.run.run_cycle` result.
    """
    heater = CabinHeater(dt_s=params.dt_s) if hold_cabin else None
    return run_cycle(Multisine(seed), constant_cycle(speed_kmh, duration_s), params=params, soak=soak,
                     aux_heater=heater, duration_s=duration_s)


def samples(run, params=DEFAULT_PARAMS):
    """Down-sample a run to the 3 s grid of the control model.

    Returns
    -------
    dict of numpy.ndarray
        ``t_s``, ``T_evap_C``, ``W_bl_kgps`` (measured), ``dW_bl_kgps``
        (command minus measured flow at k), ``T_evap_targ_C``, ``T_amb_C``,
        ``T_cab_C``, ``T_discharge_C``, ``at_limit`` (bool per sample:
        compressor or blower at a limit during the sample).
    """
    ts = run["ts"]
    stride = int(round(TS_S / params.dt_s))
    n = len(ts["t_s"]) // stride
    idx = np.arange(n) * stride
    N = ts["N_comp_rpm"]
    lim_fine = ((N <= params.N_min_rpm + 1.0) | (N >= params.N_max_rpm - 1.0)
                | (ts["P_comp_W"] >= 0.99 * params.P_comp_max_W)
                | (ts["W_bl_cmd_kgps"] <= params.W_bl_min_kgps) | (ts["W_bl_cmd_kgps"] >= params.W_bl_max_kgps)
                | (ts["T_evap_targ_cmd_C"] < params.T_targ_min_C) | (ts["T_evap_targ_cmd_C"] > params.T_targ_max_C))
    at_limit = lim_fine[: n * stride].reshape(n, stride).any(axis=1)
    return {
        "t_s": ts["t_s"][idx],
        "T_evap_C": ts["T_evap_C"][idx],
        "W_bl_kgps": ts["W_bl_kgps"][idx],
        "dW_bl_kgps": ts["W_bl_cmd_kgps"][idx] - ts["W_bl_kgps"][idx],
        "T_evap_targ_C": ts["T_evap_targ_C"][idx],
        "T_amb_C": ts["T_amb_C"][idx],
        "T_cab_C": ts["T_cab_C"][idx],
        "T_discharge_C": ts["T_discharge_C"][idx],
        "at_limit": at_limit,
    }


def _design(s, skip):
    """Regression matrices of eq. (1) and (3) from 3-s samples (drop ``skip`` warm-up samples)."""
    sl = slice(skip, len(s["t_s"]) - 1)
    phi1 = np.column_stack(model.regressors_dtevap(s["T_evap_C"][sl], s["W_bl_kgps"][sl], s["dW_bl_kgps"][sl],
                                                   s["T_evap_targ_C"][sl], s["T_amb_C"][sl]))
    y1 = s["T_evap_C"][skip + 1:] - s["T_evap_C"][sl]
    sl3 = slice(skip, len(s["t_s"]))
    phi3 = np.column_stack(model.regressors_tdischarge(s["T_evap_C"][sl3], s["T_cab_C"][sl3]))
    y3 = s["T_discharge_C"][sl3]
    return phi1, y1, phi3, y3


def fit(s, skip=20):
    """Least-squares gamma (7 floats) from identification samples."""
    phi1, y1, phi3, y3 = _design(s, skip)
    g14 = np.linalg.lstsq(phi1, y1, rcond=None)[0]
    g57 = np.linalg.lstsq(phi3, y3, rcond=None)[0]
    return tuple(float(g) for g in np.concatenate([g14, g57]))


def _r2(y, yh):
    return float(1.0 - np.sum((y - yh) ** 2) / np.sum((y - np.mean(y)) ** 2))


def _nrmse(y, yh):
    return float(np.sqrt(np.mean((y - yh) ** 2)) / (np.max(y) - np.min(y)))


def metrics(gamma, s, skip=20):
    """R^2 / NRMSE of the one-step ΔT_evap and of T_discharge, plus a free-run T_evap.

    Returns
    -------
    dict
        ``r2_dTevap``, ``nrmse_dTevap``, ``r2_Tdischarge``, ``nrmse_Tdischarge``,
        ``freerun_rmse_Tevap_K``, and the arrays ``pred_dT_evap_K``,
        ``meas_dT_evap_K``, ``pred_T_discharge_C``, ``meas_T_discharge_C``,
        ``freerun_T_evap_C``, ``t_s``.
    """
    phi1, y1, phi3, y3 = _design(s, skip)
    g = np.asarray(gamma)
    p1 = phi1 @ g[:4]
    p3 = phi3 @ g[4:]
    n = len(s["t_s"])
    te_sim, _ = model.simulate(gamma, s["T_evap_C"][skip], s["W_bl_kgps"][skip], s["dW_bl_kgps"][skip:n - 1],
                               s["T_evap_targ_C"][skip:n - 1], float(s["T_amb_C"][0]))
    te_sim = np.array([float(x) for x in te_sim])
    return {
        "r2_dTevap": _r2(y1, p1), "nrmse_dTevap": _nrmse(y1, p1),
        "r2_Tdischarge": _r2(y3, p3), "nrmse_Tdischarge": _nrmse(y3, p3),
        "freerun_rmse_Tevap_K": float(np.sqrt(np.mean((te_sim - s["T_evap_C"][skip:]) ** 2))),
        "pred_dT_evap_K": p1, "meas_dT_evap_K": y1, "pred_T_discharge_C": p3, "meas_T_discharge_C": y3,
        "freerun_T_evap_C": te_sim,
        "t_s": s["t_s"][skip:],
    }


def identify(params=DEFAULT_PARAMS, ident_s=3600.0, valid_s=1800.0, seed_ident=1, seed_valid=2,
             hold_cabin=True):
    """The whole identification: excite, fit, validate.

    Returns
    -------
    dict
        ``gamma``, validation metrics (see :func:`metrics`), identification-run
        metrics under ``ident``, ``frac_at_limits`` (validation and
        identification samples with an actuator at a limit),
        ``T_cab_range_C``, ``gamma5_plus_gamma6``, the sample dicts
        ``s_ident``, ``s_valid`` and the settings.
    """
    r_id = excite(seed_ident, ident_s, params, hold_cabin=hold_cabin)
    r_va = excite(seed_valid, valid_s, params, hold_cabin=hold_cabin)
    s_id = samples(r_id, params)
    s_va = samples(r_va, params)
    gamma = fit(s_id)
    m_va = metrics(gamma, s_va)
    m_id = metrics(gamma, s_id)
    at = np.concatenate([s_id["at_limit"], s_va["at_limit"]])
    tcab = np.concatenate([s_id["T_cab_C"], s_va["T_cab_C"]])
    return {
        "gamma": list(gamma),
        "r2_dTevap": m_va["r2_dTevap"], "nrmse_dTevap": m_va["nrmse_dTevap"],
        "r2_Tdischarge": m_va["r2_Tdischarge"], "nrmse_Tdischarge": m_va["nrmse_Tdischarge"],
        "freerun_rmse_Tevap_K": m_va["freerun_rmse_Tevap_K"],
        "ident": {k: v for k, v in m_id.items() if not isinstance(v, np.ndarray)},
        "frac_at_limits": float(np.mean(at)),
        "T_cab_range_C": [float(tcab[20:].min()), float(tcab[20:].max())],
        "gamma5_plus_gamma6": gamma[4] + gamma[5],
        "settings": {"ident_s": ident_s, "valid_s": valid_s, "seed_ident": seed_ident, "seed_valid": seed_valid,
                     "Ts_s": TS_S, "hold_cabin": hold_cabin, "speed_kmh": 40.0, **SC03_CONDITIONS},
        "valid_series": m_va, "s_ident": s_id, "s_valid": s_va,
    }


def write_preset(result, path, version=1):
    """Write the identified gamma as the versioned ``plant`` preset (JSON).

    Parameters
    ----------
    result : dict
        :func:`identify` output.
    path : path-like
        Target file (``design/presets/plant.json``).
    version : int
        Preset version.
    """
    data = {
        "version": int(version),
        "gamma": [float(g) for g in result["gamma"]],
        "source": ("pcs identify: least squares of eq. (1), (3) on the physics-based plant (pcs.plant), "
                   "3 s samples of multisine excitation with the cabin held at 28-32 degC; "
                   f"validation on a separate run (seed {result['settings']['seed_valid']})"),
        "r2_dTevap": result["r2_dTevap"], "nrmse_dTevap": result["nrmse_dTevap"],
        "r2_Tdischarge": result["r2_Tdischarge"], "nrmse_Tdischarge": result["nrmse_Tdischarge"],
        "frac_at_limits": result["frac_at_limits"],
        "settings": result["settings"],
    }
    _write_model_file(path, data, sort_keys=False)
    return data


def _write_model_file(path, data, sort_keys=True):
    """Write an identified model as indented JSON, atomically (a temp file renamed over the target); no timestamp."""
    import os
    import tempfile
    from pathlib import Path

    path = Path(path)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as fh:
            json.dump(data, fh, indent=2, sort_keys=sort_keys)
            fh.write("\n")
        os.chmod(tmp, 0o644)
        os.replace(tmp, path)
    except BaseException:
        os.unlink(tmp)
        raise


#: Conditions of the moisture identification: humid climate, four occupants (a wet coil most of the time).
MOISTURE_CONDITIONS = {"T_amb_C": 30.0, "RH_amb": 0.70, "solar_Wm2": 850.0}
MOISTURE_SOAK = SoakState(T_cab_C=28.0, T_int_C=29.0, T_evap_C=8.0, T_cond_C=40.0, RH_cab=0.60)


def moisture_samples(run, params=DEFAULT_PARAMS, every_s=3.0):
    """Samples of the cabin moisture balance, one per ``every_s`` s (window means of the condensate).

    Returns
    -------
    dict of numpy.ndarray
        ``t_s``, ``W_bl_kgps``, ``w_cab`` and ``w_amb`` (kg/kg at the window's start), ``T_evap_C``,
        ``m_cond_kgps`` (window mean of the plant's condensate), ``dw_dt`` (kg/kg/s over the window).
    """
    from pcs.design.moisture import w_from_rh

    ts = run["ts"]
    stride = int(round(every_s / params.dt_s))
    n = len(ts["t_s"]) // stride - 1
    idx = np.arange(n) * stride
    w = np.array([w_from_rh(t, r) for t, r in zip(ts["T_cab_C"], ts["RH_cab"])])
    m = ts["Q_latent_W"] / (2501.0e3 + 1860.0 * ts["T_coil_out_C"])
    m_win = m[: (n + 1) * stride].reshape(n + 1, stride).mean(axis=1)[:n]
    return {"t_s": ts["t_s"][idx], "W_bl_kgps": ts["W_bl_kgps"][idx], "w_cab": w[idx],
            "w_amb": np.array([w_from_rh(t, run["RH_amb"]) for t in ts["T_amb_C"][idx]]),
            "T_evap_C": ts["T_evap_C"][idx], "m_cond_kgps": m_win, "dw_dt": (w[idx + stride] - w[idx]) / every_s}


def fit_moisture(s):
    """Least squares of the moisture balance (:mod:`pcs.design.moisture`) from :func:`moisture_samples`.

    ``eps``: ``log(-log(1 - eps_obs)) = log k_eps + a_eps log W`` on the wet samples;
    ``M``: ``M dw/dt - g0 - g1 (w_amb - w) = -m_cond`` (source: a constant plus leakage).
    """
    from pcs.design.moisture import MoistureModel, w_sat

    drive = s["w_cab"] - np.array([w_sat(t) for t in s["T_evap_C"]])
    wet = (drive > 2e-4) & (s["m_cond_kgps"] > 1e-7)
    eps = s["m_cond_kgps"][wet] / (s["W_bl_kgps"][wet] * drive[wet])
    ok = (eps > 1e-3) & (eps < 0.999)
    X = np.column_stack([np.ones(ok.sum()), np.log(s["W_bl_kgps"][wet][ok])])
    coef = np.linalg.lstsq(X, np.log(-np.log(1.0 - eps[ok])), rcond=None)[0]
    A = np.column_stack([s["dw_dt"], -np.ones_like(s["dw_dt"]), -(s["w_amb"] - s["w_cab"])])
    M, g0, g1 = np.linalg.lstsq(A, -s["m_cond_kgps"], rcond=None)[0]
    return MoistureModel(float(np.exp(coef[0])), float(coef[1]), float(M)), {"G0_kgps": float(g0),
                                                                             "m_leak_kgps": float(g1)}


def identify_moisture(params=None, ident_s=1800.0, valid_s=900.0, seed_ident=3, seed_valid=4):
    """Identify the moisture balance on the plant: humid 30 °C / 70 %, four occupants, multisine inputs.

    Returns
    -------
    dict
        ``model`` (:class:`pcs.design.moisture.MoistureModel`), ``source`` (the fitted constant source
        and leakage, for the record), ``r2_condensate`` (validation run: the model's condensate at the
        plant's state against the plant's), ``r2_dw_dt`` (validation: the balance's dw/dt with the
        fitted source), ``settings``.
    """
    from dataclasses import replace

    params = params or replace(DEFAULT_PARAMS, n_occupants=4)
    runs = []
    for seed, dur in ((seed_ident, ident_s), (seed_valid, valid_s)):
        heater = CabinHeater(T_set_C=26.0, swing_K=1.0, dt_s=params.dt_s)
        r = run_cycle(Multisine(seed, T_mean_C=6.0, T_amp_C=3.5), constant_cycle(40.0, dur), params=params,
                      soak=MOISTURE_SOAK, conditions=MOISTURE_CONDITIONS, aux_heater=heater, duration_s=dur)
        r["RH_amb"] = MOISTURE_CONDITIONS["RH_amb"]
        runs.append(moisture_samples(r, params))
    s_id, s_va = runs
    model, source = fit_moisture(s_id)
    pred = np.array([model.condensation_kgps(W, w, T) for W, w, T in zip(s_va["W_bl_kgps"], s_va["w_cab"],
                                                                         s_va["T_evap_C"])])
    dwdt = (source["G0_kgps"] + source["m_leak_kgps"] * (s_va["w_amb"] - s_va["w_cab"]) - s_va["m_cond_kgps"]) / model.M_kg
    return {"model": model, "source": source, "r2_condensate": _r2(s_va["m_cond_kgps"], pred),
            "r2_dw_dt": _r2(s_va["dw_dt"], dwdt),
            "settings": {"ident_s": ident_s, "valid_s": valid_s, "seed_ident": seed_ident, "seed_valid": seed_valid,
                         "n_occupants": params.n_occupants, "T_cab_held_C": 26.0, "speed_kmh": 40.0,
                         **MOISTURE_CONDITIONS}}


def write_moisture_preset(result, path):
    """Write the identified moisture model (``design/presets/moisture.json``), deterministic (no timestamp)."""
    data = {**result["model"].to_dict(),
            "source": "pcs identify --moisture: least squares of the cabin moisture balance (pcs.design.moisture) "
                      "on the physics-based plant, 3 s samples, multisine blower and coil target, cabin held at "
                      "26 degC, 30 degC / 70 % outside, four occupants; validation on a separate run",
            "r2_condensate_validation": result["r2_condensate"], "r2_dw_dt_validation": result["r2_dw_dt"],
            "fitted_source": result["source"], "settings": result["settings"]}
    _write_model_file(path, data)
    return data


#: Identification and validation runs of the power model: (cycle, T_amb degC, RH, seed). Three climates and
#: the stop-and-go and highway speeds for the fit; a fourth climate and another cycle for validation.
POWER_RUNS_IDENT = (("udds", 30.0, 0.70, 5), ("udds", 35.0, 0.40, 6), ("hwfet", 43.0, 0.20, 7),
                    ("hwfet", 30.0, 0.70, 8))
POWER_RUNS_VALID = (("sc03", 25.0, 0.50, 9), ("udds", 40.0, 0.30, 10))


def power_samples(run, params=DEFAULT_PARAMS, every_s=3.0, skip_s=60.0):
    """3-s window means of the plant's loads and the power model's inputs (after ``skip_s`` of start-up).

    Returns
    -------
    dict of numpy.ndarray
        ``P_comp_W``, ``P_EDF_W``, ``P_blower_W``, ``DACP_W``, ``Q_latent_W``, ``T_evap_C``, ``T_amb_C``,
        ``speed_kmh``, ``W_bl_kgps``.
    """
    ts = run["ts"]
    stride = int(round(every_s / params.dt_s))
    n = len(ts["t_s"]) // stride
    first = int(round(skip_s / every_s))
    keys = ("P_comp_W", "P_EDF_W", "P_blower_W", "DACP_W", "Q_latent_W", "T_evap_C", "T_amb_C", "speed_kmh",
            "W_bl_kgps")
    return {k: np.asarray(ts[k][: n * stride]).reshape(n, stride).mean(axis=1)[first:] for k in keys}


def _cat(samples):
    return {k: np.concatenate([s[k] for s in samples]) for k in samples[0]}


def fit_power(s):
    """Least squares of :class:`pcs.design.power.PowerModel` from :func:`power_samples` (compressor on).

    The blower law and the compressor map are linear in their coefficients (the blower first: its heat is
    part of the coil load); the EDF map, floor included, is fitted by nonlinear least squares on the cube
    root of its power (started from the linear fit above the 5th percentile and that percentile as the floor).
    """
    from scipy.optimize import least_squares

    from pcs.design.power import PowerModel, smax

    W3 = s["W_bl_kgps"] ** 3
    k_bl = float(np.dot(W3, s["P_blower_W"]) / np.dot(W3, W3))
    on = s["P_comp_W"] > 100.0
    q = s["DACP_W"][on] + s["Q_latent_W"][on] + k_bl * W3[on]
    v = s["speed_kmh"][on] / 100.0
    X = np.column_stack([q, q * s["T_evap_C"][on], q * s["T_amb_C"][on], q * v, q * v * v, q * q / 1000.0])
    a = np.linalg.lstsq(X, s["P_comp_W"][on], rcond=None)[0]
    r = np.cbrt(s["P_EDF_W"][on])
    Xd = np.column_stack([np.ones(on.sum()), q / 1000.0, s["T_amb_C"][on], v])
    floor0 = float(np.percentile(r, 5.0))
    up = r > floor0
    d0 = np.linalg.lstsq(Xd[up], r[up], rcond=None)[0]
    sol = least_squares(lambda x: smax(x[4], Xd @ x[:4]) - r, np.append(d0, floor0))
    d, d_min = sol.x[:4], float(sol.x[4])
    return PowerModel(tuple(float(x) for x in a), tuple(float(x) for x in d), d_min, k_bl)


def power_predictions(model, s):
    """The compressor-on samples of ``s`` and the model's three loads on them: ``(samples, predictions)``."""
    on = s["P_comp_W"] > 100.0
    g = {k: v[on] for k, v in s.items()}
    pred = {"P_comp_W": model.P_comp_W(g["DACP_W"], g["Q_latent_W"], g["T_evap_C"], g["T_amb_C"], g["speed_kmh"],
                                       g["W_bl_kgps"]),
            "P_EDF_W": model.P_EDF_W(g["DACP_W"], g["Q_latent_W"], g["T_amb_C"], g["speed_kmh"], g["W_bl_kgps"]),
            "P_blower_W": model.P_blower_W(g["W_bl_kgps"])}
    return g, pred


def power_r2(model, s):
    """Validation R² of each load and of the total (compressor-on samples), and the energy error, %."""
    g, pred = power_predictions(model, s)
    out = {f"r2_{k}": _r2(g[k], pred[k]) for k in pred}
    meas = sum(g[k] for k in pred)
    tot = sum(pred.values())
    out["r2_P_total_W"] = _r2(meas, tot)
    out["energy_err_pct"] = float((np.sum(tot) / np.sum(meas) - 1.0) * 100.0)
    out["n_samples"] = int(len(meas))
    return out


def identify_power(params=DEFAULT_PARAMS, runs_ident=POWER_RUNS_IDENT, runs_valid=POWER_RUNS_VALID,
                   duration_s=None, progress=None, edf_map=None):
    """Identify the electric-power model on the plant: multisine coil target and blower over drive cycles.

    Parameters
    ----------
    params : PlantParams
        Plant parameters.
    runs_ident, runs_valid : sequence of (cycle, T_amb_C, RH_amb, seed)
        Identification and validation runs.
    duration_s : float, optional
        Cut every run to this many seconds (tests).
    progress : callable, optional
        ``progress(i, n, label)`` after each run.
    edf_map : EdfMap, optional
        The front-end fan duty the runs request (pcs-eco's, :func:`fit_edf_map`); None: the plant's own
        head-pressure map.

    Returns
    -------
    dict
        ``model`` (:class:`pcs.design.power.PowerModel`), ``validation`` (:func:`power_r2` on the
        validation runs), ``ident_fit`` (the same on the identification runs), ``valid_samples``
        (:func:`power_samples` of the validation runs), ``settings``.
    """
    from pcs.plant.cycles import load_cycle

    all_runs = list(runs_ident) + list(runs_valid)
    got = []
    for i, (cyc, T_amb, rh, seed) in enumerate(all_runs):
        cond = {"T_amb_C": T_amb, "RH_amb": rh, "solar_Wm2": 850.0}
        r = run_cycle(Multisine(seed, T_mean_C=6.5, T_amp_C=4.0, W_mean_kgps=0.10, W_amp_kgps=0.05, edf_map=edf_map),
                      load_cycle(cyc), params=params, conditions=cond, duration_s=duration_s)
        got.append(power_samples(r, params))
        if progress is not None:
            progress(i + 1, len(all_runs), f"{cyc} {T_amb:g} degC / {rh * 100:g} %")
    s_id = _cat(got[: len(runs_ident)])
    s_va = _cat(got[len(runs_ident):])
    m = fit_power(s_id)
    return {"model": m, "validation": power_r2(m, s_va), "ident_fit": power_r2(m, s_id), "valid_samples": s_va,
            "settings": {"runs_ident": [list(r) for r in runs_ident], "runs_valid": [list(r) for r in runs_valid],
                         "duration_s": duration_s, "solar_Wm2": 850.0, "window_s": 3.0, "skip_s": 60.0,
                         "excitation": "multisine T_evap,targ 6.5 +/- 4 degC, W_bl 0.10 +/- 0.05 kg/s",
                         "edf_map": None if edf_map is None else edf_map.to_dict()}}


def power_steady_points(params=DEFAULT_PARAMS, hold_s=90.0, average_s=30.0):
    """Steady-state test points of the plant's loads: each coil target (3, 5, 7, 9 degC) x blower flow (0.06 ..
    0.15 kg/s) held ``hold_s`` and averaged over its last ``average_s``, at 0, 40 and 90 km/h and 25, 30, 35 and
    43 degC, the cabin held near a climate's comfort by a heater (192 points, about 10 s).

    Returns
    -------
    dict of numpy.ndarray
        The keys of :func:`power_samples`, one value per point.
    """
    import itertools

    pts = list(itertools.product((3.0, 5.0, 7.0, 9.0), (0.06, 0.09, 0.12, 0.15)))
    keys = ("P_comp_W", "P_EDF_W", "P_blower_W", "DACP_W", "Q_latent_W", "T_evap_C", "T_amb_C", "speed_kmh",
            "W_bl_kgps")
    out = {k: [] for k in keys}
    n_hold, n_avg = int(round(hold_s / params.dt_s)), int(round(average_s / params.dt_s))

    class _Schedule:
        def __init__(self, order):
            self.order = order

        def step(self, m, pv):
            T, W = self.order[min(int(m.t_s // hold_s), len(self.order) - 1)]
            return PlantCommand(T, W)

    for v in (0.0, 40.0, 90.0):
        for T_amb, rh, T_cab in ((25.0, 0.5, 25.0), (30.0, 0.7, 27.0), (35.0, 0.4, 29.0), (43.0, 0.2, 31.0)):
            order = [pts[j] for j in np.random.default_rng(int(v + T_amb)).permutation(len(pts))]
            heater = CabinHeater(T_set_C=T_cab, swing_K=0.0, dt_s=params.dt_s)
            soak = SoakState(T_cab_C=T_cab, T_int_C=T_cab + 3.0, T_evap_C=8.0, T_cond_C=T_amb + 10.0, RH_cab=0.4)
            dur = hold_s * len(order)
            ts = run_cycle(_Schedule(order), constant_cycle(v, dur), params=params, soak=soak,
                           conditions={"T_amb_C": T_amb, "RH_amb": rh, "solar_Wm2": 850.0}, aux_heater=heater,
                           duration_s=dur)["ts"]
            for j in range(len(order)):
                a, b = (j + 1) * n_hold - n_avg, (j + 1) * n_hold
                for k in keys:
                    out[k].append(float(np.mean(ts[k][a:b])))
    return {k: np.asarray(x) for k, x in out.items()}


def steady_compressor_rms(s, k_bl):
    """RMS error of the compressor map's least-squares fit on steady points ``s``, without and with the load
    term a5 (the model's structure before and after it), W: ``{"without_load_term": ..., "with_load_term": ...}``."""
    on = s["P_comp_W"] > 100.0
    q = s["DACP_W"][on] + s["Q_latent_W"][on] + k_bl * s["W_bl_kgps"][on] ** 3
    v = s["speed_kmh"][on] / 100.0
    cols = [q, q * s["T_evap_C"][on], q * s["T_amb_C"][on], q * v, q * v * v]
    out = {}
    for label, X in (("without_load_term", np.column_stack(cols)),
                     ("with_load_term", np.column_stack(cols + [q * q / 1000.0]))):
        c = np.linalg.lstsq(X, s["P_comp_W"][on], rcond=None)[0]
        out[label] = float(np.sqrt(np.mean((s["P_comp_W"][on] - X @ c) ** 2)))
    out["n_points"] = int(on.sum())
    return out


#: Front-end fan duties of the duty study (the fan's minimum, 0.33, to full).
EDF_DUTIES = (0.33, 0.40, 0.48, 0.57, 0.67, 0.80, 1.0)


@dataclass(frozen=True)
class EdfMap:
    """A front-end fan duty map, ``u = min(1, smax(u_min, e0 + e1*Q_coil/kW + e2*T_amb + e3*v/(100 km/h)))``.

    Attributes
    ----------
    e : tuple of float
        ``e0`` [-], ``e1`` [1/kW], ``e2`` [1/K], ``e3`` [per 100 km/h].
    u_min : float
        The fan's minimum duty, 0..1.
    """

    e: tuple
    u_min: float

    def duty(self, Q_coil_W, T_amb_C, speed_kmh):
        """Duty (0..1) at a coil load (W), ambient (degC) and vehicle speed (km/h); floats or arrays."""
        from pcs.design.power import smax

        e0, e1, e2, e3 = self.e
        x = e0 + e1 * Q_coil_W / 1000.0 + e2 * T_amb_C + e3 * speed_kmh / 100.0
        return np.minimum(smax(self.u_min, x), 1.0)

    def to_dict(self):
        """The coefficients as a JSON-ready dict."""
        return {"e": [float(x) for x in self.e], "u_min": float(self.u_min)}


def edf_duty_points(params=DEFAULT_PARAMS, speeds_kmh=(0.0, 40.0, 90.0),
                    climates=((25.0, 0.5, 25.0), (30.0, 0.7, 27.0), (35.0, 0.4, 29.0), (43.0, 0.2, 31.0),
                              (35.0, 0.4, 37.0), (43.0, 0.2, 40.0)),
                    coils_C=(3.0, 5.0, 7.0, 9.0), flows_kgps=(0.06, 0.09, 0.12, 0.15), duties=EDF_DUTIES,
                    settle_s=150.0, hold_s=80.0, average_s=30.0, progress=None):
    """The plant's compressor + front-end fan power against the fan's duty, at steady operating points.

    Each operating point (coil target x blower flow, at a speed and a climate, the cabin held near the
    climate's comfort by a heater) is first held ``settle_s`` under the plant's own head-pressure fan map,
    then at each duty of ``duties`` for ``hold_s``; every level is averaged over its last ``average_s``.
    This is the dynamometer test a calibration engineer runs to find the duty that costs least.

    Parameters
    ----------
    params : PlantParams
        Plant parameters.
    speeds_kmh, climates, coils_C, flows_kgps, duties : sequences
        The grid: speeds (km/h), climates (T_amb degC, RH 0..1, cabin degC; the last two with a hot cabin,
        for the coil loads of a pull-down), coil targets (degC), blower flows (kg/s) and fan duties (0..1).
    settle_s, hold_s, average_s : float
        Hold of the first level, of each duty, and the averaging window, s.
    progress : callable, optional
        ``progress(i, n, label)`` after each (speed, climate) run.

    Returns
    -------
    dict of numpy.ndarray
        Per operating point: ``T_amb_C``, ``T_cab_C`` (the cabin held), ``speed_kmh``, ``T_evap_C``, ``W_bl_kgps``, ``Q_coil_W`` (DACP +
        latent + blower, under the plant's map), ``u_map`` and ``P_map_W`` (the plant's own duty and its
        compressor + fan power), ``P_W`` and ``U`` (points x duties: the power, and the duty the fan ran at,
        which the high-pressure protection may raise above the level asked), ``u_opt`` and ``P_opt_W`` (the
        least power on the point's curve of power against duty, :func:`duty_power`); and ``duties``.
    """
    import itertools

    pts = list(itertools.product(coils_C, flows_kgps))
    nd = len(duties)
    per = settle_s + nd * hold_s
    dt = params.dt_s
    keys = ("T_amb_C", "T_cab_C", "speed_kmh", "T_evap_C", "W_bl_kgps", "Q_coil_W", "u_map", "P_map_W", "P_W",
            "U")
    out = {k: [] for k in keys}

    class _Schedule:
        def __init__(self, order):
            self.order = order

        def step(self, m, pv):
            j = min(int(m.t_s // per), len(self.order) - 1)
            T, W = self.order[j]
            r = m.t_s - j * per - settle_s
            return PlantCommand(T, W, None if r < 0.0 else duties[min(int(r // hold_s), nd - 1)])

    runs = list(itertools.product(speeds_kmh, climates))
    for i, (v, (T_amb, rh, T_cab)) in enumerate(runs):
        order = [pts[j] for j in np.random.default_rng(int(v + T_amb)).permutation(len(pts))]
        heater = CabinHeater(T_set_C=T_cab, swing_K=0.0, dt_s=dt)
        soak = SoakState(T_cab_C=T_cab, T_int_C=T_cab + 3.0, T_evap_C=8.0, T_cond_C=T_amb + 10.0, RH_cab=0.4)
        dur = per * len(order)
        ts = run_cycle(_Schedule(order), constant_cycle(v, dur), params=params, soak=soak,
                       conditions={"T_amb_C": T_amb, "RH_amb": rh, "solar_Wm2": 850.0}, aux_heater=heater,
                       duration_s=dur)["ts"]
        P = np.asarray(ts["P_comp_W"]) + np.asarray(ts["P_EDF_W"])
        Q = np.asarray(ts["DACP_W"]) + np.asarray(ts["Q_latent_W"]) + np.asarray(ts["P_blower_W"])
        u = np.asarray(ts["u_fan"])
        n_avg = int(round(average_s / dt))
        for j, (T, W) in enumerate(order):
            end = int(round((j * per + settle_s) / dt))
            win = slice(end - n_avg, end)
            out["T_amb_C"].append(T_amb)
            out["T_cab_C"].append(T_cab)
            out["speed_kmh"].append(v)
            out["T_evap_C"].append(float(np.mean(ts["T_evap_C"][win])))
            out["W_bl_kgps"].append(float(np.mean(ts["W_bl_kgps"][win])))
            out["Q_coil_W"].append(float(np.mean(Q[win])))
            out["u_map"].append(float(np.mean(u[win])))
            out["P_map_W"].append(float(np.mean(P[win])))
            row, urow = [], []
            for k in range(nd):
                end = int(round((j * per + settle_s + (k + 1) * hold_s) / dt))
                row.append(float(np.mean(P[end - n_avg:end])))
                urow.append(float(np.mean(u[end - n_avg:end])))
            out["P_W"].append(row)
            out["U"].append(urow)
        if progress is not None:
            progress(i + 1, len(runs), f"{v:g} km/h, {T_amb:g} degC")
    res = {k: np.asarray(x) for k, x in out.items()}
    res["duties"] = np.asarray(duties)
    res["u_opt"], res["P_opt_W"] = _curve_min(res["U"], res["P_W"])
    return res


#: A level of :func:`_duty_curve`: the duties the fan ran at from the level's lowest to this above it (the
#: high-pressure protection holding several requests at about one duty).
DUTY_LEVEL_TOL = 0.025


def _duty_levels(u, row, tol=DUTY_LEVEL_TOL):
    """One point's (duty, power) pairs, sorted by duty, with each level's pairs merged into their means: a level
    starts at the lowest duty not yet taken and holds the duties up to ``tol`` above it."""
    u, row = np.asarray(u, float), np.asarray(row, float)
    if not (np.isfinite(u).all() and np.isfinite(row).all()):
        raise ValueError(f"fan duty study: a point's duties {u.tolist()} or powers {row.tolist()} are not finite")
    order = np.argsort(u, kind="stable")
    u, row = u[order], row[order]
    starts = [0]
    for i in range(1, len(u)):
        if u[i] - u[starts[-1]] > tol:
            starts.append(i)
    ends = starts[1:] + [len(u)]
    return (np.asarray([u[a:b].mean() for a, b in zip(starts, ends)]),
            np.asarray([row[a:b].mean() for a, b in zip(starts, ends)]))


def _duty_curve(u, row):
    """The least-squares curve of power against the duty the fan ran at through one point's levels: a cubic (so
    the plant's duty, the map's and the optimum are all read from the same smooth curve, not from a chord), of
    lower degree when the high-pressure protection left fewer levels (:func:`_duty_levels`). A cubic through a
    cluster of nearly equal duties and one far level would swing between them: on the study's idle point at
    43 degC it put a spurious optimum 1.1 kW below every measured level."""
    uu, pp = _duty_levels(u, row)
    return np.polyfit(uu, pp, min(3, len(uu) - 1))


def duty_power(pts, u):
    """Compressor + fan power of each point of :func:`edf_duty_points` at duties ``u`` (one per point), W, read
    from that point's curve (``u`` clipped to the duties it ran at)."""
    return np.asarray([float(np.polyval(_duty_curve(ur, row), np.clip(x, min(ur), max(ur))))
                       for x, ur, row in zip(u, pts["U"], pts["P_W"])])


def _curve_min(U, P):
    """Per row of ``P`` (power at the duties of the same row of ``U``): the duty of least power on its curve
    and that power."""
    u_opt, p_opt = [], []
    for ur, row in zip(U, P):
        fine = np.linspace(min(ur), max(ur), 201)
        y = np.polyval(_duty_curve(ur, row), fine)
        k = int(np.argmin(y))
        u_opt.append(float(fine[k]))
        p_opt.append(float(y[k]))
    return np.asarray(u_opt), np.asarray(p_opt)


def fit_edf_map(pts, u_min=None):
    """Least squares of an :class:`EdfMap` on the optimal duties of :func:`edf_duty_points`.

    The floor is the fan's minimum duty (the study's lowest duty unless given); points whose optimum is at full
    duty (the plant's high-pressure protection, or a fan that cannot cool enough) are left out of the fit.
    """
    from scipy.optimize import least_squares

    from pcs.design.power import smax

    lo = float(pts["duties"][0]) if u_min is None else float(u_min)
    keep = pts["u_opt"] < 0.999
    X = np.column_stack([np.ones(keep.sum()), pts["Q_coil_W"][keep] / 1000.0, pts["T_amb_C"][keep],
                         pts["speed_kmh"][keep] / 100.0])
    y = pts["u_opt"][keep]
    e0 = np.linalg.lstsq(X, y, rcond=None)[0]
    sol = least_squares(lambda e: smax(lo, X @ e) - y, e0)
    return EdfMap(tuple(float(x) for x in sol.x), lo)


def edf_map_power(edf_map, pts):
    """The compressor + fan power of each point of :func:`edf_duty_points` at the map's duty, W."""
    return duty_power(pts, edf_map.duty(pts["Q_coil_W"], pts["T_amb_C"], pts["speed_kmh"]))


#: The duty study's grid of operating points for ``pcs identify --power`` (coil target degC, blower kg/s).
EDF_STUDY_COILS_C, EDF_STUDY_FLOWS_KGPS = (3.0, 6.0, 9.0), (0.06, 0.10, 0.14)


def edf_study(params=DEFAULT_PARAMS, progress=None, **grid):
    """The front-end fan duty study: :func:`edf_duty_points`, the duty map fitted on its optima
    (:func:`fit_edf_map`) and what each is worth against the plant's own head-pressure map.

    Parameters
    ----------
    params : PlantParams
        Plant parameters.
    progress : callable, optional
        ``progress(i, n, label)`` after each run.
    **grid
        Keyword arguments of :func:`edf_duty_points` (default: :data:`EDF_STUDY_COILS_C` x
        :data:`EDF_STUDY_FLOWS_KGPS` at 0, 40, 90 km/h in four climates and two hot cabins).

    Returns
    -------
    dict
        ``points`` (:func:`edf_duty_points`), ``map`` (:class:`EdfMap`), ``worth`` (one row per speed and
        climate: mean compressor + fan power change at the optimal duty and at the map's, against the
        plant's duty, %) and ``worth_all`` (the same over every point, energy-weighted).
    """
    grid.setdefault("coils_C", EDF_STUDY_COILS_C)
    grid.setdefault("flows_kgps", EDF_STUDY_FLOWS_KGPS)
    pts = edf_duty_points(params, progress=progress, **grid)
    m = fit_edf_map(pts)
    p_plant = duty_power(pts, pts["u_map"])
    p_map = edf_map_power(m, pts)
    rows = []
    for v in sorted(set(pts["speed_kmh"].tolist())):
        for T, Tc in sorted(set(zip(pts["T_amb_C"].tolist(), pts["T_cab_C"].tolist()))):
            s = (pts["speed_kmh"] == v) & (pts["T_amb_C"] == T) & (pts["T_cab_C"] == Tc)
            rows.append({"speed_kmh": v, "T_amb_C": T, "T_cab_C": Tc, "n_points": int(s.sum()),
                         "Q_coil_kW": [float(pts["Q_coil_W"][s].min() / 1000.0), float(pts["Q_coil_W"][s].max() / 1000.0)],
                         "u_plant": float(pts["u_map"][s].mean()), "u_opt": float(pts["u_opt"][s].mean()),
                         "u_map": float(m.duty(pts["Q_coil_W"][s], pts["T_amb_C"][s], pts["speed_kmh"][s]).mean()),
                         "opt_vs_plant_pct": float(100.0 * (pts["P_opt_W"][s].sum() / p_plant[s].sum() - 1.0)),
                         "map_vs_plant_pct": float(100.0 * (p_map[s].sum() / p_plant[s].sum() - 1.0))})
    worth_all = {"opt_vs_plant_pct": float(100.0 * (pts["P_opt_W"].sum() / p_plant.sum() - 1.0)),
                 "map_vs_plant_pct": float(100.0 * (p_map.sum() / p_plant.sum() - 1.0)),
                 "n_points": int(len(p_plant))}
    return {"points": pts, "map": m, "worth": rows, "worth_all": worth_all}


def _write_identified(result, path, source):
    """Write an identified model with its provenance and validation (``model``, ``validation``, ``ident_fit``,
    ``settings`` of ``result``), deterministic: no timestamp."""
    data = {**result["model"].to_dict(), "source": source, "validation": result["validation"],
            "ident_fit": result["ident_fit"], "settings": result["settings"]}
    _write_model_file(path, data)
    return data


def write_power_preset(result, path):
    """Write the identified power model (``design/presets/power.json``), deterministic (no timestamp)."""
    return _write_identified(result, path, "pcs identify --power: least squares of the power model (pcs.design.power) "
                             "on the physics-based plant, 3 s means, multisine coil target and blower over drive "
                             "cycles and climates; validation on other cycles and climates")


#: Identification and validation runs of the cabin model: (cycle, T_amb degC, RH, solar W/m2, occupants, seed),
#: each from the SC03 soak (hot cabin, pull-down) under a multisine coil target and blower.
CABIN_RUNS_IDENT = (("udds", 35.0, 0.40, 850.0, 1, 12), ("hwfet", 43.0, 0.20, 1000.0, 2, 13),
                    ("udds", 30.0, 0.70, 400.0, 4, 14), ("hwfet", 25.0, 0.50, 0.0, 1, 15))
CABIN_RUNS_VALID = (("sc03", 38.0, 0.35, 700.0, 2, 16), ("udds", 40.0, 0.30, 600.0, 3, 17))


def cabin_samples(run, params=DEFAULT_PARAMS, every_s=TS_S):
    """Samples of the cabin model, one per control step: states at the step, DACP and T_amb means over it.

    Returns
    -------
    dict of numpy.ndarray
        ``T_cab_C``, ``T_int_C`` (at the step), ``T_cab_next_C``, ``T_int_next_C`` (one step later),
        ``DACP_W``, ``T_amb_C`` (means over the step).
    """
    ts = run["ts"]
    stride = int(round(every_s / params.dt_s))
    n = len(ts["t_s"]) // stride - 1
    idx = np.arange(n) * stride
    mean = lambda k: np.asarray(ts[k][: n * stride]).reshape(n, stride).mean(axis=1)
    return {"T_cab_C": ts["T_cab_C"][idx], "T_int_C": ts["T_int_C"][idx], "T_cab_next_C": ts["T_cab_C"][idx + stride],
            "T_int_next_C": ts["T_int_C"][idx + stride], "DACP_W": mean("DACP_W"), "T_amb_C": mean("T_amb_C")}


def fit_cabin(s):
    """Least squares of :class:`pcs.design.cabin.CabinModel` on the one-step increments of both nodes.

    ``s`` also carries ``solar_Wm2`` and ``n_occupants`` per sample (see :func:`identify_cabin`).
    """
    from pcs.design.cabin import CabinModel

    G = s["solar_Wm2"] / 1000.0
    X = np.column_stack([s["T_amb_C"] - s["T_cab_C"], s["T_int_C"] - s["T_cab_C"], G, s["n_occupants"],
                         np.ones_like(G), -s["DACP_W"] / 1000.0])
    c = np.linalg.lstsq(X, s["T_cab_next_C"] - s["T_cab_C"], rcond=None)[0]
    Xi = np.column_stack([s["T_cab_C"] - s["T_int_C"], G])
    i = np.linalg.lstsq(Xi, s["T_int_next_C"] - s["T_int_C"], rcond=None)[0]
    return CabinModel(*(float(x) for x in c), *(float(x) for x in i))


def cabin_validation(model, runs):
    """Validation of the cabin model: one-step R² of the T_cab increments, free-run RMSE and worst error of T_cab.

    ``runs`` are :func:`cabin_samples` dicts with ``solar_Wm2`` and ``n_occupants`` (scalars) added.
    """
    pred, meas, err = [], [], []
    for s in runs:
        nxt, _ = model.step(s["T_cab_C"], s["T_int_C"], s["DACP_W"], s["T_amb_C"], s["solar_Wm2"], s["n_occupants"])
        pred.append(nxt - s["T_cab_C"])
        meas.append(s["T_cab_next_C"] - s["T_cab_C"])
        free = model.simulate(s["T_cab_C"][0], s["T_int_C"][0], s["DACP_W"], s["T_amb_C"], s["solar_Wm2"],
                              s["n_occupants"])
        err.append(free - s["T_cab_C"])
    e = np.concatenate(err)
    return {"r2_dT_cab": _r2(np.concatenate(meas), np.concatenate(pred)),
            "freerun_rmse_T_cab_K": float(np.sqrt(np.mean(e ** 2))), "freerun_max_err_T_cab_K": float(np.max(np.abs(e))),
            "n_samples": int(e.size)}


def identify_cabin(params=DEFAULT_PARAMS, runs_ident=CABIN_RUNS_IDENT, runs_valid=CABIN_RUNS_VALID, progress=None):
    """Identify the two-node cabin model on the plant (free cabin, pull-downs from the SC03 soak).

    Parameters
    ----------
    params : PlantParams
        Plant parameters (the occupants of each run replace ``n_occupants``).
    runs_ident, runs_valid : sequence of (cycle, T_amb_C, RH_amb, solar_Wm2, n_occupants, seed)
        Identification and validation runs.
    progress : callable, optional
        ``progress(i, n, label)`` after each run.

    Returns
    -------
    dict
        ``model`` (:class:`pcs.design.cabin.CabinModel`), ``validation`` and ``ident_fit``
        (:func:`cabin_validation`), ``valid_runs`` (the validation samples), ``settings``.
    """
    from dataclasses import replace

    from pcs.plant.cycles import load_cycle

    all_runs = list(runs_ident) + list(runs_valid)
    got = []
    for i, (cyc, T_amb, rh, G, n_occ, seed) in enumerate(all_runs):
        p = replace(params, n_occupants=n_occ)
        r = run_cycle(Multisine(seed, T_mean_C=6.5, T_amp_C=4.0, W_mean_kgps=0.10, W_amp_kgps=0.05),
                      load_cycle(cyc), params=p, conditions={"T_amb_C": T_amb, "RH_amb": rh, "solar_Wm2": G})
        s = cabin_samples(r, p)
        s["solar_Wm2"], s["n_occupants"] = G, n_occ
        got.append(s)
        if progress is not None:
            progress(i + 1, len(all_runs), f"{cyc} {T_amb:g} degC / {rh * 100:g} %, {G:g} W/m2, {n_occ} occupants")
    ident, valid = got[: len(runs_ident)], got[len(runs_ident):]
    stacked = {k: np.concatenate([s[k] for s in ident]) for k in ident[0] if k not in ("solar_Wm2", "n_occupants")}
    stacked["solar_Wm2"] = np.concatenate([np.full(len(s["T_cab_C"]), s["solar_Wm2"]) for s in ident])
    stacked["n_occupants"] = np.concatenate([np.full(len(s["T_cab_C"]), float(s["n_occupants"])) for s in ident])
    m = fit_cabin(stacked)
    return {"model": m, "validation": cabin_validation(m, valid), "ident_fit": cabin_validation(m, ident),
            "valid_runs": valid,
            "settings": {"runs_ident": [list(r) for r in runs_ident], "runs_valid": [list(r) for r in runs_valid],
                         "soak": "SC03", "Ts_s": TS_S,
                         "excitation": "multisine T_evap,targ 6.5 +/- 4 degC, W_bl 0.10 +/- 0.05 kg/s"}}


def write_cabin_preset(result, path):
    """Write the identified cabin model (``design/presets/cabin.json``), deterministic (no timestamp)."""
    return _write_identified(result, path, "pcs identify --cabin: least squares of the two-node cabin model "
                             "(pcs.design.cabin) on the physics-based plant, one sample per 3-s control step, "
                             "pull-downs from the SC03 soak under a multisine coil target and blower, climates, solar "
                             "and occupants varied; validation on other runs (free-running simulation)")
