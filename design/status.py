"""Controller status codes, defined once and rendered into ``pcs_mpc.h``.

Every call of ``step`` returns one of these and a command that is finite and
inside every actuator and rate bound, whatever the status.
"""

__all__ = ["SENSOR_CHANNELS", "SENSOR_CHECKS", "sensor_bit", "sensor_fault_names", "STATUSES", "STATUS_BY_NAME", "status_message", "FALLBACK_STATUSES", "FALLBACKS",
           "FALLBACK_BY_NAME", "SAFE_RULE"]

#: (code, C name suffix, message).  C names are ``PCS_STATUS_<suffix>``.
STATUSES = (
    (0, "OK", "solved to tolerance"),
    (1, "ACCEPTABLE", "solved to the acceptable tolerance"),
    (2, "MAX_ITER", "optimiser hit its iteration cap; fallback (see out->fallback)"),
    (3, "SOLVER_FAILED", "optimiser failed (infeasible or numerical trouble); fallback (see out->fallback)"),
    (4, "BAD_MEASUREMENT", "a measurement is not finite or outside its physical range; fallback (see out->fallback)"),
    (5, "BAD_PREVIEW", "a preview value is not finite or outside its range; fallback (see out->fallback)"),
    (6, "NOT_INITIALISED", "workspace not initialised (call pcs_init first); safe hold command"),
    (7, "BAD_CALIBRATION", "calibration inconsistent (bound order, non-positive c_p/alpha, T_targ_min <= 0 degC, non-finite)"),
    (8, "NULL_ARGUMENT", "a required pointer argument is NULL"),
    (9, "IMPLAUSIBLE_MEASUREMENT", "a measurement failed its plausibility check (jump, frozen, or far from the "
                                   "model's prediction; see out->sensor_fault); safe rule on substitute values"),
    (10, "BAD_CONFIG", "the caller's header or the workspace belongs to another build of the controller (API "
                       "version, problem, precision or workspace size; see pcs_config_tag): nothing written to "
                       "the workspace, safe hold command"),
    (11, "NOT_PREPARED", "no prepared solve: from pcs_prepare, nothing could be prepared (no prediction to start "
                         "from, a backend or economic mode that does not split, or a failed preparation) and "
                         "pcs_feedback will solve the whole step; from pcs_feedback, no pcs_prepare since the last "
                         "step (fallback, see out->fallback)"),
    (12, "WORK_BOUND", "the call's work bound (PCS_SQP_WORK_CALL units, sqp backend) ran out before one SQP "
                       "iteration was complete; fallback (see out->fallback)"),
)

STATUS_BY_NAME = {name: code for code, name, _ in STATUSES}

#: Statuses whose command does not come from a fresh optimiser solution.
FALLBACK_STATUSES = frozenset(code for code, name, _ in STATUSES if code >= 2)


#: Which command a step returned (``pcs_output.fallback``, ``enum pcs_fallback``):
#: (code, C name suffix, meaning).  The chain, in order: a fresh solution; the
#: shifted previous plan (while it is younger than N_p steps); the safe rule;
#: the hold (only when the workspace cannot be trusted: NULL, not initialised).
FALLBACKS = (
    (0, "NONE", "fresh optimiser solution"),
    (1, "PLAN", "the previous plan shifted one stage and clipped"),
    (2, "SAFE_RULE", "safe rule: benchmark blower law on the cabin error (else hold the flow), "
                     "evaporator target at the benchmark's 3 degC, clipped to the calibration"),
    (3, "HOLD", "hold: dW_bl = 0 (rate- and range-safe), evaporator target at its upper bound"),
)

FALLBACK_BY_NAME = {name: code for code, name, _ in FALLBACKS}

#: Constants of the safe rule (the benchmark ATC of ``pcs.plant.benchmark``, simplified to a
#: continuous, rate-limited law): cabin set point degC, cabin error K at the lowest and
#: highest flow, lowest and highest flow kg/s, evaporator target degC.
SAFE_RULE = {"T_set_C": 23.0, "err_lo_K": 5.0, "err_hi_K": 17.0, "W_lo_kgps": 0.07, "W_hi_kgps": 0.15,
             "T_evap_targ_C": 3.0}


#: Channels of the sensor plausibility monitor (``pcs_output.sensor_fault``): (C name suffix, measurement field).
SENSOR_CHANNELS = (("T_EVAP", "T_evap_C"), ("T_CAB", "T_cab_C"), ("W_BL", "W_bl_kgps"))
#: Its checks: (C name suffix, meaning).
SENSOR_CHECKS = (
    ("JUMP", "the reading moved more in one control step than the channel can (plaus_jump_*)"),
    ("MODEL", "the reading is farther than plaus_tol_* from the controller's one-step prediction (T_cab: economic "
              "mode only)"),
    ("FROZEN", "the reading stayed within plaus_frozen_* for plaus_frozen_steps steps while the model expected "
               "it to move by at least plaus_motion_* each step"),
)


def sensor_bit(channel, check):
    """Bit of ``pcs_output.sensor_fault`` (``PCS_SENSOR_<CHANNEL>_<CHECK>``) for a channel and a check suffix."""
    ci = [c for c, _ in SENSOR_CHANNELS].index(channel)
    ki = [k for k, _ in SENSOR_CHECKS].index(check)
    return 1 << (len(SENSOR_CHECKS) * ci + ki)


def sensor_fault_names(mask):
    """The ``CHANNEL_CHECK`` names of the bits set in a ``sensor_fault`` value (list of str)."""
    return [f"{c}_{k}" for c, _ in SENSOR_CHANNELS for k, _ in SENSOR_CHECKS if int(mask) & sensor_bit(c, k)]


def status_message(code):
    """Return the message of a status code (``"unknown status"`` otherwise)."""
    for c, _, msg in STATUSES:
        if c == code:
            return msg
    return "unknown status"
