/* Copied by `pcs codegen` from codegen/c/include/pcs_mpc.h: do not edit here; edit the source and run `pcs codegen`. */
/*
 * pcs_mpc.h - the C API of the pcs controller (Precision Cooling Strategy
 * NMPC, Wang et al., IEEE CCTA 2019, eq. MPC-PCS).  This header is the
 * whole API; everything else is private.
 *
 * Hand-written.  It includes pcs_config.h, which `pcs codegen` renders from
 * the problem description: the sizes (PCS_NP, PCS_NPREV, ...), the status
 * and fallback codes, the records pcs_calibration, pcs_measurement,
 * pcs_preview and pcs_output (one field per row of design/fields.py, with
 * units), pcs_stats, the input ranges and the problem digest.
 *
 * Units: the unit is the suffix of a field's name (_C degC, _kgps kg/s,
 * _W watt, _J_kgK J/(kg K), _W_kW2 W per kW^2 of tracking error, _W_K W/K);
 * bare names are dimensionless.
 *
 * Types: every integer of the API is fixed-width (<stdint.h>): codes,
 * counters and whole-number calibrations (sqp_iter, economic, plaus_on,
 * plaus_*_steps) are int32_t or uint32_t; physical quantities are pcs_real
 * (pcs_config.h): double, or float in the single-precision build
 * (-DPCS_FLOAT), whose step path then does no double arithmetic at all.
 *
 * Memory: the caller owns the workspace (pcs_workspace, PCS_WORKSPACE_BYTES
 * of aligned, opaque storage: static, on the stack or in a pool), and
 * passes it to every call, so several controllers coexist.  No globals;
 * the sqp backend never allocates.  pcs_init accepts storage with any
 * contents (it need not be zeroed): it trusts an earlier initialisation
 * (to release its Ipopt problem) only when the workspace carries the magic
 * word, its own address and this build's configuration tag.  A workspace
 * is tied to its address: a byte copy of it elsewhere is not initialised.
 *
 * Build configuration: pcs_init is a macro that passes the caller's
 * PCS_CONFIG_TAG (API major version, the generated header's tag, the real
 * size the caller expects: 4 with -DPCS_FLOAT, else 8) and
 * sizeof(pcs_workspace) to pcs_init_checked.  A caller of the other
 * precision does not link at all (the float build's symbols end in _f32,
 * below).  A library built otherwise (another problem, an older header)
 * returns PCS_STATUS_BAD_CONFIG and writes nothing to the workspace; every
 * later call checks the tag stored in the workspace, so a workspace of one
 * build handed to another build's library also gets BAD_CONFIG (with the
 * hold command) instead of being read with the wrong layout.  The other
 * calls take the records at the library's sizes: a caller that ignores
 * pcs_init's BAD_CONFIG and goes on calling pcs_step with records of
 * another header is not protected.  The float libraries' CMake targets and
 * pkg-config files define PCS_FLOAT for their callers.
 *
 * Threads: one workspace is used by one thread at a time.  Different
 * workspaces may be used concurrently from different threads with every
 * backend: sqp and sqp-float share nothing, their steps run in parallel; the
 * ipopt backend (Debian's Ipopt and MUMPS keep global state) holds one
 * process-wide lock around every Ipopt call (pcs_init, pcs_step's solve,
 * pcs_free), so its solves run one at a time.  The Python callback backend
 * holds a process-wide lock around its solve likewise.
 *
 * Contract of pcs_step, whatever it is fed (NaN, +-Inf, huge or denormal
 * values, out-of-range measurements or previews, NULL pointers, calls before
 * pcs_init or after a rejected pcs_init):
 *   - it returns a PCS_STATUS_* code (also in out->status), never crashes,
 *     never loops without bound (every loop has a fixed cap), never reads or
 *     writes outside its arguments and the workspace, never allocates (sqp);
 *   - work bound (sqp backend): every pcs_step, pcs_prepare and pcs_feedback
 *     call pays for each evaluation, QP pass and active-set change before it
 *     runs, from a budget of work units (about 100 instructions each): 4,500
 *     in the paper's mode, at most 500,000 instructions per call with the
 *     shell, and 20,000 in the economic mode (out->work_units: what the step
 *     paid).  A call whose units run out keeps the plan of the SQP iterations
 *     it completed (ACCEPTABLE) or, before the first, falls back with status
 *     WORK_BOUND.  pcs_warm_up has no deadline and no such bound;
 *   - the command is finite, T_targ_min_C <= T_evap_targ_C <= T_targ_max_C
 *     and |dW_bl_kgps| <= dW_bl_max_kgps; when the measured W_bl_kgps is
 *     finite and inside its physical range, W_bl_kgps + dW_bl_kgps is moved
 *     into [W_bl_min_kgps, W_bl_max_kgps] as far as the rate bound allows
 *     (otherwise dW_bl_kgps = 0) -- where the plausibility monitor holds the
 *     W_bl reading implausible, its substitute W_bl_pred_kgps[0] stands for
 *     it (the caller sets the blower to W_bl_pred_kgps[0] + dW_bl_kgps);
 *   - statuses OK and ACCEPTABLE carry a fresh optimiser solution
 *     (out->fallback = PCS_FALLBACK_NONE); every other status carries a
 *     fallback, and out->fallback says which, in the order of the chain:
 *       PLAN      the previous plan shifted one stage, clipped (while fewer
 *                 than PCS_NP steps in a row fell back);
 *       SAFE_RULE no usable plan (none yet, or PCS_NP fallbacks in a row):
 *                 the benchmark's logic simplified -- blower flow towards the
 *                 benchmark's law on the cabin error (0.07 kg/s at 5 K to
 *                 0.15 kg/s at 17 K above 23 degC; held when T_cab_C is not
 *                 trusted), rate-limited, evaporator target 3 degC, all
 *                 clipped to the calibration;
 *       HOLD      the workspace cannot be used (NULL, not initialised):
 *                 dW_bl_kgps = 0, T_evap_targ_C = T_targ_max_C (the
 *                 workspace's calibration if it is initialised, else the
 *                 defaults);
 *   - sensor plausibility (calibration plaus_on = 1; off by default): a
 *     T_evap, T_cab or W_bl reading that jumps, stays frozen while the model
 *     expects it to move, or lies far from the controller's one-step
 *     prediction is replaced by that prediction (its substitute), the step
 *     returns PCS_STATUS_IMPLAUSIBLE_MEASUREMENT with the SAFE_RULE on the
 *     substitutes, and out->sensor_fault holds the PCS_SENSOR_* bits until
 *     the reading heals (plaus_heal_steps) or is accepted again
 *     (plaus_heal_max_steps); a bad preview (BAD_PREVIEW) keeps the flags
 *     and the substitutes; out->sensor_fault is 0 otherwise;
 *   - freeze protection: pcs_init rejects T_targ_min_C <= 0 degC, so the
 *     target sent to the compressor loop is always above the coil's
 *     freezing point;
 *   - the next valid call solves normally (a failure never poisons the
 *     workspace).
 * The planned sequences and the predictions are written for every status
 * (predictions are 0 when the inputs were invalid).
 *
 * Fault injection (tests only): pcs_inject_solver_failure(ws, n) makes the
 * next n optimiser calls report SOLVER_FAILED without solving; pcs_init
 * clears it.  Compiled in only with -DPCS_TEST_HOOKS (CMake option
 * PCS_TEST_HOOKS, OFF in c_generated/, ON in the project's test build);
 * otherwise it returns -1 and changes nothing.
 */
