/* Copied by `pcs codegen` from codegen/c/src/pcs_ipopt.c: do not edit here; edit the source and run `pcs codegen`. */
/*
 * pcs_ipopt.c - the Ipopt backend: the CasADi-generated NLP functions
 * driven by Ipopt's C interface (Debian's Ipopt 3.11.9, or 3.14+).
 *
 * One IpoptProblem is created at pcs_init from the calibration's bounds
 * and kept in the workspace; each step only changes the parameter vector
 * (the time-varying T_evap upper bound is a constraint function, not a
 * bound), so no problem is re-created on the step path.  Ipopt itself
 * allocates internally: this backend is the desktop/reference route; the
 * allocation-free ECU route is the SQP backend.
 *
 * Threads: Debian's Ipopt links MUMPS, which keeps global state (two solves in
 * two threads crash it: "Attempt to DEALLOCATE unallocated 'load_flops'").  So
 * every Ipopt call of this backend (create, solve, free) holds one process-wide
 * lock: workspaces in several threads are safe and their solves run one at a
 * time (pcs_mpc.h says so).  This lock is the backend's only state outside the
 * caller's workspace.
 */
#include <math.h>
#include <pthread.h>
#include <stddef.h>

#include "pcs_internal.h"
#include "pcs_ipopt_compat.h"
#include "pcs_nlp_funcs.h"

/* Warm start (issue 11, item 4): the barrier parameter and the bound push of a warm-started solve. */
#ifndef PCS_IPOPT_WARM_MU
#define PCS_IPOPT_WARM_MU 1e-7
#endif
#ifndef PCS_IPOPT_WARM_PUSH
#define PCS_IPOPT_WARM_PUSH 1e-9
#endif

#ifdef PCS_FLOAT
#error "the Ipopt backend is double precision only (Ipopt Number is double)"
#endif

const char pcs_backend_id[] = "ipopt";

static pthread_mutex_t pcs_ipopt_lock = PTHREAD_MUTEX_INITIALIZER;

static pcs_ws *as_ws(UserDataPtr user_data)
{
    return (pcs_ws *)user_data;
}

static pcs_ipbool eval_f(pcs_ipindex n, pcs_ipnumber *x, pcs_ipbool new_x, pcs_ipnumber *obj,
                         UserDataPtr user_data)
{
    pcs_ws *ws = as_ws(user_data);
    (void)n;
    (void)new_x;
    ws->arg[0] = x;
    ws->arg[1] = ws->p;
    ws->res[0] = obj;
    return PCS_FN(ws, nlp_f)(ws->arg, ws->res, ws->iw, ws->w, 0) == 0 && isfinite(*obj) ? PCS_IP_TRUE : PCS_IP_FALSE;
}

static pcs_ipbool eval_grad_f(pcs_ipindex n, pcs_ipnumber *x, pcs_ipbool new_x, pcs_ipnumber *grad,
                              UserDataPtr user_data)
{
    pcs_ws *ws = as_ws(user_data);
    double f;
    (void)n;
    (void)new_x;
    ws->arg[0] = x;
    ws->arg[1] = ws->p;
    ws->res[0] = &f;
    ws->res[1] = grad;
    return PCS_FN(ws, nlp_grad_f)(ws->arg, ws->res, ws->iw, ws->w, 0) == 0 ? PCS_IP_TRUE : PCS_IP_FALSE;
}

static pcs_ipbool eval_g(pcs_ipindex n, pcs_ipnumber *x, pcs_ipbool new_x, pcs_ipindex m, pcs_ipnumber *g,
                         UserDataPtr user_data)
{
    pcs_ws *ws = as_ws(user_data);
    (void)n;
    (void)new_x;
    (void)m;
    ws->arg[0] = x;
    ws->arg[1] = ws->p;
    ws->res[0] = g;
    return PCS_FN(ws, nlp_g)(ws->arg, ws->res, ws->iw, ws->w, 0) == 0 ? PCS_IP_TRUE : PCS_IP_FALSE;
}

static pcs_ipbool eval_jac_g(pcs_ipindex n, pcs_ipnumber *x, pcs_ipbool new_x, pcs_ipindex m,
                             pcs_ipindex nele_jac, pcs_ipindex *irow, pcs_ipindex *jcol,
                             pcs_ipnumber *values, UserDataPtr user_data)
{
    pcs_ws *ws = as_ws(user_data);
    pcs_ipindex k;
    (void)n;
    (void)new_x;
    (void)m;
    if (values == NULL) {
        for (k = 0; k < nele_jac; ++k) {
            irow[k] = pcs_jac_row[k];
            jcol[k] = pcs_jac_col[k];
        }
        return PCS_IP_TRUE;
    }
    ws->arg[0] = x;
    ws->arg[1] = ws->p;
    ws->res[0] = ws->g;
    ws->res[1] = values;
    return PCS_FN(ws, nlp_jac_g)(ws->arg, ws->res, ws->iw, ws->w, 0) == 0 ? PCS_IP_TRUE : PCS_IP_FALSE;
}

