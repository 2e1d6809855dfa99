"""Reliability contract of the controller (issue 6): fallback chain, fault hook,
freeze protection at init, recovery, malformed files and options, atomic outputs."""

import json
import math

import numpy as np
import pytest

from pcs.bindings import Controller
from pcs.design.status import FALLBACK_BY_NAME, SAFE_RULE, STATUS_BY_NAME

MEAS = {"T_evap_C": 5.0, "W_bl_kgps": 0.1, "T_cab_C": 30.0, "T_amb_C": 35.0, "COP": 2.0}
PREVIEW = {"P_targ_W": [2000.0] * 11, "beta": [1.0] * 11, "T_evap_max_C": [10.0] * 11}
ALL = ("ipopt", "sqp", "sqp-float", "casadi")
C_ONLY = ("ipopt", "sqp", "sqp-float")


def in_bounds(res, calib, w_meas):
    """True when the command is finite and inside every actuator and rate bound."""
    ok = math.isfinite(res.dW_bl_kgps) and math.isfinite(res.T_evap_targ_C)
    ok = ok and abs(res.dW_bl_kgps) <= calib["dW_bl_max_kgps"] + 1e-12
    ok = ok and calib["T_targ_min_C"] - 1e-12 <= res.T_evap_targ_C <= calib["T_targ_max_C"] + 1e-12
    if w_meas is not None and math.isfinite(w_meas) and 0.0 <= w_meas <= 0.5:
        lo, hi = calib["W_bl_min_kgps"], calib["W_bl_max_kgps"]
        if lo - calib["dW_bl_max_kgps"] <= w_meas <= hi + calib["dW_bl_max_kgps"]:
            ok = ok and lo - 1e-9 <= w_meas + res.dW_bl_kgps <= hi + 1e-9
    return ok


@pytest.fixture(scope="module", params=ALL)
def ctl(request, built_lib, problem):
    with Controller(request.param, problem) as c:
        yield c


def test_forced_failure_walks_the_fallback_chain_and_recovers(ctl):
    ctl.reset()
    assert ctl.step(MEAS, PREVIEW).status == 0
    ctl.inject_solver_failure(ctl.N + 2)
    seen = []
    for _ in range(ctl.N + 2):
        res = ctl.step(MEAS, PREVIEW)
        assert res.status == STATUS_BY_NAME["SOLVER_FAILED"]
        assert in_bounds(res, ctl.calib, MEAS["W_bl_kgps"])
        seen.append(res.fallback)
    plan, rule = FALLBACK_BY_NAME["PLAN"], FALLBACK_BY_NAME["SAFE_RULE"]
    # N_p - 1 shifted plans, then the safe rule
    assert seen == [plan] * (ctl.N - 1) + [rule] * 3
    assert res.T_evap_targ_C == pytest.approx(SAFE_RULE["T_evap_targ_C"])
    res = ctl.step(MEAS, PREVIEW)
    assert res.status == 0 and res.fallback == FALLBACK_BY_NAME["NONE"]


def test_safe_rule_without_plan_follows_the_benchmark_law(ctl):
    ctl.reset()
    ctl.inject_solver_failure(1)
    hot = dict(MEAS, T_cab_C=23.0 + 17.0 + 5.0, W_bl_kgps=0.08)
    res = ctl.step(hot, PREVIEW)
    assert res.fallback == FALLBACK_BY_NAME["SAFE_RULE"]
    assert res.dW_bl_kgps == pytest.approx(ctl.calib["dW_bl_max_kgps"])  # towards 0.15 kg/s, rate-limited
    ctl.reset()
    ctl.inject_solver_failure(1)
    res = ctl.step(dict(MEAS, T_cab_C=23.0, W_bl_kgps=0.12), PREVIEW)
    assert res.dW_bl_kgps == pytest.approx(-0.05)  # towards 0.07 kg/s
    ctl.reset()
    ctl.inject_solver_failure(0)


def test_bad_inputs_before_any_plan_use_the_safe_rule(ctl):
    ctl.reset()
    res = ctl.step(dict(MEAS, T_cab_C=math.nan), PREVIEW)
    assert res.status == STATUS_BY_NAME["BAD_MEASUREMENT"]
    assert res.fallback == FALLBACK_BY_NAME["SAFE_RULE"]
    assert res.dW_bl_kgps == 0.0  # T_cab not trusted: hold the flow
    assert res.T_evap_targ_C == pytest.approx(SAFE_RULE["T_evap_targ_C"])
    assert ctl.step(MEAS, PREVIEW).status == 0


def test_wrong_length_and_non_numeric_inputs_give_a_status(ctl):
    ctl.reset()
    assert ctl.step(MEAS, PREVIEW).status == 0
    for bad in ([], [1.0] * 3, [1.0] * 30, "abc", None, [[1.0, 2.0]] * 11):
        res = ctl.step(MEAS, dict(PREVIEW, P_targ_W=bad))
        assert res.status == STATUS_BY_NAME["BAD_PREVIEW"], bad
        assert res.fallback == FALLBACK_BY_NAME["PLAN"]
        assert in_bounds(res, ctl.calib, MEAS["W_bl_kgps"])
    res = ctl.step(dict(MEAS, COP="two"), PREVIEW)
    assert res.status == STATUS_BY_NAME["BAD_MEASUREMENT"]
    assert ctl.step(MEAS, PREVIEW).status == 0


@pytest.mark.parametrize("backend", C_ONLY)
@pytest.mark.parametrize("over", [{"T_targ_min_C": 0.0}, {"T_targ_min_C": -1.0}, {"T_targ_min_C": 11.0},
                                  {"W_bl_min_kgps": 0.2}, {"c_p_J_kgK": 0.0}, {"c_p_J_kgK": -1008.0}, {"alpha_W_kW2": 0.0},
                                  {"dW_bl_max_kgps": 0.0}, {"c_p_J_kgK": math.nan}, {"T_targ_max_C": math.inf},
                                  {"sqp_iter": 2.5}, {"sqp_iter": 0.0}, {"T_targ_max_C": 1e300}])
def test_inconsistent_calibration_is_rejected(built_lib, problem, backend, over):
    field = next(iter(over))
    with pytest.raises(ValueError, match=f"calibration field '{field}'"):
        Controller(backend, problem, over)


