"""The HIL closed loop: compiled PCS controller on the physics plant (paper Sec. IV-B).

The pieces, do-mpc style: the plant (:mod:`pcs.plant`), the controller
(:class:`pcs.bindings.Controller`), the estimator (:mod:`pcs.hil.estimator`),
the previews (:mod:`pcs.hil.preview`), the sampling and hold
(:mod:`pcs.hil.adapter`), the log (:mod:`pcs.hil.log`), fault injection and
scoring (:mod:`pcs.hil.faults`).  This module holds the configuration and the
run functions; the loop itself is :func:`pcs.plant.run.run_cycle`.
"""

from dataclasses import dataclass, field
from dataclasses import replace as _replace
from types import SimpleNamespace

import numpy as np

from pcs.design.problem import MpcProblem
from pcs.hil.adapter import BenchmarkAdapter, MpcAdapter
from pcs.hil.beta import DEFAULT_BETA_MAP, BetaMap
from pcs.hil.faults import Fault, FaultInjector, fault_outcome
from pcs.hil.preview import HumidityPolicy, PreviewDegradation, benchmark_target
from pcs.plant.params import DEFAULT_PARAMS, SC03_CONDITIONS, SC03_SOAK, PlantParams
from pcs.plant.run import run_cycle

__all__ = [
    "CONTROLLERS", "PAPER_CONTROLLERS", "CEILING_CONTROLLERS", "WARM_KAPPA_W_PER_K", "HIL_CALIB", "HilConfig", "make_controller",
    "run_controller", "run_hil", "run_faults",
]

#: Controller names accepted by :func:`run_hil`.
#: The paper's controllers (the default of every run).
PAPER_CONTROLLERS = ("benchmark", "pcs-const", "pcs-speed")
CONTROLLERS = PAPER_CONTROLLERS + ("pcs-warm", "pcs-warm-speed", "pcs-eco")
#: Controllers whose equal-comfort knob is their comfort ceiling's offset (K), not a target scaling.
CEILING_CONTROLLERS = ("pcs-eco",)

#: Beyond the paper: the ``pcs-warm`` controllers add the warm-coil incentive
#: ``kappa_T_W_K`` (W per K that the planned evaporator target sits below its upper
#: bound, per stage; :mod:`pcs.design.fields`) to the paper's cost.  The
#: paper's P_comp = P_DACP/COP, with COP held over the horizon, gives the MPC no
#: reason to prefer a warm coil for a given DACP; on this plant a colder coil
#: costs about 3 % of compressor power per K (~30 W/K at 1 kW).  Measured on
#: SC03 (prototype on the casadi backend) the result is the same for 3-14 W/K:
#: the coil then rides its upper bound.
WARM_KAPPA_W_PER_K = 30.0
# The warm controllers ride the upper bound T̄_evap: on SC03 the plant's coil
# overshot the bound the model imposed once, by 0.006 K, during the pull-down
# (pcs-warm-speed); backing the bound off by 0.2 K did not remove it (the
# overshoot follows the bound), so it is reported, not hidden.
_BETA_CONTROLLERS = ("pcs-speed", "pcs-warm-speed")
_WARM_CONTROLLERS = ("pcs-warm", "pcs-warm-speed")

#: Calibration overrides of the HIL runs (on top of the problem's calibration and γ):
#: the evaporator target is not allowed below the benchmark's fixed 3 degC (paper: 2 degC).
#: Measured on SC03 (sqp, perfect preview): with 2 degC pcs-const saves 3.7 % E_tot and
#: pcs-speed loses 2.5 %, because the solution drifts to colder coils that the cost of
#: eq. (4) cannot tell apart from warm ones (see the report); with 3 degC: -4.5 % / -0.9 %.
#: The sensor plausibility monitor is on (``plaus_on``; docs/reliability.md): as on an ECU, and with
#: the default thresholds it raises no flag on any fault-free cycle and climate measured.
HIL_CALIB = {"T_targ_min_C": 3.0, "plaus_on": 1.0}


