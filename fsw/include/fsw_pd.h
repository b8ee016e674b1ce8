/* PD magnetic attitude controller, paper (12):
 *
 *   m = -k_w B x Omega - k_a B x S,   S = (a23 - a32, a31 - a13, a12 - a21)
 *
 * with a_ij the elements of A = A_body_target = A_body_orb A_target_orb^T,
 * Omega the body rate relative to the orbital frame (the target frame is fixed
 * in the orbital frame between guidance updates) and B the field in body axes.
 * For a small rotation theta of the body away from the target, S = 2 theta
 * and the torque m x B = -|B|^2 P (k_w Omega + k_a S), P = I - b b^T: a spring
 * and damper in the plane perpendicular to B (docs/fsw-pd.md).
 * m is perpendicular to B (no dipole wasted on zero torque) and saturated by
 * uniform scaling so that max |m_i| <= m_max, which keeps its direction. */
#ifndef FSW_PD_H
#define FSW_PD_H

#include "fsw_types.h"

typedef struct {
    fsw_real_t k_w;            /* rate gain  [A m^2 / (T rad/s)] */
    fsw_real_t k_a;            /* attitude gain [A m^2 / T] (S is dimensionless) */
    fsw_real_t m_max_Am2;      /* per-axis torquer limit */
} fsw_pd_config_t;

typedef struct {
    fsw_vec3_t b_body_T;
    bool b_valid;
    fsw_quat_t q_body_orb;     /* A(q) = A_body_orb */
    fsw_vec3_t rate_body_orb_rad_s; /* Omega */
    bool att_valid;
    fsw_quat_t q_target_orb;   /* A(q) = A_target_orb */
} fsw_pd_in_t;

typedef struct {
    fsw_vec3_t dipole_Am2;
    fsw_vec3_t s_vec;          /* S of (12), for telemetry and tests */
    fsw_real_t att_err_rad;    /* rotation angle between body and target, [0, pi] */
    bool saturated;
    uint32_t faults;           /* FSW_FAULT_MAG_INVALID, FSW_FAULT_ATT_INVALID, FSW_FAULT_CTRL_SAT */
} fsw_pd_out_t;

typedef struct {
    fsw_pd_config_t cfg;
    uint32_t magic;
} fsw_pd_state_t;

/* k_w = 6.2e4, k_a = 24, m_max = 0.3. In orbit units (B0 = mu_e/r^3 =
 * 25.8 uT, w0 = 1.148e-3 rad/s, J_x = 1.2e-2) k_a B0^2/(J_x w0^2) = 1.0 and
 * k_w B0^2/(J_x w0) = 3.0: the averaged loop has omega_n ~ 1.8 w0 and is
 * overdamped. Larger gains break the averaging that makes (12) work and
 * fail in closed loop (docs/fsw-pd.md has the sweep and the command). */
fsw_status_t fsw_pd_config_default(fsw_pd_config_t *cfg);
fsw_status_t fsw_pd_config_check(const fsw_pd_config_t *cfg);
fsw_status_t fsw_pd_init(fsw_pd_state_t *s, const fsw_pd_config_t *cfg);
/* S of (12) for A = A_body_target. */
fsw_vec3_t fsw_pd_s_vector(const fsw_mat3_t *a_body_target);
/* A_body_target = A_body_orb A_target_orb^T from the two quaternions. */
fsw_mat3_t fsw_pd_body_target_dcm(const fsw_quat_t *q_body_orb, const fsw_quat_t *q_target_orb);
/* FSW_OK; FSW_ERR_INPUT with zero dipole when B or the attitude is not valid
 * or not finite (or a quaternion has zero norm); FSW_ERR_CONFIG when not
 * initialised; FSW_ERR_NULL (nothing written). Quaternions are normalised
 * here, so a slightly non-unit input is harmless. */
fsw_status_t fsw_pd_step(fsw_pd_state_t *s, const fsw_pd_in_t *in, fsw_pd_out_t *out);

#endif /* FSW_PD_H */
