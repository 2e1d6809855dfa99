/*
 * pcs_sqp.c - the ECU backend: fixed-iteration SQP with a condensed,
 * dense QP solved by pcs_qp.c.  No allocation, no recursion, no I/O;
 * every loop has a fixed cap, so the work per step is bounded.
 *
 * Each of the K = calib.sqp_iter iterations (K = 1: real-time iteration,
 * warm-started from the shifted previous plan) evaluates the generated
 * pcs_sqp_eval at the current plan v -- objective gradient, Gauss-Newton
 * Hessian, constraints and their Jacobian -- and solves, in scaled
 * variables x_j = d_j / D_j (D = dW_bl_max for blower moves, the target
 * span for targets) plus one L-infinity slack s >= 0,
 *
 *   min  1/2 x'(D H D)x + (D grad)'x + soft_penalty s + 1/2 soft_l2 s^2
 *   s.t. lbv - v <= D x <= ubv - v                      (hard: actuators, rates)
 *        lbg <= g + Jg D x  (+/- s * g_scale)  <= ubg   (soft: states)
 *
 * then takes the full step v += D x.  K is a cap: the loop stops early once
 * the scaled step is below pcs_sqp_step_tol (converged), or, in the paper's
 * mode, once the next step predicted from the observed contraction
 * (step^2 / previous step) is.  The state constraints are softened
 * by the exact (L-infinity) penalty so every QP is feasible; the actuator
 * and rate bounds stay hard.
 */
#include <math.h>
#include <stdbool.h>
#include <string.h>

#include "pcs_internal.h"
#include "pcs_nlp_funcs.h"

/*
 * The work bound per call.  Every pcs_step, pcs_prepare and pcs_feedback gets PCS_SQP_WORK_CALL work
 * units (one unit: about 100 instructions) for its optimiser, and every piece of work is paid for
 * before it starts: PCS_SQP_WORK_EVAL per evaluation of the generated functions with the QP built from
 * it (an SQP iteration's linearisation, pcs_prepare's sensitivities), PCS_QP_WORK_PASS per pass of the
 * dual method and PCS_QP_WORK_CHANGE per active-set change (pcs_qp.h).  Each price is an upper estimate
 * of its callgrind cost, so the instructions of a call stay below the units it pays plus the shell's fixed
 * part (checks, packing, output) whatever the inputs.  When the units run out the iteration stops: after
 * at least one completed SQP iteration the plan it reached is the result (status ACCEPTABLE, like the
 * iteration cap K), before that the step falls back (status WORK_BOUND).  pcs_warm_up is not bounded (no deadline).
 * docs/reliability.md, "The work bound per call", has the prices' measurements and the search for a
 * worse input.
 */
#define PCS_SQP_WORK_CALL 4500
#define PCS_SQP_WORK_EVAL 400
/* The economic mode's own bound: its model is larger and its steps need a line search (each trial one
   evaluation, PCS_SQP_WORK_EVAL); the paper's 500,000 instructions would cut its steps short. */
#define PCS_SQP_WORK_CALL_ECO 20000
/* The appended stage's warm start (warm_tail): one evaluation of the small generated sqp_tail */
#define PCS_SQP_WORK_TAIL 5
/* pcs_warm_up: more than the caps allow (PCS_SQP_MAX_ITER iterations of full QPs) */
#define PCS_SQP_WORK_UNBOUNDED 1000000000

/* Most halvings of the economic mode's line search, and the last trial's step 2^-PCS_SQP_LS_MAX. */
#define PCS_SQP_LS_MAX 6
#define PCS_SQP_LS_LAST PCS_R(0.015625)
#if PCS_SQP_LS_MAX != 6
#error "PCS_SQP_LS_LAST is 2^-6: change both"
#endif

/* Relative Levenberg damping of the scaled Hessian (see build_qp). */
#ifdef PCS_FLOAT
#define PCS_SQP_LEVENBERG 1e-6f
#define PCS_SQP_SLACK_TOL 1e-4f
#else
#define PCS_SQP_LEVENBERG 1e-9
#define PCS_SQP_SLACK_TOL 1e-6
#endif

const char pcs_backend_id[] = "sqp";

