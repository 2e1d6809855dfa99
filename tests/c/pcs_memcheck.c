/*
 * pcs_memcheck.c - closed loop of >= 200 control steps for valgrind memcheck
 * and, built with -DPCS_NOALLOC_CHECK and linked with pcs_noalloc.c, the
 * proof that the step path does not allocate.
 *
 * Usage: pcs_<backend>_memcheck [N_STEPS]      (default 240)
 *        pcs_<backend>_noalloc  [N_STEPS]      (exit 1 if pcs_step allocated)
 *
 * The loop runs on the controller's own prediction model (as main_pcs.c)
 * with a stepped DACP target, and every 7th step feeds an adversarial input
 * (NaN measurement, out-of-range preview, forced optimiser failure) so that
 * the fallback paths are inside the checked region too.  Between pcs_init and
 * the end of the loop the interposed allocator (pcs_noalloc.c) counts every
 * malloc/calloc/realloc/free; the count must be 0.
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "pcs_mpc.h"

#ifdef PCS_NOALLOC_CHECK
extern volatile int pcs_noalloc_armed;
extern volatile long pcs_noalloc_calls;
#endif

int main(int argc, char **argv)
{
    static pcs_workspace ws;
    pcs_measurement meas;
    pcs_preview preview;
    pcs_output out;
    pcs_calibration calib;
    long n = argc > 1 ? atol(argv[1]) : 240L;
    const int eco = argc > 2 && strcmp(argv[2], "eco") == 0; /* the economic mode (pcs-eco's calibration) */
    long k, bad = 0, fallbacks = 0;
    int i, rc;
#ifdef PCS_NOALLOC_CHECK
    long calls;
    /* self-test: the interposer sees an allocation while armed */
    pcs_noalloc_armed = 1;
    {
        void *volatile probe = malloc(16);
        free(probe);
    }
    pcs_noalloc_armed = 0;
    if (pcs_noalloc_calls != 2) {
        printf("noalloc: interposer not active (%ld calls seen)\n", pcs_noalloc_calls);
        return 2;
    }
    pcs_noalloc_calls = 0;
#endif
    pcs_default_calibration(&calib);
    if (eco) {
        calib.economic = 1;
        calib.alpha_W_kW2 = 10.0;
        calib.rho_SET_W_K2 = 1e5;
        calib.rho_dT_W = calib.rho_dW_W = 300.0;
    }
    rc = pcs_init(&ws, &calib);
    if (rc != PCS_STATUS_OK) {
        printf("pcs_init: %s\n", pcs_status_message(rc));
        return 2;
    }
    pcs_get_calibration(&ws, &calib);
#ifdef PCS_NOALLOC_CHECK
    pcs_noalloc_armed = 1;
#endif
    meas.T_evap_C = 8.0;
    meas.W_bl_kgps = (pcs_real)0.10;
    meas.T_cab_C = 30.0;
    meas.T_amb_C = 35.0;
    meas.COP = 2.0;
    pcs_neutral_inputs(&meas, &preview);
    if (eco) { /* a warm cabin above its comfort ceiling: the penalty and the line search are active */
        meas.T_int_C = 40.0;
        meas.q_cab_K = (pcs_real)0.08;
        meas.q_int_K = (pcs_real)0.02;
        meas.w_cab_kgkg = (pcs_real)0.010;
        meas.m_src_kgps = (pcs_real)1e-4;
        meas.SET_C = 33.0;
        meas.s_Tcab = (pcs_real)0.3;
        meas.s_Tint = (pcs_real)0.4;
        meas.s_w_K_gkg = (pcs_real)0.3;
        for (i = 0; i < PCS_NPREV; ++i) {
            preview.speed_preview_kmh[i] = (pcs_real)(10.0 * (double)i);
            preview.SET_max_C[i] = (pcs_real)32.8;
        }
    }
    for (k = 0; k < n; ++k) {
        pcs_measurement m = meas;
        for (i = 0; i < PCS_NPREV; ++i) {
            preview.P_targ_W[i] = ((k + i) / 40) % 2 == 0 ? 2000.0 : 1500.0;
            preview.beta[i] = 1.0;
            preview.T_evap_max_C[i] = 10.0;
        }
        if (k % 7 == 3) {
            m.T_cab_C = NAN;
        } else if (k % 7 == 5) {
            preview.beta[4] = INFINITY;
        } else if (k % 21 == 6) {
            pcs_inject_solver_failure(&ws, 2);
        }
        rc = pcs_step(&ws, &m, &preview, &out);
        fallbacks += out.fallback != PCS_FALLBACK_NONE;
        if (!isfinite(out.dW_bl_kgps) || !isfinite(out.T_evap_targ_C) || out.T_evap_targ_C < calib.T_targ_min_C ||
            out.T_evap_targ_C > calib.T_targ_max_C || fabs(out.dW_bl_kgps) > calib.dW_bl_max_kgps) {
            bad++;
        }
        if (rc <= PCS_STATUS_ACCEPTABLE) {
            meas.T_evap_C = out.T_evap_pred_C[1];
            meas.W_bl_kgps = out.W_bl_pred_kgps[1];
        } else {
            meas.W_bl_kgps += out.dW_bl_kgps;
        }
    }
#ifdef PCS_NOALLOC_CHECK
    pcs_noalloc_armed = 0;
    calls = pcs_noalloc_calls;
#endif
    pcs_free(&ws);
    printf("memcheck: backend %s%s, %ld steps (%ld fallbacks), %ld commands out of bounds", pcs_backend_name(),
           eco ? " (economic mode)" : "", n, fallbacks, bad);
#ifdef PCS_NOALLOC_CHECK
    printf(", %ld heap calls between pcs_init and the end of the loop\n", calls);
    return bad == 0 && calls == 0 ? 0 : 1;
#else
    printf("\n");
    return bad == 0 ? 0 : 1;
#endif
}
