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
#include "fsw_param.h"
#include "fsw_fixmath.h"

typedef struct {
    fsw_real_t k_w;            /* rate gain  [A m^2 / (T rad/s)] */
    fsw_real_t k_a;            /* attitude gain [A m^2 / T] (S is dimensionless) */
    fsw_real_t m_max_Am2;      /* per-axis torquer limit */
    /* Extensions of (12) (docs/fsw-pd.md, "Extensions"); each one off = the paper's law. */
    uint8_t norm;              /* 1: gains scaled by b_ref^2/|B|^2 (loop gain independent of |B|) */
    fsw_real_t b_ref_T;        /* field at which the normalised gains equal k_w, k_a, k_i */
    uint8_t gg_ff;             /* 1: feed-forward of the torque that holds the target in the orbital frame */
    fsw_vec3_t inertia_kg_m2;  /* principal inertia (feed-forward model) */
    fsw_real_t k_i;            /* integral gain on S [A m^2 / (T s)]; 0 = no integrator */
    fsw_real_t i_max_Nm;       /* anti-windup: |integral torque| per axis at b_ref */
    fsw_real_t i_err_max_rad;  /* integrate only while the error to the target is below this */
    fsw_real_t dt_s;           /* step period (integrator) */
    uint8_t reduced;           /* 1: the caller flies fsw_target_nearest (alpha only) */
    /* law 1 (alpha priority): only the angle of the long axis to the flow is
     * servoed, through the one torque direction across B that turns it; the
     * remaining direction across B damps the free rates (docs/fsw-pd.md). */
    uint8_t law;               /* 0: (12) with the extensions above; 1: alpha priority */
    fsw_real_t alpha_wn_rad_s; /* law 1: natural frequency of the alpha channel */
    fsw_real_t alpha_zeta;     /* law 1: damping ratio */
    fsw_real_t alpha_eps;      /* law 1: regularisation of 1/|P g|^2 near b || g */
    fsw_real_t alpha_ti_s;     /* law 1: integral time of the alpha error (0: none) */
    fsw_real_t alpha_q_roll;   /* law 1: cost of roll torque relative to the other axes */
    fsw_real_t alpha_k_w;      /* law 1: rate damping across B on every axis [A m^2/(T rad/s)] at b_ref */
    fsw_real_t alpha_k_roll;   /* law 1: extra damping of the roll rate (about the long axis), same units */
} fsw_pd_config_t;

typedef struct {
    fsw_vec3_t b_body_T;
    bool b_valid;
    fsw_quat_t q_body_orb;     /* A(q) = A_body_orb */
    fsw_vec3_t rate_body_orb_rad_s; /* Omega */
    bool att_valid;
    fsw_quat_t q_target_orb;   /* A(q) = A_target_orb */
    fsw_real_t omega0_rad_s;   /* orbit rate (feed-forward); not finite or <= 0: no feed-forward */
    /* law 1: the motion (body rate relative to the orbital frame, body axes)
     * the rate damping holds instead of rest, e.g. a roll about the long axis
     * that a magnetometer-only attitude filter needs; drag does not depend on
     * it. Zero = rest. Law 0 does not use it. Not finite or |.| above
     * FSW_PD_RATE_REF_MAX_RAD_S: rest, FSW_FAULT_CONFIG and FSW_ERR_INPUT. */
    fsw_vec3_t rate_ref_rad_s;
} fsw_pd_in_t;

/* Largest accepted |rate_ref_rad_s|. */
#define FSW_PD_RATE_REF_MAX_RAD_S FSW_C(0.1)

typedef struct {
    fsw_vec3_t dipole_Am2;
    fsw_vec3_t s_vec;          /* S of (12), for telemetry and tests */
    fsw_real_t att_err_rad;    /* rotation angle between body and target, [0, pi] */
    fsw_vec3_t ff_torque_Nm;   /* hold torque fed forward (its part across B is applied) */
    fsw_vec3_t i_torque_Nm;    /* integral torque at b_ref (telemetry) */
    bool saturated;
    uint32_t faults;           /* FSW_FAULT_MAG_INVALID, FSW_FAULT_ATT_INVALID, FSW_FAULT_CTRL_SAT */
} fsw_pd_out_t;

/* Law 1's constants for its fixed-point step (docs/fixed-point.md), set by
 * init in every build. */
typedef struct {
    uint8_t ok;                /* 1: law 1 without integrator, within the fixed-point ranges */
    fsw_qk_t jn[3];            /* J_min / J_i; all but m_max with 15-bit significands (fsw_qm_k15) */
    fsw_qk_t c[3];             /* (J_k - J_j) / J_i, the Euler ratios */
    fsw_qk_t j[3], jmin;       /* J_i, J_min [kg m^2] */
    fsw_qk_t kw[3];            /* -(alpha_k_w [+ alpha_k_roll]) b_ref^2 [N m s/rad] */
    fsw_qk_t wn2, z2wn;        /* alpha_wn^2, 2 alpha_zeta alpha_wn */
    fsw_qk_t eps1, iq;         /* 1 + alpha_eps, 1 / alpha_q_roll */
    fsw_qk_t m_max;            /* m_max_Am2, its float's 24-bit significand (fsw_qm_k) */
} fsw_pd_q_t;

typedef struct {
    fsw_pd_config_t cfg;
    fsw_pd_q_t q;
    fsw_vec3_t s_int_s;        /* integral of S [s], clamped (anti-windup) */
    fsw_real_t e_int_rad_s;    /* law 1: integral of the alpha error, clamped */
    uint32_t magic;
} fsw_pd_state_t;

