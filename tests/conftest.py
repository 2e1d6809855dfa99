"""Shared fixtures: the built C library, random feasible MPC cases."""

import os

import numpy as np
import pytest

from pcs.paths import setup_caches

setup_caches()


def _stale(lib, src_dir):
    if not lib.exists():
        return True
    newest = max(p.stat().st_mtime for p in src_dir.iterdir() if p.is_file())
    return lib.stat().st_mtime < newest


@pytest.fixture(scope="session")
def built_lib():
    """Build c_generated/ with CMake if the library is missing or stale."""
    from pcs.bindings.controller import library_path
    from pcs.codegen.cli import cmake_build
    from pcs.paths import c_generated_dir

    lib = library_path("ipopt")
    if _stale(lib, c_generated_dir()):
        cmake_build(quiet=True)
    return lib.parent


@pytest.fixture(scope="session")
def problem():
    from pcs.design.problem import MpcProblem

    return MpcProblem()


def random_feasible_cases(problem, n, seed=0):
    """Cases that are feasible by construction.

    A random input sequence inside the input bounds is simulated with the
    model; it is kept only if its states respect the state bounds, and its
    DACP trajectory (perturbed by up to 10 %) becomes the target.  The
    sampled sequence is then a feasible point of the NLP.
    """
    from pcs.design import model

    rng = np.random.default_rng(seed)
    c = problem.calibration()
    N = problem.N
    cases = []
    while len(cases) < n:
        meas = {
            "T_evap": rng.uniform(1.0, 9.0), "W_bl": rng.uniform(0.06, 0.14),
            "T_cab": rng.uniform(22.0, 40.0), "T_amb": rng.uniform(25.0, 45.0), "COP": rng.uniform(1.5, 4.0),
        }
        dw = rng.uniform(-0.02, 0.02, N)
        tt = rng.uniform(c["T_targ_min"], c["T_targ_max"], N)
        te, wb = model.simulate(c["gamma"], meas["T_evap"], meas["W_bl"], dw, tt, meas["T_amb"])
        te, wb = np.array(te), np.array(wb)
        tbar = rng.uniform(max(te.max(), 0.0) + 0.2, 16.0)
        if te[1:].min() < c["T_evap_min"] + 0.05 or wb[1:].min() < c["W_bl_min"] or wb[1:].max() > c["W_bl_max"]:
            continue
        dacp = np.array([model.dacp(c["gamma"], te[i], wb[i], meas["T_cab"]) for i in range(N + 1)])
        preview = {
            "P_targ": (dacp * rng.uniform(0.9, 1.1, N + 1)).tolist(),
            "beta": rng.uniform(0.9, 1.1, N + 1).tolist(),
            "T_evap_max": [tbar] * (N + 1),
        }
        cases.append((meas, preview))
    return cases


@pytest.fixture(scope="session")
def feasible_cases(problem):
    return random_feasible_cases(problem, int(os.environ.get("PCS_N_CASES", "200")))
