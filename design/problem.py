"""The whole NMPC problem of the paper, eq. (MPC-PCS), as one Python object.

:class:`MpcProblem` holds the dimensions, the model parameters (gamma), the
bounds, the weights and the physical input ranges.  Everything downstream is
rendered from it: the CasADi NLP (:mod:`pcs.design.nlp`), the Python
reference solver, the generated C (sizes, parameter layout and default
calibration in ``pcs_mpc.h``) and the cffi class.

Choices the paper leaves open (also in README.md):

* **Unit of alpha.**  P_comp is in W and the DACP tracking error in kW, so
  the stage cost is ``P_comp [W] + alpha * ((P_DACP - beta*P_targ)/1000)**2``
  with ``alpha = 1e5 kW^-2``.  At the optimum the tracking offset is about
  ``1e6 / (2 alpha COP)`` W, i.e. 2.5 W at COP = 2.
* **Move regularisation.**  The paper's cost sees the inputs only through
  the predicted DACP, so its optimum is not unique (many T_evap / W_bl paths
  give one DACP).  A small penalty on input moves makes it unique and the
  commands smooth: ``rho_dW * (dW_bl/dW_max)**2 +
  rho_dT * ((T_targ(i) - T_targ(i-1)) / (T_targ_max - T_targ_min))**2``,
  with T_targ(-1) the target applied at the previous control step.  Both
  weights are in W (cost units) per full-scale move squared; the default
  1 W is below one part in 1e4 of a typical stage cost (~1.2 kW).  Weight 0
  gives the paper's problem exactly.
* **Stage ranges.**  Inputs are decided for i = 0..N_p-1; the cost sums
  i = 0..N_p (as the paper); state bounds apply to the predicted states
  i = 1..N_p (the measured state at i = 0 cannot be changed).
"""

import dataclasses
import hashlib
import json
import math
from dataclasses import dataclass, field

from pcs.design.model import CP_AIR
from pcs.design.presets import load_preset
from pcs.errors import ProblemError

__all__ = ["Bounds", "Weights", "InputRanges", "SqpOptions", "MpcProblem", "CALIB_FIELDS", "check_calibration"]


@dataclass(frozen=True)
class Bounds:
    """Constraint bounds of eq. (MPC-PCS), runtime calibration in the C.

    Attributes
    ----------
    T_evap_min : float
        Lower bound on predicted evaporator wall temperature, degC (paper: 0).
    W_bl_min, W_bl_max : float
        Blower air flow bounds, kg/s (paper: 0.05, 0.15).
    dW_bl_max : float
        Rate bound, |dW_bl| <= dW_bl_max per 3 s step, kg/s (paper: 0.05).
    T_targ_min, T_targ_max : float
        Evaporator target bounds, degC (paper: 2, 10).
    """

    T_evap_min: float = 0.0
    W_bl_min: float = 0.05
    W_bl_max: float = 0.15
    dW_bl_max: float = 0.05
    T_targ_min: float = 2.0
    T_targ_max: float = 10.0


@dataclass(frozen=True)
class Weights:
    """Cost weights.

    Attributes
    ----------
    alpha : float
        DACP tracking weight, 1/kW^2 (W of cost per kW^2 of error; paper 1e5).
    rho_dW : float
        Move penalty on dW_bl, W per (dW_bl/dW_bl_max)^2.
    rho_dT : float
        Move penalty on T_targ changes, W per (dT_targ/(T_targ_max-T_targ_min))^2.
    kappa_T : float
        Warm-coil incentive, W per K that a planned target sits below
        T_targ_max, per stage: ``kappa_T * (T_targ_max - T_targ(i))``.  0 (the
        default) is the paper's cost.  A positive value stands for what the
        paper's P_comp = P_DACP/COP (COP held over the horizon) cannot see:
        a colder coil lowers the COP (about 3 % of compressor power per K,
        i.e. ~30 W/K at 1 kW).  Used by the ``pcs-warm`` HIL controllers.
    """

    alpha: float = 1e5
    rho_dW: float = 1.0
    rho_dT: float = 1.0
    kappa_T: float = 0.0


