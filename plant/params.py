"""Every parameter of the physics-based A/C plant, in one place, with its source.

The plant is a stand-in for Ford's ACSim (Wang et al., CCTA 2019, Sec. II).
Reference figures are from ``shared/notes/plant-reference.md`` (cited below as
*[ref]*), which collects public sources: JRC MAC model (glazing), FASTSim
(cabin), AixLib / Modelica Buildings (compressor, heat exchangers), ACHP
(wet coil), production component data (compressor, fans, blower) and
40 CFR 86.160-00 (SC03 test conditions).  Values marked *calibrated* were
adjusted within the cited range so that the benchmark controller over SC03
lands near the paper's Table I benchmark row; ``docs/plant.md`` records how.

Units are SI except where the field name says otherwise (``_C`` degC,
``_kmh`` km/h, ``_rpm`` rev/min, ``_MPa_g`` MPa gauge).
"""

from dataclasses import dataclass, field, fields, replace

__all__ = ["REFRIGERANTS", "PlantParams", "SC03_CONDITIONS", "SC03_SOAK", "SoakState", "DEFAULT_PARAMS", "describe"]


def _p(value, source):
    """A dataclass field with a default and its source in the metadata."""
    return field(default=value, metadata={"source": source})


#: Refrigerants the plant model runs with (CoolProp names; ``--refrigerant``).
REFRIGERANTS = ("R134a", "R1234yf")


