"""The command line's messages (pcs.log): logging levels from -q/-v on every subcommand, messages on the
current stderr only inside a command, paths shown relative; help lists read from the registries."""

import logging
import os

import pytest

from pcs import log
from pcs.cli import build_parser, main


def test_levels_and_prefix(capsys):
    lg = log.get("demo")
    with log.command("demo"):
        lg.debug("hidden detail")
        lg.info("doing a thing")
        lg.warning("odd input")
    err = capsys.readouterr().err
    assert "pcs demo: doing a thing" in err and "pcs demo: warning: odd input" in err and "hidden" not in err
    with log.command("demo", quiet=True):
        lg.info("doing a thing")
        lg.warning("odd input")
    err = capsys.readouterr().err
    assert "doing" not in err and "warning: odd input" in err
    with log.command("demo", verbose=True):
        lg.debug("detail")
    assert "pcs demo: detail" in capsys.readouterr().err
    assert log.level_for(verbose=True, quiet=True) == logging.WARNING  # quiet wins


def test_library_is_silent_outside_a_command(capsys):
    with log.command("demo"):
        pass
    log.get("demo").info("from a library call")
    log.get("demo").warning("from a library call")
    assert capsys.readouterr().err == ""


def test_every_subcommand_takes_verbose_and_quiet():
    for name, p in build_parser().pcs_subparsers.items():
        opts = {o for a in p._actions for o in a.option_strings}
        assert {"-v", "--verbose", "-q", "--quiet"} <= opts, name


def test_verbose_shows_the_effective_arguments_and_quiet_hides_info(tmp_path, capsys):
    cases = tmp_path / "c.jsonl"
    cases.write_text("{not json\n")
    assert main(["mpc-solve", "-v", "--cases", str(cases)]) == 1
    err = capsys.readouterr().err
    assert "pcs mpc-solve: arguments: backend=sqp" in err and "warning: 1 malformed line(s)" in err
    assert main(["mpc-solve", "-q", "--cases", str(cases)]) == 1
    err = capsys.readouterr().err
    assert "arguments:" not in err and "warning: 1 malformed line(s)" in err


def test_shown_is_relative(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert log.shown(tmp_path / "out" / "summary.json") == os.path.join("out", "summary.json")
    assert not os.path.isabs(log.shown("/"))


@pytest.mark.parametrize("command, flag, registry", [
    ("simulate", "--controllers", "pcs.hil.loop:CONTROLLERS"),
    ("simulate", "--backend", "pcs.bindings.controller:BACKENDS"),
    ("mpc-solve", "--backend", "pcs.bindings.controller:BACKENDS"),
    ("simple-loop", "--backend", "pcs.bindings.controller:BACKENDS"),
    ("bench", "--backends", "pcs.bindings.controller:BACKENDS"),
    ("simulate", "--refrigerant", "pcs.plant.params:REFRIGERANTS"),
    ("plant-run", "--refrigerant", "pcs.plant.params:REFRIGERANTS"),
    ("simulate", "--cycle", "pcs.plant.cycles:bundled_cycles"),
    ("plant-run", "--cycle", "pcs.plant.cycles:bundled_cycles"),
    ("cop-study", "--cycle", "pcs.plant.cycles:bundled_cycles"),
    ("eco-levers", "--cycles", "pcs.plant.cycles:bundled_cycles"),
    ("simulate", "--faults", "pcs.hil.faults:FAULT_KINDS"),
    ("simulate", "--preset", "pcs.design.presets:preset_names"),
    ("bench", "--preset", "pcs.design.presets:preset_names"),
])
def test_help_lists_come_from_the_registries(command, flag, registry):
    import importlib

    mod, name = registry.split(":")
    items = getattr(importlib.import_module(mod), name)
    items = items() if callable(items) else items
    p = build_parser().pcs_subparsers[command]
    action = next(a for a in p._actions if flag in a.option_strings)
    for item in items:
        assert item in action.help, (command, flag, item)
