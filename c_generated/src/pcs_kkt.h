/* Copied by `pcs codegen` from codegen/c/src/pcs_kkt.h: do not edit here; edit the source and run `pcs codegen`. */
/*
 * pcs_kkt.h - a dense symmetric-indefinite LDL' factorisation for the Ipopt
 * backend's KKT systems (Bunch-Kaufman partial pivoting: J. R. Bunch and
 * L. Kaufman, Math. Comp. 31, 1977; the same pivot rule and the same
 * product form of the factor as LAPACK's DSYTF2/DSYTRS, written here so
 * that zero multipliers are skipped).  Private.
 *
 * Ipopt's augmented system for this problem is small (PCS_NV variables plus
 * two rows per inequality: 80 rows) and mostly structural zeros: a slack
 * row couples to one constraint row only, a constraint row to a few
 * variables.  Factorised densely in an order of increasing degree (slacks,
 * then constraint rows, then the variables), the eliminations touch only
 * the few nonzero multipliers until the small dense block of the variables
 * is reached.  The inertia (the count of negative and zero pivots) is what
 * Ipopt's inertia correction needs.
 *
 * All memory is the caller's: the factor (n*n reals), the pivot record
 * (n ints) and the ordering (2n ints).  No allocation, no global state.
 */
#ifndef PCS_KKT_H
#define PCS_KKT_H

/* The elimination order from a symmetric matrix's pattern (1-based triplets, either triangle, duplicates
   allowed): increasing count of off-diagonal entries, ties in index order.  perm[p] is the row eliminated
   p-th, iperm its inverse; deg (n ints) is scratch.  Returns 0, or k + 1 for the first triplet k whose
   index is outside 1..n. */
/* The largest order the dense factor serves (its n * n reals: 32 MB); larger systems are refused. */
#define PCS_KKT_MAX_N 2000

int pcs_kkt_order(int n, int nz, const int *irn, const int *jcn, int *perm, int *iperm, int *deg);

/* Assemble the triplets' values (summed where they repeat) into the dense lower triangle of the permuted
   matrix, column-major in f (n*n), and factorise it in place: P A P' = L D L' with D of 1x1 and 2x2
   blocks, ipiv as LAPACK's DSYTRF (1-based: > 0 a 1x1 block and the row it was swapped with, < 0 both
   rows of a 2x2 block).  *neg and *zero receive the counts of negative and zero eigenvalues of D (and so
   of A).  Returns 0, or -1 when a value is not finite or the elimination overflows (no usable factor).
   n * n must fit an int (the caller checks: PCS_KKT_MAX_N). */
int pcs_kkt_factor(int n, int nz, const int *irn, const int *jcn, const double *a, const int *iperm, double *f,
                   int *ipiv, int *neg, int *zero);

/* Solve A x = b with the factor of pcs_kkt_factor: b (n) is overwritten by x; w (n) is scratch.  A zero
   pivot's component is set to 0 (the system is singular: Ipopt does not ask for it). */
void pcs_kkt_solve(int n, const double *f, const int *ipiv, const int *perm, double *b, double *w);

#endif /* PCS_KKT_H */
