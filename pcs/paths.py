"""Where the project's folders are: source tree, generated C, build tree, caches.

Caches (CoolProp tables, matplotlib's config dir, numba's compiled
functions of pythermalcomfort) live under ``<root>/.cache``
(ignored by git), never in the home directory.  ``PCS_ROOT`` overrides the
project root; ``PCS_BUILD_DIR`` overrides the CMake build tree.
"""

import os
from pathlib import Path

__all__ = ["project_root", "c_generated_dir", "build_dir", "cache_dir", "setup_caches"]


def project_root():
    """Return the project's source root (the folder holding ``pyproject.toml``)."""
    env = os.environ.get("PCS_ROOT")
    if env:
        return Path(env).resolve()
    here = Path(__file__).resolve().parents[1]
    if (here / "pyproject.toml").exists():
        return here
    return Path.cwd().resolve()


def c_generated_dir():
    """Return ``<root>/c_generated``, the committed ECU deliverable."""
    return project_root() / "c_generated"


def build_dir():
    """Return the CMake build tree (``<root>/build`` unless ``PCS_BUILD_DIR``)."""
    env = os.environ.get("PCS_BUILD_DIR")
    return Path(env).resolve() if env else project_root() / "build"


def cache_dir():
    """Return ``<root>/.cache`` (created on demand)."""
    d = project_root() / ".cache"
    d.mkdir(parents=True, exist_ok=True)
    return d


def setup_caches():
    """Point matplotlib's, numba's and CoolProp's caches into :func:`cache_dir`.

    Call before importing matplotlib or pythermalcomfort.  Idempotent.
    """
    mpl = cache_dir() / "matplotlib"
    mpl.mkdir(exist_ok=True)
    os.environ.setdefault("MPLCONFIGDIR", str(mpl))
    numba = cache_dir() / "numba"
    numba.mkdir(exist_ok=True)
    os.environ.setdefault("NUMBA_CACHE_DIR", str(numba))
    os.environ.setdefault("MPLBACKEND", "Agg")
    return cache_dir()