#ifndef PCS_MPC_H
#define PCS_MPC_H

#include <stddef.h>
#include <stdint.h>

#include "pcs_config.h"

#ifdef __cplusplus
extern "C" {
#endif

/* The float build's functions carry the suffix _f32: with -DPCS_FLOAT the names below are
   pcs_step_f32, pcs_init_checked_f32, ...  A caller compiled for one precision therefore cannot
   link (or dlopen-resolve) the other library: its records have the other layout (pcs_real), and
   the calls that run before a workspace is checked (pcs_default_calibration, pcs_get_calibration
   of an uninitialised workspace, pcs_step's hold command on a NULL or foreign workspace) would
   write past them.  The double build keeps the plain names. */
#ifdef PCS_FLOAT
#define pcs_default_calibration pcs_default_calibration_f32
#define pcs_neutral_inputs pcs_neutral_inputs_f32
#define pcs_check_calibration pcs_check_calibration_f32
#define pcs_calibration_field_name pcs_calibration_field_name_f32
#define pcs_init_checked pcs_init_checked_f32
#define pcs_config_tag pcs_config_tag_f32
#define pcs_get_calibration pcs_get_calibration_f32
#define pcs_reset pcs_reset_f32
#define pcs_step pcs_step_f32
#define pcs_prepare pcs_prepare_f32
#define pcs_feedback pcs_feedback_f32
#define pcs_warm_up pcs_warm_up_f32
#define pcs_get_stats pcs_get_stats_f32
#define pcs_free pcs_free_f32
#define pcs_status_message pcs_status_message_f32
#define pcs_backend_name pcs_backend_name_f32
#define pcs_problem_digest pcs_problem_digest_f32
#define pcs_sizeof_workspace pcs_sizeof_workspace_f32
#define pcs_sizeof_real pcs_sizeof_real_f32
#define pcs_inject_solver_failure pcs_inject_solver_failure_f32
#endif

/* PCS_CDEF_BEGIN (the bindings read from here to PCS_CDEF_END) */

/* Version of this API (semantic: MAJOR changes break callers, MINOR adds, PATCH fixes).
   CMake's package version (find_package(pcs), pkg-config) is read from these lines.
   3.4.2: PCS_WORKSPACE_BYTES 55,104 (was 58,496): the generated code writes the SQP's scaled gradient
   and Hessian into the QP in place, so the SQP keeps no copy; callers rebuild (a stale header gets
   BAD_CONFIG).
   3.4.0: the economic steady-state coil target: preview T_coil_econ_C and calibration rho_Tecon_W_K2
   (economic mode), each appended to its record (callers rebuild: a stale header gets BAD_CONFIG).
   3.3.0: the front-end fan duty request pcs_output.u_fan_req and the calibrations edf_request and
   P_EDF_max_W (economic mode), each appended to its record (the fields before keep their offsets and
   PCS_CALIB_* numbers; the records grow, so callers rebuild: a stale header gets BAD_CONFIG).
   3.2.0: the work bound per call (sqp backend: PCS_SQP_WORK_CALL units of ~100 instructions), status
   PCS_STATUS_WORK_BOUND (PCS_NSTATUS 13), pcs_output.work_units (after qp_iterations: the record grows,
   so callers rebuild; a stale header gets BAD_CONFIG from its header tag).
   3.1.0: pcs_prepare / pcs_feedback (the step split in two phases), pcs_warm_up, status
   PCS_STATUS_NOT_PREPARED (PCS_NSTATUS 12); PCS_WORKSPACE_BYTES 61,376 (was 54,784): the stored
   preview, the predicted measurement and the measurement sensitivities.
   3.0.1: PCS_WORKSPACE_BYTES 54,784 (was 39,552): the QP keeps its data apart from the reduced copy it
   solves; callers rebuild (the size is part of the configuration check: a stale header gets BAD_CONFIG).
   3.0.0: the records' physical quantities are pcs_real, float in the -DPCS_FLOAT build (2.x: double
   in both builds; the double build's layout is unchanged).
   2.0.0: fixed-width integers, int32_t whole-number calibrations, pcs_init_checked and
   PCS_STATUS_BAD_CONFIG, fault injection only with PCS_TEST_HOOKS (1.x: int/long/double). */
#define PCS_API_VERSION_MAJOR 3
#define PCS_API_VERSION_MINOR 4
#define PCS_API_VERSION_PATCH 2

/* Caller-owned workspace: opaque storage of PCS_WORKSPACE_BYTES, aligned
   for any member of the controller's internal state.  Declare it (static,
   automatic or pooled) and pass its address; never read or write it. */
typedef union pcs_workspace {
    unsigned char bytes[PCS_WORKSPACE_BYTES];
    double align_double;
    int64_t align_integer;
    void *align_pointer;
} pcs_workspace;

/* Fill a calibration with the generation-time defaults. */
void pcs_default_calibration(pcs_calibration *calib);
/* Set the economic mode's measurement and preview fields (those the paper's calibration,
   economic = 0, ignores) to their neutral values; the other fields are left as they are. */
void pcs_neutral_inputs(pcs_measurement *m, pcs_preview *pv);
/* Check a calibration by the rules of design/fields.py (the ones pcs_init applies);
   NULL = the defaults.  Returns -1 if it is accepted, else the pcs_calibration_field
   (PCS_CALIB_*) of the first field it rejects. */
int32_t pcs_check_calibration(const pcs_calibration *calib);
/* Name of a calibration field (PCS_CALIB_*), "unknown field" otherwise. */
const char *pcs_calibration_field_name(int32_t field);
/* Initialise (or re-initialise) a workspace of any contents; NULL calib = defaults.  Call it
   as pcs_init(ws, calib) (the macro below passes the caller's build configuration).  Returns
   PCS_STATUS_OK, PCS_STATUS_BAD_CONFIG (config_tag or workspace_bytes is not this library's:
   nothing written), PCS_STATUS_BAD_CALIBRATION (workspace left uninitialised;
   pcs_check_calibration names the field) or PCS_STATUS_SOLVER_FAILED. */
int32_t pcs_init_checked(pcs_workspace *ws, const pcs_calibration *calib, uint32_t config_tag,
                         size_t workspace_bytes);
/* The configuration tag this library was built with (what pcs_init_checked expects). */
uint32_t pcs_config_tag(void);
/* Copy the accepted calibration (the defaults for an uninitialised workspace). */
void pcs_get_calibration(const pcs_workspace *ws, pcs_calibration *calib);
/* Forget the previous plan (cold start next step); calibration kept. */
void pcs_reset(pcs_workspace *ws);
/* One control step: solve eq. (MPC-PCS) from the shifted previous plan. */
int32_t pcs_step(pcs_workspace *ws, const pcs_measurement *meas, const pcs_preview *preview, pcs_output *out);
/* The step in two phases (acados' rti_phase), for the latency between a measurement and its
   command.  pcs_prepare(ws, preview), called before the measurement arrives (after the last
   step's command went out), does what needs no measurement: with the sqp backend it shifts the
   plan, predicts the measurement from the last step (its T_evap and W_bl predictions, the rest
   held), runs up to K - 1 SQP iterations at that prediction
   (K = calib.sqp_iter; K = 1: none) and builds the last QP with its sensitivities to the
   measurement.  pcs_feedback(ws, meas, out) then corrects that QP to first order in the
   measurement's difference from its prediction, solves it and returns the command, with every
   check and the fallback chain of pcs_step.  Both take the same inputs as pcs_step; the result
   is pcs_step's to first order in that difference (with the measurement equal to its
   prediction, the feedback is one more SQP iteration from the prepared plan).  pcs_prepare
   returns PCS_STATUS_OK (prepared),
   BAD_PREVIEW (the preview is kept: pcs_feedback falls back and says so), NOT_PREPARED (no
   prediction to start from -- after pcs_init, pcs_reset, a failed pcs_warm_up, or a step without
   valid inputs: a bad measurement or preview, an unprepared pcs_feedback --, the ipopt and
   callback backends and the economic mode (economic = 1), which do not split, or a preparation
   that failed: pcs_feedback then solves the whole step),
   NULL_ARGUMENT, NOT_INITIALISED or
   BAD_CONFIG.  A preparation serves one step: pcs_feedback without a pcs_prepare since the last
   step (a call of pcs_step or pcs_feedback, even one rejected with NULL_ARGUMENT) returns
   NOT_PREPARED with the fallback command; pcs_step after pcs_prepare solves the whole step itself
   (from the last step's plan, without the active set the preparation left: since API 3.4.1); a second pcs_prepare replaces the first,
   a pcs_prepare with a NULL preview discards it, and so do pcs_reset and pcs_warm_up.  Statuses
   as pcs_step's: OK when the feedback's step is below the step tolerance (and no state bound
   needs its slack), ACCEPTABLE otherwise. */
int32_t pcs_prepare(pcs_workspace *ws, const pcs_preview *preview);
int32_t pcs_feedback(pcs_workspace *ws, const pcs_measurement *meas, pcs_output *out);
/* Solve the first step's problem ahead of its deadline, from cold (the plan is discarded as by
   pcs_reset), with up to PCS_SQP_MAX_ITER SQP iterations instead of calib.sqp_iter, and keep the
   plan and its active set for the coming step, which is then a warm step.  Not under the work
   bound of the steps (no deadline): at most PCS_SQP_MAX_ITER SQP iterations of full QPs.  Returns the solve's status (OK or ACCEPTABLE: warmed up; BAD_MEASUREMENT,
   BAD_PREVIEW or a failed solve: the workspace is as after pcs_reset; NULL_ARGUMENT,
   NOT_INITIALISED, BAD_CONFIG: untouched).  No command is sent and no step is counted; like pcs_reset, it restarts
   the plausibility monitor and sets the previous target (the move penalty's reference) to the
   middle of its range. */
int32_t pcs_warm_up(pcs_workspace *ws, const pcs_measurement *meas, const pcs_preview *preview);
/* Copy the counters (zeros for an uninitialised workspace). */
void pcs_get_stats(const pcs_workspace *ws, pcs_stats *stats);
/* Release what pcs_init acquired (the Ipopt problem); idempotent. */
void pcs_free(pcs_workspace *ws);
/* Message of a status code. */
const char *pcs_status_message(int32_t status);
/* Name of the optimiser this library was built with ("sqp", "ipopt", "callback"). */
const char *pcs_backend_name(void);
/* SHA-256 of the problem description this library was generated from (PCS_DIGEST). */
const char *pcs_problem_digest(void);
/* sizeof(pcs_workspace) and sizeof(pcs_real) (4: -DPCS_FLOAT, 8) in this build. */
size_t pcs_sizeof_workspace(void);
int32_t pcs_sizeof_real(void);
/* Fault injection (tests only): the next n_steps optimiser calls report SOLVER_FAILED
   without solving (n_steps <= 0 clears).  Returns 0; -1 without an initialised workspace or
   when built without -DPCS_TEST_HOOKS. */
int32_t pcs_inject_solver_failure(pcs_workspace *ws, int32_t n_steps);

/* PCS_CDEF_END */

/* The caller's build configuration: API major version, the generated header's tag
   (PCS_HEADER_TAG, pcs_config.h), and sizeof(pcs_real) it expects. */
#ifdef PCS_FLOAT
#define PCS_CONFIG_REAL_BYTES 4u
#else
#define PCS_CONFIG_REAL_BYTES 8u
#endif
#define PCS_CONFIG_TAG (((uint32_t)PCS_API_VERSION_MAJOR << 28) | ((uint32_t)PCS_CONFIG_REAL_BYTES << 24) | \
                        ((uint32_t)PCS_HEADER_TAG & 0xFFFFFFu))
#define pcs_init(ws, calib) pcs_init_checked((ws), (calib), PCS_CONFIG_TAG, sizeof(pcs_workspace))

#ifdef __cplusplus
}
#endif

#endif /* PCS_MPC_H */
