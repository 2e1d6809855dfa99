/*
 * pcs_common.c - the controller logic shared by every backend:
 * calibration checks, input validation, warm start, fallback and the
 * final clip that keeps every command inside the actuator and rate bounds.
 *
 * Contract (see pcs_mpc.h): whatever it is fed, pcs_step writes a finite
 * command inside [T_targ_min, T_targ_max] and |dW_bl| <= dW_bl_max, with
 * W_bl + dW_bl kept inside [W_bl_min, W_bl_max] whenever the measured W_bl
 * is trustworthy, and returns a PCS_STATUS_* code.  No allocation, no I/O.
 *
 * Fallback chain (out->fallback): fresh solution -> the previous plan
 * shifted (PLAN, fewer than PCS_NP fallbacks in a row) -> the safe rule
 * (SAFE_RULE: benchmark blower law on the cabin error, evaporator target
 * at 3 degC, clipped) -> HOLD (only without a usable workspace).
 */
#include <math.h>
#include <stddef.h>
#include <string.h>

#include "pcs_internal.h"
#include "pcs_nlp_funcs.h"

#define PCS_MAGIC 0x50435331u /* "PCS1" */
#define PCS_BOUND_TOL 1e-7

static int finite_in(double x, double lo, double hi)
{
    return isfinite(x) && x >= lo && x <= hi;
}

static double clampd(double x, double lo, double hi)
{
    return x < lo ? lo : (x > hi ? hi : x);
}

static pcs_real clampr(pcs_real x, pcs_real lo, pcs_real hi)
{
    return x < lo ? lo : (x > hi ? hi : x);
}

static int calibration_ok(const pcs_calibration *c)
{
    const double *d = (const double *)c;
    size_t i;
    for (i = 0; i < sizeof(pcs_calibration) / sizeof(double); ++i) {
        if (!isfinite(d[i]) || fabs(d[i]) > PCS_CALIB_ABS_MAX) {
            return 0; /* also keeps every field inside float range */
        }
    }
    for (i = 0; i < PCS_NGAMMA; ++i) {
        if (fabs(c->gamma[i]) > PCS_GAMMA_MAX) {
            return 0; /* the model cannot overflow over the horizon */
        }
    }
    return c->c_p > 0.0 && c->alpha > 0.0 && c->rho_dW >= 0.0 && c->rho_dT >= 0.0 &&
           c->W_bl_min >= 0.0 && c->W_bl_min <= c->W_bl_max && c->dW_bl_max > 0.0 &&
           c->T_targ_min > 0.0 /* freeze protection: the target stays above 0 degC */ &&
           c->T_targ_max <= pcs_range_hi[PCS_RANGE_T_EVAP] && c->W_bl_max <= pcs_range_hi[PCS_RANGE_W_BL] &&
           c->dW_bl_max <= pcs_range_hi[PCS_RANGE_W_BL] &&
           c->T_targ_min < c->T_targ_max && c->sqp_iter >= 1.0 && c->sqp_iter <= PCS_SQP_MAX_ITER &&
           c->sqp_iter == floor(c->sqp_iter) && c->soft_penalty > 0.0 && c->soft_l2 > 0.0 && c->kappa_T >= 0.0;
}

void pcs_default_calibration(pcs_calibration *calib)
{
    if (calib != NULL) {
        *calib = pcs_calibration_default;
    }
}

const char *pcs_status_message(int status)
{
    if (status < 0 || status >= PCS_NSTATUS) {
        return "unknown status";
    }
    return pcs_status_messages[status];
}

const char *pcs_backend_name(void)
{
    return pcs_backend_id;
}

