/*
 * pcs_common.c - the step shell shared by every backend: calibration
 * acceptance, input validation, warm start, fallback and the final clip that
 * keeps every command inside the actuator and rate bounds.  The checks and
 * the parameter packing themselves are rendered from design/fields.py
 * (pcs_fields.c); this file only sequences them.
 *
 * Contract (see pcs_mpc.h): whatever it is fed, pcs_step writes a finite
 * command inside [T_targ_min_C, T_targ_max_C] and |dW_bl_kgps| <=
 * dW_bl_max_kgps, with W_bl_kgps + dW_bl_kgps kept inside [W_bl_min_kgps,
 * W_bl_max_kgps] whenever the measured W_bl_kgps is trustworthy, and
 * returns a PCS_STATUS_* code.  No allocation, no I/O.
 *
 * Fallback chain (out->fallback): fresh solution -> the previous plan
 * shifted (PLAN, fewer than PCS_NP fallbacks in a row) -> the safe rule
 * (SAFE_RULE: benchmark blower law on the cabin error, evaporator target
 * at 3 degC, clipped) -> HOLD (only without a usable workspace).
 */
#include <math.h>
#include <stdbool.h>
#include <stddef.h>
#include <string.h>

#include "pcs_internal.h"
#include "pcs_nlp_funcs.h"

#define PCS_MAGIC 0x50435332u /* "PCS2" */
#define PCS_BOUND_TOL 1e-7

/* The caller's storage holds the internal state (compile-time check). */
typedef char pcs_ws_fits_in_pcs_workspace[(sizeof(pcs_ws) <= sizeof(pcs_workspace)) ? 1 : -1];

static int finite_in(pcs_real x, pcs_real lo, pcs_real hi)
{
    return isfinite(x) && x >= lo && x <= hi;
}

static pcs_real clampr(pcs_real x, pcs_real lo, pcs_real hi)
{
    return x < lo ? lo : (x > hi ? hi : x);
}

/* 0: initialised by this library; PCS_STATUS_NOT_INITIALISED (NULL, never initialised, or a copy);
   PCS_STATUS_BAD_CONFIG (initialised by a library of another build configuration). */
static int ws_state(const pcs_workspace *ws)
{
    const pcs_ws *w = PCS_WS_CONST(ws);
    if (ws == NULL || w->magic != PCS_MAGIC || w->self != (const void *)ws) {
        return PCS_STATUS_NOT_INITIALISED;
    }
    return (w->config_tag == PCS_CONFIG_TAG) ? 0 : (int)PCS_STATUS_BAD_CONFIG;
}

int pcs_is_initialised(const pcs_ws *w)
{
    return ws_state((const pcs_workspace *)(const void *)w) == 0;
}

uint32_t pcs_config_tag(void)
{
    return PCS_CONFIG_TAG;
}

static int w_trusted(const pcs_measurement *m)
{
    return m != NULL && finite_in(m->W_bl_kgps, PCS_RANGE_W_BL_KGPS_LO, PCS_RANGE_W_BL_KGPS_HI);
}

void pcs_default_calibration(pcs_calibration *calib)
{
    if (calib != NULL) {
        *calib = pcs_calibration_default;
    }
}

const char *pcs_status_message(int32_t status)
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

const char *pcs_problem_digest(void)
{
    return PCS_DIGEST;
}

/* Variable and constraint bounds: the generated pcs_nlp_bounds of the packed calibration. */
static int fill_bounds(pcs_ws *w)
{
    w->arg[0] = w->p;
    w->res[0] = w->lbv;
    w->res[1] = w->ubv;
    w->res[2] = w->lbg;
    w->res[3] = w->ubg;
    return pcs_nlp_bounds(w->arg, w->res, w->iw, w->w, 0);
}

/* Initial guess without a previous plan: no blower move, hold the target. */
static void cold_guess(const pcs_ws *w, pcs_real *v)
{
    int i;
    for (i = 0; i < PCS_NP; ++i) {
        v[2 * i] = PCS_R(0);
        v[2 * i + 1] = (pcs_real)clampr(w->T_targ_prev_C, w->calib.T_targ_min_C, w->calib.T_targ_max_C);
    }
}

/* The previous plan shifted one stage (last stage repeated), clipped; pcs_warm_up's as it is. */
static void shifted_plan(const pcs_ws *w, pcs_real *v)
{
    int i;
    if (!w->have_plan) {
        cold_guess(w, v);
        return;
    }
    for (i = 0; i < PCS_NV; ++i) { /* the stored plan is finite (write_output clips it) */
        /* pcs_warm_up's plan is for the coming step: not shifted */
        int src = (w->plan_now == 0) && (i + PCS_NU < PCS_NV) ? i + PCS_NU : i;
        v[i] = clampr(w->plan[src], w->lbv[i], w->ubv[i]);
    }
}

