"""The occupants' comfort in every HIL result: humidity, PMV/PPD, SET, windscreen fogging.

Energy saved by drying or cooling the cabin less is not a saving; every
result therefore carries the comfort the occupants got, computed from the
plant's time series with pythermalcomfort (ISO 7730 PMV/PPD, ASHRAE 55 SET).

Assumptions (:class:`ComfortModel`; stated in every report):

* **Occupant**: met = 1.2 (seated, driving in light traffic; ISO 8996 /
  ASHRAE 55 table of activities: driving a car 1.0-2.0, the low end for
  steady driving), clo = 0.6 (summer clothing 0.5 clo plus a car seat's
  ~0.1 clo, ASHRAE 55 appendix on seat insulation).
* **Air speed at the occupant**: a constant 0.2 m/s (ASHRAE 55's limit of
  still air).  The plant is a lumped cabin; it does not model the vent jet at
  the occupant (its speed *and* its temperature), so no controller gets
  comfort credit for blowing harder at the occupant, which the plant could
  not check.  PMV uses the relative air speed (``v_relative``, ISO 7730) and
  the dynamic clothing insulation (``clo_dynamic_iso``, ISO 9920).
* **Mean radiant temperature**: the plant's interior-mass node ``T_int_C``
  (dash, seats, trim: the surfaces the occupant sees) plus the direct sun
  through the glazing, ΔMRT from ASHRAE 55's SolarCal (pythermalcomfort
  ``solar_gain``: solar altitude 60°, sun from the side, side-glazing
  transmittance 0.48 as the plant's glazing, a car's sky-vault fraction 0.3,
  a quarter of the body sunlit -- arms and lap --, short-wave absorptance
  0.7: ΔMRT ≈ 9.1 K at 850 W/m2; SolarCal is linear in the irradiance, so
  it is evaluated at 1000 W/m2 and scaled).
* **Humidity**: the plant's cabin RH.
* **Windscreen inner surface**: a thin glass node in steady state between
  the cabin air (h_in = 8 W/(m2 K), still air at a tilted glass, ISO 6946)
  and the outside (h_out = 5.7 + 3.8 v W/(m2 K), v the vehicle speed in m/s,
  McAdams' wind correlation), absorbing 10 % of the solar irradiance
  (laminated windscreen):
  ``T_glass = (h_in T_cab + h_out T_amb + 0.1 G) / (h_in + h_out)``; the
  fog margin is ``T_glass - T_dew,cab`` (fog forms where it is below 0).

ISO 7730 gives PMV for |PMV| <= 2 only, with air 10-30 °C, radiant 10-40 °C,
relative air speed <= 1 m/s and vapour pressure <= 2700 Pa.
PMV is computed without clipping the inputs; samples with |PMV| > 2 or an
input outside ISO 7730's range are flagged, and the last-300-s PMV and PPD
are reported together with the share of valid samples (``PMV_valid_frac_*``):
a hot-soak pull-down that ends with the cabin still near 30 °C leaves
ISO 7730's range, and there the report's PMV is an extrapolation.  SET has
a wider range (ASHRAE 55: 10-40 °C air and radiant temperature) and is the
stricter yardstick of the two; SET is computed without clipping too, with
its own validity share.
"""

import math
from dataclasses import asdict, dataclass

import numpy as np

from pcs.design.moisture import p_ws, rh_from_w, t_dew, w_from_rh

__all__ = ["ComfortModel", "DEFAULT_COMFORT", "comfort_series", "comfort_summary", "glass_temperature_C",
           "set_sensitivities", "COMFORT_KEYS"]

#: Keys of every controller's comfort entry in ``summary.json``.
COMFORT_KEYS = ("RH_cab_final_pct", "RH_cab_max_pct", "T_dew_cab_max_C", "E_latent_kJ", "PMV_last300s",
                "PPD_last300s", "SET_last300s_C", "T_cab_last300s_C", "fog_margin_min_K",
                "PMV_valid_frac_last300s", "SET_valid_frac_last300s", "SET_mean_C")


