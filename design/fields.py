"""The controller's interface, declared once: every calibration, measurement,
preview, state and output field.

Each :class:`Field` carries its name, C type, length, unit, doc, default (for
calibrations), range (for measurements and previews) or consistency rules
(for calibrations), its role, and whether it enters the NLP parameter vector.
Everything else is rendered from this table:

* the C records ``pcs_calibration``, ``pcs_measurement``, ``pcs_preview`` and
  ``pcs_output``, the range and parameter-offset macros (``pcs_config.h``);
* ``pcs_check_calibration``, the measurement and preview checks and the
  parameter packing in C (``pcs_fields.c``);
* the Python :func:`check_calibration`, :func:`pack_params` and
  :func:`param_layout` below, and the bindings' cffi records and
  :class:`~pcs.bindings.controller.StepResult`;
* the A2L description (:mod:`pcs.codegen.a2l`, ``c_generated/pcs.a2l``) and the FMU's.

A new calibration field is two edits: its row here and the place that uses it
(a term in :mod:`pcs.design.nlp`, or a line of hand-written C).

Naming convention (the whole project): a physical quantity's name ends in its
unit -- ``_C`` degC, ``_K`` kelvin (a difference), ``_kgps`` kg/s, ``_W``
watt, ``_s`` second, ``_kmh`` km/h, composite units as ``_W_K`` (W/K),
``_J_kgK`` (J/(kg K)), ``_W_kW2`` (W per kW^2); dimensionless quantities
(``COP``, ``beta``, ``gamma``, ``sqp_iter``) are bare.  The unit is also
this table's ``unit`` column.  The name never changes along the step: the
plant's ``Measurement.T_evap_C`` is the controller's ``T_evap_C`` is
``pcs_measurement.T_evap_C`` is the log's ``meas["T_evap_C"]``.
"""

import functools
import hashlib
import json
import math
from dataclasses import asdict, dataclass

import numpy as np

from pcs.design.presets import PAPER_GAMMA
from pcs.design.status import STATUSES
from pcs.errors import ProblemError

__all__ = [
    "Field", "Rule", "Ref", "RangeOf", "CALIBRATION", "MEASUREMENT", "STATE", "PREVIEW", "OUTPUT", "STATS", "ROLES",
    "FIELDS", "SIZES", "SQP_MAX_ITER", "CALIB_ABS_MAX", "GAMMA_MAX", "of_role", "field", "names", "length",
    "defaults", "ranges", "param_layout", "param_offsets", "n_param", "check_calibration", "pack_params",
    "neutral_value", "table_digest",
]

CALIBRATION = "calibration"  #: runtime calibration (pcs_calibration), checked by pcs_init
MEASUREMENT = "measurement"  #: what the controller measures each step (pcs_measurement)
STATE = "state"              #: kept by the workspace between steps (no record; enters p)
PREVIEW = "preview"          #: known over the horizon, stages 0..N_p (pcs_preview)
OUTPUT = "output"            #: what a step returns (pcs_output)
STATS = "stats"              #: counters since pcs_init (pcs_stats, pcs_get_stats)
ROLES = (CALIBRATION, MEASUREMENT, STATE, PREVIEW, OUTPUT, STATS)

#: Symbolic lengths: C macro and its value for a horizon N.
SIZES = {"NGAMMA": ("PCS_NGAMMA", lambda N: 7), "NP": ("PCS_NP", lambda N: N),
         "NPREV": ("PCS_NPREV", lambda N: N + 1), "NCABIN": ("PCS_NCABIN", lambda N: 4),
         "NMOIST": ("PCS_NMOIST", lambda N: 3), "NPOWA": ("PCS_NPOWA", lambda N: 6),
         "NPOWD": ("PCS_NPOWD", lambda N: 4), "NSTATUS": ("PCS_NSTATUS", lambda N: len(STATUSES))}

#: Most SQP iterations a calibration may ask for (PCS_SQP_MAX_ITER).
SQP_MAX_ITER = 20
#: Magnitude limit of every calibration value (also keeps each inside float range).
CALIB_ABS_MAX = 1e9
#: Magnitude limit of gamma: the model cannot overflow over the horizon.
GAMMA_MAX = 1e3