/* Indices into pcs_safe_rule (pcs_problem_data.c, from pcs.design.status.SAFE_RULE; PCS_SR_* in pcs_problem.h). */
#define SR_T_SET PCS_SR_T_SET_C
#define SR_ERR_LO PCS_SR_ERR_LO_K
#define SR_ERR_HI PCS_SR_ERR_HI_K
#define SR_W_LO PCS_SR_W_LO_KGPS
#define SR_W_HI PCS_SR_W_HI_KGPS
#define SR_T_TARG PCS_SR_T_EVAP_TARG_C

/*
 * The safe rule: the benchmark ATC (pcs.plant.benchmark) simplified to a
 * continuous law.  Blower flow towards W_lo + (W_hi - W_lo) * clip((T_cab -
 * T_set - err_lo) / (err_hi - err_lo), 0, 1), clipped to [W_bl_min_kgps,
 * W_bl_max_kgps] and moved at most dW_bl_max_kgps per stage; held
 * (dW_bl = 0) when T_cab_C or W_bl_kgps is not trusted.  Evaporator target:
 * the benchmark's fixed 3 degC clipped to [T_targ_min_C, T_targ_max_C].
 * Needs nothing but the calibration, so it works whatever the inputs are.
 */
static void safe_rule_plan(const pcs_ws *w, const pcs_measurement *m, pcs_real *v)
{
    const pcs_calibration *c = &w->calib;
    const pcs_real t_targ = clampr(pcs_safe_rule[SR_T_TARG], c->T_targ_min_C, c->T_targ_max_C);
    int w_ok = w_trusted(m);
    int t_ok = finite_in(m->T_cab_C, PCS_RANGE_T_CAB_C_LO, PCS_RANGE_T_CAB_C_HI);
    pcs_real flow = w_ok ? m->W_bl_kgps : PCS_R(0);
    pcs_real goal = flow;
    int i;
    if (w_ok && t_ok) {
        pcs_real x = (m->T_cab_C - pcs_safe_rule[SR_T_SET] - pcs_safe_rule[SR_ERR_LO]) /
                   (pcs_safe_rule[SR_ERR_HI] - pcs_safe_rule[SR_ERR_LO]);
        x = clampr(x, PCS_R(0), PCS_R(1));
        goal = pcs_safe_rule[SR_W_LO] + (pcs_safe_rule[SR_W_HI] - pcs_safe_rule[SR_W_LO]) * x;
        goal = clampr(goal, c->W_bl_min_kgps, c->W_bl_max_kgps);
    }
    for (i = 0; i < PCS_NP; ++i) {
        pcs_real dw = (w_ok && t_ok) ? clampr(goal - flow, -c->dW_bl_max_kgps, c->dW_bl_max_kgps) : PCS_R(0);
        flow += dw;
        v[2 * i] = (pcs_real)dw;
        v[2 * i + 1] = (pcs_real)t_targ;
    }
}

static void monitor_restart(pcs_monitor *mon);

static void reset_plan(pcs_ws *w)
{
    w->have_plan = 0;
    w->fallback_run = 0;
    w->T_targ_prev_C = PCS_R(0.5) * (w->calib.T_targ_min_C + w->calib.T_targ_max_C);
    (void)memset(w->plan, 0, sizeof(w->plan));
    monitor_restart(&w->mon);
    w->qp_iter = 0;
    w->work_used = 0;
    w->plan_now = 0;
    w->warm_now = 0;
    w->prepared = 0;
    w->have_meas_hat = 0;
    pcs_backend_forget(w); /* cold start: forget the backend's warm-start memory too */
}

void pcs_reset(pcs_workspace *ws)
{
    if (ws_state(ws) != 0) {
        return;
    }
    reset_plan(PCS_WS(ws));
}

int32_t pcs_init_checked(pcs_workspace *ws, const pcs_calibration *calib, uint32_t config_tag,
                         size_t workspace_bytes)
{
    pcs_ws *w;
    pcs_calibration given;
    if (ws == NULL) {
        return PCS_STATUS_NULL_ARGUMENT;
    }
    if (config_tag != PCS_CONFIG_TAG || workspace_bytes != sizeof(pcs_workspace)) {
        return PCS_STATUS_BAD_CONFIG; /* the caller's header is another build's: do not touch its storage */
    }
    w = PCS_WS(ws);
    given = calib != NULL ? *calib : pcs_calibration_default; /* calib may point into ws */
    if (ws_state(ws) == 0) {
        pcs_backend_free(w); /* only an initialisation of this library is trusted (any contents are accepted) */
    }
    (void)memset(ws, 0, sizeof(*ws));
    if (pcs_nlp_funcs_casadi_real_size() != (int)sizeof(pcs_real) ||
        pcs_nlp_funcs_casadi_int_size() != (int)sizeof(int)) {
        /* pcs_nlp_funcs.c was compiled with another precision than this file
           (build it with -DPCS_FLOAT -Dcasadi_real=float, or neither) */
        return PCS_STATUS_BAD_CALIBRATION;
    }
    if (pcs_check_calibration(&given) >= 0) {
        w->calib = pcs_calibration_default;
        return PCS_STATUS_BAD_CALIBRATION;
    }
    w->calib = given;
    pcs_pack_calibration(w->p, &w->calib);
    if (fill_bounds(w) != 0 || pcs_backend_init(w) != 0) {
        pcs_backend_free(w);
        return PCS_STATUS_SOLVER_FAILED;
    }
    w->magic = PCS_MAGIC;
    w->config_tag = PCS_CONFIG_TAG;
    w->self = (const void *)ws;
    reset_plan(w);
    return PCS_STATUS_OK;
}

