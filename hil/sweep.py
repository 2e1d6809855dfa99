"""``pcs sweep STUDY.toml``: the product of cycles x climates x backends, each run on Dask.

A study file names what to run (every key is checked, and an error names
the file, the table and the field)::

    [study]
    cycles = ["sc03", "udds", "my_cycle.csv"]   # bundled names or time_s,speed_kmh CSV files
    controllers = ["benchmark", "pcs-const", "pcs-eco"]
    backends = ["sqp"]                           # default ["sqp"]
    duration_s = 600                             # optional: simulated time (default: each cycle's)
    equal_comfort = "set"                        # optional: set | pmv | tcab | set-run
    fresh_air = "economizer"                     # optional: recirc (default) | economizer (pcs.plant.intake)

    [[climate]]                                  # one table per climate (at least one)
    name = "hot-dry"                             # optional (default from the values)
    T_amb_C = 43.0
    RH_pct = 20.0
    solar_Wm2 = 850.0                            # optional (default 850)
    occupants = 1                                # optional (default 1)

    [calibration]                                # optional: controller calibration overrides
    T_targ_min_C = 3.0

One *run* is one cycle in one climate on one backend: a ``pcs simulate``
of every controller named (the benchmark always runs: it sets the target),
written atomically into ``OUT/cells/<cycle>-<climate>-<backend>/``. A row
of the results is one cell of the full product, i.e. one controller in one
run, with every key of its ``summary.json`` entry. Runs go to Dask: a local
cluster (``LocalCluster``, one single-threaded worker process per core) by
default, or the cluster at ``--scheduler ADDRESS``, through the same code
path. A failed run is reported with its error while the others finish;
``--resume`` skips runs whose folder already holds the summary of the same
cell specification.

Outputs in ``OUT``: ``results.csv`` and ``results.parquet`` (one row per
cell), ``heatmap_<metric>.png`` (cycles x climates, one panel per
controller), ``summary.md``, ``failed.json`` (the failed runs with their
errors), ``study.json`` (the study as read, to repeat it).
"""

import json
import math
import os
import sys
import time
import tomllib
from dataclasses import asdict, dataclass, field
from pathlib import Path

from pcs.errors import InputFileError

__all__ = ["Study", "Climate", "load_study", "runs_of", "run_cell", "run_sweep", "write_results", "METRICS"]

#: Metrics drawn as heatmaps and tabulated in ``summary.md`` (when present in the results).
METRICS = ("E_all_equal_comfort_vs_benchmark_pct", "E_all_vs_benchmark_pct", "E_tot_vs_benchmark_pct",
           "SET_last300s_C", "RH_cab_final_pct", "fog_margin_min_K")

_STUDY_KEYS = {"cycles", "controllers", "backends", "duration_s", "equal_comfort", "fresh_air"}
_CLIMATE_KEYS = {"name", "T_amb_C", "RH_pct", "solar_Wm2", "occupants"}
_TABLES = {"study", "climate", "calibration"}


@dataclass(frozen=True)
class Climate:
    """One climate of a study: ambient temperature (degC), relative humidity (%), sun (W/m2), occupants."""

    name: str
    T_amb_C: float
    RH_pct: float
    solar_Wm2: float = 850.0
    occupants: int = 1


@dataclass(frozen=True)
class Study:
    """A parsed study file (:func:`load_study`)."""

    source: str
    cycles: tuple
    controllers: tuple
    backends: tuple
    climates: tuple
    duration_s: float = None
    equal_comfort: str = None
    calibration: dict = field(default_factory=dict)
    fresh_air: str = "recirc"

    def to_dict(self):
        d = asdict(self)
        d["climates"] = [asdict(c) for c in self.climates]
        return d


def _err(path, where, msg):
    return InputFileError(path, None, f"{where}: {msg}")


