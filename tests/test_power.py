"""design/power.py and its identification (plant/identify.py: identify_power)."""

import json

import casadi as ca
import numpy as np
import pytest

from pcs.design.power import POWER_PRESET, PowerModel, load_power, smax
from pcs.errors import ProblemError
from pcs.plant.params import DEFAULT_PARAMS


def test_smax_is_a_smooth_maximum_within_its_stated_error():
    a = np.linspace(-3, 3, 61)
    err = smax(a, 0.5) - np.maximum(a, 0.5)
    assert np.all(err >= 0.0) and np.max(err) <= 0.5 * 1e-3 + 1e-15


def test_the_preset_loads_and_numpy_and_casadi_evaluate_the_same_equations():
    m = load_power()
    x = ca.SX.sym("x", 6)
    f = ca.Function("P", [x], [m.P_total_W(x[0], x[1], x[2], x[3], x[4], x[5])])
    rng = np.random.default_rng(0)
    for _ in range(50):
        v = [rng.uniform(500, 4000), rng.uniform(0, 800), rng.uniform(2, 12), rng.uniform(20, 45),
             rng.uniform(0, 120), rng.uniform(0.04, 0.15)]
        assert float(f(v)) == pytest.approx(m.P_total_W(*v), rel=1e-12)


def test_the_power_model_is_monotone_where_the_physics_says_so():
    m = load_power()
    base = dict(DACP_W=2000.0, Q_latent_W=300.0, T_evap_C=5.0, T_amb_C=35.0, speed_kmh=40.0, W_bl_kgps=0.10)
    p0 = m.P_comp_W(**base)
    assert m.P_comp_W(**{**base, "T_evap_C": 9.0}) < p0      # a warmer coil: higher COP
    assert m.P_comp_W(**{**base, "T_amb_C": 43.0}) > p0      # a hotter condenser: lower COP
    assert m.P_comp_W(**{**base, "DACP_W": 2500.0}) > p0     # more load, more power
    assert m.P_comp_W(**{**base, "W_bl_kgps": 0.14}) > p0    # the blower's heat is coil load too
    assert m.P_blower_W(0.12) > m.P_blower_W(0.08)


def test_identification_recovers_the_blower_law_and_predicts_the_total(tmp_path):
    from pcs.plant.identify import identify_power, write_power_preset

    r = identify_power(runs_ident=(("udds", 35.0, 0.40, 5), ("hwfet", 43.0, 0.20, 7), ("udds", 30.0, 0.70, 9)),
                       runs_valid=(("sc03", 25.0, 0.50, 11),))
    # measured: R² total 0.965, energy +6.7 % (three runs at 30-43 degC extrapolated to 25 degC: the load term
    # of the COP map; the full identification, with a 25 degC-like validation: R² 0.977, -0.5 %). Before the
    # load term: R² 0.885, -1.8 %.
    k_plant = DEFAULT_PARAMS.P_bl_max_W / DEFAULT_PARAMS.W_bl_max_kgps ** 3
    assert r["model"].k_bl == pytest.approx(k_plant, rel=1e-3)
    v = r["validation"]
    assert v["r2_P_blower_W"] > 0.999
    assert v["r2_P_total_W"] > 0.9 and abs(v["energy_err_pct"]) < 8.0
    p = tmp_path / "power.json"
    write_power_preset(r, p)
    assert load_power(p) == r["model"]
    text = p.read_text()
    write_power_preset(r, p)
    assert p.read_text() == text                            # deterministic, no timestamp


@pytest.mark.parametrize("text, where", [
    ('{"a": [1, 2, 3, 4, 5, 6], "d": [1, 2, 3, 4], "d_min": 1.0}', "field 'k_bl' missing"),
    ('{"a": [1, 2, 3], "d": [1, 2, 3, 4], "d_min": 1.0, "k_bl": 1}', "field 'a' must be a list of 6"),
    ('{"a": [1, 2, 3, 4, 5, 6], "d": [1, 2, 3, 4], "d_min": "x", "k_bl": 1}', "field 'd_min' must be a finite"),
    ('{"a": [1, 2, 3, 4, 5, 6],\n "d": [1, 2, 3, 4\n', "line 3: not JSON"),
    ('3', "top level must be a JSON object"),
    ('["a", "d"]', "top level must be a JSON object"),
    ('{"a": [1, 2, 3, 4, 5, 6], "d": [1, 2, 3, 4], "d_min": 1' + '0' * 400 + ', "k_bl": 1}', "field 'd_min' must be"),
])
def test_a_bad_preset_names_the_file_and_the_field(tmp_path, text, where):
    p = tmp_path / "bad.json"
    p.write_text(text)
    with pytest.raises(ProblemError, match=f"bad.json.*{where}"):
        load_power(p)


def test_an_unreadable_preset_is_a_clear_error(tmp_path):
    p = tmp_path / "bad.json"
    p.write_bytes(b'{"a": "\xff\xfe"}')
    with pytest.raises(ProblemError, match="bad.json: not UTF-8"):
        load_power(p)
    with pytest.raises(ProblemError, match="cannot read"):
        load_power(tmp_path)


def test_a_missing_preset_says_how_to_make_it(tmp_path):
    with pytest.raises(ProblemError, match="none.json: model not found .run .pcs identify --power --write-preset"):
        load_power(tmp_path / "none.json")


def test_power_model_round_trips_through_its_dict():
    m = PowerModel((0.1, -0.02, 0.01, 0.05, -0.09), (-2.0, 1.0, 0.15, -0.9), 3.3, 74000.0)
    assert PowerModel(**{k: tuple(v) if isinstance(v, list) else v for k, v in m.to_dict().items()}) == m