@dataclass(frozen=True)
class HilConfig:
    """Settings of one HIL run (shared by all controllers).

    Attributes
    ----------
    backend : str
        Controller backend: ``sqp`` (default), ``sqp-float``, ``ipopt`` or ``casadi``.
    gamma_preset : str
        γ preset of the controller's model (``plant``: identified on this plant).
    problem : MpcProblem
        The problem the controller was generated from (N, Ts, defaults).
    beta_map : BetaMap
        β map of ``pcs-speed``.
    humidity : HumidityPolicy
        The T̄_evap bound from the cabin humidity limit (``RH_max``, fog margin).
    degradation : PreviewDegradation
        Speed-preview degradation (default perfect).
    conditions : dict
        Ambient conditions (default SC03: 35 degC, 40 % RH, 850 W/m2).
    duration_s : float or None
        Simulated time, s (default: the cycle's).
    calib : dict
        Controller calibration overrides (calibration fields of
        :mod:`pcs.design.fields`); default :data:`HIL_CALIB`.
    bias_gain : float
        Gain (0..1) of the DACP model-error filter (offset-free tracking); 0 disables it.
    fault : Fault or None
        Fault injected into the PCS controllers' loop (:mod:`pcs.hil.faults`); None: none.
    params : PlantParams
        The plant (e.g. ``n_occupants``).
    target_scale : float
        Constant scaling of the PCS controllers' cooling target (the benchmark's
        DACP), - (1: the paper's target; :mod:`pcs.hil.equal_comfort` searches it).
    comfort_offset_K : float
        ``pcs-eco``: offset of its comfort ceiling over the benchmark's comfort index, K
        (:mod:`pcs.hil.equal_comfort` searches it).
    eco_calib : dict
        ``pcs-eco``: calibration overrides on top of :func:`pcs.hil.eco.eco_calibration`
        (e.g. switching a lever off for the "where the saving comes from" breakdown).
    fmu : path or None
        Run the PCS controllers as this exported FMU (``pcs export-fmu``) through FMPy
        (:class:`pcs.bindings.fmu.FmuController`) instead of the ``backend`` library.
    split : bool
        Run each PCS step as ``pcs_prepare`` then ``pcs_feedback`` (``Controller(split=True)``).
    fresh_air : {"recirc", "economizer"}
        The intake door's policy, the same for every controller (:mod:`pcs.plant.intake`): ``recirc`` (the
        default, the paper's condition) or ``economizer`` (fresh air while the outside air's enthalpy is below
        the cabin's).
    """

    backend: str = "sqp"
    gamma_preset: str = "plant"
    problem: MpcProblem = field(default_factory=MpcProblem)
    beta_map: BetaMap = DEFAULT_BETA_MAP
    humidity: HumidityPolicy = field(default_factory=HumidityPolicy)
    degradation: PreviewDegradation = field(default_factory=PreviewDegradation)
    conditions: dict = field(default_factory=lambda: dict(SC03_CONDITIONS))
    duration_s: float = None
    calib: dict = field(default_factory=lambda: dict(HIL_CALIB))
    bias_gain: float = 0.5
    fault: Fault = None
    params: PlantParams = DEFAULT_PARAMS
    target_scale: float = 1.0
    comfort_offset_K: float = 0.0
    eco_calib: dict = field(default_factory=dict)
    fmu: str = None
    split: bool = False
    fresh_air: str = "recirc"

    def calibration(self, warm=False, eco=False):
        """The controller's calibration: the problem's, γ of ``gamma_preset``, the overrides.

        ``warm``: add the warm-coil incentive :data:`WARM_KAPPA_W_PER_K` (the
        ``pcs-warm`` controllers) unless ``calib`` sets ``kappa_T_W_K`` itself.
        """
        from pcs.design.presets import load_preset

        c = self.problem.calibration()
        c["gamma"] = list(load_preset(self.gamma_preset))
        if warm:
            c["kappa_T_W_K"] = WARM_KAPPA_W_PER_K
        c.update(self.calib)
        if eco:
            from pcs.hil.eco import eco_calibration

            c.update(eco_calibration())
            c.update(self.eco_calib)
        return c