void pcs_get_calibration(const pcs_workspace *ws, pcs_calibration *calib)
{
    if (calib == NULL) {
        return;
    }
    if (ws_state(ws) != 0) {
        *calib = pcs_calibration_default;
        return;
    }
    *calib = PCS_WS_CONST(ws)->calib;
}

void pcs_free(pcs_workspace *ws)
{
    if (ws == NULL) {
        return;
    }
    if (ws_state(ws) != 0) {
        return; /* not this library's: nothing to release, and its storage is left alone */
    }
    pcs_backend_free(PCS_WS(ws));
    PCS_WS(ws)->magic = 0;
}

void pcs_get_stats(const pcs_workspace *ws, pcs_stats *stats)
{
    if (stats == NULL) {
        return;
    }
    if (ws_state(ws) != 0) {
        (void)memset(stats, 0, sizeof(*stats));
        return;
    }
    *stats = PCS_WS_CONST(ws)->stats;
}

int pcs_eval_predict(pcs_ws *w, const pcs_real *v, pcs_real *t_evap, pcs_real *w_bl, pcs_real *dacp,
                     pcs_real *paper_cost, pcs_real *t_cab, pcs_real *p_elec, pcs_real *p_edf)
{
    w->arg[0] = v;
    w->arg[1] = w->p;
    w->res[0] = t_evap;
    w->res[1] = w_bl;
    w->res[2] = dacp;
    w->res[3] = paper_cost;
    w->res[4] = t_cab;
    w->res[5] = p_elec;
    w->res[6] = p_edf;
    return PCS_FN(w, predict)(w->arg, w->res, w->iw, w->w, 0);
}

/* A solution is accepted only if finite and inside the variable bounds. */
static int plan_ok(const pcs_ws *w, const pcs_real *v, pcs_real cost)
{
    int i;
    if (!isfinite(cost)) {
        return 0;
    }
    for (i = 0; i < PCS_NV; ++i) {
        if (!isfinite(v[i]) || v[i] < w->lbv[i] - (pcs_real)PCS_BOUND_TOL ||
            v[i] > w->ubv[i] + (pcs_real)PCS_BOUND_TOL) {
            return 0;
        }
    }
    return 1;
}

/* Rate- and range-safe blower move given the measured flow (if trusted). */
static pcs_real safe_dw(const pcs_calibration *c, pcs_real w_meas, int trusted, pcs_real dw)
{
    pcs_real lo = -c->dW_bl_max_kgps;
    pcs_real hi = c->dW_bl_max_kgps;
    const pcs_real move = isfinite(dw) ? dw : PCS_R(0);
    if (trusted == 0) {
        return PCS_R(0);
    }
    if (c->W_bl_min_kgps - w_meas > lo) {
        lo = c->W_bl_min_kgps - w_meas;
    }
    if (c->W_bl_max_kgps - w_meas < hi) {
        hi = c->W_bl_max_kgps - w_meas;
    }
    if (lo > hi) { /* measured flow outside its bounds by more than one move */
        return w_meas < c->W_bl_min_kgps ? c->dW_bl_max_kgps : -c->dW_bl_max_kgps;
    }
    return clampr(move, lo, hi);
}