@dataclass(frozen=True)
class Ref:
    """The value of another calibration field."""

    name: str


@dataclass(frozen=True)
class RangeOf:
    """One end (``"lo"`` or ``"hi"``) of a measurement or preview field's range."""

    name: str
    end: str


@dataclass(frozen=True)
class Rule:
    """A consistency rule ``value OP rhs``.

    Attributes
    ----------
    op : {">", ">=", "<", "<="}
    rhs : float, Ref or RangeOf
    why : str
        Words added to the error message (e.g. ``"freeze protection"``).
    first : int
        Preview rules: the first stage the rule applies to.
    """

    op: str
    rhs: object
    why: str = ""
    first: int = 0


@dataclass(frozen=True)
class Field:
    """One field of the controller's interface.

    Attributes
    ----------
    name : str
        Python and C name (unit suffix: see the module doc).
    role : str
        One of :data:`ROLES`.
    unit : str
        Unit text (``"degC"``, ``"kg/s"``, ``"-"``, ...).
    doc : str
        One line for the C comment, the docs and the A2L/FMU descriptions.
    ctype : {"pcs_real", "int32_t", "uint32_t"}
        ``pcs_real`` for physical quantities: the API's real type, ``double``,
        or ``float`` in the single-precision build (``-DPCS_FLOAT``), so a
        float ECU build converts nothing on the step path; ``int32_t`` for
        whole-number calibrations (``integer``) and the output's codes and
        counters, ``uint32_t`` for the step counters of ``pcs_stats``; the
        API has no ``int`` or ``long``.
    length : int or str
        1, or a key of :data:`SIZES`.
    default : float or tuple
        Calibration default (the paper's values).
    range : (float, float) or None
        Measurements and previews: the physically plausible range; a value
        outside it (or not finite) is rejected by the C step.
    rules : tuple of Rule
        Calibration (and preview) consistency rules, checked in order.
    abs_max : float
        Calibration: magnitude limit (every calibration value is also finite).
    integer : bool
        Calibration: the value must be a whole number.
    param : bool
        Enters the NLP parameter vector p (:func:`param_layout`).
    neutral : float or None
        Measurements and previews used only by the economic mode
        (``economic = 1``): the value the Python bindings fill in when a caller
        leaves the field out (every stage, for a preview).  The paper's
        calibration ignores these fields; in C the caller fills every field.
    """

    name: str
    role: str
    unit: str
    doc: str
    ctype: str = "pcs_real"
    length: object = 1
    default: object = None
    range: tuple = None
    rules: tuple = ()
    abs_max: float = CALIB_ABS_MAX
    integer: bool = False
    param: bool = True
    neutral: float = None


def _cal(name, unit, default, doc, *rules, **kw):
    if kw.get("integer"):
        kw.setdefault("ctype", "int32_t")
    return Field(name, CALIBRATION, unit, doc, default=default, rules=tuple(rules), **kw)


def _meas(name, unit, lo, hi, doc, **kw):
    return Field(name, MEASUREMENT, unit, doc, range=(lo, hi), **kw)


def _prev(name, unit, lo, hi, doc, *rules, **kw):
    return Field(name, PREVIEW, unit, doc, length="NPREV", range=(lo, hi), rules=tuple(rules), **kw)


def _out(name, unit, doc, ctype="pcs_real", length=1):
    return Field(name, OUTPUT, unit, doc, ctype=ctype, length=length, param=False)


def _stat(name, doc, ctype, length=1):
    return Field(name, STATS, "-", doc, ctype=ctype, length=length, param=False)


