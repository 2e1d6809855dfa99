"""Record a closed loop's controller inputs for the C replay driver, and
count instructions per control step under valgrind's callgrind.

The recording is the simplified-model closed loop (``pcs.eval.simple_loop``) run
with a reference controller; the file holds, per control step, the
measurement, the previews and the reference's command and predicted DACP,
so ``pcs_replay_<backend>`` can replay the same inputs through any compiled
backend and check it against the reference (``c_generated``'s golden test
data is written the same way).
"""

import re
import shutil
import subprocess
import tempfile
from pathlib import Path

import numpy as np

from pcs.bindings.controller import api_symbol, library_path
from pcs.design import fields as F
from pcs.errors import BuildError
from pcs.paths import build_dir
from pcs.eval.simple_loop import Scenario, run_simple_loop

__all__ = ["replay_inputs", "record_loop", "record_eco", "calibration_values", "calibration_from_values", "write_replay", "REPLAY_MODES", "callgrind_per_step", "replay_iterations", "replay_times_ns", "static_footprint", "MCU_HZ"]

#: Clock of the single-issue MCU core used for the time estimate, Hz.
MCU_HZ = 300e6


def replay_inputs(meas, preview, N):
    """One step's inputs in the order ``pcs_replay.c`` reads them: the measurement (a mapping or an object
    with the fields as attributes), then each preview's stages; fields not given (the economic mode's) take
    their neutral values."""
    get = meas.get if hasattr(meas, "get") else (lambda name, default: getattr(meas, name, default))
    m = [get(name, F.neutral_value(name, N)) for name in F.names(F.MEASUREMENT)]
    pv = [x for name in F.names(F.PREVIEW) for x in (preview[name] if name in preview else F.neutral_value(name, N))]
    return m + pv


class _Recorder:
    """Wraps a controller and records what it is fed and what it returns."""

    def __init__(self, inner):
        self.inner = inner
        self.N = inner.N
        self.problem = inner.problem
        self.rows = []

    def step(self, meas, preview):
        res = self.inner.step(meas, preview)
        self.rows.append((replay_inputs(meas, preview, self.N),
                          (res.dW_bl_kgps, res.T_evap_targ_C, float(res.DACP_pred_W[1]))))
        return res


def record_loop(controller, n_steps=240, scenario=None):
    """Run the simplified-model loop, return [(inputs, expected)] per step.

    The first row is ``("#calfull", calibration)``: the replay re-initialises
    the C controller with the recorded controller's whole calibration, so it
    replays that controller.  ``scenario``: default :class:`Scenario` stretched
    over ``n_steps``.
    """
    rec = _Recorder(controller)
    rec.rows.append(("#calfull", tuple(calibration_values(controller.calib))))
    scenario = scenario or Scenario.for_steps(n_steps)
    run_simple_loop(rec, controller.calib["gamma"], scenario, n_steps=n_steps)
    return rec.rows


def calibration_values(calib):
    """A calibration flattened in ``pcs_calibration``'s order (the replay's ``#calfull`` line)."""
    out = []
    for f in F.of_role(F.CALIBRATION):
        v = calib[f.name]
        out += [float(x) for x in v] if f.length != 1 else [float(v)]
    return out


def calibration_from_values(values, like):
    """The inverse of :func:`calibration_values`: a ``#calfull`` line back to fields, each vector field as
    long as in ``like`` (a calibration of the same problem)."""
    out, off = {}, 0
    for f in F.of_role(F.CALIBRATION):
        k = len(like[f.name]) if f.length != 1 else 1
        out[f.name] = list(values[off:off + k]) if f.length != 1 else values[off]
        off += k
    return out


def record_eco(cycle="sc03", duration_s=None, backend="sqp"):
    """pcs-eco's closed loop on the plant (HIL), as replay rows: ``("#calfull", calibration)`` first.

    The inputs are those its adapter gave the controller each step (measurement, its estimator's
    fields, previews), read back from the control log; the expected commands are the logged ones.
    """
    from pcs.hil.loop import HilConfig, run_hil
    from pcs.plant.cycles import load_cycle

    cfg = HilConfig(backend=backend, duration_s=duration_s)
    r = run_hil(load_cycle(cycle), ["benchmark", "pcs-eco"], cfg)
    c = {k: np.asarray(v) for k, v in r["runs"]["pcs-eco"]["ctrl"].items()}  # one mapping per signal, not per step
    rows = [("#calfull", tuple(calibration_values(cfg.calibration(eco=True))))]
    for k in range(len(c["t_s"])):
        m = [float(c[n][k]) for n in F.names(F.MEASUREMENT)]
        pv = [float(x) for n in F.names(F.PREVIEW) for x in c[n][k]]
        rows.append((m + pv, (float(c["dW_bl_kgps"][k]), float(c["T_evap_targ_C"][k]), float(c["DACP_pred_W"][k][1]))))
    return rows


def write_replay(rows, path, with_expected=True):
    """Write a replay file (see ``tests/c/pcs_replay.c`` for the format)."""
    with open(path, "w") as fh:
        fh.write("# pcs replay: " + " ".join(F.names(F.MEASUREMENT)) + " "
                 + " ".join(f"{n}[N+1]" for n in F.names(F.PREVIEW)) + " [dW_bl T_evap_targ DACP_pred1]\n")
        for inputs, expected in rows:
            if inputs in ("#calib", "#calfull"):
                fh.write(inputs + " " + " ".join(repr(float(g)) for g in expected) + "\n")
                continue
            vals = list(inputs) + (list(expected) if with_expected else [])
            fh.write(" ".join(repr(float(v)) for v in vals) + "\n")