@pytest.mark.parametrize("backend", C_ONLY)
def test_uninitialised_and_rejected_workspaces_hold(built_lib, backend):
    from pcs.bindings.controller import init_workspace, open_library

    ffi, lib = open_library(backend)
    ws = ffi.new("pcs_workspace *")
    m, pv, out = ffi.new("pcs_measurement *"), ffi.new("pcs_preview *"), ffi.new("pcs_output *")
    m.W_bl_kgps = 0.1
    assert lib.pcs_step(ws, m, pv, out) == STATUS_BY_NAME["NOT_INITIALISED"]
    assert out.fallback == FALLBACK_BY_NAME["HOLD"] and out.dW_bl_kgps == 0.0 and out.T_evap_targ_C == 10.0
    assert lib.pcs_inject_solver_failure(ws, 3) == -1
    calib = ffi.new("pcs_calibration *")
    lib.pcs_default_calibration(calib)
    calib.T_targ_min_C = 0.0
    assert init_workspace(ffi, lib, ws, calib, backend) == STATUS_BY_NAME["BAD_CALIBRATION"]
    assert lib.pcs_step(ws, m, pv, out) == STATUS_BY_NAME["NOT_INITIALISED"]
    assert lib.pcs_step(ffi.NULL, m, pv, out) == STATUS_BY_NAME["NULL_ARGUMENT"]
    assert out.fallback == FALLBACK_BY_NAME["HOLD"]
    assert lib.pcs_step(ws, m, pv, ffi.NULL) == STATUS_BY_NAME["NULL_ARGUMENT"]
    # the split and the warm-up on the same workspace: a status, the hold command, nothing else
    assert lib.pcs_prepare(ws, pv) == STATUS_BY_NAME["NOT_INITIALISED"]
    assert lib.pcs_feedback(ws, m, out) == STATUS_BY_NAME["NOT_INITIALISED"]
    assert out.fallback == FALLBACK_BY_NAME["HOLD"] and out.dW_bl_kgps == 0.0 and out.T_evap_targ_C == 10.0
    assert lib.pcs_warm_up(ws, m, pv) == STATUS_BY_NAME["NOT_INITIALISED"]
    for call in (lambda: lib.pcs_prepare(ffi.NULL, pv), lambda: lib.pcs_feedback(ffi.NULL, m, out),
                 lambda: lib.pcs_feedback(ws, ffi.NULL, out), lambda: lib.pcs_feedback(ws, m, ffi.NULL),
                 lambda: lib.pcs_warm_up(ffi.NULL, m, pv), lambda: lib.pcs_warm_up(ws, ffi.NULL, pv)):
        assert call() == STATUS_BY_NAME["NULL_ARGUMENT"]
    assert init_workspace(ffi, lib, ws, ffi.NULL, backend) == STATUS_BY_NAME["OK"]
    assert lib.pcs_prepare(ws, ffi.NULL) == STATUS_BY_NAME["NULL_ARGUMENT"]
    assert lib.pcs_warm_up(ws, m, ffi.NULL) == STATUS_BY_NAME["NULL_ARGUMENT"]
    m, pv, out = _step_inputs(ffi, lib)
    assert lib.pcs_feedback(ws, m, out) == STATUS_BY_NAME["NOT_PREPARED"]  # nothing prepared: the fallback
    assert out.fallback == FALLBACK_BY_NAME["SAFE_RULE"]  # (no plan yet)
    assert lib.pcs_warm_up(ws, m, pv) == STATUS_BY_NAME["OK"]
    for args in ((m, ffi.NULL), (ffi.NULL, out)):  # a rejected step uses up the preparation too
        assert lib.pcs_step(ws, m, pv, out) <= STATUS_BY_NAME["ACCEPTABLE"]  # (a prediction to prepare from)
        assert lib.pcs_prepare(ws, pv) == STATUS_BY_NAME["OK" if backend != "ipopt" else "NOT_PREPARED"]
        assert lib.pcs_feedback(ws, *args) == STATUS_BY_NAME["NULL_ARGUMENT"]
        assert lib.pcs_feedback(ws, m, out) == STATUS_BY_NAME["NOT_PREPARED"]
        assert out.fallback == FALLBACK_BY_NAME["PLAN"]
    lib.pcs_free(ws)
    lib.pcs_free(ffi.NULL)


def test_freeze_protection_default_target_floor(problem):
    calib = problem.calibration()
    assert calib["T_targ_min_C"] >= 2.0


# --- the C drivers: fuzz (unsanitised here; .ci/sanitize runs it under ASan+UBSan), valgrind, no-allocation ---

def _exe(built_lib, backend, kind):
    from pcs.paths import build_dir

    path = build_dir() / "tests" / "c" / f"pcs_{backend.replace('-', '_')}_{kind}"
    assert path.exists(), f"{path} not built: run `pcs build`"
    return str(path)


def _run(cmd, timeout=600):
    import subprocess

    return subprocess.run(cmd, capture_output=True, text=True, timeout=timeout)


@pytest.mark.parametrize("backend,n", [("sqp", 100000), ("sqp-float", 100000), ("ipopt", 2000)])
def test_fuzz_driver_finds_no_contract_violation(built_lib, backend, n):
    r = _run([_exe(built_lib, backend, "fuzz"), str(n), "11"])
    assert r.returncode == 0, r.stdout + r.stderr
    assert f"inputs {n} " in r.stdout and "violations 0" in r.stdout
    status = [int(x) for x in r.stdout.split(" status ")[1].split(" fallback")[0].split()]
    steps = int(r.stdout.split(" steps ")[1].split()[0])
    # the optimiser was reached: fresh solutions (OK, ACCEPTABLE) in more than 1 % of the steps taken on an
    # initialised workspace (most inputs of the adversarial mix are invalid; where the SQP's softened QP
    # returns ACCEPTABLE, Ipopt reports SOLVER_FAILED: 27 of 1408 such steps with this seed)
    initialised = steps - status[STATUS_BY_NAME["NOT_INITIALISED"]]
    assert status[0] + status[1] > initialised // 100, (status, steps)


@pytest.mark.parametrize("backend", ["sqp", "sqp-float"])
@pytest.mark.parametrize("mode", ["paper", "eco"])
def test_sqp_step_path_does_not_allocate(built_lib, backend, mode):
    r = _run([_exe(built_lib, backend, "noalloc"), "240", mode])
    assert r.returncode == 0, r.stdout + r.stderr
    assert "0 heap calls between pcs_init and the end of the loop" in r.stdout
    assert ("economic mode" in r.stdout) == (mode == "eco")


def test_noalloc_interposer_sees_ipopt_allocating(built_lib):
    """The interposer is not vacuous: the Ipopt backend allocates on its step path."""
    r = _run([_exe(built_lib, "ipopt", "noalloc"), "5"])
    assert r.returncode == 1 and " 0 heap calls" not in r.stdout, r.stdout


@pytest.mark.parametrize("backend,steps,mode", [("sqp", 240, "paper"), ("sqp-float", 240, "paper"),
                                                ("ipopt", 25, "paper"), ("sqp", 120, "eco"), ("ipopt", 10, "eco")])
