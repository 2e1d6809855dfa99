/*
 * pcs_fields.c - rendered by `pcs codegen` from the field table, design/fields.py; do not edit.
 * Default calibration, calibration rules, measurement and preview checks, parameter packing.
 */

#include <math.h>
#include <stddef.h>

#include "pcs_internal.h"

const pcs_calibration pcs_calibration_default = {
    {(pcs_real)-0.084, (pcs_real)-0.487, (pcs_real)-1.121, (pcs_real)-1.73, (pcs_real)0.729, (pcs_real)0.69, (pcs_real)-11.457} /* gamma */,
    (pcs_real)1008.0 /* c_p_J_kgK */,
    (pcs_real)100000.0 /* alpha_W_kW2 */,
    (pcs_real)1.0 /* rho_dW_W */,
    (pcs_real)1.0 /* rho_dT_W */,
    (pcs_real)0.0 /* T_evap_min_C */,
    (pcs_real)0.05 /* W_bl_min_kgps */,
    (pcs_real)0.15 /* W_bl_max_kgps */,
    (pcs_real)0.05 /* dW_bl_max_kgps */,
    (pcs_real)2.0 /* T_targ_min_C */,
    (pcs_real)10.0 /* T_targ_max_C */,
    3 /* sqp_iter */,
    (pcs_real)1000000.0 /* soft_penalty_W */,
    (pcs_real)100.0 /* soft_l2_W */,
    (pcs_real)0.0 /* kappa_T_W_K */,
    0 /* economic */,
    {(pcs_real)0.011372, (pcs_real)0.016254, (pcs_real)0.148203, (pcs_real)0.003666} /* cabin */,
    {(pcs_real)0.925073, (pcs_real)-0.402385, (pcs_real)4.511816} /* moisture */,
    {(pcs_real)-0.138533, (pcs_real)-0.01467, (pcs_real)0.01318, (pcs_real)0.007399, (pcs_real)-0.042691, (pcs_real)0.067981} /* power_a */,
    {(pcs_real)-1.658655, (pcs_real)1.906888, (pcs_real)0.067824, (pcs_real)-2.219069} /* power_d */,
    (pcs_real)2.55768 /* P_EDF_min_cbrt */,
    (pcs_real)74076.09 /* k_bl_W_kgps3 */,
    (pcs_real)0.0 /* rho_SET_W_K2 */,
    0 /* plaus_on */,
    (pcs_real)20.0 /* plaus_jump_T_evap_K */,
    (pcs_real)1.5 /* plaus_jump_T_cab_K */,
    (pcs_real)0.08 /* plaus_jump_W_bl_kgps */,
    (pcs_real)4.0 /* plaus_tol_T_evap_K */,
    (pcs_real)1.5 /* plaus_tol_T_cab_K */,
    (pcs_real)0.012 /* plaus_tol_W_bl_kgps */,
    (pcs_real)0.0001 /* plaus_frozen_T_evap_K */,
    (pcs_real)0.0001 /* plaus_frozen_T_cab_K */,
    (pcs_real)1e-05 /* plaus_frozen_W_bl_kgps */,
    (pcs_real)0.5 /* plaus_motion_T_evap_K */,
    (pcs_real)0.2 /* plaus_motion_T_cab_K */,
    (pcs_real)0.002 /* plaus_motion_W_bl_kgps */,
    5 /* plaus_frozen_steps */,
    3 /* plaus_heal_steps */,
    100 /* plaus_heal_max_steps */,
    0 /* edf_request */,
    (pcs_real)450.0 /* P_EDF_max_W */,
    (pcs_real)0.0 /* rho_Tecon_W_K2 */
};

