/* Target geometry: which attitude flies a drag angle alpha (the angle between
 * the airflow, +x_orb, and the long body axis z, in [0, pi/2]).
 *
 * Drag depends only on alpha, so every attitude whose long axis makes alpha
 * with the flow is a target. The guidance's canonical member (fsw_target_quat)
 * puts the max-inertia axis on the orbit normal; the reduced target
 * (fsw_target_nearest) is the member closest to the attitude in use, which a
 * law that servoes alpha only (fsw_pd law 1, or pd reduced) flies. The cycle
 * picks one with fsw_target_select. */
#ifndef FSW_TARGET_H
#define FSW_TARGET_H

#include "fsw_types.h"

/** @brief A_target_orb for alpha: x_t = y_orb, z_t = cos(a) x_orb + sin(a) z_orb,
 * y_t = z_t x x_t. alpha is clamped to [0, pi/2]; NaN gives pi/2.
 * @param[in] alpha_rad  drag angle [rad], valid in [0, pi/2] (clamped; NaN -> pi/2).
 * @return q_target_orb, unit. */
fsw_quat_t fsw_target_quat(fsw_real_t alpha_rad);
/** @brief alpha of any attitude: angle between body z and x_orb folded to [0, pi/2]
 * (the long axis is a line: both ends present the same area). Non-finite or
 * zero quaternion -> pi/2 and false.
 * @param[in]  q_body_orb  attitude, any norm (normalised here); NULL gives false.
 * @param[out] alpha_rad   alpha [rad] in [0, pi/2], pi/2 on false; caller-owned
 *                         (NULL: nothing written, false).
 * @return true when q_body_orb was usable, false otherwise. */
bool fsw_target_alpha_of_attitude(const fsw_quat_t *q_body_orb, fsw_real_t *alpha_rad);
/** @brief Reduced-attitude target: drag depends only on alpha (angle of body z to
 * x_orb), so the rotation about the long axis and the azimuth of the long axis
 * about x_orb are free. *q_target_orb is the attitude closest to q_body_orb
 * whose long axis makes alpha (clamped to [0, pi/2]) with the flow line: the
 * body turned about zb x z_t by the smallest angle, z_t = +-cos(a) x_orb +
 * sin(a) p (p the unit part of zb across x_orb, same sign of the x component
 * as zb; z_orb when zb is along x_orb). The error angle is then |alpha_body -
 * alpha|.
 * @param[in]  alpha_rad     drag angle [rad], valid in [0, pi/2] (clamped), not NaN.
 * @param[in]  q_body_orb    attitude in use, any non-zero finite norm.
 * @param[out] q_target_orb  the nearest target, or fsw_target_quat(alpha_rad) on
 *                           FSW_ERR_INPUT / FSW_ERR_NUMERIC; caller-owned.
 * @return FSW_OK; FSW_ERR_INPUT (the guidance target of alpha) for a non-finite
 *         or zero quaternion or a NaN alpha; FSW_ERR_NUMERIC (same fallback) when
 *         the construction degenerates; FSW_ERR_NULL when a pointer is NULL. */
fsw_status_t fsw_target_nearest(fsw_real_t alpha_rad, const fsw_quat_t *q_body_orb,
                                fsw_quat_t *q_target_orb);
/** @brief The target the cycle flies for alpha: the canonical one, or with reduced
 * the nearest one to q_body_orb (its FSW_ERR_INPUT / FSW_ERR_NUMERIC with the
 * canonical fallback written); FSW_ERR_NULL.
 * @param[in]  alpha_rad     drag angle [rad], valid in [0, pi/2] (clamped).
 * @param[in]  reduced       false: fsw_target_quat; true: fsw_target_nearest.
 * @param[in]  q_body_orb    attitude in use (read only when reduced), not NULL.
 * @param[out] q_target_orb  the target; caller-owned.
 * @return FSW_OK; with reduced, fsw_target_nearest's FSW_ERR_INPUT or
 *         FSW_ERR_NUMERIC (canonical target written); FSW_ERR_NULL when a pointer is NULL. */
fsw_status_t fsw_target_select(fsw_real_t alpha_rad, bool reduced, const fsw_quat_t *q_body_orb,
                               fsw_quat_t *q_target_orb);

#endif /* FSW_TARGET_H */