#: The table.  Order is the C struct order and, for ``param`` fields, the
#: parameter-vector order within each role (measurement, state, preview,
#: calibration).
FIELDS = (
    # -- runtime calibration (pcs_calibration; pcs_init checks the rules) ------------------
    _cal("gamma", "-, s/kg, degC", PAPER_GAMMA,
         "model parameters gamma1..gamma7 of eq. (1), (3) (g1, g5, g6 -; g2, g3 s/kg; g4, g7 degC)",
         length="NGAMMA", abs_max=GAMMA_MAX),
    _cal("c_p_J_kgK", "J/(kg K)", 1008.0, "specific heat of air", Rule(">", 0.0)),
    _cal("alpha_W_kW2", "W/kW^2", 1e5, "DACP tracking weight: W of cost per kW^2 of tracking error",
         Rule(">", 0.0)),
    _cal("rho_dW_W", "W", 1.0, "move penalty on dW_bl: W per (dW_bl / dW_bl_max)^2", Rule(">=", 0.0)),
    _cal("rho_dT_W", "W", 1.0, "move penalty on T_evap_targ changes: W per (change / target span)^2",
         Rule(">=", 0.0)),
    _cal("T_evap_min_C", "degC", 0.0, "lower bound of the predicted evaporator wall temperature"),
    _cal("W_bl_min_kgps", "kg/s", 0.05, "lower bound of the blower air flow",
         Rule(">=", 0.0), Rule("<=", Ref("W_bl_max_kgps"))),
    _cal("W_bl_max_kgps", "kg/s", 0.15, "upper bound of the blower air flow",
         Rule("<=", RangeOf("W_bl_kgps", "hi"))),
    _cal("dW_bl_max_kgps", "kg/s", 0.05, "rate bound |dW_bl| per control step",
         Rule(">", 0.0), Rule("<=", RangeOf("W_bl_kgps", "hi"))),
    _cal("T_targ_min_C", "degC", 2.0, "lower bound of the evaporator target",
         Rule(">", 0.0, "freeze protection"), Rule("<", Ref("T_targ_max_C"))),
    _cal("T_targ_max_C", "degC", 10.0, "upper bound of the evaporator target",
         Rule("<=", RangeOf("T_evap_C", "hi"))),
    _cal("sqp_iter", "-", 3.0,
         "SQP iterations per step K, a cap (sqp backend; in the paper's mode a step without a plan may run K + 1)",
         Rule(">=", 1.0), Rule("<=", float(SQP_MAX_ITER)), integer=True, param=False),
    _cal("soft_penalty_W", "W", 1e6, "exact penalty on state-constraint violation, W per unit (sqp backend)",
         Rule(">", 0.0), param=False),
    _cal("soft_l2_W", "W", 100.0, "quadratic slack penalty, W per unit^2 (sqp backend)",
         Rule(">", 0.0), param=False),
    _cal("kappa_T_W_K", "W/K", 0.0,
         "warm-coil incentive: W per K that a planned target sits below T_targ_max_C, per stage (0: the paper)",
         Rule(">=", 0.0)),
    # -- the economic mode (pcs-eco; docs/design.md "pcs-eco").  economic = 0: the paper's problem --------
    _cal("economic", "-", 0.0,
         "1: economic cost (identified electric power) with the cabin predicted and the comfort ceiling; "
         "0: the paper's cost", Rule(">=", 0.0), Rule("<=", 1.0), integer=True),
    _cal("cabin", "-, -, K/kW, -", (0.011372, 0.016254, 0.148203, 0.003666),
         "cabin model per control step: c_amb, c_int (air node), c_hvac (K per kW of DACP), i_cab "
         "(interior mass) (design/cabin.py)", length="NCABIN", abs_max=10.0),
    _cal("moisture", "(kg/s)^-a, -, kg", (0.925073, -0.402385, 4.511816),
         "moisture balance: k_eps, a_eps of the coil effectiveness, M_kg the cabin's store (design/moisture.py)",
         length="NMOIST", abs_max=1e3),
    _cal("power_a", "-, 1/K, 1/K, -, -, 1/kW", (-0.138533, -0.014670, 0.013180, 0.007399, -0.042691, 0.067981),
         "inverse-COP map a0..a5 of the compressor (design/power.py; speed in 100 km/h, load in kW)", length="NPOWA",
         abs_max=100.0),
    _cal("power_d", "W^(1/3), W^(1/3)/kW, W^(1/3)/K, W^(1/3)", (-1.658655, 1.906888, 0.067824, -2.219069),
         "front-end fan map d0..d3 (design/power.py)", length="NPOWD", abs_max=100.0),
    _cal("P_EDF_min_cbrt", "W^(1/3)", 2.557680, "cube root of the front-end fan's least power",
         Rule(">=", 0.0)),
    _cal("k_bl_W_kgps3", "W/(kg/s)^3", 74076.09, "blower power law P_bl = k_bl W_bl^3", Rule(">=", 0.0)),
    _cal("rho_SET_W_K2", "W/K^2", 0.0,
         "comfort ceiling: W of cost per K^2 that a predicted SET sits above SET_max_C, per stage (0: none)",
         Rule(">=", 0.0)),
    # -- sensor plausibility (pcs_common.c; docs/reliability.md "Sensor plausibility") --------------------
    _cal("plaus_on", "-", 0.0,
         "1: check T_evap, T_cab and W_bl for jumps, frozen readings and model disagreement each step "
         "(status IMPLAUSIBLE_MEASUREMENT, safe rule on substitute values); 0: off",
         Rule(">=", 0.0), Rule("<=", 1.0), integer=True, param=False),
    _cal("plaus_jump_T_evap_K", "K", 20.0, "largest plausible change of the T_evap reading in one control step",
         Rule(">", 0.0), param=False),
    _cal("plaus_jump_T_cab_K", "K", 1.5, "largest plausible change of the T_cab reading in one control step",
         Rule(">", 0.0), param=False),
    _cal("plaus_jump_W_bl_kgps", "kg/s", 0.08, "largest plausible change of the W_bl reading in one control step",
         Rule(">", 0.0), param=False),
    _cal("plaus_tol_T_evap_K", "K", 4.0, "largest plausible distance of T_evap from its one-step prediction",
         Rule(">", 0.0), param=False),
    _cal("plaus_tol_T_cab_K", "K", 1.5,
         "largest plausible distance of T_cab from its one-step prediction (economic mode)",
         Rule(">", 0.0), param=False),
    _cal("plaus_tol_W_bl_kgps", "kg/s", 0.012,
         "largest plausible distance of W_bl from the previous flow plus the commanded move",
         Rule(">", 0.0), param=False),
    _cal("plaus_frozen_T_evap_K", "K", 1e-4, "a T_evap reading changing by at most this in a step counts as frozen",
         Rule(">=", 0.0), param=False),
    _cal("plaus_frozen_T_cab_K", "K", 1e-4, "a T_cab reading changing by at most this in a step counts as frozen",
         Rule(">=", 0.0), param=False),
    _cal("plaus_frozen_W_bl_kgps", "kg/s", 1e-5, "a W_bl reading changing by at most this in a step counts as frozen",
         Rule(">=", 0.0), param=False),
    _cal("plaus_motion_T_evap_K", "K", 0.5, "predicted T_evap move per step that a frozen reading contradicts",
         Rule(">", 0.0), param=False),
    _cal("plaus_motion_T_cab_K", "K", 0.2, "predicted T_cab move per step that a frozen reading contradicts",
         Rule(">", 0.0), param=False),
    _cal("plaus_motion_W_bl_kgps", "kg/s", 0.002, "commanded W_bl move per step that a frozen reading contradicts",
         Rule(">", 0.0), param=False),
    _cal("plaus_frozen_steps", "-", 5.0, "control steps a frozen reading must last to be implausible",
         Rule(">=", 1.0), Rule("<=", 1000.0), integer=True, param=False),
    _cal("plaus_heal_steps", "-", 3.0,
         "control steps in a row without the flag's cause (no jump; near the substitute; moving) to heal",
         Rule(">=", 1.0), Rule("<=", 1000.0), integer=True, param=False),
    _cal("plaus_heal_max_steps", "-", 100.0,
         "control steps after which a flagged reading is accepted again as the new baseline",
         Rule(">=", 1.0), Rule("<=", 100000.0), integer=True, param=False),
    # -- the fan duty request of the economic mode (API 3.3; appended: the fields before keep their numbers) --
    _cal("edf_request", "-", 0.0,
         "1 (economic mode only): request the front-end fan's duty u_fan_req, the duty of the priced fan map at "
         "the plan's first predicted stage; 0: no request (the vehicle's own fan map)",
         Rule(">=", 0.0), Rule("<=", 1.0), integer=True, param=False),
    _cal("P_EDF_max_W", "W", 450.0, "front-end fan power at full duty (fan law P = P_max u^3): turns the "
         "priced fan power into the duty request", Rule(">", 0.0), param=False),
    # -- the economic steady-state coil target (API 3.4; appended: the fields before keep their numbers) --
    _cal("rho_Tecon_W_K2", "W/K^2", 0.0,
         "economic mode: W of cost per K^2 that a planned evaporator target sits off T_coil_econ_C, per stage "
         "(the steady-state value of the coil that the horizon cannot see; 0: none)", Rule(">=", 0.0)),
    # -- measurements (pcs_measurement) ----------------------------------------------------
    _meas("T_evap_C", "degC", -30.0, 60.0, "measured evaporator wall temperature"),
    _meas("W_bl_kgps", "kg/s", 0.0, 0.5, "measured blower air flow"),
    _meas("T_cab_C", "degC", -40.0, 85.0, "cabin air temperature (held over the horizon)"),
    _meas("T_amb_C", "degC", -40.0, 60.0, "ambient temperature"),
    _meas("COP", "-", 0.2, 20.0, "A/C coefficient of performance estimate (held over the horizon)"),
    _meas("T_int_C", "degC", -40.0, 85.0, "interior-mass temperature, estimated (economic mode)", neutral=25.0),
    _meas("q_cab_K", "K", -5.0, 5.0,
          "heat gain of the cabin air per control step, estimated: sun, occupants, offset (economic mode)",
          neutral=0.0),
    _meas("q_int_K", "K", -5.0, 5.0, "solar gain of the interior mass per control step (economic mode)",
          neutral=0.0),
    _meas("w_cab_kgkg", "kg/kg", 0.0, 0.05, "cabin humidity ratio (economic mode)", neutral=0.01),
    _meas("m_src_kgps", "kg/s", -0.01, 0.01, "moisture source of the cabin, estimated (economic mode)",
          neutral=0.0),
    _meas("SET_C", "degC", -40.0, 80.0, "standard effective temperature of the cabin now, estimated (economic mode)",
          neutral=0.0),
    _meas("s_Tcab", "-", 0.0, 5.0, "SET's sensitivity to the cabin air temperature, K per K (economic mode)",
          neutral=0.0),
    _meas("s_Tint", "-", 0.0, 5.0, "SET's sensitivity to the interior-mass temperature, K per K (economic mode)",
          neutral=0.0),
    _meas("s_w_K_gkg", "K/(g/kg)", 0.0, 5.0, "SET's sensitivity to the cabin humidity ratio (economic mode)",
          neutral=0.0),
    # -- state kept by the workspace -------------------------------------------------------
    Field("T_targ_prev_C", STATE, "degC", "evaporator target commanded at the previous step (move penalty)"),
    # -- previews over the horizon, stages 0..N_p (pcs_preview) ----------------------------
    _prev("P_targ_W", "W", -2000.0, 20000.0, "DACP target P_DACP,targ(i)"),
    _prev("beta", "-", 0.0, 5.0, "target scaling beta(i)"),
    _prev("T_evap_max_C", "degC", -30.0, 60.0, "upper bound of T_evap(i) (stages 1..N_p used)",
          Rule(">=", Ref("T_evap_min_C"), "an empty state constraint set is infeasible", first=1)),
    _prev("speed_preview_kmh", "km/h", 0.0, 250.0, "vehicle speed preview (economic mode)", neutral=0.0),
    _prev("SET_max_C", "degC", -100.0, 200.0,
          "comfort ceiling of the predicted SET, linearised at the present state (stages 1..N_p; rho_SET_W_K2)",
          neutral=200.0),
    _prev("T_coil_econ_C", "degC", -30.0, 60.0,
          "economic steady-state evaporator target: the coil of least steady power at the present steady SET "
          "(stages 0..N_p-1; rho_Tecon_W_K2; economic mode)", neutral=5.0),
    # -- what a step returns (pcs_output) --------------------------------------------------
    _out("dW_bl_kgps", "kg/s", "command: blower flow increment"),
    _out("T_evap_targ_C", "degC", "command: evaporator temperature target"),
    _out("status", "-", "PCS_STATUS_*", ctype="int32_t"),
    _out("fallback", "-", "PCS_FALLBACK_*: which command of the fallback chain was returned", ctype="int32_t"),
    _out("sensor_fault", "-", "PCS_SENSOR_* bits: the plausibility checks that hold a channel implausible (0: none)",
         ctype="int32_t"),
    _out("iterations", "-", "optimiser iterations this step (SQP: iterations run, <= K)", ctype="int32_t"),
    _out("qp_iterations", "-", "QP active-set changes this step (sqp backend)", ctype="int32_t"),
    _out("work_units", "-", "work units the optimiser paid this step, about 100 instructions each (sqp backend: "
         "the work bound, at most PCS_SQP_WORK_CALL per call, a prepared step's two calls together; 0 otherwise)",
         ctype="int32_t"),
    _out("cost_W", "W", "objective at the solution (with move penalties and kappa_T)"),
    _out("paper_cost_W", "W", "the paper's objective along the returned plan"),
    _out("dW_plan_kgps", "kg/s", "planned dW_bl(0..N_p-1)", length="NP"),
    _out("T_evap_targ_plan_C", "degC", "planned T_evap_targ(0..N_p-1)", length="NP"),
    _out("T_evap_pred_C", "degC", "predicted T_evap(0..N_p)", length="NPREV"),
    _out("W_bl_pred_kgps", "kg/s", "predicted W_bl(0..N_p)", length="NPREV"),
    _out("DACP_pred_W", "W", "predicted DACP(0..N_p)", length="NPREV"),
    _out("T_cab_pred_C", "degC", "predicted cabin air T_cab(0..N_p) (economic mode; else held)", length="NPREV"),
    _out("P_elec_pred_W", "W", "predicted electric power (power model) at stages 0..N_p", length="NPREV"),
    _out("u_fan_req", "-", "command: front-end fan duty request 0..1 (economic mode with edf_request = 1; "
         "0: no request, the vehicle's own fan map)"),
    # -- counters since pcs_init (pcs_stats; uint32_t: 400 years of 3-s steps) ------------------------------
    _stat("n_steps", "pcs_step calls since pcs_init", "uint32_t"),
    _stat("n_fallback", "steps whose command is a fallback", "uint32_t"),
    _stat("status_count", "steps per status (index: PCS_STATUS_*)", "uint32_t", length="NSTATUS"),
    _stat("last_status", "status of the last step", "int32_t"),
    _stat("last_iterations", "iterations of the last step", "int32_t"),
    _stat("max_iterations", "most iterations in one step", "int32_t"),
)

