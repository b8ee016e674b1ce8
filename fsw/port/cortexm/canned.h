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
#define CANNED_DT_MS 1000u           /* CANNED_DT_S in integer mission time */
#define CANNED_M_MAX_AM2 FSW_C(0.3)

typedef struct {
    fsw_real_t t_s;
    fsw_time_ms_t t_ms;            /* the same instant, integer mission time */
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

#if FSW_HAVE_CODEC
#include "fsw_codec.h"
#define CANNED_N_FRAMES 8u
/* The frames the harness sends node_id for tick k (canned_cycle_in(k)): MAG
 * (counter k mod 256), GNSS position and velocity, relative position and
 * velocity, attitude quaternion and rate, then the broadcast TICK. Returns
 * the number written (CANNED_N_FRAMES). */
uint32_t canned_frames(uint32_t k, uint8_t node_id, fsw_can_frame_t frames[CANNED_N_FRAMES]);

#include "fsw_can_port.h"
/* A CAN port (fsw_can_port.h) that keeps what is sent (up to 16 frames, then
 * FSW_ERR_NOT_READY, like a full transmit queue) and never receives. The
 * static stack analysis knows these two as the node's indirect-call targets. */
typedef struct {
    fsw_can_frame_t frames[16];
    uint32_t n;
} canned_sink_t;
fsw_status_t canned_sink_send(void *ctx, const fsw_can_frame_t *frame);
fsw_status_t canned_sink_recv(void *ctx, fsw_can_frame_t *frame);
/* port.ctx = sink, emptied. */
void canned_sink_port(canned_sink_t *sink, fsw_can_port_t *port);
#endif

#endif /* CANNED_H */
