/*
 * pcs_qp.c - Goldfarb-Idnani dual active-set QP, dense, fixed sizes.
 *
 * Notation (Goldfarb & Idnani 1983): H = L L', J = L^-T [Q Q2] so that
 * J J' = H^-1, with L^-1 N = Q R the QR factorisation of the q active
 * normals N (R upper triangular), so that J'N = [R; 0].  Each iteration picks
 * the most violated constraint p and moves primal x along z = J2 J2' n_p and
 * the multipliers u along r = R^-1 J1' n_p, adding p (full step) or dropping
 * a blocking active constraint (partial step).
 *
 * Two representations of the basis (qp->full):
 *  - thin (the warm steps' reduced passes): only Q (n x q) is kept.  With
 *    w = L^-1 n_p, d1 = Q'w and y = w - Q d1 (= Q2 Q2' w): z = L^-T y and
 *    r = R^-1 d1; adding p appends y/|y| to Q and [d1; |y|] to R.  A change
 *    costs two triangular solves and O(nq), and no O(n^3) J = L^-T is formed;
 *  - full (the whole QP: a cold step, or the reduced passes failed): J
 *    itself, formed at the pass's first change, and changed by Givens
 *    rotations, O(n (n - q)) a change: cheaper with many constraints active.
 * A drop restores R by Givens rotations and applies them to Q or J alike.
 * The dual method runs on the "solved problem" (qp->Hs, ...: ns variables):
 * the QP itself, or the QP with the variables of the warm set's simple
 * bounds fixed at those bounds (pcs_qp.h).  Its constraints are one-sided,
 * c'x >= b (a general row r has nonzeros in columns [0, lens[r]) and, when
 * the slack is free, in the last column: the SQP's state rows are causal in
 * the inputs and the last variable is the slack):
 *   index i < ns         : x_i >= lb_i
 *   index ns <= i < 2 ns : -x_(i-ns) >= -ub_(i-ns)
 *   index 2 ns + r       : C_r x >= b_r
 * No allocation, no recursion, no I/O; the loop is capped by max_iter.
 */
#include <math.h>
#include <stdbool.h>

#include "pcs_qp.h"

#define N PCS_QP_N
#define M1 PCS_QP_M1

#ifdef PCS_FLOAT
/* QP_EPS bounds |J2' n_p|^2, the step's curvature along a new constraint.  Single precision rounds it with
   an absolute error of about 1e-11 (21-term dot products of unit rows); 1e-6 rejected true steps of 1e-7 to
   1e-6 as "dependent", declaring 17 % of random in-range cold steps infeasible although the slack keeps
   every QP feasible (docs/reliability.md, "sqp-float on random in-range steps"). */
#define QP_EPS 1e-9f
#define QP_FEAS_TOL 1e-5f
#define QP_DEP_REL 1e-8f
#else
#define QP_EPS 1e-12
#define QP_FEAS_TOL 1e-9
#define QP_DEP_REL 1e-24
#endif
/* The thin basis's test of dependence, relative: n_p is taken as dependent on the active normals when the part
   of w = L^-1 n_p outside their span, y, has |y|^2 <= QP_DEP_REL |w|^2 (|y| <= 1e-4 |w| in single precision,
   1e-12 |w| in double, some thousand roundings of the projection), or when ns constraints are active already.
   Normalising a y at rounding level would give Q a column that is not orthogonal to the others. */
/* pcs_qp_solve_work: the largest row tolerance it accepts, in a row's scaled unit */
#define QP_ROW_TOL_MAX 1e-3

/* Column-major access with leading dimension N (every matrix, whatever ns). */
#define AT(A, row, col) ((A)[(col) * N + (row)])

static pcs_real hypot_r(pcs_real a, pcs_real b)
{
    pcs_real fa = PCS_FABS(a), fb = PCS_FABS(b), t;
    if (fa > fb) {
        t = fb / fa;
        return fa * PCS_SQRT((pcs_real)1 + t * t);
    }
    if (fb > (pcs_real)0) {
        t = fa / fb;
        return fb * PCS_SQRT((pcs_real)1 + t * t);
    }
    return 0;
}

/* Does constraint i of the solved problem exist (finite bound)? */
static int present(const pcs_qp_workspace *qp, int i)
{
    const int n = qp->ns;
    if (i < n) {
        return qp->lbs[i] > -PCS_QP_INF;
    }
    if (i < 2 * n) {
        return qp->ubs[i - n] < PCS_QP_INF;
    }
    return qp->bs[i - 2 * n] > -PCS_QP_INF;
}

/* Slack c_i'x - b_i of constraint i at x. */
static pcs_real slack(const pcs_qp_workspace *qp, int i, const pcs_real *x)
{
    const int n = qp->ns;
    if (i < n) {
        return x[i] - qp->lbs[i];
    }
    if (i < 2 * n) {
        return qp->ubs[i - n] - x[i - n];
    }
    {
        const int r = i - 2 * n;
        const pcs_real *c = qp->rows + r * N;
        const int len = qp->lens[r];
        pcs_real s0 = (qp->slack_free != 0) ? c[n - 1] * x[n - 1] : (pcs_real)0;
        pcs_real s1 = (pcs_real)0;
        int k;
        for (k = 0; k + 1 < len; k += 2) {
            s0 += c[k] * x[k];
            s1 += c[k + 1] * x[k + 1];
        }
        if (k < len) {
            s0 += c[k] * x[k];
        }
        return s0 + s1 - qp->bs[r];
    }
}

/* qp->w = L^-1 c_i, the normal of constraint i of the solved problem through the Cholesky factor (forward
   substitution; a bound's normal +-e_k starts at row k). */
static void basis_w(pcs_qp_workspace *qp, int i)
{
    const pcs_real *L = qp->Hs;
    pcs_real *w = qp->w;
    const int n = qp->ns;
    int k;
    int j;
    int first = 0;
    for (k = 0; k < N; ++k) {
        w[k] = (pcs_real)0;
    }
    if (i < n) {
        first = i;
        w[first] = (pcs_real)1;
    } else if (i < (2 * n)) {
        first = i - n;
        w[first] = (pcs_real)-1;
    } else {
        const int r = i - (2 * n);
        const int len = qp->lens[r];
        for (k = 0; k < len; ++k) {
            w[k] = qp->rows[(r * N) + k];
        }
        if (qp->slack_free != 0) {
            w[n - 1] = qp->rows[(r * N) + (n - 1)];
        }
    }
    for (k = first; k < n; ++k) { /* L w' = w, column by column (column k of L: L[(k * N) + j], j >= k) */
        const pcs_real wk = w[k] / L[(k * N) + k];
        w[k] = wk;
        for (j = k + 1; j < n; ++j) {
            w[j] -= L[(k * N) + j] * wk;
        }
    }
}

