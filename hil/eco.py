"""The economic controller's inputs in the HIL loop (``pcs-eco``): cabin estimate, humidity, comfort ceiling.

``pcs-eco`` is the same generated controller as the others with the
calibration ``economic = 1`` (:mod:`pcs.design.nlp`): its cost is the
identified electric power (compressor, front-end fan, blower;
:mod:`pcs.design.power`) and its comfort requirement a constraint, a ceiling
on the occupants' Standard Effective Temperature, the yardstick's own metric,
linearised at the present state each step:

    SET(i) = SET(0) + s_Tcab (T_cab(i) - T_cab(0)) + s_Tint (T_int(i) - T_int(0)) + s_w (w(i) - w(0))

with T_cab, T_int and w predicted over the horizon by the identified cabin
(:mod:`pcs.design.cabin`) and moisture balance (:mod:`pcs.design.moisture`).
SET and its sensitivities come from pythermalcomfort (ASHRAE 55) at the
estimated state, mean radiant temperature = interior mass + the sun's rise
(:func:`pcs.hil.comfort.set_sensitivities`): humidity and radiant weigh far
more in a hot cabin (at 30 degC air, 50 degC radiant: 1.1 K of air per g/kg
and 1.4 K per K of interior) than near neutrality (0.4 and 1.1 at 24 / 28 degC),
so fixed weights would mislead the optimiser.

What the ECU side adds each control step (:class:`EcoInputs`):

* ``T_int_C``, ``q_cab_K``, ``q_int_K``: the interior mass and the heat gains
  per step, from :class:`pcs.hil.estimator.CabinObserver` (sun-load sensor,
  occupant count, the observer's offset);
* ``w_cab_kgkg`` from the cabin RH sensor, ``m_src_kgps`` from
  :class:`pcs.hil.estimator.MoistureSource`;
* ``speed_kmh``: the speed preview (perfect or degraded, as ``pcs-speed``'s);
* ``SET_C``, ``s_Tcab``, ``s_Tint``, ``s_w_K_gkg``: the present SET and its sensitivities;
* ``SET_max_C``: the ceiling, the benchmark's SET on the same cycle
  (:func:`comfort_reference`, estimated by the same observer from the same
  sensors) plus ``offset_K``, the knob the equal-comfort search moves
  (:mod:`pcs.hil.equal_comfort`).  The ceiling is soft: a quadratic penalty
  ``rho_SET_W_K2`` per stage on the predicted SET above it (so it is always
  feasible; a cabin behind its reference, as in a hot-soak pull-down, is
  pulled down as hard as the penalty says).
"""

import math

import numpy as np

from pcs.design.cabin import load_cabin
from pcs.design.moisture import cabin_w, load_moisture
from pcs.design.power import load_power
from pcs.hil.comfort import set_sensitivities
from pcs.hil.estimator import CabinObserver, cabin_cooling_W

__all__ = ["ECO_CALIB", "LEVERS", "eco_calibration", "EcoInputs", "economic_coil_target", "comfort_reference",
           "lever_study", "lever_markdown", "plot_levers"]