@dataclass(frozen=True)
class InputRanges:
    """Physically plausible ranges of the controller's inputs.

    A measurement or preview outside these (or not finite) is rejected by
    the C step with a defined status and a safe command.

    Attributes
    ----------
    T_evap, T_cab, T_amb : (float, float)
        Temperature ranges, degC.
    W_bl : (float, float)
        Blower flow range, kg/s.
    COP : (float, float)
        Coefficient of performance range, -.
    P_targ : (float, float)
        DACP target range, W.
    beta : (float, float)
        Target scaling range, -.
    T_evap_max : (float, float)
        Range of the time-varying upper bound on T_evap, degC (its lower end
        is also checked against ``Bounds.T_evap_min``).
    """

    T_evap: tuple = (-30.0, 60.0)
    W_bl: tuple = (0.0, 0.5)
    T_cab: tuple = (-40.0, 85.0)
    T_amb: tuple = (-40.0, 60.0)
    COP: tuple = (0.2, 20.0)
    P_targ: tuple = (-2000.0, 20000.0)
    beta: tuple = (0.0, 5.0)
    T_evap_max: tuple = (-30.0, 60.0)


@dataclass(frozen=True)
class SqpOptions:
    """Settings of the fixed-iteration SQP backend.

    Attributes
    ----------
    iterations : int
        SQP iterations per control step, K (1 = real-time iteration);
        runtime calibration ``sqp_iter``.
    qp_max_iter : int
        Cap on the QP solver's active-set changes per QP (generation time).
    soft_penalty : float
        Exact (L-infinity) penalty on the state-constraint slack, W per
        unit of violation (1 degC for T_evap, ``W_unit`` for W_bl).
    soft_l2 : float
        Quadratic slack penalty, W per unit^2 (keeps the QP strictly convex).
    W_unit : float
        Air-flow violation that counts as one unit, kg/s.
    step_tol : float
        The SQP stops before K iterations once the largest scaled step
        (fraction of dW_bl_max or of the target span) is below this.
    """

    iterations: int = 4
    qp_max_iter: int = 100
    soft_penalty: float = 1e6
    soft_l2: float = 100.0
    W_unit: float = 0.01
    step_tol: float = 1e-4


def _param_fields(n):
    """Layout of the NLP parameter vector p, ((name, length), ...).

    The C fills p in this order; ``pcs_mpc.h`` carries the offsets as
    ``PCS_P_<NAME>`` macros.
    """
    return (
        ("T_evap0", 1), ("W_bl0", 1), ("T_cab", 1), ("T_amb", 1), ("COP", 1),
        ("T_targ_prev", 1),
        ("P_targ", n + 1), ("beta", n + 1), ("T_evap_max", n + 1),
        ("gamma", 7), ("c_p", 1), ("alpha", 1), ("rho_dW", 1), ("rho_dT", 1),
        ("dW_bl_max", 1), ("T_targ_span", 1), ("kappa_T", 1), ("T_targ_max", 1),
    )

#: Fields of the C calibration struct, in order (all double).
CALIB_FIELDS = (
    ("gamma", 7), ("c_p", 1), ("alpha", 1), ("rho_dW", 1), ("rho_dT", 1),
    ("T_evap_min", 1), ("W_bl_min", 1), ("W_bl_max", 1), ("dW_bl_max", 1),
    ("T_targ_min", 1), ("T_targ_max", 1),
    ("sqp_iter", 1), ("soft_penalty", 1), ("soft_l2", 1), ("kappa_T", 1),
)

#: Most SQP iterations a calibration may ask for (PCS_SQP_MAX_ITER).
SQP_MAX_ITER = 20
#: Magnitude limits of calibration fields and of gamma (PCS_CALIB_ABS_MAX, PCS_GAMMA_MAX).
CALIB_ABS_MAX = 1e9
GAMMA_MAX = 1e3