/* d1 = Q'w into qp->d[0..q-1] and y = w - Q d1 into qp->y (classical Gram-Schmidt, repeated once when the
   projection removed most of w: "twice is enough", Kahan-Parlett).  Returns |y|^2, or 0 with y = 0 when n_p is
   dependent on the active normals (QP_DEP_REL, or ns of them active). */
static pcs_real project(pcs_qp_workspace *qp)
{
    const int n = qp->ns;
    const int q = qp->n_active;
    const pcs_real *w = qp->w;
    const pcs_real *Q = qp->J;
    pcs_real *d = qp->d;
    pcs_real *y = qp->y;
    pcs_real ww = (pcs_real)0;
    pcs_real yy;
    int j;
    int k;
    int pass;
    for (k = 0; k < n; ++k) {
        y[k] = w[k];
        ww += w[k] * w[k];
    }
    for (k = n; k < N; ++k) {
        y[k] = (pcs_real)0;
    }
    for (j = 0; j < q; ++j) {
        d[j] = (pcs_real)0;
    }
    yy = ww;
    for (pass = 0; (pass < 2) && (q > 0); ++pass) {
        for (j = 0; j < q; ++j) {
            pcs_real s = (pcs_real)0;
            for (k = 0; k < n; ++k) {
                s += Q[(j * N) + k] * y[k];
            }
            qp->r[j] = s; /* (r: scratch here; directions_thin() overwrites it) */
        }
        for (j = 0; j < q; ++j) {
            const pcs_real s = qp->r[j];
            d[j] += s;
            for (k = 0; k < n; ++k) {
                y[k] -= Q[(j * N) + k] * s;
            }
        }
        yy = (pcs_real)0;
        for (k = 0; k < n; ++k) {
            yy += y[k] * y[k];
        }
        if (yy > (PCS_R(0.5) * ww)) {
            break; /* the projection kept most of w: one pass is accurate */
        }
    }
    if ((q >= n) || !(yy > (QP_DEP_REL * ww))) {
        for (k = 0; k < n; ++k) {
            y[k] = (pcs_real)0; /* dependent (or NaN): z = 0, no primal step along it */
        }
        yy = (pcs_real)0;
    }
    return yy;
}

/* The full basis (qp->full): out = J' c_i, the normal of constraint i in the J basis. */
static void jt_normal_full(const pcs_qp_workspace *qp, int i, pcs_real *out)
{
    const int n = qp->ns;
    int j, k;
    if (i < 2 * n) {
        int row = i < n ? i : i - n;
        pcs_real sign = i < n ? (pcs_real)1 : (pcs_real)-1;
        for (j = 0; j < n; ++j) {
            out[j] = sign * AT(qp->J, row, j);
        }
        return;
    }
    {
        const int r = i - 2 * n;
        const pcs_real *c = qp->rows + r * N;
        const int len = qp->lens[r];
        for (j = 0; j + 1 < n; j += 2) { /* two columns per pass over c */
            const pcs_real *c0 = qp->J + j * N, *c1 = c0 + N;
            pcs_real s0 = (qp->slack_free != 0) ? c0[n - 1] * c[n - 1] : (pcs_real)0;
            pcs_real s1 = (qp->slack_free != 0) ? c1[n - 1] * c[n - 1] : (pcs_real)0;
            for (k = 0; k < len; ++k) {
                s0 += c0[k] * c[k];
                s1 += c1[k] * c[k];
            }
            out[j] = s0;
            out[j + 1] = s1;
        }
        if (j < n) {
            const pcs_real *col = qp->J + j * N;
            pcs_real s0 = (qp->slack_free != 0) ? col[n - 1] * c[n - 1] : (pcs_real)0;
            for (k = 0; k < len; ++k) {
                s0 += col[k] * c[k];
            }
            out[j] = s0;
        }
    }
}

/* c_i' z */
static pcs_real normal_dot(const pcs_qp_workspace *qp, int i, const pcs_real *z)
{
    const int n = qp->ns;
    if (i < n) {
        return z[i];
    }
    if (i < 2 * n) {
        return -z[i - n];
    }
    {
        const int r = i - 2 * n;
        const pcs_real *c = qp->rows + r * N;
        const int len = qp->lens[r];
        pcs_real s = (qp->slack_free != 0) ? c[n - 1] * z[n - 1] : (pcs_real)0;
        int k;
        for (k = 0; k < len; ++k) {
            s += c[k] * z[k];
        }
        return s;
    }
}

/* Cholesky Hs = L L' (lower triangle, column-major, left-looking with contiguous column updates) of the
   solved problem's Hessian: Hs itself, or, when reduce left the free variables in their own columns
   (qp->hs_is_h), the QP's H read in place of the copy reduce did not make.  Column j is updated in a local
   copy: first by the j % 4 leading columns in the pass that copies it, then by blocks of four columns.
   The pass that stores column j also applies it to the forward substitution L y = gs (start_cold's first
   triangular solve, the same operations in the same order): y in qp->d.  0 on success. */
static int cholesky(pcs_qp_workspace *qp)
{
    pcs_real *y = qp->d;
    pcs_real *H = qp->Hs;
    const pcs_real *src = (qp->hs_is_h != 0) ? qp->H : qp->Hs; /* (only the lower triangle is read) */
    const int n = qp->ns;
    pcs_real col[N]; /* column j, updated in a local copy: no aliasing with the columns it reads */
    int i, j, k;
    for (k = 0; k < n; ++k) {
        y[k] = qp->gs[k];
    }
    for (j = 0; j < n; ++j) {
        pcs_real *cj = &H[j * N];
        const pcs_real *sj = &src[j * N];
        const int r = j % 4;
        const pcs_real *c0 = H, *c1 = H + N, *c2 = H + (2 * N);
        pcs_real piv;
        if (r == 0) {
            for (i = j; i < n; ++i) {
                col[i] = sj[i];
            }
        } else if (r == 1) {
            const pcs_real a0 = c0[j];
            for (i = j; i < n; ++i) {
                col[i] = sj[i] - (c0[i] * a0);
            }
        } else if (r == 2) {
            const pcs_real a0 = c0[j], a1 = c1[j];
            for (i = j; i < n; ++i) {
                col[i] = sj[i] - ((c0[i] * a0) + (c1[i] * a1));
            }
        } else {
            const pcs_real a0 = c0[j], a1 = c1[j], a2 = c2[j];
            for (i = j; i < n; ++i) {
                col[i] = sj[i] - (((c0[i] * a0) + (c1[i] * a1)) + (c2[i] * a2));
            }
        }
        for (k = r; k < j; k += 4) { /* four columns per pass over the column */
            const pcs_real *d0 = H + k * N, *d1 = d0 + N, *d2 = d1 + N, *d3 = d2 + N;
            const pcs_real b0 = d0[j], b1 = d1[j], b2 = d2[j], b3 = d3[j];
            for (i = j; i < n; ++i) {
                col[i] -= ((d0[i] * b0) + (d1[i] * b1)) + ((d2[i] * b2) + (d3[i] * b3));
            }
        }
        if (!(col[j] > (pcs_real)0)) {
            return -1;
        }
        piv = (pcs_real)1 / PCS_SQRT(col[j]);
        cj[j] = col[j] * piv;
        {
            const pcs_real yj = y[j] / cj[j];
            y[j] = yj;
            for (i = j + 1; i < n; ++i) {
                cj[i] = col[i] * piv;
                y[i] -= cj[i] * yj;
            }
        }
    }
    return 0;
}

