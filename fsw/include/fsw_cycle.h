/* One flight cycle: the composition of every module that the node runs once
 * per control period (lockstep tick, or wall-clock pacing). This header is the
 * seam between the flight library and everything that drives it: the Linux
 * node (fsw/app), the in-process harness port, and the bare-metal image.
 *
 * Inputs carry a *_new flag: true when a fresh sample arrived this cycle.
 * The cycle tracks the age of every input itself and declares it stale past
 * its limit (fault flag + fallback), so callers never pass ages. */
#ifndef FSW_CYCLE_H
#define FSW_CYCLE_H

#include "fsw_types.h"

typedef enum {
    FSW_MODE_SAFE = 0,        /* zero dipole: input fault with no usable fallback */
    FSW_MODE_DETUMBLE = 1,    /* B-dot */
    FSW_MODE_ACQUIRE = 2,     /* PD to the acquisition attitude */
    FSW_MODE_FORMATION = 3    /* PD to the guidance target attitude */
} fsw_mode_t;

typedef enum {
    FSW_ATT_SOURCE_TRUTH = 0, /* attitude + rate frames (as from a star tracker) */
    FSW_ATT_SOURCE_EKF = 1    /* magnetometer-only EKF */
} fsw_att_source_t;

typedef struct {
    fsw_real_t t_s;               /* mission time of this cycle (tick) */
    bool mag_new;
    fsw_vec3_t mag_body_T;        /* raw magnetometer reading, body frame */
    bool gnss_new;
    fsw_vec3_t r_eci_m;           /* own position, ECI */
    fsw_vec3_t v_eci_m_s;         /* own velocity, ECI */
    bool rel_new;
    fsw_vec3_t rel_pos_m;         /* satellite 2 minus satellite 1, orbital frame (x along-track, y normal, z radial) */
    fsw_vec3_t rel_vel_m_s;
    bool att_new;                 /* truth source only */
    fsw_quat_t q_body_orb;        /* A(q) = A_body_orb */
    fsw_vec3_t rate_body_orb_rad_s; /* Omega: body rate relative to the orbital frame, body axes */
} fsw_cycle_in_t;

typedef struct {
    fsw_vec3_t dipole_Am2;        /* command for the magnetorquers over the next period */
    uint8_t mode;                 /* fsw_mode_t */
    uint32_t faults;              /* FSW_FAULT_* bits raised this cycle */
    fsw_quat_t q_target_orb;      /* target attitude, A_target_orb */
    fsw_quat_t q_est_orb;         /* attitude in use, A_body_orb */
    fsw_vec3_t rate_est_rad_s;    /* Omega in use */
    fsw_real_t alpha_req_rad;     /* this satellite's required angle to the airflow */
    fsw_real_t alpha_est_rad;     /* angle to the airflow of the attitude in use */
    fsw_real_t c1_m;              /* drift constant from the last relative state */
    fsw_real_t u_req_m_s2;        /* required differential acceleration (before limit) */
    uint8_t ekf_status;           /* fsw_ekf status enum; 0 when not used */
    fsw_real_t ekf_sigma_att_rad; /* 1-sigma attitude uncertainty (max axis); 0 when not used */
} fsw_cycle_out_t;

#endif /* FSW_CYCLE_H */