_BY_NAME = {f.name: f for f in FIELDS}


def _self_check():
    if len(_BY_NAME) != len(FIELDS):
        raise ProblemError("design/fields.py: a field name is declared twice")
    for f in FIELDS:
        if f.role not in ROLES:
            raise ProblemError(f"design/fields.py: field {f.name!r}: unknown role {f.role!r}")
        if f.length != 1 and f.length not in SIZES:
            raise ProblemError(f"design/fields.py: field {f.name!r}: unknown length {f.length!r}")
        if f.ctype not in ("pcs_real", "int32_t", "uint32_t") or (f.ctype == "uint32_t" and f.role != STATS):
            raise ProblemError(f"design/fields.py: field {f.name!r}: ctype is pcs_real or int32_t (uint32_t: the "
                               f"counters of pcs_stats), got {f.ctype!r}")
        if f.role in (MEASUREMENT, PREVIEW, STATE) and f.ctype != "pcs_real":
            raise ProblemError(f"design/fields.py: field {f.name!r}: measurements, previews and states are pcs_real "
                               f"(the C range checks and the bindings treat them so); got {f.ctype!r}")
        if f.role == CALIBRATION and (f.ctype == "int32_t") != f.integer:
            raise ProblemError(f"design/fields.py: field {f.name!r}: a whole-number calibration (integer=True) "
                               f"is int32_t, and only those")
        if f.role == CALIBRATION and f.rules and f.length != 1:
            raise ProblemError(f"design/fields.py: field {f.name!r}: rules apply to scalar calibration fields only")
        if f.role not in (CALIBRATION, PREVIEW) and f.rules:
            raise ProblemError(f"design/fields.py: field {f.name!r}: rules apply to calibration and preview fields")
        for r in f.rules:
            ref = r.rhs.name if isinstance(r.rhs, (Ref, RangeOf)) else None
            if ref is not None and ref not in _BY_NAME:
                raise ProblemError(f"design/fields.py: field {f.name!r}: rule refers to unknown field {ref!r}")
            if isinstance(r.rhs, Ref) and _BY_NAME[ref].role != CALIBRATION:
                raise ProblemError(f"design/fields.py: field {f.name!r}: Ref({ref!r}) must name a calibration field")


