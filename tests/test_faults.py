"""Fault injection in the HIL loop (``pcs simulate --faults``): every fault of the
standard campaign on SC03 -- no coil freeze, every bound held, recovery -- and the
report of energy and comfort against the fault-free run."""

import json

import pytest

from pcs.cli import main
from pcs.errors import PcsError
from pcs.hil.faults import FAULT_KINDS, SENSOR_FAULT_KINDS, STANDARD_CAMPAIGN, parse_faults
from pcs.hil.loop import HilConfig, run_faults
from pcs.plant.cycles import load_cycle

DURATION = 360.0  # every fault of the campaign (starting at 120 s, <= 180 s long) ends before


@pytest.fixture(scope="module")
def campaign(built_lib):
    faults = parse_faults("all")
    r = run_faults(load_cycle("sc03"), faults, HilConfig(backend="sqp", duration_s=DURATION))
    return {o["kind"]: o for o in r["outcomes"]}


def test_standard_campaign_covers_every_fault_kind():
    assert {f.kind for f in parse_faults("all")} == set(FAULT_KINDS)
    assert len(parse_faults(STANDARD_CAMPAIGN)) == 12


@pytest.mark.parametrize("kind", sorted(FAULT_KINDS))
def test_fault_no_freeze_bounds_held_and_recovery(campaign, kind):
    o = campaign[kind]
    assert o["fault_steps"] > 0
    assert not o["coil_froze"] and o["coil_min_C"] >= 0.0
    assert o["bound_violations"] == 0
    assert o["recovered"] is True and o["recovery_steps"] <= 3
    for key in ("dE_tot_pct", "T_cab_rms_dev_K", "T_cab_max_dev_K", "E_tot_ref_kJ"):
        assert key in o
    assert abs(o["dE_tot_pct"]) < 10.0 and o["T_cab_max_dev_K"] < 1.0


def test_fallback_chain_in_the_loop(campaign):
    # 10 forced failures: N_p - 1 shifted plans, then the safe rule; then fresh solutions again
    assert campaign["solver-fail"]["fallback_steps"] == {"plan": 9, "safe_rule": 1, "hold": 0}
    # 60 s without preview: 9 plans, then the safe rule for the rest of the outage
    assert campaign["preview-lost"]["fallback_steps"] == {"plan": 9, "safe_rule": 11, "hold": 0}
    for kind in ("tevap-nan", "tcab-nan"):
        fb = campaign[kind]["fallback_steps"]
        assert fb["plan"] + fb["safe_rule"] == 10 and fb["hold"] == 0
    # a T_evap sensor stuck while the loop is at rest is not detected (nothing predicts a move) and costs
    # nothing: the optimiser keeps solving; the detected sensor faults hand over to the safe rule
    assert campaign["tevap-stuck"]["fallback_steps"] == {"plan": 0, "safe_rule": 0, "hold": 0}
    for kind in ("spikes", "tcab-bias", "tevap-bias", "wbl-stuck", "wbl-bias", "wbl-spikes"):
        fb = campaign[kind]["fallback_steps"]
        assert fb["plan"] == 0 and fb["safe_rule"] == campaign[kind]["flagged_steps"] > 0, kind


#: Sensor faults the plausibility monitor cannot see on SC03 (docs/reliability.md "Sensor plausibility"):
#: a T_evap reading frozen while the loop is at rest (the model expects no move), and a frozen T_cab in the
#: paper's mode (the cabin is not predicted there).
UNSEEN = ("tevap-stuck", "tcab-stuck")


@pytest.mark.parametrize("kind", SENSOR_FAULT_KINDS)
def test_sensor_faults_detected_without_false_alarms(campaign, kind):
    o = campaign[kind]
    assert o["false_alarm_steps"] == 0
    if kind in UNSEEN:
        assert o["detected"] is False and o["T_cab_max_dev_K"] < 0.2
    else:
        assert o["detected"] is True and o["detect_s"] <= 45.0, (o["detect_s"], o["flagged_steps"])


def test_no_flag_on_fault_free_runs(campaign, built_lib):
    r = run_faults(load_cycle("sc03"), parse_faults("solver-fail@120=1"), HilConfig(backend="sqp", duration_s=DURATION))
    assert not r["reference"]["ctrl"]["sensor_fault"].any()


@pytest.mark.parametrize("spec,match", [
    ("", "empty list"), ("bogus@10", "unknown kind 'bogus'"), ("tevap-nan", "expected KIND@T0"),
    ("tevap-nan@x", "T0 is not a number"), ("tevap-nan@-5", "T0 must be >= 0"),
    ("tevap-nan@10+0", "DURATION must be > 0"), ("tevap-nan@10+nan", "DURATION must be finite"),
    ("tevap-nan@10=3", "takes no VALUE"), ("solver-fail@10=2.5", "must be a whole number"),
    ("spikes@10+30=-1", "VALUE must be > 0"),
])
def test_malformed_fault_spec_names_the_item_and_field(spec, match):
    with pytest.raises(PcsError, match=match):
        parse_faults(spec)


def test_simulate_faults_option_writes_the_report(tmp_path, capsys, built_lib):
    out = tmp_path / "sim"
    rc = main(["simulate", "--duration", "150", "--controllers", "pcs-const", "--quiet", "--out", str(out),
               "--faults", "solver-fail@60=10,tcab-nan@60+30"])
    assert rc == 0
    data = json.loads((out / "faults.json").read_text())
    assert [o["fault"] for o in data["outcomes"]] == ["solver-fail@60=10", "tcab-nan@60+30"]
    report = (out / "report.md").read_text()
    assert "## Fault injection" in report and "`solver-fail@60=10`" in report
    assert "fault solver-fail@60=10" in capsys.readouterr().out


def test_simulate_rejects_a_bad_fault_spec_before_running(tmp_path, capsys):
    out = tmp_path / "sim"
    assert main(["simulate", "--quiet", "--out", str(out), "--faults", "tevap-nan@abc"]) == 2
    assert "--faults: item 'tevap-nan@abc': T0 is not a number" in capsys.readouterr().err
    assert not out.exists()
