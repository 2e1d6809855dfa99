"""Property-based tests (hypothesis) of the controller contract through the cffi class.

Over the whole input space -- any float (NaN, +-Inf, huge, denormal, -0),
non-numbers, previews of any length, any sequence of such calls, any
calibration -- for the compiled backends (``ipopt``, ``sqp`` in double and
``sqp-float`` in single precision) and the Python reference:

* ``step`` returns a documented status and fallback code, and a command
  that is finite and inside every actuator and rate bound, with the
  evaporator target above 0 degC (freeze protection);
* after any sequence of bad calls, valid calls solve normally again;
* ``init`` either rejects a calibration (``ValueError``) or accepts one
  whose bounds are consistent and whose target floor is above 0 degC.

The examples are derandomised (reproducible in CI); no test is timed.
"""

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from pcs.bindings import Controller
from pcs.bindings.controller import held_value, real_type
from pcs.design.status import FALLBACK_BY_NAME, FALLBACKS, STATUSES

BACKENDS = ("ipopt", "sqp", "sqp-float", "casadi")
N = 10
MEAS = {"T_evap_C": 5.0, "W_bl_kgps": 0.1, "T_cab_C": 30.0, "T_amb_C": 35.0, "COP": 2.0}
PREVIEW = {"P_targ_W": [2000.0] * (N + 1), "beta": [1.0] * (N + 1), "T_evap_max_C": [10.0] * (N + 1)}
RANGES = {"T_evap_C": (-30.0, 60.0), "W_bl_kgps": (0.0, 0.5), "T_cab_C": (-40.0, 85.0), "T_amb_C": (-40.0, 60.0),
          "COP": (0.2, 20.0), "P_targ_W": (-2000.0, 20000.0), "beta": (0.0, 5.0), "T_evap_max_C": (-30.0, 60.0)}
NOMINAL = {"T_evap_C": (-1.0, 20.0), "W_bl_kgps": (0.03, 0.2), "T_cab_C": (15.0, 50.0), "T_amb_C": (-5.0, 45.0),
           "COP": (0.5, 8.0), "P_targ_W": (0.0, 3500.0), "beta": (0.8, 1.2), "T_evap_max_C": (3.0, 12.0)}

PROFILE = settings(max_examples=150, deadline=None, derandomize=True, database=None,
                   suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])


def any_value(name):
    """Values for one field: nominal, anywhere in the accepted range, just outside, or any float at all."""
    lo, hi = RANGES[name]
    nlo, nhi = NOMINAL[name]
    return st.one_of(
        st.floats(nlo, nhi),
        st.floats(lo, hi),
        st.floats(allow_nan=True, allow_infinity=True, allow_subnormal=True),
        st.sampled_from([math.nan, math.inf, -math.inf, 1e308, -1e308, 5e-324, -0.0,
                         lo - 1e-9, hi + 1e-9, lo, hi]),
    )


def any_preview_field(name):
    return st.one_of(
        st.lists(st.floats(*NOMINAL[name]), min_size=N + 1, max_size=N + 1),
        st.lists(any_value(name), min_size=N + 1, max_size=N + 1),
        st.lists(any_value(name), min_size=0, max_size=2 * N + 3),  # wrong lengths too
        st.sampled_from([None, "x", [[1.0, 2.0]] * (N + 1)]),
    )


measurements = st.fixed_dictionaries({k: any_value(k) for k in MEAS})
previews = st.fixed_dictionaries({k: any_preview_field(k) for k in PREVIEW})
# a step: an input pair, sometimes a forced optimiser failure first, sometimes a reset
steps = st.tuples(measurements, previews, st.integers(0, 12), st.booleans())