#: Calibration overrides of ``pcs-eco`` (on top of the HIL's): the economic cost, a DACP tracking weight
#: 1e4 times below the paper's (it only regularises: 2.5 W of cost at 0.5 kW off the benchmark's DACP) and
#: no warm-coil incentive (the power model prices the coil temperature itself), and the front-end fan's duty
#: requested at the priced fan map's (the duty of least compressor + fan power, identified with it).  The
#: comfort ceiling's weight ``rho_SET_W_K2`` is the least stiff decade at which every cell of the twelve-cell
#: study keeps the whole run's SET within 0.01 K of the benchmark's (chosen before the coil target; 1e5 let it drift
#: +0.025 K; docs/measurements.md "The comfort ceiling's stiffness"). The economic coil target's pull ``rho_Tecon_W_K2`` (:func:`economic_coil_target`)
#: is, of the weights measured on both views (2, 5, 10, 20 W/K²), the one that saves most on the twelve cells matched
#: on the whole run's SET, the stricter view (2 ties it; docs/measurements.md "The economic coil target").  Its SQP
#: cap ``sqp_iter`` stays 4, the cap its studies were measured with (the paper's mode's default is 3: docs/solver.md).
#: The blower's move penalty ``rho_dW_W`` is 100 W (300 before; the coil's ``rho_dT_W`` stays 300): a search on the
#: plant itself showed the blower held back in the pull-down at 43 degC, and on the twelve cells 100 W saves 0.14-0.57
#: points more at 43 degC with the whole run's SET at most 0.002 K higher, and within 0.06 points elsewhere (30 W ties it;
#: docs/measurements.md "The blower's move penalty").
ECO_CALIB = {"economic": 1.0, "edf_request": 1.0, "alpha_W_kW2": 10.0, "kappa_T_W_K": 0.0, "rho_SET_W_K2": 1e6,
             "rho_dT_W": 300.0, "rho_dW_W": 100.0, "rho_Tecon_W_K2": 5.0, "sqp_iter": 4.0}


def eco_calibration(cabin=None, moisture=None, power=None):
    """The economic mode's calibration: :data:`ECO_CALIB` and the identified models' coefficients.

    Parameters
    ----------
    cabin, moisture, power : optional
        The identified models (default: the presets in ``design/presets/``).

    Returns
    -------
    dict
        Calibration fields (``economic``, ``cabin``, ``moisture``, ``power_a``, ``power_d``,
        ``P_EDF_min_cbrt``, ``k_bl_W_kgps3``, ...).
    """
    cab = cabin or load_cabin()
    mo = moisture or load_moisture()
    pw = power or load_power()
    return {**ECO_CALIB,
            "cabin": [cab.c_amb, cab.c_int, cab.c_hvac, cab.i_cab],
            "moisture": [mo.k_eps, mo.a_eps, mo.M_kg],
            "power_a": list(pw.a), "power_d": list(pw.d), "P_EDF_min_cbrt": pw.d_min, "k_bl_W_kgps3": pw.k_bl}


