"""The helper process of pcs.isolate (issue 14, item 5): its results are the caller's own, its errors come
back as raised, it survives being killed, it needs no main guard, writes nothing to stdout, and keeps
pythermalcomfort out of the caller's process."""

import os
import subprocess
import sys

import numpy as np
import pytest

from pcs import isolate
from pcs.errors import PcsError
from pcs.hil import comfort as C


def _ts(n=400):
    rng = np.random.default_rng(5)
    return {"t_s": np.arange(n) * 0.1, "T_cab_C": 22.0 + 10.0 * rng.random(n), "T_int_C": 25.0 + 10.0 * rng.random(n),
            "RH_cab": 0.2 + 0.5 * rng.random(n), "T_amb_C": np.full(n, 35.0), "speed_kmh": 50.0 * rng.random(n)}


def test_comfort_in_the_helper_equals_comfort_here():
    ts = _ts()
    there = C.comfort_series(ts, {"solar_Wm2": 850.0})
    here = C._comfort_series_here({k: np.array(ts[k][::10]) for k in C._SERIES_INPUTS}, 850.0, C.DEFAULT_COMFORT,
                                  C._BLOCK)
    assert set(there) == set(here)
    for key in here:
        np.testing.assert_array_equal(there[key], here[key], err_msg=key)
    s = C.set_sensitivities(np.array([26.0, 30.0]), np.array([30.0, 35.0]), np.array([0.008, 0.012]), 400.0)
    h = C._set_sensitivities_here(np.array([26.0, 30.0]), np.array([30.0, 35.0]), np.array([0.008, 0.012]), 400.0,
                                  C.DEFAULT_COMFORT, 0.1, 1e-4)
    for a, b in zip(s, h):
        np.testing.assert_array_equal(a, b)


def test_an_error_in_the_helper_is_raised_here_and_a_dead_helper_is_replaced():
    with pytest.raises(ValueError, match="could not convert"):
        isolate.call(float, "not a number")
    with pytest.raises(PcsError, match="died"):
        isolate.call(os._exit, 3)
    assert isolate.call(divmod, 7, 2) == (3, 1)  # a new helper


_SCRIPT = """
import sys
import numpy as np
from pcs import isolate
from pcs.hil.comfort import comfort_series
isolate.call(print, "from the helper")
n = 50
ts = {"t_s": np.arange(n) * 0.1, "T_cab_C": np.full(n, 25.0), "T_int_C": np.full(n, 25.0), "RH_cab": np.full(n, 0.5),
      "T_amb_C": np.full(n, 30.0), "speed_kmh": np.zeros(n)}
s = comfort_series(ts, {"solar_Wm2": 0.0})
sys.stderr.write(f"SET {s['SET_C'][0]:.2f} here {'pythermalcomfort' in sys.modules} {'numba' in sys.modules}\\n")
"""


def test_a_script_without_a_main_guard_uses_the_helper_and_stdout_stays_clean(tmp_path):
    script = tmp_path / "no_guard.py"
    script.write_text(_SCRIPT)
    r = subprocess.run([sys.executable, str(script)], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr[-2000:]
    assert r.stdout == ""
    assert "here False False" in r.stderr and "SET " in r.stderr, r.stderr[-2000:]


def test_pcs_isolate_0_runs_in_the_callers_process(tmp_path):
    script = tmp_path / "inproc.py"
    script.write_text(_SCRIPT.replace('isolate.call(print, "from the helper")\n', ""))
    r = subprocess.run([sys.executable, str(script)], capture_output=True, text=True, timeout=300,
                       env=dict(os.environ, PCS_ISOLATE="0"))
    assert r.returncode == 0, r.stderr[-2000:]
    assert "here True True" in r.stderr, r.stderr[-2000:]


def test_the_helper_survives_what_a_caller_can_throw_at_it():
    """Review of issue 14 item 5: an exception that does not rebuild from pickle comes back as a PcsError
    with its text, Ctrl-C meant for the terminal's process group leaves the helper running, an argument
    that does not pickle is refused here, and none of them costs the helper (the same process after)."""
    import signal

    from pcs.plant.cycles import load_cycle

    assert isolate.call(divmod, 9, 4) == (2, 1)
    pid = isolate._STATE["proc"].pid
    with pytest.raises(PcsError, match="nonexistent"):
        isolate.call(load_cycle, "/nonexistent/cycle.csv")
    os.kill(pid, signal.SIGINT)
    with pytest.raises(Exception):
        isolate.call(divmod, lambda: 0, 1)
    assert isolate.call(divmod, 9, 4) == (2, 1)
    assert isolate._STATE["proc"].pid == pid and isolate._STATE["proc"].poll() is None


def test_a_forked_child_gets_its_own_helper():
    assert isolate.call(divmod, 5, 2) == (2, 1)
    parent_helper = isolate._STATE["proc"].pid
    r, w = os.pipe()
    pid = os.fork()
    if pid == 0:  # the child: its own helper, not the parent's
        try:
            ok = isolate.call(divmod, 7, 2) == (3, 1) and isolate._STATE["proc"].pid != parent_helper
            isolate.shutdown()
            os.write(w, b"1" if ok else b"0")
        finally:
            os._exit(0)
    os.close(w)
    assert os.read(r, 1) == b"1"
    os.waitpid(pid, 0)
    os.close(r)
    assert isolate.call(divmod, 5, 2) == (2, 1) and isolate._STATE["proc"].pid == parent_helper