/* The unconstrained minimiser x = -Hs^-1 gs from the Cholesky factor (Hs = L L', L in Hs's lower triangle)
   by two triangular solves, O(ns^2); no constraint active, so the basis is the empty thin one.  Most QPs of
   a closed loop add no constraint at all (their unconstrained minimiser on the variables the warm bounds
   leave free is the solution).  have_y: the factorisation just made left the first solve's y in qp->d. */
static void start_cold(pcs_qp_workspace *qp, bool have_y)
{
    const pcs_real *L = qp->Hs;
    pcs_real *x = qp->xs;
    pcs_real *y = qp->d;
    const int n = qp->ns;
    int i;
    int k;
    if (!have_y) {
        for (k = 0; k < n; ++k) {
            y[k] = qp->gs[k];
        }
        for (k = 0; k < n; ++k) { /* L y = gs, column by column (column k of L: L[(k * N) + i], i >= k) */
            const pcs_real yk = y[k] / L[(k * N) + k];
            y[k] = yk;
            for (i = k + 1; i < n; ++i) {
                y[i] -= L[(k * N) + i] * yk;
            }
        }
    }
    for (i = n - 1; i >= 0; --i) { /* L' x = -y: row i of L' is column i of L */
        pcs_real t = -y[i];
        for (k = i + 1; k < n; ++k) {
            t -= L[(i * N) + k] * x[k];
        }
        x[i] = t / L[(i * N) + i];
    }
    qp->n_active = 0;
    qp->full = 0; /* no constraint active: the thin basis (empty) is exact */
    for (i = 0; i < ((2 * n) + M1); ++i) {
        qp->is_active[i] = 0;
    }
}

/* Add constraint p, whose basis step_directions computed against the current active set (d1 in qp->d, y):
   Q gains the column y/|y| and R the column [d1; |y|]. */
static void add_thin(pcs_qp_workspace *qp, int p)
{
    const int n = qp->ns;
    const int q = qp->n_active;
    const pcs_real *y = qp->y;
    pcs_real yy = (pcs_real)0;
    pcs_real rho;
    pcs_real inv = (pcs_real)0;
    int k;
    for (k = 0; k < n; ++k) {
        yy += y[k] * y[k];
    }
    rho = PCS_SQRT(yy);
    if (rho > (pcs_real)0) {
        inv = (pcs_real)1 / rho;
    }
    /* (rho > 0: the callers add p only when |y|^2 > QP_EPS) */
    for (k = 0; k < N; ++k) { /* y is zero from row n on: Q's rows below n stay zero */
        qp->J[(q * N) + k] = y[k] * inv;
    }
    for (k = 0; k < q; ++k) {
        qp->R[(q * N) + k] = qp->d[k]; /* AT(R, k, q) */
    }
    qp->R[(q * N) + q] = rho;
    qp->active[q] = p;
    qp->is_active[p] = 1;
    qp->n_active = q + 1;
}

/* Drop the l-th active constraint; restore R upper triangular by Givens. */
static void drop_constraint(pcs_qp_workspace *qp, int l)
{
    pcs_real *J = qp->J, *R = qp->R;
    const int n = qp->ns;
    int q = qp->n_active;
    int j, k;
    qp->is_active[qp->active[l]] = 0;
    for (j = l; j < q - 1; ++j) {
        qp->active[j] = qp->active[j + 1];
        qp->u[j] = qp->u[j + 1];
        for (k = 0; k < n; ++k) {
            AT(R, k, j) = AT(R, k, j + 1);
        }
    }
    for (j = l; j < q - 1; ++j) {
        pcs_real h = hypot_r(AT(R, j, j), AT(R, j + 1, j));
        pcs_real c, s;
        if (h == (pcs_real)0) {
            continue;
        }
        c = AT(R, j, j) / h;
        s = AT(R, j + 1, j) / h;
        AT(R, j, j) = h;
        AT(R, j + 1, j) = 0;
        for (k = j + 1; k < q - 1; ++k) {
            pcs_real a = AT(R, j, k), b = AT(R, j + 1, k);
            AT(R, j, k) = c * a + s * b;
            AT(R, j + 1, k) = -s * a + c * b;
        }
        for (k = 0; k < N; ++k) { /* all N rows (those below n are never read): a fixed count */
            pcs_real a = AT(J, k, j), b = AT(J, k, j + 1);
            AT(J, k, j) = c * a + s * b;
            AT(J, k, j + 1) = -s * a + c * b;
        }
    }
    qp->n_active = q - 1;
}

/* z = L^-T y (= J2 J2' n_p in Goldfarb and Idnani's basis) and r = R^-1 d1 for the basis of project(). */
static void directions_thin(pcs_qp_workspace *qp)
{
    const pcs_real *L = qp->Hs;
    const pcs_real *R = qp->R;
    const int q = qp->n_active;
    const int n = qp->ns;
    pcs_real *z = qp->z;
    pcs_real *r = qp->r;
    const pcs_real *d = qp->d;
    const pcs_real *y = qp->y;
    int i;
    int j;
    int k;
    for (k = n; k < N; ++k) {
        z[k] = (pcs_real)0;
    }
    for (i = n - 1; i >= 0; --i) { /* L' z = y: row i of L' is column i of L */
        pcs_real t = y[i];
        for (k = i + 1; k < n; ++k) {
            t -= L[(i * N) + k] * z[k];
        }
        z[i] = t / L[(i * N) + i];
    }
    for (j = q - 1; j >= 0; --j) {
        pcs_real s = d[j];
        for (k = j + 1; k < q; ++k) {
            s -= R[(k * N) + j] * r[k]; /* AT(R, j, k) */
        }
        r[j] = s / R[(j * N) + j];
    }
}

/* J = L^-T (columns of J are the rows of L^-1):
   J[:,i] = (e_i - sum_{k<i} L[i,k] J[:,k]) / L[i,i]; J[:,k] is zero below row k. */
