"""The problem description validates itself and names the bad field."""

import dataclasses

import pytest

from pcs.design.problem import Bounds, MpcProblem, Weights
from pcs.design.presets import PAPER_GAMMA, load_preset
from pcs.errors import ProblemError


def test_paper_defaults():
    p = MpcProblem()
    assert p.N == 10 and p.Ts == 3.0 and p.gamma == PAPER_GAMMA
    assert p.bounds == Bounds(0.0, 0.05, 0.15, 0.05, 2.0, 10.0)
    assert p.weights.alpha == 1e5 and p.c_p == 1008.0
    assert p.nv == 20
    assert p.param_offsets["P_targ"][1] == 11


@pytest.mark.parametrize(
    "kwargs, field",
    [
        ({"bounds": Bounds(W_bl_min=0.2)}, "bounds.W_bl_min"),
        ({"bounds": Bounds(T_targ_min=12.0)}, "bounds.T_targ_min"),
        ({"bounds": Bounds(dW_bl_max=0.0)}, "bounds.dW_bl_max"),
        ({"c_p": -1.0}, "c_p"),
        ({"weights": Weights(alpha=0.0)}, "weights.alpha"),
        ({"weights": Weights(rho_dW=-1.0)}, "weights.rho_dW"),
        ({"N": 0}, "N"),
        ({"gamma": (1.0, 2.0)}, "gamma"),
        ({"gamma": (float("nan"),) * 7}, "gamma"),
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
    b = dataclasses.replace(a, weights=Weights(rho_dW=0.0))
    assert a.digest() != b.digest() and a.digest() == MpcProblem().digest()