def _number(path, where, key, value, lo, hi, unit, integer=False):
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise _err(path, where, f"field {key!r} must be a number ({unit}), got {value!r}")
    x = float(value)
    if not math.isfinite(x) or not lo <= x <= hi:
        raise _err(path, where, f"field {key!r}: {value!r} outside {lo:g}..{hi:g} {unit}")
    if integer and x != int(x):
        raise _err(path, where, f"field {key!r} must be a whole number, got {value!r}")
    return int(x) if integer else x


def _names(path, where, key, value, allowed=None):
    if isinstance(value, str):
        value = [value]
    if not isinstance(value, list) or not value or not all(isinstance(v, str) and v.strip() for v in value):
        raise _err(path, where, f"field {key!r} must be a non-empty list of names, got {value!r}")
    if allowed is not None:
        for v in value:
            if v not in allowed:
                raise _err(path, where, f"field {key!r}: unknown {v!r}; choose from {', '.join(allowed)}")
    if len(set(value)) != len(value):
        raise _err(path, where, f"field {key!r}: a name is given twice")
    return tuple(value)


def load_study(path):
    """Read and check a study file.

    Raises
    ------
    InputFileError
        Naming the file, the table (``[study]``, ``[[climate]] #2``, ``[calibration]``) and the field; a
        TOML syntax error names the line and column.
    """
    from pcs.design.fields import check_calibration, defaults
    from pcs.hil.loop import CONTROLLERS, HIL_CALIB
    from pcs.plant.cycles import load_cycle

    path = Path(path)
    try:
        raw = path.read_bytes()
    except OSError as exc:
        raise InputFileError(path, None, f"cannot read the study file ({exc.strerror})") from None
    try:
        doc = tomllib.loads(raw.decode("utf-8-sig"))
    except UnicodeDecodeError as exc:
        raise InputFileError(path, None, f"not UTF-8 text (byte {exc.start})") from None
    except tomllib.TOMLDecodeError as exc:
        raise InputFileError(path, None, f"not valid TOML: {exc}") from None
    for key in doc:
        if key not in _TABLES:
            raise _err(path, "top level", f"unknown table or key {key!r}; expected [study], [[climate]], [calibration]")
    st = doc.get("study")
    if not isinstance(st, dict):
        raise _err(path, "[study]", "missing (it names the cycles and controllers)")
    for key in st:
        if key not in _STUDY_KEYS:
            raise _err(path, "[study]", f"unknown field {key!r}; expected one of {', '.join(sorted(_STUDY_KEYS))}")
    for key in ("cycles", "controllers"):
        if key not in st:
            raise _err(path, "[study]", f"field {key!r} is missing")
    cycles = _names(path, "[study]", "cycles", st["cycles"])
    resolved = []
    for c in cycles:
        name = _cycle_path(path, c)
        try:
            load_cycle(name)
        except InputFileError as exc:
            raise _err(path, "[study]", f"field 'cycles': {exc}") from None
        except Exception as exc:  # an unknown bundled name
            raise _err(path, "[study]", f"field 'cycles': {c!r}: {exc}") from None
        resolved.append(c)
    controllers = _names(path, "[study]", "controllers", st["controllers"], CONTROLLERS)
    from pcs.bindings.controller import BACKENDS

    backends = _names(path, "[study]", "backends", st.get("backends", ["sqp"]), BACKENDS)
    duration = None
    if "duration_s" in st:
        duration = _number(path, "[study]", "duration_s", st["duration_s"], 1.0, 36000.0, "s")
    eq = st.get("equal_comfort")
    from pcs.hil.equal_comfort import METRICS

    if eq is not None and eq not in METRICS:
        raise _err(path, "[study]", f"field 'equal_comfort': {eq!r}; choose {', '.join(METRICS)}")
    from pcs.plant.intake import FRESH_AIR_POLICIES

    door = st.get("fresh_air", "recirc")
    if door not in FRESH_AIR_POLICIES:
        raise _err(path, "[study]", f"field 'fresh_air': {door!r}; choose {', '.join(FRESH_AIR_POLICIES)}")
    clim = doc.get("climate")
    if not isinstance(clim, list) or not clim:
        raise _err(path, "[[climate]]", "at least one [[climate]] table is needed")
    climates = []
    for i, c in enumerate(clim, 1):
        where = f"[[climate]] #{i}"
        if not isinstance(c, dict):
            raise _err(path, where, "must be a table")
        for key in c:
            if key not in _CLIMATE_KEYS:
                raise _err(path, where, f"unknown field {key!r}; expected one of {', '.join(sorted(_CLIMATE_KEYS))}")
        for key in ("T_amb_C", "RH_pct"):
            if key not in c:
                raise _err(path, where, f"field {key!r} is missing")
        t = _number(path, where, "T_amb_C", c["T_amb_C"], -30.0, 55.0, "degC")
        rh = _number(path, where, "RH_pct", c["RH_pct"], 0.0, 100.0, "%")
        sol = _number(path, where, "solar_Wm2", c.get("solar_Wm2", 850.0), 0.0, 1400.0, "W/m2")
        occ = _number(path, where, "occupants", c.get("occupants", 1), 1, 5, "persons", integer=True)
        name = c.get("name", f"{t:g}C-{rh:g}pct")
        if not isinstance(name, str) or not name or any(ch in name for ch in "/\\ \t\n") or name.startswith("."):
            raise _err(path, where, f"field 'name': {name!r} must be a plain name (no spaces or slashes)")
        climates.append(Climate(name, t, rh, sol, occ))
    if len({c.name for c in climates}) != len(climates):
        raise _err(path, "[[climate]]", "two climates have the same name")
    calib = doc.get("calibration", {})
    if not isinstance(calib, dict):
        raise _err(path, "[calibration]", "must be a table of calibration fields")
    known = defaults()
    for key in calib:
        if key not in known:
            raise _err(path, "[calibration]", f"unknown calibration field {key!r}")
    merged = dict(known)
    merged.update(HIL_CALIB)
    merged.update(calib)
    try:
        check_calibration(merged)
    except Exception as exc:
        raise _err(path, "[calibration]", str(exc)) from None
    return Study(os.path.relpath(path), tuple(resolved), controllers, backends, tuple(climates), duration, eq, dict(calib),
                 door)


