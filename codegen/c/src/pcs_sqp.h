/*
 * pcs_sqp.h - memory of the fixed-iteration SQP backend (private).
 */
#ifndef PCS_SQP_H
#define PCS_SQP_H

#include "pcs_mpc.h"
#include "pcs_qp.h"

typedef struct pcs_sqp_workspace {
    pcs_real f;                      /* objective */
    pcs_real g[PCS_NG];              /* constraints (the gradient and Hessian go to the QP's g and H) */
    pcs_real jac[PCS_NG * PCS_NV];   /* constraint Jacobian scaled by D and each row's unit (pcs_g_scale),
                                        transposed (row i contiguous) */
    pcs_real D[PCS_NV];              /* variable scaling (pcs_backend_init: fixed by the calibration) */
    int row_of[2 * PCS_NG];          /* QP row of (constraint, side), -1 if none */
    int row_g[PCS_QP_M1];            /* constraint of each QP row */
    int row_side[PCS_QP_M1];         /* side (0 lower, 1 upper) of each QP row */
    pcs_real dgrad[PCS_NV * PCS_NPMEAS]; /* pcs_prepare: d grad / d p_meas at the prepared plan (column-major) */
    pcs_real dg[PCS_NG * PCS_NPMEAS];    /* pcs_prepare: d g / d p_meas */
    pcs_real p_hat[PCS_NPMEAS];          /* pcs_prepare: the measured part of p the prepared QP assumed */
    pcs_real v_prep[PCS_NV];             /* pcs_prepare: the plan the prepared QP is built at */
    int work;                        /* work units left in this call (PCS_SQP_WORK_CALL, pcs_sqp.c) */
    pcs_qp_workspace qp;             /* the QP solver's workspace */
} pcs_sqp_workspace;

/* The QP of the last SQP iteration of a workspace (evaluation tools:
   pcs.eval.qp_compare); NULL for an uninitialised workspace.  After a step
   whose evaluation failed, its H and g are that evaluation's (written in place). */
pcs_qp_workspace *pcs_sqp_last_qp(pcs_workspace *ws);

#endif /* PCS_SQP_H */
