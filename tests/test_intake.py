"""The intake door's economizer (pcs.plant.intake) and its use in the HIL runs (HilConfig.fresh_air)."""

from dataclasses import replace

import pytest

from pcs.plant.intake import Economizer
from pcs.plant.plant import Plant, PlantCommand, Conditions


def _measurement(T_cab_C, RH_cab, T_amb_C):
    m = Plant().step(PlantCommand(5.0, 0.1), Conditions(0.0, T_amb_C))
    return replace(m, T_cab_C=T_cab_C, RH_cab=RH_cab, T_amb_C=T_amb_C)


def test_the_door_opens_on_the_enthalpy_gap_with_hysteresis():
    e = Economizer(0.50, dh_open_J_kg=1000.0, dh_close_J_kg=0.0)
    # hand-computed: h = 1006 T + w (2.501e6 + 1860 T); outside 25 degC / 50 % (w 9.857 g/kg): 50.26 kJ/kg;
    # a soaked cabin at 45 degC / 23 % (w 13.84 g/kg): 81.04 kJ/kg
    soaked = _measurement(45.0, 0.23, 25.0)
    assert e.enthalpy_gap_J_kg(soaked) == pytest.approx(81.04e3 - 50.26e3, abs=20.0)
    assert e.door(soaked) == 1.0
    # the cabin at the outside air's state: the gap is 0 -> the door closes, and stays shut inside the band
    same = _measurement(25.0, 0.50, 25.0)
    assert abs(e.enthalpy_gap_J_kg(same)) < 1e-6
    assert e.door(same) == 0.0
    t = 25.0
    while e.enthalpy_gap_J_kg(_measurement(t, 0.50, 25.0)) < 500.0:  # half the opening gap
        t += 0.05
    assert e.door(_measurement(t, 0.50, 25.0)) == 0.0
    # a humid outside (30 degC / 70 %: 78 kJ/kg) is dearer than a cooled, dried cabin: recirculation
    assert Economizer(0.70).door(_measurement(27.0, 0.35, 30.0)) == 0.0


@pytest.mark.parametrize("kw, field", [({"RH_amb": 1.2}, "RH_amb"), ({"RH_amb": 0.5, "dh_open_J_kg": -1.0}, "dh_open"),
                                       ({"RH_amb": 0.5, "dh_open_J_kg": float("nan")}, "dh_open_J_kg")])
def test_bad_economizer_settings_are_refused_by_name(kw, field):
    with pytest.raises(ValueError, match=field):
        Economizer(**kw)


def test_the_benchmark_with_the_economizer_purges_and_saves_at_cooler_comfort():
    """SC03 at 25 degC / 50 %, 150 s: the benchmark purges its soaked cabin with outside air (the door opens at
    key-on and closes by itself), and uses less energy for a cooler cabin than in recirculation."""
    from pcs.hil.comfort import comfort_series
    from pcs.hil.loop import HilConfig, run_controller
    from pcs.plant.cycles import load_cycle
    import numpy as np

    cond = {"T_amb_C": 25.0, "RH_amb": 0.50, "solar_Wm2": 850.0}
    cyc = load_cycle("sc03")
    runs = {p: run_controller("benchmark", cyc, HilConfig(conditions=cond, duration_s=150.0, fresh_air=p))
            for p in ("recirc", "economizer")}
    ts = runs["economizer"]["ts"]
    open_s = float(np.sum(ts["f_fresh"]) * 0.1)
    assert ts["f_fresh"][0] == 1.0 and ts["f_fresh"][-1] == 0.0 and 30.0 < open_s < 120.0
    assert np.all(runs["recirc"]["ts"]["f_fresh"] == 0.0)
    assert runs["economizer"]["totals"]["E_all_kJ"] < 0.95 * runs["recirc"]["totals"]["E_all_kJ"]
    s = {p: np.mean(comfort_series(r["ts"], cond)["SET_C"]) for p, r in runs.items()}
    assert s["economizer"] < s["recirc"]


def test_an_unknown_door_policy_is_refused_by_name():
    from pcs.hil.loop import HilConfig, run_controller
    from pcs.plant.cycles import load_cycle

    with pytest.raises(ValueError, match="fresh_air"):
        run_controller("benchmark", load_cycle("sc03"), HilConfig(duration_s=3.0, fresh_air="open"))
