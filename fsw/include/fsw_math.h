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

/** @brief Whether all three components of a vector are finite.
 * @param[in] a  vector, caller-owned, not NULL (not checked).
 * @return true when no component is NaN or infinite. */
bool fsw_vec3_isfinite(const fsw_vec3_t *a);
/** @brief The vector (x, y, z).
 * @param[in] x  first component, any value (unit of the caller's quantity).
 * @param[in] y  second component.
 * @param[in] z  third component.
 * @return the vector, by value. */
fsw_vec3_t fsw_vec3(fsw_real_t x, fsw_real_t y, fsw_real_t z);
/** @brief Sum a + b.
 * @param[in] a  first vector, not NULL (not checked).
 * @param[in] b  second vector, same unit, not NULL (not checked); may be a.
 * @return a + b (NaN and infinities propagate). */
fsw_vec3_t fsw_vec3_add(const fsw_vec3_t *a, const fsw_vec3_t *b);
/** @brief Difference a - b.
 * @param[in] a  first vector, not NULL (not checked).
 * @param[in] b  vector subtracted, same unit, not NULL (not checked); may be a.
 * @return a - b. */
fsw_vec3_t fsw_vec3_sub(const fsw_vec3_t *a, const fsw_vec3_t *b);
/** @brief Product s a.
 * @param[in] a  vector, not NULL (not checked).
 * @param[in] s  scale factor, any value.
 * @return s a. */
fsw_vec3_t fsw_vec3_scale(const fsw_vec3_t *a, fsw_real_t s);
/** @brief Dot product a . b.
 * @param[in] a  first vector, not NULL (not checked).
 * @param[in] b  second vector, not NULL (not checked); may be a.
 * @return a . b, in the product of the two units. */
fsw_real_t fsw_vec3_dot(const fsw_vec3_t *a, const fsw_vec3_t *b);
/** @brief Cross product a x b (right-handed).
 * @param[in] a  first vector, not NULL (not checked).
 * @param[in] b  second vector, not NULL (not checked).
 * @return a x b. */
fsw_vec3_t fsw_vec3_cross(const fsw_vec3_t *a, const fsw_vec3_t *b);
/** @brief Euclidean norm |a|.
 * @param[in] a  vector, not NULL (not checked).
 * @return |a| (NaN or infinite when a component is). */
fsw_real_t fsw_vec3_norm(const fsw_vec3_t *a);
/** @brief Unit vector of a. If |a| < FSW_NORM_EPS or a is not finite, *out is
 * left as (0,0,0) and FSW_ERR_INPUT is returned.
 * @param[in]  a    vector, any unit.
 * @param[out] out  a / |a|, or (0,0,0) on FSW_ERR_INPUT; caller-owned, may be a.
 * @return FSW_OK; FSW_ERR_INPUT (zero output) for a norm below FSW_NORM_EPS or
 *         not finite; FSW_ERR_NULL when a or out is NULL (nothing written). */
fsw_status_t fsw_vec3_normalize(const fsw_vec3_t *a, fsw_vec3_t *out);

/** @brief The 3 x 3 identity matrix.
 * @return I. */
fsw_mat3_t fsw_mat3_identity(void);
/** @brief Matrix product a b.
 * @param[in] a  left factor, not NULL (not checked).
 * @param[in] b  right factor, not NULL (not checked); may be a.
 * @return a b. */
fsw_mat3_t fsw_mat3_mul(const fsw_mat3_t *a, const fsw_mat3_t *b);
/** @brief Transpose a^T.
 * @param[in] a  matrix, not NULL (not checked).
 * @return a^T. */
fsw_mat3_t fsw_mat3_transpose(const fsw_mat3_t *a);
/** @brief Matrix times vector, a v.
 * @param[in] a  matrix, not NULL (not checked).
 * @param[in] v  vector, not NULL (not checked).
 * @return a v. */
fsw_vec3_t fsw_mat3_mul_vec(const fsw_mat3_t *a, const fsw_vec3_t *v);
/** @brief a^T v without forming the transpose.
 * @param[in] a  matrix, not NULL (not checked).
 * @param[in] v  vector, not NULL (not checked).
 * @return a^T v. */
fsw_vec3_t fsw_mat3_tmul_vec(const fsw_mat3_t *a, const fsw_vec3_t *v);
/** @brief The paper's (9): W_y = [[0, y3, -y2], [-y3, 0, y1], [y2, -y1, 0]], so that
 * W_y v = v x y  (note: the transpose of the usual cross-product matrix).
 * @param[in] y  vector, not NULL (not checked).
 * @return W_y. */
fsw_mat3_t fsw_skew_paper(const fsw_vec3_t *y);
/** @brief The usual cross-product matrix [y x]: [y x] v = y x v  (= W_y^T).
 * @param[in] y  vector, not NULL (not checked).
 * @return [y x]. */
fsw_mat3_t fsw_skew(const fsw_vec3_t *y);

/** @brief The identity rotation (0, 0, 0, 1).
 * @return the identity quaternion. */
fsw_quat_t fsw_quat_identity(void);
/** @brief Whether all four components of a quaternion are finite.
 * @param[in] q  quaternion, not NULL (not checked).
 * @return true when no component is NaN or infinite. */
bool fsw_quat_isfinite(const fsw_quat_t *q);
/** @brief Euclidean norm of the four components.
 * @param[in] q  quaternion, not NULL (not checked).
 * @return |q|. */
