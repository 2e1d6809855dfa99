/*
 * pcs_callback.c - the callback backend (pcs_callback.h): the common step
 * shell of pcs_common.c with the optimiser supplied by the caller.
 */
#include <stddef.h>

#include "pcs_callback.h"
#include "pcs_internal.h"

#ifdef PCS_FLOAT
#error "the callback backend is double precision only"
#endif

const char pcs_backend_id[] = "callback";

int pcs_backend_init(pcs_ws *w)
{
    w->solver = NULL; /* attached after pcs_init */
    return 0;
}

int pcs_backend_solve(pcs_ws *w, pcs_real *v, int *iterations, pcs_real *cost)
{
    const pcs_callback *cb = (const pcs_callback *)w->solver;
    *iterations = 0;
    *cost = 0.0;
    if (cb == NULL || cb->solve == NULL) {
        return PCS_STATUS_SOLVER_FAILED;
    }
    return cb->solve(cb->user, w->p, w->lbv, w->ubv, w->lbg, w->ubg, v, iterations, cost);
}

void pcs_backend_forget(pcs_ws *w)
{
    (void)w;
}

void pcs_backend_free(pcs_ws *w)
{
    w->solver = NULL;
}

int pcs_callback_sizes(int *n_param, int *n_v, int *n_g)
{
    if (n_param != NULL) {
        *n_param = PCS_NPARAM;
    }
    if (n_v != NULL) {
        *n_v = PCS_NV;
    }
    if (n_g != NULL) {
        *n_g = PCS_NG;
    }
    return 0;
}

int pcs_callback_attach(pcs_workspace *ws, pcs_callback *cb)
{
    if (ws == NULL || !pcs_is_initialised(PCS_WS(ws))) {
        return -1;
    }
    PCS_WS(ws)->solver = cb;
    return 0;
}

/* No prepare/feedback split in this backend: pcs_prepare stores the preview only
   (PCS_STATUS_NOT_PREPARED) and pcs_feedback solves the whole step. */
int pcs_backend_prepare(pcs_ws *ws, pcs_real *v, int *iterations)
{
    (void)ws;
    (void)v;
    *iterations = 0;
    return -1;
}

int pcs_backend_feedback(pcs_ws *ws, pcs_real *v, int *iterations, pcs_real *cost)
{
    return pcs_backend_solve(ws, v, iterations, cost); /* not reached: pcs_backend_prepare never succeeds */
}