def test_valgrind_memcheck_closed_loop_is_clean(built_lib, backend, steps, mode):
    import shutil

    assert shutil.which("valgrind"), "valgrind is not installed (run.sh installs it)"
    r = _run(["valgrind", "-q", "--tool=memcheck", "--leak-check=full",
              "--show-leak-kinds=definite,indirect,possible", "--errors-for-leak-kinds=definite,indirect,possible",
              "--error-exitcode=3", _exe(built_lib, backend, "memcheck"), str(steps), mode])
    assert r.returncode == 0, r.stdout + r.stderr
    assert f"{steps} steps" in r.stdout and "0 commands out of bounds" in r.stdout
    assert "==" not in r.stderr  # valgrind -q prints nothing when clean


# --- files and command line: errors name the file, line and field; outputs are atomic ---

@pytest.mark.parametrize("text,line,match", [
    ("time,speed\n0,1\n", 1, "header must be 'time_s,speed_kmh'"),
    ("time_s,speed_kmh\n0,1\n1,\n", 3, "field 'speed_kmh' is missing"),
    ("time_s,speed_kmh\n0,1\nabc,2\n", 3, "field 'time_s' is not a number"),
    ("time_s,speed_kmh\n0,1\n1,nan\n", 3, "field 'speed_kmh' is not a number: 'nan'"),
])
def test_malformed_cycle_csv_names_file_line_field(tmp_path, text, line, match):
    from pcs.errors import InputFileError
    from pcs.plant.cycles import load_cycle

    f = tmp_path / "bad.csv"
    f.write_text(text)
    with pytest.raises(InputFileError, match=match) as exc:
        load_cycle(f)
    assert str(exc.value).startswith(f"{f}:{line}: ")


def test_malformed_cases_lines_name_file_line_field(tmp_path, capsys, built_lib):
    from pcs.cli import main

    good = '{"T_evap_C": 5, "W_bl_kgps": 0.1, "T_cab_C": 30, "T_amb_C": 35, "COP": 2, "P_targ_W": [2000] * 11}'
    lines = ["{not json", '{"T_evap_C": "hot"}', '[1, 2]',
             '{"T_evap_C": 5, "W_bl_kgps": 0.1, "T_cab_C": 30, "T_amb_C": 35, "COP": 2, "P_targ_W": [1], "beta": [1], '
             '"T_evap_max_C": [1]}', '{"bogus": 1}']
    f = tmp_path / "cases.jsonl"
    f.write_text("\n".join(lines) + "\n")
    assert main(["mpc-solve", "--backend", "sqp", "--cases", str(f)]) == 1
    import json

    rows = [json.loads(x) for x in capsys.readouterr().out.splitlines()]
    assert [r["line"] for r in rows] == [1, 2, 3, 4, 5]
    expect = ["not valid JSON", "field 'T_evap_C': expected a number", "expected a JSON object",
              "field 'P_targ_W': expected 11 values", "unknown field 'bogus'"]
    for r, e in zip(rows, expect):
        assert r["error"].startswith(f"{f}:{r['line']}: ") and e in r["error"]
    del good


def test_missing_cases_file_is_named(tmp_path, capsys):
    from pcs.cli import main

    assert main(["mpc-solve", "--backend", "sqp", "--cases", str(tmp_path / "none.jsonl")]) == 2
    assert f"{tmp_path / 'none.jsonl'}: cannot read cases file" in capsys.readouterr().err


@pytest.mark.parametrize("argv,match", [
    (["simulate", "--preview-noise", "-1"], "argument --preview-noise: -1 is not a finite number in [0, 100]"),
    (["simulate", "--preview-horizon", "-2"], "argument --preview-horizon: -2 is outside 0..100"),
    (["simulate", "--controllers", "pid"], "--controllers: unknown controller 'pid'"),
    (["simulate", "--backend", "nope"], "argument --backend: invalid choice: 'nope'"),
    (["simulate", "--cycle", "/nonexistent.csv"], "/nonexistent.csv: drive cycle file not found"),
])
def test_bad_options_are_named(tmp_path, capsys, argv, match):
    from pcs.cli import main

    out = tmp_path / "o"
    try:
        rc = main(argv + ["--quiet", "--out", str(out)])
    except SystemExit as exc:  # argparse's own errors (the validated number types)
        rc = exc.code
    assert rc == 2
    assert match in capsys.readouterr().err
    assert not out.exists()


def test_unparsable_option_value_is_named(capsys):
    from pcs.cli import main

    with pytest.raises(SystemExit) as exc:
        main(["simulate", "--duration", "ten"])
    assert exc.value.code == 2
    assert "argument --duration: 'ten' is not a number" in capsys.readouterr().err


def test_failed_run_leaves_no_half_written_folder(tmp_path):
    from pcs.outdir import MARKER, atomic_dir

    target = tmp_path / "out"
    with pytest.raises(RuntimeError):
        with atomic_dir(target) as tmp:
            (tmp / "summary.json").write_text("{}")
            raise RuntimeError("midway")
    assert not target.exists() and list(tmp_path.iterdir()) == []
    with atomic_dir(target) as tmp:                       # a previous run (a pcs output folder)
        (tmp / "old.txt").write_text("previous run")
    names = lambda: sorted(p.name for p in target.iterdir() if p.name != MARKER)
    with pytest.raises(KeyboardInterrupt):
        with atomic_dir(target) as tmp:
            (tmp / "new.txt").write_text("half")
            raise KeyboardInterrupt
    assert names() == ["old.txt"] and len(list(tmp_path.iterdir())) == 1
    with atomic_dir(target) as tmp:
        (tmp / "new.txt").write_text("complete")
    assert names() == ["new.txt"] and len(list(tmp_path.iterdir())) == 1


def test_no_command_replaces_or_writes_into_a_folder_it_did_not_write(tmp_path, capsys):
    from pcs.cli import main
    from pcs.errors import InputFileError
    from pcs.outdir import atomic_dir

    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "thesis.tex").write_text("the user's work")
    with pytest.raises(InputFileError, match="mine: the folder holds files pcs did not write"):
        with atomic_dir(mine):
            pass
    assert main(["identify", "--power", "--out", str(mine)]) == 2
    err = capsys.readouterr().err
    assert "pcs did not write" in err and "fan duty study" not in err      # refused before minutes of study
    assert [p.name for p in mine.iterdir()] == ["thesis.tex"] and (mine / "thesis.tex").read_text() == "the user's work"
    afile = tmp_path / "a.txt"
    afile.write_text("x")
    with pytest.raises(InputFileError, match="not a folder"):
        with atomic_dir(afile):
            pass