def _cycle_path(study_path, c):
    """A study's cycle as :func:`pcs.plant.cycles.load_cycle` takes it: a bundled name, or a CSV file named
    relative to the study file (returned relative to the working directory: no absolute path is written)."""
    p = Path(c) if Path(c).is_absolute() else Path(study_path).parent / c
    if not (c.endswith(".csv") or p.exists()):
        return c
    try:
        return os.path.relpath(p)
    except ValueError:  # another drive (Windows)
        return str(p)


def _cycle_name(study, cyc):
    """A study cycle's name, without reading a file (a run reports a file that went missing; the driver
    does not)."""
    from pcs.plant.cycles import load_cycle

    path = _cycle_path(study.source, cyc)
    return Path(path).stem if path != cyc or cyc.endswith(".csv") else load_cycle(path).name


def runs_of(study, study_path=None):
    """The runs of a study: one dict per cycle x climate x backend (the worker's input), in order."""
    out = []
    for cyc in study.cycles:
        path = _cycle_path(study_path or study.source, cyc)
        cname = _cycle_name(study, cyc)
        for clim in study.climates:
            for backend in study.backends:
                out.append({"id": f"{cname}-{clim.name}-{backend}", "cycle": path, "cycle_name": cname,
                            "climate": asdict(clim), "backend": backend, "controllers": list(study.controllers),
                            "duration_s": study.duration_s, "equal_comfort": study.equal_comfort,
                            "calibration": dict(study.calibration), "fresh_air": study.fresh_air})
    return out


