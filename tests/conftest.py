"""Shared fixtures: the built C libraries, random feasible MPC cases."""

import fcntl
import os

import numpy as np
import pytest

from pcs.paths import setup_caches

setup_caches()


def _stale(lib, *src_dirs):
    if not lib.exists():
        return True
    newest = max(p.stat().st_mtime for d in src_dirs for p in d.rglob("*") if p.is_file())
    return lib.stat().st_mtime < newest


@pytest.fixture(scope="session")
def built_lib():
    """Build c_generated/, bindings/c and tests/c with CMake if a library is missing or stale.

    The suite's workers (pytest-xdist) share the build tree: the check and the build run under an exclusive
    lock on a file in it, so one worker builds and the others then find the libraries fresh."""
    from pcs.bindings.callback import build_module, callback_library_path
    from pcs.bindings.controller import library_path
    from pcs.codegen.cli import cmake_build
    from pcs.paths import build_dir, c_generated_dir, project_root

    root = project_root()
    sources = (c_generated_dir(), root / "bindings" / "c", root / "tests" / "c")
    build_dir().mkdir(parents=True, exist_ok=True)
    with open(build_dir() / ".tests.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        if _stale(library_path("ipopt"), *sources) or _stale(callback_library_path(), *sources):
            cmake_build(quiet=True)
            build_module()
    return library_path("ipopt").parent


@pytest.fixture(scope="session")
def problem():
    from pcs.design.problem import MpcProblem

    return MpcProblem()


@pytest.fixture(scope="session")
def feasible_cases(problem):
    from pcs.eval.agreement import random_feasible_cases

    return random_feasible_cases(problem, int(os.environ.get("PCS_N_CASES", "200")))
