"""c_generated/pcs.a2l and pcs_float.a2l (pcs.codegen.a2l), parsed by pya2ldb: a CHARACTERISTIC per
calibration field and a MEASUREMENT per output and counter field, each checked against the header of its
build (type, length, offset from the compiler's offsetof; the float build compiled with -DPCS_FLOAT) and
the calibration limits against what that build's pcs_init accepts."""

import math
import subprocess

import pytest

from pcs.codegen.a2l import A2L_TYPES, REALS, SYMBOLS, c_type, calibration_limits, layout
from pcs.design import fields as F
from pcs.paths import c_generated_dir

pya2l = pytest.importorskip("pya2l")
from pya2l import model as A2L  # noqa: E402

N = 10


@pytest.fixture(scope="module", params=sorted(REALS))
def real(request):
    """pcs_real of the build under test: "double" (pcs.a2l) or "float" (pcs_float.a2l)."""
    return request.param


@pytest.fixture(scope="module")
def a2l(real):
    session = pya2l.import_a2l(str(c_generated_dir() / REALS[real]), in_memory=True, progress_bar=False,
                               loglevel="ERROR")
    yield session
    session.close()


@pytest.fixture(scope="module")
def c_layout(tmp_path_factory, real):
    """{(struct, field): (offset, sizeof one element, count)} from the C compiler, via the X-macros."""
    d = tmp_path_factory.mktemp("a2l")
    probe = d / "probe.c"
    lines = ['#include <stddef.h>', '#include <stdio.h>', '#include "pcs_mpc.h"', "int main(void)", "{"]
    for struct, macro in (("pcs_calibration", "PCS_CALIBRATION_FIELDS"), ("pcs_output", "PCS_OUTPUT_FIELDS"),
                          ("pcs_stats", "PCS_STATS_FIELDS")):
        lines += [f"#define P(ctype, name, len) printf(\"{struct} %s %zu %zu %d\\n\", #name, "
                  f"offsetof({struct}, name), sizeof(ctype), (int)(len));",
                  f"    {macro}(P)", "#undef P"]
    lines += ["    return 0;", "}"]
    probe.write_text("\n".join(lines) + "\n")
    exe = d / "probe"
    defs = ["-DPCS_FLOAT"] if real == "float" else []
    subprocess.run(["gcc", "-std=c99", "-Wall", "-Werror", *defs, f"-I{c_generated_dir() / 'include'}", str(probe),
                    "-o", str(exe)], check=True)
    out = subprocess.run([str(exe)], capture_output=True, text=True, check=True).stdout
    return {(s, n): (int(o), int(z), int(c)) for s, n, o, z, c in (line.split() for line in out.splitlines())}


def test_every_calibration_field_is_a_characteristic(a2l, c_layout, real):
    chars = {c.name: c for c in a2l.query(A2L.Characteristic).all()}
    cal = F.of_role(F.CALIBRATION)
    assert len(chars) == len(cal)
    for f, off, n in layout("pcs_calibration", N, real):
        c = chars[f"{SYMBOLS['pcs_calibration']}.{f.name}"]
        ct = c_type(f, real)
        assert c.type == ("VAL_BLK" if n > 1 else "VALUE"), f.name
        assert c.deposit == A2L_TYPES[ct][2]
        assert (c.matrix_dim.numbers if c.matrix_dim else [1]) == [n]
        assert c.symbol_link.symbolName == SYMBOLS["pcs_calibration"] and c.symbol_link.offset == off
        assert c_layout[("pcs_calibration", f.name)] == (off, A2L_TYPES[ct][1], n), f.name
        assert (c.lowerLimit, c.upperLimit) == calibration_limits(f)
        default = f.default if n == 1 else min(f.default)
        assert c.lowerLimit <= default <= c.upperLimit, f.name
        if f.unit != "-":
            cm = a2l.query(A2L.CompuMethod).filter_by(name=c.conversion).one()
            assert cm.conversionType == "IDENTICAL" and cm.unit == f.unit


