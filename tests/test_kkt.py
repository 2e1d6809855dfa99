"""The Ipopt backend's dense LDL' (``c_generated/src/pcs_kkt.c``) against numpy.

The C program ``pcs_kkt_check`` factorises matrices read from stdin; each is
checked for its inertia (against ``numpy.linalg.eigvalsh``) and its solution
(relative residual <= 1e-10, against ``numpy.linalg.solve``).  The matrices
are dense random ones and KKT systems shaped like Ipopt's augmented system
for inequality constraints (tiny and huge slack curvatures force the 2x2
pivots), given as triplets in either triangle with repeated entries.
"""

import subprocess

import numpy as np
import pytest

RESIDUAL_TOL = 1e-10


@pytest.fixture(scope="module")
def check_exe(built_lib):
    from pcs.paths import build_dir

    exe = build_dir() / "tests" / "c" / "pcs_kkt_check"
    assert exe.exists(), f"{exe} not built"
    return exe


def _triplets(A, rng, split_diagonal=True):
    """A's nonzeros as 1-based triplets, each off-diagonal entry in a random triangle, diagonals split in two."""
    rows, vals = [], []
    n = A.shape[0]
    for i in range(n):
        for j in range(i + 1):
            v = A[i, j]
            if v == 0.0:
                continue
            if i == j and split_diagonal:
                part = rng.uniform(0.2, 0.8) * v
                rows += [(i + 1, i + 1), (i + 1, i + 1)]
                vals += [part, v - part]
            elif rng.random() < 0.5:
                rows.append((i + 1, j + 1))
                vals.append(v)
            else:
                rows.append((j + 1, i + 1))
                vals.append(v)
    return rows, vals


