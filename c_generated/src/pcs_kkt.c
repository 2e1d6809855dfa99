/* Copied by `pcs codegen` from codegen/c/src/pcs_kkt.c: do not edit here; edit the source and run `pcs codegen`. */
/*
 * pcs_kkt.c - dense symmetric-indefinite LDL' (Bunch-Kaufman) for the Ipopt
 * backend's KKT systems; see pcs_kkt.h.
 *
 * Storage: f is column-major n x n, only its lower triangle (row >= column)
 * is used, F(i, j) = f[i + j n].  After the factorisation column k below
 * the diagonal holds L's multipliers and the diagonal (and, for a 2x2
 * block, the entry below it) holds D, as LAPACK's DSYTF2 with UPLO = 'L'.
 */
#include <math.h>
#include <stddef.h>

#include "pcs_kkt.h"

#define F(i, j) f[(size_t)(i) + (size_t)(j) * (size_t)n]

/* Bunch-Kaufman's growth bound: (1 + sqrt(17)) / 8 */
#define PCS_KKT_ALPHA 0.6403882032022076

int pcs_kkt_order(int n, int nz, const int *irn, const int *jcn, int *perm, int *iperm, int *deg)
{
    int i, j, k;
    for (i = 0; i < n; ++i) {
        deg[i] = 0;
        perm[i] = i;
    }
    for (k = 0; k < nz; ++k) {
        if (irn[k] < 1 || irn[k] > n || jcn[k] < 1 || jcn[k] > n) {
            return k + 1;
        }
        if (irn[k] != jcn[k]) {
            ++deg[irn[k] - 1];
            ++deg[jcn[k] - 1];
        }
    }
    /* insertion sort by degree (stable: ties keep index order); n is small */
    for (i = 1; i < n; ++i) {
        const int v = perm[i];
        j = i;
        while (j > 0 && deg[perm[j - 1]] > deg[v]) {
            perm[j] = perm[j - 1];
            --j;
        }
        perm[j] = v;
    }
    for (i = 0; i < n; ++i) {
        iperm[perm[i]] = i;
    }
    return 0;
}

static void swap_real(double *x, double *y)
{
    const double t = *x;
    *x = *y;
    *y = t;
}

/* Interchange rows and columns kk and kp (kk < kp) of the trailing lower triangle, from column k on. */
static void interchange(int n, double *f, int k, int kk, int kp, int kstep)
{
    int i;
    for (i = kp + 1; i < n; ++i) {
        swap_real(&F(i, kk), &F(i, kp));
    }
    for (i = kk + 1; i < kp; ++i) {
        swap_real(&F(i, kk), &F(kp, i));
    }
    swap_real(&F(kk, kk), &F(kp, kp));
    if (kstep == 2) {
        swap_real(&F(k + 1, k), &F(kp, k));
    }
}

/* The trailing update after a 1x1 pivot at k; column k becomes L's. */
static void update_1x1(int n, double *f, int k)
{
    const double d = 1.0 / F(k, k);
    int i, j;
    for (j = k + 1; j < n; ++j) {
        const double xj = F(j, k);
        if (xj != 0.0) {
            const double t = -d * xj;
            for (i = j; i < n; ++i) {
                F(i, j) += F(i, k) * t;
            }
        }
    }
    for (i = k + 1; i < n; ++i) {
        F(i, k) *= d;
    }
}

/* The trailing update after a 2x2 pivot at k, k + 1; columns k, k + 1 become L's. */
static void update_2x2(int n, double *f, int k)
{
    double d21 = F(k + 1, k);
    const double d11 = F(k + 1, k + 1) / d21;
    const double d22 = F(k, k) / d21;
    const double t = 1.0 / (d11 * d22 - 1.0);
    int i, j;
    d21 = t / d21;
    for (j = k + 2; j < n; ++j) {
        const double xk = F(j, k);
        const double xk1 = F(j, k + 1);
        if (xk != 0.0 || xk1 != 0.0) {
            const double wk = d21 * (d11 * xk - xk1);
            const double wk1 = d21 * (d22 * xk1 - xk);
            for (i = j; i < n; ++i) {
                F(i, j) -= F(i, k) * wk + F(i, k + 1) * wk1;
            }
            F(j, k) = wk;
            F(j, k + 1) = wk1;
        }
    }
}