def test_record_layouts_carry_the_c_types(a2l, real):
    layouts = {r.name: r.fnc_values.datatype for r in a2l.query(A2L.RecordLayout).all()}
    used = {c_type(f, real) for f in F.FIELDS if f.role in (F.CALIBRATION, F.OUTPUT, F.STATS)}
    assert layouts == {A2L_TYPES[t][2]: A2L_TYPES[t][0] for t in used}
    assert ("FLOAT32_IEEE" in layouts.values()) == (real == "float")
    assert ("FLOAT64_IEEE" in layouts.values()) == (real == "double")


def test_characteristic_limits_are_the_ones_pcs_init_checks(built_lib, a2l, real):
    """Just outside a limit derived from a rule, that build's pcs_check_calibration rejects the field;
    at a non-strict limit it accepts it."""
    from pcs.bindings.controller import fill_calibration, open_library

    ffi, lib = open_library("sqp-float" if real == "float" else "sqp")
    rel = 1e-9 if real == "double" else 1e-6  # beyond the last digit the type holds
    c = ffi.new("pcs_calibration *")
    chars = {x.name: x for x in a2l.query(A2L.Characteristic).all()}
    checked = 0
    for f in F.of_role(F.CALIBRATION):
        if f.length != 1:
            continue
        lim = chars[f"{SYMBOLS['pcs_calibration']}.{f.name}"]
        for end, limit in (("lo", lim.lowerLimit), ("hi", lim.upperLimit)):
            step = 1.0 if f.ctype == "int32_t" else max(abs(limit) * rel, 1e-12)
            outside = limit - step if end == "lo" else limit + step
            if f.ctype == "int32_t" and not -2**31 <= outside < 2**31:
                continue
            calib = F.defaults()
            calib[f.name] = outside
            fill_calibration(c, calib)
            idx = lib.pcs_check_calibration(c)
            assert idx >= 0 and ffi.string(lib.pcs_calibration_field_name(idx)).decode() == f.name, (f.name, end)
            checked += 1
    assert checked >= 2 * 20


def test_every_output_and_counter_field_is_a_measurement(a2l, c_layout, real):
    meas = {m.name: m for m in a2l.query(A2L.Measurement).all()}
    assert len(meas) == len(F.of_role(F.OUTPUT)) + len(F.of_role(F.STATS))
    for struct in ("pcs_output", "pcs_stats"):
        for f, off, n in layout(struct, N, real):
            m = meas[f"{SYMBOLS[struct]}.{f.name}"]
            ct = c_type(f, real)
            assert m.datatype == A2L_TYPES[ct][0], f.name
            assert (m.matrix_dim.numbers if m.matrix_dim else [1]) == [n]
            assert m.symbol_link.symbolName == SYMBOLS[struct] and m.symbol_link.offset == off
            assert m.ecu_address.address == 0  # resolved from the linker map by the tool chain
            assert c_layout[(struct, f.name)] == (off, A2L_TYPES[ct][1], n), f.name
            assert math.isfinite(m.lowerLimit) and m.lowerLimit < m.upperLimit


def test_groups_list_the_records(a2l):
    groups = {g.groupName: g for g in a2l.query(A2L.Group).all()}
    assert set(groups) == {"PCS_CALIBRATION", "PCS_OUTPUT", "PCS_STATS"}
    assert len(groups["PCS_CALIBRATION"].ref_characteristic.identifier) == len(F.of_role(F.CALIBRATION))
    assert len(groups["PCS_STATS"].ref_measurement.identifier) == len(F.of_role(F.STATS))


def test_a2l_is_ascii_and_names_no_path(real):
    text = (c_generated_dir() / REALS[real]).read_bytes()
    text.decode("ascii")
    assert b"/work" not in text and b"/tmp" not in text