void pcs_fill_bounds(pcs_workspace *ws)
{
    const pcs_calibration *c = &ws->calib;
    int i;
    for (i = 0; i < PCS_NP; ++i) {
        ws->lbv[2 * i] = (pcs_real)-c->dW_bl_max;
        ws->ubv[2 * i] = (pcs_real)c->dW_bl_max;
        ws->lbv[2 * i + 1] = (pcs_real)c->T_targ_min;
        ws->ubv[2 * i + 1] = (pcs_real)c->T_targ_max;
        ws->lbg[i] = (pcs_real)c->W_bl_min;
        ws->ubg[i] = (pcs_real)c->W_bl_max;
        ws->lbg[PCS_NP + i] = (pcs_real)c->T_evap_min;
        ws->ubg[PCS_NP + i] = (pcs_real)PCS_INF;
        ws->lbg[2 * PCS_NP + i] = (pcs_real)-PCS_INF;
        ws->ubg[2 * PCS_NP + i] = 0;
    }
}

/* Initial guess without a previous plan: no blower move, hold the target. */
static void cold_guess(const pcs_workspace *ws, pcs_real *v)
{
    int i;
    for (i = 0; i < PCS_NP; ++i) {
        v[2 * i] = 0.0;
        v[2 * i + 1] = (pcs_real)clampd(ws->T_targ_prev, ws->calib.T_targ_min, ws->calib.T_targ_max);
    }
}

/* The previous plan shifted one stage (last stage repeated), clipped. */
static void shifted_plan(const pcs_workspace *ws, pcs_real *v)
{
    int i;
    if (!ws->have_plan) {
        cold_guess(ws, v);
        return;
    }
    for (i = 0; i < PCS_NV; ++i) { /* the stored plan is finite (write_output clips it) */
        int src = i + PCS_NU < PCS_NV ? i + PCS_NU : i;
        v[i] = clampr(ws->plan[src], ws->lbv[i], ws->ubv[i]);
    }
}

/* Indices into pcs_safe_rule (pcs_problem_data.c, from pcs.design.status.SAFE_RULE). */
#define SR_T_SET 0
#define SR_ERR_LO 1
#define SR_ERR_HI 2
#define SR_W_LO 3
#define SR_W_HI 4
#define SR_T_TARG 5

/*
 * The safe rule: the benchmark ATC (pcs.plant.benchmark) simplified to a
 * continuous law.  Blower flow towards W_lo + (W_hi - W_lo) * clip((T_cab -
 * T_set - err_lo) / (err_hi - err_lo), 0, 1), clipped to [W_bl_min,
 * W_bl_max] and moved at most dW_bl_max per stage; held (dW_bl = 0) when
 * T_cab or W_bl is not trusted.  Evaporator target: the benchmark's fixed
 * 3 degC clipped to [T_targ_min, T_targ_max].  Needs nothing but the
 * calibration, so it works whatever the inputs are.
 */
static void safe_rule_plan(const pcs_workspace *ws, const pcs_measurement *m, pcs_real *v)
{
    const pcs_calibration *c = &ws->calib;
    const double t_targ = clampd(pcs_safe_rule[SR_T_TARG], c->T_targ_min, c->T_targ_max);
    int w_ok = finite_in(m->W_bl, pcs_range_lo[PCS_RANGE_W_BL], pcs_range_hi[PCS_RANGE_W_BL]);
    int t_ok = finite_in(m->T_cab, pcs_range_lo[PCS_RANGE_T_CAB], pcs_range_hi[PCS_RANGE_T_CAB]);
    double w = w_ok ? m->W_bl : 0.0;
    double w_goal = w;
    int i;
    if (w_ok && t_ok) {
        double x = (m->T_cab - pcs_safe_rule[SR_T_SET] - pcs_safe_rule[SR_ERR_LO]) /
                   (pcs_safe_rule[SR_ERR_HI] - pcs_safe_rule[SR_ERR_LO]);
        x = clampd(x, 0.0, 1.0);
        w_goal = pcs_safe_rule[SR_W_LO] + (pcs_safe_rule[SR_W_HI] - pcs_safe_rule[SR_W_LO]) * x;
        w_goal = clampd(w_goal, c->W_bl_min, c->W_bl_max);
    }
    for (i = 0; i < PCS_NP; ++i) {
        double dw = (w_ok && t_ok) ? clampd(w_goal - w, -c->dW_bl_max, c->dW_bl_max) : 0.0;
        w += dw;
        v[2 * i] = (pcs_real)dw;
        v[2 * i + 1] = (pcs_real)t_targ;
    }
}