def economic_coil_target(T_coil_C, W_bl_kgps, T_amb_C, speed_kmh, q_cab_K, q_int_K, m_src_kgps, s_Tcab, s_Tint,
                         s_w_K_gkg, gamma, cabin, moisture, power, T_range_C=(2.0, 10.0), W_range_kgps=(0.03, 0.15),
                         step_K=0.25):
    """The coil target of least steady power at the steady SET of the present command (pcs-eco's model).

    The controller's horizon (30 s) is far shorter than the interior mass's time constant: a warmer coil
    first removes less water, so SET rises at once, while the cooler cabin that pays for it comes over
    many minutes. This is the value the horizon cannot see, computed from the same identified models
    (docs/measurements.md "Steady state at equal SET"). In closed form: the cabin model's steady state
    under a held coil T and flow W (its heat gains ``q_cab_K``, ``q_int_K`` as the observer supplies
    them), and the moisture balance's (condensate = the source ``m_src_kgps``). For every coil target on
    a grid, the flow at which the steady SET equals that of the present command (SET linearised with the
    present sensitivities, as the controller's ceiling) is found by bisection. The target is the grid
    point of least steady power (compressor + front-end fan + blower, :class:`pcs.design.power.PowerModel`),
    refined by a parabola through its neighbours.

    Parameters
    ----------
    T_coil_C, W_bl_kgps : float
        The present command: coil target (degC) and blower flow (kg/s).
    T_amb_C, speed_kmh : float
        Ambient (degC) and vehicle speed (km/h).
    q_cab_K, q_int_K : float
        Heat gains per control step of the cabin air and interior mass (K), as in the controller's model.
    m_src_kgps : float
        Moisture source of the cabin, kg/s (occupants; ≤ 0 is taken as 0).
    s_Tcab, s_Tint, s_w_K_gkg : float
        SET's sensitivities (K/K, K/K, K per g/kg).
    gamma : sequence of 7
    cabin, moisture, power
        The identified models (:mod:`pcs.design.cabin`, :mod:`pcs.design.moisture`, :mod:`pcs.design.power`).
    T_range_C, W_range_kgps : (float, float)
        The coil targets and flows allowed.
    step_K : float
        Grid step, K.

    Returns
    -------
    dict
        ``T_coil_econ_C`` (the target, degC), ``W_bl_kgps`` (its flow at equal steady SET), ``P_W`` and
        ``P_present_W`` (steady powers there and at the present command), ``feasible`` (coil targets that
        reach the SET).
    """
    from pcs.design import model
    from pcs.design.moisture import P_ATM, latent_heat_W

    g = [float(x) for x in gamma]
    c, mo, pm = cabin, moisture, power
    k = c.c_hvac * model.CP_AIR / 1000.0
    gain = c.c_amb * T_amb_C + c.c_int * q_int_K / c.i_cab + q_cab_K
    src = max(float(m_src_kgps), 0.0)

    def steady(T, W):
        # the cabin model's fixed point (DACP is linear in T_cab, eq. 3) and the moisture balance's
        # (m_cond = src; MoistureModel.eps and w_sat, vectorised; tests/test_eco.py checks the fixed point
        # against the model's own iteration)
        tc = (gain + k * W * (g[4] * T + g[6])) / (c.c_amb + k * W * (1.0 - g[5]))
        if mo.k_eps <= 0.0:  # a model without condensation (the "latent heat unpriced" lever): w is held
            return tc, np.zeros_like(tc)
        eps = 1.0 - np.exp(-mo.k_eps * W ** mo.a_eps)
        pws = 610.94 * np.exp(17.625 * T / (T + 243.04))
        w = 0.621945 * pws / (P_ATM - pws) + src / (W * eps)
        return tc, w

    def power_W(T, W, tc):
        d = model.dacp(g, T, W, tc)
        return pm.P_total_W(d, latent_heat_W(src, T), T, T_amb_C, speed_kmh, W)

    mid = 0.5 * (T_range_C[0] + T_range_C[1])
    T0 = float(np.clip(T_coil_C, *T_range_C)) if math.isfinite(T_coil_C) else mid
    W0 = float(np.clip(W_bl_kgps, *W_range_kgps)) if math.isfinite(W_bl_kgps) else float(W_range_kgps[0])
    inputs = (T_amb_C, speed_kmh, q_cab_K, q_int_K, m_src_kgps, s_Tcab, s_Tint, s_w_K_gkg)
    if not all(math.isfinite(float(x)) for x in inputs):  # a sensor the ECU holds implausible: no pull anywhere
        return {"T_coil_econ_C": T0, "W_bl_kgps": W0, "P_W": math.nan, "P_present_W": math.nan, "feasible": 0}
    tc0, w0 = steady(T0, W0)
    s_t = s_Tcab + s_Tint  # the interior mass settles with the air (T_int - T_cab = q_int / i_cab)

    def dset(T, W):
        tc, w = steady(T, W)
        return s_t * (tc - tc0) + s_w_K_gkg * 1000.0 * (w - w0)

    T = np.arange(T_range_C[0], T_range_C[1] + 1e-9, step_K)
    lo = np.full(T.shape, float(W_range_kgps[0]))
    hi = np.full(T.shape, float(W_range_kgps[1]))
    feasible = dset(T, hi) <= 1e-9
    for _ in range(40):  # SET falls with the flow: bisection for dset = 0 (lo: too little air)
        mid = 0.5 * (lo + hi)
        more = dset(T, mid) > 0.0
        lo = np.where(more, mid, lo)
        hi = np.where(more, hi, mid)
    W = hi
    P = np.where(feasible, power_W(T, W, steady(T, W)[0]), np.inf)
    P0 = float(power_W(T0, W0, tc0))
    j = int(np.argmin(P))
    if not np.isfinite(P[j]):
        return {"T_coil_econ_C": T0, "W_bl_kgps": W0, "P_W": P0, "P_present_W": P0, "feasible": 0}
    t_star = float(T[j])
    if 0 < j < T.size - 1 and np.all(np.isfinite(P[j - 1:j + 2])):
        a, b, cc = P[j - 1], P[j], P[j + 1]
        den = a - 2.0 * b + cc
        if den > 0.0:
            t_star += 0.5 * step_K * (a - cc) / den
    return {"T_coil_econ_C": t_star, "W_bl_kgps": float(W[j]), "P_W": float(P[j]), "P_present_W": P0,
            "feasible": int(feasible.sum())}


