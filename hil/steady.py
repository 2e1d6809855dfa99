"""Steady-state savings at equal comfort: what the plant allows in a holding phase, whatever the controller.

The twelve-cell study (docs/measurements.md) measures controllers on short
drive cycles whose energy is mostly the hot-soak pull-down.  This study asks
the complementary question, one climate and one constant speed at a time:
once the cabin holds, how much less electric power (compressor + front-end
fan + blower) can the A/C draw at the *same steady SET* as the benchmark's
operating point?

* **The references** are the benchmark's own holding points: its fixed
  evaporator target (3 degC) at one of its blower levels, held until the
  cabin is steady (``hold_s``, from a soak near comfort).
* **The alternatives**, for each coil target of a grid: the blower flow at
  which the steady SET equals the reference's, found by a secant search on
  the flow (SET falls with the flow), each run starting from the reference's
  end state and held ``settle_s``; the power at equal SET is interpolated
  linearly in SET between the two runs nearest to it.
* **The front-end fan** runs on the vehicle's head-pressure map in every run
  (its duty is comfort-neutral and priced separately by ``pcs eco-levers``).
* **Steadiness** is reported, not assumed: ``drift_K`` is the last window's
  mean SET minus the window before it.
* **The controller's model** (pcs-eco's cabin, moisture balance, power
  model and SET sensitivities, :mod:`pcs.design`) is asked the same
  question: its disturbances matched at the reference, it is rolled to its
  own steady state at each alternative's coil and flow.  ``model`` then
  holds its predicted SET change (linearised at the reference, as the
  controller's ceiling is) and power change.  Where both the plant and the
  model show a saving, the controller's short horizon is what keeps it from it.

Comfort (SET) is :func:`pcs.hil.comfort.comfort_series`'s, with the
assumptions of every report (:data:`pcs.hil.comfort.DEFAULT_COMFORT`).
"""

import math
from dataclasses import replace

import numpy as np

__all__ = ["BENCH_COIL_C", "steady_study", "hold", "model_steady", "steady_markdown", "plot_steady"]

#: The benchmark's fixed evaporator target, degC (:class:`pcs.plant.benchmark.BenchmarkController`).
BENCH_COIL_C = 3.0

#: Equal SET within this, K (the search stops there).
SET_TOL_K = 0.005

#: Runs of the flow search per coil target, at most.
MAX_RUNS = 6

#: A point whose SET still moves more than this over its last window is flagged not steady, K.
DRIFT_FLAG_K = 0.01


def _check(name, values, lo, hi, unit):
    from pcs.errors import PcsError

    if not values:
        raise PcsError(f"{name}: give at least one value")
    for x in values:
        if not (math.isfinite(x) and lo <= x <= hi):
            raise PcsError(f"{name}: {x:g} outside {lo:g}..{hi:g} {unit}")


class _Hold:
    """A constant command (the plant's own compressor and fan loops do the rest)."""

    def __init__(self, T_coil_C, W_bl_kgps):
        from pcs.plant.plant import PlantCommand

        self.cmd = PlantCommand(float(T_coil_C), float(W_bl_kgps))

    def step(self, measurement, preview=None):
        return self.cmd