def make_controller(config, warm=False, eco=False):
    """The PCS controller of ``config`` (:meth:`HilConfig.calibration`)."""
    from pcs.bindings.controller import Controller

    if config.fmu is not None:
        from pcs.bindings.fmu import FmuController

        return FmuController(config.fmu, config.problem, config.calibration(warm, eco))
    return Controller(config.backend, config.problem, config.calibration(warm, eco), split=config.split)


def run_controller(name, cycle, config, p_targ_3s_W=None, progress=None, comfort_ref_C=None):
    """Run one controller over ``cycle``.

    Parameters
    ----------
    name : {"benchmark", "pcs-const", "pcs-speed", "pcs-warm", "pcs-warm-speed"}
    cycle : pcs.plant.cycles.Cycle
    config : HilConfig
    p_targ_3s_W : numpy.ndarray, optional
        P_DACP,targ at the control period (required for the PCS controllers), W.
    progress : callable, optional
        ``progress(name, k, n_k)`` called every control step.
    comfort_ref_C : numpy.ndarray, optional
        The benchmark's SET at the control period (required for ``pcs-eco``,
        :func:`pcs.hil.eco.comfort_reference`), degC.

    Returns
    -------
    dict
        ``ts`` (plant-rate series of :func:`run_cycle`), ``ctrl`` (the control
        log's arrays, :class:`pcs.hil.log.ControlLog`), ``totals``, ``name``.
    """
    dt = DEFAULT_PARAMS.dt_s
    problem = config.problem
    if name == "benchmark":
        ctl = BenchmarkAdapter(problem.Ts_s, dt)
    elif name in CONTROLLERS:
        if p_targ_3s_W is None:
            raise ValueError("run_controller: p_targ_3s_W is required for the PCS controllers")
        beta = config.beta_map if name in _BETA_CONTROLLERS else None
        faults = FaultInjector(config.fault, problem.Ts_s)
        eco = None
        solar = config.conditions.get("solar_Wm2", 0.0)
        if name in CEILING_CONTROLLERS:
            from pcs.hil.eco import EcoInputs

            if comfort_ref_C is None:
                raise ValueError(f"run_controller: comfort_ref_C is required for {name}")
            ctrl = make_controller(config, eco=True)
            eco = EcoInputs(comfort_ref_C, solar, config.params.n_occupants, config.comfort_offset_K,
                            calib=config.calibration(eco=True))
            p_targ = np.asarray(p_targ_3s_W, dtype=float)
        else:
            ctrl = make_controller(config, warm=name in _WARM_CONTROLLERS)
            p_targ = np.asarray(p_targ_3s_W, dtype=float) * config.target_scale
        ctl = MpcAdapter(ctrl, p_targ, beta, config.humidity, config.degradation, dt, bias_gain=config.bias_gain,
                         faults=faults, solar_Wm2=solar, eco=eco)
    else:
        raise ValueError(f"unknown controller {name!r}; choose from {', '.join(CONTROLLERS)}")
    step = ctl.step
    if config.fresh_air != "recirc":
        step = _with_door(step, config)
    if progress is not None:
        n_k = -(-int(round((config.duration_s or cycle.duration_s) / dt)) // ctl.stride)
        calls = [0]

        inner = step

        def step(m, pv):
            if calls[0] % ctl.stride == 0:
                progress(name, calls[0] // ctl.stride, n_k)
            calls[0] += 1
            return inner(m, pv)

    r = run_cycle(SimpleNamespace(step=step), cycle, params=config.params, soak=SC03_SOAK, conditions=config.conditions,
                  preview_horizon=ctl.stride * problem.N + 1, duration_s=config.duration_s)
    if isinstance(ctl, MpcAdapter):
        ctl.ctrl.close()
    out = {"ts": r["ts"], "ctrl": ctl.log.arrays(), "totals": r["totals"], "name": name}
    del ctl, r
    from pcs.memory import release_freed_heap

    release_freed_heap()  # the run's working buffers (pcs.memory)
    return out


def _with_door(step, config):
    """``step`` with the intake door of ``config.fresh_air`` applied at every plant step (a vehicle function)."""
    from pcs.plant.intake import FRESH_AIR_POLICIES, Economizer

    if config.fresh_air not in FRESH_AIR_POLICIES:
        raise ValueError(f"HilConfig.fresh_air: unknown policy {config.fresh_air!r}; choose from "
                         f"{', '.join(FRESH_AIR_POLICIES)}")
    eco = Economizer(config.conditions.get("RH_amb", SC03_CONDITIONS["RH_amb"]))

    def door_step(m, pv):
        cmd = step(m, pv)
        cmd.f_fresh = eco.door(m)  # every step: a held command carries the door's latest position
        return cmd

    return door_step


def run_hil(cycle, controllers=PAPER_CONTROLLERS, config=None, progress=None):
    """The benchmark and the PCS controllers on one cycle.

    The benchmark always runs first (its DACP is the PCS target), even when
    it is not in ``controllers``.

    Returns
    -------
    dict
        ``runs`` (name -> :func:`run_controller` result), ``p_targ_3s_W``,
        ``comfort_ref_C`` (the benchmark's SET at the control period, when pcs-eco runs; else None),
        ``cycle``, ``config``, ``controllers``.
    """
    config = config or HilConfig()
    controllers = list(controllers)
    for name in controllers:
        if name not in CONTROLLERS:
            raise ValueError(f"unknown controller {name!r}; choose from {', '.join(CONTROLLERS)}")
    bench = run_controller("benchmark", cycle, config, progress=progress)
    p_targ = benchmark_target(bench["ts"]["DACP_W"], DEFAULT_PARAMS.dt_s, config.problem.Ts_s)
    ref = benchmark_comfort(bench, config) if set(controllers) & set(CEILING_CONTROLLERS) else None
    runs = {"benchmark": bench}
    for name in controllers:
        if name != "benchmark":
            runs[name] = run_controller(name, cycle, config, p_targ, progress=progress, comfort_ref_C=ref)
    return {"runs": runs, "p_targ_3s_W": p_targ, "comfort_ref_C": ref, "cycle": cycle, "config": config,
            "controllers": ["benchmark"] + [c for c in controllers if c != "benchmark"]}


def benchmark_comfort(bench, config):
    """The benchmark run's SET at the control period (:func:`pcs.hil.eco.comfort_reference`), degC."""
    from pcs.hil.eco import comfort_reference

    stride = int(round(config.problem.Ts_s / DEFAULT_PARAMS.dt_s))
    return comfort_reference(bench["ts"], stride, config.conditions.get("solar_Wm2", 0.0),
                             config.params.n_occupants)


def run_faults(cycle, faults, config=None, controller="pcs-const", p_targ_3s_W=None, reference=None, progress=None):
    """Fault campaign: one closed loop per fault, each against the fault-free run.

    Parameters
    ----------
    cycle : pcs.plant.cycles.Cycle
    faults : list of Fault
    config : HilConfig
    controller : {"pcs-const", "pcs-speed"}
    p_targ_3s_W : numpy.ndarray, optional
        The PCS target (default: from a benchmark run), W.
    reference : dict, optional
        The fault-free :func:`run_controller` result (default: run it).

    Returns
    -------
    dict
        ``outcomes`` (list of :func:`pcs.hil.faults.fault_outcome` dicts), ``runs`` (label -> run),
        ``reference``, ``controller``.
    """
    config = config or HilConfig()
    if controller not in ("pcs-const", "pcs-speed"):
        raise ValueError(f"fault campaign: controller must be pcs-const or pcs-speed, got {controller!r}")
    Ts_s = config.problem.Ts_s
    if p_targ_3s_W is None:
        bench = run_controller("benchmark", cycle, config)
        p_targ_3s_W = benchmark_target(bench["ts"]["DACP_W"], DEFAULT_PARAMS.dt_s, Ts_s)
    ref = reference or run_controller(controller, cycle, _replace(config, fault=None), p_targ_3s_W, progress=progress)
    calib = config.calibration()
    outcomes, runs = [], {}
    for f in faults:
        r = run_controller(controller, cycle, _replace(config, fault=f), p_targ_3s_W, progress=progress)
        runs[f.label] = r
        outcomes.append(fault_outcome(r, ref, f, calib, Ts_s))
    return {"outcomes": outcomes, "runs": runs, "reference": ref, "controller": controller}
