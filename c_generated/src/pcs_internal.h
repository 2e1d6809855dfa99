/* Copied by `pcs codegen` from codegen/c/src/pcs_internal.h: do not edit here; edit the source and run `pcs codegen`. */
/*
 * pcs_internal.h - the controller's internal state and the seams between
 * its C sources (private: the API is pcs_mpc.h alone).
 */
#ifndef PCS_INTERNAL_H
#define PCS_INTERNAL_H

#include "pcs_mpc.h"
#include "pcs_problem.h"
#include "pcs_real.h"
#include "pcs_sqp.h"

/* The sensor plausibility monitor (pcs_common.c), one slot per channel: T_evap, T_cab, W_bl. */
#define PCS_NSENSOR 3
typedef struct pcs_monitor {
    int have;                   /* 1: the last step left readings to compare with */
    int pred_ok;                /* 1: pred[] of T_evap and T_cab are model predictions (0: held, none made) */
    int flags[PCS_NSENSOR];     /* PCS_SENSOR_* bits holding the channel implausible (0: plausible) */
    int n_frozen[PCS_NSENSOR];  /* steps in a row frozen while a move was predicted */
    int n_heal[PCS_NSENSOR];    /* steps in a row a flagged channel looked plausible */
    int n_flagged[PCS_NSENSOR]; /* steps the channel has been flagged */
    pcs_real prev[PCS_NSENSOR];   /* the last step's reading, as measured */
    pcs_real used[PCS_NSENSOR];   /* the last step's value as used (the reading, or its substitute) */
    pcs_real pred[PCS_NSENSOR];   /* this step's value predicted at the last step from `used` and the command */
} pcs_monitor;

/* What lives in the caller's pcs_workspace (PCS_WS casts the storage). */
typedef struct pcs_ws {
    /* first, at the same offsets in every build (double, float): what tells builds apart */
    uint32_t magic;                    /* set by pcs_init */
    uint32_t config_tag;               /* PCS_CONFIG_TAG of the library that initialised it */
    const void *self;                  /* the workspace's own address (a stale copy is not initialised) */
    int have_plan;                     /* 1 once a plan exists */
    int fallback_run;                  /* steps in a row that fell back (PLAN until PCS_NP, then SAFE_RULE) */
    int inject_fail;                   /* fault injection: optimiser calls still to fail (0 = off) */
    int solver_iter;                   /* backend's iteration counter */
    int backend_warm;                  /* Ipopt: 1 when lam_g, z_l, z_u hold the last solve's multipliers */
    int qp_iter;                       /* QP iterations this step */
    int work_used;                     /* work units the optimiser paid this step (sqp backend: the work bound) */
    int plan_now;                      /* 1: plan[] is for the coming step (pcs_warm_up), not shifted again */
    int warm_now;                      /* 1: the backend's warm-start memory already belongs to the coming step */
    int prepared;                      /* pcs_prepare: 0 none; 1 preview stored; 2 stored and the backend prepared */
    int prep_iter;                     /* pcs_prepare: optimiser iterations it ran */
    int iter_cap;                      /* > 0: the optimiser's iteration cap instead of the calibration's (pcs_warm_up) */
    int have_meas_hat;                 /* 1: meas_hat holds a predicted measurement to prepare from */
    pcs_measurement meas_hat;          /* the next measurement as predicted by the last step (pcs_prepare) */
    pcs_preview prep_pv;               /* the preview pcs_prepare was given (used by pcs_feedback) */
    pcs_calibration calib;             /* accepted calibration */
    pcs_stats stats;                   /* counters */
    pcs_real T_targ_prev_C;              /* last commanded T_evap_targ_C (state field of design/fields.py) */
    pcs_monitor mon;                   /* sensor plausibility */
    pcs_real plan[PCS_NV];             /* last commanded plan */
    pcs_real p[PCS_NPARAM];            /* NLP parameters (calibration part packed at pcs_init) */
    pcs_real lbv[PCS_NV];              /* variable bounds (pcs_nlp_bounds at pcs_init) */
    pcs_real ubv[PCS_NV];
    pcs_real lbg[PCS_NG];              /* constraint bounds */
    pcs_real ubg[PCS_NG];
    pcs_real g[PCS_NG];                /* Ipopt: constraint values */
    pcs_real lam_g[PCS_NG];            /* Ipopt: constraint multipliers */
    pcs_real z_l[PCS_NV];              /* Ipopt: bound multipliers */
    pcs_real z_u[PCS_NV];
    pcs_sqp_workspace sqp;             /* SQP backend */
    const pcs_real *arg[PCS_SZ_ARG];   /* CasADi argument pointers */
    pcs_real *res[PCS_SZ_RES];         /* CasADi result pointers */
    int iw[PCS_SZ_IW];                 /* CasADi integer work */
    pcs_real w[PCS_SZ_W];              /* CasADi real work */
    void *solver;                      /* backend handle (Ipopt: IpoptProblem; callback: its pcs_callback) */
} pcs_ws;

