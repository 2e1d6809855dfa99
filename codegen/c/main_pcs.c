/*
 * main_pcs.c - smallest use of the controller API, and the C smoke test.
 *
 * Runs a 40-step closed loop on the controller's own prediction model
 * (the next state is the plan's one-step prediction, i.e. the paper's
 * simplified model, Sec. IV-A) with a stepped DACP target, then checks
 * every command against the actuator and rate bounds and that the
 * optimiser succeeded.  Exit code 0 on success.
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
    int k, i, rc, failures = 0;

    pcs_default_calibration(&calib);
    rc = pcs_init(&ws, &calib);
    if (rc != PCS_STATUS_OK) {
        printf("pcs_init: %s\n", pcs_status_message(rc));
        return 1;
    }
    meas.T_evap = 8.0;
    meas.W_bl = 0.10;
    meas.T_cab = 30.0;
    meas.T_amb = 35.0;
    meas.COP = 2.0;
    for (k = 0; k < 40; ++k) {
        for (i = 0; i < PCS_NPREV; ++i) {
            preview.P_targ[i] = (k + i) < 20 ? 2000.0 : 1500.0;
            preview.beta[i] = 1.0;
            preview.T_evap_max[i] = 10.0;
        }
        rc = pcs_step(&ws, &meas, &preview, &out);
        if (rc > PCS_STATUS_ACCEPTABLE || !isfinite(out.dW_bl) || !isfinite(out.T_evap_targ) ||
            fabs(out.dW_bl) > calib.dW_bl_max + 1e-12 || out.T_evap_targ < calib.T_targ_min ||
            out.T_evap_targ > calib.T_targ_max || meas.W_bl + out.dW_bl < calib.W_bl_min - 1e-9 ||
            meas.W_bl + out.dW_bl > calib.W_bl_max + 1e-9) {
            printf("step %d: status %d (%s) dW_bl %g T_evap_targ %g\n", k, rc, pcs_status_message(rc),
                   out.dW_bl, out.T_evap_targ);
            failures++;
        }
        if (k % 10 == 0 || k == 39) {
            printf("step %2d  status %d  iter %2d  DACP %7.1f W  target %6.1f W  T_evap %5.2f C  W_bl %.4f kg/s\n",
                   k, rc, out.iterations, out.DACP_pred[0], preview.P_targ[0], meas.T_evap, meas.W_bl);
        }
        meas.T_evap = out.T_evap_pred[1];
        meas.W_bl = out.W_bl_pred[1];
    }
    pcs_free(&ws);
    printf("%s backend: %s\n", pcs_backend_name(), failures == 0 ? "smoke test passed" : "smoke test FAILED");
    return failures == 0 ? 0 : 1;
}