@dataclass(frozen=True)
class ComfortModel:
    """The comfort assumptions (see the module doc for their sources).

    Attributes
    ----------
    met : float
        Metabolic rate, met.
    clo : float
        Clothing insulation including the seat, clo.
    v_air_ms : float
        Air speed at the occupant, m/s.
    sol_altitude_deg, sharp_deg : float
        Sun's altitude and its horizontal angle to the occupant's front, deg.
    sol_transmittance, f_svv, f_bes, asw : float
        Glazing transmittance, sky-vault fraction seen, body fraction sunlit,
        short-wave absorptance (SolarCal), -.
    h_in_W_m2K, h_out_still_W_m2K, h_out_per_ms_W_m2K : float
        Windscreen convection inside; outside at rest and per m/s of speed.
    glass_solar_absorptance : float
        Share of the irradiance absorbed in the windscreen, -.
    window_s : float
        The final window of the comfort figures, s.
    """

    met: float = 1.2
    clo: float = 0.6
    v_air_ms: float = 0.2
    sol_altitude_deg: float = 60.0
    sharp_deg: float = 90.0
    sol_transmittance: float = 0.48
    f_svv: float = 0.3
    f_bes: float = 0.25
    asw: float = 0.7
    h_in_W_m2K: float = 8.0
    h_out_still_W_m2K: float = 5.7
    h_out_per_ms_W_m2K: float = 3.8
    glass_solar_absorptance: float = 0.1
    window_s: float = 300.0

    def describe(self):
        """The assumptions as one line (for the report)."""
        return (f"met {self.met:g}, clo {self.clo:g} (with seat), air speed {self.v_air_ms:g} m/s, MRT = interior-mass "
                f"node + SolarCal ΔMRT (altitude {self.sol_altitude_deg:g}°, SHARP {self.sharp_deg:g}°, "
                f"τ {self.sol_transmittance:g}, f_svv {self.f_svv:g}, f_bes {self.f_bes:g}, a_sw {self.asw:g}), "
                f"windscreen node h_in {self.h_in_W_m2K:g}, h_out {self.h_out_still_W_m2K:g} + "
                f"{self.h_out_per_ms_W_m2K:g}·v W/(m² K), solar absorptance {self.glass_solar_absorptance:g}")

    def to_dict(self):
        return asdict(self)


#: The assumptions every report uses.
DEFAULT_COMFORT = ComfortModel()


def _delta_mrt(model, solar_Wm2):
    """Rise of the mean radiant temperature from direct sun through the glazing, K (SolarCal at
    1000 W/m2, scaled: ERF and ΔMRT are linear in the direct irradiance)."""
    from pcs.paths import setup_caches

    setup_caches()
    from pythermalcomfort.models import solar_gain

    if solar_Wm2 <= 0.0:
        return 0.0
    g = solar_gain(sol_altitude=model.sol_altitude_deg, sharp=model.sharp_deg, sol_radiation_dir=1000.0,
                   sol_transmittance=model.sol_transmittance, f_svv=model.f_svv, f_bes=model.f_bes, asw=model.asw,
                   posture="sitting", round_output=False)
    return float(g.delta_mrt) * solar_Wm2 / 1000.0


def comfort_series(ts, conditions, model=DEFAULT_COMFORT, every=10):
    """Comfort time series of one run, at every ``every``-th plant step.

    Computed in the helper process of :mod:`pcs.isolate` (pythermalcomfort's
    imports stay out of this process); only the decimated inputs are sent.

    Parameters
    ----------
    ts : dict of numpy.ndarray
        Plant-rate series of :func:`pcs.plant.run.run_cycle` (``T_cab_C``,
        ``T_int_C``, ``RH_cab``, ``W_bl_kgps``, ``T_amb_C``, ``speed_kmh``).
    conditions : mapping
        ``solar_Wm2`` of the run.
    model : ComfortModel
    every : int
        Decimation (10: one value per second at the 0.1 s plant step).

    Returns
    -------
    dict of numpy.ndarray
        ``t_s``, ``PMV``, ``PPD_pct``, ``SET_C``, ``T_r_C`` (mean radiant),
        ``v_air_ms``, ``RH_cab_pct``, ``T_dew_cab_C``, ``T_glass_C``,
        ``fog_margin_K``, ``PMV_valid`` and ``SET_valid`` (bool).
    """
    from pcs.isolate import call

    cols = {key: np.array(ts[key][::every], dtype=float) for key in _SERIES_INPUTS}
    return call(_comfort_series_here, cols, float(conditions.get("solar_Wm2", 0.0)), model, _BLOCK)


#: The plant-rate series :func:`comfort_series` reads.
_SERIES_INPUTS = ("t_s", "T_cab_C", "T_int_C", "RH_cab", "T_amb_C", "speed_kmh")

#: Samples of one pythermalcomfort call: its models' working arrays grow with the call, so a long run is
#: evaluated a block at a time (the results are the same; memory does not grow with the run).
_BLOCK = 4096


