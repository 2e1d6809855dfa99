"""The field table (design/fields.py): one declaration per field, rendered into C and Python.

* the table is consistent and its defaults pass its own rules;
* the C rendering (``pcs_check_calibration``) and the Python one
  (``check_calibration``) accept and reject the same calibrations and name
  the same field;
* a new calibration field is two edits -- its row in the table and the place
  that uses it -- proven on a temporary copy of the project: generated,
  built, checked and used end to end without touching anything else.
"""

import math
import os
import re
import shutil
import subprocess
import sys

import numpy as np
import pytest

from pcs.design import fields as F
from pcs.design.problem import MpcProblem
from pcs.errors import ProblemError
from pcs.paths import c_generated_dir, project_root


def test_table_is_consistent():
    names = [f.name for f in F.FIELDS]
    assert len(names) == len(set(names))
    F.check_calibration(F.defaults())
    for f in F.of_role(F.MEASUREMENT) + F.of_role(F.PREVIEW):
        assert f.range is not None and f.range[0] < f.range[1], f.name
    for f in F.of_role(F.CALIBRATION):
        assert f.range is None and f.default is not None, f.name
    layout = dict(F.param_layout(10))
    assert layout["P_targ_W"] == 11 and layout["gamma"] == 7 and "sqp_iter" not in layout
    assert F.n_param(10) == sum(layout.values())


def test_unit_suffix_convention():
    """A field with a unit ends in it (the naming convention of the whole project)."""
    suffix = {"degC": "_C", "kg/s": "_kgps", "W": "_W", "K": "_K", "W/K": "_W_K", "J/(kg K)": "_J_kgK",
              "W/kW^2": "_W_kW2"}
    for f in F.FIELDS:
        if f.unit in suffix:
            assert f.name.endswith(suffix[f.unit]), f.name
        elif f.unit == "-":
            assert not re.search(r"_(C|K|W|kgps)$", f.name), f.name


def test_python_check_names_the_rule():
    c = F.defaults()
    with pytest.raises(ProblemError, match=r"'T_targ_min_C' = 0.0: must be > 0 \(freeze protection\)"):
        F.check_calibration(dict(c, T_targ_min_C=0.0))
    with pytest.raises(ProblemError, match=r"'W_bl_min_kgps' = 0.2: must be <= W_bl_max_kgps = 0.15"):
        F.check_calibration(dict(c, W_bl_min_kgps=0.2))
    with pytest.raises(ProblemError, match=r"'W_bl_max_kgps' = 0.6: must be <= 0.5 kg/s"):
        F.check_calibration(dict(c, W_bl_max_kgps=0.6))
    with pytest.raises(ProblemError, match="'sqp_iter' = 2.5: must be a whole number"):
        F.check_calibration(dict(c, sqp_iter=2.5))


def _python_verdict(calib):
    try:
        F.check_calibration(calib)
    except ProblemError as exc:
        return re.match(r"calibration field '(\w+)'", str(exc)).group(1)
    return None


def test_c_and_python_renderings_agree(built_lib):
    """500 random calibrations (one to three fields perturbed, boundary and special values)."""
    from pcs.bindings.controller import fill_calibration, library_path, load_ffi

    ffi = load_ffi()
    lib = ffi.dlopen(str(library_path("sqp")))
    c_calib = ffi.new("pcs_calibration *")
    rng = np.random.default_rng(3)
    cal = F.of_role(F.CALIBRATION)
    specials = [0.0, -0.0, 1.0, -1.0, 0.5, 1e-9, 2.0, 10.0, 60.0, 1e3, 1e9, 2e9, math.nan, math.inf, -math.inf]
    int_specials = [0, -1, 1, 2, 5, 20, 21, 1000, 1001, 100000, 100001, 2**31 - 1, -2**31]
    verdicts = set()
    for _ in range(500):
        calib = F.defaults()
        for f in rng.choice(cal, size=rng.integers(1, 4), replace=False):
            if f.ctype == "int32_t":  # whole numbers only (the C field cannot hold others): the rules' edges
                pick = lambda: int(rng.choice(int_specials))  # noqa: E731
            else:
                pick = (lambda: float(rng.choice(specials)) if rng.random() < 0.5
                        else float(f.default if f.length == 1 else f.default[0]) * float(rng.uniform(-2.0, 3.0)))
            calib[f.name] = [pick() for _ in range(F.length(f, 10))] if f.length != 1 else pick()
        fill_calibration(c_calib, calib)
        idx = lib.pcs_check_calibration(c_calib)
        c_name = None if idx < 0 else ffi.string(lib.pcs_calibration_field_name(idx)).decode()
        py_name = _python_verdict(calib)
        assert c_name == py_name, (calib, c_name, py_name)
        verdicts.add(py_name)
    assert None in verdicts and len(verdicts) >= 8  # both accepts and rejects of many fields were exercised


