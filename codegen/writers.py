"""Small functions that write C text.  No template engine: each returns a
string; :mod:`pcs.codegen.export` joins them into files.

Numbers are written with ``repr`` of the Python float (shortest round-trip
form), so the C holds exactly the double Python had.
"""

__all__ = [
    "c_number",
    "c_real",
    "c_define",
    "c_array",
    "c_struct",
    "c_enum",
    "c_comment",
    "guard",
]


def plain_number(x):
    """A number as a description file (A2L, FMI XML) writes it: whole values without a point, else repr."""
    x = float(x)
    return str(int(x)) if x.is_integer() and abs(x) < 1e15 else repr(x)


def c_number(x):
    """A C literal for a double (exact round trip) or an int."""
    if isinstance(x, bool):
        raise TypeError("bool is not a C number")
    if isinstance(x, int):
        return str(x)
    x = float(x)
    if x != x or x in (float("inf"), float("-inf")):
        raise ValueError(f"cannot write non-finite {x} as C")
    text = repr(x)
    if "e" not in text and "." not in text:
        text += ".0"
    return text


def c_define(name, value, comment=None):
    """``#define NAME value`` with an optional trailing comment."""
    line = f"#define {name} {value}"
    return line + (f" /* {comment} */" if comment else "")


def c_real(x):
    """A C constant of type ``pcs_real`` (a cast, so the float build converts it at compile time and
    ``-Wfloat-conversion`` stays quiet; the same value as :func:`c_number` in the double build)."""
    return f"(pcs_real){c_number(float(x))}"


def c_array(ctype, name, values, per_line=8, qualifier="const"):
    """A C array definition of numbers or string literals (``pcs_real`` elements as :func:`c_real`)."""
    num = c_real if ctype == "pcs_real" else c_number
    items = [v if isinstance(v, str) and v.startswith('"') else num(v) for v in values]
    rows = [", ".join(items[i:i + per_line]) for i in range(0, len(items), per_line)]
    body = ",\n    ".join(rows)
    return f"{qualifier} {ctype} {name}[{len(items)}] = {{\n    {body}\n}};"


def c_struct(name, fields, doc=None):
    """A ``typedef struct`` with documented fields.

    Parameters
    ----------
    name : str
        Type name.
    fields : sequence of (ctype, field, array_len_or_None, comment)
    doc : str, optional
        Comment above the struct.
    """
    lines = []
    if doc:
        lines.append(c_comment(doc))
    lines.append(f"typedef struct {name} {{")
    for ctype, fname, length, comment in fields:
        dim = f"[{length}]" if length is not None else ""
        tail = f" /* {comment} */" if comment else ""
        lines.append(f"    {ctype} {fname}{dim};{tail}")
    lines.append(f"}} {name};")
    return "\n".join(lines)


def c_enum(name, members, doc=None):
    """A C enum; members are (NAME, value, comment)."""
    lines = []
    if doc:
        lines.append(c_comment(doc))
    lines.append(f"enum {name} {{")
    for i, (mname, value, comment) in enumerate(members):
        comma = "," if i + 1 < len(members) else ""
        lines.append(f"    {mname} = {value}{comma} /* {comment} */")
    lines.append("};")
    return "\n".join(lines)


def c_comment(text):
    """A block comment; one `` * `` line per line of text."""
    body = "\n".join((" * " + line).rstrip() for line in text.strip("\n").split("\n"))
    return f"/*\n{body}\n */"


def guard(name, body, includes=()):
    """Wrap a header body in include guards and ``extern "C"`` (``includes``: system headers, before it)."""
    inc = "".join(f"#include <{h}>\n" for h in includes) + ("\n" if includes else "")
    return (
        f"#ifndef {name}\n#define {name}\n\n{inc}#ifdef __cplusplus\nextern \"C\" {{\n#endif\n\n"
        f"{body}\n\n#ifdef __cplusplus\n}}\n#endif\n\n#endif /* {name} */\n"
    )
