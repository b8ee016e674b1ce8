/* vec3, mat3, quaternion (scalar last), DCM, skew matrix (9), saturation.
 * Pure functions on caller-owned values; no state. Conventions:
 *  - q_a_b rotates frame-b coordinates into frame-a coordinates via
 *    fsw_quat_to_dcm(q_a_b) = A_a_b (v_a = A_a_b v_b).  The paper's A is
 *    A_body_orb: v_body = A v_orb.
 *  - The quaternion is (x, y, z, w) with the vector part first (paper (10)).
 *  - fsw_quat_mul(p, q) composes: A(p (x) q) = A(p) A(q).
 */
#ifndef FSW_MATH_H
#define FSW_MATH_H

#include "fsw_types.h"

/* Smallest norm accepted by the guarded normalisations. */
#define FSW_NORM_EPS FSW_C(1e-12)

bool fsw_vec3_isfinite(const fsw_vec3_t *a);
fsw_vec3_t fsw_vec3(fsw_real_t x, fsw_real_t y, fsw_real_t z);
fsw_vec3_t fsw_vec3_add(const fsw_vec3_t *a, const fsw_vec3_t *b);
fsw_vec3_t fsw_vec3_sub(const fsw_vec3_t *a, const fsw_vec3_t *b);
fsw_vec3_t fsw_vec3_scale(const fsw_vec3_t *a, fsw_real_t s);
fsw_real_t fsw_vec3_dot(const fsw_vec3_t *a, const fsw_vec3_t *b);
fsw_vec3_t fsw_vec3_cross(const fsw_vec3_t *a, const fsw_vec3_t *b);
fsw_real_t fsw_vec3_norm(const fsw_vec3_t *a);
/* Unit vector of a. If |a| < FSW_NORM_EPS or a is not finite, *out is left
 * as (0,0,0) and FSW_ERR_INPUT is returned. */
fsw_status_t fsw_vec3_normalize(const fsw_vec3_t *a, fsw_vec3_t *out);

fsw_mat3_t fsw_mat3_identity(void);
fsw_mat3_t fsw_mat3_mul(const fsw_mat3_t *a, const fsw_mat3_t *b);
fsw_mat3_t fsw_mat3_transpose(const fsw_mat3_t *a);
fsw_vec3_t fsw_mat3_mul_vec(const fsw_mat3_t *a, const fsw_vec3_t *v);
/* a^T v without forming the transpose. */
fsw_vec3_t fsw_mat3_tmul_vec(const fsw_mat3_t *a, const fsw_vec3_t *v);
/* The paper's (9): W_y = [[0, y3, -y2], [-y3, 0, y1], [y2, -y1, 0]], so that
 * W_y v = v x y  (note: the transpose of the usual cross-product matrix). */
fsw_mat3_t fsw_skew_paper(const fsw_vec3_t *y);
/* The usual cross-product matrix [y x]: [y x] v = y x v  (= W_y^T). */
fsw_mat3_t fsw_skew(const fsw_vec3_t *y);

fsw_quat_t fsw_quat_identity(void);
bool fsw_quat_isfinite(const fsw_quat_t *q);
fsw_real_t fsw_quat_norm(const fsw_quat_t *q);
/* Unit quaternion with w >= 0. Zero or non-finite input -> identity and FSW_ERR_INPUT. */
fsw_status_t fsw_quat_normalize(const fsw_quat_t *q, fsw_quat_t *out);
fsw_quat_t fsw_quat_conj(const fsw_quat_t *q);
fsw_quat_t fsw_quat_mul(const fsw_quat_t *p, const fsw_quat_t *q);
/* Direction cosine matrix of a unit quaternion (A with v_a = A v_b). */
fsw_mat3_t fsw_quat_to_dcm(const fsw_quat_t *q);
/* Quaternion of a rotation matrix (Shepperd's method, w >= 0). */
fsw_quat_t fsw_dcm_to_quat(const fsw_mat3_t *a);
/* Rotation of v by q: A(q) v. */
fsw_vec3_t fsw_quat_rotate(const fsw_quat_t *q, const fsw_vec3_t *v);
/* Quaternion for a rotation of angle_rad about the unit axis (frame rotation:
 * A = identity - sin(angle) [axis x] + (1 - cos(angle)) [axis x]^2). */
fsw_quat_t fsw_quat_from_axis_angle(const fsw_vec3_t *axis, fsw_real_t angle_rad);
/* Rotation angle in [0, pi] between two attitudes (of p^-1 (x) q). */
fsw_real_t fsw_quat_angle_between(const fsw_quat_t *p, const fsw_quat_t *q);
/* Kinematics (10): time derivative of q for relative rate omega (body frame). */
fsw_quat_t fsw_quat_derivative(const fsw_quat_t *q, const fsw_vec3_t *omega_rad_s);

/* Clamp x to [lo, hi]; NaN maps to 0 (the safe command). */
fsw_real_t fsw_clamp(fsw_real_t x, fsw_real_t lo, fsw_real_t hi);
/* Each component clamped to [-limit, limit]. Returns true if any was clipped. */
bool fsw_vec3_saturate_axis(const fsw_vec3_t *a, fsw_real_t limit, fsw_vec3_t *out);
/* Uniform scaling so that max |component| <= limit, keeping direction.
 * Returns true if scaled. */
bool fsw_vec3_saturate_dir(const fsw_vec3_t *a, fsw_real_t limit, fsw_vec3_t *out);

#endif /* FSW_MATH_H */
