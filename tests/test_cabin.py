"""design/cabin.py and its identification (plant/identify.py: identify_cabin)."""

import json

import casadi as ca
import numpy as np
import pytest

from pcs.design.cabin import CabinModel, load_cabin
from pcs.errors import ProblemError
from pcs.plant.identify import TS_S
from pcs.plant.params import DEFAULT_PARAMS as P


@pytest.fixture(scope="module")
def result():
    from pcs.plant.identify import identify_cabin

    return identify_cabin()


def test_identification_recovers_the_plants_capacities_and_conductances(result):
    """The grey box's per-step coefficients against the plant's physical constants (within 5 %)."""
    m = result["model"]
    assert TS_S * 1000.0 / m.c_hvac == pytest.approx(P.C_air_J_K, rel=0.05)     # measured 20.2 kJ/K vs 20.0
    assert m.c_int == pytest.approx(P.hA_int_W_K * TS_S / P.C_air_J_K, rel=0.05)
    assert m.i_cab == pytest.approx(P.hA_int_W_K * TS_S / P.C_int_J_K, rel=0.05)
    assert m.c_occ == pytest.approx(P.Q_occ_sens_W * TS_S / P.C_air_J_K, rel=0.05)


def test_the_model_predicts_the_validation_runs_free_running(result):
    v = result["validation"]                   # measured: R² 0.998, free-run RMSE 0.162 K, worst 0.26 K
    assert v["r2_dT_cab"] > 0.99
    assert v["freerun_rmse_T_cab_K"] < 0.3 and v["freerun_max_err_T_cab_K"] < 0.5


def test_the_preset_is_the_identification_and_is_deterministic(result, tmp_path):
    from pcs.plant.identify import write_cabin_preset

    p = tmp_path / "cabin.json"
    write_cabin_preset(result, p)
    got, committed = load_cabin(p).to_dict(), load_cabin().to_dict()   # the committed preset is reproducible
    assert got == pytest.approx(committed, rel=1e-4)
    text = p.read_text()
    write_cabin_preset(result, p)
    assert p.read_text() == text


def test_numpy_and_casadi_evaluate_the_same_step():
    m = load_cabin()
    x = ca.SX.sym("x", 6)
    f = ca.Function("f", [x], list(m.step(x[0], x[1], x[2], x[3], x[4], x[5])))
    rng = np.random.default_rng(1)
    for _ in range(20):
        v = [rng.uniform(20, 45), rng.uniform(20, 50), rng.uniform(0, 4000), rng.uniform(20, 45),
             rng.uniform(0, 1000), float(rng.integers(1, 5))]
        a, b = f(v)
        ra, rb = m.step(*v)
        assert float(a) == pytest.approx(ra, rel=1e-13) and float(b) == pytest.approx(rb, rel=1e-13)


def test_more_cooling_gives_a_cooler_cabin_and_sun_a_warmer_one():
    m = load_cabin()
    base = m.step(30.0, 32.0, 2000.0, 35.0, 850.0, 1)[0]
    assert m.step(30.0, 32.0, 3000.0, 35.0, 850.0, 1)[0] < base < m.step(30.0, 32.0, 2000.0, 35.0, 1000.0, 1)[0]


@pytest.mark.parametrize("text, where", [
    ('{"c_amb": 0.01}', "field 'c_int' missing"),
    ('{"c_amb": 0.01, "c_int": true}', "field 'c_int' must be a finite number"),
    ('{"c_amb": 0.01,\n\n "c_int": }', "line 3: not JSON"),
])
def test_a_bad_preset_names_the_file_and_the_field(tmp_path, text, where):
    p = tmp_path / "bad.json"
    p.write_text(text)
    with pytest.raises(ProblemError, match=f"bad.json.*{where}"):
        load_cabin(p)


def test_the_command_line_writes_results_and_a_figure(tmp_path, capsys):
    from pcs.cli import main

    assert main(["identify", "--cabin", "--power"]) == 2
    assert "--power and --cabin: choose one" in capsys.readouterr().err
    assert main(["identify", "--cabin", "--out", str(tmp_path)]) == 0
    assert set(json.loads((tmp_path / "cabin.json").read_text())["model"]) == set(CabinModel.__dataclass_fields__)
    assert (tmp_path / "fig_cabin_validation.png").stat().st_size > 10_000
    assert "run 6/6" in capsys.readouterr().err