/* Which QP rows there are: one per finite bound of a constraint (its lower side c'x >= b as is, its upper
   side negated), with their structural lengths; the rows left over are empty.  The layout depends on the
   bounds only (the calibration, fixed by pcs_init), so pcs_backend_init sets it once and build_qp fills the
   rows' values. */
static void row_layout(pcs_ws *ws)
{
    pcs_qp_workspace *qp = &ws->sqp.qp;
    int i, side, row = 0;
    for (i = 0; i < 2 * PCS_NG; ++i) {
        ws->sqp.row_of[i] = -1;
    }
    for (i = 0; i < PCS_NG; ++i) {
        for (side = 0; side < 2; ++side) {
            const pcs_real bound = (side == 0) ? ws->lbg[i] : ws->ubg[i];
            const bool finite = (side == 0) ? (bound > -(pcs_real)PCS_INF) : (bound < (pcs_real)PCS_INF);
            if (finite && (row < PCS_QP_M1)) { /* (PCS_QP_M1 counts the finite bounds) */
                qp->row_len[row] = pcs_g_row_len[i]; /* structural: from the Jacobian's sparsity */
                ws->sqp.row_of[(2 * i) + side] = row;
                ws->sqp.row_g[row] = i;
                ws->sqp.row_side[row] = side;
                ++row;
            }
        }
    }
    for (; row < PCS_QP_M1; ++row) { /* unused rows (none for this problem) */
        (void)memset(&qp->C[row * PCS_QP_N], 0, sizeof(pcs_real) * (size_t)PCS_QP_N);
        qp->row_len[row] = 0;
        qp->b[row] = -PCS_QP_INF;
        ws->sqp.row_g[row] = -1;
        ws->sqp.row_side[row] = 0;
    }
}

int pcs_backend_init(pcs_ws *ws)
{
    int j;
    row_layout(ws); /* (pcs_init filled the bounds first) */
    /* the variable scaling, fixed by the calibration like the rows (the generated sqp_eval scales by the same
       D, from p's calibration) */
    for (j = 0; j < PCS_NV; ++j) {
        ws->sqp.D[j] = (pcs_real)((j % 2 == 0) ? ws->calib.dW_bl_max_kgps : ws->calib.T_targ_max_C - ws->calib.T_targ_min_C);
    }
    return 0;
}

void pcs_backend_forget(pcs_ws *ws)
{
    ws->sqp.qp.n_warm = 0; /* the previous active set no longer fits the plan */
}

void pcs_backend_free(pcs_ws *ws)
{
    (void)ws;
}

pcs_qp_workspace *pcs_sqp_last_qp(pcs_workspace *ws)
{
    return (ws != NULL && pcs_is_initialised(PCS_WS(ws))) ? &PCS_WS(ws)->sqp.qp : NULL;
}

#if PCS_QP_N != (PCS_NV + 1)
#error "the QP's variables are the plan's and one slack: sqp_eval writes its H and g in place"
#endif

/* Evaluate the generated sqp_eval at v: the objective, the QP's scaled gradient and Hessian written in
   place (qp->g's first PCS_NV entries; qp->H whole, the slack's row and column zero), the constraints and
   their scaled Jacobian (design/nlp.py renders the scaling). */
static int eval_sqp(pcs_ws *ws, const pcs_real *v)
{
    pcs_qp_workspace *qp = &ws->sqp.qp;
    qp->prefactored = 0; /* new data: pcs_qp_factor's work no longer fits */
    ws->arg[0] = v;
    ws->arg[1] = ws->p;
    ws->res[0] = &ws->sqp.f;
    ws->res[1] = qp->g;
    ws->res[2] = qp->H;
    ws->res[3] = ws->sqp.g;
    ws->res[4] = ws->sqp.jac;
    return PCS_FN(ws, sqp_eval)(ws->arg, ws->res, ws->iw, ws->w, 0);
}

/* Merit of a plan for the economic mode's line search: the objective plus the QP's
   own penalty on the largest scaled state-constraint violation (the exact L-infinity
   penalty soft_penalty_W and the quadratic soft_l2_W of the slack).  f and g at v. */
