"""Controller status codes, defined once and rendered into ``pcs_mpc.h``.

Every call of ``step`` returns one of these and a command that is finite and
inside every actuator and rate bound, whatever the status.
"""

__all__ = ["STATUSES", "STATUS_BY_NAME", "status_message", "FALLBACK_STATUSES"]

#: (code, C name suffix, message).  C names are ``PCS_STATUS_<suffix>``.
STATUSES = (
    (0, "OK", "solved to tolerance"),
    (1, "ACCEPTABLE", "solved to the acceptable tolerance"),
    (2, "MAX_ITER", "optimiser hit its iteration cap; fallback: shifted previous plan"),
    (3, "SOLVER_FAILED", "optimiser failed (infeasible or numerical trouble); fallback: shifted previous plan"),
    (4, "BAD_MEASUREMENT", "a measurement is not finite or outside its physical range; fallback: shifted previous plan"),
    (5, "BAD_PREVIEW", "a preview value is not finite or outside its range; fallback: shifted previous plan"),
    (6, "NOT_INITIALISED", "workspace not initialised (call pcs_init first); safe hold command"),
    (7, "BAD_CALIBRATION", "calibration inconsistent (bound order, non-positive c_p/alpha, non-finite)"),
    (8, "NULL_ARGUMENT", "a required pointer argument is NULL"),
)

STATUS_BY_NAME = {name: code for code, name, _ in STATUSES}

#: Statuses whose command does not come from a fresh optimiser solution.
FALLBACK_STATUSES = frozenset(code for code, name, _ in STATUSES if code >= 2)


def status_message(code):
    """Return the message of a status code (``"unknown status"`` otherwise)."""
    for c, _, msg in STATUSES:
        if c == code:
            return msg
    return "unknown status"