/* Writes *out; returns 1 when the predictions of stages 0 and 1 were written (the monitor's next reference). */
static int write_output(pcs_ws *w, const pcs_measurement *m, int valid_inputs, const pcs_real *v, int status,
                         int fallback, int iterations, pcs_real cost, pcs_output *out)
{
    const pcs_calibration *c = &w->calib;
    const int trusted = w_trusted(m);
    int i;
    int predicted = 0;
    pcs_real paper_cost = (pcs_real)0;
    for (i = 0; i < PCS_NP; ++i) {
        out->dW_plan_kgps[i] =
            clampr(isfinite(v[2 * i]) ? v[2 * i] : PCS_R(0), -c->dW_bl_max_kgps, c->dW_bl_max_kgps);
        out->T_evap_targ_plan_C[i] = clampr(isfinite(v[2 * i + 1]) ? v[2 * i + 1] : c->T_targ_max_C,
                                            c->T_targ_min_C, c->T_targ_max_C);
    }
    out->dW_bl_kgps = safe_dw(c, trusted ? m->W_bl_kgps : PCS_R(0), trusted, out->dW_plan_kgps[0]);
    out->T_evap_targ_C = out->T_evap_targ_plan_C[0];
    out->dW_plan_kgps[0] = out->dW_bl_kgps;
    out->status = status;
    out->fallback = fallback;
    out->iterations = iterations;
    out->qp_iterations = w->qp_iter;
    out->work_units = w->work_used;
    out->cost_W = isfinite(cost) ? cost : PCS_R(0);
    (void)memset(out->T_evap_pred_C, 0, sizeof(out->T_evap_pred_C));
    (void)memset(out->W_bl_pred_kgps, 0, sizeof(out->W_bl_pred_kgps));
    (void)memset(out->DACP_pred_W, 0, sizeof(out->DACP_pred_W));
    (void)memset(out->T_cab_pred_C, 0, sizeof(out->T_cab_pred_C));
    (void)memset(out->P_elec_pred_W, 0, sizeof(out->P_elec_pred_W));
    out->u_fan_req = PCS_R(0); /* no request: the vehicle's own fan map */
    if (valid_inputs != 0) {
        pcs_real tmp_v[PCS_NV], te[PCS_NPREV], wb[PCS_NPREV], pd[PCS_NPREV], tc[PCS_NPREV], pe[PCS_NPREV];
        pcs_real pf[PCS_NPREV];
        for (i = 0; i < PCS_NP; ++i) {
            tmp_v[2 * i] = (pcs_real)out->dW_plan_kgps[i];
            tmp_v[2 * i + 1] = (pcs_real)out->T_evap_targ_plan_C[i];
        }
        if (pcs_eval_predict(w, tmp_v, te, wb, pd, &paper_cost, tc, pe, pf) == 0) {
            for (i = 0; i < PCS_NPREV; ++i) {
                if (isfinite(te[i]) && isfinite(wb[i]) && isfinite(pd[i]) && isfinite(tc[i]) && isfinite(pe[i])) {
                    out->T_evap_pred_C[i] = te[i];
                    out->W_bl_pred_kgps[i] = wb[i];
                    out->DACP_pred_W[i] = pd[i];
                    out->T_cab_pred_C[i] = tc[i];
                    out->P_elec_pred_W[i] = pe[i];
                    if (i <= 1) {
                        predicted++;
                    }
                }
            }
            /* The fan duty the plan priced for the coming period (its first predicted stage): the fan
               law P = P_max u^3 inverted, inside 0..1.  Only with a fresh solution: a fallback step
               sends no request, so the vehicle's own fan map (closed on the head pressure) takes over. */
            if ((c->economic != 0) && (c->edf_request != 0) && (status <= (int)PCS_STATUS_ACCEPTABLE) &&
                isfinite(pf[1]) && (pf[1] > PCS_R(0))) {
                out->u_fan_req = clampr(PCS_CBRT(pf[1] / c->P_EDF_max_W), PCS_R(0), PCS_R(1));
            }
        }
    }
    out->paper_cost_W = isfinite(paper_cost) ? paper_cost : PCS_R(0);
    /* Remember what was commanded: the next warm start and fallback. */
    for (i = 0; i < PCS_NP; ++i) {
        w->plan[2 * i] = (pcs_real)out->dW_plan_kgps[i];
        w->plan[2 * i + 1] = (pcs_real)out->T_evap_targ_plan_C[i];
    }
    w->have_plan = 1;
    w->plan_now = 0;
    w->warm_now = 0;
    w->prepared = 0; /* a preparation is for one step */
    w->T_targ_prev_C = out->T_evap_targ_C;
    return predicted == 2;
}

/* The hold command: the workspace's calibration when it is initialised,
   the generation-time defaults otherwise. */
static void hold_output(const pcs_workspace *ws, const pcs_measurement *m, int status, pcs_output *out)
{
    const pcs_calibration *c =
        ws_state(ws) == 0 ? &PCS_WS_CONST(ws)->calib : &pcs_calibration_default;
    const int trusted = w_trusted(m);
    int i;
    (void)memset(out, 0, sizeof(*out));
    out->dW_bl_kgps = safe_dw(c, trusted ? m->W_bl_kgps : PCS_R(0), trusted, PCS_R(0));
    out->T_evap_targ_C = c->T_targ_max_C;
    for (i = 0; i < PCS_NP; ++i) {
        out->T_evap_targ_plan_C[i] = c->T_targ_max_C;
    }
    out->dW_plan_kgps[0] = out->dW_bl_kgps;
    out->status = status;
    out->fallback = PCS_FALLBACK_HOLD;
}