_self_check()


@functools.cache
def of_role(role):
    """The fields of one role, in table order."""
    return tuple(f for f in FIELDS if f.role == role)


def field(name):
    """The field called ``name``.

    Raises
    ------
    KeyError
        No such field.
    """
    return _BY_NAME[name]


@functools.cache
def names(role):
    """Names of the fields of one role, in table order."""
    return tuple(f.name for f in of_role(role))


def length(f, N):
    """Number of values of field ``f`` for horizon ``N``."""
    return 1 if f.length == 1 else SIZES[f.length][1](N)


def defaults():
    """The calibration defaults (the paper's values), a dict in table order."""
    return {f.name: (list(f.default) if f.length != 1 else f.default) for f in of_role(CALIBRATION)}


def ranges():
    """``{name: (lo, hi)}`` of every measurement and preview field."""
    return {f.name: f.range for f in FIELDS if f.range is not None}


def param_layout(N):
    """Layout of the NLP parameter vector p: ((name, length), ...).

    Order: measurements, state, previews, calibration (``param`` fields
    only).  The C fills p in this order (``PCS_P_<NAME>`` offsets).
    """
    out = []
    for role in (MEASUREMENT, STATE, PREVIEW, CALIBRATION):
        out += [(f.name, length(f, N)) for f in of_role(role) if f.param]
    return tuple(out)