static const char *const pcs_calibration_field_names[PCS_NCALIB] = {
    "gamma",
    "c_p_J_kgK",
    "alpha_W_kW2",
    "rho_dW_W",
    "rho_dT_W",
    "T_evap_min_C",
    "W_bl_min_kgps",
    "W_bl_max_kgps",
    "dW_bl_max_kgps",
    "T_targ_min_C",
    "T_targ_max_C",
    "sqp_iter",
    "soft_penalty_W",
    "soft_l2_W",
    "kappa_T_W_K",
    "economic",
    "cabin",
    "moisture",
    "power_a",
    "power_d",
    "P_EDF_min_cbrt",
    "k_bl_W_kgps3",
    "rho_SET_W_K2",
    "plaus_on",
    "plaus_jump_T_evap_K",
    "plaus_jump_T_cab_K",
    "plaus_jump_W_bl_kgps",
    "plaus_tol_T_evap_K",
    "plaus_tol_T_cab_K",
    "plaus_tol_W_bl_kgps",
    "plaus_frozen_T_evap_K",
    "plaus_frozen_T_cab_K",
    "plaus_frozen_W_bl_kgps",
    "plaus_motion_T_evap_K",
    "plaus_motion_T_cab_K",
    "plaus_motion_W_bl_kgps",
    "plaus_frozen_steps",
    "plaus_heal_steps",
    "plaus_heal_max_steps",
    "edf_request",
    "P_EDF_max_W",
    "rho_Tecon_W_K2"
};

static int finite_abs(pcs_real x, pcs_real limit)
{
    return isfinite(x) && PCS_FABS(x) <= limit;
}

static int in_range(pcs_real x, pcs_real lo, pcs_real hi)
{
    return isfinite(x) && x >= lo && x <= hi;
}

const char *pcs_calibration_field_name(int32_t field)
{
    return field >= 0 && field < PCS_NCALIB ? pcs_calibration_field_names[field] : "unknown field";
}

