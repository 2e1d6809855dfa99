/*
 * pcs_real.h - the controller's internal real type (private).
 *
 * float with -DPCS_FLOAT (single-precision build, as on an MCU without a
 * double-precision FPU), double otherwise.  The API records (pcs_config.h)
 * are double in both builds.
 */
#ifndef PCS_REAL_H
#define PCS_REAL_H

#ifdef PCS_FLOAT
typedef float pcs_real;
/* The generated functions use casadi_real: it must be pcs_real in every build. */
#ifndef casadi_real
#define casadi_real float
#endif
#else
typedef double pcs_real;
#endif

#endif /* PCS_REAL_H */
