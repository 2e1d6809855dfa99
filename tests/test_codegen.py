"""Generation is deterministic, committed and self-contained."""

import json
import re
import subprocess

import casadi as ca

from pcs.codegen import writers
from pcs.codegen.export import check, render
from pcs.paths import c_generated_dir


def test_regeneration_is_byte_identical(tmp_path, problem):
    a, b = tmp_path / "a", tmp_path / "b"
    a.mkdir()
    b.mkdir()
    files = render(problem, a)
    render(problem, b)
    for name in files:
        assert (a / name).read_bytes() == (b / name).read_bytes(), name


def test_committed_c_generated_is_up_to_date(problem):
    assert check(problem) == []


def test_no_absolute_paths_or_timestamps():
    for path in (p for p in c_generated_dir().rglob("*") if p.is_file()):
        text = path.read_text()
        assert "/work/" not in text and "/tmp/" not in text and "/root" not in text, path.name
        assert not re.search(r"\b20\d\d-\d\d-\d\d[ T]\d\d:\d\d", text), path.name


def test_manifest_records_versions_and_hashes(problem):
    m = json.loads((c_generated_dir() / "manifest.json").read_text())
    assert m["casadi_version"] == ca.__version__ == "3.8.2"
    assert m["problem_digest"] == problem.digest()
    assert m["files"]["include/pcs_mpc.h"]["source"] == "codegen/c/include/pcs_mpc.h"
    assert m["files"]["src/pcs_nlp_funcs.c"]["source"] == "generated"


def test_header_sizes_follow_the_problem(problem):
    h = (c_generated_dir() / "include" / "pcs_config.h").read_text()
    assert "#define PCS_NP 10 " in h and "#define PCS_NV 20 " in h
    private = (c_generated_dir() / "src" / "pcs_problem.h").read_text()
    assert "#define PCS_NG 30 " in private and f"#define PCS_NPARAM {problem.n_param} " in private


def test_writers_round_trip_doubles():
    for x in (0.1, -1.121, 1e-20, 1e20, 3.0):
        assert float(writers.c_number(x)) == x
    assert writers.c_number(3) == "3"


def test_c_generated_builds_on_its_own(tmp_path):
    """The ECU deliverable builds from its own folder and its smoke test passes."""
    build = tmp_path / "build"
    subprocess.run(["cmake", "-S", str(c_generated_dir()), "-B", str(build)], check=True, capture_output=True)
    subprocess.run(["cmake", "--build", str(build), "-j", "2"], check=True, capture_output=True)
    out = subprocess.run(["ctest", "--test-dir", str(build), "--output-on-failure"], capture_output=True, text=True)
    assert out.returncode == 0, out.stdout + out.stderr
    assert "100% tests passed" in out.stdout
    # the test-only fault hook is not in the deliverable's build (PCS_TEST_HOOKS is OFF there)
    from pcs.bindings.controller import init_workspace, load_ffi

    ffi = load_ffi()
    lib = ffi.dlopen(str(build / "libpcs_sqp.so"))
    ws = ffi.new("pcs_workspace *")
    assert init_workspace(ffi, lib, ws, ffi.NULL, "sqp") == 0
    assert lib.pcs_inject_solver_failure(ws, 3) == -1


def test_ipopt_driver_compiles_against_both_ipopt_c_apis():
    """The type shim: Debian's 3.11 (coin/, Index/Number/Bool) and 3.14 (coin-or/,
    ipindex/ipnumber/bool, shipped with the casadi wheel's headers)."""
    import os

    import casadi

    inc314 = os.path.join(os.path.dirname(casadi.__file__), "include", "coin-or")
    flags = ["gcc", "-std=c99", "-Wall", "-Wextra", "-pedantic", "-Werror", "-fsyntax-only",
             "-Wno-unused-parameter", f"-I{c_generated_dir() / 'include'}", f"-I{c_generated_dir() / 'src'}"]
    src = str(c_generated_dir() / "src" / "pcs_ipopt.c")
    for inc in ("/usr/include/coin", inc314):
        proc = subprocess.run(flags + [f"-I{inc}", src], capture_output=True, text=True)
        assert proc.returncode == 0, (inc, proc.stderr)


def test_workspace_storage_holds_the_private_state_tightly(tmp_path):
    """PCS_WORKSPACE_BYTES (pcs_config.h) bounds sizeof(pcs_ws) (src/pcs_internal.h) with < 2 % slack."""
    probe = tmp_path / "probe.c"
    probe.write_text('#include <stdio.h>\n#include "pcs_internal.h"\n'
                     'int main(void) { printf("%zu %zu %d\\n", sizeof(pcs_ws), sizeof(pcs_workspace), '
                     'PCS_WORKSPACE_BYTES); return 0; }\n')
    inc = [f"-I{c_generated_dir() / 'include'}", f"-I{c_generated_dir() / 'src'}"]
    for flags in ([], ["-DPCS_FLOAT"]):
        exe = tmp_path / "probe"
        subprocess.run(["gcc", "-std=c99", *flags, *inc, str(probe), "-o", str(exe)], check=True)
        used, storage, declared = (int(x) for x in subprocess.run([str(exe)], capture_output=True,
                                                                   text=True, check=True).stdout.split())
        assert storage == declared and used <= declared
        if not flags:
            assert declared - used < 0.02 * declared, (used, declared)


