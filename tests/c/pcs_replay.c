/*
 * pcs_replay.c - replays recorded controller inputs through pcs_step.
 *
 * Usage: pcs_replay_<backend> FILE [SQP_ITER|-] [step|split|warm]
 *
 * MODE step (the default) calls pcs_step; split calls pcs_prepare(preview)
 * then pcs_feedback(measurement) (the wall time printed is pcs_feedback's);
 * warm calls pcs_warm_up on the first step's inputs after every
 * initialisation, then pcs_step.  SQP_ITER "-" keeps the calibration's K.
 *
 * FILE is text written by Python (pcs.replay): one control step per line,
 *   the measurement fields, then the preview fields (NPREV values each), in the
 *   field table's order (design/fields.py), [dW_bl_expected T_evap_targ_expected DACP1_expected]
 * Lines starting with '#' are comments, except "#calib g1 .. g7", which
 * sets gamma, and "#calfull v...", the whole calibration in struct order (the
 * economic mode's replay); both re-initialise the controller before the next data line.  For each step it prints
 *   k status iterations qp_iterations dW_bl T_evap_targ DACP_pred[1] ns prepare work_units
 * where ns is the wall time of pcs_step (CLOCK_MONOTONIC), prepare the
 * status pcs_prepare returned (split mode; -1 otherwise) and work_units the
 * output's (the work bound's units the step paid).  With expected
 * values present it checks |dW_bl - e| <= 1e-3 * (2 dW_bl_max) and
 * |DACP_pred[1] - e| <= 1 W and exits 1 on any mismatch or any command
 * outside its bounds.  Used by `pcs bench --instructions` (callgrind,
 * --toggle-collect=pcs_step) and by the C golden test.
 */
#define _POSIX_C_SOURCE 199309L
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "pcs_mpc.h"

/* Values of a replay line's inputs: the measurement and preview fields, arrays element by element. */
#define PCS_COUNT_FIELD(ctype, name, len) +(len)
enum { N_INPUT_VALUES = 0 PCS_MEASUREMENT_FIELDS(PCS_COUNT_FIELD) PCS_PREVIEW_FIELDS(PCS_COUNT_FIELD) };
#undef PCS_COUNT_FIELD

