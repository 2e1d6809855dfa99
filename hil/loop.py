"""The HIL closed loop: compiled PCS controller on the physics plant (paper Sec. IV-B).

Shape of the loop (the plant never imports the controller; this module sits
downstream of both)::

    plant (0.1 s)  --Measurement-->  MpcAdapter  --meas, preview-->  Controller (cffi)
          ^                                 |
          +------- PlantCommand (ZOH 3 s) <-+

* The plant is stepped at 0.1 s by :func:`pcs.plant.run.run_cycle`; the
  adapter is called at every plant step (so it can average its sensors) and
  recomputes the command every ``Ts = 3 s``, holding it in between.
* The controller sees only what a vehicle ECU would: T_evap, W_bl, T_cab,
  T_amb, cabin RH (the anti-fog humidity sensor of automatic climate
  control; used only for the T̄_evap bound), vehicle speed and its preview,
  its own COP estimate, and the P_DACP,targ preview.
* COP estimate (as the plant's COP study, ``plant/studies.py``): at control
  step k, ``COP(k) = mean DACP / mean P_comp`` over the previous 3 s
  (DACP from the T_cab / T_discharge / blower-flow sensors, eq. 0; P_comp
  from the inverter's DC power).  It is clipped to [COP_MIN, COP_MAX]; when
  the compressor was off (mean P_comp < 50 W) or DACP ≤ 0, the last valid
  value is held (2.0 before any).
* P_DACP,targ(i|k): the benchmark's DACP on the same cycle and conditions,
  resampled at 3 s as the centred 3 s mean around t = 3(k+i) s (held after
  the end of the cycle).
* β(i|k): 1 (``pcs-const``) or :class:`~pcs.hil.beta.BetaMap` of the speed
  preview (``pcs-speed``).  The speed preview is perfect by default;
  :class:`PreviewDegradation` adds Gaussian noise and/or shortens the known
  horizon (beyond it the last known speed is held).
* T̄_evap(i|k), the time-varying upper bound (:class:`TbarPolicy`): the
  coil must stay ``dew_margin_K`` below the cabin-air dew point so that it
  keeps dehumidifying, never above ``T_hi`` nor below ``T_lo``; and, so
  that the problem stays feasible during the hot-soak pull-down, never
  below the measured wall plus ``pull_margin_K`` (the coil may not warm).

Commands to the plant: ``T_evap_targ`` as returned; blower command
``W_bl(k) + ΔW_bl(k)`` with the measured W_bl (eq. 2).
"""

import math
from dataclasses import dataclass, field

import numpy as np

from pcs.design import model
from pcs.hil.beta import DEFAULT_BETA_MAP, BetaMap
from pcs.hil.faults import Fault, FaultInjector
from pcs.plant.benchmark import BenchmarkController
from pcs.plant.cabin import t_dew, w_from_rh
from pcs.plant.params import DEFAULT_PARAMS, SC03_CONDITIONS, SC03_SOAK
from pcs.plant.plant import PlantCommand
from pcs.plant.run import run_cycle

__all__ = [
    "CONTROLLERS", "PAPER_CONTROLLERS", "WARM_KAPPA_W_PER_K", "HIL_CALIB", "TbarPolicy", "PreviewDegradation", "MpcAdapter", "HilConfig",
    "benchmark_target", "run_controller", "run_hil", "dew_point_C", "run_faults", "fault_outcome",
]

#: Controller names accepted by :func:`run_hil`.
#: The paper's controllers (the default of every run).
PAPER_CONTROLLERS = ("benchmark", "pcs-const", "pcs-speed")
CONTROLLERS = PAPER_CONTROLLERS + ("pcs-warm", "pcs-warm-speed")

#: Beyond the paper: the ``pcs-warm`` controllers add the warm-coil incentive
#: ``kappa_T`` (W per K that the planned evaporator target sits below its upper
#: bound, per stage; ``pcs.design.problem.Weights``) to the paper's cost.  The
#: paper's P_comp = P_DACP/COP, with COP held over the horizon, gives the MPC no
#: reason to prefer a warm coil for a given DACP; on this plant a colder coil
#: costs about 3 % of compressor power per K (~30 W/K at 1 kW).  Measured on
#: SC03 (prototype on the casadi backend) the result is the same for 3-14 W/K:
#: the coil then rides its dew-point bound T̄_evap.
WARM_KAPPA_W_PER_K = 30.0
# The warm controllers ride the upper bound T̄_evap: on SC03 the plant's coil
# overshot the bound the model imposed once, by 0.006 K, during the pull-down
# (pcs-warm-speed); backing the bound off by 0.2 K did not remove it (the
# overshoot follows the bound), so it is reported, not hidden.
_BETA_CONTROLLERS = ("pcs-speed", "pcs-warm-speed")
_WARM_CONTROLLERS = ("pcs-warm", "pcs-warm-speed")

