/*
 * pcs_fuzz.c - seeded random and adversarial driver of the controller API
 * (the fuzz target of the reliability contract, pcs_mpc.h).
 *
 * Usage: pcs_<backend>_fuzz [N_INPUTS [SEED]]     (defaults 100000, 1)
 *
 * Built with -DPCS_SANITIZE=ON (AddressSanitizer + UndefinedBehavior-
 * Sanitizer, no recovery: the first finding aborts with a report) it is the
 * sanitizer run of CI.  Each of the N_INPUTS iterations feeds one input to
 * the API -- mostly pcs_step with a measurement and a preview whose values
 * come from a mix of nominal values and adversarial ones (NaN, +-Inf, huge,
 * denormal, -0, just outside the accepted range, random bit patterns),
 * sometimes pcs_init with a random (often inconsistent) calibration, calls
 * with NULL pointers, pcs_reset, forced optimiser failures, pcs_get_stats,
 * pcs_warm_up, and the step as pcs_prepare then pcs_feedback (or
 * pcs_feedback alone, unprepared) --
 * and checks the contract on every output: a status inside the enum, a
 * fallback code inside its enum and consistent with the status, a finite
 * command inside [T_targ_min, T_targ_max], |dW_bl| <= dW_bl_max, W_bl +
 * dW_bl moved into [W_bl_min, W_bl_max] when the measured W_bl is trusted,
 * finite plans and predictions.  The state fed back is the command applied
 * to the previous measurement (a crude closed loop), so that long runs of
 * valid inputs reach the optimiser from many warm starts.
 *
 * Prints one summary line "fuzz: backend ... inputs N steps S ... violations
 * V" and exits 1 when V > 0 (a sanitizer finding exits non-zero itself).
 */
#include <float.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "pcs_mpc.h"

static unsigned long long rng_state;

static unsigned long long rng_next(void)
{
    /* xorshift64*, deterministic across platforms */
    rng_state ^= rng_state >> 12;
    rng_state ^= rng_state << 25;
    rng_state ^= rng_state >> 27;
    return rng_state * 2685821657736338717ULL;
}

static double uniform(double lo, double hi)
{
    double u = (double)(rng_next() >> 11) * (1.0 / 9007199254740992.0);
    return lo + (hi - lo) * u;
}

static pcs_real uniform_r(double lo, double hi)
{
    return (pcs_real)uniform(lo, hi);
}

static int chance(int percent)
{
    return (int)(rng_next() % 100ULL) < percent;
}

/* The extremes of pcs_real (float with -DPCS_FLOAT, else double) and an integer of its width. */
#ifdef PCS_FLOAT
#define REAL_MAX FLT_MAX
#define REAL_MIN FLT_MIN
#define REAL_TRUE_MIN 1.40129846e-45f
#define REAL_JUST_OUT 1e-6 /* relative: just outside a range, still outside after rounding to float */
typedef uint32_t real_bits;
#else
#define REAL_MAX DBL_MAX
#define REAL_MIN DBL_MIN
#define REAL_TRUE_MIN 4.9e-324
#define REAL_JUST_OUT 1e-12
typedef unsigned long long real_bits;
#endif

/* A value for a field whose accepted range is [lo, hi]: nominal (in range)
   most of the time, else one of the adversarial classes (in pcs_real). */
static pcs_real value(double lo, double hi, int bad_percent)
{
    pcs_real bits;
    real_bits raw;
    if (!chance(bad_percent)) {
        return (pcs_real)uniform(lo, hi);
    }
    switch ((int)(rng_next() % 14ULL)) {
    case 0: return NAN;
    case 1: return INFINITY;
    case 2: return -INFINITY;
    case 3: return REAL_MAX;
    case 4: return -REAL_MAX;
    case 5: return REAL_TRUE_MIN; /* smallest denormal */
    case 6: return (pcs_real)-0.0;
    case 7: return (pcs_real)(lo - uniform(REAL_JUST_OUT, 1.0) * (1.0 + fabs(lo)));
    case 8: return (pcs_real)(hi + uniform(REAL_JUST_OUT, 1.0) * (1.0 + fabs(hi)));
    case 9: return (pcs_real)lo;
    case 10: return (pcs_real)hi;
    case 11: return (pcs_real)uniform(-1e30, 1e30);
    case 12: return REAL_MIN * (pcs_real)uniform(-1.0, 1.0); /* denormal range */
    default:
        raw = (real_bits)rng_next();
        memcpy(&bits, &raw, sizeof bits);
        return bits; /* any bit pattern: NaNs with payloads, denormals, ... */
    }
}

