"""The problem description validates itself and names the bad field."""

import dataclasses

import pytest

from pcs.design.presets import PAPER_GAMMA, load_preset
from pcs.design.problem import MpcProblem
from pcs.errors import ProblemError


def test_paper_defaults():
    p = MpcProblem()
    c = p.calibration()
    assert p.N == 10 and p.Ts_s == 3.0 and p.gamma == PAPER_GAMMA
    assert (c["T_evap_min_C"], c["W_bl_min_kgps"], c["W_bl_max_kgps"], c["dW_bl_max_kgps"], c["T_targ_min_C"],
            c["T_targ_max_C"]) == (0.0, 0.05, 0.15, 0.05, 2.0, 10.0)
    assert c["alpha_W_kW2"] == 1e5 and c["c_p_J_kgK"] == 1008.0
    assert p.nv == 20
    assert p.param_offsets["P_targ_W"][1] == 11


@pytest.mark.parametrize(
    "kwargs, field",
    [
        ({"calib": {"W_bl_min_kgps": 0.2}}, "W_bl_min_kgps"),
        ({"calib": {"T_targ_min_C": 12.0}}, "T_targ_min_C"),
        ({"calib": {"dW_bl_max_kgps": 0.0}}, "dW_bl_max_kgps"),
        ({"calib": {"c_p_J_kgK": -1.0}}, "c_p_J_kgK"),
        ({"calib": {"alpha_W_kW2": 0.0}}, "alpha_W_kW2"),
        ({"calib": {"rho_dW_W": -1.0}}, "rho_dW_W"),
        ({"N": 0}, "N"),
        ({"calib": {"gamma": (1.0, 2.0)}}, "gamma"),
        ({"calib": {"gamma": (float("nan"),) * 7}}, "gamma"),
    ],
)
def test_inconsistent_problem_names_the_field(kwargs, field):
    with pytest.raises(ProblemError, match=field.replace(".", r"\.")):
        MpcProblem(**kwargs)


def test_unknown_preset():
    with pytest.raises(ProblemError, match="unknown gamma preset 'nope'"):
        load_preset("nope")


def test_digest_changes_with_the_problem():
    a = MpcProblem()
    b = dataclasses.replace(a, calib={"rho_dW_W": 0.0})
    assert a.digest() != b.digest() and a.digest() == MpcProblem().digest()