def _comfort_series_here(cols, solar_Wm2, model, block):
    """:func:`comfort_series` on its decimated inputs ``cols``, in this process, ``block`` samples per call."""
    from pcs.paths import setup_caches

    setup_caches()
    n = cols["t_s"].size
    dmrt = _delta_mrt(model, solar_Wm2)  # one SolarCal call for the whole run
    blocks = [_comfort_block(cols, solar_Wm2, dmrt, model, slice(a, min(a + block, n))) for a in range(0, n, block)]
    if not blocks:
        blocks = [_comfort_block(cols, solar_Wm2, dmrt, model, slice(0, 0))]
    return {key: np.concatenate([b[key] for b in blocks]) for key in blocks[0]}


def _comfort_block(ts, solar_Wm2, dmrt_K, model, sl):
    """:func:`comfort_series` on the samples ``sl`` of its inputs (``dmrt_K``: :func:`_delta_mrt`)."""
    from pythermalcomfort.models import pmv_ppd_iso, set_tmp
    from pythermalcomfort.clothing import clo_dynamic_iso
    from pythermalcomfort.environment import v_relative

    tdb = np.asarray(ts["T_cab_C"][sl], dtype=float)
    rh = np.clip(np.asarray(ts["RH_cab"][sl], dtype=float) * 100.0, 0.5, 100.0)
    v_air = np.full(tdb.shape, model.v_air_ms)
    tr = np.asarray(ts["T_int_C"][sl], dtype=float) + dmrt_K
    vr = v_relative(v_air, model.met)
    clo_d = clo_dynamic_iso(model.clo, model.met, v_air)
    pmv = pmv_ppd_iso(tdb=tdb, tr=tr, vr=vr, rh=rh, met=model.met, clo=clo_d, limit_inputs=False,
                      round_output=False)
    st = set_tmp(tdb=tdb, tr=tr, v=v_air, rh=rh, met=model.met, clo=model.clo, position="sitting",
                 limit_inputs=False, round_output=False)
    pmv_v = np.asarray(pmv.pmv, dtype=float)
    pa_Pa = rh / 100.0 * np.asarray([p_ws(t) for t in tdb])
    pmv_ok = ((np.abs(pmv_v) <= 2.0) & (tdb >= 10.0) & (tdb <= 30.0) & (tr >= 10.0) & (tr <= 40.0)
              & (vr <= 1.0) & (pa_Pa <= 2700.0))  # ISO 7730 section 4: ranges of the inputs
    set_ok = (tdb >= 10.0) & (tdb <= 40.0) & (tr >= 10.0) & (tr <= 40.0)
    w = np.asarray([w_from_rh(t, max(r / 100.0, 1e-4)) for t, r in zip(tdb, rh)])
    T_dew = np.asarray([t_dew(x) for x in w])
    T_glass = glass_temperature_C(tdb, ts["T_amb_C"][sl], ts["speed_kmh"][sl], solar_Wm2, model)
    return {"t_s": np.asarray(ts["t_s"][sl], dtype=float), "PMV": pmv_v, "PPD_pct": np.asarray(pmv.ppd, dtype=float),
            "SET_C": np.asarray(st.set, dtype=float), "T_r_C": tr, "v_air_ms": v_air, "RH_cab_pct": rh,
            "T_dew_cab_C": T_dew, "T_glass_C": T_glass, "fog_margin_K": T_glass - T_dew,
            "PMV_valid": pmv_ok, "SET_valid": set_ok}


def set_sensitivities(T_cab_C, T_int_C, w_kgkg, solar_Wm2, model=DEFAULT_COMFORT, dT_K=0.1, dw_kgkg=1e-4):
    """SET and its sensitivities at a cabin state, as the economic controller's comfort ceiling uses them.

    The mean radiant temperature is the interior-mass temperature plus the sun's rise (as
    :func:`comfort_series`); the sensitivities are forward differences (vectorised: one
    pythermalcomfort call per array of states).

    Parameters
    ----------
    T_cab_C, T_int_C, w_kgkg : float or numpy.ndarray
        Cabin air, interior mass (degC) and humidity ratio (kg/kg).
    solar_Wm2 : float
    model : ComfortModel

    Returns
    -------
    (SET_C, s_Tcab, s_Tint, s_w_K_gkg) : numpy.ndarray
        SET (degC) and K of SET per K of cabin air, per K of interior mass and per g/kg.
    """
    from pcs.isolate import call

    tc, ti, w = (np.atleast_1d(np.asarray(x, dtype=float)) for x in (T_cab_C, T_int_C, w_kgkg))
    return call(_set_sensitivities_here, tc, ti, w, float(solar_Wm2), model, dT_K, dw_kgkg)