/*
 * Sensor plausibility (calibration plaus_*; docs/reliability.md "Sensor
 * plausibility").  Each step, for T_evap, T_cab and W_bl, a reading that
 * passed its range check is compared with the last reading and with the
 * value the controller predicted for it at the last step (T_evap from the
 * model along the returned plan; W_bl as the last flow plus the commanded
 * move; T_cab from the cabin model in the economic mode, held otherwise):
 *   JUMP   |x - x_prev| > plaus_jump_*
 *   MODEL  |x - x_pred| > plaus_tol_*     (T_cab: economic mode only; held,
 *                                         it would repeat the jump check)
 *   FROZEN |x - x_prev| <= plaus_frozen_* while |x_pred - x_used| >=
 *          plaus_motion_*, plaus_frozen_steps steps in a row
 * A flagged channel is replaced by its substitute (its prediction) and the
 * safe rule takes over.  While a channel is flagged, every cause found is
 * added; it heals after plaus_heal_steps steps in a row without any cause
 * (no jump, within plaus_tol_* of the substitute, and a frozen reading
 * moving), or after plaus_heal_max_steps steps, when the reading is accepted
 * again as the new baseline.  A step without predictions (a bad preview, or
 * a model evaluation that failed) keeps the flags, and the next reading is
 * compared with the values used, held; only a range failure
 * (BAD_MEASUREMENT) restarts the monitor on the next valid reading.
 */
static void monitor_restart(pcs_monitor *mon)
{
    (void)memset(mon, 0, sizeof(*mon));
}

/* Checks the readings of m, writes the values to use into *mu; returns the PCS_SENSOR_* bits now set. */
static int monitor_check(pcs_ws *w, const pcs_measurement *m, pcs_measurement *mu)
{
    const pcs_calibration *c = &w->calib;
    pcs_monitor *mon = &w->mon;
    const pcs_real x[PCS_NSENSOR] = {m->T_evap_C, m->T_cab_C, m->W_bl_kgps};
    const pcs_real jump[PCS_NSENSOR] = {c->plaus_jump_T_evap_K, c->plaus_jump_T_cab_K, c->plaus_jump_W_bl_kgps};
    const pcs_real tol[PCS_NSENSOR] = {c->plaus_tol_T_evap_K, c->plaus_tol_T_cab_K, c->plaus_tol_W_bl_kgps};
    const pcs_real frz[PCS_NSENSOR] = {c->plaus_frozen_T_evap_K, c->plaus_frozen_T_cab_K, c->plaus_frozen_W_bl_kgps};
    const pcs_real mov[PCS_NSENSOR] = {c->plaus_motion_T_evap_K, c->plaus_motion_T_cab_K, c->plaus_motion_W_bl_kgps};
    const int bit[PCS_NSENSOR][3] = {
        {PCS_SENSOR_T_EVAP_JUMP, PCS_SENSOR_T_EVAP_MODEL, PCS_SENSOR_T_EVAP_FROZEN},
        {PCS_SENSOR_T_CAB_JUMP, PCS_SENSOR_T_CAB_MODEL, PCS_SENSOR_T_CAB_FROZEN},
        {PCS_SENSOR_W_BL_JUMP, PCS_SENSOR_W_BL_MODEL, PCS_SENSOR_W_BL_FROZEN}};
    pcs_real u[PCS_NSENSOR];
    int mask = 0;
    int ch;
    *mu = *m;
    if (c->plaus_on == 0 || !mon->have) {
        monitor_restart(mon); /* off, or the first reading after init, reset or a bad step: the baseline */
        for (ch = 0; ch < PCS_NSENSOR; ++ch) {
            mon->prev[ch] = x[ch];
            mon->used[ch] = x[ch];
        }
        return 0;
    }
    for (ch = 0; ch < PCS_NSENSOR; ++ch) {
        const pcs_real moved = PCS_FABS(x[ch] - mon->prev[ch]);
        const pcs_real off = PCS_FABS(x[ch] - mon->pred[ch]);
        /* W_bl's reference is the command (always there); T_evap's and T_cab's a model prediction, when
           the last step made one (T_cab: in the economic mode only) */
        const bool pred_ok = (ch == 2) || (mon->pred_ok != 0);
        const bool model_on = pred_ok && ((ch != 1) || (c->economic != 0));
        const bool is_jump = moved > jump[ch];
        const bool is_off = model_on && (off > tol[ch]);
        u[ch] = x[ch];
        {
            int f = 0; /* the causes present now */
            mon->n_frozen[ch] = (pred_ok && moved <= frz[ch] && PCS_FABS(mon->pred[ch] - mon->used[ch]) >= mov[ch])
                                    ? mon->n_frozen[ch] + 1 : 0;
            if (is_jump) {
                f |= bit[ch][0];
            }
            if (is_off) {
                f |= bit[ch][1];
            }
            if (mon->n_frozen[ch] >= c->plaus_frozen_steps) {
                f |= bit[ch][2];
            }
            if (mon->flags[ch] == 0) {
                if (f != 0) {
                    mon->flags[ch] = f;
                    mon->n_heal[ch] = 0;
                    mon->n_flagged[ch] = 0;
                }
            } else {
                /* flagged: new causes add up; a step counts towards healing only without any cause (and,
                   for a frozen reading, with the reading moving) */
                const bool ok = (f == 0) && (((mon->flags[ch] & bit[ch][2]) == 0) || (moved > frz[ch]));
                mon->flags[ch] |= f;
                mon->n_flagged[ch]++;
                mon->n_heal[ch] = ok ? mon->n_heal[ch] + 1 : 0;
                if (mon->n_heal[ch] >= c->plaus_heal_steps ||
                    mon->n_flagged[ch] >= c->plaus_heal_max_steps) {
                    mon->flags[ch] = 0; /* healed, or accepted again as the new baseline */
                    mon->n_frozen[ch] = 0;
                }
            }
        }
        if (mon->flags[ch] != 0) {
            u[ch] = mon->pred[ch]; /* the substitute */
            mask |= mon->flags[ch];
        }
        mon->prev[ch] = x[ch];
        mon->used[ch] = u[ch];
    }
    mu->T_evap_C = u[0];
    mu->T_cab_C = u[1];
    mu->W_bl_kgps = u[2];
    return mask;
}

