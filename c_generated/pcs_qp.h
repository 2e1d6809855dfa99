/*
 * pcs_qp.h - a dense, allocation-free QP solver for the SQP backend
 * (Goldfarb-Idnani dual active-set method, Math. Programming 27, 1983).
 *
 *   minimise   1/2 x'Hx + g'x
 *   subject to lb <= x <= ub,   C x >= b   (C: PCS_QP_M1 rows, row-major)
 *
 * H must be symmetric positive definite (the SQP's Gauss-Newton Hessian
 * plus slack curvature is).  All memory is the caller's pcs_qp_workspace;
 * work is bounded by PCS_QP_MAX_ITER constraint additions/removals.
 */
#ifndef PCS_QP_H
#define PCS_QP_H

#include "pcs_mpc.h"

/* pcs_qp_solve return codes */
#define PCS_QP_RC_OK 0
#define PCS_QP_RC_MAX_ITER 1
#define PCS_QP_RC_INFEASIBLE 2
#define PCS_QP_RC_NOT_CONVEX 3

/* A bound with |value| >= PCS_QP_INF is absent. */
#define PCS_QP_INF ((pcs_real)1e19)

/* Structural row lengths of the constraint Jacobian (pcs_problem_data.c). */
extern const int pcs_g_row_len[PCS_NG];

/* Solve; a non-empty qp->warm (constraint indices) is tried as the initial
   active set and used if it is a valid start.  Returns PCS_QP_RC_*. */
int pcs_qp_solve(pcs_qp_workspace *qp, int max_iter);

#endif /* PCS_QP_H */