static pcs_ipbool eval_h(pcs_ipindex n, pcs_ipnumber *x, pcs_ipbool new_x, pcs_ipnumber obj_factor,
                         pcs_ipindex m, pcs_ipnumber *lambda, pcs_ipbool new_lambda, pcs_ipindex nele_hess,
                         pcs_ipindex *irow, pcs_ipindex *jcol, pcs_ipnumber *values, UserDataPtr user_data)
{
    pcs_ws *ws = as_ws(user_data);
    pcs_ipindex k;
    (void)n;
    (void)new_x;
    (void)m;
    (void)new_lambda;
    if (values == NULL) {
        for (k = 0; k < nele_hess; ++k) {
            irow[k] = pcs_hess_row[k];
            jcol[k] = pcs_hess_col[k];
        }
        return PCS_IP_TRUE;
    }
    ws->arg[0] = x;
    ws->arg[1] = ws->p;
    ws->arg[2] = &obj_factor;
    ws->arg[3] = lambda;
    ws->res[0] = values;
    return PCS_FN(ws, nlp_hess_l)(ws->arg, ws->res, ws->iw, ws->w, 0) == 0 ? PCS_IP_TRUE : PCS_IP_FALSE;
}

static pcs_ipbool intermediate(pcs_ipindex alg_mod, pcs_ipindex iter_count, pcs_ipnumber obj_value,
                               pcs_ipnumber inf_pr, pcs_ipnumber inf_du, pcs_ipnumber mu,
                               pcs_ipnumber d_norm, pcs_ipnumber regularization_size,
                               pcs_ipnumber alpha_du, pcs_ipnumber alpha_pr, pcs_ipindex ls_trials,
                               UserDataPtr user_data)
{
    pcs_ws *ws = as_ws(user_data);
    (void)alg_mod;
    (void)obj_value;
    (void)inf_pr;
    (void)inf_du;
    (void)mu;
    (void)d_norm;
    (void)regularization_size;
    (void)alpha_du;
    (void)alpha_pr;
    (void)ls_trials;
    ws->solver_iter = (int)iter_count;
    return PCS_IP_TRUE;
}

int pcs_backend_init(pcs_ws *ws)
{
    IpoptProblem prob;
    (void)pthread_mutex_lock(&pcs_ipopt_lock);
    prob = CreateIpoptProblem(PCS_NV, ws->lbv, ws->ubv, PCS_NG, ws->lbg, ws->ubg, PCS_NNZ_JAC, PCS_NNZ_HESS, 0,
                              eval_f, eval_g, eval_grad_f, eval_jac_g, eval_h);
    if (prob == NULL) {
        (void)pthread_mutex_unlock(&pcs_ipopt_lock);
        return -1;
    }
    ws->solver = prob;
    /* No ambient configuration: an ipopt.opt in the working directory is not read (an empty
       option_file_name), and nothing is printed. */
    AddIpoptStrOption(prob, PCS_IPOPT_OPTION_NAME("option_file_name"), PCS_IPOPT_OPTION_NAME(""));
    AddIpoptIntOption(prob, PCS_IPOPT_OPTION_NAME("print_level"), 0);
    AddIpoptStrOption(prob, PCS_IPOPT_OPTION_NAME("sb"), PCS_IPOPT_OPTION_NAME("yes"));
    AddIpoptNumOption(prob, PCS_IPOPT_OPTION_NAME("tol"), pcs_ipopt_tol);
    AddIpoptIntOption(prob, PCS_IPOPT_OPTION_NAME("max_iter"), pcs_ipopt_max_iter);
    AddIpoptNumOption(prob, PCS_IPOPT_OPTION_NAME("nlp_lower_bound_inf"), -PCS_INF);
    AddIpoptNumOption(prob, PCS_IPOPT_OPTION_NAME("nlp_upper_bound_inf"), PCS_INF);
    /* no iterative-refinement solve unless the residual asks for one (Ipopt: at least 1): one MUMPS solve
       less per iteration, 21 % fewer instructions on pcs bench's loop at the same commands (docs/solver.md) */
    AddIpoptIntOption(prob, PCS_IPOPT_OPTION_NAME("min_refinement_steps"), 0);
    /* the warm start's bound push (used only when set_start turns warm_start_init_point on) */
    AddIpoptNumOption(prob, PCS_IPOPT_OPTION_NAME("warm_start_bound_push"), PCS_IPOPT_WARM_PUSH);
    AddIpoptNumOption(prob, PCS_IPOPT_OPTION_NAME("warm_start_bound_frac"), PCS_IPOPT_WARM_PUSH);
    AddIpoptNumOption(prob, PCS_IPOPT_OPTION_NAME("warm_start_slack_bound_push"), PCS_IPOPT_WARM_PUSH);
    AddIpoptNumOption(prob, PCS_IPOPT_OPTION_NAME("warm_start_slack_bound_frac"), PCS_IPOPT_WARM_PUSH);
    AddIpoptNumOption(prob, PCS_IPOPT_OPTION_NAME("warm_start_mult_bound_push"), PCS_IPOPT_WARM_PUSH);
    SetIntermediateCallback(prob, intermediate);
    (void)pthread_mutex_unlock(&pcs_ipopt_lock);
    return 0;
}