/* After the output is written: the predictions the next step's readings are checked against.  Without
   model predictions (a bad preview, a failed evaluation) the flags are kept, T_evap and T_cab are held
   and only their jump check runs on the next step; a bad measurement (meas_ok = 0) restarts the monitor. */
static void monitor_remember(pcs_ws *w, int meas_ok, int predicted, const pcs_output *out)
{
    pcs_monitor *mon = &w->mon;
    int ch;
    if (w->calib.plaus_on == 0 || !meas_ok) {
        monitor_restart(mon);
        return;
    }
    mon->pred[2] = mon->used[2] + out->dW_bl_kgps; /* the command is known whatever the status */
    if (!predicted) {
        mon->pred[0] = mon->used[0]; /* no model prediction: substitutes held, the model and frozen checks */
        mon->pred[1] = mon->used[1]; /* of T_evap and T_cab skip the next step */
        mon->pred_ok = 0;
    } else {
        mon->pred[0] = out->T_evap_pred_C[1];
        mon->pred[1] = out->T_cab_pred_C[1];
        mon->pred_ok = 1;
    }
    for (ch = 0; ch < PCS_NSENSOR; ++ch) {
        if (!isfinite(mon->pred[ch])) {
            mon->pred[ch] = mon->used[ch];
        }
    }
    mon->have = 1;
}

int32_t pcs_inject_solver_failure(pcs_workspace *ws, int32_t n_steps)
{
#ifdef PCS_TEST_HOOKS
    if (ws_state(ws) != 0) {
        return -1;
    }
    PCS_WS(ws)->inject_fail = n_steps > 0 ? (int)n_steps : 0;
    return 0;
#else
    (void)ws;
    (void)n_steps;
    return -1;
#endif
}

/* Where the shell's solution comes from. */
#define PHASE_STEP 0     /* pcs_step: the whole solve */
#define PHASE_FEEDBACK 1 /* pcs_feedback: the prepared one (preview NULL: none was prepared) */

/* 1 if the preview is given and valid; a prepared one (pcs_prepare checked it, the workspace holds it) is. */
static int preview_ok(const pcs_ws *w, const pcs_preview *preview, int phase)
{
    if (preview == NULL) {
        return 0;
    }
    if ((phase == PHASE_FEEDBACK) && (w->prepared == 2)) {
        return 1;
    }
    return pcs_preview_ok(preview, &w->calib);
}

/* A preparation used up by anything but its pcs_feedback (a pcs_step, or a call rejected for a NULL argument):
   its active set, which belongs to the preparation's preview and plan, goes with it. */
static void use_up_preparation(pcs_ws *w)
{
    if (w->prepared == 2) {
        w->warm_now = 0;
        pcs_backend_forget(w);
    }
    w->prepared = 0;
}

/* The step shell of pcs_step and pcs_feedback: checks, plausibility, the solve, the fallback
   chain, the output and the monitor's and pcs_prepare's memory of this step. */
