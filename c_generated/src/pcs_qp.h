/* Copied by `pcs codegen` from codegen/c/src/pcs_qp.h: do not edit here; edit the source and run `pcs codegen`. */
/*
 * pcs_qp.h - a dense, allocation-free QP solver for the SQP backend
 * (Goldfarb-Idnani dual active-set method, Math. Programming 27, 1983).
 * Private.
 *
 *   minimise   1/2 x'Hx + g'x
 *   subject to lb <= x <= ub,   C x >= b   (C: PCS_QP_M1 rows, row-major)
 *
 * H must be symmetric positive definite (the SQP's Gauss-Newton Hessian
 * plus slack curvature is).  All memory is the caller's pcs_qp_workspace;
 * work is bounded by the changes cap (max_iter) and the reduced passes' caps
 * below.
 *
 * Warm start: the simple bounds of the warm set are not added one by one
 * but eliminated -- their variables are fixed at the bound and the dual
 * method runs on the smaller QP of the others (its rows warm-started); the
 * result is the QP's solution when every fixed bound's multiplier is >= 0,
 * otherwise the bounds with a negative multiplier are freed and the smaller
 * QP solved again (at most PCS_QP_REDUCED_MAX_PASSES passes); in double
 * precision the freed variables are appended to that QP and its Cholesky
 * factor bordered, O(n^2), instead of rebuilt.  The reduced passes keep the
 * active normals' thin QR factor (L^-1 N = Q R) and never form J = L^-T;
 * the whole QP forms J at its first change (pcs_qp.c); a QP whose
 * unconstrained minimiser on the free variables is its solution is solved
 * from the Cholesky factor alone.
 */
#ifndef PCS_QP_H
#define PCS_QP_H

#include "pcs_problem.h"
#include "pcs_real.h"

/* pcs_qp_solve return codes */
#define PCS_QP_RC_OK 0
#define PCS_QP_RC_MAX_ITER 1
#define PCS_QP_RC_INFEASIBLE 2
#define PCS_QP_RC_NOT_CONVEX 3
#define PCS_QP_RC_NO_WORK 4 /* pcs_qp_solve_work: its work budget ran out (a cap, like MAX_ITER) */

/* The passes on the reduced QP (the warm set's bounds fixed) in one solve: at most PCS_QP_REDUCED_MAX_PASSES
   of them, spending at most PCS_QP_REDUCED_MAX_ITER changes together, before the whole QP is solved with its
   own max_iter.  A solve therefore makes at most PCS_QP_REDUCED_MAX_ITER + max_iter changes and at most
   PCS_QP_REDUCED_MAX_PASSES + 1 factorisations. */
#define PCS_QP_REDUCED_MAX_ITER 12
#define PCS_QP_REDUCED_MAX_PASSES 3

/* Work units (one unit: about 100 instructions) that pcs_qp_solve_work charges: per pass of the dual
   method (reduce, factorise, form J = L^-T when the pass needs it, start) and per active-set change.  Each is an upper estimate of
   its callgrind cost on this problem's sizes, so the units charged bound the work done (docs/reliability.md,
   "The work bound per call"). */
#define PCS_QP_WORK_PASS 130
#define PCS_QP_WORK_CHANGE 64

/* A bound with |value| >= PCS_QP_INF is absent. */
#define PCS_QP_INF ((pcs_real)1e19)