def param_offsets(N):
    """``{name: (offset, length)}`` into p."""
    off, out = 0, {}
    for name, n in param_layout(N):
        out[name] = (off, n)
        off += n
    return out


def n_param(N):
    """Length of the NLP parameter vector p."""
    return sum(n for _, n in param_layout(N))


def _is_number(v):
    return not isinstance(v, bool) and isinstance(v, (int, float, np.integer, np.floating))


def _rhs_value(rule, calib):
    if isinstance(rule.rhs, Ref):
        return calib[rule.rhs.name]
    if isinstance(rule.rhs, RangeOf):
        lo, hi = _BY_NAME[rule.rhs.name].range
        return hi if rule.rhs.end == "hi" else lo
    return rule.rhs


def _rhs_text(rule, calib):
    if isinstance(rule.rhs, Ref):
        return f"{rule.rhs.name} = {calib[rule.rhs.name]!r}"
    if isinstance(rule.rhs, RangeOf):
        f = _BY_NAME[rule.rhs.name]
        return f"{_rhs_value(rule, calib):g} {f.unit} (the {rule.rhs.end} end of {f.name}'s range)"
    return f"{rule.rhs:g}"


_OPS = {">": lambda a, b: a > b, ">=": lambda a, b: a >= b, "<": lambda a, b: a < b, "<=": lambda a, b: a <= b}


