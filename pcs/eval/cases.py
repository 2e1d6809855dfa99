"""Batch solving of MPC cases from JSON Lines (``pcs mpc-solve``).

Input: one JSON object per line with the measurement fields of
:mod:`pcs.design.fields` (``T_evap_C``, ``W_bl_kgps``, ``T_cab_C``,
``T_amb_C``, ``COP``: numbers), the preview fields (``P_targ_W``, ``beta``,
``T_evap_max_C``: lists of N_p + 1 numbers) and optional ``gamma`` (7
numbers; default: the active preset).  Blank lines are skipped.  Each case
is solved from a cold start (cases are independent).  Output: one JSON
object per case with ``line``, :data:`OUTPUT_KEYS`, ``status_name``,
``fallback_name`` and ``solve_time_s``; a malformed line -- not JSON, nested
too deep, bad UTF-8 bytes, a missing or non-numeric field, a gamma the
calibration rules reject -- yields ``{"line": n, "error": "..."}`` naming the
field (messages cut to :data:`MAX_MESSAGE` characters), and the other lines
are still solved.

The file is streamed: one line in, one line out, in constant memory (``-``
reads standard input); lines are split on ``\n`` only (so a form feed or
U+2028 inside a line does not shift the line numbers); a UTF-8 byte-order mark
on the first line is accepted.  At most :data:`MAX_CONTROLLERS` controllers
(one per distinct gamma) are kept, least recently used first out.
"""

import json
import math
import sys
from collections import OrderedDict
from pathlib import Path

from pcs.design import fields as F
from pcs.design.status import FALLBACKS, STATUSES
from pcs.errors import InputFileError, PcsError

__all__ = ["parse_case", "iter_cases", "solve_cases", "OUTPUT_KEYS", "MAX_MESSAGE", "MAX_CONTROLLERS"]

#: Longest error message written for one line, characters (a bad value is not echoed whole).
MAX_MESSAGE = 200
#: Most controllers (distinct gammas) kept in memory at once.
MAX_CONTROLLERS = 8

_STATUS_NAMES = {code: name for code, name, _ in STATUSES}
_FALLBACK_NAMES = {f[0]: f[1] for f in FALLBACKS}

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
    except RecursionError:
        raise ValueError("not valid JSON (nested too deep)") from None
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


def _cut(text):
    return text if len(text) <= MAX_MESSAGE else text[:MAX_MESSAGE - 3] + "..."


def iter_cases(path):
    """Yield ``(line_number, text_or_error)`` of the non-blank lines of a cases file, streamed.

    Lines are split on ``\\n`` only; a UTF-8 BOM on line 1 is dropped. A line that is not UTF-8 yields an
    :class:`InputFileError` in place of its text (the caller reports it and goes on).

    Raises
    ------
    InputFileError
        The file is missing or unreadable.
    """
    name = "<stdin>" if str(path) == "-" else str(path)
    try:
        fh = sys.stdin.buffer if str(path) == "-" else open(path, "rb")
    except OSError as exc:
        raise InputFileError(path, None, f"cannot read cases file: {exc.strerror}") from None
    try:
        for i, raw in enumerate(fh, start=1):
            if i == 1 and raw.startswith(b"\xef\xbb\xbf"):
                raw = raw[3:]
            try:
                text = raw.decode("utf-8")
            except UnicodeDecodeError as exc:
                yield i, InputFileError(name, i, f"not UTF-8 (byte {exc.start + 1} of the line)")
                continue
            if text.strip():
                yield i, text.rstrip("\r\n")
    except OSError as exc:
        raise InputFileError(path, None, f"cannot read cases file: {exc.strerror}") from None
    finally:
        if fh is not sys.stdin.buffer:
            fh.close()


def solve_cases(path, backend, problem, calib=None):
    """Solve every case of a JSONL file (``-``: standard input); yield one result dict per line."""
    from pcs.bindings import Controller

    name = "<stdin>" if str(path) == "-" else str(path)
    controllers = OrderedDict()
    try:
        for line, text in iter_cases(path):
            if isinstance(text, InputFileError):
                yield {"line": line, "error": _cut(str(text))}
                continue
            try:
                meas, preview, gamma = parse_case(text, problem.N)
                key = gamma or "default"
                if key not in controllers:
                    over = dict(calib or {})
                    if gamma:
                        over["gamma"] = gamma
                    controllers[key] = Controller(backend, problem, over)
                    if len(controllers) > MAX_CONTROLLERS:
                        controllers.popitem(last=False)[1].close()
                controllers.move_to_end(key)
            except (ValueError, PcsError) as exc:
                yield {"line": line, "error": _cut(f"{name}:{line}: {exc}")}
                continue
            ctl = controllers[key]
            ctl.reset()
            res = ctl.step(meas, preview)
            row = {"line": line}
            for k in OUTPUT_KEYS:
                val = getattr(res, k)
                row[k] = val.tolist() if hasattr(val, "tolist") else val
            row["status_name"] = _STATUS_NAMES.get(res.status, "unknown")
            row["fallback"] = res.fallback
            row["fallback_name"] = _FALLBACK_NAMES.get(res.fallback, "unknown")
            row["solve_time_s"] = res.solve_time_s
            yield row
    finally:
        for ctl in controllers.values():
            ctl.close()
