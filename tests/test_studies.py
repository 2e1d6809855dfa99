"""Speed sensitivity (paper Fig. 3-4) and COP / eq. (4) (paper Fig. 6) on the plant."""

import numpy as np
import pytest

from pcs.plant.studies import cop_study, speed_sensitivity


@pytest.fixture(scope="module")
def ss():
    return speed_sensitivity(speeds_kmh=(0, 30, 60, 90), duration_s=600.0)


def test_speed_sensitivity_monotone_and_in_band(ss):
    e = np.array(ss["E_tot_kJ"])
    assert np.all(np.diff(e) < 0.0)
    assert np.all(np.diff(ss["E_comp_kJ"]) < 0.0)
    assert np.all(np.diff(ss["E_EDF_kJ"]) < 0.0)
    assert 10.0 <= ss["E_tot_drop_pct"] <= 17.0, ss["E_tot_drop_pct"]


def test_same_cooling_at_every_speed(ss):
    assert ss["DACP_max_dev_pct"] < 1.0
    assert np.ptp(ss["E_DACE_kJ"]) / np.mean(ss["E_DACE_kJ"]) < 0.005


def test_eq4_estimate_tracks_compressor_power():
    c = cop_study(duration_s=300.0)
    assert abs(c["energy_err_pct"]) < 5.0
    assert c["mean_abs_pct_err"] < 5.0
    ok = ~np.isnan(c["COP_ctrl"])
    assert np.all((c["COP_ctrl"][ok] > 0.5) & (c["COP_ctrl"][ok] < 6.0))


def _parser():
    import argparse

    from pcs.plant.cli import register

    ap = argparse.ArgumentParser()
    register(ap.add_subparsers(dest="command"))
    return ap


def test_plant_run_cli_writes_outputs(tmp_path):
    import json

    f = tmp_path / "short.csv"
    f.write_text("time_s,speed_kmh\n0,0\n60,50\n120,0\n")
    args = _parser().parse_args(["plant-run", "--cycle", str(f), "--out", str(tmp_path / "o"), "--every", "10"])
    args.func(args)
    s = json.loads((tmp_path / "o" / "summary.json").read_text())
    assert s["duration_s"] == pytest.approx(120.0)
    assert s["E_DACE_kJ"] > 0 and s["cycle"] == "short"
    assert (tmp_path / "o" / "plant_run.png").stat().st_size > 1000
    lines = (tmp_path / "o" / "timeseries.csv").read_text().splitlines()
    assert lines[0].startswith("t_s,") and len(lines) == 121


def test_plant_run_cli_bad_cycle_names_file(tmp_path):
    from pcs.errors import InputFileError

    f = tmp_path / "bad.csv"
    f.write_text("time_s,speed_kmh\n0,0\n1,-3\n")
    args = _parser().parse_args(["plant-run", "--cycle", str(f), "--out", str(tmp_path / "o")])
    with pytest.raises(InputFileError, match=r"bad\.csv:3"):
        args.func(args)
