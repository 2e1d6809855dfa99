/* Copied by `pcs codegen` from codegen/c/src/pcs_real.h: do not edit here; edit the source and run `pcs codegen`. */
/*
 * pcs_real.h - the controller's real type and its math (private).
 *
 * pcs_real (pcs_config.h, public) is float with -DPCS_FLOAT (single-precision
 * build, as on an MCU with a single-precision FPU only), double otherwise; the
 * API records use it too, so the float build does no double arithmetic on
 * the step path (.ci/cross checks that no double soft-float helper is linked
 * into it).  Hand-written code writes real constants as PCS_R(x) and calls
 * the math functions below, never the double ones of <math.h>.
 */
#ifndef PCS_REAL_H
#define PCS_REAL_H

#include <math.h>

#include "pcs_config.h"

/* A real constant in pcs_real (folded at compile time). */
#define PCS_R(x) ((pcs_real)(x))

#ifdef PCS_FLOAT
/* The generated functions use casadi_real: it must be pcs_real in every build. */
#ifndef casadi_real
#define casadi_real float
#endif
#define PCS_FABS fabsf
#define PCS_SQRT sqrtf
#define PCS_CBRT cbrtf
#else
#define PCS_FABS fabs
#define PCS_SQRT sqrt
#define PCS_CBRT cbrt
#endif

#endif /* PCS_REAL_H */
