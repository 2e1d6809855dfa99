"""Fault injection in the HIL loop (``pcs simulate --faults SPEC``) and the scoring of each fault.

A fault acts on what the controller sees (the ECU side of
:class:`pcs.hil.adapter.MpcAdapter`): its sensors, its preview, or its optimiser.
The plant's own compressor loop keeps its own wall sensor (the inverter's
freeze protection), so a faulty T_evap reading reaches the plant only
through the controller's commands -- which is what is under test.

SPEC is a comma-separated list; each item is one fault, run in its own
closed loop and compared with the fault-free run::

    KIND@T0[+DURATION][=VALUE]

``T0`` and ``DURATION`` in s of cycle time (``DURATION`` default 30 s),
``VALUE`` as below.  ``all`` is the standard campaign
(:data:`STANDARD_CAMPAIGN`).

=================  ==========================================================
KIND               effect while active
=================  ==========================================================
``tevap-stuck``    T_evap reading frozen at its value at T0
``tevap-nan``      T_evap reading NaN (dropout)
``tcab-nan``       T_cab reading NaN (dropout)
``spikes``         every 3rd control step a spike of VALUE K (default 25) on
                   T_evap and of VALUE K on T_cab, alternately
``tcab-bias``      T_cab reading + VALUE K (default 3)
``tevap-bias``     T_evap reading + VALUE K (default 6)
``tcab-stuck``     T_cab reading frozen at its value at T0
``wbl-stuck``      W_bl reading frozen at its value at T0
``wbl-bias``       W_bl reading + VALUE kg/s (default 0.03)
``wbl-spikes``     every 3rd control step a spike of VALUE kg/s (default 0.1) on W_bl
``solver-fail``    the optimiser is forced to fail for VALUE consecutive
                   control steps (default 10; DURATION ignored)
``preview-lost``   no preview reaches the controller (empty P_targ / beta /
                   T_evap_max: status BAD_PREVIEW)
=================  ==========================================================
"""

import math
import re
from dataclasses import dataclass, replace

import numpy as np

from pcs.design import fields as F
from pcs.design.status import FALLBACK_BY_NAME
from pcs.errors import PcsError

__all__ = ["Fault", "FaultInjector", "parse_faults", "fault_outcome", "FAULT_KINDS", "SENSOR_FAULT_KINDS",
           "STANDARD_CAMPAIGN", "check_faults"]

#: Fault kinds and the default VALUE of each (None: no value).
FAULT_KINDS = {
    "tevap-stuck": None, "tevap-nan": None, "tcab-nan": None, "spikes": 25.0,
    "tcab-bias": 3.0, "solver-fail": 10.0, "preview-lost": None,
    "tevap-bias": 6.0, "tcab-stuck": None, "wbl-stuck": None, "wbl-bias": 0.03, "wbl-spikes": 0.1,
}

#: The faults of a sensor's reading that stays in its range: the plausibility monitor's cases
#: (``sensor_fault``; scored by detection time and false alarms).
SENSOR_FAULT_KINDS = ("tevap-stuck", "spikes", "tcab-bias", "tevap-bias", "tcab-stuck", "wbl-stuck", "wbl-bias",
                      "wbl-spikes")

#: ``--faults all``: the issue's campaign, every fault starting at 120 s.
STANDARD_CAMPAIGN = ("tevap-stuck@120+60,tevap-nan@120+30,tcab-nan@120+30,spikes@120+60=25,"
                     "tcab-bias@120+180=3,solver-fail@120=10,preview-lost@120+60,tevap-bias@120+180=6,"
                     "tcab-stuck@120+180,wbl-stuck@120+60,wbl-bias@120+180=0.03,wbl-spikes@120+60=0.1")

_ITEM = re.compile(r"^(?P<kind>[a-z-]+)@(?P<t0>[^+=]+)(\+(?P<dur>[^=]+))?(=(?P<val>.+))?$")