def test_force_replaces_only_the_files_the_command_writes(tmp_path, capsys, built_lib):
    """Issue 14, item 1: ``--force`` writes into a folder of the user's, replaces only the files the command
    writes (an older summary.json of the user's is replaced, main.c stays), never marks the folder as a pcs
    output (a later run without --force is refused again), and still refuses a file as --out."""
    from pcs.cli import main
    from pcs.outdir import MARKER, atomic_dir

    mine = tmp_path / "x"
    (mine / "sub").mkdir(parents=True)
    (mine / "main.c").write_text("src")
    (mine / "sub" / "notes.txt").write_text("keep")
    (mine / "summary.json").write_text("the user's old file")
    argv = ["simulate", "--duration", "30", "--controllers", "benchmark,pcs-const", "--quiet", "--out", str(mine)]
    assert main(argv) == 2 and "--force" in capsys.readouterr().err
    assert main(argv + ["--force"]) == 0
    assert (mine / "main.c").read_text() == "src" and (mine / "sub" / "notes.txt").read_text() == "keep"
    assert json.loads((mine / "summary.json").read_text())["controllers"]["pcs-const"]
    assert (mine / "timeseries.csv").is_file() and (mine / "report.md").is_file()
    assert not (mine / MARKER).exists()
    assert not [p for p in tmp_path.iterdir() if p.name != "x"]          # no partial folder left beside it
    assert main(argv) == 2                                             # still the user's folder
    with atomic_dir(mine, force=True) as tmp:                          # plant studies and the writer itself
        (tmp / "main.c").write_text("replaced")
    assert (mine / "main.c").read_text() == "replaced" and (mine / "sub" / "notes.txt").read_text() == "keep"
    assert main(["identify", "--cabin", "--out", str(mine), "--force"]) == 0     # a plant study's writer
    assert (mine / "cabin.json").is_file() and (mine / "fig_cabin_validation.png").is_file()
    assert (mine / "sub" / "notes.txt").read_text() == "keep" and not (mine / MARKER).exists()
    afile = tmp_path / "a.txt"
    afile.write_text("x")
    assert main(["simulate", "--duration", "30", "--controllers", "pcs-const", "--quiet", "--out", str(afile),
                 "--force"]) == 2
    assert "not a folder" in capsys.readouterr().err and afile.read_text() == "x"


def test_simulate_failing_midway_writes_nothing(tmp_path, monkeypatch, built_lib):
    import pcs.hil.report as report
    from pcs.cli import main

    def boom(*a, **k):
        raise RuntimeError("figure writer failed")

    monkeypatch.setattr(report, "write_figures", boom)
    out = tmp_path / "sim"
    with pytest.raises(RuntimeError, match="figure writer failed"):
        main(["simulate", "--duration", "30", "--controllers", "pcs-const", "--quiet", "--out", str(out)])
    assert not out.exists() and list(tmp_path.iterdir()) == []


def test_folders_in_the_projects_own_out_folder_stay_replaceable():
    from pcs.outdir import check_target
    from pcs.paths import project_root

    check_target(project_root() / "out" / "simulate-sc03")        # earlier versions' outputs carry no marker
    with pytest.raises(Exception, match="pcs did not write"):
        check_target(project_root() / "docs")


def test_no_ambient_configuration_and_nothing_on_stdout(tmp_path, built_lib):
    """An ipopt.opt in the working directory (max_iter 0, print_level 5) reconfigures neither Ipopt backend,
    and no backend writes to stdout (issue 14, item 3)."""
    import subprocess
    import sys

    (tmp_path / "ipopt.opt").write_text("max_iter 0\nprint_level 5\n")
    code = (
        "import sys\n"
        "from pcs.bindings import Controller\n"
        "M = {'T_evap_C': 5.0, 'W_bl_kgps': 0.1, 'T_cab_C': 30.0, 'T_amb_C': 35.0, 'COP': 2.0}\n"
        "P = {'P_targ_W': [2000.0] * 11, 'beta': [1.0] * 11, 'T_evap_max_C': [10.0] * 11}\n"
        "out = []\n"
        "for b in ('ipopt', 'casadi', 'sqp', 'sqp-float'):\n"
        "    r = Controller(b).step(M, P)\n"
        "    out.append(f'{b}={r.status},{r.iterations}')\n"
        "sys.stderr.write(' '.join(out) + '\\n')\n"
    )
    r = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr[-2000:]
    assert r.stdout == ""                                   # nothing on stdout, from C or Python
    got = dict(x.split("=") for x in r.stderr.split()[-4:])
    for b in ("ipopt", "casadi"):
        status, iterations = (int(x) for x in got[b].split(","))
        assert status == STATUS_BY_NAME["OK"] and iterations > 0, got  # max_iter 0 would give MAX_ITER


@pytest.mark.parametrize("backend", ["sqp", "sqp-float", "ipopt", "casadi"])
def test_two_workspaces_in_two_threads(built_lib, backend):
    """Two controllers of one backend stepped concurrently from two threads (cffi releases the GIL) give the
    sequential run's commands; before the Ipopt lock, ipopt died 3/3 with MUMPS' "Attempt to DEALLOCATE
    unallocated 'load_flops'" (issue 14, item 2).  In a subprocess: a crash must not take pytest down."""
    import subprocess
    import sys

    code = (
        "import sys, threading\n"
        "from pcs.bindings import Controller\n"
        "M = {'T_evap_C': 5.0, 'W_bl_kgps': 0.1, 'T_cab_C': 30.0, 'T_amb_C': 35.0, 'COP': 2.0}\n"
        "def prev(k):\n"
        "    return {'P_targ_W': [2000.0 + 300.0 * ((k + i) // 10 % 2) for i in range(11)], 'beta': [1.0] * 11,\n"
        "            'T_evap_max_C': [10.0] * 11}\n"
        "def run(out):\n"
        "    c = Controller(sys.argv[1])\n"
        "    for k in range(30):\n"
        "        r = c.step(M, prev(k))\n"
        "        out.append((r.status, r.dW_bl_kgps, r.T_evap_targ_C))\n"
        "seq = []\n"
        "run(seq)\n"
        "outs = [[], []]\n"
        "th = [threading.Thread(target=run, args=(o,)) for o in outs]\n"
        "[t.start() for t in th]\n"
        "[t.join() for t in th]\n"
        "assert outs[0] == seq and outs[1] == seq, (outs, seq)\n"
        "assert all(s[0] <= 1 for s in seq), seq\n"
        "sys.stderr.write('threads: ok\\n')\n"
    )
    r = subprocess.run([sys.executable, "-c", code, backend], capture_output=True, text=True, timeout=600)
    assert r.returncode == 0 and "threads: ok" in r.stderr, r.stderr[-3000:]