/* A whole-number calibration value: nominal small counts, else an adversarial one. */
static int32_t int_value(void)
{
    switch ((int)(rng_next() % 8ULL)) {
    case 0: return INT32_MIN;
    case 1: return INT32_MAX;
    case 2: return -1;
    case 3: return 0;
    case 4: return (int32_t)(rng_next() & 0x7FFFFFFFULL) - (int32_t)(rng_next() & 0x7FFFFFFFULL);
    default: return (int32_t)(rng_next() % 30ULL);
    }
}

/* Values in pcs_calibration, arrays counted element by element (the field list of pcs_config.h). */
#define PCS_COUNT_FIELD(ctype, name, len) +(len)
enum { N_CALIB_VALUES = 0 PCS_CALIBRATION_FIELDS(PCS_COUNT_FIELD) };
#undef PCS_COUNT_FIELD

/* Which field types are real (the X-macro's ctype token: pcs_real or int32_t). */
#define IS_REAL_pcs_real 1
#define IS_REAL_int32_t 0

/* Set the which-th calibration value to anything (by its own type). */
static void corrupt_calibration_value(pcs_calibration *c, int which)
{
    int idx = 0, j;
#define PCS_CORRUPT_FIELD(ctype, name, len)                                 \
    for (j = 0; j < (len); ++j, ++idx) {                                    \
        if (idx == which) {                                                 \
            ctype *slot = (ctype *)(void *)&c->name + j;                    \
            if (IS_REAL_##ctype) {                                          \
                *(pcs_real *)(void *)slot = value(-10.0, 10.0, 60);         \
            } else {                                                        \
                *(int32_t *)(void *)slot = int_value();                     \
            }                                                               \
        }                                                                   \
    }
    /* a scalar field is its own one-element array (len 1: index 0 only) */
    /* cppcheck-suppress objectIndex */
    PCS_CALIBRATION_FIELDS(PCS_CORRUPT_FIELD)
#undef PCS_CORRUPT_FIELD
}

static void random_calibration(pcs_calibration *c)
{
    pcs_default_calibration(c);
    if (chance(50)) {
        return; /* defaults */
    }
    if (chance(50)) {
        /* a plausible calibration: bounds jittered, mostly consistent */
        c->T_targ_min_C = uniform_r(-1.0, 5.0);
        c->T_targ_max_C = uniform_r(4.0, 15.0);
        c->W_bl_min_kgps = uniform_r(0.0, 0.1);
        c->W_bl_max_kgps = uniform_r(0.08, 0.3);
        c->dW_bl_max_kgps = uniform_r(0.001, 0.1);
        c->T_evap_min_C = uniform_r(-2.0, 3.0);
        c->sqp_iter = (int32_t)(1 + (int)(rng_next() % 6ULL));
        if (chance(50)) { /* the sensor plausibility monitor on, thresholds jittered */
            c->plaus_on = 1;
            c->plaus_jump_T_cab_K = uniform_r(0.1, 3.0);
            c->plaus_tol_T_evap_K = uniform_r(0.1, 6.0);
            c->plaus_tol_W_bl_kgps = uniform_r(0.001, 0.05);
            c->plaus_frozen_steps = (int32_t)(1 + (int)(rng_next() % 6ULL));
            c->plaus_heal_steps = (int32_t)(1 + (int)(rng_next() % 4ULL));
        }
        if (chance(50)) { /* the economic mode (pcs-eco's calibration) */
            c->economic = 1;
            c->alpha_W_kW2 = 10.0;
            c->rho_SET_W_K2 = chance(70) ? (pcs_real)1e5 : uniform_r(0.0, 1e6);
            c->rho_dT_W = c->rho_dW_W = uniform_r(0.0, 1000.0);
        }
        c->edf_request = chance(70) ? 1 : 0; /* the fan duty request (ignored outside the economic mode) */
        c->P_EDF_max_W = uniform_r(100.0, 1000.0);
        return;
    }
    /* adversarial: one or more fields anything */
    do {
        corrupt_calibration_value(c, (int)(rng_next() % (unsigned long long)N_CALIB_VALUES));
    } while (chance(30));
}