static void form_j(pcs_qp_workspace *qp)
{
    const pcs_real *H = qp->Hs;
    pcs_real *J = qp->J;
    const int n = qp->ns;
    pcs_real col[N]; /* column i, built in a local copy: no aliasing with the columns it reads */
    int i, k;
    for (i = 0; i < n; ++i) {
        pcs_real *ji = J + i * N;
        const pcs_real inv = 1 / AT(H, i, i);
        for (k = 0; k < n; ++k) {
            col[k] = 0;
        }
        col[i] = 1;
        for (k = 0; k + 3 < i; k += 4) { /* four columns per pass; J[:,k] is zero below row k */
            const pcs_real *j0 = J + k * N, *j1 = j0 + N, *j2 = j1 + N, *j3 = j2 + N;
            const pcs_real a0 = AT(H, i, k), a1 = AT(H, i, k + 1), a2 = AT(H, i, k + 2), a3 = AT(H, i, k + 3);
            int r;
            for (r = 0; r <= k; ++r) {
                col[r] -= ((a0 * j0[r]) + (a1 * j1[r])) + ((a2 * j2[r]) + (a3 * j3[r]));
            }
            col[k + 1] -= (a1 * j1[k + 1]) + ((a2 * j2[k + 1]) + (a3 * j3[k + 1]));
            col[k + 2] -= (a2 * j2[k + 2]) + (a3 * j3[k + 2]);
            col[k + 3] -= a3 * j3[k + 3];
        }
        for (; k < i; ++k) {
            const pcs_real *jk = J + k * N;
            const pcs_real a = AT(H, i, k);
            int r;
            for (r = 0; r <= k; ++r) {
                col[r] -= a * jk[r];
            }
        }
        for (k = 0; k <= i; ++k) {
            ji[k] = col[k] * inv;
        }
        for (; k < N; ++k) {
            ji[k] = 0; /* to row N - 1: the rotations run over every row */
        }
    }
}

/* The full basis: add constraint p (with d = J' n_p), rotating d[q+1..n-1] into d[q]. */
static void add_full(pcs_qp_workspace *qp, int p)
{
    pcs_real *J = qp->J, *d = qp->d;
    const int n = qp->ns;
    int q = qp->n_active;
    int j, k;
    for (j = n - 1; j > q; --j) {
        pcs_real h = hypot_r(d[j - 1], d[j]);
        pcs_real c, s;
        if (h == (pcs_real)0) {
            continue;
        }
        c = d[j - 1] / h;
        s = d[j] / h;
        d[j - 1] = h;
        d[j] = 0;
        for (k = 0; k < N; ++k) { /* all N rows (those below n are never read): a fixed count */
            pcs_real a = AT(J, k, j - 1), b = AT(J, k, j);
            AT(J, k, j - 1) = c * a + s * b;
            AT(J, k, j) = -s * a + c * b;
        }
    }
    for (k = 0; k <= q; ++k) {
        AT(qp->R, k, q) = d[k];
    }
    qp->active[q] = p;
    qp->is_active[p] = 1;
    qp->n_active = q + 1;
}

/* The full basis: z = J2 d2 (columns q..n-1), r = R^-1 d1 for the current d. */
static void directions_full(pcs_qp_workspace *qp)
{
    const int q = qp->n_active;
    const int n = qp->ns;
    pcs_real *z = qp->z, *r = qp->r;
    const pcs_real *d = qp->d;
    int j, k;
    for (k = 0; k < N; ++k) {
        z[k] = 0;
    }
    for (j = q; j + 1 < n; j += 2) { /* two columns per pass over z, all N rows (a fixed count) */
        const pcs_real *c0 = qp->J + j * N, *c1 = c0 + N;
        const pcs_real d0 = d[j], d1 = d[j + 1];
        for (k = 0; k < N; ++k) {
            z[k] += (c0[k] * d0) + (c1[k] * d1);
        }
    }
    if (j < n) {
        const pcs_real *col = qp->J + j * N;
        const pcs_real dj = d[j];
        for (k = 0; k < N; ++k) {
            z[k] += col[k] * dj;
        }
    }
    for (j = q - 1; j >= 0; --j) {
        pcs_real s = d[j];
        for (k = j + 1; k < q; ++k) {
            s -= AT(qp->R, j, k) * r[k];
        }
        r[j] = s / AT(qp->R, j, j);
    }
}

/* The step directions z (primal) and r (dual) of constraint p against the current active set, in the basis
   in use; same_p: p's w = L^-1 n_p is already in qp->w (the thin basis: a partial step changed the active set
   only).  Returns n_p'z = |J2' n_p|^2. */
static pcs_real step_directions(pcs_qp_workspace *qp, int p, bool same_p)
{
    pcs_real zn;
    if ((qp->full == 0) && (qp->thin == 0)) {
        /* The whole QP's first change.  A change costs O(n^2 + nq) in the thin basis and O(n (n - q)) in the
           full one: the thin one pays while few constraints are active (the warm steps' reduced passes); the
           whole QP (a cold step, or the reduced passes failed) may make tens of changes with many active.
           Nothing is active yet (start_cold began the pass), so the full basis is J = L^-T itself. */
        form_j(qp);
        qp->full = 1;
    }
    if (qp->full != 0) {
        jt_normal_full(qp, p, qp->d);
        directions_full(qp);
        zn = normal_dot(qp, p, qp->z);
    } else {
        if (!same_p) {
            basis_w(qp, p);
        }
        zn = project(qp);
        directions_thin(qp);
    }
    return zn;
}

/* Add constraint p, its directions just computed by step_directions, in the basis in use. */
static void add_constraint(pcs_qp_workspace *qp, int p)
{
    if (qp->full != 0) {
        add_full(qp, p);
    } else {
        add_thin(qp, p);
    }
}

/* Index of QP constraint p (the caller's numbering, 2N + M1 of them) in the solved problem, or -1 if it
   is not one of its constraints (a bound of a fixed variable). */
static int solved_index(const pcs_qp_workspace *qp, int p)
{
    int k;
    if (p >= 2 * N) {
        return (p < 2 * N + M1) ? 2 * qp->ns + (p - 2 * N) : -1;
    }
    if (p < 0) {
        return -1;
    }
    for (k = 0; k < qp->ns; ++k) {
        if (qp->var[k] == p % N) {
            return (p < N) ? k : qp->ns + k;
        }
    }
    return -1;
}

/* Warm start: make the constraints of qp->warm active one by one (each a
   Goldfarb-Idnani full step, whatever the sign of its multiplier), giving
   the minimiser on that set with its multipliers.  It is a valid start
   (an "S-pair") only if every multiplier is >= 0, so the constraints whose
   multiplier is negative are then dropped again, one change each, the most
   negative first (each drop can move the others' multipliers).  Returns -1
   (the caller starts cold) only when max_iter changes are spent or a step
   is not finite.  Skips absent or dependent constraints and the bounds of
   fixed variables. */