int pcs_kkt_factor(int n, int nz, const int *irn, const int *jcn, const double *a, const int *iperm, double *f,
                   int *ipiv, int *neg, int *zero)
{
    int i, j, k;
    *neg = 0;
    *zero = 0;
    for (k = 0; k < n * n; ++k) {
        f[k] = 0.0;
    }
    for (k = 0; k < nz; ++k) {
        int r = iperm[irn[k] - 1];
        int c = iperm[jcn[k] - 1];
        if (!isfinite(a[k])) {
            return -1;
        }
        if (r < c) {
            const int s = r;
            r = c;
            c = s;
        }
        F(r, c) += a[k];
    }
    k = 0;
    while (k < n) {
        const double absakk = fabs(F(k, k));
        double colmax = 0.0;
        int imax = k, kp, kstep = 1;
        for (i = k + 1; i < n; ++i) {
            if (fabs(F(i, k)) > colmax) {
                colmax = fabs(F(i, k));
                imax = i;
            }
        }
        if (!isfinite(absakk) || !isfinite(colmax)) {
            return -1; /* the elimination overflowed (finite entries near the range's end): no factor */
        }
        if (absakk == 0.0 && colmax == 0.0) { /* a zero column: a zero eigenvalue, nothing to eliminate */
            ipiv[k] = k + 1;
            ++*zero;
            ++k;
            continue;
        }
        if (absakk >= PCS_KKT_ALPHA * colmax) {
            kp = k;
        } else {
            double rowmax = 0.0;
            for (j = k; j < imax; ++j) {
                rowmax = fmax(rowmax, fabs(F(imax, j)));
            }
            for (j = imax + 1; j < n; ++j) {
                rowmax = fmax(rowmax, fabs(F(j, imax)));
            }
            if (!isfinite(rowmax) || !isfinite(F(imax, imax))) {
                return -1;
            }
            if (absakk >= PCS_KKT_ALPHA * colmax * (colmax / rowmax)) {
                kp = k;
            } else if (fabs(F(imax, imax)) >= PCS_KKT_ALPHA * rowmax) {
                kp = imax;
            } else {
                kp = imax;
                kstep = 2;
            }
        }
        {
            const int kk = k + kstep - 1;
            if (kp != kk) {
                interchange(n, f, k, kk, kp, kstep);
            }
        }
        if (kstep == 1) {
            const double d = F(k, k);
            ipiv[k] = kp + 1;
            if (d < 0.0) {
                ++*neg;
            }
            update_1x1(n, f, k);
        } else {
            /* A Bunch-Kaufman 2x2 block has |a_kk| < alpha^2 |a_rk|^2 / |a_rr| .. so a negative determinant:
               one positive and one negative eigenvalue (computing the determinant could underflow to 0). */
            ipiv[k] = -(kp + 1);
            ipiv[k + 1] = -(kp + 1);
            ++*neg;
            update_2x2(n, f, k);
        }
        k += kstep;
    }
    return 0;
}

void pcs_kkt_solve(int n, const double *f, const int *ipiv, const int *perm, double *b, double *w)
{
    int i, k;
    for (i = 0; i < n; ++i) {
        w[i] = b[perm[i]];
    }
    /* L D y = w, forward, interchanges as they were made */
    k = 0;
    while (k < n) {
        if (ipiv[k] > 0) {
            const int kp = ipiv[k] - 1;
            if (kp != k) {
                swap_real(&w[k], &w[kp]);
            }
            if (w[k] != 0.0) {
                for (i = k + 1; i < n; ++i) {
                    w[i] -= F(i, k) * w[k];
                }
            }
            w[k] = (F(k, k) != 0.0) ? w[k] / F(k, k) : 0.0;
            k += 1;
        } else {
            const int kp = -ipiv[k] - 1;
            double akm1k, akm1, ak, denom, bkm1, bk;
            if (kp != k + 1) {
                swap_real(&w[k + 1], &w[kp]);
            }
            for (i = k + 2; i < n; ++i) {
                w[i] -= F(i, k) * w[k] + F(i, k + 1) * w[k + 1];
            }
            akm1k = F(k + 1, k);
            akm1 = F(k, k) / akm1k;
            ak = F(k + 1, k + 1) / akm1k;
            denom = akm1 * ak - 1.0;
            bkm1 = w[k] / akm1k;
            bk = w[k + 1] / akm1k;
            w[k] = (ak * bkm1 - bk) / denom;
            w[k + 1] = (akm1 * bk - bkm1) / denom;
            k += 2;
        }
    }
    /* L' x = y, backward */
    k = n - 1;
    while (k >= 0) {
        double s = 0.0;
        for (i = k + 1; i < n; ++i) {
            s += F(i, k) * w[i];
        }
        w[k] -= s;
        if (ipiv[k] > 0) {
            const int kp = ipiv[k] - 1;
            if (kp != k) {
                swap_real(&w[k], &w[kp]);
            }
            k -= 1;
        } else {
            const int kp = -ipiv[k] - 1;
            double s1 = 0.0;
            for (i = k + 1; i < n; ++i) {
                s1 += F(i, k - 1) * w[i];
            }
            w[k - 1] -= s1;
            if (kp != k) {
                swap_real(&w[k], &w[kp]);
            }
            k -= 2;
        }
    }
    for (i = 0; i < n; ++i) {
        b[perm[i]] = w[i];
    }
}