static int32_t step_shell(pcs_workspace *ws, const pcs_measurement *meas, const pcs_preview *preview, pcs_output *out,
                          int phase)
{
    pcs_ws *w;
    pcs_real v[PCS_NV];
    pcs_real cost = (pcs_real)0;
    int iterations = 0;
    int status;
    int fallback = PCS_FALLBACK_NONE;
    int valid;
    int implausible = 0;
    int predicted;
    pcs_measurement mu; /* the measurement as used: implausible readings replaced by their substitutes */
    if (out == NULL || ws == NULL || meas == NULL || (preview == NULL && phase == PHASE_STEP)) {
        if ((ws != NULL) && (ws_state(ws) == 0)) {
            use_up_preparation(PCS_WS(ws)); /* a step was due: the preparation is used up, as by any step */
        }
        if (out != NULL) {
            hold_output(ws, meas, PCS_STATUS_NULL_ARGUMENT, out);
        }
        return PCS_STATUS_NULL_ARGUMENT;
    }
    w = PCS_WS(ws);
    status = ws_state(ws);
    if (status != 0) {
        hold_output(ws, meas, status, out); /* NOT_INITIALISED or BAD_CONFIG */
        return status;
    }
    w->stats.n_steps++;
    if (phase == PHASE_STEP) {
        use_up_preparation(w); /* pcs_step solves the whole step itself, from the last step's plan */
    }
    if (w->prepared != 2) { /* (pcs_step has used any preparation up above) */
        w->qp_iter = 0; /* (a prepared step counts pcs_prepare's QP changes and work too) */
        w->work_used = 0;
    }
    shifted_plan(w, v);
    mu = *meas;
    if (!pcs_measurement_ok(meas)) {
        status = PCS_STATUS_BAD_MEASUREMENT;
        valid = 0;
        pcs_backend_forget(w); /* the plan moves on without a solve */
    } else if ((implausible = monitor_check(w, meas, &mu)) != 0 || (preview_ok(w, preview, phase) == 0)) {
        if (implausible && (preview_ok(w, preview, phase) != 0)) {
            status = PCS_STATUS_IMPLAUSIBLE_MEASUREMENT; /* the safe rule on the substitutes; no solve */
            valid = 1;
            pcs_pack_step(w->p, &mu, preview, w->T_targ_prev_C);
        } else {
            /* no preview (pcs_feedback without pcs_prepare) or a bad one: wins over the monitor, whose
               flags and substitutes stay */
            status = (preview == NULL) ? PCS_STATUS_NOT_PREPARED : PCS_STATUS_BAD_PREVIEW;
            valid = 0;
        }
        pcs_backend_forget(w);
    } else {
        valid = 1;
        pcs_pack_step(w->p, &mu, preview, w->T_targ_prev_C);
#ifdef PCS_TEST_HOOKS
        if (w->inject_fail > 0) {
            w->inject_fail--;
            pcs_backend_forget(w);
            status = PCS_STATUS_SOLVER_FAILED; /* fault injection: the optimiser is not called */
        } else
#endif
        if ((phase == PHASE_FEEDBACK) && (w->prepared == 2)) {
            status = pcs_backend_feedback(w, v, &iterations, &cost);
        } else {
            status = pcs_backend_solve(w, v, &iterations, &cost);
        }
        if ((status <= (int)PCS_STATUS_ACCEPTABLE) && (plan_ok(w, v, cost) == 0)) {
            status = PCS_STATUS_SOLVER_FAILED;
        }
        if (status < 0 || status >= PCS_NSTATUS) {
            status = PCS_STATUS_SOLVER_FAILED; /* a backend code outside the enum */
        }
    }
    if (status > (int)PCS_STATUS_ACCEPTABLE) {
        w->stats.n_fallback++;
        if (w->fallback_run < PCS_NP) {
            w->fallback_run++;
        }
        if ((w->have_plan != 0) && (w->fallback_run < PCS_NP) && (status != (int)PCS_STATUS_IMPLAUSIBLE_MEASUREMENT)) {
            fallback = PCS_FALLBACK_PLAN;
            shifted_plan(w, v);
        } else {
            fallback = PCS_FALLBACK_SAFE_RULE;
            safe_rule_plan(w, &mu, v);
        }
    } else {
        w->fallback_run = 0;
    }
    if (status >= 0 && status < PCS_NSTATUS) {
        w->stats.status_count[status]++;
    }
    w->stats.last_status = status;
    w->stats.last_iterations = iterations;
    if (iterations > w->stats.max_iterations) {
        w->stats.max_iterations = iterations;
    }
    predicted = write_output(w, &mu, valid, v, status, fallback, iterations, cost, out);
    out->sensor_fault = implausible;
    if ((implausible & ((int)PCS_SENSOR_W_BL_JUMP | (int)PCS_SENSOR_W_BL_MODEL | (int)PCS_SENSOR_W_BL_FROZEN)) != 0) {
        out->W_bl_pred_kgps[0] = mu.W_bl_kgps; /* exactly the substitute the command was clipped against */
    }
    monitor_remember(w, (status != (int)PCS_STATUS_BAD_MEASUREMENT) ? 1 : 0, ((valid != 0) && (predicted != 0)) ? 1 : 0,
                     out);
    /* pcs_prepare's starting point for the next step: this measurement as used, with the model's
       one-step predictions of what the controller moves (T_evap, W_bl) */
    w->have_meas_hat = 0;
    if ((valid != 0) && (predicted != 0)) {
        w->meas_hat = mu;
        w->meas_hat.T_evap_C = out->T_evap_pred_C[1];
        w->meas_hat.W_bl_kgps = out->W_bl_pred_kgps[1];
        w->have_meas_hat = 1;
    }
    return status;
}