def check_calibration(calib, ranges=None):
    """Check a runtime calibration exactly as the C's ``pcs_init`` does.

    Parameters
    ----------
    calib : mapping
        Every key of :data:`CALIB_FIELDS` (gamma a sequence of 7).
    ranges : InputRanges, optional
        Physical ranges bounding the actuator bounds (default ``InputRanges()``).

    Raises
    ------
    ProblemError
        Naming the field: unknown or missing keys, wrong gamma length,
        non-finite or huge values, bounds out of order, T_targ_min <= 0 degC
        (freeze protection), non-positive weights, bad sqp_iter.
    """
    ranges = ranges or InputRanges()
    names = [n for n, _ in CALIB_FIELDS]
    unknown = sorted(set(calib) - set(names))
    if unknown:
        raise ProblemError(f"calibration field {unknown[0]!r}: unknown (fields: {', '.join(names)})")
    for name, length in CALIB_FIELDS:
        if name not in calib:
            raise ProblemError(f"calibration field {name!r}: missing")
        vals = calib[name]
        vals = list(vals) if length > 1 else [vals]
        if len(vals) != length:
            raise ProblemError(f"calibration field {name!r}: expected {length} values, got {len(vals)}")
        for v in vals:
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or abs(v) > CALIB_ABS_MAX:
                raise ProblemError(f"calibration field {name!r}: {v!r} is not a finite number of magnitude <= {CALIB_ABS_MAX:g}")
    if any(abs(g) > GAMMA_MAX for g in calib["gamma"]):
        raise ProblemError(f"calibration field 'gamma': |gamma| must be <= {GAMMA_MAX:g}")
    c = calib
    rules = (
        ("c_p", c["c_p"] > 0, "must be > 0"),
        ("alpha", c["alpha"] > 0, "must be > 0"),
        ("rho_dW", c["rho_dW"] >= 0, "must be >= 0"),
        ("rho_dT", c["rho_dT"] >= 0, "must be >= 0"),
        ("W_bl_min", 0 <= c["W_bl_min"] <= c["W_bl_max"], "must satisfy 0 <= W_bl_min <= W_bl_max"),
        ("W_bl_max", c["W_bl_max"] <= ranges.W_bl[1], f"must be <= {ranges.W_bl[1]} kg/s"),
        ("dW_bl_max", 0 < c["dW_bl_max"] <= ranges.W_bl[1], f"must be in (0, {ranges.W_bl[1]}] kg/s"),
        ("T_targ_min", c["T_targ_min"] > 0, "must be > 0 degC (freeze protection)"),
        ("T_targ_min", c["T_targ_min"] < c["T_targ_max"], f"must be < T_targ_max = {c['T_targ_max']!r}"),
        ("T_targ_max", c["T_targ_max"] <= ranges.T_evap[1], f"must be <= {ranges.T_evap[1]} degC"),
        ("sqp_iter", 1 <= c["sqp_iter"] <= SQP_MAX_ITER and float(c["sqp_iter"]).is_integer(),
         f"must be an integer in 1..{SQP_MAX_ITER}"),
        ("soft_penalty", c["soft_penalty"] > 0, "must be > 0"),
        ("soft_l2", c["soft_l2"] > 0, "must be > 0"),
        ("kappa_T", c["kappa_T"] >= 0, "must be >= 0"),
    )
    for name, ok, why in rules:
        if not ok:
            raise ProblemError(f"calibration field {name!r} = {c[name]!r}: {why}")


