/* B-dot detumbling: m = -k dB/dt, each axis saturated to m_max.
 *
 * In a field fixed in inertial space dB_body/dt = -w x B, so m = k w x B and
 * the torque m x B = -k |B|^2 (w - (w.b) b) always removes kinetic energy
 * (power w . (m x B) = -k |B|^2 |w_perp|^2 <= 0). Only the magnetometer is
 * needed: this is the controller of last resort when no attitude is known. */
#ifndef FSW_BDOT_H
#define FSW_BDOT_H

#include "fsw_types.h"
#include "fsw_param.h"
#include "fsw_fix.h"

typedef struct {
    fsw_real_t gain_Am2_s_T;    /* k [A m^2 / (T/s)] */
    fsw_real_t m_max_Am2;       /* per-axis limit of the torquers (Table 1: 0.3) */
    fsw_real_t spin_max_rad_s;  /* largest accepted |spin_ref| (input range check) */
} fsw_bdot_config_t;

typedef struct {
    fsw_vec3_t dbdt_T_s;        /* from fsw_magfilter */
    bool dbdt_valid;
    /* Optional spin reference (body axes, rad/s; zero = classical B-dot).
     * With it the law damps w - spin_ref instead of w:
     *   m = -k (dB/dt + spin_ref x B),  torque = k |B|^2 (spin_ref - w)_perp
     * so the body settles into a spin about spin_ref rather than to rest. A
     * magnetometer-only attitude filter needs that motion: a body at rest
     * shows the rotation about B only through the field's slow turn
     * (docs/fsw-bdot.md, "Spin reference"). b_T is the field the derivative
     * was taken of (fsw_magfilter b_filt_T); it is read only when spin_ref
     * is not zero. */
    fsw_vec3_t spin_ref_rad_s;
    fsw_vec3_t b_T;
} fsw_bdot_in_t;

typedef struct {
    fsw_vec3_t dipole_Am2;
    bool saturated;             /* at least one axis clipped */
    uint32_t faults;            /* FSW_FAULT_MAG_INVALID (no usable dB/dt), FSW_FAULT_CTRL_SAT */
} fsw_bdot_out_t;

typedef struct {
    fsw_bdot_config_t cfg;
    uint32_t magic;
} fsw_bdot_state_t;

/* The fixed-point law reads cfg each step: m_max and spin_max in Q24, the
 * gain as the float's own significand and exponent. */
#define FSW_BDOT_Q_LIMIT FSW_C(128.0) /* m_max_Am2, spin_max_rad_s: the end of Q24 */

/** @brief k = 3e4 A m^2 s/T, m_max = 0.3 A m^2 (docs/fsw-bdot.md derives k),
 * spin_max 0.1 rad/s.
 * @param[out] cfg  the config to fill, caller-owned.
 * @return FSW_OK; FSW_ERR_NULL when cfg is NULL. */
fsw_status_t fsw_bdot_config_default(fsw_bdot_config_t *cfg);
/** @brief k >= 0 and finite, m_max > 0 and finite, spin_max >= 0 and finite.
 * @param[in] cfg  the config to check.
 * @return FSW_OK; FSW_ERR_CONFIG for a rule above; FSW_ERR_NULL when cfg is NULL. */
fsw_status_t fsw_bdot_config_check(const fsw_bdot_config_t *cfg);
/** @brief Initialises B-dot with a copy of cfg.
 * @param[out] s    the state, caller-owned.
 * @param[in]  cfg  the config, checked with fsw_bdot_config_check.
 * @return FSW_OK; FSW_ERR_CONFIG (s marked uninitialised) when cfg fails its
 *         check or, in the -DFSW_FIXED build, does not fit fsw_bdot_step_fix's
 *         formats; FSW_ERR_NULL when s or cfg is NULL (nothing written). */
fsw_status_t fsw_bdot_init(fsw_bdot_state_t *s, const fsw_bdot_config_t *cfg);
/** @brief One B-dot command m = -k (dB/dt + spin_ref x B), each axis saturated to m_max.
 * @param[in]     s    the state, initialised by fsw_bdot_init (read only).
 * @param[in]     in   dB/dt [T/s] and its validity, optional spin reference [rad/s]
 *                     and the field b_T [T] it needs.
 * @param[out]    out  dipole [A m^2], saturation flag, faults.
 * @return FSW_OK, or FSW_ERR_INPUT when dB/dt is not valid or not finite (zero dipole
 *         and FSW_FAULT_MAG_INVALID) or, with a spin reference, when b_T is not
 *         finite (same fallback) or |spin_ref| is not finite or above spin_max
 *         (classical B-dot and FSW_FAULT_CONFIG), FSW_ERR_CONFIG when not initialised (zero
 *         dipole), FSW_ERR_NULL (nothing written). */
fsw_status_t fsw_bdot_step(fsw_bdot_state_t *s, const fsw_bdot_in_t *in, fsw_bdot_out_t *out);
/** @brief The same law in fixed point (docs/fixed-point.md), same contract; what
 * fsw_bdot_step runs in the -DFSW_FIXED build, whose init also refuses
 * m_max or spin_max >= FSW_BDOT_Q_LIMIT, and a gain k > 0 with
 * k FSW_Q_FIELD_RANGE < m_max (FSW_ERR_CONFIG): dB/dt saturates at the end of
 * Q40, which must then saturate the command too (the step refuses such a
 * gain as uninitialised). A saturated axis carries exactly +-m_max_Am2, as in
 * the float law.
 * @param[in]  s    as for fsw_bdot_step.
 * @param[in]  in   as for fsw_bdot_step.
 * @param[out] out  as for fsw_bdot_step.
 * @return as fsw_bdot_step. */
fsw_status_t fsw_bdot_step_fix(fsw_bdot_state_t *s, const fsw_bdot_in_t *in, fsw_bdot_out_t *out);

/* B-dot's keys (bdot_*; m_max_Am2 is the cycle's and copied in). */
extern const fsw_param_table_t fsw_bdot_params;

#endif /* FSW_BDOT_H */
