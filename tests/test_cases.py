"""``pcs mpc-solve``: JSONL in, one JSON line out per case; bad lines named."""

import json

import pytest

from pcs.eval.cases import parse_case
from pcs.cli import main

GOOD = {"T_evap_C": 5.0, "W_bl_kgps": 0.1, "T_cab_C": 30.0, "T_amb_C": 35.0, "COP": 2.0,
        "P_targ_W": [2000.0] * 11, "beta": [1.0] * 11, "T_evap_max_C": [10.0] * 11}


@pytest.mark.parametrize(
    "obj, message",
    [
        ("{not json", "not valid JSON"),
        ("[1, 2]", "expected a JSON object"),
        (dict(GOOD, COP="two"), "field 'COP': expected a number"),
        ({k: v for k, v in GOOD.items() if k != "T_cab_C"}, "missing field 'T_cab_C'"),
        (dict(GOOD, beta=[1.0] * 10), "field 'beta': expected 11 values"),
        (dict(GOOD, P_targ_W=[1, "x"] + [0] * 9), "field 'P_targ_W': expected a list of numbers"),
        (dict(GOOD, gamma=[1, 2, 3]), "field 'gamma'"),
        (dict(GOOD, Tcab=3), "unknown field 'Tcab'"),
        ('{"T_evap_C": 1' + "0" * 400 + "}", "field 'T_evap_C': expected a number"),
    ],
)
def test_parse_errors_name_the_field(obj, message):
    text = obj if isinstance(obj, str) else json.dumps(obj)
    with pytest.raises(ValueError, match=message):
        parse_case(text, 10)


@pytest.mark.parametrize("backend", ["ipopt", "casadi"])
def test_mpc_solve_keeps_going_after_a_bad_line(built_lib, tmp_path, capsys, backend):
    path = tmp_path / "cases.jsonl"
    rows = [json.dumps(GOOD), "{broken", "", json.dumps(dict(GOOD, gamma=[-0.084, -0.487, -1.121, -1.73, 0.729, 0.69, -11.457]))]
    path.write_text("\n".join(rows) + "\n")
    rc = main(["mpc-solve", "--backend", backend, "--cases", str(path)])
    out = [json.loads(line) for line in capsys.readouterr().out.splitlines()]
    assert rc == 1
    assert [o["line"] for o in out] == [1, 2, 4]
    assert f"{path}:2: not valid JSON" in out[1]["error"]
    for o in (out[0], out[2]):
        assert o["status"] == 0 and len(o["dW_plan_kgps"]) == 10 and len(o["T_evap_targ_plan_C"]) == 10
        assert set(o) >= {"dW_bl_kgps", "T_evap_targ_C", "cost_W", "iterations", "solve_time_s"}
    assert out[0]["cost_W"] == pytest.approx(out[2]["cost_W"], rel=1e-9)


def test_missing_cases_file(tmp_path, capsys):
    assert main(["mpc-solve", "--cases", str(tmp_path / "none.jsonl")]) == 2
    assert "none.jsonl: cannot read cases file" in capsys.readouterr().err