def check_calibration(calib):
    """Check a runtime calibration by the table's rules, as ``pcs_init`` does.

    Two passes, in table order, as the generated C: every value finite and of
    magnitude <= its ``abs_max``; then every rule (whole numbers included).

    Parameters
    ----------
    calib : mapping
        Every calibration field of the table (gamma a sequence of 7).

    Raises
    ------
    ProblemError
        Naming the field: unknown or missing, wrong length, non-finite or
        huge, or a broken rule (with the rule and the value).
    """
    cal = of_role(CALIBRATION)
    known = [f.name for f in cal]
    unknown = sorted(set(calib) - set(known))
    if unknown:
        raise ProblemError(f"calibration field {unknown[0]!r}: unknown (fields: {', '.join(known)})")
    for f in cal:
        if f.name not in calib:
            raise ProblemError(f"calibration field {f.name!r}: missing")
        v = calib[f.name]
        vals = list(v) if f.length != 1 else [v]
        n = length(f, 0)
        if len(vals) != n:
            raise ProblemError(f"calibration field {f.name!r}: expected {n} values, got {len(vals)}")
        for x in vals:
            if not _is_number(x) or not math.isfinite(x) or abs(x) > f.abs_max:
                raise ProblemError(f"calibration field {f.name!r}: {x!r} is not a finite number of magnitude "
                                   f"<= {f.abs_max:g}")
    for f in cal:
        v = calib[f.name]
        for r in f.rules:
            if not _OPS[r.op](v, _rhs_value(r, calib)):
                why = f" ({r.why})" if r.why else ""
                raise ProblemError(f"calibration field {f.name!r} = {v!r}: must be {r.op} {_rhs_text(r, calib)}{why}")
        if f.integer and not float(v).is_integer():
            raise ProblemError(f"calibration field {f.name!r} = {v!r}: must be a whole number")


