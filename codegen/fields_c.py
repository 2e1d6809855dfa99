"""Render the field table (:mod:`pcs.design.fields`) into C.

Small writer functions, one per piece: the records of ``pcs_config.h``, the
range and parameter-offset macros, and the code of ``pcs_fields.c`` (default
calibration, ``pcs_check_calibration``, the measurement and preview checks,
the parameter packing).  The Python side of the same table is
:func:`pcs.design.fields.check_calibration` and
:func:`pcs.design.fields.pack_params`: both walk the same rows in the same
order.
"""

from pcs.codegen import writers as w
from pcs.design import fields as F

__all__ = ["c_name", "records", "calibration_index_enum", "range_macros", "param_offset_macros",
           "field_list_macro", "fields_source", "RECORDS"]

#: C record per role: (struct name, role, variable name in the generated code, doc).
RECORDS = (
    ("pcs_calibration", F.CALIBRATION, "c", "Runtime calibration (pcs_default_calibration gives the generation-time "
                                            "values; pcs_init checks the rules of design/fields.py)."),
    ("pcs_measurement", F.MEASUREMENT, "m", "What the controller measures at each control step."),
    ("pcs_preview", F.PREVIEW, "pv", "Previews over the horizon, stages 0..N_p."),
    ("pcs_output", F.OUTPUT, "out", "Result of one control step."),
    ("pcs_stats", F.STATS, "s", "Counters since pcs_init (pcs_get_stats)."),
)

_OPS_C = {">": ">", ">=": ">=", "<": "<", "<=": "<="}


def c_name(name):
    """Upper-case macro stem of a field name (``W_bl_kgps`` -> ``W_BL_KGPS``)."""
    return name.upper()


def _dim(f):
    return None if f.length == 1 else F.SIZES[f.length][0]


def records():
    """The four records, as C typedefs (list of str)."""
    out = []
    for struct, role, _, doc in RECORDS:
        rows = []
        for f in F.of_role(role):
            unit = f" [{f.unit}]" if f.unit != "-" else ""
            extra = ""
            if f.range is not None:
                extra = f"; range {w.c_number(f.range[0])}..{w.c_number(f.range[1])}"
            rows.append((f.ctype, f.name, _dim(f), f"{f.doc}{unit}{extra}"))
        out.append(w.c_struct(struct, rows, doc))
    return out


def calibration_index_enum():
    """``enum pcs_calibration_field``: the index pcs_check_calibration returns."""
    cal = F.of_role(F.CALIBRATION)
    members = [(f"PCS_CALIB_{c_name(f.name)}", i, f.name) for i, f in enumerate(cal)]
    return w.c_enum("pcs_calibration_field", members,
                    "Calibration fields, as returned by pcs_check_calibration (-1: accepted).")


def field_list_macro(struct, role):
    """``#define PCS_<RECORD>_FIELDS(X)``: an X-macro ``X(ctype, name, length)`` over a record's fields,
    in struct order, for C code that walks a record field by field (a parser, a logger)."""
    rows = [f"X({f.ctype}, {f.name}, {_dim(f) or 1})" for f in F.of_role(role)]
    name = f"PCS_{struct[len('pcs_'):].upper()}_FIELDS(X)"
    return (f"/* {struct}, field by field: X(ctype, name, length), in struct order */\n#define {name} \\\n    "
            + " \\\n    ".join(rows))


def range_macros():
    """``#define PCS_RANGE_<NAME>_LO/HI`` of every measurement and preview field."""
    lines = []
    for f in F.FIELDS:
        if f.range is None:
            continue
        for end, value in (("LO", f.range[0]), ("HI", f.range[1])):
            lines.append(w.c_define(f"PCS_RANGE_{c_name(f.name)}_{end}", f"({w.c_number(value)})",
                                    f"{f.name}: physical range, {f.unit}"))
    return lines


def param_offset_macros(problem):
    """``#define PCS_P_<NAME> offset`` of every parameter of the NLP."""
    return [w.c_define(f"PCS_P_{c_name(name)}", off, f"parameter offset of {name} ({n})")
            for name, (off, n) in problem.param_offsets.items()]


