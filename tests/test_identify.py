"""System identification of eq. (1), (3) on the plant: quality on validation data."""

import json

import numpy as np
import pytest

from pcs.design import model
from pcs.plant.identify import identify, write_preset


@pytest.fixture(scope="module")
def result():
    return identify(ident_s=2400.0, valid_s=1200.0)


def test_validation_r2_at_least_0_9(result):
    assert result["r2_dTevap"] >= 0.9, result["r2_dTevap"]
    assert result["r2_Tdischarge"] >= 0.9, result["r2_Tdischarge"]
    assert result["nrmse_dTevap"] < 0.1
    assert result["nrmse_Tdischarge"] < 0.05


def test_experiment_is_informative(result):
    lo, hi = result["T_cab_range_C"]
    assert 27.5 <= lo and hi <= 32.5 and hi - lo > 2.0  # cabin held in its band, but moving
    assert result["frac_at_limits"] < 0.05


def test_gamma_is_physical(result):
    g = result["gamma"]
    assert len(g) == 7
    assert -1.0 < g[0] < 0.0  # T_evap converges to its target
    assert g[2] < 0.0  # more air now -> warmer coil at the next sample (negative: T_evap - T_amb < 0)
    assert g[4] + g[5] == pytest.approx(1.0, abs=0.1)  # discharge air mixes coil-outlet and cabin air
    # the model with these gamma follows the plant's T_evap in a free run
    assert result["freerun_rmse_Tevap_K"] < 0.5


def test_preset_written_and_loadable(result, tmp_path):
    f = tmp_path / "plant.json"
    data = write_preset(result, f)
    back = json.loads(f.read_text())
    assert back["version"] == 1 and back["gamma"] == data["gamma"]
    for k in ("source", "r2_dTevap", "r2_Tdischarge", "frac_at_limits"):
        assert k in back
    # the gamma drive the shared model equations
    te = model.t_evap_next(back["gamma"], 10.0, 0.1, 0.0, 5.0, 35.0)
    assert te < 10.0
    text = f.read_text()
    write_preset(result, f)
    assert f.read_text() == text and "created" not in text     # deterministic: no timestamp
    assert not list(tmp_path.glob(".*.tmp"))                     # written atomically, no temp file left


def test_free_running_cabin_is_less_informative():
    free = identify(ident_s=1800.0, valid_s=900.0, hold_cabin=False)
    held = identify(ident_s=1800.0, valid_s=900.0)
    assert free["r2_dTevap"] < held["r2_dTevap"]
    assert np.isfinite(free["gamma"]).all()


def test_moisture_balance_identified_on_the_plant():
    """pcs identify --moisture: the condensate model and the cabin's moisture store, validated."""
    from pcs.design.moisture import load_moisture
    from pcs.plant.identify import identify_moisture
    from pcs.plant.params import DEFAULT_PARAMS

    r = identify_moisture()  # the settings of the committed preset
    m = r["model"]
    assert r["r2_condensate"] >= 0.9 and r["r2_dw_dt"] >= 0.9
    p = DEFAULT_PARAMS
    assert m.M_kg == pytest.approx(p.m_air_cab_kg * p.moisture_buffer, rel=0.1)  # the plant's air + textiles
    assert -0.6 < m.a_eps < -0.2  # NTU ~ W^-0.4 on the plant's coil
    assert r["source"]["G0_kgps"] == pytest.approx(4 * p.m_occ_water_kgps, rel=0.2)  # four occupants
    committed = load_moisture()
    assert committed.to_dict() == pytest.approx(m.to_dict(), rel=1e-9)  # the committed preset is reproducible
