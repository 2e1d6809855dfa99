"""The whole NMPC problem of the paper, eq. (MPC-PCS), as one Python object.

:class:`MpcProblem` holds what is fixed at generation (horizon, control
period, SQP and Ipopt settings), the gamma preset and the calibration
overrides.  The calibration fields themselves -- their defaults, units and
rules -- are declared once, in :mod:`pcs.design.fields`.  Everything
downstream is rendered from these two: the CasADi NLP (:mod:`pcs.design.nlp`),
the Python reference solver, the generated C (sizes, parameter layout, checks,
default calibration) and the cffi class.

Choices the paper leaves open (docs/design.md):

* **Unit of alpha.**  P_comp is in W and the DACP tracking error in kW, so
  the stage cost is ``P_comp [W] + alpha * ((P_DACP - beta*P_targ)/1000)**2``
  with ``alpha_W_kW2 = 1e5``.  At the optimum the tracking offset is about
  ``1e6 / (2 alpha COP)`` W, i.e. 2.5 W at COP = 2.
* **Move regularisation.**  The paper's cost sees the inputs only through
  the predicted DACP, so its optimum is not unique (many T_evap / W_bl paths
  give one DACP).  A small penalty on input moves makes it unique and the
  commands smooth: ``rho_dW_W * (dW_bl/dW_max)**2 +
  rho_dT_W * ((T_targ(i) - T_targ(i-1)) / (T_targ_max - T_targ_min))**2``,
  with T_targ(-1) the target applied at the previous control step.  The
  default 1 W is below one part in 1e4 of a typical stage cost (~1.2 kW).
  Weight 0 gives the paper's problem exactly.
* **Stage ranges.**  Inputs are decided for i = 0..N_p-1; the cost sums
  i = 0..N_p (as the paper); state bounds apply to the predicted states
  i = 1..N_p (the measured state at i = 0 cannot be changed).
"""

import dataclasses
import hashlib
import json
import math
from dataclasses import dataclass, field

from pcs.design import fields as F
from pcs.design.presets import load_preset
from pcs.errors import ProblemError

__all__ = ["SqpOptions", "MpcProblem", "check_calibration", "SQP_MAX_ITER"]

SQP_MAX_ITER = F.SQP_MAX_ITER
check_calibration = F.check_calibration


@dataclass(frozen=True)
class SqpOptions:
    """Generation-time settings of the fixed-iteration SQP backend.

    (The iteration cap K and the slack penalties are runtime calibration:
    ``sqp_iter``, ``soft_penalty_W``, ``soft_l2_W`` in :mod:`pcs.design.fields`.)

    Attributes
    ----------
    qp_max_iter : int
        Cap on the QP solver's active-set changes per QP.
    W_unit_kgps : float
        Air-flow violation that counts as one unit of slack, kg/s (1 degC
        for T_evap).
    step_tol : float
        The SQP stops before K iterations once the largest scaled step
        (fraction of dW_bl_max or of the target span) is below this, -.
    """

    qp_max_iter: int = 100
    W_unit_kgps: float = 0.01
    step_tol: float = 1e-4


@dataclass(frozen=True)
class MpcProblem:
    """The NMPC problem eq. (MPC-PCS): one description, validated once.

    Attributes
    ----------
    N : int
        Prediction horizon N_p, control steps (fixed at generation; paper 10).
    Ts_s : float
        Control period, s (paper 3).
    gamma_preset : str
        Name of the gamma preset (``pcs.design.presets``) of the default calibration.
    calib : dict
        Calibration overrides on top of the table's defaults (keys: the
        calibration fields of :mod:`pcs.design.fields`).
    sqp : SqpOptions
    ipopt_tol : float
        Ipopt convergence tolerance (both Ipopt backends), -.
    ipopt_max_iter : int
        Ipopt iteration cap (both Ipopt backends).
    """

    N: int = 10
    Ts_s: float = 3.0
    gamma_preset: str = "paper"
    calib: dict = field(default_factory=dict)
    sqp: SqpOptions = field(default_factory=SqpOptions)
    ipopt_tol: float = 1e-8
    ipopt_max_iter: int = 100

    def __post_init__(self):
        object.__setattr__(self, "calib", dict(self.calib))
        self.validate()

    # -- validation -------------------------------------------------------
    def validate(self):
        """Check consistency; raise :class:`ProblemError` naming the field."""
        if isinstance(self.N, bool) or not isinstance(self.N, int) or not 1 <= self.N <= 100:
            raise ProblemError(f"field 'N': horizon must be an integer in 1..100, got {self.N!r}")
        _positive("Ts_s", self.Ts_s)
        q = self.sqp
        if not isinstance(q.qp_max_iter, int) or q.qp_max_iter < 1:
            raise ProblemError(f"field 'sqp.qp_max_iter': must be a positive integer, got {q.qp_max_iter!r}")
        _positive("sqp.W_unit_kgps", q.W_unit_kgps)
        _positive("sqp.step_tol", q.step_tol)
        _positive("ipopt_tol", self.ipopt_tol)
        if not isinstance(self.ipopt_max_iter, int) or self.ipopt_max_iter < 1:
            raise ProblemError("field 'ipopt_max_iter': must be a positive integer")
        check_calibration(self.calibration())

    # -- derived sizes ----------------------------------------------------
    @property
    def nv(self):
        """Number of decision variables: (dW_bl, T_targ) per stage, 2 N."""
        return 2 * self.N

    @property
    def param_fields(self):
        """Layout of the NLP parameter vector, ((name, length), ...)."""
        return F.param_layout(self.N)

    @property
    def param_offsets(self):
        """Offsets into p by field name: ``{name: (offset, length)}``."""
        return F.param_offsets(self.N)

    @property
    def n_param(self):
        """Length of the NLP parameter vector p."""
        return F.n_param(self.N)

    @property
    def ranges(self):
        """Physical ranges of the measurement and preview fields, ``{name: (lo, hi)}``."""
        return F.ranges()

    @property
    def gamma(self):
        """gamma1..gamma7 of the calibration (tuple)."""
        return tuple(self.calibration()["gamma"])

    def calibration(self):
        """The runtime calibration: table defaults, the preset's gamma, the overrides (dict)."""
        c = F.defaults()
        c["gamma"] = list(load_preset(self.gamma_preset))
        c.update(self.calib)
        return c

    def with_calib(self, **overrides):
        """A copy with more calibration overrides (validated)."""
        return dataclasses.replace(self, calib={**self.calib, **overrides})

    def with_gamma(self, gamma):
        """A copy with other gamma (validated)."""
        return self.with_calib(gamma=[float(g) for g in gamma])

    def to_dict(self):
        """Plain-data form (JSON-able), used for the manifest and the hash."""
        d = dataclasses.asdict(self)
        d["fields_digest"] = F.table_digest()
        return d

    def digest(self):
        """SHA-256 of the problem description and the field table: the generated C records it."""
        text = json.dumps(self.to_dict(), sort_keys=True, separators=(",", ":"))
        return hashlib.sha256(text.encode()).hexdigest()


def _positive(name, v):
    if not (isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) and v > 0):
        raise ProblemError(f"field '{name}': must be finite and > 0, got {v!r}")