def hold(T_coil_C, W_bl_kgps, conditions, speed_kmh, soak, duration_s, window_s=300.0, params=None):
    """Hold one command on the plant and average its last window.

    Parameters
    ----------
    T_coil_C : float
        Evaporator target, degC.
    W_bl_kgps : float
        Blower flow, kg/s.
    conditions : mapping
        ``T_amb_C`` (degC), ``RH_amb`` (0..1), ``solar_Wm2`` (W/m²).
    speed_kmh : float
        Constant vehicle speed, km/h.
    soak : pcs.plant.params.SoakState
        Initial state.
    duration_s, window_s : float
        Hold and averaging window, s (``duration_s`` ≥ 2 ``window_s``).
    params : pcs.plant.params.PlantParams, optional

    Returns
    -------
    dict
        Window means: ``SET_C``, ``P_all_W`` (compressor + EDF + blower), ``P_comp_W``, ``P_EDF_W``,
        ``P_blower_W``, ``T_cab_C``, ``T_int_C``, ``RH_cab_pct``, ``w_cab_gkg``, ``T_evap_C``, ``DACP_W``,
        ``Q_latent_W``; ``drift_K`` (SET of the last window minus the one before) and ``end`` (the
        plant's final state as a :class:`~pcs.plant.params.SoakState`).
    """
    from pcs.hil.comfort import comfort_series
    from pcs.plant.cabin import rh_from_w, w_from_rh
    from pcs.plant.cycles import constant_cycle
    from pcs.plant.params import DEFAULT_PARAMS, SoakState
    from pcs.plant.run import run_cycle

    params = params or DEFAULT_PARAMS
    r = run_cycle(_Hold(T_coil_C, W_bl_kgps), constant_cycle(speed_kmh, duration_s), params=params, soak=soak,
                  conditions=dict(conditions), duration_s=duration_s)
    ts = r["ts"]
    n = int(round(window_s / params.dt_s))
    keys = ("t_s", "T_cab_C", "T_int_C", "RH_cab", "T_amb_C", "speed_kmh")
    both = comfort_series({k: np.asarray(ts[k][-2 * n:]) for k in keys}, conditions)  # the two last windows
    half = both["SET_C"].size // 2
    last, before = both["SET_C"][half:], both["SET_C"][:half]

    def m(key):
        return float(np.mean(np.asarray(ts[key][-n:], dtype=float)))

    p = r["plant"]
    out = {"SET_C": float(np.mean(last)),
           "P_all_W": m("P_comp_W") + m("P_EDF_W") + m("P_blower_W"),
           "P_comp_W": m("P_comp_W"), "P_EDF_W": m("P_EDF_W"), "P_blower_W": m("P_blower_W"),
           "T_cab_C": m("T_cab_C"), "T_int_C": m("T_int_C"), "RH_cab_pct": 100.0 * m("RH_cab"),
           "w_cab_gkg": 1000.0 * float(np.mean([w_from_rh(t, h) for t, h in zip(ts["T_cab_C"][-n:], ts["RH_cab"][-n:])])),
           "T_evap_C": m("T_evap_C"), "DACP_W": m("DACP_W"), "Q_latent_W": m("Q_latent_W"),
           "drift_K": float(np.mean(last) - np.mean(before))}
    out["end"] = SoakState(T_cab_C=float(p.T_cab), T_int_C=float(p.T_int), T_evap_C=float(p.T_we),
                           T_cond_C=float(p.T_wc), RH_cab=float(rh_from_w(p.T_cab, p.w_cab)))
    return out


def _equal_set(T_coil_C, ref, W_ref, conditions, speed_kmh, settle_s, params, tick):
    """The flow at the reference's SET for one coil target: secant on the flow (SET falls with it)."""
    from pcs.plant.params import DEFAULT_PARAMS

    p = params or DEFAULT_PARAMS
    lo, hi = p.W_bl_min_kgps, p.W_bl_max_kgps
    target = ref["SET_C"]
    runs = []

    def run(W):
        x = hold(T_coil_C, W, conditions, speed_kmh, ref["end"], settle_s, params=params)
        x["W_bl_kgps"] = float(W)
        runs.append(x)
        tick()
        return x["SET_C"] - target

    # first guess: the same sensible cooling with the warmer coil-out air (about +6 % of flow per K)
    W = min(max(W_ref * (1.0 + 0.06 * (T_coil_C - BENCH_COIL_C)), lo), hi)
    f = run(W)
    W2 = min(max(W * (1.1 if f > 0 else 0.9), lo), hi)
    while len(runs) < MAX_RUNS and abs(f) > SET_TOL_K:
        f2 = run(W2)
        if abs(f2) <= SET_TOL_K:
            break
        if abs(f2 - f) < 1e-9:
            break
        Wn = W2 - f2 * (W2 - W) / (f2 - f)
        Wn = min(max(Wn, lo), hi)
        if Wn == W2:  # at the flow's limit: the target is out of reach
            break
        W, f, W2 = W2, f2, Wn
    # power at equal SET: the run within the tolerance, else linear in SET between the two runs nearest
    # to the target when they bracket it; otherwise the nearest run, not matched (the flow's limit)
    keys = ("W_bl_kgps", "P_all_W", "P_comp_W", "P_EDF_W", "P_blower_W", "SET_C", "T_cab_C", "T_int_C",
            "RH_cab_pct", "w_cab_gkg")
    near = sorted(runs, key=lambda x: abs(x["SET_C"] - target))[:2]
    a = near[0]
    res = {"T_coil_C": float(T_coil_C), "runs": len(runs), "matched": abs(a["SET_C"] - target) <= SET_TOL_K}
    res.update({k: a[k] for k in keys})
    if not res["matched"] and len(near) == 2:
        b = near[1]
        t = (target - a["SET_C"]) / (b["SET_C"] - a["SET_C"]) if abs(b["SET_C"] - a["SET_C"]) > 1e-12 else -1.0
        if 0.0 <= t <= 1.0:
            res["matched"] = True
            res.update({k: a[k] + t * (b[k] - a[k]) for k in keys})
    res["drift_K"] = max(abs(x["drift_K"]) for x in near)
    res["SET_residual_K"] = res["SET_C"] - target
    res["P_all_vs_reference_pct"] = 100.0 * (res["P_all_W"] / ref["P_all_W"] - 1.0)
    return res