class EcoInputs:
    """The economic mode's measurement and preview fields, one control step at a time.

    Parameters
    ----------
    comfort_ref_C : numpy.ndarray
        The benchmark's SET at t = 0, Ts, 2 Ts, ... (:func:`comfort_reference`), degC.
    solar_Wm2 : float
        Sun-load sensor, W/m².
    n_occupants : int
        Occupants (seat sensors).
    offset_K : float
        Added to the ceiling, K of SET.
    cabin : pcs.design.cabin.CabinModel, optional
    calib : mapping, optional
        The controller's calibration: ``gamma``, the target and flow bounds of the economic coil target
        (:func:`economic_coil_target`; default: the fields' defaults and the ``plant`` preset).
    """

    def __init__(self, comfort_ref_C, solar_Wm2, n_occupants, offset_K=0.0, cabin=None, calib=None):
        from pcs.design.fields import defaults
        from pcs.design.presets import load_preset

        self.ref = np.asarray(comfort_ref_C, dtype=float)
        self.solar, self.n_occ = float(solar_Wm2), float(n_occupants)
        self.offset_K = float(offset_K)
        self.cabin = cabin or load_cabin()
        calib = calib or {}
        c = {**defaults(), **calib}
        self.gamma = list(calib.get("gamma") or load_preset("plant"))
        self.T_range_C = (float(c["T_targ_min_C"]), float(c["T_targ_max_C"]))
        self.W_range_kgps = (float(c["W_bl_min_kgps"]), float(c["W_bl_max_kgps"]))
        if "moisture" in calib:  # the controller's own models (a lever study may switch one off)
            from pcs.design.moisture import MoistureModel
            from pcs.design.power import power_from_calibration

            self.moisture, self.power = MoistureModel(*calib["moisture"]), power_from_calibration(calib)
        else:
            self.moisture, self.power = load_moisture(), load_power()
        self.target = None
        self.observer = CabinObserver(self.cabin)
        self._sum = 0.0
        self._n = 0
        self._dacp_last = 0.0

    def add(self, m):
        """Accumulate one plant-rate measurement (the cabin's cooling of the control period,
        :func:`pcs.hil.estimator.cabin_cooling_W`)."""
        self._sum += cabin_cooling_W(m.T_cab_C, m.T_discharge_C, m.W_bl_kgps)
        self._n += 1

    def update(self, m, m_src_kgps, T_cmd_C=None):
        """Close the control period: the measurement fields of the economic mode (dict).

        ``T_cmd_C``: the coil target commanded last (default: the measured coil), the present command of
        :func:`economic_coil_target` (computed here, read by :meth:`coil_target`).
        """
        if self._n:
            self._dacp_last = self._sum / self._n
        self._sum, self._n = 0.0, 0
        c = self.cabin
        T_cab, T_int, d = self.observer.update(m.T_cab_C, self._dacp_last, m.T_amb_C, self.solar, self.n_occ)
        G = self.solar / 1000.0
        w = float(cabin_w(m.T_cab_C, m.RH_cab))
        st, s_t, s_r, s_w = (float(x[0]) for x in set_sensitivities(m.T_cab_C, T_int, w, self.solar))
        out = {"SET_C": st, "s_Tcab": s_t, "s_Tint": s_r, "s_w_K_gkg": s_w,
               "T_int_C": float(T_int),
               "q_cab_K": float(c.c_sol * G + c.c_occ * self.n_occ + c.c0 + d),
               "q_int_K": float(c.i_sol * G),
               "w_cab_kgkg": w,
               "m_src_kgps": float(np.clip(m_src_kgps, -0.01, 0.01))}
        T_cmd = m.T_evap_C if T_cmd_C is None else T_cmd_C
        self.target = economic_coil_target(T_cmd, m.W_bl_kgps, m.T_amb_C, m.speed_kmh, out["q_cab_K"],
                                           out["q_int_K"], out["m_src_kgps"], s_t, s_r, s_w, self.gamma, c,
                                           self.moisture, self.power, self.T_range_C, self.W_range_kgps)
        return out

    def coil_target(self, N):
        """``T_coil_econ_C(i|k)``, i = 0..N: the economic coil target of the last :meth:`update`, held."""
        t = self.target["T_coil_econ_C"] if self.target is not None else 0.5 * sum(self.T_range_C)
        return np.full(N + 1, float(t))

    def ceiling(self, k, N):
        """``SET_max_C(i|k)``, i = 0..N: the benchmark's SET ahead (held after its end) plus the offset."""
        idx = np.minimum(np.arange(k, k + N + 1), self.ref.size - 1)
        return self.ref[idx] + self.offset_K


