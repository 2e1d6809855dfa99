"""pytest-benchmark: a full SC03 run of the plant with the benchmark controller."""

from pcs.plant.benchmark import BenchmarkController
from pcs.plant.cycles import load_cycle
from pcs.plant.plant import Plant
from pcs.plant.run import run_cycle


def test_sc03_benchmark_run(benchmark):
    cycle = load_cycle("sc03")
    Plant()  # builds/loads the CoolProp tables once per process (not part of a run)

    def full_run():
        return run_cycle(BenchmarkController(), cycle)

    r = benchmark(full_run)
    assert len(r["ts"]["t_s"]) == 6000
    assert r["totals"]["E_DACE_kJ"] > 0.0
