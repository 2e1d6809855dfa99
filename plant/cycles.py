"""Drive cycles: the bundled EPA schedules and any ``time_s,speed_kmh`` CSV.

Bundled (``plant/cycles/``, provenance in its README): ``sc03``, ``udds``,
``hwfet``.  A name that is not bundled is taken as a path.  Errors name the
file, the line and the field.
"""

import csv
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from pcs.errors import InputFileError

__all__ = ["Cycle", "load_cycle", "bundled_cycles", "constant_cycle", "CYCLE_DIR"]

#: Folder of the bundled cycles.
CYCLE_DIR = Path(__file__).resolve().parent / "cycles"


@dataclass(frozen=True)
class Cycle:
    """A drive cycle.

    Attributes
    ----------
    name : str
        Name (bundled name or file stem).
    time_s : numpy.ndarray
        Strictly increasing time stamps, s.
    speed_kmh : numpy.ndarray
        Vehicle speed, km/h (>= 0).
    source : str
        Where it came from (the project-relative path of a bundled cycle, else the file name).
    """

    name: str
    time_s: np.ndarray
    speed_kmh: np.ndarray
    source: str

    @property
    def duration_s(self):
        """Duration, s."""
        return float(self.time_s[-1] - self.time_s[0])

    def speed_at(self, t_s):
        """Speed at time(s) ``t_s`` (s, from the cycle start), km/h, linear interpolation."""
        return np.interp(np.asarray(t_s) + self.time_s[0], self.time_s, self.speed_kmh)

    @property
    def distance_km(self):
        """Distance, km (trapezoidal)."""
        return float(np.trapezoid(self.speed_kmh, self.time_s) / 3600.0)


def bundled_cycles():
    """Names of the bundled cycles."""
    return sorted(p.stem for p in CYCLE_DIR.glob("*.csv"))


def constant_cycle(speed_kmh, duration_s, name=None):
    """A cycle at constant speed (km/h) for ``duration_s`` seconds."""
    t = np.arange(0.0, float(duration_s) + 0.5, 1.0)
    return Cycle(name or f"const{speed_kmh:g}", t, np.full_like(t, float(speed_kmh)), "constant")


def load_cycle(name_or_path):
    """Load a bundled cycle by name, or a CSV ``time_s,speed_kmh`` by path.

    Parameters
    ----------
    name_or_path : str or os.PathLike
        ``"sc03"``, ``"udds"``, ``"hwfet"`` or a path to a CSV file.

    Returns
    -------
    Cycle

    Raises
    ------
    InputFileError
        Missing file, bad header, missing or non-numeric field, negative
        speed, non-increasing time, or fewer than two rows; the message names
        the file and the line.
    """
    s = str(name_or_path)
    path = CYCLE_DIR / f"{s.lower()}.csv" if s.lower() in bundled_cycles() else Path(s)
    if not path.is_file():
        raise InputFileError(path, None, "drive cycle file not found (bundled: " + ", ".join(bundled_cycles()) + ")")
    times, speeds = [], []
    try:
        fh = path.open(newline="", encoding="utf-8")
    except OSError as exc:
        raise InputFileError(path, None, f"cannot open: {exc}") from exc
    with fh:
        reader = csv.reader(fh)
        header = None
        for lineno, row in enumerate(reader, start=1):
            if not row or all(not c.strip() for c in row):
                continue
            if header is None:
                header = [c.strip().lower() for c in row]
                if header[:2] != ["time_s", "speed_kmh"]:
                    raise InputFileError(path, lineno, f"header must be 'time_s,speed_kmh', got {','.join(row)!r}")
                continue
            if len(row) < 2 or not row[0].strip() or not row[1].strip():
                missing = "time_s" if len(row) < 1 or not row[0].strip() else "speed_kmh"
                raise InputFileError(path, lineno, f"field '{missing}' is missing")
            vals = []
            for field_name, text in (("time_s", row[0]), ("speed_kmh", row[1])):
                try:
                    x = float(text)
                except ValueError:
                    raise InputFileError(path, lineno, f"field '{field_name}' is not a number: {text.strip()!r}") from None
                if not math.isfinite(x):
                    raise InputFileError(path, lineno, f"field '{field_name}' is not finite: {text.strip()!r}")
                vals.append(x)
            t, v = vals
            if v < 0.0:
                raise InputFileError(path, lineno, f"field 'speed_kmh' is negative: {v:g}")
            if times and t <= times[-1]:
                raise InputFileError(path, lineno, f"field 'time_s' does not increase: {t:g} after {times[-1]:g}")
            times.append(t)
            speeds.append(v)
    if header is None:
        raise InputFileError(path, 1, "empty file (expected header 'time_s,speed_kmh')")
    if len(times) < 2:
        raise InputFileError(path, None, "needs at least two data rows")
    return Cycle(path.stem, np.array(times), np.array(speeds), _display(path))


def _display(path):
    """The cycle's path as outputs show it: relative to the project for bundled files, else the file name
    (no absolute path goes into a file the project writes)."""
    from pcs.paths import project_root

    try:
        return Path(path).resolve().relative_to(project_root()).as_posix()
    except ValueError:
        return Path(path).name
