/* Copied by `pcs codegen` from codegen/c/src/pcs_qp.c: do not edit here; edit the source and run `pcs codegen`. */
/*
 * pcs_qp.c - Goldfarb-Idnani dual active-set QP, dense, fixed sizes.
 *
 * Notation (Goldfarb & Idnani 1983): H = L L', J = L^-T so that
 * J J' = H^-1; for the active normals N, J'N = [R; 0] with R upper
 * triangular.  Each iteration picks the most violated constraint p and
 * moves primal x along z = J2 J2' n_p and the multipliers u along
 * r = R^-1 J1' n_p, adding p (full step) or dropping a blocking active
 * constraint (partial step).  Constraints are one-sided, c'x >= b:
 * (a general row r has nonzeros in columns [0, row_len[r]) and in the
 * last column only: the SQP's state rows are causal in the inputs and
 * the last variable is the slack)
 *   index i < n        : x_i >= lb_i
 *   index n <= i < 2n  : -x_(i-n) >= -ub_(i-n)
 *   index 2n + r       : C_r x >= b_r
 * No allocation, no recursion, no I/O; the loop is capped by max_iter.
 */
#include <math.h>

#include "pcs_qp.h"

#define N PCS_QP_N
#define MTOT (2 * PCS_QP_N + PCS_QP_M1)

#ifdef PCS_FLOAT
/* QP_EPS bounds |J2' n_p|^2, the step's curvature along a new constraint.  Single precision rounds it with
   an absolute error of about 1e-11 (21-term dot products of unit rows); 1e-6 rejected true steps of 1e-7 to
   1e-6 as "dependent", declaring 17 % of random in-range cold steps infeasible although the slack keeps
   every QP feasible (docs/reliability.md, "sqp-float on random in-range steps"). */
#define QP_EPS 1e-9f
#define QP_FEAS_TOL 1e-5f
#else
#define QP_EPS 1e-12
#define QP_FEAS_TOL 1e-9
#endif

/* Column-major n x n access. */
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

/* Does constraint i exist (finite bound)? */
static int present(const pcs_qp_workspace *qp, int i)
{
    if (i < N) {
        return qp->lb[i] > -PCS_QP_INF;
    }
    if (i < 2 * N) {
        return qp->ub[i - N] < PCS_QP_INF;
    }
    return qp->b[i - 2 * N] > -PCS_QP_INF;
}

/* Slack c_i'x - b_i of constraint i at x. */
static pcs_real slack(const pcs_qp_workspace *qp, int i, const pcs_real *x)
{
    if (i < N) {
        return x[i] - qp->lb[i];
    }
    if (i < 2 * N) {
        return qp->ub[i - N] - x[i - N];
    }
    {
        const int r = i - 2 * N;
        const pcs_real *c = qp->C + r * N;
        const int len = qp->row_len[r];
        pcs_real s0 = (pcs_real)0;
        pcs_real s1 = (pcs_real)0;
        int k;
        for (k = 0; k + 1 < len; k += 2) {
            s0 += c[k] * x[k];
            s1 += c[k + 1] * x[k + 1];
        }
        if (k < len) {
            s0 += c[k] * x[k];
        }
        return s0 + s1 + c[N - 1] * x[N - 1] - qp->b[r];
    }
}

/* out = J' c_i (the normal of constraint i in the J basis). */
static void jt_normal(const pcs_qp_workspace *qp, int i, pcs_real *out)
{
    int j, k;
    if (i < 2 * N) {
        int row = i < N ? i : i - N;
        pcs_real sign = i < N ? (pcs_real)1 : (pcs_real)-1;
        for (j = 0; j < N; ++j) {
            out[j] = sign * AT(qp->J, row, j);
        }
        return;
    }
    {
        const int r = i - 2 * N;
        const pcs_real *c = qp->C + r * N;
        const int len = qp->row_len[r];
        for (j = 0; j < N; ++j) {
            const pcs_real *col = qp->J + j * N;
            pcs_real s0 = col[N - 1] * c[N - 1];
            pcs_real s1 = (pcs_real)0;
            for (k = 0; k + 1 < len; k += 2) {
                s0 += col[k] * c[k];
                s1 += col[k + 1] * c[k + 1];
            }
            if (k < len) {
                s0 += col[k] * c[k];
            }
            out[j] = s0 + s1;
        }
    }
}

/* c_i' z */
static pcs_real normal_dot(const pcs_qp_workspace *qp, int i, const pcs_real *z)
{
    if (i < N) {
        return z[i];
    }
    if (i < 2 * N) {
        return -z[i - N];
    }
    {
        const int r = i - 2 * N;
        const pcs_real *c = qp->C + r * N;
        const int len = qp->row_len[r];
        pcs_real s = c[N - 1] * z[N - 1];
        int k;
        for (k = 0; k < len; ++k) {
            s += c[k] * z[k];
        }
        return s;
    }
}

