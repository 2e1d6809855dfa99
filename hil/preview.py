"""The controller's previews in the HIL loop: targets, β, T̄_evap, degradation.

* P_DACP,targ(i|k): the benchmark's DACP on the same cycle and conditions,
  resampled at the control period as the centred mean around t = Ts (k+i)
  (:func:`benchmark_target`; held after the end of the cycle), minus the
  filtered model error (offset-free tracking, :class:`pcs.hil.estimator.DacpBias`).
* β(i|k): 1 (``pcs-const``) or a :class:`~pcs.hil.beta.BetaMap` of the speed
  preview (``pcs-speed``).  The speed preview is perfect by default;
  :class:`PreviewDegradation` adds Gaussian noise and/or shortens the known
  horizon (beyond it the last known speed is held).
* T̄_evap(i|k), the time-varying upper bound (:class:`TbarPolicy`): the
  coil must stay ``dew_margin_K`` below the cabin-air dew point so that it
  keeps dehumidifying, never above ``T_hi_C`` nor below ``T_lo_C``; and, so
  that the problem stays feasible during the hot-soak pull-down, never
  below the measured wall plus ``pull_margin_K`` (the coil may not warm).

Every value is kept inside the controller's input ranges (read from the
problem, :attr:`pcs.design.problem.MpcProblem.ranges`).
"""

from dataclasses import dataclass

import numpy as np

from pcs.plant.cabin import t_dew, w_from_rh

__all__ = ["dew_point_C", "TbarPolicy", "PreviewDegradation", "PreviewBuilder", "benchmark_target"]


def dew_point_C(T_C, RH):
    """Dew point of air at ``T_C`` degC and relative humidity ``RH`` (0..1), degC."""
    return t_dew(w_from_rh(T_C, max(RH, 1e-4)))


@dataclass(frozen=True)
class TbarPolicy:
    """The time-varying upper bound T̄_evap(i|k) on the evaporator wall.

    ``T̄(i|k) = max(clip(T_dew,cab(k) − dew_margin_K, T_lo_C, T_hi_C), T_evap(k) + pull_margin_K)``,
    i = 0..N_p,

    with T_dew,cab the cabin-air dew point at step k (held over the
    horizon: it moves by < 0.1 K per 3 s) and T_evap(k) the measured wall.

    Attributes
    ----------
    dew_margin_K : float
        Wall below the cabin dew point, K.
    T_lo_C, T_hi_C : float
        Limits of the dew-point part, degC.
    pull_margin_K : float
        While the wall is warmer than the dew-point bound (the hot-soak
        pull-down), the bound only forbids warming it by more than this, K.

    Notes
    -----
    Why the dew point: a coil wall below the cabin-air dew point keeps
    condensing, i.e. keeps dehumidifying the recirculated air (and the
    windscreen clear); 2 K below it leaves room for the wall-to-air
    temperature difference of a wet coil.  The dew point comes from the
    cabin RH sensor of automatic climate control.  ``T_hi_C`` = 10 degC is
    the paper's upper target bound; ``T_lo_C`` = 3 degC is the benchmark's
    fixed target, so the bound never asks for a colder coil than the
    benchmark runs.

    Why the pull-down relaxation is relative to the measured wall and not to
    what eq. (1) could reach: during the pull-down the plant's compressor sits
    at its 2.5 kW inverter limit and cools the coil more slowly than eq. (1)
    predicts (measured on SC03: 0.6-1.1 K behind after 9-12 s), so a bound
    at the model's reachable temperature is met by the model but violated
    by the plant.  "Do not warm the coil" is feasible for both.
    """

    dew_margin_K: float = 2.0
    T_lo_C: float = 3.0
    T_hi_C: float = 10.0
    pull_margin_K: float = 0.5

    def preview(self, T_evap_C, T_dew_cab_C, N):
        """T̄_evap over the horizon, N+1 values, degC.

        Parameters
        ----------
        T_evap_C : float
            Measured wall temperature, degC.
        T_dew_cab_C : float
            Cabin-air dew point, degC.
        N : int
            Horizon N_p.
        """
        base = min(max(T_dew_cab_C - self.dew_margin_K, self.T_lo_C), self.T_hi_C)
        return np.full(N + 1, max(base, T_evap_C + self.pull_margin_K))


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
    tbar : TbarPolicy
    degradation : PreviewDegradation
    """

    def __init__(self, p_targ_3s_W, problem, stride, beta_map=None, tbar=None, degradation=None):
        self.p_targ = np.asarray(p_targ_3s_W, dtype=float)
        self.N = problem.N
        self.ranges = problem.ranges
        self.stride = stride
        self.beta_map = beta_map
        self.tbar = tbar or TbarPolicy()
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

    def preview(self, k, beta, bias_W, T_evap_C, T_dew_cab_C):
        """The preview fields at control step k.

        The target is the benchmark's minus the model-error bias (divided by
        β, since the controller tracks β·P_targ).
        """
        lo, hi = self.ranges["P_targ_W"]
        p_targ = np.clip(np.clip(self.target(k), lo, hi) - bias_W / np.maximum(beta, 1e-3), lo, hi)
        return {"P_targ_W": p_targ, "beta": beta, "T_evap_max_C": self.tbar.preview(T_evap_C, T_dew_cab_C, self.N)}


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