static pcs_real merit(const pcs_ws *ws, pcs_real f, const pcs_real *g)
{
    pcs_real worst = (pcs_real)0;
    int i;
    for (i = 0; i < PCS_NG; ++i) {
        pcs_real lo = (ws->lbg[i] - g[i]) / (pcs_real)pcs_g_scale[i];
        pcs_real hi = (g[i] - ws->ubg[i]) / (pcs_real)pcs_g_scale[i];
        worst = lo > worst ? lo : worst;
        worst = hi > worst ? hi : worst;
    }
    return f + (ws->calib.soft_penalty_W * worst) + (PCS_R(0.5) * ws->calib.soft_l2_W * worst * worst);
}

/* f and g of the NLP at v (the line search's trial points). */
static int eval_fg(pcs_ws *ws, const pcs_real *v, pcs_real *f, pcs_real *g)
{
    ws->arg[0] = v;
    ws->arg[1] = ws->p;
    ws->res[0] = f;
    if (PCS_FN(ws, nlp_f)(ws->arg, ws->res, ws->iw, ws->w, 0) != 0) {
        return -1;
    }
    ws->arg[0] = v;
    ws->arg[1] = ws->p;
    ws->res[0] = g;
    return PCS_FN(ws, nlp_g)(ws->arg, ws->res, ws->iw, ws->w, 0);
}

/* Clip x to [lo, hi]. */
static pcs_real clip_to(pcs_real x, pcs_real lo, pcs_real hi)
{
    return (x < lo) ? lo : ((x > hi) ? hi : x);
}

/* Complete the QP of one SQP iteration at v, whose gradient, Hessian and scaled constraint Jacobian
   eval_sqp wrote (scaling D in ws->sqp.D): the Levenberg term, the slack's entries, the bounds and the
   rows.  sqp_jac holds the scaled constraint Jacobian transposed (row i contiguous). */
static void build_qp(pcs_ws *ws, const pcs_real *v)
{
    pcs_qp_workspace *qp = &ws->sqp.qp;
    const pcs_real *D = ws->sqp.D;
    const int n = PCS_QP_N, s_ix = PCS_NV;
    int j, row;
    pcs_real hmax = (pcs_real)0;
    for (j = 0; j < PCS_NV; ++j) {
        hmax = (qp->H[(j * n) + j] > hmax) ? qp->H[(j * n) + j] : hmax;
    }
    /* Levenberg term: the move penalties give the scaled Hessian a curvature of
       at least 2 min(rho_dW, rho_dT) along the flat direction of the paper's
       cost; when that is below PCS_SQP_LEVENBERG * max diag (penalties 0 or
       tiny: singular or too ill-conditioned for the precision), the missing
       part is added to the diagonal.  It damps the step, not the solution.
       With the default penalties it is 0. */
    {
        const pcs_real rho = (ws->calib.rho_dW_W < ws->calib.rho_dT_W) ? ws->calib.rho_dW_W : ws->calib.rho_dT_W;
        const pcs_real need = ((PCS_SQP_LEVENBERG * hmax) + PCS_SQP_LEVENBERG) - (PCS_R(2) * rho);
        if (need > (pcs_real)0) {
            for (j = 0; j < PCS_NV; ++j) {
                qp->H[j * n + j] += need;
            }
        }
    }
    qp->H[s_ix * n + s_ix] = (pcs_real)ws->calib.soft_l2_W;
    for (j = 0; j < PCS_NV; ++j) {
        qp->lb[j] = (ws->lbv[j] - v[j]) / D[j];
        qp->ub[j] = (ws->ubv[j] - v[j]) / D[j];
    }
    qp->g[s_ix] = (pcs_real)ws->calib.soft_penalty_W;
    qp->lb[s_ix] = 0;
    qp->ub[s_ix] = PCS_QP_INF;
    /* the one-sided soft rows c'x >= b of row_layout: the scaled Jacobian's row, negated for an upper side;
       all NV columns copied (a fixed trip count: the compiler vectorises it), those from row_len on are
       the Jacobian's structural zeros and never read */
    for (row = 0; row < PCS_QP_M1; ++row) {
        const int gi = ws->sqp.row_g[row];
        if (gi >= 0) {
            const int side = ws->sqp.row_side[row];
            const pcs_real *jr = &ws->sqp.jac[gi * PCS_NV];
            pcs_real *c = &qp->C[row * n];
            if (side == 0) { /* (a copy, a negation: a multiply by the side's sign measured 200-340 more an iteration) */
                for (j = 0; j < PCS_NV; ++j) {
                    c[j] = jr[j];
                }
                qp->b[row] = (ws->lbg[gi] - ws->sqp.g[gi]) / pcs_g_scale[gi];
            } else {
                for (j = 0; j < PCS_NV; ++j) {
                    c[j] = -jr[j];
                }
                qp->b[row] = (ws->sqp.g[gi] - ws->ubg[gi]) / pcs_g_scale[gi];
            }
            c[s_ix] = 1;
        }
    }
}