def _replay_exe(backend):
    exe = build_dir() / "tests" / "c" / f"pcs_{backend.replace('-', '_')}_replay"
    if not exe.exists():
        raise BuildError(f"{exe} not found: run `pcs build`")
    return exe


#: Replay modes of ``pcs_replay.c``: pcs_step; pcs_prepare then pcs_feedback; pcs_warm_up first, then pcs_step.
REPLAY_MODES = ("step", "split", "warm")


def _driver_args(sqp_iter, mode):
    if mode not in REPLAY_MODES:
        raise ValueError(f"replay mode {mode!r}: choose one of {', '.join(REPLAY_MODES)}")
    return [str(float(sqp_iter)) if sqp_iter is not None else "-", mode]


def callgrind_per_step(backend, replay_file, sqp_iter=None, mode="step", phase=None):
    """Instructions executed inside one API call for every replayed step.

    Runs the replay driver under ``valgrind --tool=callgrind`` collecting
    only inside the call and dumping after each one.  Instruction counts do
    not depend on machine load.

    Parameters
    ----------
    mode : {"step", "split", "warm"}
        How the driver runs each step (``tests/c/pcs_replay.c``).
    phase : {"prepare", "feedback"}, optional
        With ``mode="split"``, the call counted (default ``"feedback"``); otherwise ``pcs_step``.

    Returns
    -------
    numpy.ndarray of int
        Instructions per control step.
    """
    if shutil.which("valgrind") is None:
        raise BuildError("valgrind not found (Debian package 'valgrind')")
    if mode == "split":
        phase = phase or "feedback"
        if phase not in ("prepare", "feedback"):
            raise ValueError(f"phase {phase!r}: choose prepare or feedback")
        call = f"pcs_{phase}"
    else:
        call = "pcs_step"
    exe = _replay_exe(backend)
    with tempfile.TemporaryDirectory(prefix="pcs-cg-") as tmp:
        out = Path(tmp) / "cg.out"
        step = api_symbol(call, backend)
        cmd = ["valgrind", "--tool=callgrind", f"--callgrind-out-file={out}", f"--toggle-collect={step}",
               f"--dump-after={step}", "--dump-instr=no", "--compress-strings=no", str(exe), str(replay_file)]
        cmd += _driver_args(sqp_iter, mode)
        proc = subprocess.run(cmd, capture_output=True, text=True)
        if proc.returncode not in (0, 1):
            raise BuildError(f"callgrind failed: {proc.stderr[-2000:]}")
        counts = []
        for f in sorted(Path(tmp).glob("cg.out.*"), key=lambda p: int(p.name.rsplit(".", 1)[1])):
            m = re.search(r"^(?:summary|totals):\s+(\d+)", f.read_text(), re.M)
            if m:
                counts.append(int(m.group(1)))
    return np.asarray(counts, dtype=np.int64)


def _replay_rows(backend, replay_file, sqp_iter=None, mode="step"):
    """One run of the replay driver: its output rows, split (``k status iterations qp_changes dW T_targ
    DACP1 ns``, tests/c/pcs_replay.c)."""
    exe = _replay_exe(backend)
    cmd = [str(exe), str(replay_file)] + _driver_args(sqp_iter, mode)
    proc = subprocess.run(cmd, capture_output=True, text=True)
    if proc.returncode not in (0, 1):
        raise BuildError(f"{exe} failed: {proc.stderr[-2000:]}")
    return [line.split() for line in proc.stdout.splitlines()]


def replay_iterations(backend, replay_file, sqp_iter=None, mode="step"):
    """SQP iterations and QP active-set changes of every replayed step (the driver's own counters).

    Returns
    -------
    (numpy.ndarray, numpy.ndarray) of int
    """
    rows = _replay_rows(backend, replay_file, sqp_iter, mode)
    return (np.asarray([int(r[2]) for r in rows], dtype=np.int64), np.asarray([int(r[3]) for r in rows], dtype=np.int64))


def replay_times_ns(backend, replay_file, repeats=5, sqp_iter=None, mode="step"):
    """Wall time of ``pcs_step`` (``mode="split"``: of ``pcs_feedback``) per replayed step, measured in C.

    The replay driver times each call with ``CLOCK_MONOTONIC``; it is run
    ``repeats`` times and the per-step minimum is kept, which removes the
    interference of other processes on a shared machine (it estimates the
    execution time, not the scheduling jitter).

    Returns
    -------
    (numpy.ndarray, numpy.ndarray)
        Per step: minimum over repeats, and the raw times of the first run, ns.
    """
    runs = [[int(r[7]) for r in _replay_rows(backend, replay_file, sqp_iter, mode)] for _ in range(repeats)]
    arr = np.asarray(runs, dtype=np.int64)
    return arr.min(axis=0), arr[0]


def static_footprint(backend):
    """``size`` of the controller library: .text, .data, .bss in bytes."""
    lib = library_path(backend)
    proc = subprocess.run(["size", "-A", str(lib)], capture_output=True, text=True, check=True)
    sizes = {}
    for line in proc.stdout.splitlines():
        parts = line.split()
        if len(parts) >= 2 and parts[0] in (".text", ".data", ".bss", ".rodata"):
            sizes[parts[0].lstrip(".")] = int(parts[1])
    return sizes