def comfort_reference(ts, stride, solar_Wm2, n_occupants, cabin=None):
    """The benchmark's SET at the control instants, estimated as the controller estimates its own.

    Parameters
    ----------
    ts : dict of numpy.ndarray
        The benchmark's plant-rate series (``T_cab_C``, ``RH_cab``, ``T_discharge_C``, ``W_bl_kgps``,
        ``T_amb_C``).
    stride : int
        Plant steps per control step.
    solar_Wm2, n_occupants : float
        As :class:`EcoInputs`.

    Returns
    -------
    numpy.ndarray
        One value per control step, degC.
    """
    cab = cabin or load_cabin()
    obs = CabinObserver(cab)
    T_cab, RH, T_amb = (np.asarray(ts[k], dtype=float) for k in ("T_cab_C", "RH_cab", "T_amb_C"))
    dacp = cabin_cooling_W(T_cab, np.asarray(ts["T_discharge_C"], dtype=float), np.asarray(ts["W_bl_kgps"], dtype=float))
    n = T_cab.size
    tc_k, ti_k, w_k = [], [], []
    last = 0.0
    for k0 in range(0, n, stride):
        if k0 > 0:
            last = float(dacp[k0 - stride + 1:k0 + 1].mean())  # the window the adapter averages
        _, ti, _ = obs.update(T_cab[k0], last, T_amb[k0], solar_Wm2, n_occupants)
        tc_k.append(T_cab[k0])
        ti_k.append(ti)
        w_k.append(cabin_w(T_cab[k0], RH[k0]))
    return set_sensitivities(np.asarray(tc_k), np.asarray(ti_k), np.asarray(w_k), solar_Wm2)[0]


#: "Where the saving comes from": pcs-eco with one lever switched off at a time (calibration overrides,
#: and ``speed`` for the preview: ``None`` perfect, ``"held"`` the present speed over the horizon).
LEVERS = (
    ("pcs-eco", {}, None),
    ("no speed preview (speed held)", {}, "held"),
    ("coil fixed at 3 degC", {"T_targ_max_C": 3.01}, None),
    ("blower power unpriced", {"k_bl_W_kgps3": 0.0}, None),
    ("front-end fan unpriced (and not requested)", {"power_d": [0.0, 0.0, 0.0, 0.0], "P_EDF_min_cbrt": 0.0,
                                                 "edf_request": 0.0}, None),
    ("fan duty not requested (the vehicle's map)", {"edf_request": 0.0}, None),
    ("latent heat unpriced", {"moisture": [0.0, -0.402385, 4.511816]}, None),
    ("no economic coil target", {"rho_Tecon_W_K2": 0.0}, None),
)


