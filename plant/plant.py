"""The physics-based A/C plant (stand-in for ACSim), stepped at 0.1 s.

Recirculation mode by default (the paper's simulation condition); the intake
door's fresh-air fraction ``f_fresh`` (:class:`PlantCommand`) mixes outside air
into the coil's inlet, ``T_in = T_cab + f (T_amb - T_cab)`` and likewise the
humidity ratio, and the same flow of cabin air leaves through the vents.  Dynamic states: cabin air ``T_cab`` and interior mass
``T_int`` (degC), cabin humidity ratio ``w_cab`` (kg/kg), evaporator and
condenser wall temperatures (degC), blower flow (kg/s), compressor speed
(rpm), EDF duty (0..1), and the compressor PI integrator.  The refrigerant
loop is solved quasi-statically each step (:mod:`pcs.plant.refrigerant`).

Air side of the evaporator (lumped wall at ``T_evap``; ε-NTU with
``UA = UA_ref (W / W_ref)^0.6``; inlet ``T_in``, ``h_in``, ``w_in``):

* dry coil: ``Q = ε W c_p (T_in - T_evap)``, ``ε = 1 - exp(-NTU)``;
* wet coil (wall below the inlet dew point, Lewis number 1): the enthalpy
  potential drives heat and mass, ``Q = ε W (h_in - h_sat(T_evap))`` and
  ``w_out = w_sat + (w_in - w_sat) exp(-NTU)`` (ACHP's treatment for a
  uniform wall temperature); the larger of the dry and wet rates is used.

With a fixed target, more air means more heat on the wall: T_evap rises
until the compressor PI catches up (the transient behind γ2, γ3 of eq. 1).

Discharge air: coil outlet plus blower heat, then the duct exchanges heat with
the cabin (``T_dis = T_cab + (T_x - T_cab) exp(-UA_duct / (W c_p))``).  The
plant reports ``DACP = c_p (T_in - T_discharge) W_bl`` (eq. 0; the paper:
``T_cab`` in recirculation, ``T_amb`` with fresh air).  The cabin gains
``W c_p (T_x - T_cab)`` from the supply whatever the door, and its moisture
``W f (w_amb - w_cab)`` from the exchange, less the condensate.

Low-level loops, as in the vehicle: a PI on compressor speed makes T_evap
track the target (conditional-integration anti-windup, 800-8600 rpm, an
inverter power limit, freeze
protection with hysteresis); first-order blower actuator; front-end fan
duty from head pressure, relieved by vehicle speed.

The plant never uses the control model's equations (``pcs.design.model``).
"""

import math
from dataclasses import dataclass

from pcs.plant.cabin import h_moist, p_ws, t_from_hw, w_from_rh, rh_from_w, cabin_fluxes, P_ATM, H_FG0, CP_V
from pcs.plant.params import DEFAULT_PARAMS, SC03_SOAK, SoakState
from pcs.plant.refrigerant import CycleState, Refrigerant

__all__ = ["Plant", "PlantCommand", "Conditions", "Measurement"]


@dataclass(slots=True)
class PlantCommand:
    """What the climate controller asks of the plant.

    Attributes
    ----------
    T_evap_targ_C : float
        Evaporator wall temperature target, degC (clipped to 1..15 degC).
    W_bl_cmd_kgps : float
        Blower air flow command, kg/s (clipped to 0.03..0.15 kg/s).
    u_fan_req : float or None
        Front-end fan (EDF) duty request, 0..1 (clipped to the fan's minimum duty .. 1), or None (the default)
        for the plant's own head-pressure map.  As in a vehicle, the powertrain keeps its high-pressure
        protection: above ``p_fan_prot_MPa_g`` the map's duty blends in (the larger of the request and the
        blend), in full at ``p_fan_hi_MPa_g``.
    f_fresh : float
        Intake door: the fresh-air fraction of the blower's flow, 0..1 (0, the default: recirculation, the
        paper's condition; 1: outside air only).  Outside the range (or NaN) is an error.
    """

    T_evap_targ_C: float
    W_bl_cmd_kgps: float
    u_fan_req: float | None = None
    f_fresh: float = 0.0