def _set_sensitivities_here(tc, ti, w, solar_Wm2, model, dT_K, dw_kgkg):
    """:func:`set_sensitivities` in this process."""
    from pcs.paths import setup_caches

    setup_caches()
    from pythermalcomfort.models import set_tmp

    n = tc.size
    tdb = np.concatenate([tc, tc + dT_K, tc, tc])
    tr = np.concatenate([ti, ti, ti + dT_K, ti]) + _delta_mrt(model, float(solar_Wm2))
    ww = np.concatenate([w, w, w, w + dw_kgkg])
    rh = np.clip(100.0 * np.asarray([rh_from_w(t, x) for t, x in zip(tdb, ww)]), 0.5, 100.0)
    st = np.asarray(set_tmp(tdb=tdb, tr=tr, v=np.full(tdb.shape, model.v_air_ms), rh=rh, met=model.met,
                            clo=model.clo, position="sitting", limit_inputs=False, round_output=False).set, dtype=float)
    s0, sT, sR, sW = st[:n], st[n:2 * n], st[2 * n:3 * n], st[3 * n:]
    return s0, (sT - s0) / dT_K, (sR - s0) / dT_K, (sW - s0) / (1000.0 * dw_kgkg)


def glass_temperature_C(T_cab_C, T_amb_C, speed_kmh, solar_Wm2, model=DEFAULT_COMFORT):
    """The windscreen's inner-surface temperature (the steady glass node of the module doc), degC."""
    h_out = model.h_out_still_W_m2K + model.h_out_per_ms_W_m2K * np.asarray(speed_kmh, dtype=float) / 3.6
    return (model.h_in_W_m2K * np.asarray(T_cab_C, dtype=float) + h_out * np.asarray(T_amb_C, dtype=float)
            + model.glass_solar_absorptance * solar_Wm2) / (model.h_in_W_m2K + h_out)


def comfort_summary(series, ts, dt_s, model=DEFAULT_COMFORT):
    """The comfort entry of one controller in ``summary.json``.

    Parameters
    ----------
    series : dict
        From :func:`comfort_series`.
    ts : dict
        The plant-rate series (``RH_cab``, ``Q_latent_W``, ``T_cab_C``).
    dt_s : float
        Plant step, s.

    Returns
    -------
    dict
        :data:`COMFORT_KEYS`: humidity (final and maximum RH, %; maximum dew
        point, degC; latent heat removed, kJ), the last-window means of PMV,
        PPD (%), SET (degC) and T_cab (degC), the minimum fog margin (K), and
        the share of valid PMV and SET samples in the window, and SET's mean over the whole run
        (``SET_mean_C``, degC: the pull-down counts, which the last window cannot see).
    """
    t_end = float(ts["t_s"][-1]) + dt_s  # the window: the last window_s of the run, on both series
    last = series["t_s"] >= t_end - model.window_s
    last_ts = np.asarray(ts["t_s"]) >= t_end - model.window_s - 1e-9
    rh = np.asarray(ts["RH_cab"], dtype=float) * 100.0

    def mean(x, mask):
        return float(np.mean(x[mask])) if np.any(mask) else math.nan

    return {
        "RH_cab_final_pct": float(rh[-1]),
        "RH_cab_max_pct": float(rh.max()),
        "T_dew_cab_max_C": float(np.max(series["T_dew_cab_C"])),
        "E_latent_kJ": float(np.sum(ts["Q_latent_W"]) * dt_s / 1e3),
        "PMV_last300s": mean(series["PMV"], last),
        "PPD_last300s": mean(series["PPD_pct"], last),
        "SET_last300s_C": mean(series["SET_C"], last),
        "T_cab_last300s_C": float(np.mean(np.asarray(ts["T_cab_C"])[last_ts])),
        "fog_margin_min_K": float(np.min(series["fog_margin_K"])),
        "PMV_valid_frac_last300s": float(np.mean(series["PMV_valid"][last])) if np.any(last) else 0.0,
        "SET_valid_frac_last300s": float(np.mean(series["SET_valid"][last])) if np.any(last) else 0.0,
        "SET_mean_C": float(np.mean(series["SET_C"])),
    }