/* Cholesky H = L L' in place (lower triangle, column-major, left-looking
   with contiguous column updates).  0 on success. */
static int cholesky(pcs_qp_workspace *qp)
{
    pcs_real *H = qp->H;
    int i, j, k;
    for (j = 0; j < N; ++j) {
        pcs_real *cj = H + j * N;
        pcs_real piv;
        for (k = 0; k < j; ++k) {
            const pcs_real *ck = H + k * N;
            const pcs_real a = ck[j];
            for (i = j; i < N; ++i) {
                cj[i] -= ck[i] * a;
            }
        }
        if (!(cj[j] > 0)) {
            return -1;
        }
        piv = PCS_SQRT(cj[j]);
        for (i = j; i < N; ++i) {
            cj[i] /= piv;
        }
    }
    return 0;
}

/* J = L^-T (columns of J are the rows of L^-1):
   J[:,i] = (e_i - sum_{k<i} L[i,k] J[:,k]) / L[i,i]; J[:,k] is zero below row k.
   Then the unconstrained minimiser x = -J J' g; no constraint active. */
static void start_cold(pcs_qp_workspace *qp)
{
    const pcs_real *H = qp->H;
    pcs_real *J = qp->J, *x = qp->x, *d = qp->d;
    int i, j, k;
    for (i = 0; i < N; ++i) {
        pcs_real *ji = J + i * N;
        const pcs_real inv = 1 / AT(H, i, i);
        for (k = 0; k < N; ++k) {
            ji[k] = 0;
        }
        ji[i] = 1;
        for (k = 0; k < i; ++k) {
            const pcs_real *jk = J + k * N;
            const pcs_real a = AT(H, i, k);
            int r;
            for (r = 0; r <= k; ++r) {
                ji[r] -= a * jk[r];
            }
        }
        for (k = 0; k <= i; ++k) {
            ji[k] *= inv;
        }
    }
    for (j = 0; j < N; ++j) { /* d = J' g (J upper triangular) */
        pcs_real s = (pcs_real)0;
        for (k = 0; k <= j; ++k) {
            s += AT(J, k, j) * qp->g[k];
        }
        d[j] = s;
    }
    for (k = 0; k < N; ++k) {
        x[k] = 0;
    }
    for (j = 0; j < N; ++j) { /* x = -J d, column by column */
        const pcs_real *col = J + j * N;
        for (k = 0; k <= j; ++k) {
            x[k] -= col[k] * d[j];
        }
    }
    qp->n_active = 0;
    for (i = 0; i < MTOT; ++i) {
        qp->is_active[i] = 0;
    }
}