def run_cell(run, cell_dir, cycle=None):
    """Run one cycle x climate x backend (``pcs simulate``) into ``cell_dir``; returns its summary.

    Executed on a Dask worker: everything it needs is in ``run`` (plain data) and the project's
    installed code. ``cell_dir`` gets ``cell.json`` (the run's specification) last, so a folder
    with it holds a complete run. ``cycle`` (default ``run["cycle"]``) is where the worker reads the cycle.
    """
    from dataclasses import replace

    from pcs.hil.cli import simulate
    from pcs.hil.loop import HIL_CALIB, HilConfig
    from pcs.paths import setup_caches
    from pcs.plant.cycles import load_cycle
    from pcs.plant.params import DEFAULT_PARAMS

    setup_caches()
    clim = run["climate"]
    calib = dict(HIL_CALIB)
    calib.update(run["calibration"])
    config = HilConfig(backend=run["backend"], duration_s=run["duration_s"], calib=calib,
                       conditions={"T_amb_C": clim["T_amb_C"], "RH_amb": clim["RH_pct"] / 100.0,
                                   "solar_Wm2": clim["solar_Wm2"]},
                       params=replace(DEFAULT_PARAMS, n_occupants=clim["occupants"]),
                       fresh_air=run.get("fresh_air", "recirc"))
    cell_dir = Path(cell_dir)
    summary = simulate(load_cycle(cycle or run["cycle"]), run["controllers"], config, cell_dir,
                       equal_comfort=run["equal_comfort"])
    from pcs.outdir import atomic_file

    with atomic_file(cell_dir / "cell.json") as tmp:
        tmp.write_text(json.dumps(run, indent=2, sort_keys=True) + "\n", encoding="utf-8")
    return json.loads(json.dumps(summary, default=str))