def _rhs(rule, var, f=None):
    if isinstance(rule.rhs, F.Ref):
        return f"{var}->{rule.rhs.name}"
    if f is not None and f.ctype == "int32_t" and not isinstance(rule.rhs, F.RangeOf) \
            and float(rule.rhs).is_integer():
        return str(int(rule.rhs))
    # a real constant compared in pcs_real, so the float build does no double arithmetic
    if isinstance(rule.rhs, F.RangeOf):
        return f"(pcs_real)PCS_RANGE_{c_name(rule.rhs.name)}_{rule.rhs.end.upper()}"
    return w.c_real(rule.rhs)


def _default(f, value):
    if f.length != 1:
        return "{" + ", ".join(w.c_real(x) for x in value) + "}"
    if f.ctype == "int32_t":
        return str(int(value))
    return w.c_real(value)


def _check_calibration():
    cal = F.of_role(F.CALIBRATION)
    body = ["    if (c == NULL) {", "        return -1; /* NULL: the defaults */", "    }",
            "    /* every value finite and of bounded magnitude (also keeps it inside float range) */"]
    for f in cal:
        idx = f"PCS_CALIB_{c_name(f.name)}"
        lim = w.c_real(f.abs_max)
        if f.length != 1:
            body += [f"    for (i = 0; i < {_dim(f)}; ++i) {{",
                     f"        if (!finite_abs(c->{f.name}[i], {lim})) {{", f"            return {idx};",
                     "        }", "    }"]
        elif f.ctype == "int32_t":  # always finite: the magnitude limit only
            ilim = int(min(f.abs_max, 2**31 - 1))
            body += [f"    if (c->{f.name} > {ilim} || c->{f.name} < -{ilim}) {{", f"        return {idx};", "    }"]
        else:
            body += [f"    if (!finite_abs(c->{f.name}, {lim})) {{", f"        return {idx};", "    }"]
    body.append("    /* the rules of design/fields.py, in table order */")
    for f in cal:
        idx = f"PCS_CALIB_{c_name(f.name)}"
        conds = [f"c->{f.name} {_OPS_C[r.op]} {_rhs(r, 'c', f)}" for r in f.rules]
        for cond, r in zip(conds, list(f.rules) + [None]):
            why = f" /* {r.why} */" if r is not None and r.why else ""
            body += [f"    if (!({cond})) {{{why}", f"        return {idx};", "    }"]
    body.append("    return -1;")
    return "int32_t pcs_check_calibration(const pcs_calibration *c)\n{\n" + "\n".join(_declare_i(body)) + "\n}"


def _declare_i(body):
    """Prepend ``int i;`` when the body loops."""
    return (["    int i;"] if any("for (i = 0" in line for line in body) else []) + body


def _range_check(f, expr):
    cn = c_name(f.name)
    return f"in_range({expr}, (pcs_real)PCS_RANGE_{cn}_LO, (pcs_real)PCS_RANGE_{cn}_HI)"


def _measurement_ok():
    conds = [_range_check(f, f"m->{f.name}") for f in F.of_role(F.MEASUREMENT)]
    return ("int pcs_measurement_ok(const pcs_measurement *m)\n{\n    return "
            + " &&\n           ".join(conds) + ";\n}")


def _preview_ok():
    prev = F.of_role(F.PREVIEW)
    body = ["    int i;", "    for (i = 0; i < PCS_NPREV; ++i) {"]
    conds = [_range_check(f, f"pv->{f.name}[i]") for f in prev]
    body += ["        if (!(" + " &&\n              ".join(conds) + ")) {", "            return 0;", "        }"]
    for f in prev:
        for r in f.rules:
            why = f" /* {r.why} */" if r.why else ""
            first = f"i >= {r.first} && " if r.first else ""
            body += [f"        if ({first}!(pv->{f.name}[i] {_OPS_C[r.op]} {_rhs(r, 'c')})) {{{why}",
                     "            return 0;", "        }"]
    body += ["    }"]
    if not any(isinstance(r.rhs, F.Ref) for f in prev for r in f.rules):
        body.append("    (void)c;")
    body.append("    return 1;")
    return ("int pcs_preview_ok(const pcs_preview *pv, const pcs_calibration *c)\n{\n" + "\n".join(body) + "\n}")