int32_t pcs_check_calibration(const pcs_calibration *c)
{
    int i;
    if (c == NULL) {
        return -1; /* NULL: the defaults */
    }
    /* every value finite and of bounded magnitude (also keeps it inside float range) */
    for (i = 0; i < PCS_NGAMMA; ++i) {
        if (!finite_abs(c->gamma[i], (pcs_real)1000.0)) {
            return PCS_CALIB_GAMMA;
        }
    }
    if (!finite_abs(c->c_p_J_kgK, (pcs_real)1000000000.0)) {
        return PCS_CALIB_C_P_J_KGK;
    }
    if (!finite_abs(c->alpha_W_kW2, (pcs_real)1000000000.0)) {
        return PCS_CALIB_ALPHA_W_KW2;
    }
    if (!finite_abs(c->rho_dW_W, (pcs_real)1000000000.0)) {
        return PCS_CALIB_RHO_DW_W;
    }
    if (!finite_abs(c->rho_dT_W, (pcs_real)1000000000.0)) {
        return PCS_CALIB_RHO_DT_W;
    }
    if (!finite_abs(c->T_evap_min_C, (pcs_real)1000000000.0)) {
        return PCS_CALIB_T_EVAP_MIN_C;
    }
    if (!finite_abs(c->W_bl_min_kgps, (pcs_real)1000000000.0)) {
        return PCS_CALIB_W_BL_MIN_KGPS;
    }
    if (!finite_abs(c->W_bl_max_kgps, (pcs_real)1000000000.0)) {
        return PCS_CALIB_W_BL_MAX_KGPS;
    }
    if (!finite_abs(c->dW_bl_max_kgps, (pcs_real)1000000000.0)) {
        return PCS_CALIB_DW_BL_MAX_KGPS;
    }
    if (!finite_abs(c->T_targ_min_C, (pcs_real)1000000000.0)) {
        return PCS_CALIB_T_TARG_MIN_C;
    }
    if (!finite_abs(c->T_targ_max_C, (pcs_real)1000000000.0)) {
        return PCS_CALIB_T_TARG_MAX_C;
    }
    if (c->sqp_iter > 1000000000 || c->sqp_iter < -1000000000) {
        return PCS_CALIB_SQP_ITER;
    }
    if (!finite_abs(c->soft_penalty_W, (pcs_real)1000000000.0)) {
        return PCS_CALIB_SOFT_PENALTY_W;
    }
    if (!finite_abs(c->soft_l2_W, (pcs_real)1000000000.0)) {
        return PCS_CALIB_SOFT_L2_W;
    }
    if (!finite_abs(c->kappa_T_W_K, (pcs_real)1000000000.0)) {
        return PCS_CALIB_KAPPA_T_W_K;
    }
    if (c->economic > 1000000000 || c->economic < -1000000000) {
        return PCS_CALIB_ECONOMIC;
    }
    for (i = 0; i < PCS_NCABIN; ++i) {
        if (!finite_abs(c->cabin[i], (pcs_real)10.0)) {
            return PCS_CALIB_CABIN;
        }
    }
    for (i = 0; i < PCS_NMOIST; ++i) {
        if (!finite_abs(c->moisture[i], (pcs_real)1000.0)) {
            return PCS_CALIB_MOISTURE;
        }
    }
    for (i = 0; i < PCS_NPOWA; ++i) {
        if (!finite_abs(c->power_a[i], (pcs_real)100.0)) {
            return PCS_CALIB_POWER_A;
        }
    }
    for (i = 0; i < PCS_NPOWD; ++i) {
        if (!finite_abs(c->power_d[i], (pcs_real)100.0)) {
            return PCS_CALIB_POWER_D;
        }
    }
    if (!finite_abs(c->P_EDF_min_cbrt, (pcs_real)1000000000.0)) {
        return PCS_CALIB_P_EDF_MIN_CBRT;
    }
    if (!finite_abs(c->k_bl_W_kgps3, (pcs_real)1000000000.0)) {
        return PCS_CALIB_K_BL_W_KGPS3;
    }
    if (!finite_abs(c->rho_SET_W_K2, (pcs_real)1000000000.0)) {
        return PCS_CALIB_RHO_SET_W_K2;
    }
    if (c->plaus_on > 1000000000 || c->plaus_on < -1000000000) {
        return PCS_CALIB_PLAUS_ON;
    }
    if (!finite_abs(c->plaus_jump_T_evap_K, (pcs_real)1000000000.0)) {
        return PCS_CALIB_PLAUS_JUMP_T_EVAP_K;
    }
    if (!finite_abs(c->plaus_jump_T_cab_K, (pcs_real)1000000000.0)) {
        return PCS_CALIB_PLAUS_JUMP_T_CAB_K;
    }
    if (!finite_abs(c->plaus_jump_W_bl_kgps, (pcs_real)1000000000.0)) {
        return PCS_CALIB_PLAUS_JUMP_W_BL_KGPS;
    }
    if (!finite_abs(c->plaus_tol_T_evap_K, (pcs_real)1000000000.0)) {
        return PCS_CALIB_PLAUS_TOL_T_EVAP_K;
    }
    if (!finite_abs(c->plaus_tol_T_cab_K, (pcs_real)1000000000.0)) {
        return PCS_CALIB_PLAUS_TOL_T_CAB_K;
    }
    if (!finite_abs(c->plaus_tol_W_bl_kgps, (pcs_real)1000000000.0)) {
        return PCS_CALIB_PLAUS_TOL_W_BL_KGPS;
    }
    if (!finite_abs(c->plaus_frozen_T_evap_K, (pcs_real)1000000000.0)) {
        return PCS_CALIB_PLAUS_FROZEN_T_EVAP_K;
    }
    if (!finite_abs(c->plaus_frozen_T_cab_K, (pcs_real)1000000000.0)) {
        return PCS_CALIB_PLAUS_FROZEN_T_CAB_K;
    }
    if (!finite_abs(c->plaus_frozen_W_bl_kgps, (pcs_real)1000000000.0)) {
        return PCS_CALIB_PLAUS_FROZEN_W_BL_KGPS;
    }
    if (!finite_abs(c->plaus_motion_T_evap_K, (pcs_real)1000000000.0)) {
        return PCS_CALIB_PLAUS_MOTION_T_EVAP_K;
    }
    if (!finite_abs(c->plaus_motion_T_cab_K, (pcs_real)1000000000.0)) {
        return PCS_CALIB_PLAUS_MOTION_T_CAB_K;
    }
    if (!finite_abs(c->plaus_motion_W_bl_kgps, (pcs_real)1000000000.0)) {
        return PCS_CALIB_PLAUS_MOTION_W_BL_KGPS;
    }
    if (c->plaus_frozen_steps > 1000000000 || c->plaus_frozen_steps < -1000000000) {
        return PCS_CALIB_PLAUS_FROZEN_STEPS;
    }
    if (c->plaus_heal_steps > 1000000000 || c->plaus_heal_steps < -1000000000) {
        return PCS_CALIB_PLAUS_HEAL_STEPS;
    }
    if (c->plaus_heal_max_steps > 1000000000 || c->plaus_heal_max_steps < -1000000000) {
        return PCS_CALIB_PLAUS_HEAL_MAX_STEPS;
    }
    if (c->edf_request > 1000000000 || c->edf_request < -1000000000) {
        return PCS_CALIB_EDF_REQUEST;
    }
    if (!finite_abs(c->P_EDF_max_W, (pcs_real)1000000000.0)) {
        return PCS_CALIB_P_EDF_MAX_W;
    }
    if (!finite_abs(c->rho_Tecon_W_K2, (pcs_real)1000000000.0)) {
        return PCS_CALIB_RHO_TECON_W_K2;
    }
    /* the rules of design/fields.py, in table order */
    if (!(c->c_p_J_kgK > (pcs_real)0.0)) {
        return PCS_CALIB_C_P_J_KGK;
    }
    if (!(c->alpha_W_kW2 > (pcs_real)0.0)) {
        return PCS_CALIB_ALPHA_W_KW2;
    }
    if (!(c->rho_dW_W >= (pcs_real)0.0)) {
        return PCS_CALIB_RHO_DW_W;
    }
    if (!(c->rho_dT_W >= (pcs_real)0.0)) {
        return PCS_CALIB_RHO_DT_W;
    }
    if (!(c->W_bl_min_kgps >= (pcs_real)0.0)) {
        return PCS_CALIB_W_BL_MIN_KGPS;
    }
    if (!(c->W_bl_min_kgps <= c->W_bl_max_kgps)) {
        return PCS_CALIB_W_BL_MIN_KGPS;
    }
    if (!(c->W_bl_max_kgps <= (pcs_real)PCS_RANGE_W_BL_KGPS_HI)) {
        return PCS_CALIB_W_BL_MAX_KGPS;
    }
    if (!(c->dW_bl_max_kgps > (pcs_real)0.0)) {
        return PCS_CALIB_DW_BL_MAX_KGPS;
    }
    if (!(c->dW_bl_max_kgps <= (pcs_real)PCS_RANGE_W_BL_KGPS_HI)) {
        return PCS_CALIB_DW_BL_MAX_KGPS;
    }
    if (!(c->T_targ_min_C > (pcs_real)0.0)) { /* freeze protection */
        return PCS_CALIB_T_TARG_MIN_C;
    }
    if (!(c->T_targ_min_C < c->T_targ_max_C)) {
        return PCS_CALIB_T_TARG_MIN_C;
    }
    if (!(c->T_targ_max_C <= (pcs_real)PCS_RANGE_T_EVAP_C_HI)) {
        return PCS_CALIB_T_TARG_MAX_C;
    }
    if (!(c->sqp_iter >= 1)) {
        return PCS_CALIB_SQP_ITER;
    }
    if (!(c->sqp_iter <= 20)) {
        return PCS_CALIB_SQP_ITER;
    }
    if (!(c->soft_penalty_W > (pcs_real)0.0)) {
        return PCS_CALIB_SOFT_PENALTY_W;
    }
    if (!(c->soft_l2_W > (pcs_real)0.0)) {
        return PCS_CALIB_SOFT_L2_W;
    }
    if (!(c->kappa_T_W_K >= (pcs_real)0.0)) {
        return PCS_CALIB_KAPPA_T_W_K;
    }
    if (!(c->economic >= 0)) {
        return PCS_CALIB_ECONOMIC;
    }
    if (!(c->economic <= 1)) {
        return PCS_CALIB_ECONOMIC;
    }
    if (!(c->P_EDF_min_cbrt >= (pcs_real)0.0)) {
        return PCS_CALIB_P_EDF_MIN_CBRT;
    }
    if (!(c->k_bl_W_kgps3 >= (pcs_real)0.0)) {
        return PCS_CALIB_K_BL_W_KGPS3;
    }
    if (!(c->rho_SET_W_K2 >= (pcs_real)0.0)) {
        return PCS_CALIB_RHO_SET_W_K2;
    }
    if (!(c->plaus_on >= 0)) {
        return PCS_CALIB_PLAUS_ON;
    }
    if (!(c->plaus_on <= 1)) {
        return PCS_CALIB_PLAUS_ON;
    }
    if (!(c->plaus_jump_T_evap_K > (pcs_real)0.0)) {
        return PCS_CALIB_PLAUS_JUMP_T_EVAP_K;
    }
    if (!(c->plaus_jump_T_cab_K > (pcs_real)0.0)) {
        return PCS_CALIB_PLAUS_JUMP_T_CAB_K;
    }
    if (!(c->plaus_jump_W_bl_kgps > (pcs_real)0.0)) {
        return PCS_CALIB_PLAUS_JUMP_W_BL_KGPS;
    }
    if (!(c->plaus_tol_T_evap_K > (pcs_real)0.0)) {
        return PCS_CALIB_PLAUS_TOL_T_EVAP_K;
    }
    if (!(c->plaus_tol_T_cab_K > (pcs_real)0.0)) {
        return PCS_CALIB_PLAUS_TOL_T_CAB_K;
    }
    if (!(c->plaus_tol_W_bl_kgps > (pcs_real)0.0)) {
        return PCS_CALIB_PLAUS_TOL_W_BL_KGPS;
    }
    if (!(c->plaus_frozen_T_evap_K >= (pcs_real)0.0)) {
        return PCS_CALIB_PLAUS_FROZEN_T_EVAP_K;
    }
    if (!(c->plaus_frozen_T_cab_K >= (pcs_real)0.0)) {
        return PCS_CALIB_PLAUS_FROZEN_T_CAB_K;
    }
    if (!(c->plaus_frozen_W_bl_kgps >= (pcs_real)0.0)) {
        return PCS_CALIB_PLAUS_FROZEN_W_BL_KGPS;
    }
    if (!(c->plaus_motion_T_evap_K > (pcs_real)0.0)) {
        return PCS_CALIB_PLAUS_MOTION_T_EVAP_K;
    }
    if (!(c->plaus_motion_T_cab_K > (pcs_real)0.0)) {
        return PCS_CALIB_PLAUS_MOTION_T_CAB_K;
    }
    if (!(c->plaus_motion_W_bl_kgps > (pcs_real)0.0)) {
        return PCS_CALIB_PLAUS_MOTION_W_BL_KGPS;
    }
    if (!(c->plaus_frozen_steps >= 1)) {
        return PCS_CALIB_PLAUS_FROZEN_STEPS;
    }
    if (!(c->plaus_frozen_steps <= 1000)) {
        return PCS_CALIB_PLAUS_FROZEN_STEPS;
    }
    if (!(c->plaus_heal_steps >= 1)) {
        return PCS_CALIB_PLAUS_HEAL_STEPS;
    }
    if (!(c->plaus_heal_steps <= 1000)) {
        return PCS_CALIB_PLAUS_HEAL_STEPS;
    }
    if (!(c->plaus_heal_max_steps >= 1)) {
        return PCS_CALIB_PLAUS_HEAL_MAX_STEPS;
    }
    if (!(c->plaus_heal_max_steps <= 100000)) {
        return PCS_CALIB_PLAUS_HEAL_MAX_STEPS;
    }
    if (!(c->edf_request >= 0)) {
        return PCS_CALIB_EDF_REQUEST;
    }
    if (!(c->edf_request <= 1)) {
        return PCS_CALIB_EDF_REQUEST;
    }
    if (!(c->P_EDF_max_W > (pcs_real)0.0)) {
        return PCS_CALIB_P_EDF_MAX_W;
    }
    if (!(c->rho_Tecon_W_K2 >= (pcs_real)0.0)) {
        return PCS_CALIB_RHO_TECON_W_K2;
    }
    return -1;
}