@dataclass(frozen=True)
class Fault:
    """One injected fault.

    Attributes
    ----------
    kind : str
        One of :data:`FAULT_KINDS`.
    t0_s : float
        Start, s of cycle time.
    duration_s : float
        Length, s (``solver-fail``: VALUE control steps instead).
    value : float or None
        Spike size / bias, K; number of failing optimiser calls.
    """

    kind: str
    t0_s: float
    duration_s: float = 30.0
    value: float = None

    @property
    def label(self):
        """Short text, e.g. ``tcab-bias@120+180=3``."""
        v = "" if self.value is None else f"={self.value:g}"
        d = "" if self.kind == "solver-fail" else f"+{self.duration_s:g}"
        return f"{self.kind}@{self.t0_s:g}{d}{v}"

    def end_s(self, Ts_s):
        """End of the fault, s (``solver-fail``: VALUE control periods of ``Ts_s`` s)."""
        if self.kind == "solver-fail":
            return self.t0_s + self.value * Ts_s
        return self.t0_s + self.duration_s

    def active(self, t_s, Ts_s):
        """True while the fault acts at cycle time ``t_s`` (s)."""
        return self.t0_s <= t_s < self.end_s(Ts_s)


def _num(text, what, item):
    try:
        x = float(text)
    except ValueError:
        raise PcsError(f"--faults: item {item!r}: {what} is not a number: {text!r}") from None
    if not math.isfinite(x):
        raise PcsError(f"--faults: item {item!r}: {what} must be finite, got {text!r}")
    return x


def check_faults(faults, duration_s):
    """Check parsed faults against the run before it starts: each must begin before the run's end.

    Raises
    ------
    PcsError
        Naming the fault and the limit.
    """
    for f in faults:
        if f.t0_s >= duration_s:
            raise PcsError(f"--faults: {f.kind}@{f.t0_s:g}: starts at or after the run's end ({duration_s:g} s); "
                           "it would never fire")


def parse_faults(spec):
    """Parse ``--faults SPEC`` into a list of :class:`Fault`.

    Raises
    ------
    PcsError
        An unknown kind, a malformed item, a negative time, a non-positive
        duration or value; the message names the item and the field.
    """
    if spec is None:
        return []
    text = spec.strip()
    if text == "all":
        text = STANDARD_CAMPAIGN
    items = [x.strip() for x in text.split(",") if x.strip()]
    if not items:
        raise PcsError("--faults: empty list (e.g. 'tevap-nan@120+30' or 'all')")
    out = []
    for item in items:
        mt = _ITEM.match(item)
        if not mt:
            raise PcsError(f"--faults: item {item!r}: expected KIND@T0[+DURATION][=VALUE]")
        kind = mt["kind"]
        if kind not in FAULT_KINDS:
            raise PcsError(f"--faults: item {item!r}: unknown kind {kind!r}; choose from {', '.join(FAULT_KINDS)}")
        t0 = _num(mt["t0"], "T0", item)
        if t0 < 0:
            raise PcsError(f"--faults: item {item!r}: T0 must be >= 0 s, got {t0:g}")
        dur = _num(mt["dur"], "DURATION", item) if mt["dur"] is not None else 30.0
        if dur <= 0:
            raise PcsError(f"--faults: item {item!r}: DURATION must be > 0 s, got {dur:g}")
        default = FAULT_KINDS[kind]
        if mt["val"] is not None and default is None:
            raise PcsError(f"--faults: item {item!r}: kind {kind!r} takes no VALUE")
        val = _num(mt["val"], "VALUE", item) if mt["val"] is not None else default
        if kind in ("spikes", "wbl-spikes", "solver-fail") and val <= 0:
            raise PcsError(f"--faults: item {item!r}: VALUE must be > 0, got {val:g}")
        if kind == "solver-fail" and (val != int(val) or val > 10000):
            raise PcsError(f"--faults: item {item!r}: VALUE (control steps) must be a whole number in 1..10000, "
                           f"got {val:g}")
        out.append(Fault(kind, t0, dur, val))
    return out