def model_steady(ref, T_coil_C, W_bl_kgps, speed_kmh, conditions, steps=20000, Ts_s=3.0):
    """pcs-eco's control model rolled to its steady state at one coil target and flow.

    The cabin model's heat-gain disturbances (``q_cab_K``, ``q_int_K``, as the controller's observer
    supplies them) and the moisture source are matched so that the reference is the model's steady state;
    the evaporator wall is taken at its target (steady).

    Parameters
    ----------
    ref : dict
        The reference point (:func:`hold`).
    T_coil_C, W_bl_kgps : float
        The alternative's coil target (degC) and flow (kg/s).
    speed_kmh : float
    conditions : mapping
    steps : int
        Control steps rolled (the model's slowest mode is the interior mass).
    Ts_s : float
        The model's step, s.

    Returns
    -------
    dict
        ``dSET_K`` (the predicted SET change, linearised at the reference as the controller's ceiling),
        ``P_all_vs_reference_pct`` (the predicted power change), ``P_all_W`` and ``P_all_reference_W``
        (the model's powers), ``T_cab_C``, ``T_int_C``, ``w_cab_gkg`` (its steady state).
    """
    from pcs.design import model
    from pcs.design.cabin import load_cabin
    from pcs.design.moisture import load_moisture
    from pcs.design.moisture import latent_heat_W
    from pcs.design.power import load_power
    from pcs.design.presets import load_preset
    from pcs.hil.comfort import set_sensitivities

    gamma = list(load_preset("plant"))
    cab, mo, pm = load_cabin(), load_moisture(), load_power()
    # the controller's cabin model: gains from sun, occupants and offset enter as the observer's disturbances
    c = replace(cab, c_sol=0.0, c_occ=0.0, c0=0.0, i_sol=0.0)
    T_amb = float(conditions["T_amb_C"])

    def cond_flow(T_e, W, w):
        m_c = mo.condensation_kgps(W, w, T_e)
        return m_c, latent_heat_W(m_c, T_e)

    W_ref, T_ref = ref["W_bl_kgps"], ref["T_coil_C"]
    tc0, ti0, w0 = ref["T_cab_C"], ref["T_int_C"], ref["w_cab_gkg"] / 1000.0
    d0 = float(model.dacp(gamma, T_ref, W_ref, tc0))
    a, b = c.step(tc0, ti0, d0, T_amb, 0.0, 0.0)
    q_cab, q_int = tc0 - a, ti0 - b
    m_src, ql0 = cond_flow(T_ref, W_ref, w0)
    P0 = float(pm.P_total_W(d0, ql0, T_ref, T_amb, speed_kmh, W_ref))
    tc, ti, w = tc0, ti0, w0
    d, ql = d0, ql0
    for _ in range(int(steps)):
        d = float(model.dacp(gamma, T_coil_C, W_bl_kgps, tc))
        m_c, ql = cond_flow(T_coil_C, W_bl_kgps, w)
        a, b = c.step(tc, ti, d, T_amb, 0.0, 0.0)
        tc, ti = a + q_cab, b + q_int
        w = w + Ts_s * (m_src - m_c) / mo.M_kg
    P = float(pm.P_total_W(d, ql, T_coil_C, T_amb, speed_kmh, W_bl_kgps))
    _, s_tc, s_ti, s_w = (float(x[0]) for x in set_sensitivities(tc0, ti0, w0, conditions.get("solar_Wm2", 0.0)))
    dset = s_tc * (tc - tc0) + s_ti * (ti - ti0) + s_w * 1000.0 * (w - w0)
    return {"dSET_K": dset, "P_all_W": P, "P_all_reference_W": P0, "P_all_vs_reference_pct": 100.0 * (P / P0 - 1.0),
            "T_cab_C": tc, "T_int_C": ti, "w_cab_gkg": 1000.0 * w}


