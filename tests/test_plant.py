"""Physics of the A/C plant: energy balances, pressures, T_evap tracking, air-flow effect."""

from dataclasses import replace

import numpy as np
import pytest

from pcs.plant.benchmark import BenchmarkController
from pcs.plant.cycles import constant_cycle, load_cycle
from pcs.plant.params import DEFAULT_PARAMS, SoakState
from pcs.plant.plant import Conditions, Plant, PlantCommand
from pcs.plant.run import run_cycle


class Const:
    """Constant command (target degC, blower kg/s)."""

    dt_s = 0.1

    def __init__(self, targ, w):
        self.cmd = PlantCommand(targ, w)

    def step(self, m, pv):
        return self.cmd


@pytest.fixture(scope="module")
def sc03_run():
    return run_cycle(BenchmarkController(), load_cycle("sc03"), duration_s=300.0)


def test_cabin_energy_balance_closes(sc03_run):
    pl = sc03_run["plant"]
    L = pl.ledger
    p = pl.p
    soak = SoakState()
    dU = p.C_air_J_K * (pl.T_cab - soak.T_cab_C) + p.C_int_J_K * (pl.T_int - soak.T_int_C)
    inflow = L["cab_shell"] + L["cab_solar_air"] + L["cab_occ"] + L["cab_inf"] + L["cab_hvac"] + L["int_solar"]
    # the interior-to-air exchange is internal: it cancels
    assert abs(inflow - dU) <= 0.01 * (abs(L["cab_hvac"]))
    # and the HVAC term is the DACP plus the blower and duct heat (positive) -> cabin cooling < DACE
    ts = sc03_run["ts"]
    E_dace = np.sum(ts["DACP_W"]) * p.dt_s
    assert -L["cab_hvac"] < E_dace * 1.02 + np.sum(ts["P_blower_W"]) * p.dt_s


def test_evaporator_energy_balance_closes(sc03_run):
    pl = sc03_run["plant"]
    L = pl.ledger
    p = pl.p
    dU = p.C_evap_J_K * (pl.T_we - SoakState().T_evap_C)
    assert abs(L["evap_air"] - L["evap_ref"] - dU) <= 0.01 * L["evap_air"]
    # the air side's enthalpy drop is its sensible plus latent parts (within 1 %)
    assert abs(L["evap_sens"] + L["evap_latent"] - L["evap_air"]) <= 0.01 * L["evap_air"]
    # refrigerant loop: condenser heat = evaporator heat + shaft work
    assert L["cond_ref"] == pytest.approx(L["evap_ref"] + L["comp_shaft"], rel=1e-9)
    assert L["evap_latent"] > 0.0  # the soaked, humid cabin condenses water on the coil


def test_pressures_in_service_manual_band():
    """35 degC ambient, idle, blower high, cabin at ambient (doors-open service check).

    The manual's band is for a belt-driven system whose suction settles near
    0.25 MPa g; the electric compressor is given the matching 7 degC target.
    """
    pl = Plant(soak=SoakState(T_cab_C=35.0, T_int_C=35.0, T_evap_C=10.0, T_cond_C=50.0, RH_cab=0.4))
    cmd = PlantCommand(7.0, 0.15)
    cond = Conditions(0.0, 35.0, 0.40, 0.0)
    for _ in range(1200):
        pl.T_cab = 35.0  # held by the open doors
        pl.T_int = 35.0
        m = pl.step(cmd, cond)
    assert 1.50 <= m.p_high_MPa_g <= 1.82, m.p_high_MPa_g
    assert 0.23 <= m.p_low_MPa_g <= 0.28, m.p_low_MPa_g


def test_tevap_tracks_constant_target():
    r = run_cycle(Const(6.0, 0.09), constant_cycle(30.0, 400.0),
                  soak=SoakState(T_cab_C=30.0, T_int_C=30.0, T_evap_C=8.0, T_cond_C=45.0, RH_cab=0.3))
    te = r["ts"]["T_evap_C"][-1000:]
    assert np.max(np.abs(te - 6.0)) < 0.5


def test_tevap_rises_when_air_flow_rises():
    soak = SoakState(T_cab_C=30.0, T_int_C=30.0, T_evap_C=5.0, T_cond_C=45.0, RH_cab=0.3)
    pl = Plant(soak=soak)
    cond = Conditions(30.0)
    for _ in range(1500):
        m = pl.step(PlantCommand(5.0, 0.06), cond)
    te0 = m.T_evap_C
    peak = te0
    for _ in range(300):
        m = pl.step(PlantCommand(5.0, 0.14), cond)
        peak = max(peak, m.T_evap_C)
    assert peak > te0 + 0.5  # transient rise before the compressor loop catches up