/* The previous step's final active set, shifted one stage like the plan:
   stage i's constraints become stage i-1's; stage 0's are dropped.  Used
   as the first QP's warm start (the slack bound keeps its index). */
static void shift_warm_set(pcs_ws *ws)
{
    pcs_qp_workspace *qp = &ws->sqp.qp;
    const int n = PCS_QP_N;
    int w, m = 0;
    for (w = 0; w < qp->n_warm; ++w) {
        const int p = qp->warm[w];
        int q = -1;
        if (p >= 0 && p < 2 * n) {
            const int var = p % n, off = p - var;
            if (var == PCS_NV) {
                q = p;
            } else if (var >= PCS_NU) {
                q = off + var - PCS_NU;
            } else {
                /* stage 0's bound: it leaves the horizon (q stays -1) */
            }
        } else if (p >= 2 * n && p < 2 * n + PCS_QP_M1) {
            const int g = ws->sqp.row_g[p - 2 * n];
            if (g >= 0 && g % PCS_NP != 0) {
                const int r = ws->sqp.row_of[2 * (g - 1) + ws->sqp.row_side[p - 2 * n]];
                q = r >= 0 ? 2 * n + r : -1;
            }
        } else {
            /* not a row of this QP (q stays -1) */
        }
        if (q >= 0) {
            qp->warm[m] = q;
            m++;
        }
    }
    qp->n_warm = m;
}

/* The first QP's warm start, the previous active set shifted like the plan (kept as it is after pcs_warm_up
   or pcs_prepare, which left it for this step; none on a cold start), and the call's work units. */
static void start_step(pcs_ws *ws)
{
    if (ws->have_plan == 0) {
        ws->sqp.qp.n_warm = 0; /* cold start: no previous active set */
    } else if (ws->warm_now == 0) {
        shift_warm_set(ws);
    } else {
        /* pcs_warm_up's or pcs_prepare's active set: already this step's */
    }
    ws->warm_now = 1; /* this step's now (until a plan is committed: write_output) */
    if (ws->iter_cap > 0) {
        ws->sqp.work = PCS_SQP_WORK_UNBOUNDED;
    } else if (ws->calib.economic != 0) {
        ws->sqp.work = PCS_SQP_WORK_CALL_ECO;
    } else {
        ws->sqp.work = PCS_SQP_WORK_CALL;
    }
}

/* solve_qp and iterate: the call's work units ran out (not a PCS_STATUS_* code). */
#define PCS_SQP_NO_WORK (-2)

/* Spend units of the call's budget (the caller checked that they are left). */
static void spend(pcs_ws *ws, int units)
{
    ws->sqp.work -= units;
    ws->work_used += units;
}

/* Pay for one evaluation with the QP built from it: true if the call's units allow it. */
static bool pay_eval(pcs_ws *ws)
{
    const bool can = ws->sqp.work >= (PCS_SQP_WORK_EVAL + PCS_QP_WORK_PASS); /* (and the QP's first pass) */
    if (can) {
        spend(ws, PCS_SQP_WORK_EVAL);
    }
    return can;
}

/*
 * The appended stage's warm start (the paper's mode, a shifted plan).  The shift repeats the plan's last
 * stage.  For the blower, whose input is the move dW_bl, that repeats the last move: at a set-point change
 * entering the horizon, the plan's last move is the one that meets the new target, and repeating it
 * overshoots by as much again.  The appended stage starts instead from the hold (dW_bl = 0, the coil target
 * repeated) and takes one Newton step of the objective in its own two inputs, the other stages as shifted:
 * the gradient and the Gauss-Newton block of sqp_tail (2 x 2, positive definite with the move penalties),
 * clipped to the inputs' bounds.  A block that is not positive definite, or a step that is not finite,
 * leaves the hold.  docs/solver.md, "The appended stage's warm start, and K = 3".
 */