def _exec(exe, cases):
    """cases: [(n, rows, vals, rhs)] -> [(rc, neg, zero, x, perm, ipiv)], one run of pcs_kkt_check."""
    text = []
    for n, rows, vals, rhs in cases:
        text.append(f"{n} {len(rows)}")
        text += [f"{i} {j} {float(v)!r}" for (i, j), v in zip(rows, vals)]
        text.append(" ".join(repr(float(b)) for b in rhs))
    proc = subprocess.run([str(exe)], input="\n".join(text) + "\n", capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    lines = proc.stdout.splitlines()
    out = []
    for k in range(len(cases)):
        rc, neg, zero = (int(t) for t in lines[4 * k].split())
        x, perm, ipiv = (np.array([float(t) for t in lines[4 * k + 1].split()]),
                         np.array([int(t) for t in lines[4 * k + 2].split()]),
                         np.array([int(t) for t in lines[4 * k + 3].split()]))
        out.append((rc, neg, zero, x, perm, ipiv))
    return out


def _run(exe, cases):
    """cases: [(n, rows, vals, rhs)] -> [(rc, neg, zero, x)]."""
    return [r[:4] for r in _exec(exe, cases)]


def _kkt(rng, nx=20, nd=30, slack_scale=1.0, delta=0.0, spread=4.0):
    """Ipopt's augmented system for d(x) - s = 0: [[W + Sx, 0, J'], [0, Ss, -I], [J, -I, -delta I]]."""
    M = rng.standard_normal((nx, nx))
    W = M @ M.T / nx + np.diag(rng.uniform(0.0, 1.0, nx))
    J = np.where(rng.random((nd, nx)) < 0.3, rng.standard_normal((nd, nx)), 0.0)
    Ss = slack_scale * 10.0 ** rng.uniform(-spread, spread, nd)
    n = nx + 2 * nd
    K = np.zeros((n, n))
    K[:nx, :nx] = W
    K[nx:nx + nd, nx:nx + nd] = np.diag(Ss)
    K[nx + nd:, :nx] = J
    K[:nx, nx + nd:] = J.T
    K[nx + nd:, nx:nx + nd] = -np.eye(nd)
    K[nx:nx + nd, nx + nd:] = -np.eye(nd)
    K[nx + nd:, nx + nd:] = -delta * np.eye(nd)
    return K


def _dense_build():
    """Whether this build's Ipopt backend has the dense KKT solver."""
    from pcs.eval.bench import ipopt_linear_solver

    return ipopt_linear_solver() == "dense"


def _inertia(A):
    ev = np.linalg.eigvalsh(A)
    tol = 1e-12 * max(1.0, np.abs(ev).max())
    return int((ev < -tol).sum()), int((np.abs(ev) <= tol).sum())


@pytest.mark.parametrize("kind", ["dense", "kkt", "kkt_regularised"])
def test_inertia_and_solution_match_numpy(check_exe, kind):
    rng = np.random.default_rng({"dense": 1, "kkt": 2, "kkt_regularised": 3}[kind])
    mats = []
    for _ in range(60):
        if kind == "dense":
            n = int(rng.integers(1, 25))
            M = rng.standard_normal((n, n))
            A = M + M.T
        else:
            A = _kkt(rng, delta=1e-8 if kind == "kkt_regularised" else 0.0)
        mats.append(A)
    cases = []
    for A in mats:
        rows, vals = _triplets(A, rng)
        cases.append((A.shape[0], rows, vals, rng.standard_normal(A.shape[0])))
    for A, case, (rc, neg, zero, x) in zip(mats, cases, _run(check_exe, cases)):
        b = case[3]
        assert rc == 0
        assert (neg, zero) == _inertia(A)
        assert np.linalg.norm(A @ x - b) <= RESIDUAL_TOL * np.linalg.norm(A, np.inf) * max(1.0, np.linalg.norm(x))
        np.testing.assert_allclose(x, np.linalg.solve(A, b), rtol=1e-6, atol=1e-9 * np.abs(x).max())


def test_ipopt_shaped_kkt_has_the_inertia_ipopt_asks_for(check_exe):
    """A convex problem's KKT system has nx + nd positive and nd negative eigenvalues (what Ipopt checks), also
    with slack curvatures over 40 decades, where eigvalsh cannot tell the smallest from zero."""
    rng = np.random.default_rng(4)
    cases, mats = [], []
    for scale in (1e-12, 1.0, 1e12):
        A = _kkt(rng, slack_scale=scale, spread=8.0)
        rows, vals = _triplets(A, rng)
        mats.append(A)
        cases.append((A.shape[0], rows, vals, rng.standard_normal(A.shape[0])))
    for A, (rc, neg, zero, x) in zip(mats, _run(check_exe, cases)):
        assert (rc, neg, zero) == (0, 30, 0)


def test_two_by_two_pivots_and_zero_columns(check_exe):
    rng = np.random.default_rng(5)
    swap = np.array([[0.0, 1.0], [1.0, 0.0]])          # needs a 2x2 pivot: one negative eigenvalue
    singular = np.diag([2.0, 0.0, -3.0])                # a zero column: one zero eigenvalue
    cases = [(2, *_triplets(swap, rng), [1.0, 2.0]), (3, *_triplets(singular, rng), [1.0, 1.0, 1.0])]
    (rc, neg, zero, x), (rc2, neg2, zero2, x2) = _run(check_exe, cases)
    assert (rc, neg, zero) == (0, 1, 0)
    np.testing.assert_allclose(x, [2.0, 1.0])
    assert (rc2, neg2, zero2) == (0, 1, 1)
    np.testing.assert_allclose(x2, [0.5, 0.0, -1.0 / 3.0])  # the zero pivot's component set to 0


def test_bad_index_and_non_finite_value_are_reported(check_exe):
    out = _run(check_exe, [(2, [(1, 1), (3, 1)], [1.0, 1.0], [0.0, 0.0]),
                           (2, [(1, 1), (2, 2)], [1.0, float("nan")], [0.0, 0.0])])
    assert out[0][0] == 2      # the second triplet's index is out of range
    assert out[1][0] == -1     # a value is not finite: nothing factorised


def test_ipopt_backend_is_built_with_the_dense_kkt_solver(built_lib):
    """The default build links pcs_kkt.c into libpcs_ipopt (Debian's Ipopt 3.11 has LSL_setMA27)."""
    from pcs.paths import build_dir

    if not _dense_build():
        pytest.skip("this build's Ipopt backend uses MUMPS (PCS_IPOPT_LINEAR_SOLVER=mumps, or no LSL_setMA27)")
    lib = build_dir() / "c_generated" / "libpcs_ipopt.so"
    syms = subprocess.run(["nm", "-D", "--defined-only", str(lib)], capture_output=True, text=True, check=True).stdout
    objs = subprocess.run(["nm", str(lib)], capture_output=True, text=True, check=True).stdout
    assert "pcs_kkt_factor" in syms + objs


def test_ipopt_backend_instructions_and_iterations_on_the_replayed_loop(built_lib, problem, tmp_path):
    """Deterministic guard of issue 11 item 4 (no timing): the reference's first 60 closed-loop steps replayed
    through pcs_ipopt_replay (which also checks each command against the reference's).  Measured: median
    6.53 M instructions per step with the dense KKT solver, 17.56 M with MUMPS; 7 / 35 interior-point
    iterations (median / max) with either."""
    from pcs.bindings import Controller
    from pcs.eval.replay import callgrind_per_step, record_loop, write_replay
    from pcs.paths import build_dir

    if not _dense_build():
        pytest.skip("this build's Ipopt backend uses MUMPS (PCS_IPOPT_LINEAR_SOLVER=mumps, or no LSL_setMA27)")
    with Controller("casadi", problem) as ref:
        rows = record_loop(ref, 60)
    path = tmp_path / "loop60.txt"
    write_replay(rows, path)
    exe = build_dir() / "tests" / "c" / "pcs_ipopt_replay"
    proc = subprocess.run([str(exe), str(path)], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-2000:]  # 1: a command outside the reference's tolerances
    its = np.array([int(line.split()[2]) for line in proc.stdout.splitlines()])  # k status iterations ...
    assert np.median(its) <= 8 and its.max() <= 40
    counts = callgrind_per_step("ipopt", path)
    assert len(counts) == 60
    assert np.median(counts) < 10_000_000            # MUMPS: 17.6 M


def test_pivot_choices_are_lapack_dsytrf_s(check_exe):
    """The same Bunch-Kaufman pivots as LAPACK's DSYTRF (scipy) on the matrix in pcs_kkt's order: the pivot
    rule itself, not only the results, is LAPACK's (n <= 13: DSYTRF's unblocked path)."""
    from scipy.linalg import lapack

    rng = np.random.default_rng(6)
    mats = []
    for _ in range(300):
        n = int(rng.integers(1, 14))
        M = rng.standard_normal((n, n)) * 10.0 ** rng.uniform(-3, 3)
        A = M + M.T
        A[rng.random((n, n)) < 0.3] = 0.0
        A = np.tril(A) + np.tril(A, -1).T
        np.fill_diagonal(A, np.where(rng.random(n) < 0.4, 0.0, np.diag(A)))
        mats.append(A)
    cases = [(A.shape[0], *_triplets(A, rng, split_diagonal=False), np.ones(A.shape[0])) for A in mats]
    for A, (rc, neg, zero, x, perm, ipiv) in zip(mats, _exec(check_exe, cases)):
        assert rc == 0
        Ap = A[np.ix_(perm, perm)]
        _, ipiv_lapack, info = lapack.dsytrf(Ap, lower=1)
        assert info >= 0
        np.testing.assert_array_equal(ipiv, ipiv_lapack)


def test_extreme_scales_give_the_right_inertia_or_an_error(check_exe):
    """A 2x2 block whose determinant underflows still counts one negative eigenvalue; an elimination that
    overflows (finite entries at the top of the range) reports -1 instead of a factor."""
    rng = np.random.default_rng(7)
    tiny = np.array([[0.0, 1e-170], [1e-170, 0.0]])
    huge = np.array([[1e308, 1e308, 1e308], [1e308, -1e308, -1e308], [1e308, -1e308, -1e308]])
    (rc, neg, zero, x), (rc2, _, _, _) = _run(check_exe, [(2, *_triplets(tiny, rng, False), [1e-170, 2e-170]),
                                                          (3, *_triplets(huge, rng, False), [1.0, 1.0, 1.0])])
    assert (rc, neg, zero) == (0, 1, 0)
    np.testing.assert_allclose(x, [2.0, 1.0])
    assert rc2 == -1