#define PCS_WS(ws) ((pcs_ws *)(void *)(ws))
#define PCS_WS_CONST(ws) ((const pcs_ws *)(const void *)(ws))

/* Generated from design/fields.py (pcs_fields.c). */
extern const pcs_calibration pcs_calibration_default;
int pcs_measurement_ok(const pcs_measurement *m);
int pcs_preview_ok(const pcs_preview *pv, const pcs_calibration *c);
void pcs_pack_calibration(pcs_real *p, const pcs_calibration *c);
void pcs_pack_step(pcs_real *p, const pcs_measurement *m, const pcs_preview *pv, pcs_real T_targ_prev_C);

/* Problem data written by the code generator (pcs_problem_data.c). */
extern const int pcs_jac_row[PCS_NNZ_JAC];
extern const int pcs_jac_col[PCS_NNZ_JAC];
extern const int pcs_hess_row[PCS_NNZ_HESS];
extern const int pcs_hess_col[PCS_NNZ_HESS];
extern const char *const pcs_status_messages[PCS_NSTATUS];
extern const double pcs_ipopt_tol;
extern const int pcs_ipopt_max_iter;
extern const pcs_real pcs_g_scale[PCS_NG];
extern const pcs_real pcs_sqp_step_tol;
extern const pcs_real pcs_safe_rule[PCS_NSAFE_RULE];

/* The generated per-step functions exist twice (design/nlp.py VARIANT_FUNCS): the paper's
   (calibration economic = 0) and the economic mode's, pcs_eco_<name>.  PCS_FN picks by the
   workspace's calibration. */
#define PCS_FN(ws, name) ((ws)->calib.economic != 0 ? pcs_eco_##name : pcs_##name)

/* Common helpers (pcs_common.c). */
int pcs_is_initialised(const pcs_ws *w);
int pcs_eval_predict(pcs_ws *w, const pcs_real *v, pcs_real *t_evap, pcs_real *w_bl, pcs_real *dacp,
                     pcs_real *paper_cost, pcs_real *t_cab, pcs_real *p_elec, pcs_real *p_edf);

/*
 * The backend: one optimiser behind the common step shell.  Each backend
 * source (pcs_sqp.c, pcs_ipopt.c, bindings/c/pcs_callback.c) defines these.
 *   pcs_backend_init  : after the calibration is accepted and the bounds are
 *                       filled; 0 on success.
 *   pcs_backend_solve : solve from the guess in v (overwritten with the
 *                       solution); returns a PCS_STATUS_* code.
 *   pcs_backend_forget: the plan moved on without a solve (fallback, reset):
 *                       drop any warm-start memory that no longer fits.
 *   pcs_backend_free  : release what init acquired (idempotent).
 *   pcs_backend_prepare: the preparation phase (pcs_prepare) from the guess
 *                       in v with w->p packed from the predicted measurement;
 *                       0 when prepared, -1 when this backend does not split
 *                       or the preparation failed (pcs_feedback then calls
 *                       pcs_backend_solve); *iterations: what it ran.
 *   pcs_backend_feedback: the feedback phase after a successful prepare,
 *                       with w->p packed from the measurement; the solution
 *                       in v; returns a PCS_STATUS_* code.
 *   pcs_backend_solve honours w->iter_cap when it is > 0 (pcs_warm_up:
 *                       PCS_SQP_MAX_ITER instead of the calibration's K; a
 *                       backend whose cap does not come from K ignores it).
 */
int pcs_backend_init(pcs_ws *w);
int pcs_backend_solve(pcs_ws *w, pcs_real *v, int *iterations, pcs_real *cost);
int pcs_backend_prepare(pcs_ws *w, pcs_real *v, int *iterations);
int pcs_backend_feedback(pcs_ws *w, pcs_real *v, int *iterations, pcs_real *cost);
void pcs_backend_forget(pcs_ws *w);
void pcs_backend_free(pcs_ws *w);
extern const char pcs_backend_id[];

#endif /* PCS_INTERNAL_H */