#: COP estimate clip, - (inside the controller's accepted 0.2..20).
COP_MIN, COP_MAX = 0.5, 8.0
#: COP held before the first valid estimate, -.
COP_DEFAULT = 2.0


def dew_point_C(T_C, RH):
    """Dew point of air at ``T_C`` degC and relative humidity ``RH`` (0..1), degC."""
    return t_dew(w_from_rh(T_C, max(RH, 1e-4)))


@dataclass(frozen=True)
class TbarPolicy:
    """The time-varying upper bound T̄_evap(i|k) on the evaporator wall.

    ``T̄(i|k) = max(clip(T_dew,cab(k) − dew_margin_K, T_lo, T_hi), T_evap(k) + pull_margin_K)``,
    i = 0..N_p,

    with T_dew,cab the cabin-air dew point at step k (held over the
    horizon: it moves by < 0.1 K per 3 s) and T_evap(k) the measured wall.

    Attributes
    ----------
    dew_margin_K : float
        Wall below the cabin dew point, K.
    T_lo, T_hi : float
        Limits of the dew-point part, degC.
    pull_margin_K : float
        While the wall is warmer than the dew-point bound (the hot-soak
        pull-down), the bound only forbids warming it by more than this, K.

    Notes
    -----
    Why the dew point: a coil wall below the cabin-air dew point keeps
    condensing, i.e. keeps dehumidifying the recirculated air (and the
    windscreen clear); 2 K below it leaves room for the wall-to-air
    temperature difference of a wet coil.  The dew point comes from the
    cabin RH sensor of automatic climate control.  ``T_hi`` = 10 degC is the
    paper's upper target bound; ``T_lo`` = 3 degC is the benchmark's fixed
    target, so the bound never asks for a colder coil than the benchmark runs.

    Why the pull-down relaxation is relative to the measured wall and not to
    what eq. (1) could reach: during the pull-down the plant's compressor sits
    at its 2.5 kW inverter limit and cools the coil more slowly than eq. (1)
    predicts (measured on SC03: 0.6-1.1 K behind after 9-12 s), so a bound
    at the model's reachable temperature is met by the model but violated
    by the plant.  "Do not warm the coil" is feasible for both.
    """

    dew_margin_K: float = 2.0
    T_lo: float = 3.0
    T_hi: float = 10.0
    pull_margin_K: float = 0.5

    def preview(self, T_evap, T_dew_cab, N):
        """T̄_evap over the horizon, N+1 values, degC.

        Parameters
        ----------
        T_evap : float
            Measured wall temperature, degC.
        T_dew_cab : float
            Cabin-air dew point, degC.
        N : int
            Horizon N_p.
        """
        base = min(max(T_dew_cab - self.dew_margin_K, self.T_lo), self.T_hi)
        return np.full(N + 1, max(base, T_evap + self.pull_margin_K))


@dataclass(frozen=True)
class PreviewDegradation:
    """Degraded vehicle-speed preview (sensitivity study).

    Attributes
    ----------
    noise_kmh : float
        Standard deviation of Gaussian noise on every previewed speed
        i >= 1 (the current speed, i = 0, is measured), km/h.  Speeds are
        clipped at 0.
    horizon_steps : int or None
        Number of future 3 s steps that are known; beyond, the last known
        speed is held.  ``None``: the full horizon (N_p).
    seed : int
        Seed of the noise.
    """

    noise_kmh: float = 0.0
    horizon_steps: int = None
    seed: int = 0

    @property
    def perfect(self):
        return self.noise_kmh == 0.0 and self.horizon_steps is None

    def describe(self):
        if self.perfect:
            return "perfect"
        h = "full horizon" if self.horizon_steps is None else f"{self.horizon_steps} steps known"
        return f"noise σ = {self.noise_kmh:g} km/h, {h}, seed {self.seed}"


