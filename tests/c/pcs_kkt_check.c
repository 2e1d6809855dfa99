/*
 * pcs_kkt_check.c - drives c_generated/src/pcs_kkt.c (the Ipopt backend's
 * dense LDL') on matrices given on stdin, for tests/test_kkt.py.
 *
 * Input, repeated until end of file:
 *   n nz
 *   nz lines "i j value" (1-based, either triangle, repeats summed)
 *   n right-hand-side values
 * Output per matrix, four lines: "rc neg zero"; the n solution values; the order perm (0-based); the
 * pivot record ipiv (LAPACK's convention, 1-based) -- rc: pcs_kkt_order's, then pcs_kkt_factor's return
 * code; no solve unless both are 0.
 */
#include <stdio.h>
#include <stdlib.h>

#include "pcs_kkt.h"

int main(void)
{
    int n, nz;
    while (scanf("%d %d", &n, &nz) == 2) {
        int *irn, *jcn, *perm, *iperm, *deg, *ipiv, k, rc, neg = 0, zero = 0;
        double *a, *f, *b, *w;
        if (n < 1 || nz < 0) {
            fprintf(stderr, "pcs_kkt_check: bad sizes n=%d nz=%d\n", n, nz);
            return 2;
        }
        irn = malloc((size_t)nz * sizeof *irn + 1);
        jcn = malloc((size_t)nz * sizeof *jcn + 1);
        a = malloc((size_t)nz * sizeof *a + 1);
        perm = malloc((size_t)n * sizeof *perm);
        iperm = malloc((size_t)n * sizeof *iperm);
        deg = malloc((size_t)n * sizeof *deg);
        ipiv = malloc((size_t)n * sizeof *ipiv);
        f = malloc((size_t)n * (size_t)n * sizeof *f);
        b = malloc((size_t)n * sizeof *b);
        w = malloc((size_t)n * sizeof *w);
        if (!irn || !jcn || !a || !perm || !iperm || !deg || !ipiv || !f || !b || !w) {
            fprintf(stderr, "pcs_kkt_check: out of memory\n");
            return 2;
        }
        for (k = 0; k < nz; ++k) {
            if (scanf("%d %d %lf", &irn[k], &jcn[k], &a[k]) != 3) {
                fprintf(stderr, "pcs_kkt_check: triplet %d unreadable\n", k + 1);
                return 2;
            }
        }
        for (k = 0; k < n; ++k) {
            if (scanf("%lf", &b[k]) != 1) {
                fprintf(stderr, "pcs_kkt_check: right-hand side %d unreadable\n", k + 1);
                return 2;
            }
        }
        rc = pcs_kkt_order(n, nz, irn, jcn, perm, iperm, deg);
        if (rc == 0) {
            rc = pcs_kkt_factor(n, nz, irn, jcn, a, iperm, f, ipiv, &neg, &zero);
        }
        printf("%d %d %d\n", rc, neg, zero);
        if (rc == 0) {
            pcs_kkt_solve(n, f, ipiv, perm, b, w);
        }
        for (k = 0; k < n; ++k) {
            printf("%s%.17g", k ? " " : "", rc == 0 ? b[k] : 0.0);
        }
        printf("\n");
        for (k = 0; k < n; ++k) {
            printf("%s%d", k ? " " : "", rc == 0 ? perm[k] : 0);
        }
        printf("\n");
        for (k = 0; k < n; ++k) {
            printf("%s%d", k ? " " : "", rc == 0 ? ipiv[k] : 0);
        }
        printf("\n");
        free(irn); free(jcn); free(a); free(perm); free(iperm); free(deg); free(ipiv); free(f); free(b); free(w);
    }
    return 0;
}