static int check_output(const pcs_calibration *c, const pcs_measurement *m, int status,
                        const pcs_output *o)
{
#ifdef PCS_FLOAT
    const double tol = 1e-6; /* the float build's sums carry float rounding */
#else
    const double tol = 1e-9;
#endif
    int i, bad = 0;
    const int w_flagged = (o->sensor_fault & (PCS_SENSOR_W_BL_JUMP | PCS_SENSOR_W_BL_MODEL | PCS_SENSOR_W_BL_FROZEN)) != 0;
    const double w_meas = w_flagged ? o->W_bl_pred_kgps[0] : m->W_bl_kgps; /* the monitor's substitute */
    int w_trusted = isfinite(w_meas) && w_meas >= 0.0 && w_meas <= 0.5;
    if (status < 0 || status >= PCS_NSTATUS || o->status != status) bad |= 1;
    if (o->fallback < PCS_FALLBACK_NONE || o->fallback > PCS_FALLBACK_HOLD) bad |= 2;
    if ((status <= PCS_STATUS_ACCEPTABLE) != (o->fallback == PCS_FALLBACK_NONE)) bad |= 2;
    if (!isfinite(o->dW_bl_kgps) || !isfinite(o->T_evap_targ_C)) bad |= 4;
    if (fabs(o->dW_bl_kgps) > c->dW_bl_max_kgps + tol) bad |= 8;
    if (o->T_evap_targ_C < c->T_targ_min_C - tol || o->T_evap_targ_C > c->T_targ_max_C + tol) bad |= 16;
    if (o->T_evap_targ_C <= 0.0) bad |= 16; /* freeze protection */
    if (o->sensor_fault != 0 && (c->plaus_on < 0.5 || !((status == PCS_STATUS_IMPLAUSIBLE_MEASUREMENT &&
                                                        o->fallback == PCS_FALLBACK_SAFE_RULE) ||
                                                       status == PCS_STATUS_BAD_PREVIEW ||
                                                       status == PCS_STATUS_NOT_PREPARED))) bad |= 256;
    if (w_trusted) {
        double w = w_meas + o->dW_bl_kgps;
        int reachable = w_meas >= c->W_bl_min_kgps - c->dW_bl_max_kgps && w_meas <= c->W_bl_max_kgps + c->dW_bl_max_kgps;
        if (reachable && (w < c->W_bl_min_kgps - tol || w > c->W_bl_max_kgps + tol)) bad |= 32;
        if (!reachable && !((w_meas < c->W_bl_min_kgps && o->dW_bl_kgps > 0.0) || (w_meas > c->W_bl_max_kgps && o->dW_bl_kgps < 0.0)))
            bad |= 32;
    } else if (o->dW_bl_kgps != 0.0) {
        bad |= 32;
    }
    for (i = 0; i < PCS_NP; ++i) {
        if (!isfinite(o->dW_plan_kgps[i]) || fabs(o->dW_plan_kgps[i]) > c->dW_bl_max_kgps + tol ||
            !isfinite(o->T_evap_targ_plan_C[i]) || o->T_evap_targ_plan_C[i] < c->T_targ_min_C - tol ||
            o->T_evap_targ_plan_C[i] > c->T_targ_max_C + tol) bad |= 64;
    }
    for (i = 0; i < PCS_NPREV; ++i) {
        if (!isfinite(o->T_evap_pred_C[i]) || !isfinite(o->W_bl_pred_kgps[i]) || !isfinite(o->DACP_pred_W[i]) ||
            !isfinite(o->T_cab_pred_C[i]) || !isfinite(o->P_elec_pred_W[i])) bad |= 128;
    }
    if (!isfinite(o->cost_W) || !isfinite(o->paper_cost_W)) bad |= 128;
    /* the fan duty request: finite, 0..1, and none unless the economic mode asks for it */
    if (!isfinite(o->u_fan_req) || o->u_fan_req < 0.0 || o->u_fan_req > 1.0) bad |= 512;
    if (o->u_fan_req != 0.0 && (c->economic == 0 || c->edf_request == 0 || status > PCS_STATUS_ACCEPTABLE)) bad |= 512;
    return bad;
}