@pytest.mark.parametrize("argv, words", [
    (["--duration", "nan"], "argument --duration: nan is not a finite number"),
    (["--duration", "0"], "argument --duration"),
    (["--duration", "-5"], "argument --duration"),
    (["--duration", "inf"], "argument --duration"),
    (["--seed", "-1"], "argument --seed: -1 is outside"),
    (["--bias-gain", "nan"], "argument --bias-gain"),
    (["--bias-gain", "1e9"], "argument --bias-gain"),
    (["--bias-gain", "-1"], "argument --bias-gain"),
    (["--t-amb", "1e400"], "argument --t-amb"),
    (["--occupants", "2.5"], "argument --occupants: '2.5' is not a whole number"),
    (["--faults", "solver-fail@60=3e9"], "VALUE (control steps) must be a whole number in 1..10000"),
    (["--faults", "tevap-nan@700"], "starts at or after the run's end (600 s)"),
])
def test_bad_command_line_numbers_name_the_flag_before_anything_runs(argv, words, capsys, tmp_path):
    """Issue 14, item 4: CLI numbers are validated (finite, in range) with the flag named; faults against the
    cycle's length; nothing is written."""
    from pcs.cli import main

    out = tmp_path / "o"
    try:
        rc = main(["simulate", "--cycle", "sc03", "--out", str(out), "--quiet"] + argv)
    except SystemExit as exc:  # argparse
        rc = exc.code
    assert rc == 2 and words in capsys.readouterr().err
    assert not out.exists()


def test_a_killed_run_leaves_nothing_the_next_run_cannot_clean(tmp_path):
    """Issue 14, item 1: SIGKILL a child while its output is half written (it sleeps inside atomic_dir); its
    partial folder is left, the target is untouched, and the next run into the target removes the partial."""
    import signal
    import subprocess
    import sys
    import time

    from pcs.outdir import DIR_MODE, MARKER, atomic_dir

    target = tmp_path / "out"
    code = ("import sys, time\nfrom pathlib import Path\nfrom pcs.outdir import atomic_dir\n"
            "with atomic_dir(sys.argv[1]) as tmp:\n"
            "    (Path(tmp) / 'half.csv').write_text('1,2\\n')\n"
            "    print('inside', flush=True)\n"
            "    time.sleep(60)\n")
    child = subprocess.Popen([sys.executable, "-c", code, str(target)], stdout=subprocess.PIPE, text=True)
    assert child.stdout.readline().strip() == "inside"
    child.send_signal(signal.SIGKILL)
    child.wait(timeout=30)
    partials = [p for p in tmp_path.iterdir() if ".pcs-partial-" in p.name]
    assert len(partials) == 1 and not target.exists()
    deadline = time.time() + 10
    while time.time() < deadline:  # the child is reaped: its pid is gone
        try:
            import os

            os.kill(child.pid, 0)
            time.sleep(0.05)
        except ProcessLookupError:
            break
    with atomic_dir(target) as tmp:
        (tmp / "done.txt").write_text("ok\n")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]       # the partial is gone
    assert (target / "done.txt").is_file() and (target / MARKER).is_file()
    assert (target.stat().st_mode & 0o777) == DIR_MODE


def test_out_that_is_a_file_or_read_only_is_refused_before_the_run(tmp_path, capsys):
    import os

    from pcs.cli import main

    f = tmp_path / "file.txt"
    f.write_text("mine\n")
    assert main(["simulate", "--cycle", "sc03", "--duration", "30", "--quiet", "--out", str(f)]) == 2
    assert "exists and is not a folder" in capsys.readouterr().err and f.read_text() == "mine\n"
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o555)
    try:
        if os.access(ro, os.W_OK):
            pytest.skip("running as a user who can write a 0555 folder (root)")
        assert main(["simulate", "--cycle", "sc03", "--duration", "30", "--quiet", "--out", str(ro / "o")]) == 2
        assert "is not writable" in capsys.readouterr().err
    finally:
        ro.chmod(0o755)


def test_a_file_written_into_a_claimed_folder_is_never_half_written(tmp_path):
    """Issue 14, item 1: the plant studies write each file through atomic_file; a failure midway leaves the
    previous file whole and no temporary file."""
    from pcs.outdir import atomic_file

    f = tmp_path / "timeseries.csv"
    f.write_text("old,complete\n")
    with pytest.raises(RuntimeError):
        with atomic_file(f) as tmp:
            tmp.write_text("new,half")
            raise RuntimeError("killed")
    assert f.read_text() == "old,complete\n" and sorted(p.name for p in tmp_path.iterdir()) == ["timeseries.csv"]
    with atomic_file(f) as tmp:
        tmp.write_text("new,complete\n")
    assert f.read_text() == "new,complete\n" and len(list(tmp_path.iterdir())) == 1


# -- sensor plausibility (issue 14, item 7; pcs_common.c monitor_check) ----------------------------------

def _bit(channel, check):
    from pcs.design.status import sensor_bit

    return sensor_bit(channel, check)


@pytest.fixture(scope="module", params=ALL)
def plaus(request, built_lib, problem):
    with Controller(request.param, problem, calib={"plaus_on": 1}) as c:
        yield c


def _settle(c, meas, n=4):
    """Steps fed the controller's own one-step predictions (a consistent plant): no flag may rise."""
    c.reset()
    m = dict(meas)
    for _ in range(n):
        r = c.step(m, PREVIEW)
        assert r.sensor_fault == 0 and r.status <= STATUS_BY_NAME["ACCEPTABLE"], (r.status, r.sensor_fault)
        m = dict(m, T_evap_C=float(r.T_evap_pred_C[1]), W_bl_kgps=float(r.W_bl_pred_kgps[1]))
    return m, r


def test_plausibility_is_off_by_default(ctl):
    assert ctl.calib["plaus_on"] == 0
    ctl.reset()
    ctl.step(MEAS, PREVIEW)
    r = ctl.step(dict(MEAS, T_cab_C=MEAS["T_cab_C"] + 10.0), PREVIEW)
    assert r.status <= STATUS_BY_NAME["ACCEPTABLE"] and r.sensor_fault == 0


def test_a_jump_flags_the_channel_and_the_safe_rule_runs_on_the_substitute(plaus):
    m, _ = _settle(plaus, MEAS)
    jumped = dict(m, T_cab_C=m["T_cab_C"] + 5.0)  # 5 K in 3 s: no cabin does that
    seen = []
    for k in range(6):
        r = plaus.step(jumped, PREVIEW)
        assert in_bounds(r, plaus.calib, jumped["W_bl_kgps"])
        seen.append((r.status, r.fallback, r.sensor_fault))
        if k == 0:
            # the safe rule on the held substitute (30 degC: the benchmark law's goal 0.0833 kg/s), not on 35
            x = (m["T_cab_C"] - SAFE_RULE["T_set_C"] - SAFE_RULE["err_lo_K"]) / (SAFE_RULE["err_hi_K"] - SAFE_RULE["err_lo_K"])
            goal = SAFE_RULE["W_lo_kgps"] + (SAFE_RULE["W_hi_kgps"] - SAFE_RULE["W_lo_kgps"]) * x
            assert r.dW_bl_kgps == pytest.approx(max(-0.05, min(0.05, goal - m["W_bl_kgps"])), abs=1e-6)
            assert r.T_evap_targ_C == pytest.approx(SAFE_RULE["T_evap_targ_C"])
            assert "plausibility" in r.message
        jumped = dict(jumped, T_evap_C=float(r.T_evap_pred_C[1]), W_bl_kgps=float(r.W_bl_pred_kgps[1]))
    bad = (STATUS_BY_NAME["IMPLAUSIBLE_MEASUREMENT"], FALLBACK_BY_NAME["SAFE_RULE"], _bit("T_CAB", "JUMP"))
    # flagged at once, healed after plaus_heal_steps (3) steps without a jump: the new level is accepted
    assert seen[:3] == [bad] * 3
    assert [s[2] for s in seen[3:]] == [0, 0, 0] and all(s[0] <= 1 for s in seen[3:])


