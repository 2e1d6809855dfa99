"""Drive cycles: the bundled EPA schedules and any ``time_s,speed_kmh`` CSV.

Bundled (``plant/cycles/``, provenance in its README): ``sc03``, ``udds``,
``hwfet``.  A name that is not bundled is taken as a path.  Errors name the
file, the line and the field.
"""

import csv
import math
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from pcs.errors import InputFileError

__all__ = ["Cycle", "load_cycle", "bundled_cycles", "constant_cycle", "CYCLE_DIR", "SPEED_MAX_KMH", "DT_MIN_S",
           "DT_MAX_S", "DURATION_MAX_S"]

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


#: Highest speed a cycle may hold, km/h.
SPEED_MAX_KMH = 250.0
#: Time step limits of a cycle file, s (the plant steps at 0.1 s; longer gaps are no drive cycle).
DT_MIN_S = 0.1
DT_MAX_S = 60.0
#: Longest cycle, s (10 h).
DURATION_MAX_S = 36000.0
#: Largest cycle file, bytes (10 h at 0.1 s is about 6 MiB).
FILE_MAX_BYTES = 64 * 2**20
#: A number as a CSV writes one (no ``1_0``, ``nan``, ``inf``, hex).
_NUMBER = re.compile(r"[+-]?(\d+(\.\d*)?|\.\d+)([eE][+-]?\d+)?")


def _cut(text, n=60):
    return text if len(text) <= n else text[:n - 3] + "..."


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
        Missing file, bad header, a line that is not UTF-8, a missing or
        non-numeric field (numbers as written in a CSV: ``1_0`` or ``nan`` are
        refused), a speed outside 0..:data:`SPEED_MAX_KMH`, a negative time, a
        time step outside :data:`DT_MIN_S`..:data:`DT_MAX_S`, a cycle longer
        than :data:`DURATION_MAX_S`, or fewer than two rows; the message names
        the file and the line.  A UTF-8 byte-order mark is accepted; lines are
        split on ``\\n`` only.
    """
    s = str(name_or_path)
    path = CYCLE_DIR / f"{s.lower()}.csv" if s.lower() in bundled_cycles() else Path(s)
    if not path.is_file():
        raise InputFileError(path, None, "drive cycle file not found (bundled: " + ", ".join(bundled_cycles()) + ")")
    times, speeds = [], []
    try:
        if path.stat().st_size > FILE_MAX_BYTES:
            raise InputFileError(path, None, f"larger than {FILE_MAX_BYTES // 2**20} MiB: not a drive cycle")
        raw = path.read_bytes()
    except OSError as exc:
        raise InputFileError(path, None, f"cannot open: {exc}") from exc
    if raw.startswith(b"\xef\xbb\xbf"):
        raw = raw[3:]
    lines = []
    for lineno, b in enumerate(raw.split(b"\n"), start=1):
        try:
            lines.append(b.decode("utf-8").rstrip("\r"))
        except UnicodeDecodeError as exc:
            raise InputFileError(path, lineno, f"not UTF-8 (byte {exc.start + 1} of the line)") from None
    header = None
    for lineno, text in enumerate(lines, start=1):
        row = next(csv.reader([text])) if text else []
        if not row or all(not c.strip() for c in row):
            continue
        if header is None:
            header = [c.strip().lower() for c in row]
            if header[:2] != ["time_s", "speed_kmh"]:
                raise InputFileError(path, lineno, f"header must be 'time_s,speed_kmh', got {_cut(','.join(row))!r}")
            continue
        if len(row) < 2 or not row[0].strip() or not row[1].strip():
            missing = "time_s" if len(row) < 1 or not row[0].strip() else "speed_kmh"
            raise InputFileError(path, lineno, f"field '{missing}' is missing")
        vals = []
        for field_name, cell in (("time_s", row[0]), ("speed_kmh", row[1])):
            cell = cell.strip()
            if not _NUMBER.fullmatch(cell):
                raise InputFileError(path, lineno, f"field '{field_name}' is not a number: {_cut(cell)!r}")
            x = float(cell)
            if not math.isfinite(x):
                raise InputFileError(path, lineno, f"field '{field_name}' is not finite: {_cut(cell)!r}")
            vals.append(x)
        t, v = vals
        if not 0.0 <= v <= SPEED_MAX_KMH:
            raise InputFileError(path, lineno, f"field 'speed_kmh' = {v:g} is outside 0..{SPEED_MAX_KMH:g} km/h")
        if t < 0.0:
            raise InputFileError(path, lineno, f"field 'time_s' is negative: {t:g}")
        if times and t <= times[-1]:
            raise InputFileError(path, lineno, f"field 'time_s' does not increase: {t:g} after {times[-1]:g}")
        if times and not DT_MIN_S - 1e-9 <= t - times[-1] <= DT_MAX_S:
            raise InputFileError(path, lineno, f"field 'time_s': step {t - times[-1]:g} s after {times[-1]:g} s is "
                                               f"outside {DT_MIN_S:g}..{DT_MAX_S:g} s")
        if t > DURATION_MAX_S:
            raise InputFileError(path, lineno, f"field 'time_s' = {t:g} s: cycles are limited to "
                                               f"{DURATION_MAX_S:g} s ({DURATION_MAX_S / 3600:g} h)")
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