int main(int argc, char **argv)
{
    static pcs_workspace ws; /* zero-initialised: the first steps run before pcs_init */
    pcs_calibration calib, active;
    pcs_measurement m;
    pcs_preview pv;
    pcs_output out;
    pcs_stats st;
    long n = argc > 1 ? atol(argv[1]) : 100000L;
    long k, steps = 0, inits = 0, inits_rejected = 0, nulls = 0, injected = 0, violations = 0, split = 0, warm_ups = 0;
    long by_status[PCS_NSTATUS], by_fallback[4];
    int initialised = 0, i, bad_pct = 10;
    rng_state = 0x9E3779B97F4A7C15ULL ^ (unsigned long long)(argc > 2 ? atol(argv[2]) : 1L);
    if (rng_state == 0) rng_state = 1;
    memset(by_status, 0, sizeof by_status);
    memset(by_fallback, 0, sizeof by_fallback);
    memset(&out, 0, sizeof out);
    pcs_default_calibration(&active);
    m.T_evap_C = 8.0;
    m.W_bl_kgps = (pcs_real)0.1;
    m.T_cab_C = 30.0;
    m.T_amb_C = 35.0;
    m.COP = 2.0;
    pcs_neutral_inputs(&m, &pv);
    for (k = 0; k < n; ++k) {
        int status, bad;
        const pcs_calibration *ref;
        unsigned long long what = rng_next() % 1000ULL;
        if (what < 5 || (k == 20 && !initialised)) {
            int rc;
            random_calibration(&calib);
            if (k == 20) {
                pcs_default_calibration(&calib); /* after 20 calls before init: a valid workspace */
            }
            rc = pcs_init(&ws, chance(5) ? NULL : &calib);
            inits++;
            if (rc == PCS_STATUS_OK) {
                initialised = 1;
                pcs_get_stats(&ws, &st);
                pcs_get_calibration(&ws, &active);
            } else {
                if (rc != PCS_STATUS_BAD_CALIBRATION && rc != PCS_STATUS_SOLVER_FAILED) violations++;
                initialised = 0;
                inits_rejected++;
            }
            continue;
        }
        if (what < 8) {
            pcs_reset(chance(20) ? NULL : &ws);
            continue;
        }
        if (what < 12) {
            pcs_inject_solver_failure(&ws, (int)(rng_next() % 15ULL));
            injected++;
            continue;
        }
        if (what < 14) {
            pcs_get_stats(chance(20) ? NULL : &ws, &st);
            pcs_get_stats(&ws, NULL);
            continue;
        }
        if (what < 24) {
            bad_pct = (int)(rng_next() % 40ULL); /* change the adversarial mix now and then */
        }
        /* measurement: nominal evolution or adversarial */
        if (chance(70)) {
            m.T_evap_C = chance(bad_pct) ? value(-30.0, 60.0, 100) : uniform_r(-1.0, 20.0);
            m.W_bl_kgps = isfinite(m.W_bl_kgps) && isfinite(out.dW_bl_kgps) && chance(80) ? m.W_bl_kgps + out.dW_bl_kgps
                                                                             : value(0.0, 0.5, bad_pct);
            m.T_cab_C = value(15.0, 50.0, bad_pct);
            m.T_amb_C = value(-10.0, 45.0, bad_pct);
            m.COP = value(0.5, 8.0, bad_pct);
            m.T_int_C = m.T_cab_C + value(-5.0, 15.0, bad_pct);
            m.q_cab_K = value(-0.1, 0.3, bad_pct);
            m.q_int_K = value(0.0, 0.05, bad_pct);
            m.w_cab_kgkg = value(0.002, 0.025, bad_pct);
            m.m_src_kgps = value(-2e-4, 5e-4, bad_pct);
            m.SET_C = value(20.0, 45.0, bad_pct);
            m.s_Tcab = value(0.1, 0.9, bad_pct);
            m.s_Tint = value(0.1, 0.6, bad_pct);
            m.s_w_K_gkg = value(0.05, 0.5, bad_pct);
        } else {
            m.T_evap_C = value(-30.0, 60.0, 30);
            m.W_bl_kgps = value(0.0, 0.5, 30);
            m.T_cab_C = value(-40.0, 85.0, 30);
            m.T_amb_C = value(-40.0, 60.0, 30);
            m.COP = value(0.2, 20.0, 30);
            m.T_int_C = value(-40.0, 85.0, 30);
            m.q_cab_K = value(-5.0, 5.0, 30);
            m.q_int_K = value(-5.0, 5.0, 30);
            m.w_cab_kgkg = value(0.0, 0.05, 30);
            m.m_src_kgps = value(-0.01, 0.01, 30);
            m.SET_C = value(-40.0, 80.0, 30);
            m.s_Tcab = value(0.0, 5.0, 30);
            m.s_Tint = value(0.0, 5.0, 30);
            m.s_w_K_gkg = value(0.0, 5.0, 30);
        }
        {
            double p0 = uniform(0.0, 3500.0), tb = uniform(3.0, 12.0);
            for (i = 0; i < PCS_NPREV; ++i) {
                pv.P_targ_W[i] = chance(bad_pct / 4) ? value(-2000.0, 20000.0, 100) : (pcs_real)(p0 + uniform(-200.0, 200.0));
                pv.beta[i] = chance(bad_pct / 4) ? value(0.0, 5.0, 100) : uniform_r(0.8, 1.2);
                pv.T_evap_max_C[i] = chance(bad_pct / 4) ? value(-30.0, 60.0, 100) : (pcs_real)tb;
                pv.speed_preview_kmh[i] = chance(bad_pct / 4) ? value(0.0, 250.0, 100) : uniform_r(0.0, 120.0);
                pv.SET_max_C[i] = chance(bad_pct / 4) ? value(-100.0, 200.0, 100) : m.SET_C + uniform_r(-1.0, 0.5);
            }
        }
        if (chance(1)) {
            int w0 = chance(30), m0 = chance(50), p0 = chance(50), o0 = chance(10);
            nulls++;
            status = pcs_step(w0 ? NULL : &ws, m0 ? NULL : &m, p0 ? NULL : &pv, o0 ? NULL : &out);
            if ((w0 || m0 || p0 || o0) && status != PCS_STATUS_NULL_ARGUMENT) violations++;
            if (!o0 && (w0 || m0 || p0) && (out.fallback != PCS_FALLBACK_HOLD || !isfinite(out.dW_bl_kgps) ||
                                            out.T_evap_targ_C <= 0.0)) violations++;
            if (!o0 && !w0 && initialised && !m0) { /* the hold respects the workspace's own bounds */
                if (check_output(&active, &m, status, &out)) violations++;
            }
            continue;
        }
        if (chance(2)) { /* pcs_warm_up (NULLs now and then): a status, never a crash */
            int rc = pcs_warm_up(chance(10) ? NULL : &ws, &m, chance(10) ? NULL : &pv);
            if (rc < 0 || rc >= PCS_NSTATUS) violations++;
            warm_ups++;
        }
        if (chance(40)) { /* the split: pcs_prepare (mostly) then pcs_feedback, with the same checks */
            if (chance(90)) {
                int rc = pcs_prepare(chance(1) ? NULL : &ws, chance(1) ? NULL : &pv);
                if (rc < 0 || rc >= PCS_NSTATUS) violations++;
            }
            status = pcs_feedback(&ws, &m, &out);
            split++;
        } else {
            status = pcs_step(&ws, &m, &pv, &out);
        }
        steps++;
        ref = initialised ? &active : NULL;
        if (ref == NULL) {
            pcs_default_calibration(&calib);
            ref = &calib;
            if (status != PCS_STATUS_NOT_INITIALISED || out.fallback != PCS_FALLBACK_HOLD) violations++;
        }
        bad = check_output(ref, &m, status, &out);
        if (bad) {
            violations++;
            if (violations <= 10) {
                fprintf(stderr, "violation %#x at input %ld: status %d fallback %d dW_bl %.17g T_evap_targ %.17g "
                        "(meas %g %g %g %g %g)\n", (unsigned)bad, k, status, out.fallback, out.dW_bl_kgps,
                        out.T_evap_targ_C, m.T_evap_C, m.W_bl_kgps, m.T_cab_C, m.T_amb_C, m.COP);
            }
        }
        if (status >= 0 && status < PCS_NSTATUS) by_status[status]++;
        if (out.fallback >= 0 && out.fallback < 4) by_fallback[out.fallback]++;
        if (!isfinite(m.W_bl_kgps) || m.W_bl_kgps < 0.0 || m.W_bl_kgps > 0.5) m.W_bl_kgps = (pcs_real)0.1;
    }
    pcs_free(&ws);
    printf("fuzz: backend %s real %d inputs %ld steps %ld (split %ld, warm-ups %ld) inits %ld (rejected %ld) "
           "null-calls %ld injections %ld",
           pcs_backend_name(), pcs_sizeof_real() * 8, n, steps, split, warm_ups, inits, inits_rejected, nulls, injected);
    printf(" status");
    for (i = 0; i < PCS_NSTATUS; ++i) printf(" %ld", by_status[i]);
    printf(" fallback");
    for (i = 0; i < 4; ++i) printf(" %ld", by_fallback[i]);
    printf(" violations %ld\n", violations);
    return violations == 0 ? 0 : 1;
}