static int start_warm(pcs_qp_workspace *qp, int *iter, int max_iter)
{
    pcs_real *x = qp->xs, *z = qp->z, *r = qp->r, *u = qp->u;
    const int n = qp->ns;
    pcs_real umax = (pcs_real)0;
    int w, j, k;
    for (w = 0; w < qp->n_warm && qp->n_active < n; ++w) {
        const int p = solved_index(qp, qp->warm[w]);
        const int q = qp->n_active;
        pcs_real zn, t;
        if (p < 0 || qp->is_active[p] || !present(qp, p)) {
            continue;
        }
        if (*iter >= max_iter) {
            return -1; /* (the change is not made, so not counted) */
        }
        ++(*iter);
        zn = step_directions(qp, p, false);
        if (!(zn > QP_EPS)) {
            continue; /* dependent on the constraints already active (or NaN) */
        }
        t = -slack(qp, p, x) / zn;
        if (!isfinite(t)) {
            return -1;
        }
        for (k = 0; k < n; ++k) {
            x[k] += t * z[k];
        }
        for (j = 0; j < q; ++j) {
            u[j] -= t * r[j];
        }
        u[q] = t;
        add_constraint(qp, p);
    }
    /* a multiplier below zero: drop that constraint and move to the minimiser on the smaller set, the
       full step of adding it run backwards (x -= u_l z, u += u_l r with z, r of the smaller set), the most
       negative first, until every multiplier is >= 0: an S-pair without starting cold */
    for (;;) {
        int l = -1;
        pcs_real most = (pcs_real)0;
        umax = (pcs_real)0;
        for (j = 0; j < qp->n_active; ++j) {
            const pcs_real a = PCS_FABS(u[j]);
            umax = a > umax ? a : umax;
        }
        for (j = 0; j < qp->n_active; ++j) {
            if ((u[j] < (-QP_FEAS_TOL * ((pcs_real)1 + umax))) && (u[j] < most)) {
                most = u[j];
                l = j;
            }
        }
        if (l < 0) {
            break;
        }
        if (*iter >= max_iter) {
            return -1;
        }
        ++(*iter);
        {
            const int p = qp->active[l];
            drop_constraint(qp, l);
            (void)step_directions(qp, p, false);
            for (k = 0; k < n; ++k) {
                x[k] -= most * z[k];
            }
            for (j = 0; j < qp->n_active; ++j) {
                u[j] += most * r[j];
            }
        }
    }
    for (j = 0; j < qp->n_active; ++j) {
        if (u[j] < 0) {
            u[j] = 0;
        }
    }
    return 0;
}

/* 1 when the warm set holds a constraint that start_warm would add to the solved problem. */
static int warm_adds(const pcs_qp_workspace *qp)
{
    int w;
    int found = 0;
    for (w = 0; (w < qp->n_warm) && (found == 0); ++w) {
        const int p = solved_index(qp, qp->warm[w]);
        if ((p >= 0) && (present(qp, p) != 0)) {
            found = 1;
        }
    }
    return found;
}

/* The dual method on the solved problem (qp->Hs, ...), warm-started from qp->warm when n_warm > 0.
   *iter counts its active-set changes against max_iter; have_l: Hs is factorised already (its Cholesky
   factor L, by pcs_qp_factor or by the bordering of add_variable).
   row_tol (>= QP_FEAS_TOL): how far a general row may be violated before it is added (bounds: QP_FEAS_TOL).
   Returns PCS_QP_RC_*. */
static int solve_dual(pcs_qp_workspace *qp, int *iter, int max_iter, bool have_l, pcs_real row_tol)
{
    pcs_real *x = qp->xs, *z = qp->z, *r = qp->r, *u = qp->u;
    const int n = qp->ns;
    bool same_p;
    int i, j, k;
    if (!have_l) {
        if (cholesky(qp) != 0) {
            return PCS_QP_RC_NOT_CONVEX;
        }
    }
    start_cold(qp, !have_l); /* (with a factorisation of its own, the first triangular solve is done) */
    for (k = 0; k < n; ++k) {
        if (!isfinite(x[k])) {
            return PCS_QP_RC_NOT_CONVEX; /* non-finite data: nothing to solve */
        }
    }
    if ((qp->n_warm > 0) && (warm_adds(qp) == 0)) {
        qp->warm_used = 1; /* nothing to add: start_warm's valid start with no constraint active */
    } else if (qp->n_warm > 0) {
        if (start_warm(qp, iter, max_iter) == 0) {
            qp->warm_used = 1;
        } else {
            start_cold(qp, false); /* (no active constraint: Q and R are empty again) */
        }
    } else {
        /* no warm set: the cold start above */
    }
    for (;;) {
        /* Step 1: the most violated constraint (rows are scaled to one unit). */
        int p = -1;
        pcs_real worst = -QP_FEAS_TOL;
        pcs_real rw;
        pcs_real sp;
        pcs_real u_plus = (pcs_real)0;
        for (i = 0; i < n; ++i) { /* bounds: absent ones are +-PCS_QP_INF, never violated */
            const pcs_real sl = x[i] - qp->lbs[i], su = qp->ubs[i] - x[i];
            if (sl < worst && !qp->is_active[i]) {
                worst = sl;
                p = i;
            }
            if (su < worst && !qp->is_active[n + i]) {
                worst = su;
                p = n + i;
            }
        }
        /* rows: slack()'s row case written out here, the QP's innermost loop (through a static inline helper
           the worst step took 0.6 % more instructions); absent rows have b = -PCS_QP_INF.  A row is taken
           if it is below both the worst bound and -row_tol (with row_tol = QP_FEAS_TOL: the worst bound). */
        rw = (worst < -row_tol) ? worst : -row_tol;
        for (i = 0; i < M1; ++i) {
            const pcs_real *c = qp->rows + i * N;
            const int len = qp->lens[i];
            pcs_real s0 = (qp->slack_free != 0) ? c[n - 1] * x[n - 1] : (pcs_real)0;
            pcs_real s1 = (pcs_real)0;
            if (qp->is_active[2 * n + i] || !(qp->bs[i] > -PCS_QP_INF)) {
                continue;
            }
            for (k = 0; k + 1 < len; k += 2) {
                s0 += c[k] * x[k];
                s1 += c[k + 1] * x[k + 1];
            }
            if (k < len) {
                s0 += c[k] * x[k];
            }
            s0 = (s0 + s1) - qp->bs[i];
            if (s0 < rw) {
                rw = s0;
                worst = s0;
                p = 2 * n + i;
            }
        }
        if (p < 0) {
            return PCS_QP_RC_OK;
        }
        sp = worst;
        same_p = false;
        /* Step 2: move until p is satisfied (full step) or blocked. */
        for (;;) {
            int q = qp->n_active, l = -1;
            pcs_real t1 = (pcs_real)0;
            pcs_real t2 = (pcs_real)0;
            pcs_real t;
            pcs_real zn;
            int have_t1 = 0, have_t2 = 0;
            if (++(*iter) > max_iter) {
                *iter = max_iter;
                return PCS_QP_RC_MAX_ITER;
            }
            zn = step_directions(qp, p, same_p); /* = |J2' n_p|^2 >= 0 in exact arithmetic */
            same_p = true; /* (w = L^-1 n_p: the same through every partial step, L does not change) */
            for (j = 0; j < q; ++j) {
                if (r[j] > 0) {
                    pcs_real tj = u[j] / r[j];
                    if (!have_t1 || tj < t1) {
                        t1 = tj;
                        l = j;
                        have_t1 = 1;
                    }
                }
            }
            if (zn > QP_EPS) {
                t2 = -sp / zn;
                have_t2 = 1;
            }
            if (!have_t1 && !have_t2) {
                return PCS_QP_RC_INFEASIBLE;
            }
            if (!have_t2) { /* dual step only: drop the blocking constraint */
                if (l < 0 || !isfinite(t1)) {
                    return PCS_QP_RC_INFEASIBLE;
                }
                for (j = 0; j < q; ++j) {
                    u[j] -= t1 * r[j];
                }
                u_plus += t1;
                drop_constraint(qp, l);
                continue;
            }
            t = (have_t1 && t1 < t2) ? t1 : t2;
            if (!isfinite(t) || (t < (pcs_real)0) || ((t != t2) && (l < 0))) {
                /* numerical breakdown (NaN/Inf data, lost positivity): no step is
                   taken and the caller falls back; never index with l < 0 */
                return PCS_QP_RC_INFEASIBLE;
            }
            for (k = 0; k < n; ++k) {
                x[k] += t * z[k];
            }
            for (j = 0; j < q; ++j) {
                u[j] -= t * r[j];
            }
            u_plus += t;
            if (t == t2) { /* full step: p becomes active */
                u[q] = u_plus;
                add_constraint(qp, p);
                break;
            }
            drop_constraint(qp, l); /* partial step */
            sp = slack(qp, p, x);
        }
    }
}