int32_t pcs_step(pcs_workspace *ws, const pcs_measurement *meas, const pcs_preview *preview, pcs_output *out)
{
    return step_shell(ws, meas, preview, out, PHASE_STEP);
}

int32_t pcs_prepare(pcs_workspace *ws, const pcs_preview *preview)
{
    pcs_ws *w;
    pcs_real v[PCS_NV];
    int iterations = 0;
    int status;
    if (ws == NULL) {
        return PCS_STATUS_NULL_ARGUMENT;
    }
    status = ws_state(ws);
    if (status != 0) {
        return status; /* NOT_INITIALISED or BAD_CONFIG: nothing written */
    }
    w = PCS_WS(ws);
    if (preview == NULL) {
        w->prepared = 0; /* replaces an earlier preparation: nothing prepared */
        return PCS_STATUS_NULL_ARGUMENT;
    }
    w->prep_pv = *preview;
    w->prepared = 1; /* pcs_feedback will use this preview */
    w->prep_iter = 0;
    w->qp_iter = 0;
    w->work_used = 0;
    if (!pcs_preview_ok(preview, &w->calib)) {
        return PCS_STATUS_BAD_PREVIEW; /* pcs_feedback reports it again, with its fallback */
    }
    if ((w->have_meas_hat == 0) || !pcs_measurement_ok(&w->meas_hat)) {
        return PCS_STATUS_NOT_PREPARED; /* nothing to predict from: pcs_feedback solves the whole step */
    }
    shifted_plan(w, v);
    pcs_pack_step(w->p, &w->meas_hat, preview, w->T_targ_prev_C);
    status = pcs_backend_prepare(w, v, &iterations); /* (sets warm_now when it moves the warm start) */
    w->prep_iter = iterations;
    if (status != 0) {
        return PCS_STATUS_NOT_PREPARED; /* no split, or the preparation failed: pcs_feedback solves */
    }
    w->prepared = 2;
    return PCS_STATUS_OK;
}

int32_t pcs_feedback(pcs_workspace *ws, const pcs_measurement *meas, pcs_output *out)
{
    const pcs_preview *pv = NULL;
    if ((ws != NULL) && (ws_state(ws) == 0) && (PCS_WS(ws)->prepared != 0)) {
        pv = &PCS_WS(ws)->prep_pv;
    }
    return step_shell(ws, meas, pv, out, PHASE_FEEDBACK);
}

int32_t pcs_warm_up(pcs_workspace *ws, const pcs_measurement *meas, const pcs_preview *preview)
{
    pcs_ws *w;
    pcs_real v[PCS_NV];
    pcs_real cost = (pcs_real)0;
    int iterations = 0;
    int status;
    int i;
    if (ws == NULL || meas == NULL || preview == NULL) {
        return PCS_STATUS_NULL_ARGUMENT;
    }
    status = ws_state(ws);
    if (status != 0) {
        return status;
    }
    w = PCS_WS(ws);
    reset_plan(w); /* from cold, whatever came before */
    if (!pcs_measurement_ok(meas)) {
        return PCS_STATUS_BAD_MEASUREMENT;
    }
    if (!pcs_preview_ok(preview, &w->calib)) {
        return PCS_STATUS_BAD_PREVIEW;
    }
    cold_guess(w, v);
    pcs_pack_step(w->p, meas, preview, w->T_targ_prev_C);
    w->iter_cap = PCS_SQP_MAX_ITER; /* no deadline: iterate to convergence */
    status = pcs_backend_solve(w, v, &iterations, &cost);
    w->iter_cap = 0;
    if ((status <= (int)PCS_STATUS_ACCEPTABLE) && (plan_ok(w, v, cost) == 0)) {
        status = PCS_STATUS_SOLVER_FAILED;
    }
    if (status < 0 || status >= PCS_NSTATUS) {
        status = PCS_STATUS_SOLVER_FAILED;
    }
    w->qp_iter = 0;
    w->work_used = 0;
    if (status > (int)PCS_STATUS_ACCEPTABLE) {
        pcs_backend_forget(w);
        return status; /* the workspace stays as after pcs_reset */
    }
    for (i = 0; i < PCS_NV; ++i) {
        w->plan[i] = clampr(v[i], w->lbv[i], w->ubv[i]);
    }
    w->have_plan = 1;
    w->plan_now = 1; /* the next step starts from this plan as it is */
    w->warm_now = 1; /* and from its final active set */
    w->meas_hat = *meas;
    w->have_meas_hat = 1;
    return status;
}

size_t pcs_sizeof_workspace(void)
{
    return sizeof(pcs_workspace);
}

int32_t pcs_sizeof_real(void)
{
    return (int)sizeof(pcs_real);
}
