"""The exported FMU as a loop component: :class:`FmuController`, loaded and stepped by FMPy.

It has the shape of :class:`pcs.bindings.controller.Controller` (``step(meas, preview) ->
StepResult``), so the HIL loop runs the FMU exactly where it runs the cffi library
(``HilConfig(fmu="pcs.fmu")``): the same inputs go in through ``fmi2SetReal``, one
``fmi2DoStep`` of one control period is one control step, and the outputs come back through
``fmi2GetReal``/``fmi2GetInteger``. The calibration is written to the FMU's parameters before
initialisation.
"""

import math
import shutil
import time

import numpy as np

from pcs.bindings.controller import StepResult, _as_float, _as_mapping, _as_vector
from pcs.codegen.fmu import variable_names
from pcs.design import fields as F
from pcs.design.problem import MpcProblem
from pcs.design.status import status_message
from pcs.errors import BuildError, ProblemError

__all__ = ["FmuController"]


class FmuController:
    """A controller FMU (``pcs export-fmu``) behind the :class:`~pcs.bindings.controller.Controller` interface.

    Parameters
    ----------
    path : path
        The ``.fmu`` file.
    problem : MpcProblem, optional
        The problem the FMU was generated from (its horizon; default the paper's).
    calib : mapping, optional
        Calibration overrides (fields of :mod:`pcs.design.fields`), checked by the table's rules.

    Raises
    ------
    ProblemError
        A calibration field breaks a rule, or the FMU rejected it at initialisation.
    BuildError
        The FMU's variables are not this project's (another generation).
    """

    def __init__(self, path, problem=None, calib=None):
        from fmpy import extract, read_model_description
        from fmpy.fmi2 import FMU2Slave

        self.problem = problem or MpcProblem()
        self.N = self.problem.N
        self.calib = dict(self.problem.calibration(), **(calib or {}))
        F.check_calibration(self.calib)
        self.backend = "fmu"
        md = read_model_description(str(path))
        self._vr = {v.name: v.valueReference for v in md.modelVariables}
        self._dir = extract(str(path))
        self._closed = True
        try:
            self._names = {}
            for role in (F.CALIBRATION, F.MEASUREMENT, F.PREVIEW, F.OUTPUT):
                for f in F.of_role(role):
                    names = variable_names(f, self.N)
                    missing = [n for n in names if n not in self._vr]
                    if missing:
                        raise BuildError(f"{path}: no FMU variable {missing[0]!r}: exported from another "
                                         f"generation of the controller; run `pcs export-fmu` again")
                    self._names[f.name] = [self._vr[n] for n in names]
            self.fmu = FMU2Slave(guid=md.guid, unzipDirectory=self._dir,
                                 modelIdentifier=md.coSimulation.modelIdentifier, instanceName="pcs")
            self.fmu.instantiate()
            self.fmu.setupExperiment(startTime=0.0)
            self.fmu.enterInitializationMode()
            reals, rvals, ints, ivals = [], [], [], []
            for f in F.of_role(F.CALIBRATION):
                v = self.calib[f.name]
                vals = list(v) if f.length != 1 else [v]
                if f.ctype == "int32_t":
                    ints += self._names[f.name]
                    ivals += [int(x) for x in vals]
                else:
                    reals += self._names[f.name]
                    rvals += [float(x) for x in vals]
            self.fmu.setReal(reals, rvals)
            self.fmu.setInteger(ints, ivals)
            try:
                self.fmu.exitInitializationMode()
            except Exception as exc:  # FMPy raises on fmi2Error: pcs_init rejected the calibration
                raise ProblemError(f"{path}: the FMU rejected the calibration at initialisation ({exc})") from None
        except BaseException:
            fmu = getattr(self, "fmu", None)
            if fmu is not None:  # instantiated: free it (FMPy then unloads the library)
                try:
                    fmu.freeInstance()
                except Exception:
                    pass
            shutil.rmtree(self._dir, ignore_errors=True)
            raise
        self._closed = False
        self._t = 0.0
        self._in_real = [(f.name, len(self._names[f.name]), f.length != 1)
                         for role in (F.MEASUREMENT, F.PREVIEW) for f in F.of_role(role)]
        self._in_vrs = [vr for role in (F.MEASUREMENT, F.PREVIEW) for f in F.of_role(role) for vr in self._names[f.name]]
        # the outputs in two calls per step (one per FMI type), then split by field
        outs = F.of_role(F.OUTPUT)
        self._out_real = [vr for f in outs if f.ctype != "int32_t" for vr in self._names[f.name]]
        self._out_int = [vr for f in outs if f.ctype == "int32_t" for vr in self._names[f.name]]
        self._out = [(f.name, len(self._names[f.name]), f.length != 1, f.ctype == "int32_t") for f in outs]

    def step(self, meas, preview):
        """One control step (one ``fmi2DoStep`` of one control period); see ``Controller.step``."""
        m = _as_mapping(meas, F.names(F.MEASUREMENT), "measurement", self.N)
        pv = _as_mapping(preview, F.names(F.PREVIEW), "preview", self.N)
        vals, problems = [], []
        for name, n, is_array in self._in_real:
            if is_array:
                arr = _as_vector(pv[name])
                if arr is None or arr.size != n:
                    problems.append(f"preview field {name!r}: expected {n} values (N_p + 1)")
                    arr = np.full(n, math.nan)
                vals += [float(x) for x in arr]
            else:
                vals.append(_as_float(m[name]))
        self.fmu.setReal(self._in_vrs, vals)
        t0 = time.perf_counter()
        self.fmu.doStep(currentCommunicationPoint=self._t, communicationStepSize=self.problem.Ts_s)
        dt = time.perf_counter() - t0
        self._t += self.problem.Ts_s
        reals, ints = iter(self.fmu.getReal(self._out_real)), iter(self.fmu.getInteger(self._out_int))
        values = {}
        for name, n, is_array, is_int in self._out:
            got = [next(ints if is_int else reals) for _ in range(n)]
            values[name] = np.array(got, dtype=float) if is_array else (int(got[0]) if is_int else float(got[0]))
        msg = status_message(values["status"])
        if problems:
            msg = f"{msg}: {'; '.join(problems)}"
        return StepResult(**values, solve_time_s=dt, message=msg)

    def inject_solver_failure(self, n_steps):
        """Not available in an FMU (the test hook is not reachable through the FMI interface)."""
        raise BuildError("FmuController: the FMU has no fault-injection hook (a test-only build option)")

    def close(self):
        """Terminate and free the FMU instance (idempotent)."""
        if not self._closed:
            self.fmu.terminate()
            self.fmu.freeInstance()
            self._closed = True
            shutil.rmtree(self._dir, ignore_errors=True)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def __del__(self):
        try:
            self.close()
        except Exception:
            pass
