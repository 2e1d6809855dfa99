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


@pytest.fixture(scope="session")
def feasible_cases(problem):
    from pcs.agreement import random_feasible_cases

    return random_feasible_cases(problem, int(os.environ.get("PCS_N_CASES", "200")))