int pcs_measurement_ok(const pcs_measurement *m)
{
    return in_range(m->T_evap_C, (pcs_real)PCS_RANGE_T_EVAP_C_LO, (pcs_real)PCS_RANGE_T_EVAP_C_HI) &&
           in_range(m->W_bl_kgps, (pcs_real)PCS_RANGE_W_BL_KGPS_LO, (pcs_real)PCS_RANGE_W_BL_KGPS_HI) &&
           in_range(m->T_cab_C, (pcs_real)PCS_RANGE_T_CAB_C_LO, (pcs_real)PCS_RANGE_T_CAB_C_HI) &&
           in_range(m->T_amb_C, (pcs_real)PCS_RANGE_T_AMB_C_LO, (pcs_real)PCS_RANGE_T_AMB_C_HI) &&
           in_range(m->COP, (pcs_real)PCS_RANGE_COP_LO, (pcs_real)PCS_RANGE_COP_HI) &&
           in_range(m->T_int_C, (pcs_real)PCS_RANGE_T_INT_C_LO, (pcs_real)PCS_RANGE_T_INT_C_HI) &&
           in_range(m->q_cab_K, (pcs_real)PCS_RANGE_Q_CAB_K_LO, (pcs_real)PCS_RANGE_Q_CAB_K_HI) &&
           in_range(m->q_int_K, (pcs_real)PCS_RANGE_Q_INT_K_LO, (pcs_real)PCS_RANGE_Q_INT_K_HI) &&
           in_range(m->w_cab_kgkg, (pcs_real)PCS_RANGE_W_CAB_KGKG_LO, (pcs_real)PCS_RANGE_W_CAB_KGKG_HI) &&
           in_range(m->m_src_kgps, (pcs_real)PCS_RANGE_M_SRC_KGPS_LO, (pcs_real)PCS_RANGE_M_SRC_KGPS_HI) &&
           in_range(m->SET_C, (pcs_real)PCS_RANGE_SET_C_LO, (pcs_real)PCS_RANGE_SET_C_HI) &&
           in_range(m->s_Tcab, (pcs_real)PCS_RANGE_S_TCAB_LO, (pcs_real)PCS_RANGE_S_TCAB_HI) &&
           in_range(m->s_Tint, (pcs_real)PCS_RANGE_S_TINT_LO, (pcs_real)PCS_RANGE_S_TINT_HI) &&
           in_range(m->s_w_K_gkg, (pcs_real)PCS_RANGE_S_W_K_GKG_LO, (pcs_real)PCS_RANGE_S_W_K_GKG_HI);
}

