/* Canned, physically consistent inputs for the bare-metal image and the
 * benchmarks: the paper's orbit (340 km circular; 51.6 deg inclination as for
 * an ISS deployment), an axial dipole field (paper's mu_e), a slowly tumbling
 * body at the paper's initial rate of 1 deg/s per axis, and a relative state
 * shortly after the second ejection. Computed on the target with fsw_math,
 * always outside the counted windows. */
#ifndef CANNED_H
#define CANNED_H

#include "fsw_types.h"
#include "fsw_cycle.h"

#define CANNED_DT_S FSW_C(1.0)
#define CANNED_M_MAX_AM2 FSW_C(0.3)

typedef struct {
    fsw_real_t t_s;
    fsw_vec3_t r_eci_m, v_eci_m_s;
    fsw_quat_t q_orb_eci;          /* A_orb_eci */
    fsw_quat_t q_body_orb;         /* A_body_orb (truth) */
    fsw_vec3_t rate_body_orb_rad_s;
    fsw_vec3_t b_eci_T, b_orb_T, b_body_T;
    fsw_vec3_t rel_pos_m, rel_vel_m_s;
} canned_sample_t;

/* The truth at t_s = k * CANNED_DT_S. */
void canned_sample(uint32_t k, canned_sample_t *s);
/* Nominal cycle input at step k: every sensor new, truth attitude included. */
void canned_cycle_in(uint32_t k, fsw_cycle_in_t *in);

#endif /* CANNED_H */