def test_more_ram_air_lowers_head_pressure_and_compressor_power():
    soak = SoakState(T_cab_C=30.0, T_int_C=30.0, T_evap_C=3.0, T_cond_C=45.0, RH_cab=0.3)
    out = {}
    for v in (0.0, 90.0):
        pl = Plant(soak=soak)
        for _ in range(1500):
            pl.T_cab = 30.0
            m = pl.step(PlantCommand(3.0, 0.10), Conditions(v))
        out[v] = m
    assert out[90.0].m_air_cond_kgps > out[0.0].m_air_cond_kgps
    assert out[90.0].p_high_MPa_g < out[0.0].p_high_MPa_g
    assert out[90.0].P_comp_W + out[90.0].P_EDF_W < out[0.0].P_comp_W + out[0.0].P_EDF_W


def test_r1234yf_selectable():
    p = replace(DEFAULT_PARAMS, fluid="R1234yf")
    r = run_cycle(Const(3.0, 0.12), constant_cycle(30.0, 120.0), params=p)
    m = r["ts"]
    assert m["T_evap_C"][-1] < 8.0
    assert 0.1 < m["p_low_MPa_g"][-1] < 0.4
    assert m["COP"][-1] > 1.0


def test_freeze_protection_and_limits():
    pl = Plant(soak=SoakState(T_cab_C=20.0, T_int_C=20.0, T_evap_C=5.0, T_cond_C=40.0, RH_cab=0.3))
    cond = Conditions(50.0, 20.0, 0.4, 0.0)
    ns = []
    for _ in range(3000):
        m = pl.step(PlantCommand(-10.0, 0.03), cond)  # target below the accepted range
        ns.append(m.N_comp_rpm)
        assert m.T_evap_C > DEFAULT_PARAMS.T_freeze_off_C - 0.5
        assert m.T_evap_targ_C == DEFAULT_PARAMS.T_targ_min_C
    assert max(ns) <= DEFAULT_PARAMS.N_max_rpm + 1e-9


def test_run_cycle_memory_per_plant_step_is_its_series_only():
    """Issue 14, item 5: run_cycle keeps no Python object per plant step (a preallocated row of doubles
    each), so a run's memory grows by its series' bytes: measured with tracemalloc (numpy reports its
    buffers to it), the growth from 600 to 3000 plant steps stays under 1.5x the series' own bytes."""
    import tracemalloc
    from pcs.plant.run import MEASUREMENT_FIELDS

    def peak(duration_s):
        tracemalloc.start()
        run_cycle(Const(3.0, 0.12), constant_cycle(0.0, 400.0), duration_s=duration_s)
        p = tracemalloc.get_traced_memory()[1]
        tracemalloc.stop()
        return p

    peak(10.0)  # warm the plant's lazy state (CoolProp tables) outside the measurement
    per_step = (peak(300.0) - peak(60.0)) / 2400
    series_bytes = 8 * (len(MEASUREMENT_FIELDS) + 3)
    assert per_step < 1.5 * series_bytes, f"{per_step:.0f} B per plant step, the series take {series_bytes}"


def test_the_fan_follows_a_duty_request_inside_its_range_and_keeps_its_high_pressure_protection():
    soak = SoakState(T_cab_C=28.0, T_int_C=28.0, T_evap_C=5.0, T_cond_C=45.0, RH_cab=0.3)
    p = DEFAULT_PARAMS
    got = {}
    for req in (None, 0.1, 0.5, 0.9, 2.0):
        pl = Plant(soak=soak)
        for _ in range(600):
            pl.T_cab = 28.0
            m = pl.step(PlantCommand(5.0, 0.10, req), Conditions(40.0, 30.0))
        got[req] = m
    assert got[0.5].u_fan == pytest.approx(0.5, abs=1e-6) and got[0.9].u_fan == pytest.approx(0.9, abs=1e-6)
    assert got[0.1].u_fan == pytest.approx(p.u_fan_min, abs=1e-6)       # clipped to the fan's minimum
    assert got[2.0].u_fan == pytest.approx(1.0, abs=1e-6)
    assert got[None].u_fan != pytest.approx(0.5, abs=1e-3)             # the plant's own map otherwise
    # more fan: lower head pressure, more fan power (P = P_max u^3)
    assert got[0.9].p_high_MPa_g < got[0.5].p_high_MPa_g
    assert got[0.9].P_EDF_W == pytest.approx(p.P_EDF_max_W * 0.9 ** 3, rel=1e-6)
    # above the map's full-fan head pressure the request is overridden (a hot, still condenser)
    pl = Plant(soak=SoakState(T_cab_C=45.0, T_int_C=50.0, T_evap_C=10.0, T_cond_C=70.0, RH_cab=0.3))
    m = None
    for _ in range(300):
        m = pl.step(PlantCommand(2.0, 0.15, p.u_fan_min), Conditions(0.0, 48.0))
    assert m.p_high_MPa_g > p.p_fan_hi_MPa_g and m.u_fan > 0.99
    with pytest.raises(ValueError, match="u_fan_req is NaN"):
        Plant(soak=soak).step(PlantCommand(5.0, 0.1, float("nan")), Conditions(40.0, 30.0))