void pcs_reset(pcs_workspace *ws)
{
    if (ws == NULL || ws->magic != PCS_MAGIC) {
        return;
    }
    ws->have_plan = 0;
    ws->fallback_run = 0;
    ws->T_targ_prev = 0.5 * (ws->calib.T_targ_min + ws->calib.T_targ_max);
    memset(ws->plan, 0, sizeof(ws->plan));
    ws->qp_iter = 0;
    ws->qp.n_warm = 0; /* cold start: forget the QP's active set too */
}

int pcs_init(pcs_workspace *ws, const pcs_calibration *calib)
{
    if (ws == NULL) {
        return PCS_STATUS_NULL_ARGUMENT;
    }
    pcs_calibration given = calib != NULL ? *calib : pcs_calibration_default; /* calib may point into ws */
    if (ws->magic == PCS_MAGIC) {
        pcs_backend_free(ws);
    }
    memset(ws, 0, sizeof(*ws));
    if (pcs_nlp_funcs_casadi_real_size() != (int)sizeof(pcs_real) ||
        pcs_nlp_funcs_casadi_int_size() != (int)sizeof(int)) {
        /* pcs_nlp_funcs.c was compiled with another precision than this file
           (build it with -DPCS_FLOAT -Dcasadi_real=float, or neither) */
        return PCS_STATUS_BAD_CALIBRATION;
    }
    ws->calib = given;
    if (!calibration_ok(&ws->calib)) {
        ws->calib = pcs_calibration_default;
        return PCS_STATUS_BAD_CALIBRATION;
    }
    pcs_fill_bounds(ws);
    if (pcs_backend_init(ws) != 0) {
        pcs_backend_free(ws);
        return PCS_STATUS_SOLVER_FAILED;
    }
    ws->magic = PCS_MAGIC;
    pcs_reset(ws);
    return PCS_STATUS_OK;
}

void pcs_free(pcs_workspace *ws)
{
    if (ws == NULL) {
        return;
    }
    if (ws->magic == PCS_MAGIC) {
        pcs_backend_free(ws);
    }
    ws->magic = 0;
}

void pcs_get_stats(const pcs_workspace *ws, pcs_stats *stats)
{
    if (stats == NULL) {
        return;
    }
    if (ws == NULL || ws->magic != PCS_MAGIC) {
        memset(stats, 0, sizeof(*stats));
        return;
    }
    *stats = ws->stats;
}

static int measurement_ok(const pcs_measurement *m)
{
    return finite_in(m->T_evap, pcs_range_lo[PCS_RANGE_T_EVAP], pcs_range_hi[PCS_RANGE_T_EVAP]) &&
           finite_in(m->W_bl, pcs_range_lo[PCS_RANGE_W_BL], pcs_range_hi[PCS_RANGE_W_BL]) &&
           finite_in(m->T_cab, pcs_range_lo[PCS_RANGE_T_CAB], pcs_range_hi[PCS_RANGE_T_CAB]) &&
           finite_in(m->T_amb, pcs_range_lo[PCS_RANGE_T_AMB], pcs_range_hi[PCS_RANGE_T_AMB]) &&
           finite_in(m->COP, pcs_range_lo[PCS_RANGE_COP], pcs_range_hi[PCS_RANGE_COP]);
}

static int preview_ok(const pcs_workspace *ws, const pcs_preview *pv)
{
    int i;
    for (i = 0; i < PCS_NPREV; ++i) {
        if (!finite_in(pv->P_targ[i], pcs_range_lo[PCS_RANGE_P_TARG], pcs_range_hi[PCS_RANGE_P_TARG]) ||
            !finite_in(pv->beta[i], pcs_range_lo[PCS_RANGE_BETA], pcs_range_hi[PCS_RANGE_BETA]) ||
            !finite_in(pv->T_evap_max[i], pcs_range_lo[PCS_RANGE_T_EVAP_MAX],
                       pcs_range_hi[PCS_RANGE_T_EVAP_MAX])) {
            return 0;
        }
        if (i > 0 && pv->T_evap_max[i] < ws->calib.T_evap_min) {
            return 0; /* empty state constraint set: infeasible by construction */
        }
    }
    return 1;
}

