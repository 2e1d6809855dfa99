/*
 * pcs_callback.h - the callback backend: the C step shell of pcs_mpc.h
 * around an optimiser supplied by the caller at run time.
 *
 * This is how the Python reference (CasADi nlpsol('ipopt'), backend
 * "casadi" of pcs.bindings) runs behind the very same C input checks,
 * fallback chain, clipping and outputs as the compiled backends.  Desktop
 * only: libpcs_callback is not part of the ECU deliverable (c_generated/).
 *
 * After pcs_init, attach a pcs_callback; each pcs_step with valid inputs
 * calls cb->solve with the packed NLP parameter vector p (PCS_NPARAM
 * values, layout of design/fields.py), the bounds of the calibration and
 * the warm start v (PCS_NV values), which it overwrites with its solution.
 * It returns a PCS_STATUS_* code and writes the iterations and the
 * objective.  The caller keeps *cb alive while it is attached.
 */
#ifndef PCS_CALLBACK_H
#define PCS_CALLBACK_H

#include "pcs_mpc.h"

#ifdef __cplusplus
extern "C" {
#endif

/* PCS_CDEF_BEGIN */
typedef int (*pcs_solve_fn)(void *user, const double *p, const double *lbv, const double *ubv,
                            const double *lbg, const double *ubg, double *v, int *iterations, double *cost);

typedef struct pcs_callback {
    pcs_solve_fn solve; /* the optimiser */
    void *user;         /* passed back unchanged */
} pcs_callback;

/* Sizes of the arrays passed to solve. */
int pcs_callback_sizes(int *n_param, int *n_v, int *n_g);
/* Attach (cb) or detach (NULL) the optimiser of an initialised workspace; 0 on success,
   -1 without an initialised workspace.  Without one, every solve reports SOLVER_FAILED. */
int pcs_callback_attach(pcs_workspace *ws, pcs_callback *cb);
/* PCS_CDEF_END */

#ifdef __cplusplus
}
#endif

#endif /* PCS_CALLBACK_H */