static void warm_tail(pcs_ws *ws, pcs_real *v)
{
    const int j = PCS_NV - PCS_NU; /* the last stage's dW_bl; its T_evap_targ is j + 1 */
    pcs_real g[PCS_NU] = {0};
    pcs_real h[PCS_NU * PCS_NU] = {0};
    v[j] = clip_to((pcs_real)0, ws->lbv[j], ws->ubv[j]);
    spend(ws, PCS_SQP_WORK_TAIL);
    ws->arg[0] = v;
    ws->arg[1] = ws->p;
    ws->res[0] = g;
    ws->res[1] = h;
    if (pcs_sqp_tail(ws->arg, ws->res, ws->iw, ws->w, 0) == 0) {
        const pcs_real det = (h[0] * h[3]) - (h[1] * h[2]);
        if ((h[0] > (pcs_real)0) && (det > (pcs_real)0)) {
            const pcs_real d0 = ((h[2] * g[1]) - (h[3] * g[0])) / det; /* h column-major: [h0 h2; h1 h3] */
            const pcs_real d1 = ((h[1] * g[0]) - (h[0] * g[1])) / det;
            if (isfinite(d0) && isfinite(d1)) {
                v[j] = clip_to(v[j] + d0, ws->lbv[j], ws->ubv[j]);
                v[j + 1] = clip_to(v[j + 1] + d1, ws->lbv[j + 1], ws->ubv[j + 1]);
            }
        }
    }
}

/* The step's start: start_step, and the appended stage's warm start when the plan was shifted
   (the paper's mode). */
static void start_plan(pcs_ws *ws, pcs_real *v)
{
    start_step(ws);
    if ((ws->have_plan != 0) && (ws->plan_now == 0) && (ws->calib.economic == 0)) {
        warm_tail(ws, v);
    }
}

/* Evaluate at v and build the QP there (ws->sqp.qp); 0, or -1 on a failed or non-finite evaluation. */
static int linearise(pcs_ws *ws, const pcs_real *v)
{
    if (eval_sqp(ws, v) != 0) {
        return -1;
    }
    /* NaN/Inf in the QP data would make comparisons false (a constraint
       silently ignored).  Inputs are validated and |gamma| <= PCS_GAMMA_MAX
       (pcs_init), so the polynomial model cannot overflow; a non-finite
       objective is the sign that it did anyway. */
    if (!isfinite(ws->sqp.f)) {
        return -1;
    }
    build_qp(ws, v);
    return 0;
}

/* Solve the QP in ws->sqp.qp, its general rows to the feasibility tolerance row_tol (0: the QP's own, every
   QP but the feedback's); on success its active set becomes the next QP's warm start.
   Returns a PCS_STATUS_* code (OK on success). */
static int solve_qp_tol(pcs_ws *ws, pcs_real row_tol)
{
    int j;
    const int before = ws->sqp.work;
    const int rc = pcs_qp_solve_work(&ws->sqp.qp, PCS_QP_MAX_ITER, &ws->sqp.work, row_tol);
    ws->qp_iter += ws->sqp.qp.iterations;
    ws->work_used += before - ws->sqp.work;
    if (rc == PCS_QP_RC_NO_WORK) {
        return PCS_SQP_NO_WORK; /* the warm set stays: the last solved QP's */
    }
    if (rc == PCS_QP_RC_MAX_ITER) {
        ws->sqp.qp.n_warm = 0;
        return PCS_STATUS_MAX_ITER;
    }
    if (rc != PCS_QP_RC_OK) {
        ws->sqp.qp.n_warm = 0;
        return PCS_STATUS_SOLVER_FAILED;
    }
    /* the next QP (next iteration or next step) starts from this active set */
    for (j = 0; j < ws->sqp.qp.n_active; ++j) {
        ws->sqp.qp.warm[j] = ws->sqp.qp.active[j];
    }
    ws->sqp.qp.n_warm = ws->sqp.qp.n_active;
    return PCS_STATUS_OK;
}

/* solve_qp_tol at the QP's own feasibility tolerance (every QP but the feedback's) */
static int solve_qp(pcs_ws *ws)
{
    return solve_qp_tol(ws, PCS_R(0));
}

