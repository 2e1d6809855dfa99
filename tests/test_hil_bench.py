"""pytest-benchmark: the full SC03 HIL run with the three controllers (target: <= 10 s wall).

Not a timed test: run with ``--benchmark-enable`` to measure; with
``--benchmark-disable`` it runs once and checks the run's physics.
"""

from pcs.bindings.controller import library_path
from pcs.hil.loop import HilConfig, run_hil
from pcs.plant.cycles import load_cycle
from pcs.plant.plant import Plant

BACKEND = "sqp" if library_path("sqp").exists() else "ipopt"


def test_sc03_three_controllers(benchmark, built_lib):
    cycle = load_cycle("sc03")
    Plant()  # CoolProp tables are built/loaded once per process (not part of a run)
    r = benchmark.pedantic(lambda: run_hil(cycle, config=HilConfig(backend=BACKEND)), rounds=1, iterations=1)
    runs = r["runs"]
    assert set(runs) == {"benchmark", "pcs-const", "pcs-speed"}
    for name in ("pcs-const", "pcs-speed"):
        assert len(runs[name]["ctrl"]["status"]) == 200
        assert runs[name]["ctrl"]["status"].max() <= 1
    e = {n: runs[n]["totals"]["E_DACE_kJ"] for n in runs}
    # the PCS tracks the benchmark's DACP: cooling energy within 3 %
    assert abs(e["pcs-const"] / e["benchmark"] - 1) < 0.03
