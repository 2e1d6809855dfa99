"""Quasi-static vapour-compression cycle on CoolProp's low-level AbstractState.

States: 1 compressor suction (superheated by the TXV's fixed superheat),
2 discharge (isentropic efficiency), 3 condenser outlet (fixed subcooling),
4 evaporator inlet (isenthalpic TXV, h4 = h3).

Each plant step solves, warm-started, for the evaporating and condensing
saturation temperatures T_e, T_c (K) such that

* UA_e (T_wall,e - T_e) = m_dot (h1 - h4)         (evaporator refrigerant side)
* UA_c (T_c - T_wall,c) = m_dot (h2 - h3)         (condenser refrigerant side)

with m_dot = eta_v rho_1 V_d N / 60 ([ref] Modelica Buildings / AixLib form).
Properties come from the tabular ``BICUBIC&HEOS`` backend, built once into the
project's cache (``pcs.paths.cache_dir()/coolprop``); ``PropsSI`` is never
called.  Superheated suction properties are taken from the saturated vapour
plus a cp correction over the 5 K superheat (error < 0.3 % in h and rho,
and it keeps every table call off the phase boundary).
"""

import math

from pcs.paths import cache_dir

__all__ = ["Refrigerant", "CycleState", "setup_coolprop"]

_SETUP = {"done": False}
#: (backend, fluid) whose tables this process has loaded.
_LOADED = set()


def setup_coolprop():
    """Point CoolProp's table directory into the project cache; return the module.

    Returns
    -------
    module
        ``CoolProp.CoolProp``.
    """
    import CoolProp.CoolProp as CP

    if not _SETUP["done"]:
        d = cache_dir() / "coolprop"
        d.mkdir(parents=True, exist_ok=True)
        CP.set_config_string(CP.ALTERNATIVE_TABLES_DIRECTORY, str(d) + "/")
        _SETUP["done"] = True
    return CP


class CycleState:
    """Solved cycle at one instant (plain attributes, SI units).

    Attributes
    ----------
    T_e_K, T_c_K : float
        Evaporating and condensing saturation temperature, K.
    p_e_Pa, p_c_Pa : float
        Suction and discharge pressure (absolute), Pa.
    m_dot_kgps : float
        Refrigerant mass flow, kg/s.
    Q_evap_W, Q_cond_W : float
        Heat absorbed in the evaporator / rejected in the condenser, W.
    P_shaft_W : float
        Compressor shaft power m_dot (h2 - h1), W.
    PR : float
        Pressure ratio p_c / p_e.
    eta_v, eta_is : float
        Volumetric and isentropic efficiency used.
    """

    __slots__ = ("T_e_K", "T_c_K", "p_e_Pa", "p_c_Pa", "m_dot_kgps", "Q_evap_W", "Q_cond_W",
                 "P_shaft_W", "PR", "eta_v", "eta_is", "h1", "h2", "h3")

    def __init__(self):
        for s in self.__slots__:
            setattr(self, s, 0.0)


