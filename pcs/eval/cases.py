"""Batch solving of MPC cases from JSON Lines (``pcs mpc-solve``).

Input: one JSON object per line with the measurement fields of
:mod:`pcs.design.fields` (``T_evap_C``, ``W_bl_kgps``, ``T_cab_C``,
``T_amb_C``, ``COP``: numbers), the preview fields (``P_targ_W``, ``beta``,
``T_evap_max_C``: lists of N_p + 1 numbers) and optional ``gamma`` (7
numbers; default: the active preset).  Blank lines are skipped.  Each case
is solved from a cold start (cases are independent).  Output: one JSON
object per case with ``line``, :data:`OUTPUT_KEYS` and ``solve_time_s``; a
malformed line yields ``{"line": n, "error": "..."}`` naming the field, and
the other lines are still solved.
"""

import json
import math
from pathlib import Path

from pcs.design import fields as F
from pcs.errors import InputFileError

__all__ = ["parse_case", "iter_cases", "solve_cases", "OUTPUT_KEYS"]

_SCALARS = F.names(F.MEASUREMENT)
_LISTS = F.names(F.PREVIEW)
#: Output fields written per case (names of the field table).
OUTPUT_KEYS = ("dW_bl_kgps", "T_evap_targ_C", "dW_plan_kgps", "T_evap_targ_plan_C", "DACP_pred_W", "cost_W",
               "status", "iterations")


def _number(x):
    """A JSON number that is a finite-or-infinite double (huge integers are not)."""
    if isinstance(x, bool) or not isinstance(x, (int, float)):
        return False
    try:
        float(x)
    except OverflowError:
        return False
    return True


def parse_case(text, n):
    """Parse one JSON line into ``(meas, preview, gamma_or_None)``.

    Raises
    ------
    ValueError
        Not JSON, not an object, a missing/non-numeric field, a list of the
        wrong length; the message names the field.
    """
    try:
        obj = json.loads(text)
    except json.JSONDecodeError as exc:
        raise ValueError(f"not valid JSON ({exc.msg} at column {exc.colno})") from None
    if not isinstance(obj, dict):
        raise ValueError("expected a JSON object")
    unknown = sorted(set(obj) - set(_SCALARS) - set(_LISTS) - {"gamma"})
    if unknown:
        raise ValueError(f"unknown field {unknown[0]!r}")
    meas = {}
    for key in _SCALARS:
        if key not in obj and F.field(key).neutral is not None:
            meas[key] = F.field(key).neutral  # an economic-mode input left out
            continue
        if key not in obj:
            raise ValueError(f"missing field {key!r}")
        if not _number(obj[key]):
            raise ValueError(f"field {key!r}: expected a number, got {obj[key]!r}")
        meas[key] = float(obj[key])
    preview = {}
    for key in _LISTS:
        if key not in obj and F.field(key).neutral is not None:
            preview[key] = F.neutral_value(key, n)  # an economic-mode input left out
            continue
        if key not in obj:
            raise ValueError(f"missing field {key!r}")
        val = obj[key]
        if not isinstance(val, list) or not all(_number(x) for x in val):
            raise ValueError(f"field {key!r}: expected a list of numbers")
        if len(val) != n + 1:
            raise ValueError(f"field {key!r}: expected {n + 1} values (N_p + 1), got {len(val)}")
        preview[key] = [float(x) for x in val]
    gamma = None
    if "gamma" in obj:
        g = obj["gamma"]
        if not isinstance(g, list) or len(g) != 7 or not all(_number(x) and math.isfinite(x) for x in g):
            raise ValueError("field 'gamma': expected a list of 7 finite numbers")
        gamma = tuple(float(x) for x in g)
    return meas, preview, gamma


def iter_cases(path):
    """Yield ``(line_number, text)`` of the non-blank lines of a cases file.

    Raises
    ------
    InputFileError
        The file is missing or unreadable.
    """
    path = Path(path)
    try:
        lines = path.read_text().splitlines()
    except OSError as exc:
        raise InputFileError(path, None, f"cannot read cases file: {exc.strerror}") from None
    except UnicodeDecodeError:
        raise InputFileError(path, None, "not a UTF-8 text file") from None
    for i, text in enumerate(lines, start=1):
        if text.strip():
            yield i, text


def solve_cases(path, backend, problem, calib=None):
    """Solve every case of a JSONL file; yield one result dict per line."""
    from pcs.bindings import Controller

    controllers = {}
    try:
        for line, text in iter_cases(path):
            try:
                meas, preview, gamma = parse_case(text, problem.N)
            except ValueError as exc:
                yield {"line": line, "error": f"{path}:{line}: {exc}"}
                continue
            key = gamma or "default"
            if key not in controllers:
                over = dict(calib or {})
                if gamma:
                    over["gamma"] = gamma
                controllers[key] = Controller(backend, problem, over)
            ctl = controllers[key]
            ctl.reset()
            res = ctl.step(meas, preview)
            row = {"line": line}
            for key in OUTPUT_KEYS:
                val = getattr(res, key)
                row[key] = val.tolist() if hasattr(val, "tolist") else val
            row["solve_time_s"] = res.solve_time_s
            yield row
    finally:
        for ctl in controllers.values():
            ctl.close()