int pcs_preview_ok(const pcs_preview *pv, const pcs_calibration *c)
{
    int i;
    for (i = 0; i < PCS_NPREV; ++i) {
        if (!(in_range(pv->P_targ_W[i], (pcs_real)PCS_RANGE_P_TARG_W_LO, (pcs_real)PCS_RANGE_P_TARG_W_HI) &&
              in_range(pv->beta[i], (pcs_real)PCS_RANGE_BETA_LO, (pcs_real)PCS_RANGE_BETA_HI) &&
              in_range(pv->T_evap_max_C[i], (pcs_real)PCS_RANGE_T_EVAP_MAX_C_LO, (pcs_real)PCS_RANGE_T_EVAP_MAX_C_HI) &&
              in_range(pv->speed_preview_kmh[i], (pcs_real)PCS_RANGE_SPEED_PREVIEW_KMH_LO, (pcs_real)PCS_RANGE_SPEED_PREVIEW_KMH_HI) &&
              in_range(pv->SET_max_C[i], (pcs_real)PCS_RANGE_SET_MAX_C_LO, (pcs_real)PCS_RANGE_SET_MAX_C_HI) &&
              in_range(pv->T_coil_econ_C[i], (pcs_real)PCS_RANGE_T_COIL_ECON_C_LO, (pcs_real)PCS_RANGE_T_COIL_ECON_C_HI))) {
            return 0;
        }
        if (i >= 1 && !(pv->T_evap_max_C[i] >= c->T_evap_min_C)) { /* an empty state constraint set is infeasible */
            return 0;
        }
    }
    return 1;
}

