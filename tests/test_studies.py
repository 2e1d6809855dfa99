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