/* Set up the solved problem: the QP with the variables of qp->fixed (1: at lb, 2: at ub) fixed.  The rows
   are copied only when fixing changes them (a variable fixed inside a row, or the slack moved to another
   column); with the slack alone fixed, the typical warm start, the QP's own rows are used.  matrices = false:
   the vectors only (gs, lbs, ubs, bs), Hs, the rows and lens kept from the last call with the same fixed[]. */
static void reduce(pcs_qp_workspace *qp, bool matrices)
{
    const pcs_real *H = qp->H;
    int fx[N] = {0}; /* the fixed variables whose value is not 0 (the others shift nothing) */
    int a, j, k, r, lim, n = 0, nf = 0, first = N;
    bool gather = false;
    for (k = 0; k < N; ++k) {
        if (qp->fixed[k] == 0) {
            qp->var[n] = k;
            n++;
            qp->xfix[k] = (pcs_real)0;
        } else {
            qp->xfix[k] = (qp->fixed[k] == 1) ? qp->lb[k] : qp->ub[k];
            if (qp->xfix[k] != (pcs_real)0) {
                fx[nf] = k;
                nf++;
            }
            first = (k < first) ? k : first;
        }
    }
    qp->ns = n;
    qp->slack_free = 0;
    if (qp->fixed[N - 1] == 0) {
        qp->slack_free = 1;
    }
    lim = (n < first) ? n : first;
    if (matrices) {
        /* free variables 0 .. n-1 in their own columns (none fixed, or only the last ones): the solved
           problem's Hessian is H's leading block, which cholesky reads from H itself (no copy) */
        qp->hs_is_h = 0;
        if (lim == n) {
            qp->hs_is_h = 1;
        }
    }
    for (a = 0; a < n; ++a) {
        const int va = qp->var[a];
        const pcs_real *hc = H + va * N; /* column va of H (= row va: symmetric) */
        pcs_real *hs = qp->Hs + a * N;
        pcs_real gk = qp->g[va];
        if (matrices && (qp->hs_is_h == 0)) {
            for (j = 0; j < lim; ++j) {
                hs[j] = hc[j]; /* the free variables before the first fixed one keep their index */
            }
            for (; j < n; ++j) {
                hs[j] = hc[qp->var[j]];
            }
        }
        for (j = 0; j < nf; ++j) {
            gk += hc[fx[j]] * qp->xfix[fx[j]];
        }
        qp->gs[a] = gk;
        qp->lbs[a] = qp->lb[va];
        qp->ubs[a] = qp->ub[va];
    }
    if (matrices) { /* (otherwise the rows and lens stay as the last reduce with matrices left them) */
        gather = (qp->slack_free != 0) && (n < N); /* the slack's column moves to n - 1 */
        for (r = 0; (r < M1) && !gather; ++r) {
            gather = qp->row_len[r] > first;
        }
        qp->rows = gather ? qp->Cs : qp->C;
    }
    for (r = 0; r < M1; ++r) {
        const pcs_real *c = qp->C + r * N;
        const int len = qp->row_len[r];
        pcs_real shift = (pcs_real)0;
        int l = len;
        for (j = 0; j < nf; ++j) {
            if (fx[j] < len) {
                shift += c[fx[j]] * qp->xfix[fx[j]];
            } else if (fx[j] == N - 1) {
                shift += c[N - 1] * qp->xfix[N - 1]; /* the slack, fixed at a nonzero bound */
            } else {
                /* row r does not depend on x_fx[j] */
            }
        }
        if (gather) {
            pcs_real *cs = qp->Cs + r * N;
            l = 0;
            for (; (l < len) && (l < first); ++l) {
                cs[l] = c[l]; /* the free variables before the first fixed one keep their index */
            }
            for (a = l; (a < n) && (qp->var[a] < len); ++a) {
                cs[l] = c[qp->var[a]];
                l++;
            }
            if (qp->slack_free != 0) {
                cs[n - 1] = c[N - 1];
            }
        }
        if (matrices) {
            qp->lens[r] = l;
        }
        qp->bs[r] = (qp->b[r] > -PCS_QP_INF) ? qp->b[r] - shift : qp->b[r]; /* an absent row stays absent */
    }
}

/* Multipliers of the fixed bounds at the solved problem's solution (the QP's x already in qp->x, the
   active set still in the solved problem's numbering): a bound whose multiplier is negative beyond the
   tolerance is freed (qp->fixed[k] = 0) and leaves the warm set.  Returns how many were. */
static int free_negative_bounds(pcs_qp_workspace *qp)
{
    int j, k, freed = 0;
    for (k = 0; k < N; ++k) {
        if (qp->fixed[k] != 0) {
            /* the multiplier: the gradient of the Lagrangian along x_k without the bound, g + H x - sum u_r c_r;
               the tolerance is relative to the size of its terms */
            pcs_real s = qp->g[k];
            pcs_real size = PCS_FABS(qp->g[k]);
            int i;
            for (i = 0; i < N; ++i) {
                const pcs_real t = AT(qp->H, k, i) * qp->x[i];
                s += t;
                size += PCS_FABS(t);
            }
            for (j = 0; j < qp->n_active; ++j) {
                const int p = qp->active[j] - 2 * qp->ns;
                pcs_real t = (pcs_real)0;
                if (p >= 0) {
                    const pcs_real *c = qp->C + p * N;
                    if (k == N - 1) {
                        t = qp->u[j] * c[N - 1];
                    } else if (k < qp->row_len[p]) {
                        t = qp->u[j] * c[k];
                    } else {
                        /* row p does not depend on x_k */
                    }
                }
                s -= t;
                size += PCS_FABS(t);
            }
            if (!(((qp->fixed[k] == 1) ? s : -s) >= (-QP_FEAS_TOL * ((pcs_real)1 + size)))) {
                qp->fixed[k] = 0; /* a negative multiplier, or NaN data: the whole QP reports it */
                freed++;
            }
        }
    }
    if (freed > 0) {
        int m = 0;
        for (j = 0; j < qp->n_warm; ++j) {
            const int p = qp->warm[j];
            if ((p >= 2 * N) || ((p >= 0) && (qp->fixed[p % N] != 0))) {
                qp->warm[m] = p;
                m++;
            }
        }
        qp->n_warm = m;
    }
    return freed;
}