def _pack(role, var):
    lines = []
    for f in F.of_role(role):
        if not f.param:
            continue
        off = f"PCS_P_{c_name(f.name)}"
        cast = "" if f.ctype == "pcs_real" else "(pcs_real)"
        if f.length != 1:
            lines += [f"    for (i = 0; i < {_dim(f)}; ++i) {{",
                      f"        p[{off} + i] = {cast}{var}->{f.name}[i];", "    }"]
        else:
            lines.append(f"    p[{off}] = {cast}{var}->{f.name};")
    return lines


def _pack_calibration():
    body = _declare_i(_pack(F.CALIBRATION, "c"))
    return "void pcs_pack_calibration(pcs_real *p, const pcs_calibration *c)\n{\n" + "\n".join(body) + "\n}"


def _pack_step():
    state = [f for f in F.of_role(F.STATE) if f.param]
    args = "".join(f", pcs_real {f.name}" for f in state)
    body = _pack(F.MEASUREMENT, "m")
    body += [f"    p[PCS_P_{c_name(f.name)}] = {f.name};" for f in state]
    body = _declare_i(body + _pack(F.PREVIEW, "pv"))
    return (f"void pcs_pack_step(pcs_real *p, const pcs_measurement *m, const pcs_preview *pv{args})\n{{\n"
            + "\n".join(body) + "\n}")


def _neutral_inputs():
    body = []
    for f in F.of_role(F.MEASUREMENT):
        if f.neutral is not None:
            body.append(f"    m->{f.name} = {w.c_real(f.neutral)};")
    for f in F.of_role(F.PREVIEW):
        if f.neutral is not None:
            body += [f"    for (i = 0; i < {_dim(f)}; ++i) {{", f"        pv->{f.name}[i] = {w.c_real(f.neutral)};",
                     "    }"]
    body = _declare_i(body)
    head = ["void pcs_neutral_inputs(pcs_measurement *m, pcs_preview *pv)", "{",
            "    if (m == NULL || pv == NULL) {", "        return;", "    }"]
    return "\n".join(head + body + ["}"])


def fields_source(problem):
    """The text of ``pcs_fields.c``; the default calibration is ``problem.calibration()``."""
    cal = F.of_role(F.CALIBRATION)
    defaults = problem.calibration()
    names = ",\n    ".join(f'"{f.name}"' for f in cal)
    parts = [
        w.c_comment("pcs_fields.c - rendered by `pcs codegen` from the field table, design/fields.py; do not edit.\n"
                    "Default calibration, calibration rules, measurement and preview checks, parameter packing."),
        "#include <math.h>\n#include <stddef.h>\n\n#include \"pcs_internal.h\"",
        "const pcs_calibration pcs_calibration_default = {\n    "
        + ",\n    ".join(f"{_default(f, defaults[f.name])} /* {f.name} */" for f in cal) + "\n};",
        f"static const char *const pcs_calibration_field_names[PCS_NCALIB] = {{\n    {names}\n}};",
        "static int finite_abs(pcs_real x, pcs_real limit)\n{\n    return isfinite(x) && PCS_FABS(x) <= limit;\n}",
        "static int in_range(pcs_real x, pcs_real lo, pcs_real hi)\n{\n    return isfinite(x) && x >= lo && x <= hi;\n}",
        "const char *pcs_calibration_field_name(int32_t field)\n{\n"
        "    return field >= 0 && field < PCS_NCALIB ? pcs_calibration_field_names[field] : \"unknown field\";\n}",
        _check_calibration(),
        _measurement_ok(),
        _preview_ok(),
        _pack_calibration(),
        _pack_step(),
        _neutral_inputs(),
    ]
    return "\n\n".join(parts) + "\n"
