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
 *
 * Linear solver (issue 11, item 4): with PCS_IPOPT_DENSE_KKT (CMake's
 * PCS_IPOPT_LINEAR_SOLVER=dense, the default where Ipopt's linear-solver
 * loader has LSL_setMA27, as Debian's 3.11 has) Ipopt factorises its KKT
 * systems with pcs_kkt.c's dense Bunch-Kaufman LDL', handed to Ipopt through
 * the loader's MA27 entry points (linear_solver "ma27"; HSL's MA27 itself is
 * neither used nor needed).  On these 80-row systems Debian's MUMPS costs
 * ~1.6 M instructions a factorisation and solve, much of it set-up; the
 * dense LDL' ~0.2 M (docs/solver.md).  PCS_IPOPT_LINEAR_SOLVER=mumps keeps
 * Ipopt's MUMPS.  The registration is process-wide: it also serves any other
 * user of the same libipopt in the process that asks for ma27 (systems above
 * PCS_KKT_MAX_N rows are refused with MA27's error code, not served).
 */
#include <math.h>
#include <pthread.h>
#include <stddef.h>

#include "pcs_internal.h"
#include "pcs_ipopt_compat.h"
#include "pcs_nlp_funcs.h"
#ifdef PCS_IPOPT_DENSE_KKT
#include <HSLLoader.h>
#include <limits.h>

#include "pcs_kkt.h"
#endif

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

#ifdef PCS_IPOPT_DENSE_KKT
/*
 * pcs_kkt.c behind Ipopt's MA27 calls (the argument lists of HSLLoader.h's ma27ad_t ... ma27id_t).  The
 * arrays are Ipopt's, sized from what the analysis returns:
 *   IKEEP (3n ints): the order, its inverse, scratch;
 *   A (LA reals):    the NZ values, then the dense factor (n*n);
 *   IW (LIW ints):   NZ, the pivot record (n), the order (n) -- what the solve needs, as it gets no IKEEP.
 * MA27's INFO(1) codes: 0 fine, 3 singular (INFO(2) the rank), -3/-4 IW/A too small (INFO(2) the size
 * needed), -1 a value not finite; INFO(5)/INFO(6) the reals/ints needed, INFO(15) the negative eigenvalues.
 */
static void kkt_clear_info(ipfint *info)
{
    int i;
    for (i = 0; i < 20; ++i) {
        info[i] = 0;
    }
}

/* Whether an order-n system with nz triplets fits the dense factor (its n * n reals after the values, int
   sizes); if not, INFO says so in MA27's "N out of range" (Ipopt stops with an error: a system too large to
   serve densely, from another user of this libipopt that asked for ma27). */
static int kkt_size_ok(int n, int nz, ipfint *info)
{
    if ((n < 1) || (n > PCS_KKT_MAX_N) || (nz < 0) || (nz > INT_MAX - (n * n))) {
        info[0] = -1;
        info[1] = n;
        return 0;
    }
    return 1;
}

static void kkt_init(ipfint *icntl, double *cntl)
{
    int i;
    for (i = 0; i < 30; ++i) {
        icntl[i] = 0;
    }
    for (i = 0; i < 5; ++i) {
        cntl[i] = 0.0;
    }
}

static void kkt_analyse(ipfint *N, ipfint *NZ, const ipfint *IRN, const ipfint *ICN, ipfint *IW, ipfint *LIW,
                        ipfint *IKEEP, ipfint *IW1, ipfint *NSTEPS, ipfint *IFLAG, ipfint *ICNTL, double *CNTL,
                        ipfint *INFO, double *OPS)
{
    const int n = *N;
    int bad;
    (void)IW;
    (void)LIW;
    (void)IW1;
    (void)IFLAG;
    (void)ICNTL;
    (void)CNTL;
    kkt_clear_info(INFO);
    if (!kkt_size_ok(n, *NZ, INFO)) {
        return;
    }
    bad = pcs_kkt_order(n, *NZ, IRN, ICN, IKEEP, IKEEP + n, IKEEP + 2 * n);
    if (bad != 0) {
        INFO[0] = 1; /* MA27's "an index out of range" (a warning there; Ipopt stops on any nonzero) */
        INFO[1] = bad;
        return;
    }
    INFO[4] = *NZ + n * n;
    INFO[5] = 2 * n + 1;
    *NSTEPS = 1;
    *OPS = (double)n * (double)n * (double)n / 3.0;
}

static void kkt_factor(ipfint *N, ipfint *NZ, const ipfint *IRN, const ipfint *ICN, double *A, ipfint *LA,
                       ipfint *IW, ipfint *LIW, ipfint *IKEEP, ipfint *NSTEPS, ipfint *MAXFRT, ipfint *IW1,
                       ipfint *ICNTL, double *CNTL, ipfint *INFO)
{
    const int n = *N, nz = *NZ;
    int neg = 0, zero = 0, k;
    (void)NSTEPS;
    (void)IW1;
    (void)ICNTL;
    (void)CNTL;
    kkt_clear_info(INFO);
    if (!kkt_size_ok(n, nz, INFO)) {
        return;
    }
    if (*LA < nz + n * n) {
        INFO[0] = -4;
        INFO[1] = nz + n * n;
        return;
    }
    if (*LIW < 2 * n + 1) {
        INFO[0] = -3;
        INFO[1] = 2 * n + 1;
        return;
    }
    if (pcs_kkt_factor(n, nz, IRN, ICN, A, IKEEP + n, A + nz, IW + 1, &neg, &zero) != 0) {
        INFO[0] = -1;
        return;
    }
    IW[0] = nz;
    for (k = 0; k < n; ++k) {
        IW[1 + n + k] = IKEEP[k];
    }
    *MAXFRT = n;
    INFO[14] = neg;
    INFO[8] = n * n;
    INFO[9] = 2 * n + 1;
    if (zero > 0) {
        INFO[0] = 3;
        INFO[1] = n - zero;
    }
}

static void kkt_solve(ipfint *N, double *A, ipfint *LA, ipfint *IW, ipfint *LIW, double *W, ipfint *MAXFRT,
                      double *RHS, ipfint *IW1, ipfint *NSTEPS, ipfint *ICNTL, double *CNTL)
{
    const int n = *N;
    (void)LA;
    (void)LIW;
    (void)MAXFRT;
    (void)IW1;
    (void)NSTEPS;
    (void)ICNTL;
    (void)CNTL;
    pcs_kkt_solve(n, A + IW[0], IW + 1, IW + 1 + n, RHS, W);
}
#endif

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
#ifdef PCS_IPOPT_DENSE_KKT
    LSL_setMA27(kkt_analyse, kkt_factor, kkt_solve, kkt_init);
    AddIpoptStrOption(prob, PCS_IPOPT_OPTION_NAME("linear_solver"), PCS_IPOPT_OPTION_NAME("ma27"));
#endif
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