void pcs_pack_calibration(pcs_real *p, const pcs_calibration *c)
{
    int i;
    for (i = 0; i < PCS_NGAMMA; ++i) {
        p[PCS_P_GAMMA + i] = c->gamma[i];
    }
    p[PCS_P_C_P_J_KGK] = c->c_p_J_kgK;
    p[PCS_P_ALPHA_W_KW2] = c->alpha_W_kW2;
    p[PCS_P_RHO_DW_W] = c->rho_dW_W;
    p[PCS_P_RHO_DT_W] = c->rho_dT_W;
    p[PCS_P_T_EVAP_MIN_C] = c->T_evap_min_C;
    p[PCS_P_W_BL_MIN_KGPS] = c->W_bl_min_kgps;
    p[PCS_P_W_BL_MAX_KGPS] = c->W_bl_max_kgps;
    p[PCS_P_DW_BL_MAX_KGPS] = c->dW_bl_max_kgps;
    p[PCS_P_T_TARG_MIN_C] = c->T_targ_min_C;
    p[PCS_P_T_TARG_MAX_C] = c->T_targ_max_C;
    p[PCS_P_KAPPA_T_W_K] = c->kappa_T_W_K;
    p[PCS_P_ECONOMIC] = (pcs_real)c->economic;
    for (i = 0; i < PCS_NCABIN; ++i) {
        p[PCS_P_CABIN + i] = c->cabin[i];
    }
    for (i = 0; i < PCS_NMOIST; ++i) {
        p[PCS_P_MOISTURE + i] = c->moisture[i];
    }
    for (i = 0; i < PCS_NPOWA; ++i) {
        p[PCS_P_POWER_A + i] = c->power_a[i];
    }
    for (i = 0; i < PCS_NPOWD; ++i) {
        p[PCS_P_POWER_D + i] = c->power_d[i];
    }
    p[PCS_P_P_EDF_MIN_CBRT] = c->P_EDF_min_cbrt;
    p[PCS_P_K_BL_W_KGPS3] = c->k_bl_W_kgps3;
    p[PCS_P_RHO_SET_W_K2] = c->rho_SET_W_K2;
    p[PCS_P_RHO_TECON_W_K2] = c->rho_Tecon_W_K2;
}

