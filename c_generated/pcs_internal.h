/*
 * pcs_internal.h - declarations shared by the controller's C sources.
 * Not part of the public API (that is pcs_mpc.h alone).
 */
#ifndef PCS_INTERNAL_H
#define PCS_INTERNAL_H

#include "pcs_mpc.h"

/* The generated functions use casadi_real: it must be pcs_real in every build. */
#ifdef PCS_FLOAT
#ifndef casadi_real
#define casadi_real float
#endif
#endif

/* Calibration magnitude limits checked by pcs_init (mirrored in
   pcs.design.problem.check_calibration). */
#define PCS_CALIB_ABS_MAX 1e9
#define PCS_GAMMA_MAX 1e3

/* Problem data written by the code generator (pcs_problem_data.c). */
extern const int pcs_jac_row[PCS_NNZ_JAC];
extern const int pcs_jac_col[PCS_NNZ_JAC];
extern const int pcs_hess_row[PCS_NNZ_HESS];
extern const int pcs_hess_col[PCS_NNZ_HESS];
extern const pcs_calibration pcs_calibration_default;
extern const double pcs_range_lo[PCS_NRANGE];
extern const double pcs_range_hi[PCS_NRANGE];
extern const char *const pcs_status_messages[PCS_NSTATUS];
extern const double pcs_ipopt_tol;
extern const int pcs_ipopt_max_iter;
extern const pcs_real pcs_g_scale[PCS_NG];
extern const double pcs_sqp_step_tol;
extern const double pcs_safe_rule[6];

/* Common helpers (pcs_common.c). */
void pcs_fill_bounds(pcs_workspace *ws);
int pcs_eval_predict(pcs_workspace *ws, const pcs_real *v, pcs_real *t_evap, pcs_real *w_bl,
                     pcs_real *dacp, pcs_real *paper_cost);

/*
 * The backend: one optimiser behind the common step logic.  Each backend
 * source (pcs_ipopt.c, ...) defines these.
 *   pcs_backend_init : after the calibration is accepted; 0 on success.
 *   pcs_backend_solve: solve from the guess in v (overwritten with the
 *                      solution); returns a PCS_STATUS_* code.
 *   pcs_backend_free : release what init acquired (idempotent).
 */
int pcs_backend_init(pcs_workspace *ws);
int pcs_backend_solve(pcs_workspace *ws, pcs_real *v, int *iterations, pcs_real *cost);
void pcs_backend_free(pcs_workspace *ws);
extern const char pcs_backend_id[];

#endif /* PCS_INTERNAL_H */