/* The step of the solved QP from v, with the economic mode's line search; returns |x|_inf. */
static pcs_real take_step(pcs_ws *ws, pcs_real *v, bool search)
{
    /* The paper's problem is a near least-squares one: full steps.  The economic
       mode's cost is not (the compressor's bilinear term enters the QP by its
       gradient only): the step is halved, at most PCS_SQP_LS_MAX times, until the
       merit decreases; the last trial is taken if none does. */
    pcs_real alpha = (pcs_real)1;
    pcs_real vt[PCS_NV] = {0}; /* every entry written by the first trial (the loop runs at least once) */
    const pcs_real phi0 = search ? merit(ws, ws->sqp.f, ws->sqp.g) : (pcs_real)0;
    pcs_real step = (pcs_real)0;
    int ls, j;
    bool done = false;
    bool last = false;
    for (j = 0; j < PCS_NV; ++j) {
        pcs_real a = ws->sqp.qp.x[j] < 0 ? -ws->sqp.qp.x[j] : ws->sqp.qp.x[j];
        step = a > step ? a : step;
    }
    for (ls = 0; (ls <= PCS_SQP_LS_MAX) && !done; ++ls) { /* done at ls == PCS_SQP_LS_MAX at the latest */
        pcs_real ft = (pcs_real)0;
        pcs_real gt[PCS_NG];
        for (j = 0; j < PCS_NV; ++j) {
            pcs_real x = v[j] + alpha * ws->sqp.D[j] * ws->sqp.qp.x[j];
            vt[j] = clip_to(x, ws->lbv[j], ws->ubv[j]);
        }
        if (!search || (ls >= PCS_SQP_LS_MAX) || last) {
            done = true; /* full step (paper's mode), or the last trial */
        } else if (ws->sqp.work < PCS_SQP_WORK_EVAL) {
            /* no units for a trial (the work bound): the last trial's step, untested, as when no trial
               decreased the merit */
            alpha = PCS_SQP_LS_LAST;
            last = true;
        } else {
            spend(ws, PCS_SQP_WORK_EVAL);
            if ((eval_fg(ws, vt, &ft, gt) == 0) && isfinite(ft) && (merit(ws, ft, gt) <= phi0)) {
                done = true; /* the merit decreased */
            } else {
                alpha *= (pcs_real)0.5;
            }
        }
    }
    for (j = 0; j < PCS_NV; ++j) {
        v[j] = vt[j];
    }
    return step;
}

/* Up to max_it SQP iterations from v (overwritten).  *iterations: those run; *converged: the
   last step, or in the paper's mode the next step predicted from the observed contraction, was
   below the tolerance.  Returns a PCS_STATUS_* code (OK: no failure). */
static int iterate(pcs_ws *ws, pcs_real *v, int max_it, int *iterations, bool *converged)
{
    int it;
    pcs_real prev_step = (pcs_real)0;
    *iterations = 0;
    *converged = false;
    for (it = 0; it < max_it && it < PCS_SQP_MAX_ITER; ++it) {
        int rc;
        pcs_real step;
        if (!pay_eval(ws)) {
            rc = PCS_SQP_NO_WORK;
        } else if (linearise(ws, v) != 0) {
            ws->sqp.qp.n_warm = 0;
            return PCS_STATUS_SOLVER_FAILED;
        } else {
            rc = solve_qp(ws);
        }
        if (rc == PCS_SQP_NO_WORK) {
            /* the call's work bound: the plan of the iterations completed (v), not converged; with none
               completed the step falls back, and the next one starts without the active set that cost it */
            if (it == 0) {
                ws->sqp.qp.n_warm = 0;
            }
            return (it > 0) ? (int)PCS_STATUS_OK : (int)PCS_STATUS_WORK_BOUND;
        }
        if (rc != (int)PCS_STATUS_OK) {
            return rc;
        }
        step = take_step(ws, v, ws->calib.economic != 0);
        *iterations = it + 1;
        if (step < (pcs_real)pcs_sqp_step_tol) {
            *converged = true;
            break; /* K is a cap, not a quota */
        }
        if ((it > 0) && (step < prev_step) && (ws->calib.economic == 0) &&
            ((step * (step / prev_step)) < (pcs_real)pcs_sqp_step_tol)) {
            /* Contraction monitor (the paper's mode, full steps): the iteration contracts by step / prev_step,
               so the next step is predicted as step * (step / prev_step); below the tolerance the iteration
               counts as converged and that QP is not solved.  Not in the economic mode, whose line search may
               shorten a step. */
            *converged = true;
            break;
        }
        prev_step = step;
    }
    return PCS_STATUS_OK;
}

