"""Render the field table into an A2L (ASAM MCD-2 MC, ASAP2 1.71) description of the controller.

``c_generated/pcs.a2l`` (the double build) and ``c_generated/pcs_float.a2l`` (the single-precision
build, ``-DPCS_FLOAT``: its ``pcs_real`` fields are ``FLOAT32_IEEE``) let a calibration tool (INCA, CANape, ...) see and tune the controller's
runtime calibration and measure its outputs over XCP/CCP, once the ECU application keeps them in
three global objects (the library itself has no globals: the caller owns every record):

``pcs_a2l_calibration`` (``pcs_calibration``)
    the calibration the application passes to ``pcs_init``: one CHARACTERISTIC per field
    (``VALUE`` or ``VAL_BLK`` with ``MATRIX_DIM``), its C type (``FLOAT64_IEEE`` or ``FLOAT32_IEEE``,
    ``SLONG``), unit,
    and limits from the rules ``pcs_init`` checks (:func:`calibration_limits`);
``pcs_a2l_output`` (``pcs_output``)
    the last step's result: one MEASUREMENT per field;
``pcs_a2l_stats`` (``pcs_stats``)
    the counters (``pcs_get_stats`` each step): one MEASUREMENT per field.

Addresses are symbolic: each object carries ``SYMBOL_LINK "<symbol>" <offset>`` and the address
``0x0``, for the tool chain's address updater to resolve from the linker map (or ELF). Offsets
follow the C layout rules both targets use (natural alignment: x86-64 SysV and ARM AAPCS);
``tests/test_a2l.py`` compares every one with the compiler's ``offsetof``.

Limits are inclusive, as A2L's are: a strict rule (``> 0``) gives the lower limit 0, and rules
between two fields (``W_bl_min_kgps <= W_bl_max_kgps``) are left to ``pcs_init``, which rejects
a calibration that breaks them (the application keeps its previous calibration then).
"""

import re

from pcs.codegen.fields_c import RECORDS
from pcs.codegen.writers import plain_number
from pcs.design import fields as F

__all__ = ["SYMBOLS", "A2L_TYPES", "REALS", "c_type", "layout", "calibration_limits", "a2l_text"]

#: The application's global object of each record the A2L describes.
SYMBOLS = {"pcs_calibration": "pcs_a2l_calibration", "pcs_output": "pcs_a2l_output", "pcs_stats": "pcs_a2l_stats"}

#: C type -> (A2L data type, size and alignment in bytes, record layout, A2L format).
A2L_TYPES = {
    "double": ("FLOAT64_IEEE", 8, "RL_FLOAT64", "%12.6"),
    "float": ("FLOAT32_IEEE", 4, "RL_FLOAT32", "%12.6"),
    "int32_t": ("SLONG", 4, "RL_SLONG", "%11.0"),
    "uint32_t": ("ULONG", 4, "RL_ULONG", "%11.0"),
}
_INT_RANGE = {"int32_t": (-2**31, 2**31 - 1), "uint32_t": (0, 2**32 - 1)}
#: Display limits of a real measurement (outputs have no range of their own).
_MEAS_ABS_MAX = 1e12


#: ``pcs_real`` of each build: the A2L file that describes it.
REALS = {"double": "pcs.a2l", "float": "pcs_float.a2l"}


def c_type(f, real):
    """The C type of field ``f`` in the build whose ``pcs_real`` is ``real`` ("double" or "float")."""
    if real not in REALS:
        raise ValueError(f"real must be one of {sorted(REALS)}, got {real!r}")
    return real if f.ctype == "pcs_real" else f.ctype


def _role(struct):
    return next(role for s, role, _, _ in RECORDS if s == struct)


