/* Orbital frame of a satellite from its ECI position and velocity (as from a
 * GNSS receiver), and a short two-body propagation between fixes.
 *
 * Frame (interfaces.md): z = r/|r| (radial out), y = (r x v)/|r x v| (orbit
 * normal), x = y x z (along-track, with the velocity). The frame turns at
 * +omega0 about its own +y axis (the paper's omega_orb = (0, omega0, 0)). */
#ifndef FSW_ORBIT_H
#define FSW_ORBIT_H

#include "fsw_types.h"
#include "fsw_constants.h"

/* Plausibility limits for a GNSS state. Outside them the fix is rejected:
 * below 6000 km is inside the Earth, above 1e8 m is no longer a LEO mission;
 * a speed over 12 km/s is above escape speed at LEO altitude. */
#define FSW_ORBIT_R_MIN_M   FSW_C(6.0e6)
#define FSW_ORBIT_R_MAX_M   FSW_C(1.0e8)
#define FSW_ORBIT_V_MIN_M_S FSW_C(1.0e2)
#define FSW_ORBIT_V_MAX_M_S FSW_C(1.2e4)

typedef struct {
    fsw_vec3_t r_eci_m;         /* the position the frame was built from */
    fsw_mat3_t A_orb_eci;       /* v_orb = A_orb_eci v_eci; rows are x, y, z of the orbital frame in ECI */
    fsw_real_t r_m;             /* |r| */
    fsw_real_t speed_m_s;       /* |v|: the airflow speed V (rotating atmosphere neglected, as in the paper) */
    fsw_real_t omega0_rad_s;    /* |r x v| / r^2: the rate the frame turns about +y right now */
    fsw_real_t n2_rad2_s2;      /* mu / r^3: the gravity-gradient coefficient of (13) (= omega0^2 on a circle) */
} fsw_orbit_frame_t;

/** @brief Builds the frame. r and v must be finite, |r| in [FSW_ORBIT_R_MIN_M,
 * FSW_ORBIT_R_MAX_M], |v| in [FSW_ORBIT_V_MIN_M_S, FSW_ORBIT_V_MAX_M_S], and
 * the flight-path angle below 60 deg (|r.v| < 0.87 |r||v|), otherwise the
 * orbit normal is ill defined or the fix is not an orbit: FSW_ERR_INPUT and
 * *out is left unchanged, so the caller keeps its last valid frame.
 * @param[in]  r_eci_m    ECI position [m], in the range above.
 * @param[in]  v_eci_m_s  ECI velocity [m/s], in the range above.
 * @param[out] out        the frame, its rates and the position it was built from;
 *                        caller-owned, written only on FSW_OK.
 * @return FSW_OK; FSW_ERR_INPUT (out unchanged) for a state outside the limits;
 *         FSW_ERR_NULL when a pointer is NULL. */
fsw_status_t fsw_orbit_frame(const fsw_vec3_t *r_eci_m, const fsw_vec3_t *v_eci_m_s,
                             fsw_orbit_frame_t *out);

/** @brief Two-body propagation of (r, v) over dt_s in place, with RK4 sub-steps of at
 * most 10 s: between GNSS fixes the cycle carries its own orbit forward
 * (position error of a few metres per minute against the unperturbed orbit
 * in float, far below what the field model or the frame need). dt_s in
 * [0, 600]; invalid inputs -> FSW_ERR_INPUT and r, v unchanged.
 * @param[in,out] r_eci_m    ECI position [m], within the fsw_orbit_frame limits;
 *                           replaced by the propagated one on FSW_OK.
 * @param[in,out] v_eci_m_s  ECI velocity [m/s], within the same limits; replaced on FSW_OK.
 * @param[in]     dt_s       time to propagate [s], in [0, 600].
 * @return FSW_OK; FSW_ERR_INPUT (nothing written) for dt_s outside [0, 600] or a
 *         state outside the limits; FSW_ERR_NUMERIC (nothing written) when the
 *         propagated state leaves them; FSW_ERR_NULL when a pointer is NULL. */
fsw_status_t fsw_orbit_propagate(fsw_vec3_t *r_eci_m, fsw_vec3_t *v_eci_m_s, fsw_real_t dt_s);

#endif /* FSW_ORBIT_H */