def test_the_command_line_writes_results_and_a_figure_and_rejects_conflicting_flags(tmp_path, capsys):
    from pcs.cli import main

    assert main(["identify", "--power", "--moisture"]) == 2
    assert "--moisture and --power: choose one" in capsys.readouterr().err
    assert main(["identify", "--power", "--free-cabin"]) == 2
    assert main(["identify", "--power", "--out", str(tmp_path)]) == 0
    data = json.loads((tmp_path / "power.json").read_text())
    v = data["validation"]                      # measured: comp 0.876, EDF 0.951, total 0.918, energy -0.9 %
    assert v["r2_P_comp_W"] > 0.8 and v["r2_P_EDF_W"] > 0.9 and v["r2_P_total_W"] > 0.85
    assert abs(v["energy_err_pct"]) < 3.0
    committed = json.loads(POWER_PRESET.read_text())   # the committed preset is this identification
    for key in ("a", "d", "d_min", "k_bl"):
        assert data["model"][key] == pytest.approx(committed[key], rel=1e-4, abs=1e-9)
    assert (tmp_path / "fig_power_validation.png").stat().st_size > 10_000
    assert "run 6/6" in capsys.readouterr().err                 # progress, one line per run


def test_identified_models_are_not_listed_as_gamma_presets():
    from pcs.design.presets import preset_names

    names = preset_names()
    assert "plant" in names and not {"power", "cabin", "moisture"} & set(names)


def test_the_fan_duty_study_finds_the_duty_of_least_power_on_the_plant():
    """A hot highway point: the plant's head-pressure map runs the fan far harder than pays (measured in the
    full study: duty 0.76 against an optimum of 0.47, 6.9 % of compressor + fan power at 90 km/h, 43 degC)."""
    from pcs.plant.identify import duty_power, edf_duty_points

    pts = edf_duty_points(speeds_kmh=(90.0,), climates=((43.0, 0.2, 31.0),), coils_C=(3.0,), flows_kgps=(0.09,),
                          duties=(0.33, 0.45, 0.6, 0.8, 1.0), hold_s=60.0)
    assert pts["P_W"].shape == (1, 5) and pts["u_opt"].shape == (1,)
    row = pts["P_W"][0]
    assert row[-1] > row.min() + 100.0                         # full fan costs more than it saves
    assert 0.33 <= pts["u_opt"][0] < pts["u_map"][0] - 0.15    # the plant's map runs the fan too hard
    assert pts["P_opt_W"][0] < duty_power(pts, pts["u_map"])[0] * 0.97
    assert pts["P_opt_W"][0] <= row.min() + 1e-9


def test_a_point_the_protection_held_near_one_duty_has_its_optimum_among_the_measured_levels():
    """The study's idle point at 43 degC (duties the fan ran at and compressor + fan power, W, as measured,
    rounded): the protection held six requests at 0.78..0.80, so the curve is a line through two levels, not a
    cubic that swings between the cluster and full duty (on these values it put the optimum at 0.925 and
    1338 W; on the unrounded point at 0.93 and 612 W)."""
    from pcs.plant.identify import _curve_min, duty_power

    U = np.array([[0.786, 0.781, 0.780, 0.780, 0.780, 0.800, 1.0]])
    P = np.array([[1708.02, 1703.81, 1702.65, 1702.48, 1702.46, 1703.42, 1803.22]])
    u_opt, p_opt = _curve_min(U, P)
    assert 0.78 <= u_opt[0] <= 0.80 and P.min() - 5.0 <= p_opt[0] <= P.min() + 1.0
    with pytest.raises(ValueError, match="not finite"):
        _curve_min(np.where(U == 1.0, np.nan, U), P)
    grid = np.linspace(0.78, 1.0, 23)
    along = duty_power({"U": np.repeat(U, len(grid), 0), "P_W": np.repeat(P, len(grid), 0)}, grid)
    assert along.min() > P.min() - 5.0 and along.max() < P.max() + 5.0     # within 5 W of what was measured


def test_the_duty_map_fit_recovers_a_known_map_with_its_floor():
    from pcs.plant.identify import EdfMap, _curve_min, fit_edf_map

    true = EdfMap((0.1, 0.2, 0.004, -0.3), 0.33)
    rng = np.random.default_rng(3)
    n = 60
    q, t, v = rng.uniform(1000, 4000, n), rng.uniform(25, 43, n), rng.choice([0.0, 40.0, 90.0], n)
    duties = np.asarray((0.33, 0.40, 0.48, 0.57, 0.67, 0.80, 1.0))
    u_star = true.duty(q, t, v)
    P = 1000.0 + 800.0 * (duties[None, :] - u_star[:, None]) ** 2      # least power at the true duty
    u_opt, p_opt = _curve_min(np.tile(duties, (n, 1)), P)
    assert np.max(np.abs(u_opt - u_star)) < 0.005 and np.max(np.abs(p_opt - 1000.0)) < 0.1
    got = fit_edf_map({"duties": duties, "u_opt": u_opt, "Q_coil_W": q, "T_amb_C": t, "speed_kmh": v})
    assert got.u_min == 0.33
    assert np.max(np.abs(got.duty(q, t, v) - u_star)) < 0.01
    assert true.duty(0.0, 0.0, 500.0) == pytest.approx(0.33, abs=1e-3)   # the floor
    assert true.duty(1e5, 40.0, 0.0) == 1.0                                # full duty at most
    d = true.to_dict()
    assert EdfMap(tuple(d["e"]), d["u_min"]) == true                        # round trip through JSON's lists