def layout(struct, N, real="double"):
    """``[(field, offset_bytes, count)]`` of a record, in struct order (natural alignment), in the
    build whose ``pcs_real`` is ``real``."""
    out, off = [], 0
    for f in F.of_role(_role(struct)):
        size = A2L_TYPES[c_type(f, real)][1]
        off = -(-off // size) * size
        n = F.length(f, N)
        out.append((f, off, n))
        off += size * n
    return out


def calibration_limits(f):
    """Inclusive (lower, upper) of a calibration field: its numeric rules and ranges, else +-abs_max."""
    lo, hi = -float(f.abs_max), float(f.abs_max)
    for r in f.rules:
        if isinstance(r.rhs, F.Ref):
            continue  # between two fields: pcs_init's
        if isinstance(r.rhs, F.RangeOf):
            rng = F.field(r.rhs.name).range
            value = rng[0] if r.rhs.end == "lo" else rng[1]
        else:
            value = float(r.rhs)
        if r.op in (">", ">="):
            lo = max(lo, value)
        else:
            hi = min(hi, value)
    if f.ctype in _INT_RANGE:
        ilo, ihi = _INT_RANGE[f.ctype]
        lo, hi = max(lo, ilo), min(hi, ihi)
    return lo, hi


def _text(s):
    """An A2L string: ASCII, no double quotes."""
    s = s.replace('"', "'").replace("\\", "/")
    return s.encode("ascii", "replace").decode("ascii")


def _cm_name(unit):
    return "CM_" + (re.sub(r"[^A-Za-z0-9]+", "_", unit).strip("_") or "1") if unit != "-" else "CM_1"


def _compu_methods(records):
    units = {}
    for _, fields in records:
        for f, _, _ in fields:
            name = _cm_name(f.unit)
            if name in units and units[name] != f.unit:
                name = f"{name}_{len(units)}"
            units.setdefault(name, f.unit)
    lines = []
    for name in sorted(units):
        unit = "" if units[name] == "-" else _text(units[name])
        lines += [f'    /begin COMPU_METHOD {name} "{unit or "dimensionless"}"',
                  f'      IDENTICAL "%12.6" "{unit}"', "    /end COMPU_METHOD"]
    return lines, {u: n for n, u in units.items()}


def a2l_text(problem, version, real="double"):
    """The text of ``pcs.a2l`` (``real="double"``) or ``pcs_float.a2l`` (``"float"``) for ``problem``
    (its horizon sets the array lengths); ``version`` is the API version (``"3.0.0"``), written in the
    HEADER."""
    N = problem.N
    records = [(s, layout(s, N, real)) for s in SYMBOLS]
    build = "double build" if real == "double" else "single-precision build (-DPCS_FLOAT)"
    cms, cm_of = _compu_methods(records)
    out = ["ASAP2_VERSION 1 71",
           '/begin PROJECT PCS "Precision Cooling Strategy NMPC (Wang et al., IEEE CCTA 2019), code-generated"',
           f'  /begin HEADER "Generated by pcs codegen from design/fields.py for the {build}; do not edit"',
           f'    VERSION "{version}"', "    PROJECT_NO PCS", "  /end HEADER",
           '  /begin MODULE PCS_CONTROLLER "pcs controller: calibration pcs_a2l_calibration, output '
           'pcs_a2l_output, counters pcs_a2l_stats (the application\'s globals)"',
           '    /begin MOD_COMMON "little-endian, natural alignment (x86-64, ARM Cortex-M)"',
           "      BYTE_ORDER MSB_LAST", "      ALIGNMENT_BYTE 1", "      ALIGNMENT_WORD 2", "      ALIGNMENT_LONG 4",
           "      ALIGNMENT_FLOAT32_IEEE 4", "      ALIGNMENT_FLOAT64_IEEE 8", "    /end MOD_COMMON"]
    used = {c_type(f, real) for _, fields in records for f, _, _ in fields}
    for ctype in sorted(used):
        dtype, _, rl, _ = A2L_TYPES[ctype]
        out += [f"    /begin RECORD_LAYOUT {rl}", f"      FNC_VALUES 1 {dtype} COLUMN_DIR DIRECT",
                "    /end RECORD_LAYOUT"]
    out += cms
    groups = {}
    for struct, fields in records:
        sym = SYMBOLS[struct]
        names = []
        for f, off, n in fields:
            dtype, _, rl, fmt = A2L_TYPES[c_type(f, real)]
            name = f"{sym}.{f.name}"
            names.append(name)
            unit = "" if f.unit == "-" else f" [{_text(f.unit)}]"
            doc = _text(f"{f.doc}{unit}")
            dim = [f"      MATRIX_DIM {n}"] if n > 1 else []
            link = [f'      SYMBOL_LINK "{sym}" {off}']
            if struct == "pcs_calibration":
                lo, hi = calibration_limits(f)
                kind = "VAL_BLK" if n > 1 else "VALUE"
                out += [f'    /begin CHARACTERISTIC {name} "{doc}"',
                        f"      {kind} 0x0 {rl} 0 {cm_of[f.unit]} {plain_number(lo)} {plain_number(hi)}",
                        f'      FORMAT "{fmt}"', *dim, *link, "    /end CHARACTERISTIC"]
            else:
                lo, hi = _INT_RANGE.get(f.ctype, (-_MEAS_ABS_MAX, _MEAS_ABS_MAX))
                out += [f'    /begin MEASUREMENT {name} "{doc}"',
                        f"      {dtype} {cm_of[f.unit]} 0 0 {plain_number(lo)} {plain_number(hi)}",
                        "      ECU_ADDRESS 0x0", f'      FORMAT "{fmt}"', *dim, *link, "    /end MEASUREMENT"]
        groups[struct] = names
    for struct, names in groups.items():
        ref = "REF_CHARACTERISTIC" if struct == "pcs_calibration" else "REF_MEASUREMENT"
        out += [f'    /begin GROUP {struct.upper()} "{struct}: the record {SYMBOLS[struct]}"', "      ROOT",
                f"      /begin {ref}", *[f"        {n}" for n in names], f"      /end {ref}", "    /end GROUP"]
    out += ["  /end MODULE", "/end PROJECT", ""]
    return "\n".join(out)
