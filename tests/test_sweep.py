"""``pcs sweep`` (pcs.hil.sweep): study files checked field by field, a small study on a real local Dask
cluster and through a scheduler address on loopback, the results table, resume, and a failed run reported
while the others finish."""

import json

import pytest

from pcs.errors import InputFileError
from pcs.hil.sweep import load_study, run_sweep, runs_of

STUDY = """
[study]
cycles = ["sc03"]
controllers = ["benchmark", "pcs-const"]
duration_s = 30

[[climate]]
name = "hot"
T_amb_C = 35
RH_pct = 40

[[climate]]
T_amb_C = 43
RH_pct = 20
solar_Wm2 = 600
"""


def _write(tmp_path, text, name="study.toml"):
    p = tmp_path / name
    p.write_text(text)
    return p


@pytest.mark.parametrize("text,match", [
    ("[study]\ncycles = ['sc03']\ncontrollers = ['pcs-const']\n[[climate]]\nT_amb_C = 35\nRH_pct = 40\n[extra]\n",
     "top level: unknown table or key 'extra'"),
    ("[[climate]]\nT_amb_C = 35\nRH_pct = 40\n", r"\[study\]: missing"),
    ("[study]\ncontrollers = ['pcs-const']\n[[climate]]\nT_amb_C = 35\nRH_pct = 40\n", "field 'cycles' is missing"),
    ("[study]\ncycles = ['sc03']\ncontrollers = ['pcs-const']\nspeed = 1\n[[climate]]\nT_amb_C = 35\nRH_pct = 40\n",
     r"\[study\]: unknown field 'speed'"),
    ("[study]\ncycles = ['sc03']\ncontrollers = ['pcs-fast']\n[[climate]]\nT_amb_C = 35\nRH_pct = 40\n",
     "field 'controllers': unknown 'pcs-fast'"),
    ("[study]\ncycles = ['nope']\ncontrollers = ['pcs-const']\n[[climate]]\nT_amb_C = 35\nRH_pct = 40\n",
     "field 'cycles'"),
    ("[study]\ncycles = ['sc03']\ncontrollers = ['pcs-const']\n", r"\[\[climate\]\]: at least one"),
    ("[study]\ncycles = ['sc03']\ncontrollers = ['pcs-const']\n[[climate]]\nT_amb_C = 35\nRH_pct = 40\n"
     "[[climate]]\nT_amb_C = 70\nRH_pct = 40\n", r"\[\[climate\]\] #2: field 'T_amb_C': 70 outside -30..55 degC"),
    ("[study]\ncycles = ['sc03']\ncontrollers = ['pcs-const']\n[[climate]]\nT_amb_C = 35\nRH_pct = 'wet'\n",
     "field 'RH_pct' must be a number"),
    ("[study]\ncycles = ['sc03']\ncontrollers = ['pcs-const']\n[[climate]]\nT_amb_C = 35\nRH_pct = 40\noccupants = 2.5\n",
     "field 'occupants' must be a whole number"),
    ("[study]\ncycles = ['sc03']\ncontrollers = ['pcs-const']\n[[climate]]\nT_amb_C = 35\nRH_pct = 40\n"
     "[calibration]\nT_targ_min_C = 0.0\n", r"\[calibration\]: calibration field 'T_targ_min_C'"),
    ("[study]\ncycles = ['sc03']\ncontrollers = ['pcs-const']\n[[climate]]\nT_amb_C = 35\nRH_pct = 40\n"
     "[calibration]\nwarp = 1\n", "unknown calibration field 'warp'"),
    ("[study]\ncycles = ['sc03']\ncontrollers = [pcs-const]\n", "not valid TOML: .*line 3"),
    ("[study]\ncycles = ['sc03']\ncontrollers = ['pcs-const']\nequal_comfort = 'joy'\n[[climate]]\nT_amb_C = 35\n"
     "RH_pct = 40\n", "field 'equal_comfort'"),
    ("[study]\ncycles = ['sc03']\ncontrollers = ['pcs-const']\nfresh_air = 'open'\n[[climate]]\nT_amb_C = 35\n"
     "RH_pct = 40\n", r"\[study\]: field 'fresh_air': 'open'; choose recirc, economizer"),
])
def test_bad_study_files_name_the_file_table_and_field(tmp_path, text, match):
    p = _write(tmp_path, text)
    with pytest.raises(InputFileError, match=match) as exc:
        load_study(p)
    assert "study.toml" in str(exc.value)