def test_a_reading_far_from_the_prediction_is_flagged_until_it_agrees_again(plaus):
    m, r = _settle(plaus, MEAS)
    w_true = float(r.W_bl_pred_kgps[1])
    out = []
    for k in range(8):
        bias = 0.03 if k < 4 else 0.0  # the blower sensor reads 0.03 kg/s high for four steps
        r = plaus.step(dict(m, W_bl_kgps=w_true + bias), PREVIEW)
        out.append(r.sensor_fault)
        assert in_bounds(r, plaus.calib, w_true)
        if r.sensor_fault:
            # the substitute is the last flow plus the commanded move, not the reading
            assert r.W_bl_pred_kgps[0] == pytest.approx(w_true, abs=1e-6)
        w_true = w_true + r.dW_bl_kgps
        m = dict(m, T_evap_C=float(r.T_evap_pred_C[1]))
    assert out[:4] == [_bit("W_BL", "MODEL")] * 4
    # healed on the third step in a row near the substitute (plaus_heal_steps = 3)
    assert out[4:6] == [_bit("W_BL", "MODEL")] * 2 and out[6:] == [0, 0]


def test_a_frozen_reading_is_flagged_when_the_model_expects_a_move(plaus):
    hot = dict(MEAS, T_evap_C=20.0, W_bl_kgps=0.1)
    plaus.reset()
    r = plaus.step(hot, PREVIEW)  # a warm coil and a 2 kW target: a pull-down is planned
    assert r.T_evap_pred_C[1] < 20.0 - plaus.calib["plaus_motion_T_evap_K"]
    flags = []
    m = dict(hot, W_bl_kgps=float(r.W_bl_pred_kgps[1]))
    for k in range(8):
        r = plaus.step(m, PREVIEW)  # T_evap stays at 20.0 exactly
        flags.append(r.sensor_fault)
        assert in_bounds(r, plaus.calib, m["W_bl_kgps"])
        m = dict(m, W_bl_kgps=float(r.W_bl_pred_kgps[1]))
    n = int(plaus.calib["plaus_frozen_steps"])
    assert flags[:n - 1] == [0] * (n - 1) and flags[n - 1] & _bit("T_EVAP", "FROZEN")
    # it moves again (each step close to the prediction): healed after plaus_heal_steps
    seen = []
    te = float(r.T_evap_pred_C[1])
    for k in range(4):
        r = plaus.step(dict(m, T_evap_C=te), PREVIEW)
        seen.append(r.sensor_fault & _bit("T_EVAP", "FROZEN"))
        te, m = float(r.T_evap_pred_C[1]), dict(m, W_bl_kgps=float(r.W_bl_pred_kgps[1]))
    assert seen[-1] == 0


def test_a_bad_measurement_restarts_the_monitor(plaus):
    m, _ = _settle(plaus, MEAS)
    assert plaus.step(dict(m, T_cab_C=math.nan), PREVIEW).status == STATUS_BY_NAME["BAD_MEASUREMENT"]
    r = plaus.step(dict(m, T_cab_C=m["T_cab_C"] + 5.0), PREVIEW)  # the first valid reading is the new baseline
    assert r.sensor_fault == 0 and r.status <= STATUS_BY_NAME["ACCEPTABLE"]


def test_heal_max_accepts_a_reading_again(built_lib, problem):
    with Controller("sqp", problem, calib={"plaus_on": 1, "plaus_heal_max_steps": 4}) as c:
        m, r = _settle(c, MEAS)
        w_true = float(r.W_bl_pred_kgps[1])
        flags = []
        for _ in range(6):  # a lasting 0.03 kg/s bias: flagged, then accepted after 4 steps
            r = c.step(dict(m, W_bl_kgps=w_true + 0.03), PREVIEW)
            flags.append(r.sensor_fault)
            w_true += r.dW_bl_kgps
            m = dict(m, T_evap_C=float(r.T_evap_pred_C[1]))
        assert flags[:4] == [_bit("W_BL", "MODEL")] * 4 and flags[4] == 0


@pytest.mark.parametrize("over", [{"plaus_on": 2}, {"plaus_on": 0.5}, {"plaus_frozen_steps": 0},
                                  {"plaus_jump_T_cab_K": 0.0}, {"plaus_heal_steps": 1.5},
                                  {"plaus_frozen_W_bl_kgps": -1e-3}])
def test_bad_plausibility_calibration_is_rejected(built_lib, problem, over):
    with pytest.raises(ValueError, match=f"calibration field '{next(iter(over))}'"):
        Controller("sqp", problem, calib=over)


def test_version_and_one_default_backend(capsys):
    """Issue 13, item 4: ``pcs --version``; every command's default backend is sqp (the ECU route)."""
    from pcs.cli import build_parser, main

    with pytest.raises(SystemExit) as exc:
        main(["--version"])
    assert exc.value.code == 0 and capsys.readouterr().out.startswith("pcs ")
    parser = build_parser()
    for argv in (["mpc-solve", "--cases", "x"], ["simple-loop"], ["simulate"], ["bench"]):
        args = parser.parse_args(argv)
        assert getattr(args, "backend", "sqp") == "sqp", argv