static void fill_params(pcs_workspace *ws, const pcs_measurement *m, const pcs_preview *pv)
{
    pcs_real *p = ws->p;
    const pcs_calibration *c = &ws->calib;
    int i;
    p[PCS_P_T_EVAP0] = (pcs_real)(m->T_evap);
    p[PCS_P_W_BL0] = (pcs_real)(m->W_bl);
    p[PCS_P_T_CAB] = (pcs_real)(m->T_cab);
    p[PCS_P_T_AMB] = (pcs_real)(m->T_amb);
    p[PCS_P_COP] = (pcs_real)(m->COP);
    p[PCS_P_T_TARG_PREV] = (pcs_real)(ws->T_targ_prev);
    for (i = 0; i < PCS_NPREV; ++i) {
        p[PCS_P_P_TARG + i] = (pcs_real)pv->P_targ[i];
        p[PCS_P_BETA + i] = (pcs_real)pv->beta[i];
        p[PCS_P_T_EVAP_MAX + i] = (pcs_real)pv->T_evap_max[i];
    }
    for (i = 0; i < PCS_NGAMMA; ++i) {
        p[PCS_P_GAMMA + i] = (pcs_real)c->gamma[i];
    }
    p[PCS_P_C_P] = (pcs_real)(c->c_p);
    p[PCS_P_ALPHA] = (pcs_real)(c->alpha);
    p[PCS_P_RHO_DW] = (pcs_real)(c->rho_dW);
    p[PCS_P_RHO_DT] = (pcs_real)(c->rho_dT);
    p[PCS_P_DW_BL_MAX] = (pcs_real)(c->dW_bl_max);
    p[PCS_P_T_TARG_SPAN] = (pcs_real)(c->T_targ_max - c->T_targ_min);
    p[PCS_P_KAPPA_T] = (pcs_real)(c->kappa_T);
    p[PCS_P_T_TARG_MAX] = (pcs_real)(c->T_targ_max);
}

int pcs_eval_predict(pcs_workspace *ws, const pcs_real *v, pcs_real *t_evap, pcs_real *w_bl,
                     pcs_real *dacp, pcs_real *paper_cost)
{
    ws->arg[0] = v;
    ws->arg[1] = ws->p;
    ws->res[0] = t_evap;
    ws->res[1] = w_bl;
    ws->res[2] = dacp;
    ws->res[3] = paper_cost;
    return pcs_predict(ws->arg, ws->res, ws->iw, ws->w, 0);
}

/* A solution is accepted only if finite and inside the variable bounds. */
static int plan_ok(const pcs_workspace *ws, const pcs_real *v, pcs_real cost)
{
    int i;
    if (!isfinite(cost)) {
        return 0;
    }
    for (i = 0; i < PCS_NV; ++i) {
        if (!isfinite(v[i]) || v[i] < ws->lbv[i] - (pcs_real)PCS_BOUND_TOL || v[i] > ws->ubv[i] + (pcs_real)PCS_BOUND_TOL) {
            return 0;
        }
    }
    return 1;
}

/* Rate- and range-safe blower move given the measured flow (if trusted). */
static double safe_dw(const pcs_calibration *c, double w_meas, int w_trusted, double dw)
{
    double lo = -c->dW_bl_max;
    double hi = c->dW_bl_max;
    if (!isfinite(dw)) {
        dw = 0.0;
    }
    if (!w_trusted) {
        return 0.0;
    }
    if (c->W_bl_min - w_meas > lo) {
        lo = c->W_bl_min - w_meas;
    }
    if (c->W_bl_max - w_meas < hi) {
        hi = c->W_bl_max - w_meas;
    }
    if (lo > hi) { /* measured flow outside its bounds by more than one move */
        return w_meas < c->W_bl_min ? c->dW_bl_max : -c->dW_bl_max;
    }
    return clampd(dw, lo, hi);
}