def test_default_calibration_follows_the_problem(tmp_path):
    """pcs_default_calibration is the exported problem's calibration: its preset and its overrides."""
    from pcs.design.presets import load_preset
    from pcs.design.problem import MpcProblem

    render(MpcProblem(gamma_preset="plant", calib={"T_targ_max_C": 8.0}), tmp_path)
    text = (tmp_path / "src" / "pcs_fields.c").read_text()
    assert "8.0 /* T_targ_max_C */" in text
    assert "{" + ", ".join(writers.c_real(g) for g in load_preset("plant")) + "} /* gamma */" in text


def test_real_literals_casts_constants_and_maps_math_calls_outside_comments_and_strings():
    from pcs.codegen.export import real_literals

    src = ('#include <math.h>\n/* CasADi 3.8.2: sqrt(x) 1.5 */\nstatic const char *s = "pow(2.5)";\n'
           "a1=(2.*a0); a2=(1./a1); a3=1.0000000000000000e-03; a4=sqrt(a3); a5=pow (a4,a1);\n"
           "a6=casadi_fmin(a5,a4); a7=arg[1][26]; a8={1., -2.5E+10}; return fmax(x, y);\n")
    out = real_literals(src)
    assert "/* CasADi 3.8.2: sqrt(x) 1.5 */" in out and '"pow(2.5)"' in out  # comments and strings kept
    assert "a1=((casadi_real)2.*a0); a2=((casadi_real)1./a1); a3=(casadi_real)1.0000000000000000e-03;" in out
    assert "a4=PCS_MATH(sqrt)(a3); a5=PCS_MATH(pow) (a4,a1);" in out
    assert "a6=casadi_fmin(a5,a4); a7=arg[1][26]; a8={(casadi_real)1., -(casadi_real)2.5E+10};" in out
    assert "return PCS_MATH(fmax)(x, y);" in out and "#define PCS_MATH(name) name##f" in out
    import pytest

    from pcs.errors import BuildError

    with pytest.raises(BuildError, match="math.h"):
        real_literals("int x;\n")


def test_casadi_helpers_get_internal_linkage():
    """CasADi's scalar helpers become static (inlined in the position-independent libraries: about 1,000
    instructions an SQP evaluation, docs/solver.md); the committed generated file has no external one."""
    import re

    import pytest

    from pcs.codegen.export import internal_helpers
    from pcs.errors import BuildError
    from pcs.paths import c_generated_dir

    src = ("casadi_real casadi_sq(casadi_real x) { return x*x;}\n\ncasadi_real casadi_fmax(casadi_real x, "
           "casadi_real y) {\n  return x>y ? x : y;\n}\n  a1=casadi_sq(a0);\n")
    out = internal_helpers(src)
    assert out.count("static casadi_real casadi_") == 2 and "a1=casadi_sq(a0);" in out
    with pytest.raises(BuildError, match="casadi_sq"):
        internal_helpers("int x;\n")
    text = (c_generated_dir() / "src" / "pcs_nlp_funcs.c").read_text()
    assert "static casadi_real casadi_sq(" in text
    assert not re.search(r"^casadi_real casadi_", text, re.M)


def test_the_float_build_does_no_double_arithmetic(tmp_path):
    """-DPCS_FLOAT: no float is promoted to double anywhere in the step path's C (hand-written, rendered
    and CasADi's), and no double is declared in the hand-written step path.  .ci/cross checks the linked
    result on Cortex-M4F (no __aeabi_d* helper)."""
    src = c_generated_dir() / "src"
    files = ["pcs_common.c", "pcs_sqp.c", "pcs_qp.c", "pcs_fields.c", "pcs_problem_data.c", "pcs_nlp_funcs.c"]
    for name in files:
        r = subprocess.run(["gcc", "-std=c99", "-O1", "-DPCS_FLOAT", "-Dcasadi_real=float", "-Wdouble-promotion",
                            "-Werror=double-promotion", f"-I{c_generated_dir() / 'include'}", f"-I{src}", "-c",
                            str(src / name), "-o", str(tmp_path / (name + ".o"))], capture_output=True, text=True)
        assert r.returncode == 0, r.stderr[-2000:]
    for name in ("pcs_common.c", "pcs_sqp.c", "pcs_qp.c", "pcs_fields.c", "pcs_internal.h"):
        code = re.sub(r"/\*.*?\*/", "", (src / name).read_text(), flags=re.S)
        code = code.replace("extern const double pcs_ipopt_tol;", "")  # Ipopt's own (a double-only backend)
        assert not re.search(r"\bdouble\b", code), name