def check_contract(res, calib, w_meas, real="double"):
    """The contract, against the calibration as the library holds it (Controller.calib), in the
    library's precision: the float build's sums carry float rounding (1e-6 of a kg/s)."""
    tol = 1e-9 if real == "double" else 1e-6
    codes = {c for c, _, _ in STATUSES}
    assert res.status in codes
    assert res.fallback in {c for c, _, _ in FALLBACKS}
    assert (res.status <= 1) == (res.fallback == FALLBACK_BY_NAME["NONE"])
    assert math.isfinite(res.dW_bl_kgps) and math.isfinite(res.T_evap_targ_C)
    assert abs(res.dW_bl_kgps) <= calib["dW_bl_max_kgps"] + 1e-12
    assert calib["T_targ_min_C"] - 1e-12 <= res.T_evap_targ_C <= calib["T_targ_max_C"] + 1e-12
    assert res.T_evap_targ_C > 0.0  # freeze protection
    assert np.all(np.isfinite(res.dW_plan_kgps)) and np.all(np.isfinite(res.T_evap_targ_plan_C))
    assert np.all(np.abs(res.dW_plan_kgps) <= calib["dW_bl_max_kgps"] + 1e-12)
    assert np.all((res.T_evap_targ_plan_C >= calib["T_targ_min_C"] - 1e-12)
                  & (res.T_evap_targ_plan_C <= calib["T_targ_max_C"] + 1e-12))
    w = held_value(w_meas, real) if isinstance(w_meas, float) else math.nan
    if math.isfinite(w) and 0.0 <= w <= 0.5:
        lo, hi, d = calib["W_bl_min_kgps"], calib["W_bl_max_kgps"], calib["dW_bl_max_kgps"]
        if lo - d <= w <= hi + d:
            assert lo - tol <= w + res.dW_bl_kgps <= hi + tol
        else:
            assert (w < lo and res.dW_bl_kgps > 0) or (w > hi and res.dW_bl_kgps < 0)
    else:
        assert res.dW_bl_kgps == 0.0


@pytest.fixture(scope="module", params=BACKENDS)
def ctl(request, built_lib, problem):
    with Controller(request.param, problem) as c:
        yield c


def _step(ctl, m, pv, fail, reset):
    if reset:
        ctl.reset()
    if fail:
        ctl.inject_solver_failure(fail)
    res = ctl.step(m, pv)
    check_contract(res, ctl.calib, m["W_bl_kgps"], real_type(ctl.backend))
    return res




@PROFILE
@given(seq=st.lists(steps, min_size=1, max_size=6))
def test_any_sequence_of_inputs_keeps_the_contract_and_recovers(ctl, seq):
    for m, pv, fail, reset in seq:
        _step(ctl, m, pv, fail if fail < 4 else 0, reset)
    ctl.inject_solver_failure(0)
    # the workspace is never poisoned: valid calls solve normally again
    statuses = [_step(ctl, MEAS, PREVIEW, 0, False).status for _ in range(3)]
    assert statuses[-1] <= 1, statuses


@PROFILE
@given(m=measurements, pv=previews)
def test_single_cold_step_keeps_the_contract(ctl, m, pv):
    res = _step(ctl, m, pv, 0, True)
    r = real_type(ctl.backend)  # the range check runs in the library's precision
    nominal = all(isinstance(m[k], float)
                  and held_value(RANGES[k][0], r) <= held_value(m[k], r) <= held_value(RANGES[k][1], r) for k in m)
    if not nominal:
        assert res.status == 4  # BAD_MEASUREMENT


calibrations = st.fixed_dictionaries({}, optional={
    "T_targ_min_C": any_value("T_evap_C"), "T_targ_max_C": any_value("T_evap_C"),
    "W_bl_min_kgps": any_value("W_bl_kgps"), "W_bl_max_kgps": any_value("W_bl_kgps"), "dW_bl_max_kgps": any_value("W_bl_kgps"),
    "c_p_J_kgK": st.one_of(st.floats(-2000.0, 2000.0), st.floats()), "alpha_W_kW2": st.floats(),
    "T_evap_min_C": any_value("T_evap_C"), "sqp_iter": st.one_of(st.integers(-2, 25).map(float), st.floats()),
})


@settings(max_examples=60, deadline=None, derandomize=True, database=None)
@given(over=calibrations, m=measurements, pv=previews)
@pytest.mark.parametrize("backend", ["ipopt", "sqp", "sqp-float"])
def test_init_rejects_or_accepts_a_consistent_calibration(built_lib, problem, backend, over, m, pv):
    try:
        c = Controller(backend, problem, over)
    except ValueError as exc:
        assert "calibration field" in str(exc) or "calibration inconsistent" in str(exc)
        return
    with c:
        cal = c.calib
        assert 0.0 < cal["T_targ_min_C"] < cal["T_targ_max_C"]
        assert 0.0 <= cal["W_bl_min_kgps"] <= cal["W_bl_max_kgps"] and cal["dW_bl_max_kgps"] > 0.0 and cal["c_p_J_kgK"] > 0.0
        for _ in range(2):
            check_contract(c.step(m, pv), cal, m["W_bl_kgps"], real_type(backend))
        check_contract(c.step(MEAS, PREVIEW), cal, MEAS["W_bl_kgps"], real_type(backend))
