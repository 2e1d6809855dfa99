"""hil/estimator.py: the cabin observer (the comfort state of the economic controller)."""

import math

import numpy as np
import pytest

from pcs.design.cabin import load_cabin
from pcs.hil.estimator import CabinObserver


@pytest.fixture(scope="module")
def sc03():
    from pcs.plant.benchmark import BenchmarkController
    from pcs.plant.cycles import load_cycle
    from pcs.plant.identify import cabin_samples
    from pcs.plant.run import run_cycle

    return cabin_samples(run_cycle(BenchmarkController(), load_cycle("sc03")))   # 35 degC, 850 W/m2, 1 occupant


def _run(obs, s, skip=None):
    est, pred = [], []
    for k in range(len(s["T_cab_C"])):
        prev = (s["DACP_W"][k - 1], s["T_amb_C"][k - 1]) if k else (0.0, s["T_amb_C"][0])
        T = s["T_cab_C"][k] if skip is None or k not in skip else math.nan
        est.append(obs.update(T, prev[0], prev[1], 850.0, 1))
        pred.append(obs.predict(s["DACP_W"][k], s["T_amb_C"][k], 850.0, 1)[0])
    return np.array(est), np.array(pred)


def test_the_filter_is_stable():
    obs = CabinObserver(load_cabin())
    closed = (np.eye(3) - np.outer(obs.K, obs.C)) @ obs.A
    assert max(abs(np.linalg.eigvals(closed))) < 1.0


def test_it_finds_the_unmeasured_interior_and_predicts_the_cabin(sc03):
    """Interior guessed 5 K low: measured 0.66 K worst error after 300 s, one-step T_cab RMS 0.0014 K."""
    obs = CabinObserver(load_cabin())
    obs.reset(sc03["T_cab_C"][0], sc03["T_cab_C"][0] - 5.0)
    est, pred = _run(obs, sc03)
    after = slice(100, None)                                  # 300 s
    assert np.max(np.abs(est[after, 1] - sc03["T_int_C"][after])) < 1.5
    rms = np.sqrt(np.mean((pred[after] - sc03["T_cab_next_C"][after]) ** 2))
    m = load_cabin()                                          # without the observer: interior taken = cabin
    naive = m.step(sc03["T_cab_C"], sc03["T_cab_C"], sc03["DACP_W"], sc03["T_amb_C"], 850.0, 1)[0]
    rms_naive = np.sqrt(np.mean((naive[after] - sc03["T_cab_next_C"][after]) ** 2))
    assert rms < 0.02 and rms < 0.1 * rms_naive               # measured 0.0014 K vs 0.18 K


def test_a_missing_measurement_is_skipped_not_fatal(sc03):
    obs = CabinObserver(load_cabin())
    est, pred = _run(obs, sc03, skip=set(range(50, 60)))
    assert np.all(np.isfinite(est)) and np.all(np.isfinite(pred))
    assert abs(est[59, 0] - sc03["T_cab_C"][59]) < 0.5          # 30 s on the model alone
