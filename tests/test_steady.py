"""The steady-state equal-SET study (pcs.hil.steady): its search, its consistency and its inputs."""

import json

import pytest

from pcs.errors import PcsError
from pcs.hil.steady import DRIFT_FLAG_K, SET_TOL_K, plot_steady, steady_markdown, steady_study

COND = {"T_amb_C": 35.0, "RH_amb": 0.40}


@pytest.fixture(scope="module")
def study():
    # one reference (the benchmark's lowest level) and two coil targets, the default holds (steady)
    return steady_study(COND, 40.0, levels=(0.07,), coils=(3.0, 7.0))


def test_the_benchmark_s_own_coil_finds_the_reference_again(study):
    """At the reference's own command the search must land on the reference: same flow, same power."""
    lev = study["levels"][0]
    x = lev["coils"][0]
    assert x["T_coil_C"] == 3.0 and x["matched"]
    assert x["W_bl_kgps"] == pytest.approx(0.07, abs=5e-4)
    assert abs(x["P_all_vs_reference_pct"]) < 0.1
    assert x["drift_K"] < DRIFT_FLAG_K and abs(lev["reference"]["drift_K"]) < DRIFT_FLAG_K
    # the reference is pcs-eco's model's fixed point by construction (its disturbances matched there)
    assert x["model"]["dSET_K"] == pytest.approx(0.0, abs=1e-6)
    assert x["model"]["P_all_vs_reference_pct"] == pytest.approx(0.0, abs=1e-6)


def test_a_warmer_coil_at_equal_steady_set_needs_more_air_and_less_power(study):
    """The measured finding (docs/measurements.md "Steady state at equal SET"): at the lowest level the
    7 degC coil holds the same SET with more air and -5.3 % power; the model sees a saving too."""
    lev = study["levels"][0]
    x = lev["coils"][1]
    assert x["matched"] and abs(x["SET_residual_K"]) <= SET_TOL_K
    assert x["W_bl_kgps"] > 0.075
    assert x["RH_cab_pct"] > lev["reference"]["RH_cab_pct"] and x["T_cab_C"] < lev["reference"]["T_cab_C"]
    assert x["P_all_vs_reference_pct"] < -2.0
    assert x["P_blower_W"] > lev["reference"]["P_blower_W"] and x["P_comp_W"] < lev["reference"]["P_comp_W"]
    assert x["model"]["P_all_vs_reference_pct"] < -2.0 and x["model"]["dSET_K"] < 0.05
    assert lev["best"]["T_coil_C"] == 7.0


def test_outputs_are_written_and_json_ready(study, tmp_path):
    md = steady_markdown(study)
    assert "least power at equal SET with the coil at 7 °C" in md
    assert md.count("\n| ") == 3  # header, two coil rows (the separator starts with "|-")
    plot_steady(study, tmp_path / "s.png")
    assert (tmp_path / "s.png").stat().st_size > 5000
    back = json.loads(json.dumps(study))
    assert back["levels"][0]["best"]["T_coil_C"] == 7.0


@pytest.mark.parametrize("kw, flag", [({"levels": (0.2,)}, "--levels"), ({"coils": (0.5,)}, "--coils"),
                                      ({"coils": ()}, "--coils"), ({"settle_s": 60.0}, "--hold/--settle")])
def test_bad_input_names_the_option(kw, flag):
    args = {"levels": (0.07,), "coils": (3.0,), **kw}
    with pytest.raises(PcsError, match=flag):
        steady_study(COND, 40.0, **args)


def test_cli_rejects_a_bad_list(tmp_path):
    import argparse

    from pcs.hil.cli import register

    ap = argparse.ArgumentParser()
    register(ap.add_subparsers(dest="command"))
    args = ap.parse_args(["steady-comfort", "--coils", "3,x", "--out", str(tmp_path / "o")])
    with pytest.raises(PcsError, match=r"--coils: 'x' is not a number"):
        args.func(args)
    assert not (tmp_path / "o").exists()
