/* Copied by `pcs codegen` from codegen/c/src/pcs_ipopt_compat.h: do not edit here; edit the source and run `pcs codegen`. */
/*
 * pcs_ipopt_compat.h - one spelling of Ipopt's C interface types for
 * Ipopt 3.11 (Debian's coinor-libipopt-dev: header under coin/, types
 * Index, Number, Bool) and Ipopt >= 3.14 (header under coin-or/, types
 * ipindex, ipnumber, bool).  CMake puts the right folder on the include
 * path; this header picks the types from IPOPT_VERSION_MAJOR/MINOR.
 */
#ifndef PCS_IPOPT_COMPAT_H
#define PCS_IPOPT_COMPAT_H

#include <IpStdCInterface.h>
#include <IpoptConfig.h>

#if defined(IPOPT_VERSION_MAJOR) && defined(IPOPT_VERSION_MINOR) && \
    (IPOPT_VERSION_MAJOR > 3 || (IPOPT_VERSION_MAJOR == 3 && IPOPT_VERSION_MINOR >= 14))
#include <stdbool.h>
typedef ipindex pcs_ipindex;
typedef ipnumber pcs_ipnumber;
typedef bool pcs_ipbool;
#define PCS_IP_TRUE true
#define PCS_IP_FALSE false
#define PCS_IPOPT_OPTION_NAME(s) (s)
#else
typedef Index pcs_ipindex;
typedef Number pcs_ipnumber;
typedef Bool pcs_ipbool;
#define PCS_IP_TRUE TRUE
#define PCS_IP_FALSE FALSE
/* Ipopt 3.11's option setters take a non-const char *. */
#define PCS_IPOPT_OPTION_NAME(s) ((char *)(s))
#endif

#endif /* PCS_IPOPT_COMPAT_H */
