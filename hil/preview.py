"""The controller's previews in the HIL loop: targets, β, T̄_evap, degradation.

* P_DACP,targ(i|k): the benchmark's DACP on the same cycle and conditions,
  resampled at the control period as the centred mean around t = Ts (k+i)
  (:func:`benchmark_target`; held after the end of the cycle), minus the
  filtered model error (offset-free tracking, :class:`pcs.hil.estimator.DacpBias`).
* β(i|k): 1 (``pcs-const``) or a :class:`~pcs.hil.beta.BetaMap` of the speed
  preview (``pcs-speed``).  The speed preview is perfect by default;
  :class:`PreviewDegradation` adds Gaussian noise and/or shortens the known
  horizon (beyond it the last known speed is held).
* T̄_evap(i|k), the time-varying upper bound (:class:`HumidityPolicy`): the
  warmest coil that keeps the cabin at or below its humidity limit and its
  dew point clear of the windscreen, by the identified moisture balance;
  during the hot-soak pull-down the bound follows the wall down only.

Every value is kept inside the controller's input ranges (read from the
problem, :attr:`pcs.design.problem.MpcProblem.ranges`).
"""

import math
from dataclasses import dataclass

import numpy as np

from pcs.design.moisture import cabin_w, coil_bound_C, t_dew, w_from_rh, w_sat

__all__ = ["dew_point_C", "HumidityPolicy", "PreviewDegradation", "PreviewBuilder", "benchmark_target"]


def dew_point_C(T_C, RH):
    """Dew point of air at ``T_C`` degC and relative humidity ``RH`` (0..1), degC."""
    return t_dew(w_from_rh(T_C, max(RH, 1e-4)))


@dataclass(frozen=True)
class HumidityPolicy:
    """The time-varying upper bound T̄_evap(i|k) from an explicit humidity requirement.

    The cabin must stay at or below ``RH_max`` (at its current temperature) and
    its dew point at least ``fog_margin_K`` below the windscreen's inner
    surface.  The identified moisture balance (:mod:`pcs.design.moisture`) with
    the on-line estimate of the moisture source
    (:class:`pcs.hil.estimator.MoistureSource`) gives the warmest coil wall that
    removes what is needed: the source, plus the excess over the limit within
    ``tau_s`` (:func:`pcs.design.moisture.coil_bound_C`); ``coil_margin_K`` below
    it is the bound, clipped to [``T_lo_C``, ``T_hi_C``].  So the bound binds in
    a humid cabin and lets the coil run warm in a dry one.

    While the wall is warmer than that bound (the hot-soak pull-down, or a
    humidity bound that just fell) the bound comes down from the wall at
    ``pull_rate_K`` per control step and per stage (:meth:`envelope_C`), a
    feasible rate for the coil; it never rises above the wall plus
    ``pull_margin_K`` and never lets the plan put the cooling off.  The old
    "wall + margin" relaxation, which let the bound ratchet up with the coil, is
    gone.

    Attributes
    ----------
    RH_max : float
        Cabin humidity limit, 0..1 (0.60: the upper end of ASHRAE 55-1992's
        comfort range, 30-60 % RH, also ASHRAE 62-2001's recommendation; below
        ASHRAE 62.1's 65 % dehumidification limit).
    fog_margin_K : float
        Least margin of the windscreen's inner surface over the cabin dew point, K.
    tau_s : float
        Time to remove an excess over the limit, s.
    coil_margin_K : float
        The bound sits this far below the coil temperature the balance asks for, K.
    T_lo_C, T_hi_C : float
        Limits of the bound, degC (3: the benchmark's fixed target, never colder;
        12: 2 K above the highest evaporator target, 10 degC, so that without a
        humidity need the bound leaves the coil free and does not turn the plant
        loop's small overshoot of its target into bound violations).
    pull_margin_K, pull_rate_K : float
        Pull-down envelope: margin at stage 0 and descent per stage, K.
    """

    RH_max: float = 0.60
    fog_margin_K: float = 3.0
    tau_s: float = 60.0
    coil_margin_K: float = 0.5
    T_lo_C: float = 3.0
    T_hi_C: float = 12.0
    pull_margin_K: float = 0.5
    pull_rate_K: float = 0.5

    def base_C(self, model, T_cab_C, RH_cab, G_kgps, W_bl_kgps, T_glass_C):
        """The humidity bound before the pull-down envelope, degC (``T_hi_C`` without a usable input)."""
        if not all(math.isfinite(x) for x in (T_cab_C, RH_cab, G_kgps, W_bl_kgps, T_glass_C)):
            return self.T_hi_C
        w = cabin_w(T_cab_C, RH_cab)
        w_max = min(w_from_rh(T_cab_C, self.RH_max), w_sat(T_glass_C - self.fog_margin_K))
        b = coil_bound_C(model, w, w_max, G_kgps, W_bl_kgps, self.tau_s) - self.coil_margin_K
        return min(max(b, self.T_lo_C), self.T_hi_C)

    def envelope_C(self, previous_C, base_C, T_evap_C):
        """The bound at stage 0 of this step, from the previous step's (``None`` at the first), degC.

        ``max(base, min(previous - pull_rate, T_evap + pull_margin))``: while the
        coil is above the humidity bound the bound comes down by ``pull_rate`` per
        control step and never sits above the wall plus the margin, so it can
        neither ratchet up with the coil nor let the plan put the cooling off;
        a higher humidity bound applies at once.
        """
        wall = T_evap_C + self.pull_margin_K if math.isfinite(T_evap_C) else math.inf
        if previous_C is None or not math.isfinite(previous_C):
            return max(base_C, wall) if math.isfinite(wall) else base_C
        return max(base_C, min(previous_C - self.pull_rate_K, wall))

    def preview(self, base_C, envelope_C, N):
        """T̄_evap(i|k), i = 0..N: the envelope coming down ``pull_rate`` per stage to the base, degC."""
        i = np.arange(N + 1)
        return np.maximum(base_C, envelope_C - self.pull_rate_K * i)

    def describe(self):
        return (f"cabin RH ≤ {100 * self.RH_max:.0f} % and dew point ≥ {self.fog_margin_K:g} K below the "
                f"windscreen, by the identified moisture balance (excess removed in {self.tau_s:g} s), "
                f"{self.coil_margin_K:g} K margin, within {self.T_lo_C:g}–{self.T_hi_C:g} °C; pull-down: the "
                f"coil may not warm ({self.pull_rate_K:g} K per stage down)")