int main(int argc, char **argv)
{
    static pcs_workspace ws;
    pcs_calibration calib;
    pcs_measurement m;
    pcs_preview pv;
    pcs_output out;
    FILE *fh;
    static char line[16384];
    int k = 0, bad = 0, need_init = 1, warm_pending = 0, prep = -1;
    const char *mode = argc > 3 ? argv[3] : "step";
    const int set_iter = argc > 2 && strcmp(argv[2], "-") != 0;
    if (argc < 2 || (strcmp(mode, "step") != 0 && strcmp(mode, "split") != 0 && strcmp(mode, "warm") != 0)) {
        fprintf(stderr, "usage: %s FILE [SQP_ITER|-] [step|split|warm]\n", argv[0]);
        return 2;
    }
    fh = fopen(argv[1], "r");
    if (fh == NULL) {
        fprintf(stderr, "%s: cannot open %s\n", argv[0], argv[1]);
        return 2;
    }
    pcs_default_calibration(&calib);
    if (set_iter) {
        calib.sqp_iter = (int32_t)atoi(argv[2]);
    }
    /* optional calibration line: "#calib gamma1..gamma7" */
    while (fgets(line, sizeof line, fh) != NULL) {
        double vals[N_INPUT_VALUES + 3];
        const int need = N_INPUT_VALUES; /* then, optionally, the expected dW_bl, T_evap_targ, DACP_pred[1] */
        int n, i, pos = 0, used;
        struct timespec t0, t1;
        char *p = line;
        if (strncmp(line, "#calfull ", 9) == 0) { /* the whole calibration, in struct order */
            char *q = line + 9;
            int j;
            double x;
#define PCS_PARSE_FIELD(ctype, name, len)                                                        \
    for (j = 0; j < (len); ++j) {                                                                \
        if (sscanf(q, "%lf%n", &x, &used) != 1) {                                                \
            fprintf(stderr, "%s: #calfull ends before calibration field %s\n", argv[0], #name);  \
            return 2;                                                                            \
        }                                                                                        \
        ((ctype *)(void *)&calib.name)[j] = (ctype)x;                                            \
        q += used;                                                                               \
    }
            /* a scalar field is its own one-element array (len 1: index 0 only) */
            /* cppcheck-suppress objectIndex */
            PCS_CALIBRATION_FIELDS(PCS_PARSE_FIELD)
#undef PCS_PARSE_FIELD
            if (set_iter) {
                calib.sqp_iter = (int32_t)atoi(argv[2]);
            }
            need_init = 1;
            continue;
        }
        if (line[0] == '#') {
            double g[7];
            if (sscanf(line, "#calib %lf %lf %lf %lf %lf %lf %lf", &g[0], &g[1], &g[2], &g[3], &g[4], &g[5],
                       &g[6]) == 7) {
                for (i = 0; i < 7; ++i) {
                    calib.gamma[i] = (pcs_real)g[i];
                }
                need_init = 1; /* (re-)initialise before the next data line */
            }
            continue;
        }
        for (n = 0; n < need + 3; ++n) {
            if (sscanf(p, "%lf%n", &vals[n], &used) != 1) {
                break;
            }
            p += used;
        }
        if (n < need) {
            continue;
        }
        if (need_init) {
            if (pcs_init(&ws, &calib) != PCS_STATUS_OK) {
                fprintf(stderr, "pcs_init failed\n");
                return 2;
            }
            need_init = 0;
            warm_pending = strcmp(mode, "warm") == 0;
        }
        /* the measurement, then the previews, field by field in struct order (the field table's) */
#define PCS_TAKE_MEAS(ctype, name, len)                        \
    for (i = 0; i < (len); ++i) {                              \
        ((ctype *)(void *)&m.name)[i] = (ctype)vals[pos++];    \
    }
#define PCS_TAKE_PREVIEW(ctype, name, len)                     \
    for (i = 0; i < (len); ++i) {                              \
        ((ctype *)(void *)&pv.name)[i] = (ctype)vals[pos++];   \
    }
        /* a scalar field is its own one-element array (len 1: index 0 only) */
        /* cppcheck-suppress objectIndex */
        PCS_MEASUREMENT_FIELDS(PCS_TAKE_MEAS)
        PCS_PREVIEW_FIELDS(PCS_TAKE_PREVIEW)
#undef PCS_TAKE_MEAS
#undef PCS_TAKE_PREVIEW
        if (warm_pending) {
            const int32_t rc = pcs_warm_up(&ws, &m, &pv);
            if (rc != PCS_STATUS_OK && rc != PCS_STATUS_ACCEPTABLE) {
                fprintf(stderr, "step %d: pcs_warm_up returned %d\n", k, (int)rc);
            }
            warm_pending = 0;
        }
        prep = -1;
        if (strcmp(mode, "split") == 0) {
            prep = (int)pcs_prepare(&ws, &pv);
            clock_gettime(CLOCK_MONOTONIC, &t0);
            pcs_feedback(&ws, &m, &out);
            clock_gettime(CLOCK_MONOTONIC, &t1);
        } else {
            clock_gettime(CLOCK_MONOTONIC, &t0);
            pcs_step(&ws, &m, &pv, &out);
            clock_gettime(CLOCK_MONOTONIC, &t1);
        }
        printf("%d %d %d %d %.17g %.17g %.17g %ld %d %d\n", k, out.status, out.iterations, out.qp_iterations,
               out.dW_bl_kgps, out.T_evap_targ_C, out.DACP_pred_W[1],
               (long)((t1.tv_sec - t0.tv_sec) * 1000000000L + (t1.tv_nsec - t0.tv_nsec)), prep, out.work_units);
        if (!isfinite(out.dW_bl_kgps) || fabs(out.dW_bl_kgps) > calib.dW_bl_max_kgps || out.T_evap_targ_C < calib.T_targ_min_C ||
            out.T_evap_targ_C > calib.T_targ_max_C) {
            bad++;
        }
        if (n >= need + 3) {
            if (fabs(out.dW_bl_kgps - vals[need]) > 1e-3 * 2 * calib.dW_bl_max_kgps || fabs(out.DACP_pred_W[1] - vals[need + 2]) > 1.0) {
                fprintf(stderr, "step %d: dW_bl %g (expected %g), DACP %g (expected %g)\n", k, out.dW_bl_kgps, vals[need],
                        out.DACP_pred_W[1], vals[need + 2]);
                bad++;
            }
        }
        k++;
    }
    fclose(fh);
    pcs_free(&ws);
    return bad == 0 ? 0 : 1;
}
