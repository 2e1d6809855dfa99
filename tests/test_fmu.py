"""The controller FMU (pcs.codegen.fmu, `pcs export-fmu`, pcs.bindings.fmu): FMPy's validation, the
variables against the field table, FMPy co-simulation against the cffi Controller on the recorded SC03 HIL
inputs (identical commands), and a closed loop of the FMU with the plant that reproduces pcs-const's energies."""

import shutil
import subprocess

import numpy as np
import pytest

from pcs.codegen.a2l import calibration_limits
from pcs.design import fields as F

fmpy = pytest.importorskip("fmpy")
from fmpy import read_model_description  # noqa: E402
from fmpy.validation import validate_fmu  # noqa: E402

N = 10


@pytest.fixture(scope="module")
def fmus(built_lib, tmp_path_factory):
    from pcs.cli import main

    d = tmp_path_factory.mktemp("fmu")
    out = {}
    for backend in ("sqp", "sqp-float"):
        path = d / f"pcs-{backend}.fmu"
        assert main(["export-fmu", str(path), "--backend", backend]) == 0
        out[backend] = path
    return out


@pytest.fixture(scope="module")
def recorded():
    """pcs-const on SC03 (HIL, sqp): the inputs its adapter gave the cffi Controller, and its commands."""
    from pcs.hil.loop import HilConfig, run_hil
    from pcs.plant.cycles import load_cycle

    cfg = HilConfig()
    r = run_hil(load_cycle("sc03"), ["benchmark", "pcs-const"], cfg)
    return cfg, r


def test_fmpy_validates_the_fmu_and_export_is_deterministic(fmus, tmp_path):
    from pcs.cli import main

    for backend, path in fmus.items():
        assert validate_fmu(str(path)) == [], backend
        md = read_model_description(str(path), validate=True)
        assert md.fmiVersion == "2.0" and md.coSimulation.modelIdentifier == "pcs_fmu"
        assert md.defaultExperiment.stepSize == "3"
    again = tmp_path / "again.fmu"
    assert main(["export-fmu", str(again)]) == 0
    assert again.read_bytes() == fmus["sqp"].read_bytes()
    assert main(["export-fmu", str(again)]) == 2  # exists: refused without --force
    assert main(["export-fmu", str(again), "--force"]) == 0


def test_variables_are_the_field_table(fmus):
    md = read_model_description(str(fmus["sqp"]))
    by = {v.name: v for v in md.modelVariables}
    defaults = F.defaults()
    n_par = n_in = n_out = 0
    for f in F.FIELDS:
        if f.role not in (F.CALIBRATION, F.MEASUREMENT, F.PREVIEW, F.OUTPUT):
            continue
        names = [f.name] if f.length == 1 else [f"{f.name}[{i}]" for i in range(F.length(f, N))]
        for i, name in enumerate(names):
            v = by[name]
            assert v.type == ("Integer" if f.ctype == "int32_t" else "Real"), name
            if f.role == F.CALIBRATION:
                n_par += 1
                assert v.causality == "parameter" and v.variability == "tunable"
                d = defaults[f.name] if f.length == 1 else defaults[f.name][i]
                assert float(v.start) == float(d)
                assert (float(v.min), float(v.max)) == calibration_limits(f)
            elif f.role == F.OUTPUT:
                n_out += 1
                assert v.causality == "output" and v.variability == "discrete"
            else:
                n_in += 1
                assert v.causality == "input" and (float(v.min), float(v.max)) == f.range
            if f.unit not in ("-",) and "," not in f.unit and v.type == "Real":
                assert v.unit == f.unit, name
    assert len(md.modelVariables) == n_par + n_in + n_out
    assert len(md.outputs) == n_out


def _replay_through_fmu(fmu_path, calib, ctrl_log):
    """The logged controller inputs through the FMU (the economic mode's inputs, not logged for the paper's
    controllers, take their neutral values as in the cffi bindings)."""
    from pcs.bindings.fmu import FmuController

    cmds = []
    with FmuController(fmu_path, calib=calib) as fc:
        for k in range(len(ctrl_log["t_s"])):
            m = {n: float(ctrl_log[n][k]) for n in F.names(F.MEASUREMENT) if n in ctrl_log}
            pv = {n: np.asarray(ctrl_log[n][k], dtype=float) for n in F.names(F.PREVIEW) if n in ctrl_log}
            r = fc.step(m, pv)
            cmds.append((r.dW_bl_kgps, r.T_evap_targ_C, r.status, r.fallback))
    return np.array(cmds)


def test_fmu_cosimulation_gives_the_cffi_controllers_commands_on_recorded_inputs(fmus, recorded):
    cfg, r = recorded
    log = r["runs"]["pcs-const"]["ctrl"]
    got = _replay_through_fmu(fmus["sqp"], cfg.calibration(), log)
    assert len(got) == len(log["t_s"]) >= 200
    assert np.max(np.abs(got[:, 0] - np.asarray(log["dW_bl_kgps"]))) <= 1e-12
    assert np.max(np.abs(got[:, 1] - np.asarray(log["T_evap_targ_C"]))) <= 1e-12
    assert np.array_equal(got[:, 2], np.asarray(log["status"], dtype=float))