@dataclass(frozen=True)
class MpcProblem:
    """The NMPC problem eq. (MPC-PCS): one description, validated once.

    Attributes
    ----------
    N : int
        Prediction horizon N_p, steps (fixed at generation; paper 10).
    Ts : float
        Control period, s (paper 3).
    gamma_preset : str
        Name of the gamma preset that gives the default calibration.
    gamma : tuple of 7 float
        Model parameters gamma1..gamma7 (default: the preset's).
    c_p : float
        Specific heat of air, J/(kg K).
    bounds : Bounds
    weights : Weights
    ranges : InputRanges
    sqp : SqpOptions
    ipopt_tol : float
        Ipopt convergence tolerance (both Ipopt backends).
    ipopt_max_iter : int
        Ipopt iteration cap (both Ipopt backends).
    """

    N: int = 10
    Ts: float = 3.0
    gamma_preset: str = "paper"
    gamma: tuple = None
    c_p: float = CP_AIR
    bounds: Bounds = field(default_factory=Bounds)
    weights: Weights = field(default_factory=Weights)
    ranges: InputRanges = field(default_factory=InputRanges)
    sqp: SqpOptions = field(default_factory=SqpOptions)
    ipopt_tol: float = 1e-8
    ipopt_max_iter: int = 100

    def __post_init__(self):
        if self.gamma is None:
            object.__setattr__(self, "gamma", tuple(load_preset(self.gamma_preset)))
        else:
            object.__setattr__(self, "gamma", tuple(float(g) for g in self.gamma))
        self.validate()

    # -- validation -------------------------------------------------------
    def validate(self):
        """Check consistency; raise :class:`ProblemError` naming the field."""
        if not isinstance(self.N, int) or not 1 <= self.N <= 100:
            raise ProblemError(f"field 'N': horizon must be an integer in 1..100, got {self.N!r}")
        _positive("Ts", self.Ts)
        _positive("c_p", self.c_p)
        if len(self.gamma) != 7 or not all(math.isfinite(g) for g in self.gamma):
            raise ProblemError(f"field 'gamma': need 7 finite numbers, got {self.gamma!r}")
        b = self.bounds
        for name in ("T_evap_min", "W_bl_min", "W_bl_max", "dW_bl_max", "T_targ_min", "T_targ_max"):
            if not math.isfinite(getattr(b, name)):
                raise ProblemError(f"field 'bounds.{name}': not finite")
        _ordered("bounds.W_bl_min", b.W_bl_min, "bounds.W_bl_max", b.W_bl_max)
        _ordered("bounds.T_targ_min", b.T_targ_min, "bounds.T_targ_max", b.T_targ_max)
        _positive("bounds.dW_bl_max", b.dW_bl_max)
        if b.W_bl_min < 0:
            raise ProblemError(f"field 'bounds.W_bl_min': negative air flow {b.W_bl_min}")
        w = self.weights
        _positive("weights.alpha", w.alpha)
        for name in ("rho_dW", "rho_dT", "kappa_T"):
            v = getattr(w, name)
            if not (math.isfinite(v) and v >= 0):
                raise ProblemError(f"field 'weights.{name}': must be finite and >= 0, got {v}")
        for f in dataclasses.fields(self.ranges):
            lo, hi = getattr(self.ranges, f.name)
            _ordered(f"ranges.{f.name}[0]", lo, f"ranges.{f.name}[1]", hi)
        q = self.sqp
        if not isinstance(q.iterations, int) or not 1 <= q.iterations <= SQP_MAX_ITER:
            raise ProblemError(f"field 'sqp.iterations': must be an integer in 1..{SQP_MAX_ITER}, got {q.iterations!r}")
        if not isinstance(q.qp_max_iter, int) or q.qp_max_iter < 1:
            raise ProblemError(f"field 'sqp.qp_max_iter': must be a positive integer, got {q.qp_max_iter!r}")
        _positive("sqp.soft_penalty", q.soft_penalty)
        _positive("sqp.soft_l2", q.soft_l2)
        _positive("sqp.W_unit", q.W_unit)
        _positive("sqp.step_tol", q.step_tol)
        _positive("ipopt_tol", self.ipopt_tol)
        check_calibration(self.calibration(), self.ranges)
        if not isinstance(self.ipopt_max_iter, int) or self.ipopt_max_iter < 1:
            raise ProblemError(f"field 'ipopt_max_iter': must be a positive integer")

    # -- derived sizes ----------------------------------------------------
    @property
    def nv(self):
        """Number of decision variables: (dW_bl, T_targ) per stage, 2 N."""
        return 2 * self.N

    @property
    def param_fields(self):
        """Layout of the NLP parameter vector, ((name, length), ...)."""
        return _param_fields(self.N)

    @property
    def param_offsets(self):
        """Offsets into p by field name."""
        off, out = 0, {}
        for name, n in self.param_fields:
            out[name] = (off, n)
            off += n
        return out

    @property
    def n_param(self):
        """Length of the NLP parameter vector p."""
        return sum(n for _, n in self.param_fields)

    def calibration(self):
        """Return the default runtime calibration as a dict (C struct order)."""
        b, w = self.bounds, self.weights
        values = {
            "gamma": list(self.gamma), "c_p": self.c_p, "alpha": w.alpha,
            "rho_dW": w.rho_dW, "rho_dT": w.rho_dT,
        }
        for name in ("T_evap_min", "W_bl_min", "W_bl_max", "dW_bl_max", "T_targ_min", "T_targ_max"):
            values[name] = getattr(b, name)
        values["sqp_iter"] = float(self.sqp.iterations)
        values["soft_penalty"] = self.sqp.soft_penalty
        values["soft_l2"] = self.sqp.soft_l2
        values["kappa_T"] = w.kappa_T
        return values

    def with_gamma(self, gamma):
        """Return a copy with other gamma (validated)."""
        return dataclasses.replace(self, gamma=tuple(gamma))

    def to_dict(self):
        """Plain-data form (JSON-able), used for the manifest and the hash."""
        return dataclasses.asdict(self)

    def digest(self):
        """SHA-256 of the problem description: the generated C records it."""
        text = json.dumps(self.to_dict(), sort_keys=True, separators=(",", ":"))
        return hashlib.sha256(text.encode()).hexdigest()


def _positive(name, v):
    if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
        raise ProblemError(f"field '{name}': must be finite and > 0, got {v!r}")


def _ordered(name_lo, lo, name_hi, hi):
    if not (math.isfinite(lo) and math.isfinite(hi)) or lo > hi:
        raise ProblemError(f"fields '{name_lo}' = {lo} and '{name_hi}' = {hi}: lower bound above upper")