def test_a_run_writes_its_settings_and_config_repeats_it(tmp_path, capsys, built_lib):
    """Issue 13, item 2: ``settings.toml`` holds every option of the run but where it went; ``--config`` of it
    repeats the run exactly; flags typed after override the file; a bad file names itself and the key."""
    import tomllib

    from pcs.cli import main

    a = tmp_path / "a"
    assert main(["simulate", "--duration", "30", "--controllers", "benchmark,pcs-const", "--t-amb", "40",
                 "--seed", "3", "--quiet", "--out", str(a)]) == 0
    st = tomllib.loads((a / "settings.toml").read_text())
    assert st["duration"] == 30.0 and st["t-amb"] == 40.0 and st["controllers"] == "benchmark,pcs-const"
    assert not {"out", "force", "quiet", "config"} & set(st)
    b = tmp_path / "b"
    assert main(["simulate", "--config", str(a / "settings.toml"), "--out", str(b)]) == 0
    ea = json.loads((a / "summary.json").read_text())["controllers"]
    eb = json.loads((b / "summary.json").read_text())["controllers"]
    assert {n: x["E_all_kJ"] for n, x in ea.items()} == {n: x["E_all_kJ"] for n, x in eb.items()}
    assert (b / "settings.toml").read_text() == (a / "settings.toml").read_text()
    c = tmp_path / "c"
    assert main(["simulate", "--config", str(a / "settings.toml"), "--t-amb", "35", "--out", str(c)]) == 0
    assert tomllib.loads((c / "settings.toml").read_text())["t-amb"] == 35.0
    assert json.loads((c / "summary.json").read_text())["controllers"]["benchmark"]["E_all_kJ"] != \
        ea["benchmark"]["E_all_kJ"]
    capsys.readouterr()
    bad = tmp_path / "bad.toml"
    bad.write_text("duration = 30\nwarp = 9\n")
    assert main(["simulate", "--config", str(bad), "--out", str(tmp_path / "d")]) == 2
    assert "bad.toml: key 'warp': not a setting of this command" in capsys.readouterr().err
    bad.write_text("duration = -5\n")
    with pytest.raises(SystemExit) as exc:
        main(["simulate", "--config", str(bad), "--out", str(tmp_path / "d")])
    err = capsys.readouterr().err
    assert exc.value.code == 2 and "argument --duration" in err and "in the settings file" in err
    assert not (tmp_path / "d").exists()


def test_a_bad_preview_keeps_the_sensor_flags(plaus):
    """A preview dropout does not let a reading the monitor holds implausible through: the flag and the
    substitute stay over the BAD_PREVIEW step, and the next valid step is still IMPLAUSIBLE."""
    m, _ = _settle(plaus, MEAS)
    jumped = dict(m, T_cab_C=m["T_cab_C"] + 5.0)
    r = plaus.step(jumped, PREVIEW)
    assert r.sensor_fault == _bit("T_CAB", "JUMP")
    # a consistent plant: the coil where it was predicted, the blower where it was sent
    jumped = dict(jumped, T_evap_C=float(r.T_evap_pred_C[1]), W_bl_kgps=float(r.W_bl_pred_kgps[0] + r.dW_bl_kgps))
    r = plaus.step(jumped, {"P_targ_W": [], "beta": [], "T_evap_max_C": []})
    assert r.status == STATUS_BY_NAME["BAD_PREVIEW"] and r.sensor_fault == _bit("T_CAB", "JUMP")
    jumped = dict(jumped, W_bl_kgps=jumped["W_bl_kgps"] + r.dW_bl_kgps)
    r = plaus.step(dict(jumped, T_cab_C=jumped["T_cab_C"] + 5.0), PREVIEW)  # a second jump: flagged still
    assert r.status == STATUS_BY_NAME["IMPLAUSIBLE_MEASUREMENT"] and r.sensor_fault == _bit("T_CAB", "JUMP")


def test_force_refuses_a_link_where_it_writes(tmp_path):
    from pcs.errors import InputFileError
    from pcs.outdir import atomic_dir

    mine, elsewhere = tmp_path / "mine", tmp_path / "elsewhere"
    mine.mkdir()
    elsewhere.mkdir()
    (mine / "keep.txt").write_text("x")
    (mine / "figs").symlink_to(elsewhere, target_is_directory=True)
    with pytest.raises(InputFileError, match="a link or a file stands where this command writes a folder"):
        with atomic_dir(mine, force=True) as tmp:
            (tmp / "figs").mkdir()
            (tmp / "figs" / "a.png").write_text("png")
            (tmp / "summary.json").write_text("{}")
    assert sorted(p.name for p in mine.iterdir()) == ["figs", "keep.txt"] and list(elsewhere.iterdir()) == []


def test_settings_with_a_negative_number_repeat(tmp_path, built_lib):
    from pcs.cli import main

    a = tmp_path / "a"
    assert main(["simulate", "--duration", "30", "--controllers", "pcs-const", "--t-amb", "-0.5",
                 "--quiet", "--out", str(a)]) == 0
    assert main(["simulate", "--config", str(a / "settings.toml"), "--quiet", "--out", str(tmp_path / "b")]) == 0
    assert (tmp_path / "b" / "settings.toml").read_text() == (a / "settings.toml").read_text()


def test_refrigerant_is_selectable_from_the_command_line(tmp_path, capsys, built_lib):
    """Issue 13, item 4: ``--refrigerant`` from the registry (``pcs.plant.params.REFRIGERANTS``), recorded in the
    summary and the settings; an unknown one is an argparse error naming the flag."""
    from pcs.cli import main

    out = tmp_path / "yf"
    assert main(["simulate", "--duration", "30", "--controllers", "pcs-const", "--refrigerant", "R1234yf", "--quiet",
                 "--out", str(out)]) == 0
    assert json.loads((out / "summary.json").read_text())["settings"]["refrigerant"] == "R1234yf"
    assert 'refrigerant = "R1234yf"' in (out / "settings.toml").read_text()
    with pytest.raises(SystemExit):
        main(["plant-run", "--refrigerant", "R12", "--out", str(tmp_path / "x")])
    assert "argument --refrigerant: invalid choice: 'R12'" in capsys.readouterr().err


# -- API hardening (issue 12, item 5): build configuration, workspaces of any contents, fixed-width types ----

def _lib(backend):
    from pcs.bindings.controller import open_library

    return open_library(backend)


def _step_inputs(ffi, lib):
    m, pv, out = ffi.new("pcs_measurement *"), ffi.new("pcs_preview *"), ffi.new("pcs_output *")
    lib.pcs_neutral_inputs(m, pv)
    for k, v in MEAS.items():
        setattr(m, k, v)
    for k, v in PREVIEW.items():
        getattr(pv, k)[0:len(v)] = v
    return m, pv, out


@pytest.mark.parametrize("backend", ("sqp", "sqp-float"))
def test_another_build_configuration_gets_bad_config_and_its_storage_is_untouched(built_lib, backend):
    from pcs.bindings.controller import config_tag, init_workspace

    ffi, lib = _lib(backend)
    tag = config_tag(lib, backend)
    assert lib.pcs_config_tag() == tag and tag >> 28 == lib.PCS_API_VERSION_MAJOR
    ws = ffi.new("pcs_workspace *")
    ffi.memmove(ws, b"\xab" * ffi.sizeof("pcs_workspace"), ffi.sizeof("pcs_workspace"))
    before = bytes(ffi.buffer(ws))
    other_real = config_tag(lib, "sqp" if backend == "sqp-float" else "sqp-float")  # a caller of the other precision
    for bad_tag, size in ((other_real, ffi.sizeof("pcs_workspace")), (tag ^ 1, ffi.sizeof("pcs_workspace")),
                          (tag ^ (1 << 28), ffi.sizeof("pcs_workspace")), (tag, ffi.sizeof("pcs_workspace") - 64)):
        assert lib.pcs_init_checked(ws, ffi.NULL, bad_tag, size) == STATUS_BY_NAME["BAD_CONFIG"]
        assert bytes(ffi.buffer(ws)) == before  # nothing written
    assert init_workspace(ffi, lib, ws, ffi.NULL, backend) == STATUS_BY_NAME["OK"]