def test_a_study_on_a_local_cluster_then_resumed(tmp_path, capsys, built_lib):
    """The default path: ``pcs sweep`` starts a LocalCluster; 2 runs x 2 controllers = 4 rows; every output;
    ``--resume`` runs nothing again."""
    import pyarrow.parquet as pq

    from pcs.cli import main

    p = _write(tmp_path, STUDY)
    out = tmp_path / "res"
    assert main(["sweep", str(p), "--out", str(out)]) == 0
    err = capsys.readouterr().err
    assert "pcs sweep: 2/2 runs done" in err and "ETA" in err
    rows = (out / "results.csv").read_text().splitlines()
    assert len(rows) == 1 + 4 and rows[0].startswith("run,cycle,climate,T_amb_C,RH_pct,solar_Wm2,occupants")
    table = pq.read_table(out / "results.parquet")
    assert table.num_rows == 4 and "E_all_vs_benchmark_pct" in table.column_names
    by = {(r["climate"], r["controller"]): r for r in table.to_pylist()}
    assert by[("hot", "benchmark")]["E_all_vs_benchmark_pct"] == 0.0
    assert by[("43C-20pct", "pcs-const")]["solar_Wm2"] == 600.0
    assert (out / "heatmap_E_all_vs_benchmark_pct.png").is_file() and (out / "summary.md").is_file()
    assert json.loads((out / "failed.json").read_text()) == {}
    cell = out / "cells" / "sc03-hot-sqp"
    assert json.loads((cell / "summary.json").read_text())["duration_s"] == 30.0
    assert (cell / "cell.json").is_file() and (cell / "report.md").is_file()
    before = (out / "results.csv").read_text()
    assert main(["sweep", str(p), "--out", str(out), "--resume", "--quiet"]) == 0
    assert "0 runs done, 2 resumed, 0 failed" in capsys.readouterr().out
    assert (out / "results.csv").read_text() == before


def test_a_study_through_a_scheduler_address_reports_a_failed_run(tmp_path, built_lib):
    """A scheduler and workers on loopback, reached by address (``--scheduler``'s code path); a run whose
    cycle file vanished after the study was read fails with its error, the others finish."""
    from dask.distributed import LocalCluster

    csv = tmp_path / "short.csv"
    csv.write_text("time_s,speed_kmh\n0,0\n10,20\n20,0\n")
    p = _write(tmp_path, STUDY.replace('cycles = ["sc03"]', 'cycles = ["sc03", "short.csv"]'))
    study = load_study(p)
    csv.unlink()
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
                      dashboard_address=None) as cluster:
        assert cluster.scheduler_address.startswith("tcp://127.0.0.1:")
        res = run_sweep(study, tmp_path / "res", scheduler=cluster.scheduler_address, progress=False)
    assert sorted(res["failed"]) == ["short-43C-20pct-sqp", "short-hot-sqp"]
    assert all("short.csv" in e for e in res["failed"].values())
    assert res["ran"] == 4 and len(res["rows"]) == 4 and {r["cycle"] for r in res["rows"]} == {"sc03"}
    failed = json.loads((tmp_path / "res" / "failed.json").read_text())
    assert sorted(failed) == sorted(res["failed"])
    assert "Failed runs" in (tmp_path / "res" / "summary.md").read_text()


def test_a_study_s_intake_policy_reaches_its_runs(tmp_path):
    """``fresh_air = "economizer"`` in [study]: every run's HIL configuration has it (the benchmark's door opens
    on the soaked cabin at 25 degC), and a study without it recirculates."""
    from pcs.hil.sweep import run_cell

    text = STUDY.replace('duration_s = 30', 'duration_s = 30\nfresh_air = "economizer"').replace("T_amb_C = 35", "T_amb_C = 25")
    study = load_study(_write(tmp_path, text))
    assert study.fresh_air == "economizer" and load_study(_write(tmp_path, STUDY, "plain.toml")).fresh_air == "recirc"
    run = dict(runs_of(study)[0], controllers=["benchmark"])
    assert run["fresh_air"] == "economizer"
    s = run_cell(run, tmp_path / "cell")
    assert s["settings"]["fresh_air"] == "economizer" and s["controllers"]["benchmark"]["fresh_air_s"] == pytest.approx(30.0)