def _done(run, cell_dir):
    """The summary of a finished run of the same specification in ``cell_dir`` (else None)."""
    try:
        spec = json.loads((cell_dir / "cell.json").read_text(encoding="utf-8"))
        summary = json.loads((cell_dir / "summary.json").read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    return summary if spec == json.loads(json.dumps(run, sort_keys=True)) else None


class _Progress:
    """``sweep: 3/12 done, 2 running, 0 failed, 41 s, ETA 2 min`` lines on stderr."""

    def __init__(self, total, workers, stream=None):
        self.total, self.workers, self.stream = total, max(1, workers), stream or sys.stderr
        self.t0 = time.perf_counter()
        self.done = self.failed = self.skipped = 0

    def show(self):
        n = self.done + self.failed
        left = self.total - n - self.skipped
        el = time.perf_counter() - self.t0
        eta = "?" if n == 0 else f"{el / n * left:.0f} s"
        running = min(self.workers, left)
        self.stream.write(f"pcs sweep: {n + self.skipped}/{self.total} runs done ({self.skipped} resumed), "
                          f"{running} running, {self.failed} failed, {el:.0f} s, ETA {eta}\n")
        self.stream.flush()


def _client(scheduler):
    from dask.distributed import Client, LocalCluster

    if scheduler:
        return Client(scheduler, timeout="30s"), None
    cluster = LocalCluster(n_workers=os.cpu_count() or 1, threads_per_worker=1, processes=True,
                           dashboard_address=None, host="127.0.0.1")
    return Client(cluster), cluster


def run_sweep(study, out_dir, scheduler=None, resume=False, force=False, progress=True):
    """Run every run of ``study`` on Dask and write the results into ``out_dir``.

    Parameters
    ----------
    study : Study
    out_dir : path
        The study's folder (a new one, or a pcs output; ``force`` as :func:`pcs.outdir.claim_dir`).
    scheduler : str, optional
        Address of a running Dask scheduler (``tcp://host:port``); default: a local cluster.
    resume : bool
        Skip runs whose cell folder holds a finished run of the same specification.

    Returns
    -------
    dict
        ``rows`` (one per cell), ``failed`` (run id -> error), ``ran``, ``resumed``.
    """
    from pcs.outdir import claim_dir

    runs = runs_of(study)
    ids = [r["id"] for r in runs]
    if len(set(ids)) != len(ids):
        raise InputFileError(study.source, None, "two cycles have the same name (their runs would share a folder)")
    out = claim_dir(out_dir, force)
    cells = out / "cells"
    cells.mkdir(exist_ok=True)
    summaries, failed, todo = {}, {}, []
    for run in runs:
        s = _done(run, cells / run["id"]) if resume else None
        if s is not None:
            summaries[run["id"]] = s
        else:
            todo.append(run)
    client, cluster = _client(scheduler)
    try:
        workers = len(client.scheduler_info().get("workers", {})) or 1
        prog = _Progress(len(runs), workers) if progress else None
        if prog:
            prog.skipped = len(summaries)
            prog.show()
        from dask.distributed import as_completed

        futures = {}
        for run in todo:
            # the worker gets absolute paths (a remote worker's working directory is its own); the run's
            # record (cell.json) keeps the relative ones
            fut = client.submit(run_cell, run, str((cells / run["id"]).resolve()), cycle=_absolute_cycle(run["cycle"]),
                                key=f"pcs-sweep-{run['id']}-{os.getpid()}", pure=False)
            futures[fut] = run
        for fut in as_completed(futures):
            run = futures[fut]
            try:
                summaries[run["id"]] = fut.result()
                if prog:
                    prog.done += 1
            except Exception as exc:  # the run's own error, raised on the worker
                failed[run["id"]] = f"{type(exc).__name__}: {exc}"[:2000]
                if prog:
                    prog.failed += 1
            if prog:
                prog.show()
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
    rows = []
    for run in runs:
        s = summaries.get(run["id"])
        if s is None:
            continue
        for name, c in s["controllers"].items():
            row = {"run": run["id"], "cycle": run["cycle_name"], "climate": run["climate"]["name"],
                   "T_amb_C": run["climate"]["T_amb_C"], "RH_pct": run["climate"]["RH_pct"],
                   "solar_Wm2": run["climate"]["solar_Wm2"], "occupants": run["climate"]["occupants"],
                   "backend": run["backend"], "controller": name}
            row.update({k: v for k, v in c.items() if isinstance(v, (int, float, str, bool)) or v is None})
            rows.append(row)
    write_results(study, rows, failed, out)
    return {"rows": rows, "failed": failed, "ran": len(todo), "resumed": len(runs) - len(todo)}


def _absolute_cycle(cycle):
    """A bundled name as it is; a file as an absolute path (for a worker in another directory)."""
    p = Path(cycle)
    return str(p.resolve()) if (cycle.endswith(".csv") or p.exists()) else cycle



def _columns(rows):
    cols = []
    for r in rows:
        for k in r:
            if k not in cols:
                cols.append(k)
    return cols


def write_results(study, rows, failed, out):
    """``results.csv``, ``results.parquet``, ``heatmap_<metric>.png``, ``summary.md``, ``failed.json``,
    ``study.json`` in ``out`` (each file atomically)."""
    import csv

    import pyarrow as pa
    import pyarrow.parquet as pq

    from pcs.outdir import atomic_file

    out = Path(out)
    cols = _columns(rows)
    with atomic_file(out / "results.csv") as tmp, open(tmp, "w", newline="", encoding="utf-8") as fh:
        w = csv.DictWriter(fh, fieldnames=cols)
        w.writeheader()
        for r in rows:
            w.writerow({k: ("" if r.get(k) is None else r.get(k)) for k in cols})
    table = pa.table({k: pa.array([r.get(k) for r in rows]) for k in cols}) if rows else pa.table({})
    with atomic_file(out / "results.parquet") as tmp:
        pq.write_table(table, tmp)
    with atomic_file(out / "failed.json") as tmp:
        tmp.write_text(json.dumps(failed, indent=2, sort_keys=True) + "\n", encoding="utf-8")
    with atomic_file(out / "study.json") as tmp:
        tmp.write_text(json.dumps(study.to_dict(), indent=2) + "\n", encoding="utf-8")
    figs = _heatmaps(study, rows, out)
    with atomic_file(out / "summary.md") as tmp:
        tmp.write_text(_markdown(study, rows, failed, figs), encoding="utf-8")


def _grid(study, rows, metric, controller, backend):
    import numpy as np

    cyc = [_cycle_name(study, c) for c in study.cycles]
    clim = [c.name for c in study.climates]
    g = np.full((len(cyc), len(clim)), np.nan)
    for r in rows:
        if r["controller"] == controller and r["backend"] == backend and isinstance(r.get(metric), (int, float)):
            g[cyc.index(r["cycle"]), clim.index(r["climate"])] = float(r[metric])
    return cyc, clim, g


def _heatmaps(study, rows, out):
    """One figure per metric present: a panel per (non-benchmark) controller and backend, cycles x climates."""
    from pcs.outdir import atomic_file
    from pcs.paths import setup_caches

    setup_caches()
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    files = []
    names = [c for c in study.controllers if c != "benchmark"] or ["benchmark"]
    panels = [(c, b) for c in names for b in study.backends]
    for metric in METRICS:
        if not any(isinstance(r.get(metric), (int, float)) for r in rows):
            continue
        fig, axes = plt.subplots(1, len(panels), figsize=(3.2 * len(panels) + 1.0, 0.6 * len(study.cycles) + 2.2),
                                 squeeze=False)
        grids = [_grid(study, rows, metric, c, b) for c, b in panels]
        vals = np.concatenate([g.ravel() for _, _, g in grids])
        vals = vals[np.isfinite(vals)]
        lo, hi = (float(vals.min()), float(vals.max())) if vals.size else (0.0, 1.0)
        lim = max(abs(lo), abs(hi)) or 1.0
        for ax, (c, b), (cyc, clim, g) in zip(axes[0], panels, grids):
            if metric.endswith("_vs_benchmark_pct"):  # one centred scale: blue saves energy, red costs more
                im = ax.imshow(g, cmap="RdBu_r", vmin=-lim, vmax=lim, aspect="auto")
            else:  # one scale for every panel
                im = ax.imshow(g, cmap="viridis", vmin=lo, vmax=hi if hi > lo else lo + 1.0, aspect="auto")
            ax.set_xticks(range(len(clim)), clim, rotation=30, ha="right", fontsize=8)
            ax.set_yticks(range(len(cyc)), cyc, fontsize=8)
            ax.set_title(f"{c} ({b})", fontsize=9)
            for i in range(g.shape[0]):
                for j in range(g.shape[1]):
                    ax.text(j, i, "failed" if np.isnan(g[i, j]) else f"{g[i, j]:.2f}", ha="center", va="center",
                            fontsize=7, bbox={"boxstyle": "round,pad=0.15", "fc": "white", "alpha": 0.7, "lw": 0})
            ax.set_xlabel("climate", fontsize=8)
            ax.set_ylabel("cycle", fontsize=8)
            fig.colorbar(im, ax=ax, shrink=0.8)
        fig.suptitle(metric, fontsize=10)
        fig.tight_layout()
        name = f"heatmap_{metric}.png"
        with atomic_file(out / name) as tmp:
            fig.savefig(tmp, dpi=100, format="png")
        plt.close(fig)
        files.append(name)
    return files


def _markdown(study, rows, failed, figs):
    lines = [f"# Study `{study.source}`", "",
             f"{len(study.cycles)} cycles x {len(study.climates)} climates x {len(study.backends)} backends; "
             f"controllers {', '.join(study.controllers)}; "
             f"{'equal comfort by ' + study.equal_comfort if study.equal_comfort else 'no equal-comfort search'}; "
             f"duration {study.duration_s or 'each cycle'} s. One row of `results.csv` per cell "
             f"({len(rows)} rows).", ""]
    names = [c for c in study.controllers if c != "benchmark"]
    for metric in METRICS:
        if not any(isinstance(r.get(metric), (int, float)) for r in rows) or not names:
            continue
        lines += [f"## {metric}", "", "| cycle | climate | backend | " + " | ".join(names) + " |",
                  "|---|---|---|" + "---|" * len(names)]
        keyed = {(r["cycle"], r["climate"], r["backend"], r["controller"]): r.get(metric) for r in rows}
        order = [_cycle_name(study, c) for c in study.cycles]
        runs = sorted({(r["cycle"], r["climate"], r["backend"]) for r in rows},
                      key=lambda k: (study.backends.index(k[2]), order.index(k[0]),
                                     [c.name for c in study.climates].index(k[1])))
        for cyc, clim, b in runs:
            vals = [keyed.get((cyc, clim, b, n)) for n in names]
            lines.append(f"| {cyc} | {clim} | {b} | " + " | ".join(
                "–" if not isinstance(v, (int, float)) else f"{v:+.2f}" if metric.endswith("_vs_benchmark_pct")
                else f"{v:.2f}"
                for v in vals) + " |")
        lines.append("")
    if figs:
        lines += ["## Figures", ""] + [f"![{f}]({f})" for f in figs] + [""]
    if failed:
        lines += ["## Failed runs", ""] + [f"- `{k}`: {v[:300]}" for k, v in sorted(failed.items())] + [""]
    else:
        lines += ["No run failed.", ""]
    return "\n".join(lines)


def cmd_sweep(args):
    """``pcs sweep STUDY.toml --out DIR``."""
    from pcs.log import get, shown

    log = get("hil.sweep")
    study = load_study(args.study)
    n = len(study.cycles) * len(study.climates) * len(study.backends)
    where = args.scheduler or f"a local Dask cluster ({os.cpu_count()} workers)"
    log.info("%d runs (%d cycles x %d climates x %d backends, controllers %s) on %s", n, len(study.cycles),
             len(study.climates), len(study.backends), ", ".join(study.controllers), where)
    res = run_sweep(study, args.out, scheduler=args.scheduler, resume=args.resume, force=args.force,
                    progress=not args.quiet)
    out = Path(args.out)
    for run_id, err in sorted(res["failed"].items()):
        log.error("run %s failed: %s", run_id, err[:300])
    print(f"pcs sweep: {res['ran']} runs done, {res['resumed']} resumed, {len(res['failed'])} failed; "
          f"{len(res['rows'])} rows in {shown(out / 'results.csv')} and {shown(out / 'results.parquet')}; "
          f"summary {shown(out / 'summary.md')}")
    return 1 if res["failed"] else 0


def register(sub):
    """Add ``sweep`` to the ``pcs`` parser's subparsers."""
    from pcs.outdir import add_force_argument

    p = sub.add_parser("sweep", help="run a study file (cycles x climates x backends) on Dask: results table, "
                                     "heatmaps, summary")
    p.add_argument("study", help="study file (TOML; see `pcs.hil.sweep` / README)")
    p.add_argument("--out", required=True, help="output folder of the study")
    add_force_argument(p)
    p.add_argument("--scheduler", default=None, metavar="ADDRESS",
                   help="a running Dask scheduler, e.g. tcp://10.0.0.5:8786 (default: a local cluster, one worker "
                        "per core)")
    p.add_argument("--resume", action="store_true", help="skip runs already finished in --out with the same settings")
    p.add_argument("-q", "--quiet", action="store_true",
                   help="no progress lines, only warnings and errors (logging WARNING)")
    p.set_defaults(func=cmd_sweep)