static void write_output(pcs_workspace *ws, const pcs_measurement *m, int valid_inputs,
                         const pcs_real *v, int status, int fallback, int iterations, pcs_real cost,
                         pcs_output *out)
{
    const pcs_calibration *c = &ws->calib;
    int w_trusted = m != NULL && finite_in(m->W_bl, pcs_range_lo[PCS_RANGE_W_BL],
                                           pcs_range_hi[PCS_RANGE_W_BL]);
    int i;
    pcs_real paper_cost = 0;
    for (i = 0; i < PCS_NP; ++i) {
        out->dW_plan[i] = clampd(isfinite(v[2 * i]) ? v[2 * i] : 0.0, -c->dW_bl_max, c->dW_bl_max);
        out->T_evap_targ_plan[i] =
            clampd(isfinite(v[2 * i + 1]) ? v[2 * i + 1] : c->T_targ_max, c->T_targ_min, c->T_targ_max);
    }
    out->dW_bl = safe_dw(c, w_trusted ? m->W_bl : 0.0, w_trusted, out->dW_plan[0]);
    out->T_evap_targ = out->T_evap_targ_plan[0];
    out->dW_plan[0] = out->dW_bl;
    out->status = status;
    out->fallback = fallback;
    out->iterations = iterations;
    out->qp_iterations = ws->qp_iter;
    out->cost = isfinite(cost) ? cost : 0.0;
    memset(out->T_evap_pred, 0, sizeof(out->T_evap_pred));
    memset(out->W_bl_pred, 0, sizeof(out->W_bl_pred));
    memset(out->DACP_pred, 0, sizeof(out->DACP_pred));
    if (valid_inputs) {
        pcs_real tmp_v[PCS_NV], te[PCS_NPREV], wb[PCS_NPREV], pd[PCS_NPREV];
        for (i = 0; i < PCS_NP; ++i) {
            tmp_v[2 * i] = (pcs_real)out->dW_plan[i];
            tmp_v[2 * i + 1] = (pcs_real)out->T_evap_targ_plan[i];
        }
        if (pcs_eval_predict(ws, tmp_v, te, wb, pd, &paper_cost) == 0) {
            for (i = 0; i < PCS_NPREV; ++i) {
                if (isfinite(te[i]) && isfinite(wb[i]) && isfinite(pd[i])) {
                    out->T_evap_pred[i] = te[i];
                    out->W_bl_pred[i] = wb[i];
                    out->DACP_pred[i] = pd[i];
                }
            }
        }
    }
    out->paper_cost = isfinite(paper_cost) ? paper_cost : 0.0;
    /* Remember what was commanded: the next warm start and fallback. */
    for (i = 0; i < PCS_NP; ++i) {
        ws->plan[2 * i] = (pcs_real)out->dW_plan[i];
        ws->plan[2 * i + 1] = (pcs_real)out->T_evap_targ_plan[i];
    }
    ws->have_plan = 1;
    ws->T_targ_prev = out->T_evap_targ;
}

/* The hold command: the workspace's calibration when it is initialised,
   the generation-time defaults otherwise. */
static void hold_output(const pcs_workspace *ws, const pcs_measurement *m, int status, pcs_output *out)
{
    const pcs_calibration *c =
        (ws != NULL && ws->magic == PCS_MAGIC) ? &ws->calib : &pcs_calibration_default;
    int w_trusted = m != NULL && finite_in(m->W_bl, pcs_range_lo[PCS_RANGE_W_BL],
                                           pcs_range_hi[PCS_RANGE_W_BL]);
    int i;
    memset(out, 0, sizeof(*out));
    out->dW_bl = safe_dw(c, w_trusted ? m->W_bl : 0.0, w_trusted, 0.0);
    out->T_evap_targ = c->T_targ_max;
    for (i = 0; i < PCS_NP; ++i) {
        out->T_evap_targ_plan[i] = c->T_targ_max;
    }
    out->dW_plan[0] = out->dW_bl;
    out->status = status;
    out->fallback = PCS_FALLBACK_HOLD;
}

