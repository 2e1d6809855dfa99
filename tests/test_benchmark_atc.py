"""The benchmark ATC over SC03 lands within +-25 % of the paper's Table I benchmark row."""

import numpy as np
import pytest

from pcs.plant.benchmark import BenchmarkController
from pcs.plant.cycles import load_cycle
from pcs.plant.run import run_cycle

#: Paper, Table I, benchmark row (kJ).
PAPER = {"E_DACE_kJ": 1378.4, "E_comp_kJ": 689.4, "E_EDF_kJ": 103.2}


@pytest.fixture(scope="module")
def bench():
    return run_cycle(BenchmarkController(), load_cycle("sc03"))


@pytest.mark.parametrize("key", sorted(PAPER))
def test_energy_within_25pct_of_paper(bench, key):
    got = bench["totals"][key]
    assert abs(got / PAPER[key] - 1.0) <= 0.25, (key, got)


def test_blower_schedule_steps_down_and_cabin_pulls_down(bench):
    ts = bench["ts"]
    w = ts["W_bl_kgps"]
    assert w[300:600].max() == pytest.approx(0.15, abs=0.005)  # pull-down on high
    assert w[-1] < 0.12  # stepped down near the end
    assert np.all(np.diff(ts["W_bl_cmd_kgps"][100:]) <= 1e-12) or np.count_nonzero(np.diff(ts["W_bl_cmd_kgps"])) < 12
    assert ts["T_cab_C"][-1] < ts["T_cab_C"][0] - 10.0
    # fixed low evaporator target, tracked after the pull-down
    assert np.all(ts["T_evap_targ_C"] == 3.0)
    assert abs(np.mean(ts["T_evap_C"][-1500:]) - 3.0) < 0.3