@dataclass(slots=True)
class Conditions:
    """Boundary conditions of one step.

    Attributes
    ----------
    speed_kmh : float
        Vehicle speed, km/h.
    T_amb_C : float
        Ambient temperature, degC.
    RH_amb : float
        Ambient relative humidity, 0..1.
    solar_Wm2 : float
        Solar irradiance, W/m2.
    Q_cabin_aux_W : float
        Test-rig (climate chamber) heater inside the cabin, W; 0 in a vehicle.
    """

    speed_kmh: float
    T_amb_C: float = 35.0
    RH_amb: float = 0.40
    solar_Wm2: float = 850.0
    Q_cabin_aux_W: float = 0.0


@dataclass(slots=True)
class Measurement:
    """The plant's sensors and internal signals over one 0.1 s step.

    Temperatures are the state at the start of the step, flows and powers
    the step's averages.

    Attributes
    ----------
    t_s : float
        Time at the start of the step, s.
    T_cab_C, T_int_C : float
        Cabin air and interior mass temperature, degC.
    T_evap_C : float
        Evaporator wall temperature, degC.
    T_evap_targ_C : float
        Target the compressor loop used (after clipping), degC.
    T_coil_out_C : float
        Air temperature leaving the evaporator, degC.
    T_discharge_C : float
        Discharge (panel vent) air temperature, degC.
    W_bl_kgps : float
        Blower air flow, kg/s.
    DACP_W : float
        Discharge air cooling power c_p (T_cab - T_discharge) W_bl, W.
    P_comp_W, P_EDF_W, P_blower_W : float
        Electric power of compressor, front-end fan, blower, W.
    COP : float
        Refrigerant-side COP Q_evap / P_comp (0 when off).
    p_high_MPa_g, p_low_MPa_g : float
        Discharge and suction pressure, MPa gauge.
    RH_cab : float
        Cabin relative humidity, 0..1.
    N_comp_rpm : float
        Compressor speed, rev/min.
    u_fan : float
        EDF duty, 0..1.
    m_air_cond_kgps : float
        Condenser air flow, kg/s.
    m_ref_kgps : float
        Refrigerant flow, kg/s.
    Q_evap_air_W : float
        Total (sensible + latent) heat taken from the air by the evaporator, W.
    Q_evap_ref_W : float
        Heat absorbed by the refrigerant, W.
    Q_latent_W : float
        Latent part: condensate flow times its enthalpy of vaporization, W.
    T_amb_C : float
        Ambient temperature, degC.
    speed_kmh : float
        Vehicle speed, km/h.
    f_fresh : float
        Intake door's fresh-air fraction of the step, 0..1 (0: recirculation).
    """

    t_s: float
    T_cab_C: float
    T_int_C: float
    T_evap_C: float
    T_evap_targ_C: float
    T_coil_out_C: float
    T_discharge_C: float
    W_bl_kgps: float
    DACP_W: float
    P_comp_W: float
    P_EDF_W: float
    P_blower_W: float
    COP: float
    p_high_MPa_g: float
    p_low_MPa_g: float
    RH_cab: float
    N_comp_rpm: float
    u_fan: float
    m_air_cond_kgps: float
    m_ref_kgps: float
    Q_evap_air_W: float
    Q_evap_ref_W: float
    Q_latent_W: float
    T_amb_C: float
    speed_kmh: float
    f_fresh: float