/** @brief k_w = 6.2e4, k_a = 24, m_max = 0.3. In orbit units (B0 = mu_e/r^3 =
 * 25.8 uT, w0 = 1.148e-3 rad/s, J_x = 1.2e-2) k_a B0^2/(J_x w0^2) = 1.0 and
 * k_w B0^2/(J_x w0) = 3.0: the averaged loop has omega_n ~ 1.8 w0 and is
 * overdamped. Larger gains break the averaging that makes (12) work and
 * fail in closed loop (docs/fsw-pd.md has the sweep and the command).
 * @param[out] cfg  the config to fill, caller-owned.
 * @return FSW_OK; FSW_ERR_NULL when cfg is NULL. */
fsw_status_t fsw_pd_config_default(fsw_pd_config_t *cfg);
/** @brief Gains >= 0 and finite, m_max > 0, the switches 0 or 1, b_ref in
 * (1e-7, 1e-3) T, inertia > 0, dt > 0, and the integrator and law-1 parameters
 * in their ranges (fsw_pd.c).
 * @param[in] cfg  the config to check.
 * @return FSW_OK; FSW_ERR_CONFIG for a member out of range; FSW_ERR_NULL when cfg is NULL. */
fsw_status_t fsw_pd_config_check(const fsw_pd_config_t *cfg);
/** @brief Initialises the law with a copy of cfg and a zero integrator.
 * @param[out] s    the state, caller-owned.
 * @param[in]  cfg  the config, checked with fsw_pd_config_check.
 * @return FSW_OK; FSW_ERR_CONFIG (s marked uninitialised) when cfg fails its
 *         check; FSW_ERR_NULL when s or cfg is NULL (nothing written). */
fsw_status_t fsw_pd_init(fsw_pd_state_t *s, const fsw_pd_config_t *cfg);
/** @brief S of (12) for A = A_body_target.
 * @param[in] a_body_target  the rotation from target to body, not NULL (not checked).
 * @return S = (a23 - a32, a31 - a13, a12 - a21) (dimensionless; 2 theta for small theta). */
fsw_vec3_t fsw_pd_s_vector(const fsw_mat3_t *a_body_target);
/** @brief A_body_target = A_body_orb A_target_orb^T from the two quaternions.
 * @param[in] q_body_orb    attitude, unit (not checked), not NULL (not checked).
 * @param[in] q_target_orb  target, unit (not checked), not NULL (not checked).
 * @return A_body_target. */
fsw_mat3_t fsw_pd_body_target_dcm(const fsw_quat_t *q_body_orb, const fsw_quat_t *q_target_orb);
/** @brief One command of the PD law (12) (or law 1), perpendicular to B and
 * saturated to m_max by uniform scaling. Quaternions are normalised here, so a
 * slightly non-unit input is harmless.
 * @param[in,out] s    the state (integrators), initialised by fsw_pd_init.
 * @param[in]     in   field [T], attitude and target quaternions, rate [rad/s],
 *                     orbit rate, rate reference (law 1), validity flags.
 * @param[out]    out  dipole [A m^2], S, error angle [rad], feed-forward and integral
 *                     torques [N m], saturation flag, faults.
 * @return FSW_OK; FSW_ERR_INPUT with zero dipole when B or the attitude is not valid
 *         or not finite (or a quaternion has zero norm), or with the command for a
 *         rest reference when rate_ref_rad_s is refused; FSW_ERR_CONFIG when not
 *         initialised; FSW_ERR_NULL (nothing written). */
fsw_status_t fsw_pd_step(fsw_pd_state_t *s, const fsw_pd_in_t *in, fsw_pd_out_t *out);
/** @brief Law 1 in fixed point (docs/fixed-point.md): what fsw_pd_step runs in the
 * -DFSW_FIXED build for law 1 without integrator, with the same statuses and faults
 * (the -DFSW_FIXED init refuses a law-1 config beyond the formats with FSW_ERR_CONFIG).
 * @param[in,out] s    the state, initialised by fsw_pd_init for law 1 without integrator.
 * @param[in]     in   as for fsw_pd_step.
 * @param[out]    out  as for fsw_pd_step.
 * @return as fsw_pd_step; FSW_ERR_CONFIG for any other state (another law, the integrator on,
 *         not initialised). */
fsw_status_t fsw_pd_step_fix(fsw_pd_state_t *s, const fsw_pd_in_t *in, fsw_pd_out_t *out);
/** @brief Control torque (body axes of the attitude q_att_orb) that keeps a body with
 * principal inertia J fixed in the orbital frame against gravity gradient (13)
 * and the gyroscopic torque of the frame's rotation:
 *   M = w0^2 (e2 x J e2 - 3 e3 x J e3),  e2, e3 = y_orb, z_orb in body axes.
 * Zero at the Lagrange attitudes (principal axes on the orbital axes).
 * @param[in] q_att_orb      attitude, unit (not checked), not NULL (not checked).
 * @param[in] omega0_rad_s   orbital rate [rad/s].
 * @param[in] inertia_kg_m2  principal inertia [kg m^2], not NULL (not checked).
 * @return M [N m], body axes. */
fsw_vec3_t fsw_pd_hold_torque(const fsw_quat_t *q_att_orb, fsw_real_t omega0_rad_s,
                              const fsw_vec3_t *inertia_kg_m2);

/* The PD law's keys (pd_*; its m_max, inertia and period are copied in by the cycle). */
extern const fsw_param_table_t fsw_pd_params;

#endif /* FSW_PD_H */