def test_a_workspace_of_the_float_library_handed_to_the_double_one_gets_bad_config(built_lib):
    from pcs.bindings.controller import init_workspace

    ffi, lib_f = _lib("sqp-float")
    ffi_d, lib_d = _lib("sqp")  # the double library's records (pcs_real is double there)
    ws = ffi.new("pcs_workspace *")
    assert init_workspace(ffi, lib_f, ws, ffi.NULL, "sqp-float") == STATUS_BY_NAME["OK"]
    ws_d = ffi_d.cast("pcs_workspace *", ws)  # the same storage, handed to the double library
    m, pv, out = _step_inputs(ffi_d, lib_d)
    assert lib_d.pcs_step(ws_d, m, pv, out) == STATUS_BY_NAME["BAD_CONFIG"]
    assert out.status == STATUS_BY_NAME["BAD_CONFIG"] and out.fallback == FALLBACK_BY_NAME["HOLD"]
    before = bytes(ffi.buffer(ws))
    assert lib_d.pcs_prepare(ws_d, pv) == STATUS_BY_NAME["BAD_CONFIG"]
    assert lib_d.pcs_warm_up(ws_d, m, pv) == STATUS_BY_NAME["BAD_CONFIG"]
    assert bytes(ffi.buffer(ws)) == before  # the other build's storage is not written
    assert lib_d.pcs_feedback(ws_d, m, out) == STATUS_BY_NAME["BAD_CONFIG"] and out.fallback == FALLBACK_BY_NAME["HOLD"]
    assert out.T_evap_targ_C == 10.0 and math.isfinite(out.dW_bl_kgps)
    stats = ffi_d.new("pcs_stats *")
    lib_d.pcs_get_stats(ws_d, stats)
    assert stats.n_steps == 0
    lib_d.pcs_free(ws_d)  # not its workspace: left alone
    m, pv, out = _step_inputs(ffi, lib_f)
    assert lib_f.pcs_step(ws, m, pv, out) <= STATUS_BY_NAME["ACCEPTABLE"]  # still the float library's
    lib_f.pcs_free(ws)


@pytest.mark.parametrize("backend", C_ONLY)
def test_init_accepts_storage_of_any_contents_and_a_copy_is_not_initialised(built_lib, backend):
    from pcs.bindings.controller import init_workspace

    ffi, lib = _lib(backend)
    n = ffi.sizeof("pcs_workspace")
    rng = np.random.default_rng(5)
    for fill in (b"\xff" * n, b"\xab" * n, rng.integers(0, 256, n, dtype=np.uint8).tobytes()):
        ws = ffi.new("pcs_workspace *")
        ffi.memmove(ws, fill, n)
        m, pv, out = _step_inputs(ffi, lib)
        assert lib.pcs_step(ws, m, pv, out) == STATUS_BY_NAME["NOT_INITIALISED"]  # garbage is never trusted
        assert init_workspace(ffi, lib, ws, ffi.NULL, backend) == STATUS_BY_NAME["OK"]
        assert lib.pcs_step(ws, m, pv, out) <= STATUS_BY_NAME["ACCEPTABLE"]
        copy = ffi.new("pcs_workspace *")
        ffi.memmove(copy, ws, n)
        assert lib.pcs_step(copy, m, pv, out) == STATUS_BY_NAME["NOT_INITIALISED"]
        lib.pcs_free(ws)


def test_a_caller_of_the_other_precision_does_not_link(built_lib, tmp_path):
    """The issue's case in plain C: a caller compiled without -DPCS_FLOAT against libpcs_sqp_float (and a
    float caller against libpcs_sqp) fails to link, naming the missing symbol -- its records would have
    the other layout, and pcs_default_calibration or pcs_step's hold command would write past them; the
    matching caller links and initialises."""
    import subprocess

    from pcs.bindings.controller import library_path
    from pcs.paths import c_generated_dir

    src = tmp_path / "caller.c"
    src.write_text('#include <stdio.h>\n#include "pcs_mpc.h"\nint main(void)\n{\n    static pcs_workspace ws;\n'
                   '    pcs_calibration c;\n    int32_t rc;\n    pcs_default_calibration(&c);\n'
                   '    rc = pcs_init(&ws, &c);\n    printf("%d %s\\n", (int)rc, pcs_status_message(rc));\n'
                   '    return 0;\n}\n')
    for backend, defs, ok in (("sqp-float", [], False), ("sqp-float", ["-DPCS_FLOAT"], True),
                              ("sqp", ["-DPCS_FLOAT"], False), ("sqp", [], True)):
        lib = library_path(backend)
        exe = tmp_path / f"caller_{backend}_{len(defs)}"
        r = subprocess.run(["gcc", "-std=c99", "-Wall", "-Wextra", "-Werror", *defs, f"-I{c_generated_dir() / 'include'}",
                            str(src), str(lib), f"-Wl,-rpath,{lib.parent}", "-o", str(exe)], capture_output=True, text=True)
        if not ok:
            assert r.returncode != 0 and "undefined reference to `pcs_default_calibration" in r.stderr, r.stderr
            continue
        assert r.returncode == 0, r.stderr
        out = subprocess.run([str(exe)], capture_output=True, text=True, check=True).stdout.split()
        assert int(out[0]) == STATUS_BY_NAME["OK"], out


def test_the_api_has_fixed_width_integers_only():
    """No int, long or short in the API's declarations (pcs_mpc.h, pcs_config.h): int32_t, uint32_t, ..."""
    import re

    from pcs.bindings.controller import cdef_text
    from pcs.paths import c_generated_dir

    inc = c_generated_dir() / "include"
    text = cdef_text(inc / "pcs_config.h") + cdef_text(inc / "pcs_mpc.h")
    decls = re.sub(r"/\*.*?\*/", "", text, flags=re.S)
    assert not re.findall(r"\b(int|long|short|unsigned int|signed)\b(?!\d)", decls.replace("unsigned char", "")), \
        re.findall(r".*\b(?:int|long|short)\b.*", decls)
    assert "int32_t sqp_iter;" in decls and "uint32_t n_steps;" in decls and "#define PCS_API_VERSION_MAJOR" in text
