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


def test_every_bad_line_is_one_located_error_and_the_rest_is_solved(built_lib, tmp_path, capsys):
    """Issue 14, item 4: bad bytes, deep nesting, a gamma the rules reject, huge values, a BOM and line
    separators other than \\n, each on its own line of one file; every good line is still solved."""
    good = json.dumps(GOOD).encode()
    cases = [  # (bytes of the line, None for a solved line or the error's words)
        (b"\xef\xbb\xbf" + good, None),                                   # a BOM on line 1 is accepted
        (json.dumps(dict(GOOD, gamma=[2000.0] * 7)).encode(), "magnitude <= 1000"),
        (b"[" * 1000 + b"]" * 1000, "nested too deep"),
        (good[:-1] + b', "x\xff": 1}', "not UTF-8"),
        (json.dumps(dict(GOOD, COP="x" * 100000)).encode(), "field 'COP': expected a number"),
        (good.replace(b'"T_cab_C": 30.0', b'"T_cab_C": 30.0, "note": "a\xe2\x80\xa8b"'), "unknown field 'note'"),
        (good.replace(b", ", b",\x0c "), "not valid JSON"),              # a form feed: still one line
        (good, None),
        (json.dumps(dict(GOOD, T_cab_C=1e300)).encode(), None),           # solved: BAD_MEASUREMENT, a fallback
    ]
    path = tmp_path / "cases.jsonl"
    path.write_bytes(b"\n".join(c for c, _ in cases) + b"\n")
    rc = main(["mpc-solve", "--backend", "sqp", "--cases", str(path)])
    rows = [json.loads(x) for x in capsys.readouterr().out.splitlines()]
    assert rc == 1 and [r["line"] for r in rows] == list(range(1, len(cases) + 1))  # U+2028, \f: no new lines
    for row, (_, err) in zip(rows, cases):
        if err is None:
            assert "error" not in row and row["status_name"] in ("OK", "ACCEPTABLE", "BAD_MEASUREMENT")
            assert row["fallback_name"] in ("NONE", "PLAN", "SAFE_RULE")
        else:
            assert err in row["error"] and f"cases.jsonl:{row['line']}" in row["error"], row
            assert len(row["error"]) <= 200
    assert rows[-1]["status_name"] == "BAD_MEASUREMENT"


def test_mpc_solve_reads_standard_input(built_lib, monkeypatch, capsys):
    import io
    import sys

    monkeypatch.setattr(sys, "stdin", io.TextIOWrapper(io.BytesIO((json.dumps(GOOD) + "\n").encode())))
    assert main(["mpc-solve", "--backend", "sqp", "--cases", "-"]) == 0
    row = json.loads(capsys.readouterr().out)
    assert row["line"] == 1 and row["status_name"] == "OK" and row["fallback"] == 0


def test_the_shipped_example_cases_file(built_lib, capsys):
    """examples/cases.jsonl (the README's mpc-solve example): three cases solved, one bad line named."""
    from pcs.paths import project_root

    path = project_root() / "examples" / "cases.jsonl"
    assert main(["mpc-solve", "--backend", "sqp", "--cases", str(path)]) == 1
    rows = [json.loads(x) for x in capsys.readouterr().out.splitlines()]
    assert [r.get("status_name") for r in rows[:3]] == ["OK", "OK", "OK"]
    assert rows[3]["line"] == 4 and "field 'COP': expected a number" in rows[3]["error"]