_NEW_ROW = ('    _cal("dT_amb_K", "K", 0.0, "bias added to the measured ambient temperature in the model",\n'
            '         Rule(">=", -20.0), Rule("<=", 20.0)),\n')
_USE_OLD = 'model.simulate(gamma, q["T_evap_C"], q["W_bl_kgps"], dw, tt, q["T_amb_C"])'
_USE_NEW = 'model.simulate(gamma, q["T_evap_C"], q["W_bl_kgps"], dw, tt, q["T_amb_C"] + q["dT_amb_K"])'

_SCRIPT = r'''
import subprocess, sys
import pcs
from pathlib import Path
root = Path(sys.argv[1])
assert Path(pcs.__file__).resolve().is_relative_to(root), pcs.__file__  # the copy, not the project
from pcs.design import fields as F
from pcs.design.problem import MpcProblem
from pcs.design.reference import ReferenceSolver
from pcs.codegen.export import generate
from pcs.errors import ProblemError
assert F.field("dT_amb_K").unit == "K"
out = generate(MpcProblem())
assert "pcs_real dT_amb_K; /* bias added to the measured ambient temperature in the model [K] */" in \
    (out / "include" / "pcs_config.h").read_text()
build = root / "build" / "c_generated"
for cmd in (["cmake", "-S", str(out), "-B", str(build), "-DPCS_BUILD_IPOPT=OFF", "-DPCS_FLOAT=OFF"],
            ["cmake", "--build", str(build), "--target", "pcs_sqp", "-j", "2"]):
    subprocess.run(cmd, check=True, capture_output=True)
from pcs.bindings import Controller
M = {"T_evap_C": 5.0, "W_bl_kgps": 0.1, "T_cab_C": 30.0, "T_amb_C": 35.0, "COP": 2.0}
P = {"P_targ_W": [2000.0] * 11, "beta": [1.0] * 11, "T_evap_max_C": [10.0] * 11}
a, b = Controller("sqp"), Controller("sqp", calib={"dT_amb_K": 5.0})
ra, rb = a.step(M, P), b.step(M, P)
assert ra.status == 0 and rb.status == 0
shift = abs(ra.T_evap_targ_plan_C - rb.T_evap_targ_plan_C).max() + abs(ra.dW_plan_kgps - rb.dW_plan_kgps).max()
assert shift > 1e-3, shift  # the new calibration reaches the C optimiser
ref = ReferenceSolver(MpcProblem(calib={"dT_amb_K": 5.0})).solve(M, P)
assert abs(ref["cost_W"] - rb.cost_W) <= 1e-4 * abs(ref["cost_W"])  # ... and the Python reference, alike
c = b.ffi.new("pcs_calibration *")
b.lib.pcs_default_calibration(c)
c.dT_amb_K = 50.0
assert b.ffi.string(b.lib.pcs_calibration_field_name(b.lib.pcs_check_calibration(c))).decode() == "dT_amb_K"
try:
    Controller("sqp", calib={"dT_amb_K": 50.0})
    raise SystemExit("the Python check accepted dT_amb_K = 50")
except ProblemError as exc:
    assert "calibration field 'dT_amb_K' = 50.0: must be <= 20" in str(exc), exc
print("new field: ok")
'''


def test_a_new_calibration_field_is_two_edits(tmp_path):
    """Edit 1: the field's row in design/fields.py; edit 2: its use in design/nlp.py.  Nothing else."""
    root = project_root()
    pkg = tmp_path / "pkg" / "pcs"
    skip = shutil.ignore_patterns("__pycache__", "*.pyc")
    shutil.copytree(root / "pcs", pkg, ignore=skip)
    for sub in ("design", "codegen", "bindings"):
        shutil.copytree(root / sub, pkg / sub, ignore=skip)
    fields_py, nlp_py = pkg / "design" / "fields.py", pkg / "design" / "nlp.py"
    anchor = "    # -- measurements (pcs_measurement)"
    text = fields_py.read_text()
    assert text.count(anchor) == 1
    fields_py.write_text(text.replace(anchor, _NEW_ROW + anchor))       # edit 1
    text = nlp_py.read_text()
    assert text.count(_USE_OLD) == 1
    nlp_py.write_text(text.replace(_USE_OLD, _USE_NEW))                 # edit 2
    env = dict(os.environ, PYTHONPATH=str(tmp_path / "pkg"), PCS_ROOT=str(tmp_path),
               PCS_BUILD_DIR=str(tmp_path / "build"))
    proc = subprocess.run([sys.executable, "-c", _SCRIPT, str(tmp_path)], env=env, cwd=tmp_path, capture_output=True,
                          text=True, timeout=600)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    assert "new field: ok" in proc.stdout
    assert not (c_generated_dir() / "include" / "pcs_config.h").read_text().count("dT_amb_K")  # the project untouched
