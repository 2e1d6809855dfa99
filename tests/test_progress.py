"""The shared progress display (pcs.progress): bars only inside a command's reporting scope, on a
terminal, and not with --quiet; run_cycle reports its plant steps through it."""

import io

from pcs.progress import bar, reporting


class Tty(io.StringIO):
    def isatty(self):
        return True


def test_bars_only_in_a_scope_on_a_terminal_and_not_quiet():
    s = Tty()
    with bar("outside", 10) as b:  # library call: silent
        b.update(10)
    with reporting("demo", stream=s):
        with bar("inside", 10) as b:
            b.update(10)
    assert "pcs demo: inside" in s.getvalue() and "10/10" in s.getvalue() and "outside" not in s.getvalue()
    q = Tty()
    with reporting("demo", quiet=True, stream=q):
        bar("quiet", 3).update(3)
    n = io.StringIO()  # not a terminal (a log file, CI)
    with reporting("demo", stream=n):
        bar("piped", 3).update(3)
    assert q.getvalue() == "" and n.getvalue() == ""


def test_run_cycle_reports_every_plant_step():
    from pcs.plant.benchmark import BenchmarkController
    from pcs.plant.cycles import load_cycle
    from pcs.plant.run import run_cycle

    s = Tty()
    with reporting("plant-run", stream=s):
        run_cycle(BenchmarkController(), load_cycle("sc03"), duration_s=250.0)
    text = s.getvalue()
    assert "pcs plant-run: sc03, 250 s of plant time" in text and "2500/2500" in text