@dataclass(frozen=True)
class PlantParams:
    """Parameters of the plant (immutable; use :func:`dataclasses.replace`).

    Each field's ``metadata['source']`` says where the value comes from;
    :func:`describe` prints the table.
    """

    # ---------------------------------------------------------------- time
    dt_s: float = _p(0.1, "paper Sec. IV-B: ACSim outputs sampled at 0.1 s")

    # ---------------------------------------------------------------- cabin
    C_air_J_K: float = _p(20.0e3, "[ref] FASTSim-type cabin: air + fast furnishings 12-25 kJ/K")
    C_int_J_K: float = _p(90.0e3, "[ref] interior mass 40-150 kJ/K (dash, seats, trim); calibrated")
    UA_amb_W_K: float = _p(65.0, "[ref] cabin shell UA to ambient ~65 W/K (FASTSim)")
    hA_int_W_K: float = _p(110.0, "interior-air convection ~7 W/(m2 K) x ~15 m2 of trim/seat area (reason)")
    glazing_tauA_m2: float = _p(
        0.82 * 0.45 + 2 * 0.42 * 0.48 + 0.29 * 0.31,
        "[ref] JRC MAC model: windshield 0.82 m2 tau 0.45, sides 2x0.42 m2 tau 0.48, rear 0.29 m2 tau 0.31",
    )
    f_solar_air: float = _p(0.3, "share of transmitted solar absorbed by fast furnishings/air node (reason: seats, "
                            "upper dash surfaces are thin); rest goes to the interior mass")
    solair_K_per_Wm2: float = _p(0.006, "sol-air rise of the opaque shell: alpha/h_o ~0.6/25 on ~25 % of the UA, 5 K at 850 W/m2 (reason); calibrated")
    n_occupants: int = _p(1, "SC03 is driven with the driver only (40 CFR 86.160-00)")
    Q_occ_sens_W: float = _p(115.0, "[ref] ISO 8996: 100-120 W sensible for a seated driver")
    m_occ_water_kgps: float = _p(45.0 / 2.45e6, "ISO 8996 latent ~45 W per seated person -> 18 ug/s of water")
    m_air_cab_kg: float = _p(3.0, "cabin air volume ~2.6 m3 x 1.15 kg/m3 (compact/mid-size car)")
    moisture_buffer: float = _p(1.5, "hygroscopic textiles hold moisture comparable to the air's (reason: keeps recirc RH from collapsing in seconds); calibrated")
    m_inf_kgps: float = _p(0.008, "recirculation-mode body leakage ~5 % of blower flow (reason)")

    # -------------------------------------------------------------- evaporator
    UA_evap_air_W_K: float = _p(300.0, "[ref] air-side UA ~300 W/K at 0.15 kg/s")
    W_ref_UA_kgps: float = _p(0.15, "[ref] reference flow of the UA figure")
    UA_exp: float = _p(0.6, "[ref] air-side UA ~ W^0.6 (Dittus-Boelter-like, both heat exchangers)")
    UA_evap_ref_W_K: float = _p(1500.0, "[ref] refrigerant-side UA 900-1500 W/K (upper end: calibrated for the SC03 COP)")
    C_evap_J_K: float = _p(2500.0, "[ref] evaporator wall 2-3 kJ/K (aluminium ~2.8 kg x 0.9 kJ/(kg K))")
    UA_duct_W_K: float = _p(6.0, "duct coupling of the discharge air to the dash/cabin (reason: ~0.4 m2 of insulated duct at ~15 W/(m2 K))")

    # ------------------------------------------------------------------ blower
    W_bl_min_kgps: float = _p(0.03, "lowest blower level (reason: ~90 m3/h)")
    W_bl_max_kgps: float = _p(0.15, "[ref] blower 0.05-0.15 kg/s")
    P_bl_max_W: float = _p(250.0, "[ref] ~220-280 W at maximum (~20 A at 13 V)")
    tau_bl_s: float = _p(1.5, "blower motor/air column first-order lag (reason)")

    # --------------------------------------------------------------- refrigerant
    fluid: str = _p("R134a", "paper's era; R1234yf selectable")
    superheat_K: float = _p(5.0, "[ref] TXV static superheat ~5 K")
    subcooling_K: float = _p(5.0, "[ref] receiver-drier fixed subcooling ~5 K")

    # --------------------------------------------------------------- compressor
    V_disp_m3: float = _p(33.0e-6, "[ref] Sanden SHS-33 / Denso ES27-class: ~33 cc")
    N_min_rpm: float = _p(800.0, "[ref] 800-8600 rpm")
    N_max_rpm: float = _p(8600.0, "[ref] 800-8600 rpm")
    P_comp_max_W: float = _p(2500.0, "inverter input-power limit (reason: HV compressor drives of compact HEVs are "
                             "rated ~3-4 kW; calibrated so the SC03 pull-down is not compressor-power bound only)")
    tau_N_s: float = _p(1.0, "inverter speed ramp / rotor lag (reason)")
    eta_v0: float = _p(0.95, "[ref] eta_v = 0.95 - 0.035 (PR - 1) (clearance volume, AixLib scroll fits)")
    eta_v_slope: float = _p(0.035, "[ref] see eta_v0")
    eta_is_max: float = _p(0.65, "[ref] eta_is 0.60-0.65")
    PR_opt: float = _p(3.0, "built-in volume ratio of a scroll ~ PR 3 (reason); eta_is falls away from it")
    eta_is_curv: float = _p(0.005, "eta_is drop per PR^2 off the optimum: 0.64 at PR 4.5, 0.60 at PR 6 (reason, AixLib-like); calibrated")
    eta_motor: float = _p(0.92, "PMSM ~0.94 times inverter ~0.98 ([ref] motor ~0.9); calibrated")

    # ---------------------------------------------------------------- condenser
    UA_cond_air_W_K: float = _p(550.0, "[ref] condenser UA ~650 W/K at 1 kg/s air; calibrated down to 550 so the "
                                "idle service check reaches the manual's 1.5 MPa g")
    m_ref_UA_cond_kgps: float = _p(1.0, "[ref] reference air flow of the condenser UA")
    UA_cond_ref_W_K: float = _p(2500.0, "refrigerant-side condensing UA (reason: ~3-4x the air side, microchannel); calibrated")
    C_cond_J_K: float = _p(4000.0, "[ref] condenser wall ~4 kJ/K")
    rho_air_kgm3: float = _p(1.145, "air density at 35 degC, 1 atm")
    cp_air_J_kgK: float = _p(1008.0, "paper, below eq. (4): c_p = 1008 J/(kg K) (also the DACP sensor definition)")
    dT_cond_recirc_K: float = _p(1.0, "hot-air recirculation around the front end raises the condenser inlet by ~1 K "
                                 "at standstill (reason: idle under-hood recirculation), fading out by v_recirc_fade_kmh")
    v_recirc_fade_kmh: float = _p(30.0, "speed where the front-end recirculation has vanished (reason)")
    C_ram: float = _p(0.25, "[ref] ram recovery 0.2-0.3 reproduces the paper's speed sensitivity")
    dp_fan_max_Pa: float = _p(200.0, "EDF static pressure at full speed (reason: 150-250 Pa for 400-600 W fans)")
    m_fan_full_kgps: float = _p(0.62, "air flow at full fan, standstill (reason: 0.30 m2 x 1.8 m/s x 1.145); calibrated to the service-manual pressures")
    P_EDF_max_W: float = _p(450.0, "[ref] full-speed EDF power 350-600 W; calibrated toward the paper's 173 W SC03 average")
    u_fan_min: float = _p(0.33, "[ref] EDF minimum speed ~33 %")
    tau_fan_s: float = _p(2.0, "fan spin-up lag (reason)")

    # ------------------------------------------------- low-level controllers
    Kp_rpm_K: float = _p(500.0, "compressor PI proportional gain (tuned: closed loop ~first order, tau ~30 s)")
    Ki_rpm_Ks: float = _p(30.0, "compressor PI integral gain (tuned with Kp)")
    T_targ_min_C: float = _p(1.0, "lowest accepted evaporator target (freeze margin)")
    T_targ_max_C: float = _p(15.0, "highest accepted evaporator target")
    T_freeze_off_C: float = _p(-0.5, "freeze protection: compressor off below this wall temperature")
    T_freeze_on_C: float = _p(1.5, "freeze protection: compressor back on above this")
    p_fan_lo_MPa_g: float = _p(0.70, "head pressure where the fan leaves its minimum (production-style map)")
    p_fan_hi_MPa_g: float = _p(1.70, "head pressure for full fan")
    p_fan_prot_MPa_g: float = _p(1.45, "head pressure where the high-pressure protection starts to blend the "
                                 "map's duty into a climate controller's fan request (in full at p_fan_hi; "
                                 "reason: a blend, not a switch, so that the fan does not hunt)")
    fan_speed_relief_per_kmh: float = _p(0.0005, "fan duty reduction per km/h of ram air (production-style map); "
                                         "calibrated: with 0.002 the 0->90 km/h drop was 23.6 %, outside 10-17 %")