def lever_study(cycles, conditions, progress=None, metric="set"):
    """E_all of pcs-eco at equal comfort, with each lever of :data:`LEVERS` switched off, per cycle.

    Returns
    -------
    dict
        ``conditions``, ``metric`` and per cycle ``{variant: {E_all_equal_comfort_vs_benchmark_pct,
        SET_mean_above_benchmark_K (the whole run's SET at equal comfort minus the benchmark's, K),
        offset_K, converged, E_all_vs_benchmark_pct}}``.
    """
    from dataclasses import replace

    from pcs.hil.equal_comfort import equal_comfort
    from pcs.hil.loop import HilConfig, run_hil
    from pcs.hil.preview import PreviewDegradation
    from pcs.hil.report import summarize
    from pcs.plant.cycles import load_cycle
    from pcs.plant.params import SC03_CONDITIONS

    cond = {**SC03_CONDITIONS, **conditions}
    out = {"conditions": cond, "metric": metric, "cycles": {}}
    for name in cycles:
        cyc = load_cycle(name)
        rows = {}
        for label, over, speed in LEVERS:
            deg = PreviewDegradation(horizon_steps=0) if speed == "held" else PreviewDegradation()
            cfg = replace(HilConfig(conditions=cond, degradation=deg), eco_calib=dict(over))
            r = run_hil(cyc, ["benchmark", "pcs-eco"], cfg)
            s = summarize(r, cfg.calibration())
            x = equal_comfort(r, s, metric)["controllers"]["pcs-eco"]
            rows[label] = {"E_all_equal_comfort_vs_benchmark_pct": x["E_all_equal_comfort_vs_benchmark_pct"],
                           "offset_K": x["offset_K"], "converged": x["converged"],
                           "SET_mean_above_benchmark_K": x["SET_mean_above_benchmark_K"],
                           "E_all_vs_benchmark_pct": s["controllers"]["pcs-eco"]["E_all_vs_benchmark_pct"]}
            if progress is not None:
                progress(f"{name}: {label}: E_all at equal {metric.upper()} "
                         f"{x['E_all_equal_comfort_vs_benchmark_pct']:+.2f} %")
        out["cycles"][name] = rows
    return out


def lever_markdown(res):
    """The study as a Markdown table: E_all at equal comfort per variant and cycle, and each lever's share."""
    cycles = list(res["cycles"])
    head = "| variant | " + " | ".join(c.upper() for c in cycles) + " |"
    rows = [head, "|---|" + "---|" * len(cycles)]
    for label, _, _ in LEVERS:
        cells = []
        for c in cycles:
            x = res["cycles"][c][label]
            base = res["cycles"][c]["pcs-eco"]["E_all_equal_comfort_vs_benchmark_pct"]
            v = x["E_all_equal_comfort_vs_benchmark_pct"]
            extra = "" if label == "pcs-eco" else f" (lever worth {base - v:+.2f})"
            cells.append(f"{v:+.2f} %{extra}{'' if x['converged'] else ' (not matched)'}")
        rows.append(f"| {label} | " + " | ".join(cells) + " |")
    return "\n".join(rows)


def plot_levers(res, path):
    """Bar chart of :func:`lever_study`: E_all at equal comfort per variant, one group per cycle."""
    from pcs.paths import setup_caches

    setup_caches()
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    cycles = list(res["cycles"])
    labels = [lab for lab, _, _ in LEVERS]
    fig, ax = plt.subplots(figsize=(8, 3.6))
    width = 0.8 / len(labels)
    for j, lab in enumerate(labels):
        vals = [res["cycles"][c][lab]["E_all_equal_comfort_vs_benchmark_pct"] for c in cycles]
        ax.bar(np.arange(len(cycles)) + (j - len(labels) / 2 + 0.5) * width, vals, width, label=lab)
    ax.axhline(0.0, color="k", lw=0.6)
    ax.set_xticks(np.arange(len(cycles)), [c.upper() for c in cycles])
    ax.set_ylabel(f"E_all at equal {res['metric'].upper()} vs benchmark [%]")
    ax.set_title(f"pcs-eco, one lever off at a time ({res['conditions']['T_amb_C']:g} °C, "
                 f"{100 * res['conditions']['RH_amb']:g} % RH)")
    ax.legend(fontsize=7, ncol=2)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