class FaultInjector:
    """Applies one :class:`Fault` at the controller's side of the adapter.

    Parameters
    ----------
    fault : Fault or None
        None: no fault (the adapter's behaviour is unchanged).
    Ts_s : float
        Control period, s (the problem's).
    """

    def __init__(self, fault=None, Ts_s=None):
        if fault is not None and Ts_s is None:
            raise ValueError("FaultInjector: Ts_s (the control period) is required with a fault")
        self.fault = fault
        self.Ts_s = Ts_s
        self.stuck = None
        self.injected = False
        self.n_active_steps = 0

    def measurement(self, m, t_s, k):
        """The plant Measurement as the controller's sensors report it at control step ``k``."""
        f = self.fault
        if f is None or f.kind in ("solver-fail", "preview-lost"):
            return m
        stuck = {"tevap-stuck": "T_evap_C", "tcab-stuck": "T_cab_C", "wbl-stuck": "W_bl_kgps"}.get(f.kind)
        if stuck is not None and self.stuck is None and t_s >= f.t0_s:
            self.stuck = getattr(m, stuck)
        if not f.active(t_s, self.Ts_s):
            return m
        self.n_active_steps += 1
        if stuck is not None:
            return replace(m, **{stuck: self.stuck})
        if f.kind == "tevap-bias":
            return replace(m, T_evap_C=m.T_evap_C + f.value)
        if f.kind == "wbl-bias":
            return replace(m, W_bl_kgps=m.W_bl_kgps + f.value)
        if f.kind == "wbl-spikes":
            return replace(m, W_bl_kgps=m.W_bl_kgps + f.value) if k % 3 == 0 else m
        if f.kind == "tevap-nan":
            return replace(m, T_evap_C=math.nan)
        if f.kind == "tcab-nan":
            return replace(m, T_cab_C=math.nan)
        if f.kind == "tcab-bias":
            return replace(m, T_cab_C=m.T_cab_C + f.value)
        if f.kind == "spikes":
            if k % 6 == 0:
                return replace(m, T_evap_C=m.T_evap_C + f.value)
            if k % 6 == 3:
                return replace(m, T_cab_C=m.T_cab_C + f.value)
        return m

    def before_step(self, controller, t_s):
        """Arm the optimiser failure once the fault starts."""
        f = self.fault
        if f is not None and f.kind == "solver-fail" and not self.injected and t_s >= f.t0_s:
            controller.inject_solver_failure(int(f.value))
            self.injected = True
        if f is not None and f.kind == "solver-fail" and f.active(t_s, self.Ts_s):
            self.n_active_steps += 1

    def preview(self, preview, t_s):
        """The preview as it reaches the controller."""
        f = self.fault
        if f is not None and f.kind == "preview-lost" and f.active(t_s, self.Ts_s):
            self.n_active_steps += 1
            return {name: [] for name in F.names(F.PREVIEW)}
        return preview