class Door:
    """Constant command with the intake door at ``f`` (fresh-air fraction)."""

    dt_s = 0.1

    def __init__(self, targ, w, f):
        self.cmd = PlantCommand(targ, w, f_fresh=f)

    def step(self, m, pv):
        return self.cmd


def test_fresh_air_the_coil_cools_the_outside_air_and_the_balances_still_close():
    """The intake door (f_fresh): the coil's inlet is the outside air, the cabin's moisture moves to the
    outside air's, the cabin and evaporator balances close as in recirculation, and DACP is the paper's
    fresh-air form c_p (T_amb - T_discharge) W."""
    from pcs.plant.cabin import w_from_rh

    cond = {"T_amb_C": 25.0, "RH_amb": 0.50, "solar_Wm2": 850.0}
    runs = {f: run_cycle(Door(15.0, 0.12, f), constant_cycle(30.0, 200.0), conditions=cond, duration_s=120.0)
            for f in (0.0, 1.0)}
    fresh, recirc = runs[1.0], runs[0.0]
    ts = fresh["ts"]
    assert np.all(ts["f_fresh"] == 1.0) and np.all(recirc["ts"]["f_fresh"] == 0.0)
    # DACP is the cooling of the outside air to the discharge
    T_dis, W = ts["T_discharge_C"], ts["W_bl_kgps"]
    assert np.allclose(ts["DACP_W"], DEFAULT_PARAMS.cp_air_J_kgK * (ts["T_amb_C"] - T_dis) * W, rtol=1e-12, atol=1e-9)
    # a coil at 15 degC, mostly above the outside air's dew point (13.9 degC): the cabin's moisture goes from
    # the soak's 13.8 g/kg to about the outside air's 9.9 g/kg (the exchange, W f (w_amb - w_cab))
    w0, w1 = (w_from_rh(t, h) for t, h in zip(ts["T_cab_C"][[0, -1]], ts["RH_cab"][[0, -1]]))
    w_amb = w_from_rh(25.0, 0.50)
    assert abs(w1 - w_amb) < 0.1 * (w0 - w_amb)
    assert np.all(ts["Q_latent_W"][ts["T_evap_C"] > 14.0] == 0.0)
    # the 45 degC cabin is purged with 25 degC air: cooler than recirculation at the same coil and flow
    assert ts["T_cab_C"][-1] < recirc["ts"]["T_cab_C"][-1] - 0.5
    pl = fresh["plant"]
    L, p, soak = pl.ledger, pl.p, SoakState()
    dU = p.C_air_J_K * (pl.T_cab - soak.T_cab_C) + p.C_int_J_K * (pl.T_int - soak.T_int_C)
    inflow = L["cab_shell"] + L["cab_solar_air"] + L["cab_occ"] + L["cab_inf"] + L["cab_hvac"] + L["int_solar"]
    assert abs(inflow - dU) <= 0.01 * abs(L["cab_hvac"])
    dU_e = p.C_evap_J_K * (pl.T_we - soak.T_evap_C)
    assert abs(L["evap_air"] - L["evap_ref"] - dU_e) <= 0.01 * L["evap_air"]
    assert abs(L["evap_sens"] + L["evap_latent"] - L["evap_air"]) <= 0.01 * L["evap_air"]


@pytest.mark.parametrize("f", [-0.1, 1.5, float("nan"), None, "open"])
def test_a_fresh_air_fraction_outside_0_to_1_is_refused_by_name_before_the_plant_moves(f):
    pl = Plant()
    before = (pl.t, pl.N, pl.I_N, pl.u_fan, pl.T_cab, pl.W_bl)
    with pytest.raises(ValueError, match="f_fresh"):
        pl.step(PlantCommand(5.0, 0.1, f_fresh=f), Conditions(0.0))
    assert (pl.t, pl.N, pl.I_N, pl.u_fan, pl.T_cab, pl.W_bl) == before