class MpcAdapter:
    """Turns plant measurements into the controller's measurement and preview.

    Called by :func:`pcs.plant.run.run_cycle` at every plant step
    (``dt_s`` = plant step); solves every ``stride`` steps and holds the
    command in between.

    Parameters
    ----------
    controller : pcs.bindings.controller.Controller
        The PCS controller (any backend).
    p_targ_3s : numpy.ndarray
        P_DACP,targ at t = 0, 3, 6, ... s, W.
    beta_map : BetaMap or None
        None: β = 1.
    tbar : TbarPolicy
    degradation : PreviewDegradation
    plant_dt_s, Ts_s : float
        Plant step and control period, s.
    bias_gain : float
        Gain of the DACP model-error filter.
    faults : FaultInjector, optional
        Fault injection on the controller's side (sensors, preview, optimiser).
    """

    def __init__(self, controller, p_targ_3s, beta_map=None, tbar=None, degradation=None,
                 plant_dt_s=DEFAULT_PARAMS.dt_s, Ts_s=3.0, bias_gain=0.5, faults=None):
        self.ctrl = controller
        self.N = controller.N
        self.calib = controller.calib
        self.gamma = tuple(self.calib["gamma"])
        self.p_targ = np.asarray(p_targ_3s, dtype=float)
        self.beta_map = beta_map
        self.tbar = tbar or TbarPolicy()
        self.deg = degradation or PreviewDegradation()
        self.rng = np.random.default_rng(self.deg.seed)
        self.dt_s = plant_dt_s
        self.stride = int(round(Ts_s / plant_dt_s))
        self.Ts = Ts_s
        self.calls = 0
        self.k = 0
        self.sum_dacp = 0.0
        self.sum_pcomp = 0.0
        self.n_win = 0
        self.cop = COP_DEFAULT
        self.cmd = None
        self.bias_gain = float(bias_gain)
        self.bias = 0.0
        self.faults = faults or FaultInjector()
        self.log = {key: [] for key in (
            "t_s", "T_evap_meas_C", "W_bl_meas_kgps", "T_cab_meas_C", "T_amb_C", "COP_est", "T_dew_cab_C",
            "speed_kmh", "speed_prev_1_kmh", "P_targ_W", "beta", "T_evap_max_C", "T_evap_max_1_C",
            "dW_bl_kgps", "T_evap_targ_C", "W_bl_cmd_kgps", "status", "iterations", "solve_time_s",
            "DACP_pred_0_W", "DACP_pred_1_W", "DACP_bias_W", "P_targ_eff_W", "fallback")}

    def speed_preview(self, pv):
        """Speeds at t, t + Ts, ..., t + N Ts from a plant-rate Preview, km/h (N+1 values)."""
        v = np.array(pv.speed_kmh, dtype=float)[::self.stride][: self.N + 1].copy()
        if v.size < self.N + 1:
            v = np.concatenate([v, np.full(self.N + 1 - v.size, v[-1] if v.size else 0.0)])
        d = self.deg
        if d.horizon_steps is not None and d.horizon_steps < self.N:
            h = max(int(d.horizon_steps), 0)
            v[h + 1:] = v[h]
        if d.noise_kmh > 0.0:
            v[1:] = np.maximum(v[1:] + self.rng.normal(0.0, d.noise_kmh, self.N), 0.0)
        return v

    def target_preview(self, k):
        """P_DACP,targ(i|k), i = 0..N, W."""
        idx = np.minimum(np.arange(k, k + self.N + 1), self.p_targ.size - 1)
        return self.p_targ[idx]

    def step(self, m, pv):
        """Plant-rate call: accumulate the COP window; every Ts solve, else hold."""
        first = self.calls == 0
        self.calls += 1
        if not first:
            self.sum_dacp += m.DACP_W
            self.sum_pcomp += m.P_comp_W
            self.n_win += 1
        if not first and (self.calls - 1) % self.stride != 0:
            return self.cmd
        if self.n_win:
            d, p = self.sum_dacp / self.n_win, self.sum_pcomp / self.n_win
            if p > 50.0 and d > 0.0:
                self.cop = min(max(d / p, COP_MIN), COP_MAX)
        self.sum_dacp = self.sum_pcomp = 0.0
        self.n_win = 0
        k = self.k
        self.k += 1
        N = self.N
        t_s = k * self.Ts
        m = self.faults.measurement(m, t_s, k)  # what the controller's sensors report
        v = self.speed_preview(pv)
        beta = np.ones(N + 1) if self.beta_map is None else np.clip(self.beta_map(v), 0.0, 5.0)
        p_targ = np.clip(self.target_preview(k), -2000.0, 20000.0)
        # offset-free tracking: filtered error of eq. (0)+(3) against the measured DACP
        # (frozen while a sensor it needs is not finite, so a dropout cannot poison it)
        model_dacp = model.dacp(self.gamma, m.T_evap_C, m.W_bl_kgps, m.T_cab_C, self.calib["c_p"])
        if math.isfinite(model_dacp) and math.isfinite(m.DACP_W):
            self.bias += self.bias_gain * ((m.DACP_W - model_dacp) - self.bias)
        p_targ = np.clip(p_targ - self.bias / np.maximum(beta, 1e-3), -2000.0, 20000.0)
        T_dew = dew_point_C(m.T_cab_C, m.RH_cab) if math.isfinite(m.T_cab_C) else math.nan
        tbar = self.tbar.preview(m.T_evap_C, T_dew, N)
        meas = {"T_evap": m.T_evap_C, "W_bl": m.W_bl_kgps, "T_cab": m.T_cab_C, "T_amb": m.T_amb_C,
                "COP": self.cop}
        self.faults.before_step(self.ctrl, t_s)
        preview = self.faults.preview({"P_targ": p_targ, "beta": beta, "T_evap_max": tbar}, t_s)
        res = self.ctrl.step(meas, preview)
        w_cmd = m.W_bl_kgps + res.dW_bl
        self.cmd = PlantCommand(res.T_evap_targ, w_cmd)
        L = self.log
        for key, val in (
            ("t_s", k * self.Ts), ("T_evap_meas_C", m.T_evap_C), ("W_bl_meas_kgps", m.W_bl_kgps),
            ("T_cab_meas_C", m.T_cab_C), ("T_amb_C", m.T_amb_C), ("COP_est", self.cop), ("T_dew_cab_C", T_dew),
            ("speed_kmh", v[0]), ("speed_prev_1_kmh", v[1]), ("P_targ_W", self.target_preview(k)[0]), ("P_targ_eff_W", p_targ[0]), ("DACP_bias_W", self.bias), ("beta", beta[0]),
            ("T_evap_max_C", tbar[0]), ("T_evap_max_1_C", tbar[1]), ("dW_bl_kgps", res.dW_bl),
            ("T_evap_targ_C", res.T_evap_targ), ("W_bl_cmd_kgps", w_cmd), ("status", res.status),
            ("iterations", res.iterations), ("solve_time_s", res.solve_time_s),
            ("DACP_pred_0_W", res.DACP_pred[0]), ("DACP_pred_1_W", res.DACP_pred[1]),
            ("fallback", getattr(res, "fallback", 0)),
        ):
            L[key].append(val)
        return self.cmd

    def control_log(self):
        """The per-control-step record as numpy arrays."""
        return {key: np.asarray(val) for key, val in self.log.items()}


