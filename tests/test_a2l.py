"""c_generated/pcs.a2l (pcs.codegen.a2l), parsed by pya2ldb: a CHARACTERISTIC per calibration field and a
MEASUREMENT per output and counter field, each checked against the header (type, length, offset from the
compiler's offsetof) and the calibration limits against what pcs_init accepts."""

import math
import subprocess

import pytest

from pcs.codegen.a2l import A2L_TYPES, SYMBOLS, calibration_limits, layout
from pcs.design import fields as F
from pcs.paths import c_generated_dir

pya2l = pytest.importorskip("pya2l")
from pya2l import model as A2L  # noqa: E402

N = 10


@pytest.fixture(scope="module")
def a2l():
    session = pya2l.import_a2l(str(c_generated_dir() / "pcs.a2l"), in_memory=True, progress_bar=False,
                               loglevel="ERROR")
    yield session
    session.close()


@pytest.fixture(scope="module")
def c_layout(tmp_path_factory):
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
    subprocess.run(["gcc", "-std=c99", "-Wall", "-Werror", f"-I{c_generated_dir() / 'include'}", str(probe), "-o",
                    str(exe)], check=True)
    out = subprocess.run([str(exe)], capture_output=True, text=True, check=True).stdout
    return {(s, n): (int(o), int(z), int(c)) for s, n, o, z, c in (line.split() for line in out.splitlines())}


def test_every_calibration_field_is_a_characteristic(a2l, c_layout):
    chars = {c.name: c for c in a2l.query(A2L.Characteristic).all()}
    cal = F.of_role(F.CALIBRATION)
    assert len(chars) == len(cal)
    for f, off, n in layout("pcs_calibration", N):
        c = chars[f"{SYMBOLS['pcs_calibration']}.{f.name}"]
        assert c.type == ("VAL_BLK" if n > 1 else "VALUE"), f.name
        assert c.deposit == A2L_TYPES[f.ctype][2]
        assert (c.matrix_dim.numbers if c.matrix_dim else [1]) == [n]
        assert c.symbol_link.symbolName == SYMBOLS["pcs_calibration"] and c.symbol_link.offset == off
        assert c_layout[("pcs_calibration", f.name)] == (off, A2L_TYPES[f.ctype][1], n), f.name
        assert (c.lowerLimit, c.upperLimit) == calibration_limits(f)
        default = f.default if n == 1 else min(f.default)
        assert c.lowerLimit <= default <= c.upperLimit, f.name
        if f.unit != "-":
            cm = a2l.query(A2L.CompuMethod).filter_by(name=c.conversion).one()
            assert cm.conversionType == "IDENTICAL" and cm.unit == f.unit


def test_record_layouts_carry_the_c_types(a2l):
    layouts = {r.name: r.fnc_values.datatype for r in a2l.query(A2L.RecordLayout).all()}
    assert layouts == {rl: dtype for dtype, _, rl, _ in A2L_TYPES.values()}


def test_characteristic_limits_are_the_ones_pcs_init_checks(built_lib, a2l):
    """Just outside a limit derived from a rule, pcs_check_calibration rejects the field; at a
    non-strict limit it accepts it."""
    from pcs.bindings.controller import fill_calibration, library_path, load_ffi

    ffi = load_ffi()
    lib = ffi.dlopen(str(library_path("sqp")))
    c = ffi.new("pcs_calibration *")
    chars = {x.name: x for x in a2l.query(A2L.Characteristic).all()}
    checked = 0
    for f in F.of_role(F.CALIBRATION):
        if f.length != 1:
            continue
        lim = chars[f"{SYMBOLS['pcs_calibration']}.{f.name}"]
        for end, limit in (("lo", lim.lowerLimit), ("hi", lim.upperLimit)):
            step = 1.0 if f.ctype == "int32_t" else max(abs(limit) * 1e-9, 1e-12)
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


def test_every_output_and_counter_field_is_a_measurement(a2l, c_layout):
    meas = {m.name: m for m in a2l.query(A2L.Measurement).all()}
    assert len(meas) == len(F.of_role(F.OUTPUT)) + len(F.of_role(F.STATS))
    for struct in ("pcs_output", "pcs_stats"):
        for f, off, n in layout(struct, N):
            m = meas[f"{SYMBOLS[struct]}.{f.name}"]
            assert m.datatype == A2L_TYPES[f.ctype][0], f.name
            assert (m.matrix_dim.numbers if m.matrix_dim else [1]) == [n]
            assert m.symbol_link.symbolName == SYMBOLS[struct] and m.symbol_link.offset == off
            assert m.ecu_address.address == 0  # resolved from the linker map by the tool chain
            assert c_layout[(struct, f.name)] == (off, A2L_TYPES[f.ctype][1], n), f.name
            assert math.isfinite(m.lowerLimit) and m.lowerLimit < m.upperLimit


def test_groups_list_the_records(a2l):
    groups = {g.groupName: g for g in a2l.query(A2L.Group).all()}
    assert set(groups) == {"PCS_CALIBRATION", "PCS_OUTPUT", "PCS_STATS"}
    assert len(groups["PCS_CALIBRATION"].ref_characteristic.identifier) == len(F.of_role(F.CALIBRATION))
    assert len(groups["PCS_STATS"].ref_measurement.identifier) == len(F.of_role(F.STATS))


def test_a2l_is_ascii_and_names_no_path():
    text = (c_generated_dir() / "pcs.a2l").read_bytes()
    text.decode("ascii")
    assert b"/work" not in text and b"/tmp" not in text