/* The objective at v and the status of a fresh solution: OK when converged and no state bound
   needed its slack; ACCEPTABLE when the iteration cap came first, or a state bound is violated by
   the softened optimum (still a fresh solution). */
static int finish(pcs_ws *ws, const pcs_real *v, bool converged, pcs_real *cost)
{
    pcs_real f = (pcs_real)0;
    ws->arg[0] = v;
    ws->arg[1] = ws->p;
    ws->res[0] = &f;
    if (PCS_FN(ws, nlp_f)(ws->arg, ws->res, ws->iw, ws->w, 0) != 0) {
        return PCS_STATUS_SOLVER_FAILED;
    }
    *cost = f;
    if (!converged || ws->sqp.qp.x[PCS_NV] > (pcs_real)PCS_SQP_SLACK_TOL) {
        return PCS_STATUS_ACCEPTABLE;
    }
    return PCS_STATUS_OK;
}

int pcs_backend_solve(pcs_ws *ws, pcs_real *v, int *iterations, pcs_real *cost)
{
    /* K = the calibration's sqp_iter (pcs_warm_up raises the cap: ws->iter_cap, no deadline), and one more
       for a step without a plan in the paper's mode: the cold start's allowance (from the cold guess the
       Gauss-Newton iteration needs K + 1 where a warm step needs K; docs/solver.md) */
    const int k = (int)ws->calib.sqp_iter;
    const int cap = ((ws->have_plan == 0) && (ws->calib.economic == 0)) ? (k + 1) : k;
    const int max_it = (ws->iter_cap > 0) ? ws->iter_cap : cap;
    bool converged = false;
    int rc;
    start_plan(ws, v);
    rc = iterate(ws, v, max_it, iterations, &converged);
    if (rc != (int)PCS_STATUS_OK) {
        return rc;
    }
    return finish(ws, v, converged, cost);
}

/*
 * The prepare/feedback split (acados' rti_phase).  pcs_prepare packs p with the
 * measurement the last step predicted, runs up to K - 1 SQP iterations from the
 * shifted plan (K = 1: none, the real-time iteration), and builds the last QP at
 * the plan they reach, with the sensitivities of its gradient and constraints to
 * the measured part of p.  pcs_feedback corrects that QP's vectors to first order
 * in the difference between the measurement and its prediction (H and the
 * constraint rows stay: the tangential predictor of the real-time iteration),
 * solves it and takes the full step.  The paper's mode only: the economic mode
 * is not split (pcs_backend_prepare).
 */
/* The feedback's QP solves its rows (the soft state rows: blower flow and coil temperature along the
   horizon, scaled to 0.01 kg/s and 1 K) to 1e-6 of a unit, not to the QP's 1e-9: it is the first-order
   correction of the prepared QP, whose own error (second order in the measurement's surprise) is far
   larger.  The rows that plan and coil ride along at several stages are otherwise re-added and dropped in
   turn for violations of 1e-6 .. 1e-10 (pcs bench's loop, step 206: 9 changes, 61k instructions;
   docs/solver.md).  The actuator and rate limits are simple bounds and keep the QP's tolerance; the final
   clip keeps every command in its bounds either way.  Single precision solves every QP to 1e-5 already,
   so there the feedback's rows are solved as any QP's. */
#ifndef PCS_SQP_FEEDBACK_ROW_TOL
#ifdef PCS_FLOAT
#define PCS_SQP_FEEDBACK_ROW_TOL 1e-5f
#else
#define PCS_SQP_FEEDBACK_ROW_TOL 1e-6
#endif
#endif
/* (at most 1e-3 of a row unit: pcs_qp_solve_work clamps a larger value to that) */

/* pcs_prepare's last linearisation, the sensitivities and pcs_qp_factor, in work units */
#define PREP_RESERVE ((2 * PCS_SQP_WORK_EVAL) + PCS_QP_WORK_PASS)