/* Shift a block of per-stage values by one stage (the last one kept), as the plan is shifted. */
static void shift_block(pcs_real *x, int n, int stride)
{
    int i;
    for (i = 0; i + stride < n; ++i) {
        x[i] = x[i + stride];
    }
}

/* Warm start from the last solve's multipliers, shifted one stage like the plan (constraint blocks of
   N_p rows each, variables interleaved per stage), with a small barrier parameter and bound push;
   a cold start (no plan, or the last solve failed) uses Ipopt's defaults. */
static void set_start(pcs_ws *ws)
{
    IpoptProblem prob = (IpoptProblem)ws->solver;
    const int warm = ws->have_plan != 0 && ws->backend_warm != 0;
    int b;
    if (warm && (ws->plan_now == 0)) { /* (pcs_warm_up's multipliers belong to this step already) */
        for (b = 0; b < PCS_NG / PCS_NP; ++b) {
            shift_block(ws->lam_g + b * PCS_NP, PCS_NP, 1);
        }
        shift_block(ws->z_l, PCS_NV, PCS_NU);
        shift_block(ws->z_u, PCS_NV, PCS_NU);
    }
    AddIpoptStrOption(prob, PCS_IPOPT_OPTION_NAME("warm_start_init_point"),
                      PCS_IPOPT_OPTION_NAME(warm ? "yes" : "no"));
    AddIpoptNumOption(prob, PCS_IPOPT_OPTION_NAME("mu_init"), warm ? PCS_IPOPT_WARM_MU : 0.1);
}

int pcs_backend_solve(pcs_ws *ws, pcs_real *v, int *iterations, pcs_real *cost)
{
    enum ApplicationReturnStatus rc;
    double obj = 0.0;
    if (ws->solver == NULL) {
        return PCS_STATUS_SOLVER_FAILED;
    }
    ws->solver_iter = 0;
    (void)pthread_mutex_lock(&pcs_ipopt_lock);
    set_start(ws);
    rc = IpoptSolve((IpoptProblem)ws->solver, v, ws->g, &obj, ws->lam_g, ws->z_l, ws->z_u, ws);
    (void)pthread_mutex_unlock(&pcs_ipopt_lock);
    ws->backend_warm = (rc == Solve_Succeeded || rc == Solved_To_Acceptable_Level) ? 1 : 0;
    *iterations = ws->solver_iter;
    *cost = obj;
    switch (rc) {
    case Solve_Succeeded:
        return PCS_STATUS_OK;
    case Solved_To_Acceptable_Level:
        return PCS_STATUS_ACCEPTABLE;
    case Maximum_Iterations_Exceeded:
    case Maximum_CpuTime_Exceeded:
        return PCS_STATUS_MAX_ITER;
    default:
        return PCS_STATUS_SOLVER_FAILED;
    }
}

void pcs_backend_forget(pcs_ws *ws)
{
    ws->backend_warm = 0; /* the next solve starts cold */
}

void pcs_backend_free(pcs_ws *ws)
{
    if (ws->solver != NULL) {
        (void)pthread_mutex_lock(&pcs_ipopt_lock);
        FreeIpoptProblem((IpoptProblem)ws->solver);
        (void)pthread_mutex_unlock(&pcs_ipopt_lock);
        ws->solver = NULL;
    }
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