class Plant:
    """Physics-based A/C plant: cabin, HVAC air path, refrigerant loop, low-level loops.

    Parameters
    ----------
    params : PlantParams
        All parameters (see :mod:`pcs.plant.params`).
    soak : SoakState
        Initial state (default: the SC03 soak).
    backend : str
        CoolProp backend for the refrigerant (default ``"BICUBIC&HEOS"``).

    Notes
    -----
    ``step`` integrates explicitly (forward Euler, dt = 0.1 s; the fastest
    node, the evaporator wall, has a time constant of ~2 s).  The energy
    terms of every step are accumulated in :attr:`ledger` (J) so that the
    balances can be checked.
    """

    def __init__(self, params=DEFAULT_PARAMS, soak=SC03_SOAK, backend="BICUBIC&HEOS"):
        self.p = params
        self.ref = Refrigerant(params, backend=backend)
        self._cyc = CycleState()
        self.dt = params.dt_s
        K = params.dp_fan_max_Pa / params.m_fan_full_kgps ** 2
        self._K_fe = K
        self.reset(soak)

    def reset(self, soak=SC03_SOAK):
        """Reset the state to a soak (:class:`SoakState`)."""
        p = self.p
        self.t = 0.0
        self.T_cab = soak.T_cab_C
        self.T_int = soak.T_int_C
        self.w_cab = w_from_rh(soak.T_cab_C, soak.RH_cab)
        self.T_we = soak.T_evap_C
        self.T_wc = soak.T_cond_C
        self.W_bl = p.W_bl_min_kgps
        self.N = 0.0
        self.I_N = p.N_min_rpm + 0.3 * (p.N_max_rpm - p.N_min_rpm)
        self.comp_on = True
        self.u_fan = p.u_fan_min
        self.p_high_g = 0.0
        self.P_comp_last = 0.0
        self.ref.T_e = soak.T_evap_C + 273.15 - 3.0
        self.ref.T_c = soak.T_cond_C + 273.15 + 3.0
        self.ledger = dict.fromkeys(
            ("cab_shell", "cab_solar_air", "cab_int", "cab_occ", "cab_inf", "cab_hvac", "int_solar",
             "evap_air", "evap_ref", "evap_sens", "evap_latent", "cond_ref", "cond_air", "comp_shaft",
             "E_comp", "E_EDF", "E_blower", "E_DACE"), 0.0)

    def stored_energy(self):
        """Sensible energy stored above 0 degC, J: cabin air, interior, evaporator, condenser."""
        p = self.p
        return {
            "cabin": p.C_air_J_K * self.T_cab + p.C_int_J_K * self.T_int,
            "evap": p.C_evap_J_K * self.T_we,
            "cond": p.C_cond_J_K * self.T_wc,
        }

    def step(self, cmd, cond):
        """Advance the plant by one step (0.1 s).

        Parameters
        ----------
        cmd : PlantCommand
            Evaporator target (degC) and blower command (kg/s).
        cond : Conditions
            Vehicle speed (km/h) and ambient conditions.

        Returns
        -------
        Measurement
            Sensors at the start of the step and the step's powers.
        """
        f_fr = cmd.f_fresh
        if not (isinstance(f_fr, (int, float)) and 0.0 <= f_fr <= 1.0):  # before any state moves
            raise ValueError(f"PlantCommand.f_fresh is {f_fr!r}; give a fresh-air fraction 0..1")
        p = self.p
        dt = self.dt
        cp = p.cp_air_J_kgK
        T_cab = self.T_cab
        T_int = self.T_int
        T_we = self.T_we
        T_wc = self.T_wc
        T_amb = cond.T_amb_C
        v = cond.speed_kmh / 3.6

        # ---- low-level loops (act on this step's sensors) -----------------
        T_targ = cmd.T_evap_targ_C
        if T_targ < p.T_targ_min_C:
            T_targ = p.T_targ_min_C
        elif T_targ > p.T_targ_max_C:
            T_targ = p.T_targ_max_C
        if self.comp_on:
            if T_we < p.T_freeze_off_C:
                self.comp_on = False
        elif T_we > p.T_freeze_on_C:
            self.comp_on = True
            self.I_N = p.N_min_rpm
        if self.comp_on:
            e = T_we - T_targ
            N_raw = self.I_N + p.Kp_rpm_K * e
            # inverter power limit: speed cap from the last step's power (P ~ N)
            N_hi = p.N_max_rpm
            if self.P_comp_last > p.P_comp_max_W:
                N_cap = self.N * p.P_comp_max_W / self.P_comp_last
                if N_cap < N_hi:
                    N_hi = N_cap if N_cap > p.N_min_rpm else p.N_min_rpm
            if N_raw > N_hi:
                N_cmd = N_hi
                if e < 0.0:
                    self.I_N += p.Ki_rpm_Ks * e * dt
            elif N_raw < p.N_min_rpm:
                N_cmd = p.N_min_rpm
                if e > 0.0:
                    self.I_N += p.Ki_rpm_Ks * e * dt
            else:
                N_cmd = N_raw
                self.I_N += p.Ki_rpm_Ks * e * dt
            # integrator itself stays within the actuator range
            if self.I_N > N_hi:
                self.I_N = N_hi
            elif self.I_N < p.N_min_rpm:
                self.I_N = p.N_min_rpm
            N = self.N
            if N < p.N_min_rpm:
                N = p.N_min_rpm  # the inverter starts at its minimum speed
            N += dt / p.tau_N_s * (N_cmd - N)
        else:
            N = 0.0
        self.N = N

        W_cmd = cmd.W_bl_cmd_kgps
        if W_cmd < p.W_bl_min_kgps:
            W_cmd = p.W_bl_min_kgps
        elif W_cmd > p.W_bl_max_kgps:
            W_cmd = p.W_bl_max_kgps
        W = self.W_bl

        pg = self.p_high_g
        x = (pg - p.p_fan_lo_MPa_g) / (p.p_fan_hi_MPa_g - p.p_fan_lo_MPa_g)
        if x < 0.0:
            x = 0.0
        elif x > 1.0:
            x = 1.0
        u_cmd = p.u_fan_min + (1.0 - p.u_fan_min) * x - p.fan_speed_relief_per_kmh * cond.speed_kmh
        if cmd.u_fan_req is not None:
            req = cmd.u_fan_req
            if req != req:
                raise ValueError("PlantCommand.u_fan_req is NaN (give a duty 0..1, or None for the plant's map)")
            # the high-pressure protection: from p_fan_prot the map's duty blends in (max of the two
            # requests, as a front-end module arbitrates), in full at the map's full-fan pressure
            y = (pg - p.p_fan_prot_MPa_g) / (p.p_fan_hi_MPa_g - p.p_fan_prot_MPa_g)
            prot = u_cmd * (0.0 if y <= 0.0 else (1.0 if y >= 1.0 else y))
            u_cmd = req if req > prot else prot
        if u_cmd < p.u_fan_min:
            u_cmd = p.u_fan_min
        elif u_cmd > 1.0:
            u_cmd = 1.0
        u = self.u_fan + dt / p.tau_fan_s * (u_cmd - self.u_fan)
        self.u_fan = u

        # ---- refrigerant loop (quasi-static) ------------------------------
        cyc = self.ref.solve(T_we + 273.15, T_wc + 273.15, N, self._cyc)
        Q_ref_e = cyc.Q_evap_W
        Q_ref_c = cyc.Q_cond_W
        P_comp = cyc.P_shaft_W / p.eta_motor

        # ---- evaporator air side ----------------------------------------
        w_cab = self.w_cab
        w_amb = w_from_rh(T_amb, cond.RH_amb)
        T_in = T_cab + f_fr * (T_amb - T_cab)
        w_in = w_cab + f_fr * (w_amb - w_cab)
        NTU = p.UA_evap_air_W_K * (W / p.W_ref_UA_kgps) ** p.UA_exp / (W * cp)
        ex = math.exp(-NTU)
        h_in = h_moist(T_in, w_in)
        Q_dry = (1.0 - ex) * W * cp * (T_in - T_we)
        pws = p_ws(T_we)
        w_sat = 0.621945 * pws / (P_ATM - pws)
        if w_in > w_sat:
            Q_wet = (1.0 - ex) * W * (h_in - h_moist(T_we, w_sat))
        else:
            Q_wet = -1e30
        if Q_wet > Q_dry:
            w_out = w_sat + (w_in - w_sat) * ex
            h_out = h_in - Q_wet / W
            T_co = t_from_hw(h_out, w_out)
            m_cond = W * (w_in - w_out)
            Q_lat = m_cond * (H_FG0 + CP_V * T_co)
            Q_air = Q_wet
        else:
            w_out = w_in
            T_co = T_in - Q_dry / (W * cp)
            m_cond = 0.0
            Q_lat = 0.0
            Q_air = Q_dry
        # sensible part with the moist-air heat capacity (sens + lat = Q_air exactly on a wet coil)
        Q_sens = W * (1006.0 + CP_V * w_in) * (T_in - T_co)

        # ---- discharge air -------------------------------------------------
        P_bl = p.P_bl_max_W * (W / p.W_bl_max_kgps) ** 3
        T_x = T_co + P_bl / (W * cp)
        T_dis = T_cab + (T_x - T_cab) * math.exp(-p.UA_duct_W_K / (W * cp))
        DACP = cp * (T_in - T_dis) * W
        # the cabin gets the supply air and loses the duct heat
        Q_hvac_cab = W * cp * (T_x - T_cab)

        # ---- cabin ----------------------------------------------------------
        G = cond.solar_Wm2
        Q_shell, Q_sa, Q_int, Q_occ, Q_inf, Q_si = cabin_fluxes(p, T_cab, T_int, T_amb, G, cond.Q_cabin_aux_W)
        dT_cab = (Q_shell + Q_sa + Q_int + Q_occ + Q_inf + Q_hvac_cab) * dt / p.C_air_J_K
        dT_int = (Q_si - Q_int) * dt / p.C_int_J_K
        dw = (p.n_occupants * p.m_occ_water_kgps + (p.m_inf_kgps + f_fr * W) * (w_amb - w_cab) - m_cond) * dt / (
            p.m_air_cab_kg * p.moisture_buffer)

        # ---- walls -----------------------------------------------------------
        m_air_c = math.sqrt((p.C_ram * 0.5 * p.rho_air_kgm3 * v * v + p.dp_fan_max_Pa * u * u) / self._K_fe)
        NTU_c = p.UA_cond_air_W_K * (m_air_c / p.m_ref_UA_cond_kgps) ** p.UA_exp / (m_air_c * cp)
        x = 1.0 - cond.speed_kmh / p.v_recirc_fade_kmh
        T_in_c = T_amb + (p.dT_cond_recirc_K * x if x > 0.0 else 0.0)
        Q_air_c = (1.0 - math.exp(-NTU_c)) * m_air_c * cp * (T_wc - T_in_c)
        dT_we = (Q_air - Q_ref_e) * dt / p.C_evap_J_K
        dT_wc = (Q_ref_c - Q_air_c) * dt / p.C_cond_J_K

        P_EDF = p.P_EDF_max_W * u * u * u
        pg_new = (cyc.p_c_Pa - P_ATM) * 1e-6
        meas = Measurement(
            self.t, T_cab, T_int, T_we, T_targ, T_co, T_dis, W, DACP, P_comp, P_EDF, P_bl,
            (Q_ref_e / P_comp) if P_comp > 1.0 else 0.0,
            pg_new, (cyc.p_e_Pa - P_ATM) * 1e-6, rh_from_w(T_cab, w_cab), N, u, m_air_c,
            cyc.m_dot_kgps, Q_air, Q_ref_e, Q_lat, T_amb, cond.speed_kmh, f_fr,
        )

        # ---- ledger (J) ------------------------------------------------------
        L = self.ledger
        L["cab_shell"] += Q_shell * dt
        L["cab_solar_air"] += Q_sa * dt
        L["cab_int"] += Q_int * dt
        L["cab_occ"] += Q_occ * dt
        L["cab_inf"] += Q_inf * dt
        L["cab_hvac"] += Q_hvac_cab * dt
        L["int_solar"] += Q_si * dt
        L["evap_air"] += Q_air * dt
        L["evap_ref"] += Q_ref_e * dt
        L["evap_sens"] += Q_sens * dt
        L["evap_latent"] += Q_lat * dt
        L["cond_ref"] += Q_ref_c * dt
        L["cond_air"] += Q_air_c * dt
        L["comp_shaft"] += cyc.P_shaft_W * dt
        L["E_comp"] += P_comp * dt
        L["E_EDF"] += P_EDF * dt
        L["E_blower"] += P_bl * dt
        L["E_DACE"] += DACP * dt

        # ---- integrate -------------------------------------------------------
        self.T_cab = T_cab + dT_cab
        self.T_int = T_int + dT_int
        self.w_cab = w_cab + dw
        self.T_we = T_we + dT_we
        self.T_wc = T_wc + dT_wc
        self.W_bl = W + dt / p.tau_bl_s * (W_cmd - W)
        self.p_high_g = pg_new
        self.P_comp_last = P_comp
        self.t += dt
        return meas