/* Workspace of the dense QP solver. */
/* PCS_CDEF_BEGIN (pcs.eval.qp_compare reads the struct) */
typedef struct pcs_qp_workspace {
    /* in: the QP (not modified by the solve) */
    pcs_real H[PCS_QP_N * PCS_QP_N];     /* Hessian (column-major) */
    pcs_real g[PCS_QP_N];                /* linear term */
    pcs_real lb[PCS_QP_N];               /* variable bounds */
    pcs_real ub[PCS_QP_N];
    pcs_real C[PCS_QP_M1 * PCS_QP_N];    /* one-sided rows C x >= b (row-major) */
    pcs_real b[PCS_QP_M1];
    int row_len[PCS_QP_M1];              /* row r is zero in columns [row_len[r], PCS_QP_N - 1) */
    pcs_real x[PCS_QP_N];                /* out: solution */
    /* The problem the dual method solves: the QP itself, or the QP on the variables that the
       warm start's bounds leave free, the others fixed at those bounds (its variable k is the
       QP's variable var[k]; rows compacted to its columns, the slack last if it is free). */
    pcs_real Hs[PCS_QP_N * PCS_QP_N];    /* its Hessian, factorised in place (with hs_is_h: the factor alone) */
    pcs_real gs[PCS_QP_N];
    pcs_real lbs[PCS_QP_N];
    pcs_real ubs[PCS_QP_N];
    pcs_real Cs[PCS_QP_M1 * PCS_QP_N];   /* its rows when they differ from the QP's */
    const pcs_real *rows;                /* its rows: Cs, or C itself */
    pcs_real bs[PCS_QP_M1];
    pcs_real xs[PCS_QP_N];               /* its solution */
    pcs_real xfix[PCS_QP_N];             /* value of a fixed variable */
    int lens[PCS_QP_M1];                 /* its row r is zero in columns [lens[r], ns - 1) */
    int var[PCS_QP_N];
    int fixed[PCS_QP_N];                 /* per QP variable: 0 free, 1 at its lower bound, 2 at its upper */
    int ns;                              /* its number of variables */
    int hs_is_h;                         /* 1: its Hessian is H's leading ns x ns block, which the
                                            factorisation reads from H (Hs then holds only the factor) */
    int slack_free;                      /* 1: its last variable is the QP's last (the slack) */
    pcs_real J[PCS_QP_N * PCS_QP_N];     /* the basis: Q of L^-1 N = Q R (thin, column j for active constraint j),
                                            or Goldfarb and Idnani's J = L^-T [Q Q2] (full); rows >= ns zero */
    pcs_real R[PCS_QP_N * PCS_QP_N];     /* upper-triangular factor of the active normals */
    pcs_real w[PCS_QP_N];                /* L^-1 n_p of the constraint being added */
    pcs_real y[PCS_QP_N];                /* w - Q Q'w */
    pcs_real d[PCS_QP_N];                /* Q'w */
    pcs_real z[PCS_QP_N];
    pcs_real r[PCS_QP_N];
    pcs_real u[PCS_QP_N + 1];            /* multipliers of the active set */
    int active[PCS_QP_N + 1];            /* active constraint indices (out: of the QP, fixed bounds included) */
    int is_active[2 * PCS_QP_N + PCS_QP_M1]; /* flags per one-sided constraint */
    int n_active;
    int full;                            /* 1: the basis is the full J, 0: the thin Q */
    int thin;                            /* 1: the pass keeps the thin basis (a reduced pass), 0: it switches */
    int warm[PCS_QP_N];                  /* in: constraints to start active (warm start); the solve drops the
                                            bounds it had to free */
    int n_warm;                          /* in: their number (0: cold start) */
    int warm_used;                       /* out: 1 if the warm start was a valid start */
    int n_fixed;                         /* out: variables fixed at a warm bound in the solve that ended */
    int n_extended;                      /* out: freed bounds' variables added to a reduced pass's problem in
                                            place, its factorisation bordered instead of redone (double only) */
    int iterations;                      /* out: active-set changes of the last solve */
    int prefactored;                     /* 1: pcs_qp_factor ran on this H, C, bounds and warm set (one solve) */
    int pre_fix;                         /* pcs_qp_factor: the warm bounds it fixed */
} pcs_qp_workspace;
/* PCS_CDEF_END */

/* Structural row lengths of the constraint Jacobian (pcs_problem_data.c). */
extern const int pcs_g_row_len[PCS_NG];

/* Solve; a non-empty qp->warm (constraint indices) is tried as the initial
   active set and used if it is a valid start.  Returns PCS_QP_RC_*. */
int pcs_qp_solve(pcs_qp_workspace *qp, int max_iter);

/* pcs_qp_solve within a work budget: *work (units, PCS_QP_WORK_*) is what is left, and each pass and
   each change is charged to it before it runs.  A pass or change it cannot pay for is not started: the
   solve returns PCS_QP_RC_NO_WORK.  *work is never driven below 0.
   row_tol: the feasibility tolerance of the general rows (in the rows' scaled units); 0, anything below the
   QP's own (1e-9 in double, 1e-5 in single precision) or NaN means the QP's own, above 1e-3 it is taken as
   1e-3.  The simple bounds and the multipliers keep the QP's tolerance.  pcs_feedback passes 1e-6: its QP
   is a first-order correction, whose own error is far above 1e-9. */
int pcs_qp_solve_work(pcs_qp_workspace *qp, int max_iter, int *work, pcs_real row_tol);

/* The part of a solve that depends on H, C, the bounds and the warm set only: fix the warm
   set's bounds, reduce and factorise.  The next pcs_qp_solve starts from it if
   only g and b changed in between (the caller's promise; anyone who rewrites H, C, lb, ub
   or warm[] clears qp->prefactored).  0, or -1 when the reduced Hessian is not positive
   definite (the solve then finds it again and reports it). */
int pcs_qp_factor(pcs_qp_workspace *qp);

#endif /* PCS_QP_H */