def pack_params(N, calib, meas, preview, state):
    """Assemble the NLP parameter vector p from named values.

    Parameters
    ----------
    N : int
        Horizon N_p.
    calib, meas, preview, state : mapping
        Values by field name (previews N+1 values each); extra keys are ignored;
        a field left out that has a ``neutral`` value gets it.

    Returns
    -------
    numpy.ndarray

    Raises
    ------
    ProblemError
        A field missing or of the wrong length (names it).
    """
    sources = {CALIBRATION: calib, MEASUREMENT: meas, PREVIEW: preview, STATE: state}
    out = np.empty(n_param(N))
    offsets = param_offsets(N)
    for name, (off, n) in offsets.items():
        fl = _BY_NAME[name]
        src = sources[fl.role]
        if name in src:
            val = np.atleast_1d(np.asarray(src[name], dtype=float)).ravel()
        elif fl.neutral is not None:  # an economic-mode input left out: its neutral value
            val = np.full(n, float(fl.neutral))
        else:
            raise ProblemError(f"{fl.role} field {name!r}: missing")
        if val.size != n:
            raise ProblemError(f"{_BY_NAME[name].role} field {name!r}: expected {n} values, got {val.size}")
        out[off:off + n] = val
    return out


def neutral_value(name, N):
    """The neutral value of an economic-mode input (a preview: N+1 copies), or None if it has none."""
    f = _BY_NAME[name]
    if f.neutral is None:
        return None
    return f.neutral if f.role != PREVIEW else [float(f.neutral)] * (N + 1)


def table_digest():
    """SHA-256 of the table (part of the problem digest the generated C records)."""
    rows = []
    for f in FIELDS:
        d = asdict(f)
        d["rules"] = [asdict(r) | {"rhs": asdict(r.rhs) if isinstance(r.rhs, (Ref, RangeOf)) else r.rhs}
                      for r in f.rules]
        rows.append(d)
    text = json.dumps(rows, sort_keys=True, separators=(",", ":"), default=list)
    return hashlib.sha256(text.encode()).hexdigest()