@dataclass(frozen=True)
class PreviewDegradation:
    """Degraded vehicle-speed preview (sensitivity study).

    Attributes
    ----------
    noise_kmh : float
        Standard deviation of Gaussian noise on every previewed speed
        i >= 1 (the current speed, i = 0, is measured), km/h.  Speeds are
        clipped at 0.
    horizon_steps : int or None
        Number of future control steps that are known; beyond, the last
        known speed is held.  ``None``: the full horizon (N_p).
    seed : int
        Seed of the noise.
    """

    noise_kmh: float = 0.0
    horizon_steps: int = None
    seed: int = 0

    @property
    def perfect(self):
        return self.noise_kmh == 0.0 and self.horizon_steps is None

    def describe(self):
        if self.perfect:
            return "perfect"
        h = "full horizon" if self.horizon_steps is None else f"{self.horizon_steps} steps known"
        return f"noise σ = {self.noise_kmh:g} km/h, {h}, seed {self.seed}"


class PreviewBuilder:
    """Builds the controller's preview fields at each control step.

    Parameters
    ----------
    p_targ_3s_W : numpy.ndarray
        P_DACP,targ at t = 0, Ts, 2 Ts, ... (:func:`benchmark_target`), W.
    problem : MpcProblem
        Horizon N and the input ranges.
    stride : int
        Plant steps per control step.
    beta_map : BetaMap or None
        None: β = 1.
    degradation : PreviewDegradation
    """

    def __init__(self, p_targ_3s_W, problem, stride, beta_map=None, degradation=None):
        self.p_targ = np.asarray(p_targ_3s_W, dtype=float)
        self.N = problem.N
        self.ranges = problem.ranges
        self.stride = stride
        self.beta_map = beta_map
        self.deg = degradation or PreviewDegradation()
        self.rng = np.random.default_rng(self.deg.seed)

    def speeds(self, pv):
        """Speeds at t, t + Ts, ..., t + N Ts from a plant-rate Preview, km/h (N+1 values)."""
        N = self.N
        v = np.array(pv.speed_kmh, dtype=float)[::self.stride][: N + 1].copy()
        if v.size < N + 1:
            v = np.concatenate([v, np.full(N + 1 - v.size, v[-1] if v.size else 0.0)])
        d = self.deg
        if d.horizon_steps is not None and d.horizon_steps < N:
            h = max(int(d.horizon_steps), 0)
            v[h + 1:] = v[h]
        if d.noise_kmh > 0.0:
            v[1:] = np.maximum(v[1:] + self.rng.normal(0.0, d.noise_kmh, N), 0.0)
        return v

    def target(self, k):
        """The benchmark's P_DACP,targ(i|k), i = 0..N, W."""
        idx = np.minimum(np.arange(k, k + self.N + 1), self.p_targ.size - 1)
        return self.p_targ[idx]

    def beta(self, speeds_kmh):
        """β(i|k) from the speed preview, -."""
        if self.beta_map is None:
            return np.ones(self.N + 1)
        return np.clip(self.beta_map(speeds_kmh), *self.ranges["beta"])

    def preview(self, k, beta, bias_W, T_evap_max_C):
        """The preview fields at control step k (``T_evap_max_C``: the humidity policy's bound).

        The target is the benchmark's minus the model-error bias (divided by
        β, since the controller tracks β·P_targ).
        """
        lo, hi = self.ranges["P_targ_W"]
        p_targ = np.clip(np.clip(self.target(k), lo, hi) - bias_W / np.maximum(beta, 1e-3), lo, hi)
        return {"P_targ_W": p_targ, "beta": beta, "T_evap_max_C": np.asarray(T_evap_max_C, dtype=float)}


def benchmark_target(dacp_W, plant_dt_s, Ts_s):
    """P_DACP,targ at t = 0, Ts, 2 Ts, ...: centred Ts-mean of the benchmark's DACP, W.

    Parameters
    ----------
    dacp_W : numpy.ndarray
        Benchmark DACP per plant step, W.
    plant_dt_s, Ts_s : float
        Plant step and control period, s.

    Returns
    -------
    numpy.ndarray
        One value per control step (``ceil(n / stride)`` values).
    """
    dacp = np.asarray(dacp_W, dtype=float)
    stride = int(round(Ts_s / plant_dt_s))
    half = stride // 2
    n = dacp.size
    n_k = -(-n // stride)
    out = np.empty(n_k)
    for k in range(n_k):
        c = k * stride
        out[k] = dacp[max(0, c - half):min(n, c + stride - half)].mean()
    return out
