/* Copied by `pcs codegen` from codegen/c/examples/main_pcs.c: do not edit here; edit the source and run `pcs codegen`. */
/*
 * main_pcs.c - smallest use of the controller API, and the C smoke test.
 *
 * Runs a 40-step closed loop on the controller's own prediction model
 * (the next state is the plan's one-step prediction, i.e. the paper's
 * simplified model, Sec. IV-A) with a stepped DACP target, then checks
 * every command against the actuator and rate bounds and that the
 * optimiser succeeded.  Exit code 0 on success.  The first step is solved
 * ahead of its deadline (pcs_warm_up); the first 20 steps call pcs_step,
 * the last 20 the same step in its two phases, pcs_prepare (before the
 * measurement arrives) and pcs_feedback (after).
 */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "pcs_mpc.h"

int main(void)
{
    static pcs_workspace ws; /* caller-owned; static only to keep it off a small stack */
    pcs_calibration calib;
    pcs_measurement meas;
    pcs_preview preview;
    pcs_output out;
    int k, i, failures = 0;
    int32_t rc;

    pcs_default_calibration(&calib);
    rc = pcs_init(&ws, &calib);
    if (rc != PCS_STATUS_OK) {
        printf("pcs_init: %s\n", pcs_status_message(rc));
        return 1;
    }
    pcs_neutral_inputs(&meas, &preview); /* the economic mode's inputs: unused with economic = 0 */
    meas.T_evap_C = 8.0;
    meas.W_bl_kgps = (pcs_real)0.10;
    meas.T_cab_C = 30.0;
    meas.T_amb_C = 35.0;
    meas.COP = 2.0;
    for (k = 0; k < 40; ++k) {
        for (i = 0; i < PCS_NPREV; ++i) {
            preview.P_targ_W[i] = (k + i) < 20 ? 2000.0 : 1500.0;
            preview.beta[i] = 1.0;
            preview.T_evap_max_C[i] = 10.0;
        }
        if (k == 0) { /* before the first deadline: the first step is then a warm one */
            rc = pcs_warm_up(&ws, &meas, &preview);
            if (rc > PCS_STATUS_ACCEPTABLE) {
                printf("pcs_warm_up: %s\n", pcs_status_message(rc));
                failures++;
            }
        }
        if (k < 20) {
            rc = pcs_step(&ws, &meas, &preview, &out);
        } else {
            (void)pcs_prepare(&ws, &preview);   /* before the measurement: NOT_PREPARED where it cannot split */
            rc = pcs_feedback(&ws, &meas, &out); /* when it arrives */
        }
        if (rc > PCS_STATUS_ACCEPTABLE || !isfinite(out.dW_bl_kgps) || !isfinite(out.T_evap_targ_C) ||
            fabs(out.dW_bl_kgps) > calib.dW_bl_max_kgps + 1e-12 || out.T_evap_targ_C < calib.T_targ_min_C ||
            out.T_evap_targ_C > calib.T_targ_max_C || meas.W_bl_kgps + out.dW_bl_kgps < calib.W_bl_min_kgps - 1e-9 ||
            meas.W_bl_kgps + out.dW_bl_kgps > calib.W_bl_max_kgps + 1e-9) {
            printf("step %d: status %d (%s) dW_bl %g T_evap_targ %g\n", k, (int)rc, pcs_status_message(rc),
                   out.dW_bl_kgps, out.T_evap_targ_C);
            failures++;
        }
        if (k % 10 == 0 || k == 39) {
            printf("step %2d  status %d  iter %2d  DACP %7.1f W  target %6.1f W  T_evap %5.2f C  W_bl %.4f kg/s\n",
                   k, (int)rc, (int)out.iterations, out.DACP_pred_W[0], preview.P_targ_W[0], meas.T_evap_C, meas.W_bl_kgps);
        }
        meas.T_evap_C = out.T_evap_pred_C[1];
        meas.W_bl_kgps = out.W_bl_pred_kgps[1];
    }
    pcs_free(&ws);
    printf("%s backend: %s\n", pcs_backend_name(), failures == 0 ? "smoke test passed" : "smoke test FAILED");
    return failures == 0 ? 0 : 1;
}