def fault_outcome(run, ref, fault, calib, Ts_s):
    """Outcome of one faulted run against the fault-free run of the same controller.

    Parameters
    ----------
    run, ref : dict
        :func:`pcs.hil.loop.run_controller` results with and without the fault.
    fault : Fault
    calib : dict
        The controller's calibration (bounds).
    Ts_s : float
        Control period, s.

    Returns
    -------
    dict
        ``coil_min_C`` (plant wall, degC) and ``coil_froze`` (< 0 degC);
        ``bound_violations`` (commands outside T_targ / rate / flow bounds);
        ``fault_steps``, ``fallback_steps`` by kind (``plan``, ``safe_rule``, ``hold``);
        ``recovery_steps`` (control steps after the fault's end until a fresh
        solution; 0 if it never fell back after the end) and ``recovered``
        (<= 3 steps and fallbacks in < 10 % of the later steps; None when the
        run ends before the fault does);
        ``E_tot_kJ``, ``dE_tot_pct`` (vs fault-free), ``T_cab_rms_dev_K``,
        ``T_cab_max_dev_K`` (cabin air vs the fault-free run, the comfort
        cost), ``T_cab_final_delta_K``; for the faults of
        :data:`SENSOR_FAULT_KINDS`: ``detected`` (the plausibility monitor
        flagged a channel while the fault acted),
        ``detect_s`` (its first flag after T0, s after T0; None if never),
        ``flagged_steps`` (steps with ``sensor_fault`` set) and
        ``false_alarm_steps`` (flags before T0); None for the other kinds.
    """
    c, ts, tr = run["ctrl"], run["ts"], ref["ts"]
    tol = 1e-9
    t = c["t_s"]
    tt, dw, wc, wm = c["T_evap_targ_C"], c["dW_bl_kgps"], c["W_bl_cmd_kgps"], c["W_bl_kgps"]
    viol = (tt < calib["T_targ_min_C"] - tol) | (tt > calib["T_targ_max_C"] + tol) | ~np.isfinite(tt)
    viol |= (np.abs(dw) > calib["dW_bl_max_kgps"] + tol) | ~np.isfinite(dw)
    d = calib["dW_bl_max_kgps"]
    reach = (wm >= calib["W_bl_min_kgps"] - d) & (wm <= calib["W_bl_max_kgps"] + d)
    viol |= reach & ((wc < calib["W_bl_min_kgps"] - tol) | (wc > calib["W_bl_max_kgps"] + tol))
    fb = c["fallback"].astype(int)
    end = fault.end_s(Ts_s)
    after = t >= end
    idx_after = np.flatnonzero(after)
    rec = 0
    if idx_after.size:
        fresh = np.flatnonzero(fb[idx_after] == FALLBACK_BY_NAME["NONE"])
        rec = int(fresh[0]) if fresh.size else int(idx_after.size)
        tail = fb[idx_after][rec:]
        recovered = bool(rec <= 3 and (tail.size == 0 or float(np.mean(tail != FALLBACK_BY_NAME["NONE"])) < 0.1))
    else:
        recovered = None  # the run ends before the fault does: not judged
    n = min(len(ts["T_cab_C"]), len(tr["T_cab_C"]))
    dev = ts["T_cab_C"][:n] - tr["T_cab_C"][:n]
    e, e0 = run["totals"]["E_tot_kJ"], ref["totals"]["E_tot_kJ"]
    count = {name.lower(): int(np.sum(fb == FALLBACK_BY_NAME[name])) for name in ("PLAN", "SAFE_RULE", "HOLD")}
    detect = {"detected": None, "detect_s": None, "flagged_steps": None, "false_alarm_steps": None}
    if fault.kind in SENSOR_FAULT_KINDS and "sensor_fault" in c:
        sf = np.asarray(c["sensor_fault"]).astype(int) != 0
        hits = np.flatnonzero(sf & (t >= fault.t0_s))
        in_fault = sf & (t >= fault.t0_s) & (t < end)  # a flag only when the reading returns is no detection
        detect = {"detected": bool(np.any(in_fault)),
                  "detect_s": float(t[hits[0]] - fault.t0_s) if hits.size else None,
                  "flagged_steps": int(np.sum(sf)), "false_alarm_steps": int(np.sum(sf & (t < fault.t0_s)))}
    return {
        "fault": fault.label, "kind": fault.kind,
        "coil_min_C": float(np.min(ts["T_evap_C"])), "coil_froze": bool(np.min(ts["T_evap_C"]) < 0.0),
        "bound_violations": int(np.sum(viol)),
        "fault_steps": int(np.sum((t >= fault.t0_s) & (t < end))),
        "fallback_steps": count,
        "recovery_steps": rec, "recovered": recovered,
        "E_tot_kJ": e, "E_tot_ref_kJ": e0, "dE_tot_pct": 100.0 * (e - e0) / e0,
        "T_cab_rms_dev_K": float(np.sqrt(np.mean(dev ** 2))), "T_cab_max_dev_K": float(np.max(np.abs(dev))),
        "T_cab_final_delta_K": float(dev[-1]),
        **detect,
    }
