"""Named gamma presets of the control model, eq. (1)-(3).

``paper``: the values identified on Ford's ACSim (paper Sec. III-B).
``plant``: identified on this project's physics-based plant by
``pcs identify``; stored in ``design/presets/plant.json`` with its
provenance (versioned: the file carries a ``version`` and the fit metrics).
"""

import json
from pathlib import Path

from pcs.errors import ProblemError

__all__ = ["PAPER_GAMMA", "preset_names", "load_preset", "preset_path"]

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
        names += sorted(p.stem for p in _DIR.glob("*.json") if p.stem != "paper")
    return names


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