fsw_real_t fsw_quat_norm(const fsw_quat_t *q);
/** @brief Unit quaternion with w >= 0. Zero or non-finite input -> identity and FSW_ERR_INPUT.
 * @param[in]  q    quaternion, any norm.
 * @param[out] out  q / |q| with its sign chosen so that w >= 0, or the identity on
 *                  FSW_ERR_INPUT; caller-owned, may be q.
 * @return FSW_OK; FSW_ERR_INPUT (identity) when |q| < FSW_NORM_EPS or not finite;
 *         FSW_ERR_NULL when q or out is NULL (nothing written). */
fsw_status_t fsw_quat_normalize(const fsw_quat_t *q, fsw_quat_t *out);
/** @brief Conjugate (-x, -y, -z, w): the inverse rotation of a unit quaternion.
 * @param[in] q  quaternion, not NULL (not checked).
 * @return the conjugate. */
fsw_quat_t fsw_quat_conj(const fsw_quat_t *q);
/** @brief Composition p (x) q, with A(p (x) q) = A(p) A(q).
 * @param[in] p  left factor, not NULL (not checked).
 * @param[in] q  right factor, not NULL (not checked).
 * @return p (x) q (not renormalised). */
fsw_quat_t fsw_quat_mul(const fsw_quat_t *p, const fsw_quat_t *q);
/** @brief Direction cosine matrix of a unit quaternion (A with v_a = A v_b).
 * @param[in] q  unit quaternion q_a_b, not NULL (not checked); not renormalised.
 * @return A_a_b. */
fsw_mat3_t fsw_quat_to_dcm(const fsw_quat_t *q);
/** @brief Quaternion of a rotation matrix (Shepperd's method, w >= 0).
 * @param[in] a  rotation matrix A_a_b, not NULL (not checked).
 * @return q_a_b, normalised (the identity if the result is not finite or zero). */
fsw_quat_t fsw_dcm_to_quat(const fsw_mat3_t *a);
/** @brief Rotation of v by q: A(q) v.
 * @param[in] q  unit quaternion q_a_b, not NULL (not checked).
 * @param[in] v  vector in frame b, not NULL (not checked).
 * @return the vector in frame a. */
fsw_vec3_t fsw_quat_rotate(const fsw_quat_t *q, const fsw_vec3_t *v);
/** @brief Quaternion for a rotation of angle_rad about the unit axis (frame rotation:
 * A = identity - sin(angle) [axis x] + (1 - cos(angle)) [axis x]^2).
 * @param[in] axis       rotation axis, unit length (not checked), not NULL (not checked).
 * @param[in] angle_rad  rotation angle [rad], any finite value.
 * @return (axis sin(angle/2), cos(angle/2)). */
fsw_quat_t fsw_quat_from_axis_angle(const fsw_vec3_t *axis, fsw_real_t angle_rad);
/** @brief Rotation angle in [0, pi] between two attitudes (of p^-1 (x) q).
 * @param[in] p  unit quaternion, not NULL (not checked).
 * @param[in] q  unit quaternion, not NULL (not checked).
 * @return 2 acos(|p . q|) [rad], with |p . q| clamped to [0, 1] (NaN maps to pi). */
fsw_real_t fsw_quat_angle_between(const fsw_quat_t *p, const fsw_quat_t *q);
/** @brief Kinematics (10): time derivative of q for relative rate omega (body frame).
 * @param[in] q            attitude quaternion, not NULL (not checked).
 * @param[in] omega_rad_s  angular rate in body axes [rad/s], not NULL (not checked).
 * @return dq/dt [1/s]. */
fsw_quat_t fsw_quat_derivative(const fsw_quat_t *q, const fsw_vec3_t *omega_rad_s);

/** @brief Clamp x to [lo, hi]; NaN maps to 0 (the safe command).
 * @param[in] x   value, any (NaN allowed).
 * @param[in] lo  lower bound, lo <= hi (not checked).
 * @param[in] hi  upper bound.
 * @return x within [lo, hi], or 0 for NaN. */
fsw_real_t fsw_clamp(fsw_real_t x, fsw_real_t lo, fsw_real_t hi);
/** @brief Each component clamped to [-limit, limit]. Returns true if any was clipped.
 * @param[in]  a      vector, not NULL (not checked).
 * @param[in]  limit  per-axis bound, >= 0 (not checked).
 * @param[out] out    clamped vector (NaN components become 0), not NULL (not checked); may be a.
 * @return true if any component changed (clipped or NaN). */
bool fsw_vec3_saturate_axis(const fsw_vec3_t *a, fsw_real_t limit, fsw_vec3_t *out);
/** @brief Uniform scaling so that max |component| <= limit, keeping direction.
 * Returns true if scaled.
 * @param[in]  a      vector, not NULL (not checked).
 * @param[in]  limit  largest component magnitude, > 0 (not checked).
 * @param[out] out    a, or a scaled by limit / max |a_i|; (0,0,0) when a is not
 *                    finite; not NULL (not checked), may be a.
 * @return true if scaled or zeroed (not finite), false if a was within the limit. */
bool fsw_vec3_saturate_dir(const fsw_vec3_t *a, fsw_real_t limit, fsw_vec3_t *out);

#endif /* FSW_MATH_H */