/* Add constraint p (with d = J' n_p): rotate d[q+1..n-1] into d[q]. */
static void add_constraint(pcs_qp_workspace *qp, int p)
{
    pcs_real *J = qp->J, *d = qp->d;
    int q = qp->n_active;
    int j, k;
    for (j = N - 1; j > q; --j) {
        pcs_real h = hypot_r(d[j - 1], d[j]);
        pcs_real c, s;
        if (h == (pcs_real)0) {
            continue;
        }
        c = d[j - 1] / h;
        s = d[j] / h;
        d[j - 1] = h;
        d[j] = 0;
        for (k = 0; k < N; ++k) {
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

/* Drop the l-th active constraint; restore R upper triangular by Givens. */
static void drop_constraint(pcs_qp_workspace *qp, int l)
{
    pcs_real *J = qp->J, *R = qp->R;
    int q = qp->n_active;
    int j, k;
    qp->is_active[qp->active[l]] = 0;
    for (j = l; j < q - 1; ++j) {
        qp->active[j] = qp->active[j + 1];
        qp->u[j] = qp->u[j + 1];
        for (k = 0; k < N; ++k) {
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
        for (k = 0; k < N; ++k) {
            pcs_real a = AT(J, k, j), b = AT(J, k, j + 1);
            AT(J, k, j) = c * a + s * b;
            AT(J, k, j + 1) = -s * a + c * b;
        }
    }
    qp->n_active = q - 1;
}

/* z = J2 d2 (columns q..n-1), r = R^-1 d1 for the current d. */
static void directions(pcs_qp_workspace *qp)
{
    const int q = qp->n_active;
    pcs_real *z = qp->z, *r = qp->r;
    const pcs_real *d = qp->d;
    int j, k;
    for (k = 0; k < N; ++k) {
        z[k] = 0;
    }
    for (j = q; j < N; ++j) {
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

/* Warm start: make the constraints of qp->warm active one by one (each a
   Goldfarb-Idnani full step, whatever the sign of its multiplier), giving
   the minimiser on that set with its multipliers.  It is a valid start
   (an "S-pair") only if every multiplier is >= 0; otherwise return -1 and
   the caller starts cold.  Skips absent or dependent constraints. */
static int start_warm(pcs_qp_workspace *qp, int *iter, int max_iter)
{
    pcs_real *x = qp->x, *z = qp->z, *r = qp->r, *u = qp->u;
    pcs_real umax = (pcs_real)0;
    int w, j, k;
    for (w = 0; w < qp->n_warm && qp->n_active < N; ++w) {
        const int p = qp->warm[w];
        const int q = qp->n_active;
        pcs_real zn, t;
        if (p < 0 || p >= MTOT || qp->is_active[p] || !present(qp, p)) {
            continue;
        }
        if (++(*iter) > max_iter) {
            return -1;
        }
        jt_normal(qp, p, qp->d);
        directions(qp);
        zn = normal_dot(qp, p, z);
        if (!(zn > QP_EPS)) {
            continue; /* dependent on the constraints already active (or NaN) */
        }
        t = -slack(qp, p, x) / zn;
        if (!isfinite(t)) {
            return -1;
        }
        for (k = 0; k < N; ++k) {
            x[k] += t * z[k];
        }
        for (j = 0; j < q; ++j) {
            u[j] -= t * r[j];
        }
        u[q] = t;
        add_constraint(qp, p);
    }
    for (j = 0; j < qp->n_active; ++j) {
        const pcs_real a = PCS_FABS(u[j]);
        umax = a > umax ? a : umax;
    }
    for (j = 0; j < qp->n_active; ++j) {
        if (u[j] < (-QP_FEAS_TOL * ((pcs_real)1 + umax))) {
            return -1;
        }
        if (u[j] < 0) {
            u[j] = 0;
        }
    }
    return 0;
}

int pcs_qp_solve(pcs_qp_workspace *qp, int max_iter)
{
    pcs_real *x = qp->x, *d = qp->d, *z = qp->z, *r = qp->r, *u = qp->u;
    int i, j, k;
    int iter = 0;
    qp->iterations = 0;
    qp->warm_used = 0;
    if (cholesky(qp) != 0) {
        return PCS_QP_RC_NOT_CONVEX;
    }
    start_cold(qp);
    for (k = 0; k < N; ++k) {
        if (!isfinite(x[k])) {
            return PCS_QP_RC_NOT_CONVEX; /* non-finite data: nothing to solve */
        }
    }
    if (qp->n_warm > 0) {
        if (start_warm(qp, &iter, max_iter) == 0) {
            qp->warm_used = 1;
        } else {
            start_cold(qp); /* J was rotated: rebuild it from L */
        }
    }
    for (;;) {
        /* Step 1: the most violated constraint (rows are scaled to one unit). */
        int p = -1;
        pcs_real worst = -QP_FEAS_TOL;
        pcs_real sp;
        pcs_real u_plus = (pcs_real)0;
        for (i = 0; i < N; ++i) { /* bounds: absent ones are +-PCS_QP_INF, never violated */
            const pcs_real sl = x[i] - qp->lb[i], su = qp->ub[i] - x[i];
            if (sl < worst && !qp->is_active[i]) {
                worst = sl;
                p = i;
            }
            if (su < worst && !qp->is_active[N + i]) {
                worst = su;
                p = N + i;
            }
        }
        for (i = 2 * N; i < MTOT; ++i) {
            pcs_real s;
            if (qp->is_active[i] || !present(qp, i)) {
                continue;
            }
            s = slack(qp, i, x);
            if (s < worst) {
                worst = s;
                p = i;
            }
        }
        if (p < 0) {
            qp->iterations = iter;
            return PCS_QP_RC_OK;
        }
        sp = worst;
        /* Step 2: move until p is satisfied (full step) or blocked. */
        for (;;) {
            int q = qp->n_active, l = -1;
            pcs_real t1 = (pcs_real)0;
            pcs_real t2 = (pcs_real)0;
            pcs_real t;
            pcs_real zn;
            int have_t1 = 0, have_t2 = 0;
            if (++iter > max_iter) {
                qp->iterations = iter - 1;
                return PCS_QP_RC_MAX_ITER;
            }
            jt_normal(qp, p, d);
            directions(qp);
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
            zn = normal_dot(qp, p, z); /* = |J2' n_p|^2 >= 0 in exact arithmetic */
            if (zn > QP_EPS) {
                t2 = -sp / zn;
                have_t2 = 1;
            }
            if (!have_t1 && !have_t2) {
                qp->iterations = iter;
                return PCS_QP_RC_INFEASIBLE;
            }
            if (!have_t2) { /* dual step only: drop the blocking constraint */
                if (l < 0 || !isfinite(t1)) {
                    qp->iterations = iter;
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
                qp->iterations = iter;
                return PCS_QP_RC_INFEASIBLE;
            }
            for (k = 0; k < N; ++k) {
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