def steady_study(conditions, speed_kmh=40.0, levels=(0.07, 0.09), coils=(3.0, 5.0, 7.0, 9.0), hold_s=10800.0,
                 settle_s=7200.0, params=None, progress=None):
    """The cheapest steady operating point at the benchmark's steady SET, per reference level.

    Parameters
    ----------
    conditions : mapping
        ``T_amb_C`` (degC), ``RH_amb`` (0..1), ``solar_Wm2`` (W/m², default SC03's 850).
    speed_kmh : float
        Constant vehicle speed, km/h.
    levels : sequence of float
        The references' blower flows (the benchmark's levels), kg/s.
    coils : sequence of float
        Coil targets tried, degC.
    hold_s, settle_s : float
        Hold of a reference (from a soak near comfort) and of each alternative (from the reference's
        end state), s.
    params : pcs.plant.params.PlantParams, optional
    progress : callable, optional
        ``progress(text)`` after each coil target.

    Returns
    -------
    dict
        ``conditions``, ``speed_kmh``, ``hold_s``, ``settle_s``, ``set_tolerance_K`` and ``levels``: per
        reference ``{W_bl_kgps, reference: {...}, coils: [{T_coil_C, W_bl_kgps, P_all_W,
        P_all_vs_reference_pct, SET_residual_K, drift_K, matched, runs, model: {...}}, ...], best: {...}}``
        (``best``: the matched coil of least power).
    """
    from pcs.plant.params import DEFAULT_PARAMS, SC03_CONDITIONS, SoakState
    from pcs.progress import bar

    p = params or DEFAULT_PARAMS
    cond = {**SC03_CONDITIONS, **dict(conditions)}
    _check("--levels", list(levels), p.W_bl_min_kgps, p.W_bl_max_kgps, "kg/s")
    _check("--coils", list(coils), 1.0, 15.0, "degC")
    _check("--speed", [speed_kmh], 0.0, 200.0, "km/h")
    if not (settle_s >= 600.0 and hold_s >= 600.0):
        from pcs.errors import PcsError

        raise PcsError(f"--hold/--settle: at least 600 s each (got {hold_s:g}, {settle_s:g})")
    out = {"conditions": cond, "speed_kmh": float(speed_kmh), "hold_s": float(hold_s), "settle_s": float(settle_s),
           "set_tolerance_K": SET_TOL_K, "drift_flag_K": DRIFT_FLAG_K, "levels": []}
    total = len(levels) * (1 + MAX_RUNS * len(coils))
    with bar("steady points", total, unit="run") as b:
        for W_ref in levels:
            soak = SoakState(T_cab_C=28.0, T_int_C=30.0, T_evap_C=BENCH_COIL_C + 2.0,
                             T_cond_C=cond["T_amb_C"] + 10.0, RH_cab=0.3)
            ref = hold(BENCH_COIL_C, W_ref, cond, speed_kmh, soak, hold_s, params=p)
            ref.update(T_coil_C=BENCH_COIL_C, W_bl_kgps=float(W_ref))
            b.update(1)
            rows = []
            for T in coils:
                n0 = [0]

                def tick():
                    n0[0] += 1
                    b.update(1)

                x = _equal_set(T, ref, W_ref, cond, speed_kmh, settle_s, p, tick)
                b.update(MAX_RUNS - n0[0])
                x["model"] = model_steady(ref, T, x["W_bl_kgps"], speed_kmh, cond)
                rows.append(x)
                if progress is not None:
                    progress(f"level {W_ref:g} kg/s, coil {T:g} degC: flow {x['W_bl_kgps']:.4f} kg/s, "
                             f"power {x['P_all_vs_reference_pct']:+.2f} % at equal SET"
                             + ("" if x["matched"] else " (not matched)"))
            matched = [x for x in rows if x["matched"]]
            best = min(matched, key=lambda x: x["P_all_W"]) if matched else None
            ref_out = {k: v for k, v in ref.items() if k != "end"}
            out["levels"].append({"W_bl_kgps": float(W_ref), "reference": ref_out, "coils": rows, "best": best})
    return out