class Refrigerant:
    """The refrigerant loop's quasi-static solver for one fluid.

    Parameters
    ----------
    params : PlantParams
        Plant parameters (fluid, superheat, subcooling, compressor, UAs).
    backend : str
        CoolProp backend, ``"BICUBIC&HEOS"`` (default, tabular) or ``"HEOS"``.
    """

    def __init__(self, params, backend="BICUBIC&HEOS"):
        CP = setup_coolprop()
        self.CP = CP
        self.p = params
        if backend.startswith("BICUBIC") or backend.startswith("TTSE"):
            tables = cache_dir() / "coolprop" / f"HelmholtzEOSBackend({params.fluid}[1.0000000000])"
            if not (tables / "single_phase_logph.bin.z").exists():
                import time

                from pcs.log import get, shown

                log = get("plant.refrigerant")
                log.info("building CoolProp's property tables for %s (once; cached in %s) ...", params.fluid,
                         shown(tables.parent))
                t0 = time.perf_counter()
                self.AS = CP.AbstractState(backend, params.fluid)
                log.info("CoolProp tables for %s built in %.1f s", params.fluid, time.perf_counter() - t0)
        if not hasattr(self, "AS"):
            self.AS = CP.AbstractState(backend, params.fluid)
        if (backend, params.fluid) not in _LOADED:
            _LOADED.add((backend, params.fluid))
            from pcs.memory import release_freed_heap

            release_freed_heap()  # the table loader's buffers (pcs.memory)
        self._QT = CP.QT_INPUTS
        self._PS = CP.PSmass_INPUTS
        self.T_e = 278.0
        self.T_c = 318.0
        self.n_iter_last = 0
        # the range the Newton iteration keeps to: above the fluid's triple point + 30 K, 3 K below critical
        self._T_lo_K = self.AS.Ttriple() + 30.0
        self._T_hi_K = self.AS.T_critical() - 3.0
        #: Solves that kept the last valid state after every halved step failed, and warm starts restarted.
        self.n_unconverged = 0
        self.n_restarts = 0

    def saturation_pressure(self, T_K):
        """Saturation pressure at ``T_K`` (K), Pa."""
        self.AS.update(self._QT, 1.0, T_K)
        return self.AS.p()

    def saturation_temperature(self, p_Pa):
        """Saturation temperature at ``p_Pa`` (Pa absolute), K."""
        self.AS.update(self.CP.PQ_INPUTS, p_Pa, 1.0)
        return self.AS.T()

    def _eval(self, T_e, T_c, T_we, T_wc, n_rps):
        """Residuals (W) and cycle quantities at trial T_e, T_c (K)."""
        p = self.p
        AS = self.AS
        QT = self._QT
        sh = p.superheat_K
        AS.update(QT, 1.0, T_e)
        p_e = AS.p()
        hg = AS.hmass()
        rhog = AS.rhomass()
        sg = AS.smass()
        cpg = AS.cpmass()
        T1 = T_e + sh
        h1 = hg + cpg * sh
        rho1 = rhog * T_e / T1
        s1 = sg + cpg * math.log(T1 / T_e)
        AS.update(QT, 0.0, T_c - p.subcooling_K)
        h3 = AS.hmass()
        AS.update(QT, 1.0, T_c)
        p_c = AS.p()
        AS.update(self._PS, p_c, s1)
        h2s = AS.hmass()
        PR = p_c / p_e
        eta_v = p.eta_v0 - p.eta_v_slope * (PR - 1.0)
        if eta_v < 0.2:
            eta_v = 0.2
        d = PR - p.PR_opt
        eta_is = p.eta_is_max - p.eta_is_curv * d * d
        if eta_is < 0.3:
            eta_is = 0.3
        m = eta_v * rho1 * p.V_disp_m3 * n_rps
        h2 = h1 + (h2s - h1) / eta_is
        Qe = m * (h1 - h3)
        Qc = m * (h2 - h3)
        r1 = p.UA_evap_ref_W_K * (T_we - T_e) - Qe
        r2 = p.UA_cond_ref_W_K * (T_c - T_wc) - Qc
        if not (math.isfinite(r1) and math.isfinite(r2) and math.isfinite(h2)):
            # CoolProp's tables can answer NaN instead of raising outside their range
            raise ValueError(f"refrigerant state outside the fluid's range (T_e {T_e:.2f} K, T_c {T_c:.2f} K)")
        return r1, r2, (p_e, p_c, m, Qe, Qc, h1, h2, h3, PR, eta_v, eta_is)

    def solve(self, T_wall_evap_K, T_wall_cond_K, N_rpm, out=None, max_iter=3, tol_W=0.5):
        """Solve the cycle for given wall temperatures and compressor speed.

        Warm-started Newton iteration on (T_e, T_c) with a finite-difference
        Jacobian and a fixed iteration cap (the walls move little in 0.1 s,
        so one or two iterations suffice).

        Parameters
        ----------
        T_wall_evap_K, T_wall_cond_K : float
            Evaporator and condenser wall temperature, K.
        N_rpm : float
            Compressor speed, rev/min (0 = off).
        out : CycleState, optional
            Object to fill (allocated if omitted).
        max_iter : int
            Newton iteration cap.
        tol_W : float
            Stop when both residuals are below this, W.

        Returns
        -------
        CycleState
        """
        if out is None:
            out = CycleState()
        n_rps = N_rpm / 60.0
        if n_rps <= 0.0:
            # compressor off: no flow, saturation at the wall temperatures
            T_e = T_wall_evap_K
            T_c = max(T_wall_cond_K, T_e + 1.0)
            self.T_e, self.T_c = T_e, T_c
            out.T_e_K, out.T_c_K = T_e, T_c
            out.p_e_Pa = self.saturation_pressure(T_e)
            out.p_c_Pa = self.saturation_pressure(T_c)
            out.m_dot_kgps = out.Q_evap_W = out.Q_cond_W = out.P_shaft_W = 0.0
            out.PR = out.p_c_Pa / out.p_e_Pa
            self.n_iter_last = 0
            return out
        T_e = self.T_e
        T_c = self.T_c
        # keep the warm start physical
        if T_e > T_wall_evap_K - 0.05:
            T_e = T_wall_evap_K - 0.5
        if T_c < T_wall_cond_K + 0.05:
            T_c = T_wall_cond_K + 0.5
        try:
            r1, r2, q = self._eval(T_e, T_c, T_wall_evap_K, T_wall_cond_K, n_rps)
        except ValueError:  # a warm start outside the fluid's range: restart from the walls
            T_e, T_c = T_wall_evap_K - 3.0, max(T_wall_cond_K + 3.0, T_wall_evap_K + 1.0)
            r1, r2, q = self._eval(T_e, T_c, T_wall_evap_K, T_wall_cond_K, n_rps)
            self.n_restarts += 1
        it = 0
        h = 0.01
        while (abs(r1) > tol_W or abs(r2) > tol_W) and it < max_iter:
            try:
                a1, a2, _ = self._eval(T_e + h, T_c, T_wall_evap_K, T_wall_cond_K, n_rps)
                b1, b2, _ = self._eval(T_e, T_c + h, T_wall_evap_K, T_wall_cond_K, n_rps)
            except ValueError:
                self.n_unconverged += 1  # the Jacobian's probe left the range: keep the last valid state
                break
            j11 = (a1 - r1) / h
            j21 = (a2 - r2) / h
            j12 = (b1 - r1) / h
            j22 = (b2 - r2) / h
            det = j11 * j22 - j12 * j21
            dTe = (-r1 * j22 + r2 * j12) / det
            dTc = (-j11 * r2 + j21 * r1) / det
            # damp large steps
            if dTe > 5.0:
                dTe = 5.0
            elif dTe < -5.0:
                dTe = -5.0
            if dTc > 5.0:
                dTc = 5.0
            elif dTc < -5.0:
                dTc = -5.0
            # a Newton step that leaves the fluid's valid range (CoolProp raises) is halved, up to 6
            # times; then the last valid state is kept (the plant goes on from it next step)
            for _ in range(7):
                T_e_n = min(max(T_e + dTe, self._T_lo_K), T_wall_evap_K - 0.01)
                T_c_n = max(min(T_c + dTc, self._T_hi_K), T_wall_cond_K + 0.01, T_e_n + 1.0)
                try:
                    r1_n, r2_n, q_n = self._eval(T_e_n, T_c_n, T_wall_evap_K, T_wall_cond_K, n_rps)
                    break
                except ValueError:
                    dTe *= 0.5
                    dTc *= 0.5
            else:
                self.n_unconverged += 1  # no valid step left: keep the last valid state
                break
            T_e, T_c, r1, r2, q = T_e_n, T_c_n, r1_n, r2_n, q_n
            it += 1
        self.n_iter_last = it
        self.T_e, self.T_c = T_e, T_c
        p_e, p_c, m, Qe, Qc, h1, h2, h3, PR, eta_v, eta_is = q
        out.T_e_K = T_e
        out.T_c_K = T_c
        out.p_e_Pa = p_e
        out.p_c_Pa = p_c
        out.m_dot_kgps = m
        out.Q_evap_W = Qe
        out.Q_cond_W = Qc
        out.P_shaft_W = m * (h2 - h1)
        out.PR = PR
        out.eta_v = eta_v
        out.eta_is = eta_is
        out.h1, out.h2, out.h3 = h1, h2, h3
        return out