int pcs_inject_solver_failure(pcs_workspace *ws, int n_steps)
{
#ifdef PCS_NO_FAULT_INJECTION
    (void)ws;
    (void)n_steps;
    return -1;
#else
    if (ws == NULL || ws->magic != PCS_MAGIC) {
        return -1;
    }
    ws->inject_fail = n_steps > 0 ? n_steps : 0;
    return 0;
#endif
}

int pcs_step(pcs_workspace *ws, const pcs_measurement *meas, const pcs_preview *preview,
             pcs_output *out)
{
    pcs_real v[PCS_NV];
    pcs_real cost = 0;
    int iterations = 0;
    int status;
    int fallback = PCS_FALLBACK_NONE;
    int valid;
    if (out == NULL) {
        return PCS_STATUS_NULL_ARGUMENT;
    }
    if (ws == NULL || meas == NULL || preview == NULL) {
        hold_output(ws, meas, PCS_STATUS_NULL_ARGUMENT, out);
        return PCS_STATUS_NULL_ARGUMENT;
    }
    if (ws->magic != PCS_MAGIC) {
        hold_output(ws, meas, PCS_STATUS_NOT_INITIALISED, out);
        return PCS_STATUS_NOT_INITIALISED;
    }
    ws->stats.n_steps++;
    ws->qp_iter = 0;
    shifted_plan(ws, v);
    if (!measurement_ok(meas)) {
        status = PCS_STATUS_BAD_MEASUREMENT;
        valid = 0;
        ws->qp.n_warm = 0; /* the plan moves on without a solve: its QP active set no longer fits */
    } else if (!preview_ok(ws, preview)) {
        status = PCS_STATUS_BAD_PREVIEW;
        valid = 0;
        ws->qp.n_warm = 0;
    } else {
        valid = 1;
        fill_params(ws, meas, preview);
#ifndef PCS_NO_FAULT_INJECTION
        if (ws->inject_fail > 0) {
            ws->inject_fail--;
            ws->qp.n_warm = 0;
            status = PCS_STATUS_SOLVER_FAILED; /* fault injection: the optimiser is not called */
        } else
#endif
        {
            status = pcs_backend_solve(ws, v, &iterations, &cost);
        }
        if (status <= PCS_STATUS_ACCEPTABLE && !plan_ok(ws, v, cost)) {
            status = PCS_STATUS_SOLVER_FAILED;
        }
        if (status < 0 || status >= PCS_NSTATUS) {
            status = PCS_STATUS_SOLVER_FAILED; /* a backend code outside the enum */
        }
    }
    if (status > PCS_STATUS_ACCEPTABLE) {
        ws->stats.n_fallback++;
        if (ws->fallback_run < PCS_NP) {
            ws->fallback_run++;
        }
        if (ws->have_plan && ws->fallback_run < PCS_NP) {
            fallback = PCS_FALLBACK_PLAN;
            shifted_plan(ws, v);
        } else {
            fallback = PCS_FALLBACK_SAFE_RULE;
            safe_rule_plan(ws, meas, v);
        }
    } else {
        ws->fallback_run = 0;
    }
    if (status >= 0 && status < PCS_NSTATUS) {
        ws->stats.status_count[status]++;
    }
    ws->stats.last_status = status;
    ws->stats.last_iterations = iterations;
    if (iterations > ws->stats.max_iterations) {
        ws->stats.max_iterations = iterations;
    }
    write_output(ws, meas, valid, v, status, fallback, iterations, cost, out);
    return status;
}

size_t pcs_sizeof_workspace(void)
{
    return sizeof(pcs_workspace);
}

int pcs_sizeof_real(void)
{
    return (int)sizeof(pcs_real);
}
