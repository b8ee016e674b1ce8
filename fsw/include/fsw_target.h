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

/* A_target_orb for alpha: x_t = y_orb, z_t = cos(a) x_orb + sin(a) z_orb,
 * y_t = z_t x x_t. alpha is clamped to [0, pi/2]; NaN gives pi/2. */
fsw_quat_t fsw_target_quat(fsw_real_t alpha_rad);
/* alpha of any attitude: angle between body z and x_orb folded to [0, pi/2]
 * (the long axis is a line: both ends present the same area). Non-finite or
 * zero quaternion -> pi/2 and false. */
bool fsw_target_alpha_of_attitude(const fsw_quat_t *q_body_orb, fsw_real_t *alpha_rad);
/* Reduced-attitude target: drag depends only on alpha (angle of body z to
 * x_orb), so the rotation about the long axis and the azimuth of the long axis
 * about x_orb are free. *q_target_orb is the attitude closest to q_body_orb
 * whose long axis makes alpha (clamped to [0, pi/2]) with the flow line: the
 * body turned about zb x z_t by the smallest angle, z_t = +-cos(a) x_orb +
 * sin(a) p (p the unit part of zb across x_orb, same sign of the x component
 * as zb; z_orb when zb is along x_orb). The error angle is then |alpha_body -
 * alpha|. FSW_ERR_INPUT (and the guidance target of alpha) for a non-finite
 * or zero quaternion or a NaN alpha; FSW_ERR_NULL. */
fsw_status_t fsw_target_nearest(fsw_real_t alpha_rad, const fsw_quat_t *q_body_orb,
                                fsw_quat_t *q_target_orb);
/* The target the cycle flies for alpha: the canonical one, or with reduced
 * the nearest one to q_body_orb (its FSW_ERR_INPUT / FSW_ERR_NUMERIC with the
 * canonical fallback written); FSW_ERR_NULL. */
fsw_status_t fsw_target_select(fsw_real_t alpha_rad, bool reduced, const fsw_quat_t *q_body_orb,
                               fsw_quat_t *q_target_orb);

#endif /* FSW_TARGET_H */