#ifndef PCS_FLOAT
/* Double precision only: the bordering is the Cholesky factorisation's own arithmetic with v ordered last,
   but in single precision that other order (then with J bordered too) rounded one state of the
   simplified-model loop 1.2e-6 K past its bound (inside the float QP's 1e-5, outside that loop's test
   tolerance of then, 1e-6), so the float build keeps the rebuild (docs/solver.md; not re-tried since the
   test holds the float build to the float QP's 1e-5). */
/* Append the freed variable v (not the slack) to the solved problem as its last variable, m = ns, without
   refactorising (the slack is fixed, so no column is reserved for it).  The Cholesky factor is bordered,
   H_new = [Hs h; h' eta] -> L_new = [L 0; l' delta] with l = L^-1 h and delta^2 = eta - l'l (the next pass
   starts with the thin basis from it).  The vectors lose v's fixed
   value, the rows that depend on v gain its column.  O(ns^2) instead of a new reduce and Cholesky.
   Returns -1 (the caller then rebuilds the solved problem from fixed[]) when delta^2 is not positive. */
static int add_variable(pcs_qp_workspace *qp, int v)
{
    const pcs_real *H = qp->H;
    pcs_real *Hs = qp->Hs;
    const int m = qp->ns;
    const pcs_real xo = qp->xfix[v];
    pcs_real l[N] = {0}; /* (l[k] is set before it is read: initialised for the analysers) */
    pcs_real dd = H[(v * N) + v];
    int rc = -1;
    int a;
    int k;
    int r;
    /* H[(col * N) + row] as AT(H, row, col) elsewhere, written out: the macro's index is MISRA 12.1's */
    if (m < N) {
        for (a = 0; a < m; ++a) { /* l = L^-1 h, forward substitution; h_a = H[var[a], v] */
            pcs_real t = H[(qp->var[a] * N) + v]; /* reduce's Hs(m, a): column var[a], row v */
            for (k = 0; k < a; ++k) {
                t -= Hs[(k * N) + a] * l[k];
            }
            l[a] = t / Hs[(a * N) + a];
            dd -= l[a] * l[a];
        }
        if (dd > (pcs_real)0) { /* (not: not positive definite to working precision, or NaN) */
            pcs_real gv = qp->g[v];
            dd = PCS_SQRT(dd);
            for (a = 0; a < m; ++a) {
                Hs[(a * N) + m] = l[a]; /* row m of L */
            }
            Hs[(m * N) + m] = dd;
            /* the vectors: v no longer fixed at xo.  Its own linear term carries every variable still outside
               the solved problem at its fixed value, those freed with v and not yet added included (each
               addition takes its value out of every gs of the solved problem, this one's too); xfix is 0
               inside it. */
            for (k = 0; k < N; ++k) {
                if (k != v) {
                    gv += H[(v * N) + k] * qp->xfix[k]; /* as reduce: column v, row k */
                }
            }
            for (a = 0; a < m; ++a) {
                qp->gs[a] -= H[(qp->var[a] * N) + v] * xo;
            }
            qp->gs[m] = gv;
            qp->lbs[m] = qp->lb[v];
            qp->ubs[m] = qp->ub[v];
            qp->var[m] = v;
            qp->xfix[v] = (pcs_real)0;
            /* rows: a pass on the QP's own rows (rows == C) has every row shorter than its first fixed
               variable, so no row depends on v and none changes; otherwise the rows are Cs */
            for (r = 0; (r < M1) && (qp->rows == qp->Cs); ++r) {
                if (v < qp->row_len[r]) {
                    const pcs_real c = qp->C[(r * N) + v];
                    for (k = qp->lens[r]; k < m; ++k) {
                        qp->Cs[(r * N) + k] = (pcs_real)0;
                    }
                    qp->Cs[(r * N) + m] = c;
                    qp->lens[r] = m + 1;
                    if (qp->bs[r] > -PCS_QP_INF) {
                        qp->bs[r] += c * xo;
                    }
                }
            }
            qp->ns = m + 1;
            qp->n_extended++;
            rc = 0;
        }
    }
    return rc;
}

/* After a pass whose fixed bounds were partly freed: add the freed variables to the solved problem in place
   (add_variable).  0: done, Hs holds the Cholesky factor of the new solved problem; -1: not possible (the
   slack free or freed, or a bordering that fails), the caller rebuilds it from fixed[]. */
static int extend_freed(pcs_qp_workspace *qp)
{
    int in_solved[N] = {0};
    int rc = -1;
    int a;
    int k;
    if ((qp->slack_free == 0) && (qp->fixed[N - 1] != 0)) {
        rc = 0;
        for (a = 0; a < qp->ns; ++a) {
            in_solved[qp->var[a]] = 1;
        }
        for (k = 0; (k < (N - 1)) && (rc == 0); ++k) {
            if ((qp->fixed[k] == 0) && (in_solved[k] == 0)) {
                rc = add_variable(qp, k);
            }
        }
    }
    return rc;
}
#endif

/* The solved problem's solution as the QP's x. */
static void expand_x(pcs_qp_workspace *qp)
{
    int a, k;
    for (k = 0; k < N; ++k) {
        qp->x[k] = qp->xfix[k];
    }
    for (a = 0; a < qp->ns; ++a) {
        qp->x[qp->var[a]] = qp->xs[a];
    }
}

/* The active set in the QP's numbering, the fixed bounds appended (their multipliers are not kept). */
static void expand_active(pcs_qp_workspace *qp)
{
    const int n = qp->ns;
    int j, k, m = 0;
    for (j = 0; j < qp->n_active; ++j) {
        const int p = qp->active[j];
        int full;
        if (p < n) {
            full = qp->var[p];
        } else if (p < 2 * n) {
            full = N + qp->var[p - n];
        } else {
            full = 2 * N + (p - 2 * n);
        }
        qp->active[m] = full;
        m++;
    }
    for (k = 0; k < N; ++k) {
        if (qp->fixed[k] != 0) {
            qp->active[m] = (qp->fixed[k] == 1) ? k : N + k;
            m++;
        }
    }
    qp->n_active = m;
}