int pcs_backend_prepare(pcs_ws *ws, pcs_real *v, int *iterations)
{
    const int K = (int)ws->calib.sqp_iter;
    bool converged = false; /* (the feedback's own step decides its status) */
    int j, rc;
    *iterations = 0;
    if (ws->calib.economic != 0) {
        /* The economic mode does not split: its cost is far from least squares (the compressor's bilinear
           term, the comfort hinge) and its steps need the line search, so one QP from a plan prepared at a
           predicted measurement is no tangential predictor of its solution (docs/solver.md).  pcs_feedback
           solves the whole step. */
        return -1;
    }
    start_plan(ws, v);
    /* the last linearisation, its sensitivities and the factorisation, paid before the iterations
       (PCS_SQP_WORK_CALL > PREP_RESERVE) */
    spend(ws, PREP_RESERVE);
    rc = iterate(ws, v, K - 1, iterations, &converged);
    if ((rc != (int)PCS_STATUS_OK) || (linearise(ws, v) != 0)) {
        ws->sqp.qp.n_warm = 0;
        return -1;
    }
    ws->arg[0] = v;
    ws->arg[1] = ws->p;
    ws->res[0] = ws->sqp.dgrad;
    ws->res[1] = ws->sqp.dg;
    if (pcs_sqp_sens(ws->arg, ws->res, ws->iw, ws->w, 0) != 0) { /* (the paper's rendering: economic is 0 here) */
        ws->sqp.qp.n_warm = 0;
        return -1;
    }
    for (j = 0; j < PCS_NPMEAS; ++j) {
        ws->sqp.p_hat[j] = ws->p[j];
    }
    for (j = 0; j < PCS_NV; ++j) {
        ws->sqp.v_prep[j] = v[j];
    }
    (void)pcs_qp_factor(&ws->sqp.qp); /* the feedback changes g and b only; a failure is found again there */
    return 0;
}

int pcs_backend_feedback(pcs_ws *ws, pcs_real *v, int *iterations, pcs_real *cost)
{
    pcs_qp_workspace *qp = &ws->sqp.qp;
    pcs_real dm[PCS_NPMEAS];
    pcs_real step;
    int i, k, r, rc;
    int nz = 0;
    for (k = 0; k < PCS_NPMEAS; ++k) {
        dm[k] = ws->p[k] - ws->sqp.p_hat[k];
        if (!isfinite(dm[k])) {
            return PCS_STATUS_SOLVER_FAILED; /* cannot happen: both were validated */
        }
        nz += (dm[k] != (pcs_real)0) ? 1 : 0;
    }
    if (nz > 0) {
        for (i = 0; i < PCS_NV; ++i) {
            pcs_real s = (pcs_real)0;
            for (k = 0; k < PCS_NPMEAS; ++k) {
                s += ws->sqp.dgrad[i + (PCS_NV * k)] * dm[k];
            }
            qp->g[i] += ws->sqp.D[i] * s;
        }
        for (r = 0; r < PCS_QP_M1; ++r) {
            const int g = ws->sqp.row_g[r];
            if (g >= 0) {
                pcs_real s = (pcs_real)0;
                const pcs_real f = ((ws->sqp.row_side[r] == 0) ? PCS_R(1) : PCS_R(-1)) / pcs_g_scale[g];
                for (k = 0; k < PCS_NPMEAS; ++k) {
                    s += ws->sqp.dg[g + (PCS_NG * k)] * dm[k];
                }
                qp->b[r] -= f * s;
            }
        }
    }
    for (i = 0; i < PCS_NV; ++i) {
        v[i] = ws->sqp.v_prep[i];
    }
    ws->sqp.work = PCS_SQP_WORK_CALL; /* this call's own units (the QP's data came from pcs_prepare's) */
    rc = solve_qp_tol(ws, PCS_R(PCS_SQP_FEEDBACK_ROW_TOL));
    if (rc == PCS_SQP_NO_WORK) {
        return PCS_STATUS_WORK_BOUND; /* this QP alone needed more than the call's units */
    }
    if (rc != (int)PCS_STATUS_OK) {
        return rc;
    }
    /* the full step (the paper's mode only: see pcs_backend_prepare); converged -- status OK -- as in
       pcs_step: this last step below the tolerance */
    step = take_step(ws, v, false);
    *iterations = ws->prep_iter + 1;
    return finish(ws, v, step < (pcs_real)pcs_sqp_step_tol, cost);
}
