"""The controller as a package (c_generated/CMakeLists.txt): shared and static libraries, install rules,
find_package(pcs), pkg-config; the example built against an installed, then moved, prefix; and a CMake
error naming -DPCS_BUILD_IPOPT=OFF when Ipopt is missing."""

import shutil
import subprocess

import pytest

from pcs.paths import build_dir, c_generated_dir

pytestmark = pytest.mark.skipif(shutil.which("cmake") is None or shutil.which("pkg-config") is None,
                                reason="cmake and pkg-config are needed")

CONSUMER = """cmake_minimum_required(VERSION 3.18)
project(consumer C)
find_package(pcs 3 REQUIRED)
add_executable(main_static main_pcs.c)
target_link_libraries(main_static PRIVATE pcs::pcs_sqp_static)
add_executable(main_shared main_pcs.c)
target_link_libraries(main_shared PRIVATE pcs::pcs_sqp)
add_executable(main_float_static main_pcs.c)
target_link_libraries(main_float_static PRIVATE pcs::pcs_sqp_float_static)
"""


def _run(cmd, **kw):
    proc = subprocess.run(cmd, capture_output=True, text=True, **kw)
    assert proc.returncode == 0, (cmd, proc.stdout[-3000:], proc.stderr[-3000:])
    return proc


@pytest.fixture(scope="module")
def prefix(built_lib, tmp_path_factory):
    """The project's build tree installed into a temporary prefix, then moved (relocatable)."""
    base = tmp_path_factory.mktemp("install")
    _run(["cmake", "--install", str(build_dir()), "--prefix", str(base / "staged")])
    moved = base / "moved"
    (base / "staged").rename(moved)
    return moved


def test_install_tree(prefix):
    files = {p.relative_to(prefix).as_posix() for p in prefix.rglob("*") if p.is_file()}
    for f in ("include/pcs/pcs_mpc.h", "include/pcs/pcs_config.h", "lib/libpcs_sqp.so", "lib/libpcs_sqp.a",
              "lib/libpcs_sqp_float.a", "lib/cmake/pcs/pcsConfig.cmake", "lib/cmake/pcs/pcsConfigVersion.cmake",
              "lib/cmake/pcs/pcsTargets.cmake", "lib/pkgconfig/pcs_sqp.pc", "share/pcs/examples/main_pcs.c",
              "share/pcs/pcs.a2l", "share/pcs/pcs_float.a2l"):
        assert f in files, f
    assert not any("callback" in f or "fuzz" in f for f in files)  # desktop backend and tests stay out
    for f in ("lib/pkgconfig/pcs_sqp.pc", "lib/cmake/pcs/pcsConfig.cmake"):
        assert str(prefix.parent) not in (prefix / f).read_text()  # no absolute path: relocatable
    version = (prefix / "lib/cmake/pcs/pcsConfigVersion.cmake").read_text()
    header = (prefix / "include/pcs/pcs_mpc.h").read_text()
    major = next(line.split()[2] for line in header.splitlines() if line.startswith("#define PCS_API_VERSION_MAJOR"))
    assert f'PACKAGE_VERSION "{major}.' in version


def test_example_builds_against_the_installed_package_with_find_package(prefix, tmp_path):
    src = tmp_path / "consumer"
    src.mkdir()
    (src / "CMakeLists.txt").write_text(CONSUMER)
    shutil.copy(prefix / "share/pcs/examples/main_pcs.c", src / "main_pcs.c")
    _run(["cmake", "-S", str(src), "-B", str(tmp_path / "b"), f"-DCMAKE_PREFIX_PATH={prefix}"])
    _run(["cmake", "--build", str(tmp_path / "b")])
    for exe in ("main_static", "main_float_static"):
        out = _run([str(tmp_path / "b" / exe)]).stdout
        assert "smoke test passed" in out
        ldd = _run(["ldd", str(tmp_path / "b" / exe)]).stdout
        assert "libpcs" not in ldd  # linked statically
    env = {"LD_LIBRARY_PATH": str(prefix / "lib")}
    assert "smoke test passed" in _run([str(tmp_path / "b" / "main_shared")], env=env).stdout


def test_example_builds_with_pkg_config(prefix, tmp_path):
    env = {"PKG_CONFIG_PATH": str(prefix / "lib/pkgconfig"), "PATH": "/usr/bin:/bin"}
    flags = _run(["pkg-config", "--cflags", "--libs", "--static", "pcs_sqp"], env=env).stdout.split()
    assert f"-I{prefix}/lib/pkgconfig/../../include/pcs" in flags and "-lpcs_sqp" in flags
    exe = tmp_path / "main_pc"
    _run(["gcc", "-std=c99", str(prefix / "share/pcs/examples/main_pcs.c"), "-o", str(exe),
          *[f for f in flags if not f.startswith("-l")], str(prefix / "lib/libpcs_sqp.a"), "-lm"])
    assert "smoke test passed" in _run([str(exe)]).stdout


def test_missing_ipopt_names_the_option(tmp_path):
    empty = tmp_path / "no-pc"
    empty.mkdir()
    env = {"PKG_CONFIG_PATH": str(empty), "PKG_CONFIG_LIBDIR": str(empty), "PATH": "/usr/bin:/bin"}
    proc = subprocess.run(["cmake", "-S", str(c_generated_dir()), "-B", str(tmp_path / "b")],
                          capture_output=True, text=True, env=env)
    assert proc.returncode != 0
    err = proc.stderr.replace("\n", " ")
    assert "ipopt.pc" in err and "-DPCS_BUILD_IPOPT=OFF" in err and "coinor-libipopt-dev" in err