def steady_markdown(res):
    """The study as Markdown: per reference level, each coil target's flow and power at equal SET."""
    c = res["conditions"]
    lines = [f"Steady state at {c['T_amb_C']:g} °C / {100 * c['RH_amb']:g} % RH, {c['solar_Wm2']:g} W/m², "
             f"{res['speed_kmh']:g} km/h; power = compressor + front-end fan (vehicle map) + blower.", "",
             "| reference (3 °C coil) | steady SET | T_cab / RH | power | coil | flow at equal SET | power at "
             "equal SET | SET residual | drift | model: ΔSET / Δpower |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for lev in res["levels"]:
        r = lev["reference"]
        for j, x in enumerate(lev["coils"]):
            head = (f"{lev['W_bl_kgps']:.3f} kg/s | {r['SET_C']:.2f} °C | {r['T_cab_C']:.2f} °C / "
                    f"{r['RH_cab_pct']:.1f} % | {r['P_all_W']:.0f} W") if j == 0 else " | | |"
            flag = "" if x["matched"] else " (not matched)"
            steady = "" if x["drift_K"] <= res["drift_flag_K"] else " (not steady)"
            lines.append(f"| {head} | {x['T_coil_C']:g} °C | {x['W_bl_kgps']:.4f} kg/s | "
                         f"{x['P_all_vs_reference_pct']:+.2f} %{flag} | {x['SET_residual_K']:+.3f} K | "
                         f"{x['drift_K']:.4f} K{steady} | {x['model']['dSET_K']:+.3f} K / "
                         f"{x['model']['P_all_vs_reference_pct']:+.2f} % |")
    lines.append("")
    for lev in res["levels"]:
        b = lev["best"]
        if b is None:
            lines.append(f"- reference {lev['W_bl_kgps']:.3f} kg/s: no coil target matched its SET")
        else:
            lines.append(f"- reference {lev['W_bl_kgps']:.3f} kg/s: least power at equal SET with the coil at "
                         f"{b['T_coil_C']:g} °C and {b['W_bl_kgps']:.4f} kg/s, {b['P_all_vs_reference_pct']:+.2f} %")
    return "\n".join(lines)


def plot_steady(res, path):
    """Power at equal SET against the coil target, per reference level: the plant and pcs-eco's model."""
    from pcs.paths import setup_caches

    setup_caches()
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.4, 3.6))
    for lev in res["levels"]:
        T = [x["T_coil_C"] for x in lev["coils"]]  # a coil target that could not match the SET is left out
        line, = ax.plot(T, [x["P_all_vs_reference_pct"] if x["matched"] else np.nan for x in lev["coils"]], "o-",
                        label=f"plant, reference {lev['W_bl_kgps']:.2f} kg/s")
        ax.plot(T, [x["model"]["P_all_vs_reference_pct"] if x["matched"] else np.nan for x in lev["coils"]], "x--",
                color=line.get_color(), label=f"pcs-eco's model, {lev['W_bl_kgps']:.2f} kg/s")
    ax.axhline(0.0, color="k", lw=0.6)
    ax.set_xlabel("coil target [°C]")
    ax.set_ylabel("power at equal steady SET vs reference [%]")
    c = res["conditions"]
    ax.set_title(f"steady state, {c['T_amb_C']:g} °C / {100 * c['RH_amb']:g} % RH, {res['speed_kmh']:g} km/h")
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