@dataclass(frozen=True)
class SoakState:
    """Initial state of a run (the soak), all temperatures in degC.

    Attributes
    ----------
    T_cab_C, T_int_C : float
        Cabin air and interior mass temperature, degC.
    T_evap_C, T_cond_C : float
        Evaporator and condenser wall temperature, degC.
    RH_cab : float
        Cabin relative humidity, 0..1.
    """

    T_cab_C: float = 45.0
    T_int_C: float = 45.0
    T_evap_C: float = 35.0
    T_cond_C: float = 35.0
    RH_cab: float = 0.23


#: SC03 boundary conditions (40 CFR 86.160-00): 35 degC, 40 % RH, 850 W/m2.
SC03_CONDITIONS = {"T_amb_C": 35.0, "RH_amb": 0.40, "solar_Wm2": 850.0}

#: SC03 initial soak: after the warm preconditioning drive and the 10-min
#: engine-off soak in 35 degC / 850 W/m2, cabin air and interior at ~45 degC
#: ([ref] prototype hint); HVAC box and condenser at ambient; cabin moisture
#: equal to the ambient's (35 degC, 40 % RH is w = 14.1 g/kg, i.e. 23 % RH at 45 degC).
SC03_SOAK = SoakState()

DEFAULT_PARAMS = PlantParams()


def describe(params=DEFAULT_PARAMS):
    """Return the parameter table as Markdown (name, value, source)."""
    rows = ["| parameter | value | source / reason |", "|---|---|---|"]
    for f in fields(params):
        rows.append(f"| `{f.name}` | {getattr(params, f.name)!r} | {f.metadata.get('source', '')} |")
    return "\n".join(rows)


# keep `replace` importable from here for callers that tweak parameters
__all__.append("replace")