/* qp->fixed from the warm set's simple bounds (the first one of a variable); returns how many. */
static int fix_warm_bounds(pcs_qp_workspace *qp)
{
    int k, w, n_fix = 0;
    if (qp->n_warm > N) {
        qp->n_warm = N; /* warm[] holds N entries */
    }
    if (qp->n_warm < 0) {
        qp->n_warm = 0;
    }
    for (k = 0; k < N; ++k) {
        qp->fixed[k] = 0;
    }
    for (w = 0; w < qp->n_warm; ++w) {
        const int p = qp->warm[w];
        if ((p >= 0) && (p < 2 * N)) {
            const int v = p % N;
            const pcs_real bound = (p < N) ? qp->lb[v] : qp->ub[v];
            if ((qp->fixed[v] == 0) && (PCS_FABS(bound) < PCS_QP_INF)) {
                qp->fixed[v] = 2;
                if (p < N) {
                    qp->fixed[v] = 1;
                }
                n_fix++;
            }
        }
    }
    return n_fix;
}

int pcs_qp_factor(pcs_qp_workspace *qp)
{
    qp->prefactored = 0;
    qp->pre_fix = fix_warm_bounds(qp);
    reduce(qp, true);
    if (cholesky(qp) != 0) {
        return -1;
    }
    qp->prefactored = 1;
    return 0;
}

/* The most changes pcs_qp_solve's work covers (a larger max_iter is this: no int overflow). */
#define PCS_QP_MAX_ITER_ANY 100000

/* Changes one pass can pay for with work units left, or -1 when not even the pass itself. */
static int affordable(int work)
{
    return (work < PCS_QP_WORK_PASS) ? -1 : (work - PCS_QP_WORK_PASS) / PCS_QP_WORK_CHANGE;
}

/* Whether another reduced pass runs: bounds still fixed, and the passes' caps and the work units allow it. */
static bool reduced_pass_left(int n_fix, int passes, int used, int work)
{
    return (n_fix > 0) && (passes < PCS_QP_REDUCED_MAX_PASSES) && (used < PCS_QP_REDUCED_MAX_ITER) &&
           (affordable(work) >= 0);
}

/* Charge a pass and its changes (at most what affordable() allowed: *work stays >= 0). */
static void charge(int *work, int changes)
{
    *work -= PCS_QP_WORK_PASS + (changes * PCS_QP_WORK_CHANGE);
}

int pcs_qp_solve(pcs_qp_workspace *qp, int max_iter)
{
    /* enough for every pass and change the caps allow */
    const int cap = ((max_iter > 0) && (max_iter < PCS_QP_MAX_ITER_ANY)) ? max_iter : PCS_QP_MAX_ITER_ANY;
    int work = ((PCS_QP_REDUCED_MAX_PASSES + 1) * PCS_QP_WORK_PASS) +
               ((PCS_QP_REDUCED_MAX_ITER + cap) * PCS_QP_WORK_CHANGE);
    return pcs_qp_solve_work(qp, max_iter, &work, (pcs_real)0);
}

int pcs_qp_solve_work(pcs_qp_workspace *qp, int max_iter, int *work, pcs_real row_tol)
{
    /* row_tol within [QP_FEAS_TOL, QP_ROW_TOL_MAX] (NaN: the QP's own): a larger one would switch rows off */
    const pcs_real tol = (row_tol > (pcs_real)QP_FEAS_TOL)
                             ? ((row_tol < (pcs_real)QP_ROW_TOL_MAX) ? row_tol : (pcs_real)QP_ROW_TOL_MAX)
                             : (pcs_real)QP_FEAS_TOL;
    int used = 0; /* changes of the reduced passes, at most PCS_QP_REDUCED_MAX_ITER */
    int iter = 0;
    int passes = 0;
    int k, rc, freed, n_fix, pay;
    /* pcs_qp_factor's work, valid for one solve: fixed[], Hs, its rows and its Cholesky factor */
    bool factored = qp->prefactored != 0;
    bool extended = false; /* extend_freed() made the next pass's solved problem and its factorisation */
    qp->prefactored = 0;
    qp->iterations = 0;
    qp->warm_used = 0;
    qp->n_fixed = 0;
    qp->n_extended = 0;
    n_fix = factored ? qp->pre_fix : fix_warm_bounds(qp);
    /* (a pass the units cannot pay for is not started; the whole QP below cannot pay either) */
    while (reduced_pass_left(n_fix, passes, used, *work)) {
        const int before = used;
        pay = used + affordable(*work);
        pay = (pay < PCS_QP_REDUCED_MAX_ITER) ? pay : PCS_QP_REDUCED_MAX_ITER;
        passes++;
        if (extended) {
            /* the solved problem and its factorisation were extended in place after the last pass */
        } else if (factored) {
            reduce(qp, false);
        } else {
            reduce(qp, true);
        }
        qp->thin = 1; /* a reduced pass: few constraints to add, the thin basis */
        rc = solve_dual(qp, &used, pay, factored || extended, tol);
        charge(work, used - before);
        factored = false;
        extended = false;
        if (rc != PCS_QP_RC_OK) {
            break; /* its budget spent, fixing made it infeasible (the slack fixed too) or it broke down */
        }
        expand_x(qp);
        freed = free_negative_bounds(qp);
        if (freed == 0) {
            expand_active(qp);
            qp->n_fixed = n_fix;
            qp->iterations = used;
            return PCS_QP_RC_OK;
        }
        n_fix -= freed;
#ifndef PCS_FLOAT
        if (reduced_pass_left(n_fix, passes, used, *work)) { /* another pass follows: with the freed variables */
            extended = extend_freed(qp) == 0;
        }
#endif
    }
    /* the whole QP, warm-started (bound by bound) from what is left of the warm set */
    pay = affordable(*work);
    if (pay < 0) {
        qp->iterations = used;
        return PCS_QP_RC_NO_WORK; /* not even the pass */
    }
    if (passes > 0) {
        factored = false;
    }
    for (k = 0; k < N; ++k) {
        qp->fixed[k] = 0;
    }
    if (factored) {
        reduce(qp, false);
    } else {
        reduce(qp, true);
    }
    qp->warm_used = 0;
    qp->thin = 0; /* the whole QP (cold, or the reduced passes failed): the full basis from the first change */
    rc = solve_dual(qp, &iter, (pay < max_iter) ? pay : max_iter, factored, tol);
    charge(work, iter);
    qp->iterations = used + iter;
    if (rc == PCS_QP_RC_OK) {
        expand_x(qp);
        expand_active(qp);
    } else if ((rc == PCS_QP_RC_MAX_ITER) && (pay < max_iter)) {
        rc = PCS_QP_RC_NO_WORK; /* the budget, not the changes cap, stopped it */
    } else {
        /* MAX_ITER (the cap), INFEASIBLE or NOT_CONVEX as solve_dual found */
    }
    return rc;
}