def test_fmu_in_closed_loop_with_the_plant_reproduces_pcs_const(fmus, recorded):
    from dataclasses import replace

    from pcs.hil.loop import run_hil

    cfg, r = recorded
    f = run_hil(r["cycle"], ["benchmark", "pcs-const"], replace(cfg, fmu=str(fmus["sqp"])))
    for key in ("E_tot_kJ", "E_all_kJ", "E_comp_kJ", "E_DACE_kJ"):
        a, b = r["runs"]["pcs-const"]["totals"][key], f["runs"]["pcs-const"]["totals"][key]
        assert abs(a - b) <= 1e-9 * abs(a), key


def test_float_fmu_matches_the_float_library(built_lib, fmus, recorded):
    from pcs.bindings.controller import Controller

    cfg, r = recorded
    log = {k: v[:40] for k, v in r["runs"]["pcs-const"]["ctrl"].items()}
    got = _replay_through_fmu(fmus["sqp-float"], cfg.calibration(), log)
    with Controller("sqp-float", calib=cfg.calibration()) as c:
        want = []
        for k in range(40):
            res = c.step({n: float(log[n][k]) for n in F.names(F.MEASUREMENT) if n in log},
                         {n: np.asarray(log[n][k], dtype=float) for n in F.names(F.PREVIEW) if n in log})
            want.append((res.dW_bl_kgps, res.T_evap_targ_C))
    assert np.max(np.abs(got[:, :2] - np.array(want))) <= 1e-12


def test_tuning_guid_and_instances(fmus, tmp_path):
    from fmpy import extract
    from fmpy.fmi2 import FMU2Slave

    md = read_model_description(str(fmus["sqp"]))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    d = extract(str(fmus["sqp"]), unzipdir=str(tmp_path / "x"))
    try:
        with pytest.raises(Exception):  # another GUID: fmi2Instantiate refuses
            FMU2Slave(guid="{0}", unzipDirectory=d, modelIdentifier="pcs_fmu", instanceName="bad").instantiate()
        a = FMU2Slave(guid=md.guid, unzipDirectory=d, modelIdentifier="pcs_fmu", instanceName="a")
        b = FMU2Slave(guid=md.guid, unzipDirectory=d, modelIdentifier="pcs_fmu", instanceName="b")
        for s in (a, b):
            s.instantiate()
            s.setupExperiment(startTime=0.0)
            s.enterInitializationMode()
        b.setReal([vr["T_targ_max_C"]], [8.0])  # two instances, two calibrations
        for s in (a, b):
            s.exitInitializationMode()
            assert s.getInteger([vr["status"], vr["fallback"]]) == [6, 3]  # hold before the first sample
            s.setReal([vr["T_evap_C"], vr["W_bl_kgps"], vr["T_cab_C"], vr["T_amb_C"], vr["COP"]],
                      [9.5, 0.1, 30.0, 35.0, 2.0])
            for i in range(N + 1):
                s.setReal([vr[f"P_targ_W[{i}]"], vr[f"beta[{i}]"], vr[f"T_evap_max_C[{i}]"]], [500.0, 1.0, 12.0])
            s.doStep(currentCommunicationPoint=0.0, communicationStepSize=3.0)
        assert a.getReal([vr["T_evap_targ_C"]])[0] > 8.0 >= b.getReal([vr["T_evap_targ_C"]])[0]
        a.setReal([vr["T_targ_min_C"]], [0.0])  # tuned to a calibration pcs_init rejects: warning, old one kept
        a.doStep(currentCommunicationPoint=3.0, communicationStepSize=3.0)  # fmi2Warning: the step still runs
        assert a.getReal([vr["T_targ_min_C"]])[0] == 2.0
        assert a.getInteger([vr["status"]])[0] <= 1
        with pytest.raises(Exception):  # a step beyond 1e15 control periods: refused
            a.doStep(currentCommunicationPoint=6.0, communicationStepSize=1e300)
        for s in (a, b):
            s.terminate()
            s.freeInstance()
    finally:
        shutil.rmtree(d, ignore_errors=True)


def test_binary_exports_the_fmi_functions_only(built_lib):
    from pcs.codegen.fmu import fmu_binary
    from pcs.paths import build_dir

    so = fmu_binary("sqp")
    syms = subprocess.run(["nm", "-D", "--defined-only", str(so)], capture_output=True, text=True,
                          check=True).stdout.split()
    names = [s for s in syms if s.startswith(("fmi", "pcs"))]
    assert len(names) == 34 and all(s.startswith("fmi2") for s in names)
    assert str(build_dir()).encode() not in so.read_bytes()


def test_pcs_simulate_runs_the_fmu(fmus, tmp_path):
    """`pcs simulate --fmu`: the same energies as the library on a short run, and the report says so."""
    import json

    from pcs.cli import main

    base = ["simulate", "--cycle", "sc03", "--duration", "60", "--controllers", "benchmark,pcs-const", "-q"]
    assert main(base + ["--out", str(tmp_path / "lib")]) == 0
    assert main(base + ["--fmu", str(fmus["sqp"]), "--out", str(tmp_path / "fmu")]) == 0
    a = json.loads((tmp_path / "lib" / "summary.json").read_text())
    b = json.loads((tmp_path / "fmu" / "summary.json").read_text())
    assert a["controllers"]["pcs-const"]["E_tot_kJ"] == b["controllers"]["pcs-const"]["E_tot_kJ"]
    import os

    backend = b["settings"]["backend"]
    assert backend.startswith("fmu (") and not os.path.isabs(backend[len("fmu ("):-1])
    assert main(base + ["--fmu", str(tmp_path / "none.fmu"), "--out", str(tmp_path / "x")]) == 2
