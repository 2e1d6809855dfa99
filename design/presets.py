"""Named gamma presets of the control model, eq. (1)-(3).

``paper``: the values identified on Ford's ACSim (paper Sec. III-B).
``plant``: identified on this project's physics-based plant by
``pcs identify``; stored in ``design/presets/plant.json`` with its
provenance (versioned: the file carries a ``version`` and the fit metrics).

The same folder holds the other identified models (``moisture.json``,
``power.json``, ``cabin.json``); a gamma preset is a file with a ``gamma``
field. :func:`read_model_file` and :func:`number_fields` are the checked
readers those models share.
"""

import json
import math
from pathlib import Path

from pcs.errors import ProblemError

__all__ = ["PAPER_GAMMA", "preset_names", "load_preset", "preset_path", "read_model_file", "number_fields"]

#: gamma1..gamma7 identified on ACSim, paper Sec. III-B.
PAPER_GAMMA = (-0.084, -0.487, -1.121, -1.730, 0.729, 0.690, -11.457)

_DIR = Path(__file__).resolve().parent / "presets"


def preset_path(name):
    """Return the JSON file of a file-backed preset."""
    return _DIR / f"{name}.json"


def preset_names():
    """Return the names of every available preset."""
    names = ["paper"]
    if _DIR.is_dir():
        names += sorted(p.stem for p in _DIR.glob("*.json") if p.stem != "paper" and _has_gamma(p))
    return names


def _has_gamma(path):
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return True  # listed, so that load_preset names what is wrong with it
    return not isinstance(data, dict) or "gamma" in data


def load_preset(name):
    """Return gamma (tuple of 7 floats) for a preset name.

    Raises
    ------
    ProblemError
        Unknown preset, or a preset file that is malformed.
    """
    if name == "paper":
        return PAPER_GAMMA
    path = preset_path(name)
    if not path.exists():
        raise ProblemError(f"unknown gamma preset {name!r}; available: {', '.join(preset_names())}")
    try:
        data = json.loads(path.read_text())
        gamma = tuple(float(g) for g in data["gamma"])
    except (ValueError, KeyError, TypeError) as exc:
        raise ProblemError(f"{path}: field 'gamma': {exc}") from exc
    if len(gamma) != 7:
        raise ProblemError(f"{path}: field 'gamma' has {len(gamma)} values, expected 7")
    return gamma


def read_model_file(path, command):
    """Read an identified model's JSON file.

    Parameters
    ----------
    path : pathlib.Path
        The file.
    command : str
        The command that writes it (named when it is missing).

    Raises
    ------
    ProblemError
        Missing file (names ``command``) or not JSON (names the line).
    """
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise ProblemError(f"{path}: model not found (run `{command}`)") from None
    except json.JSONDecodeError as e:
        raise ProblemError(f"{path}, line {e.lineno}: not JSON ({e.msg})") from None
    except UnicodeDecodeError as e:
        raise ProblemError(f"{path}: not UTF-8 text (byte {e.start})") from None
    except OSError as e:
        raise ProblemError(f"{path}: cannot read ({e.strerror})") from None
    if not isinstance(data, dict):
        raise ProblemError(f"{path}: the top level must be a JSON object of fields, got {type(data).__name__}")
    return data


def number_fields(data, path, spec):
    """Check and convert the numeric fields of a model file.

    Parameters
    ----------
    data : dict
        The file's content.
    path : pathlib.Path
        The file (named in errors).
    spec : dict
        ``field -> None`` for a number, or ``field -> n`` for a list of ``n`` numbers.

    Returns
    -------
    dict
        ``field -> float`` or ``field -> tuple of float``.

    Raises
    ------
    ProblemError
        A field missing, of the wrong length, or not finite; names the file and the field.
    """
    out = {}
    for key, n in spec.items():
        if key not in data:
            raise ProblemError(f"{path}: field '{key}' missing")
        v = data[key]
        seq = v if n is not None else [v]
        if (n is not None and (not isinstance(v, list) or len(v) != n)) or not all(map(_finite, seq)):
            want = f"a list of {n} finite numbers" if n is not None else "a finite number"
            raise ProblemError(f"{path}: field '{key}' must be {want}, got {str(v)[:80]}")
        out[key] = tuple(float(x) for x in v) if n is not None else float(v)
    return out


def _finite(x):
    if isinstance(x, bool) or not isinstance(x, (int, float)):
        return False
    try:
        return math.isfinite(x)
    except OverflowError:  # an integer too large for a float
        return False