void pcs_pack_step(pcs_real *p, const pcs_measurement *m, const pcs_preview *pv, pcs_real T_targ_prev_C)
{
    int i;
    p[PCS_P_T_EVAP_C] = m->T_evap_C;
    p[PCS_P_W_BL_KGPS] = m->W_bl_kgps;
    p[PCS_P_T_CAB_C] = m->T_cab_C;
    p[PCS_P_T_AMB_C] = m->T_amb_C;
    p[PCS_P_COP] = m->COP;
    p[PCS_P_T_INT_C] = m->T_int_C;
    p[PCS_P_Q_CAB_K] = m->q_cab_K;
    p[PCS_P_Q_INT_K] = m->q_int_K;
    p[PCS_P_W_CAB_KGKG] = m->w_cab_kgkg;
    p[PCS_P_M_SRC_KGPS] = m->m_src_kgps;
    p[PCS_P_SET_C] = m->SET_C;
    p[PCS_P_S_TCAB] = m->s_Tcab;
    p[PCS_P_S_TINT] = m->s_Tint;
    p[PCS_P_S_W_K_GKG] = m->s_w_K_gkg;
    p[PCS_P_T_TARG_PREV_C] = T_targ_prev_C;
    for (i = 0; i < PCS_NPREV; ++i) {
        p[PCS_P_P_TARG_W + i] = pv->P_targ_W[i];
    }
    for (i = 0; i < PCS_NPREV; ++i) {
        p[PCS_P_BETA + i] = pv->beta[i];
    }
    for (i = 0; i < PCS_NPREV; ++i) {
        p[PCS_P_T_EVAP_MAX_C + i] = pv->T_evap_max_C[i];
    }
    for (i = 0; i < PCS_NPREV; ++i) {
        p[PCS_P_SPEED_PREVIEW_KMH + i] = pv->speed_preview_kmh[i];
    }
    for (i = 0; i < PCS_NPREV; ++i) {
        p[PCS_P_SET_MAX_C + i] = pv->SET_max_C[i];
    }
    for (i = 0; i < PCS_NPREV; ++i) {
        p[PCS_P_T_COIL_ECON_C + i] = pv->T_coil_econ_C[i];
    }
}

void pcs_neutral_inputs(pcs_measurement *m, pcs_preview *pv)
{
    if (m == NULL || pv == NULL) {
        return;
    }
    int i;
    m->T_int_C = (pcs_real)25.0;
    m->q_cab_K = (pcs_real)0.0;
    m->q_int_K = (pcs_real)0.0;
    m->w_cab_kgkg = (pcs_real)0.01;
    m->m_src_kgps = (pcs_real)0.0;
    m->SET_C = (pcs_real)0.0;
    m->s_Tcab = (pcs_real)0.0;
    m->s_Tint = (pcs_real)0.0;
    m->s_w_K_gkg = (pcs_real)0.0;
    for (i = 0; i < PCS_NPREV; ++i) {
        pv->speed_preview_kmh[i] = (pcs_real)0.0;
    }
    for (i = 0; i < PCS_NPREV; ++i) {
        pv->SET_max_C[i] = (pcs_real)200.0;
    }
    for (i = 0; i < PCS_NPREV; ++i) {
        pv->T_coil_econ_C[i] = (pcs_real)5.0;
    }
}