class _BenchmarkLogger:
    """Wraps the benchmark ATC (plant-rate) and logs its commands every Ts (for Fig. 11, β, bounds)."""

    def __init__(self, plant_dt_s=DEFAULT_PARAMS.dt_s, Ts_s=3.0):
        self.inner = BenchmarkController()
        self.dt_s = plant_dt_s
        self.stride = int(round(Ts_s / plant_dt_s))
        self.Ts = Ts_s
        self.calls = 0
        self.log = {key: [] for key in ("t_s", "T_evap_meas_C", "W_bl_meas_kgps", "T_evap_targ_C",
                                        "W_bl_cmd_kgps", "speed_kmh")}

    def step(self, m, pv):
        cmd = self.inner.step(m, pv)
        if self.calls % self.stride == 0:
            L = self.log
            L["t_s"].append(self.calls // self.stride * self.Ts)
            L["T_evap_meas_C"].append(m.T_evap_C)
            L["W_bl_meas_kgps"].append(m.W_bl_kgps)
            L["T_evap_targ_C"].append(cmd.T_evap_targ_C)
            L["W_bl_cmd_kgps"].append(cmd.W_bl_cmd_kgps)
            L["speed_kmh"].append(pv.speed_kmh[0] if len(pv.speed_kmh) else 0.0)
        self.calls += 1
        return cmd

    def control_log(self):
        return {key: np.asarray(val) for key, val in self.log.items()}


def benchmark_target(dacp_W, plant_dt_s=DEFAULT_PARAMS.dt_s, Ts_s=3.0):
    """P_DACP,targ at t = 0, Ts, 2 Ts, ...: centred Ts-mean of the benchmark's DACP, W.

    Parameters
    ----------
    dacp_W : numpy.ndarray
        Benchmark DACP per plant step, W.
    plant_dt_s, Ts_s : float
        Plant step and control period, s.

    Returns
    -------
    numpy.ndarray
        One value per control step (``ceil(n / stride)`` values).
    """
    dacp = np.asarray(dacp_W, dtype=float)
    stride = int(round(Ts_s / plant_dt_s))
    half = stride // 2
    n = dacp.size
    n_k = -(-n // stride)
    out = np.empty(n_k)
    for k in range(n_k):
        c = k * stride
        out[k] = dacp[max(0, c - half):min(n, c + stride - half)].mean()
    return out


#: Calibration overrides of the HIL runs (on top of ``MpcProblem().calibration()`` and γ):
#: the evaporator target is not allowed below the benchmark's fixed 3 degC (paper: 2 degC).
#: Measured on SC03 (sqp, perfect preview): with 2 degC pcs-const saves 3.7 % E_tot and
#: pcs-speed loses 2.5 %, because the solution drifts to colder coils that the cost of
#: eq. (4) cannot tell apart from warm ones (see the report); with 3 degC: -4.5 % / -0.9 %.
HIL_CALIB = {"T_targ_min": 3.0}


@dataclass(frozen=True)
class HilConfig:
    """Settings of one HIL run (shared by all controllers).

    Attributes
    ----------
    backend : str
        Controller backend: ``sqp`` (default), ``ipopt`` or ``casadi``.
    gamma_preset : str
        γ preset of the controller's model (``plant``: identified on this plant).
    beta_map : BetaMap
        β map of ``pcs-speed``.
    tbar : TbarPolicy
        T̄_evap bound.
    degradation : PreviewDegradation
        Speed-preview degradation (default perfect).
    conditions : dict
        Ambient conditions (default SC03: 35 degC, 40 % RH, 850 W/m2).
    duration_s : float or None
        Simulated time, s (default: the cycle's).
    calib : dict
        Controller calibration overrides (keys of ``MpcProblem.calibration()``);
        default :data:`HIL_CALIB`.
    bias_gain : float
        Gain (0..1) of the DACP model-error filter (offset-free tracking); 0 disables it.
    fault : Fault or None
        Fault injected into the PCS controllers' loop (:mod:`pcs.hil.faults`); None: none.
    """

    backend: str = "sqp"
    gamma_preset: str = "plant"
    beta_map: BetaMap = DEFAULT_BETA_MAP
    tbar: TbarPolicy = field(default_factory=TbarPolicy)
    degradation: PreviewDegradation = field(default_factory=PreviewDegradation)
    conditions: dict = field(default_factory=lambda: dict(SC03_CONDITIONS))
    duration_s: float = None
    calib: dict = field(default_factory=lambda: dict(HIL_CALIB))
    bias_gain: float = 0.5
    fault: Fault = None


def make_controller(config, warm=False):
    """The PCS controller of ``config`` (γ from ``config.gamma_preset``).

    ``warm``: add the warm-coil incentive :data:`WARM_KAPPA_W_PER_K` (the
    ``pcs-warm`` controllers) unless ``config.calib`` sets ``kappa_T`` itself.
    """
    from pcs.bindings.controller import Controller
    from pcs.design.presets import load_preset
    from pcs.design.problem import MpcProblem

    calib = {"gamma": list(load_preset(config.gamma_preset))}
    if warm:
        calib["kappa_T"] = WARM_KAPPA_W_PER_K
    calib.update(config.calib)
    return Controller(config.backend, MpcProblem(), calib)


def run_controller(name, cycle, config, p_targ_3s=None, progress=None):
    """Run one controller over ``cycle``.

    Parameters
    ----------
    name : {"benchmark", "pcs-const", "pcs-speed", "pcs-warm", "pcs-warm-speed"}
    cycle : pcs.plant.cycles.Cycle
    config : HilConfig
    p_targ_3s : numpy.ndarray, optional
        P_DACP,targ at 3 s (required for the PCS controllers), W.
    progress : callable, optional
        ``progress(name, k, n_k)`` called every control step.

    Returns
    -------
    dict
        ``ts`` (plant-rate series of :func:`run_cycle`), ``ctrl`` (per control
        step record), ``totals``.
    """
    dt = DEFAULT_PARAMS.dt_s
    if name == "benchmark":
        ctl = _BenchmarkLogger(dt)
    elif name in CONTROLLERS:
        if p_targ_3s is None:
            raise ValueError("run_controller: p_targ_3s is required for the PCS controllers")
        beta = config.beta_map if name in _BETA_CONTROLLERS else None
        ctl = MpcAdapter(make_controller(config, warm=name in _WARM_CONTROLLERS), p_targ_3s, beta, config.tbar,
                         config.degradation, dt,
                          bias_gain=config.bias_gain, faults=FaultInjector(config.fault))
    else:
        raise ValueError(f"unknown controller {name!r}; choose from {', '.join(CONTROLLERS)}")
    if progress is not None:
        inner_step = ctl.step
        n_k = -(-int(round((config.duration_s or cycle.duration_s) / dt)) // ctl.stride)
        counter = {"c": 0}

        def step(m, pv):
            c = counter["c"]
            counter["c"] += 1
            if c % ctl.stride == 0:
                progress(name, c // ctl.stride, n_k)
            return inner_step(m, pv)

        ctl.step = step
    r = run_cycle(ctl, cycle, soak=SC03_SOAK, conditions=config.conditions,
                  preview_horizon=ctl.stride * 10 + 1, duration_s=config.duration_s)
    if isinstance(ctl, MpcAdapter):
        ctl.ctrl.close()
    return {"ts": r["ts"], "ctrl": ctl.control_log(), "totals": r["totals"], "name": name}


def run_hil(cycle, controllers=PAPER_CONTROLLERS, config=None, progress=None):
    """The benchmark and the PCS controllers on one cycle.

    The benchmark always runs first (its DACP is the PCS target), even when
    it is not in ``controllers``.

    Returns
    -------
    dict
        ``runs`` (name -> :func:`run_controller` result), ``p_targ_3s`` (W),
        ``cycle``, ``config``.
    """
    config = config or HilConfig()
    controllers = list(controllers)
    for name in controllers:
        if name not in CONTROLLERS:
            raise ValueError(f"unknown controller {name!r}; choose from {', '.join(CONTROLLERS)}")
    bench = run_controller("benchmark", cycle, config, progress=progress)
    p_targ = benchmark_target(bench["ts"]["DACP_W"])
    runs = {"benchmark": bench}
    for name in controllers:
        if name != "benchmark":
            runs[name] = run_controller(name, cycle, config, p_targ, progress=progress)
    return {"runs": runs, "p_targ_3s": p_targ, "cycle": cycle, "config": config,
            "controllers": ["benchmark"] + [c for c in controllers if c != "benchmark"]}


def fault_outcome(run, ref, fault, calib, Ts_s=3.0):
    """Outcome of one faulted run against the fault-free run of the same controller.

    Parameters
    ----------
    run, ref : dict
        :func:`run_controller` results with and without the fault.
    fault : Fault
    calib : dict
        The controller's calibration (bounds).

    Returns
    -------
    dict
        ``coil_min_C`` (plant wall, degC) and ``coil_froze`` (< 0 degC);
        ``bound_violations`` (commands outside T_targ / rate / flow bounds);
        ``fault_steps``, ``fallback_steps`` by kind (``plan``, ``safe_rule``, ``hold``);
        ``recovery_steps`` (control steps after the fault's end until a fresh
        solution; 0 if it never fell back after the end) and ``recovered``
        (<= 3 steps and fallbacks in < 10 % of the later steps; None when the
        run ends before the fault does);
        ``E_tot_kJ``, ``dE_tot_pct`` (vs fault-free), ``T_cab_rms_dev_K``,
        ``T_cab_max_dev_K`` (cabin air vs the fault-free run, the comfort
        cost), ``T_cab_final_delta_K``.
    """
    c, ts, tr = run["ctrl"], run["ts"], ref["ts"]
    tol = 1e-9
    t = c["t_s"]
    tt, dw, wc, wm = c["T_evap_targ_C"], c["dW_bl_kgps"], c["W_bl_cmd_kgps"], c["W_bl_meas_kgps"]
    viol = (tt < calib["T_targ_min"] - tol) | (tt > calib["T_targ_max"] + tol) | ~np.isfinite(tt)
    viol |= (np.abs(dw) > calib["dW_bl_max"] + tol) | ~np.isfinite(dw)
    reach = (wm >= calib["W_bl_min"] - calib["dW_bl_max"]) & (wm <= calib["W_bl_max"] + calib["dW_bl_max"])
    viol |= reach & ((wc < calib["W_bl_min"] - tol) | (wc > calib["W_bl_max"] + tol))
    fb = c["fallback"].astype(int)
    end = fault.end_s(Ts_s)
    after = t >= end
    idx_after = np.flatnonzero(after)
    rec = 0
    if idx_after.size:
        fresh = np.flatnonzero(fb[idx_after] == 0)
        rec = int(fresh[0]) if fresh.size else int(idx_after.size)
        tail = fb[idx_after][rec:]
        recovered = bool(rec <= 3 and (tail.size == 0 or float(np.mean(tail != 0)) < 0.1))
    else:
        recovered = None  # the run ends before the fault does: not judged
    n = min(len(ts["T_cab_C"]), len(tr["T_cab_C"]))
    dev = ts["T_cab_C"][:n] - tr["T_cab_C"][:n]
    e, e0 = run["totals"]["E_tot_kJ"], ref["totals"]["E_tot_kJ"]
    return {
        "fault": fault.label, "kind": fault.kind,
        "coil_min_C": float(np.min(ts["T_evap_C"])), "coil_froze": bool(np.min(ts["T_evap_C"]) < 0.0),
        "bound_violations": int(np.sum(viol)),
        "fault_steps": int(np.sum((t >= fault.t0_s) & (t < end))),
        "fallback_steps": {"plan": int(np.sum(fb == 1)), "safe_rule": int(np.sum(fb == 2)),
                           "hold": int(np.sum(fb == 3))},
        "recovery_steps": rec, "recovered": recovered,
        "E_tot_kJ": e, "E_tot_ref_kJ": e0, "dE_tot_pct": 100.0 * (e - e0) / e0,
        "T_cab_rms_dev_K": float(np.sqrt(np.mean(dev ** 2))), "T_cab_max_dev_K": float(np.max(np.abs(dev))),
        "T_cab_final_delta_K": float(dev[-1]),
    }


def run_faults(cycle, faults, config=None, controller="pcs-const", p_targ_3s=None, reference=None, progress=None):
    """Fault campaign: one closed loop per fault, each against the fault-free run.

    Parameters
    ----------
    cycle : pcs.plant.cycles.Cycle
    faults : list of Fault
    config : HilConfig
    controller : {"pcs-const", "pcs-speed"}
    p_targ_3s : numpy.ndarray, optional
        The PCS target (default: from a benchmark run), W.
    reference : dict, optional
        The fault-free :func:`run_controller` result (default: run it).

    Returns
    -------
    dict
        ``outcomes`` (list of :func:`fault_outcome` dicts), ``runs`` (label -> run),
        ``reference``, ``controller``.
    """
    from dataclasses import replace as _replace

    from pcs.design.problem import MpcProblem

    config = config or HilConfig()
    if controller not in ("pcs-const", "pcs-speed"):
        raise ValueError(f"fault campaign: controller must be pcs-const or pcs-speed, got {controller!r}")
    if p_targ_3s is None:
        p_targ_3s = benchmark_target(run_controller("benchmark", cycle, config)["ts"]["DACP_W"])
    ref = reference or run_controller(controller, cycle, _replace(config, fault=None), p_targ_3s, progress=progress)
    calib = dict(MpcProblem().calibration(), **config.calib)
    outcomes, runs = [], {}
    for f in faults:
        r = run_controller(controller, cycle, _replace(config, fault=f), p_targ_3s, progress=progress)
        runs[f.label] = r
        outcomes.append(fault_outcome(r, ref, f, calib))
    return {"outcomes": outcomes, "runs": runs, "reference": ref, "controller": controller}
