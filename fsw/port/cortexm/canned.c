#include "canned.h"
#include "fsw_constants.h"
#include "fsw_libm.h"
#include "fsw_math.h"

/* The image's canned test orbit: 340 km (Table 1) over the 6371 km mean radius, a test input
 * like the C test plant's (the flight nominal is R_E + 340 km, fsw_constants.h); mu_e = 7.812e6
 * km^3 kg s^-2 A^-1 = 7.812e15 m^3 T (14). */
#define R_ORBIT_M FSW_C(6711000.0)
#define MU_E_M3_T FSW_C(7.812e15)
#define INCL_RAD FSW_C(0.9006)
#define RATE0_RAD_S FSW_C(0.017453293)

void canned_sample(uint32_t k, canned_sample_t *s)
{
    const fsw_real_t t = (fsw_real_t)k * CANNED_DT_S;
    const fsw_real_t w0 = fsw_sqrt(FSW_MU_EARTH_M3_S2 / (R_ORBIT_M * R_ORBIT_M * R_ORBIT_M));
    const fsw_real_t u = FSW_C(0.3) + w0 * t; /* argument of latitude */
    const fsw_real_t ci = fsw_cos(INCL_RAD), si = fsw_sin(INCL_RAD);
    const fsw_real_t cu = fsw_cos(u), su = fsw_sin(u);
    const fsw_real_t vel = w0 * R_ORBIT_M;
    fsw_vec3_t rhat = fsw_vec3(cu, su * ci, su * si);
    fsw_vec3_t vhat = fsw_vec3(-su, cu * ci, cu * si);
    fsw_vec3_t x_o, y_o, z_o, k_dip = fsw_vec3(FSW_C(0.0), FSW_C(0.0), FSW_C(-1.0));
    fsw_mat3_t a_oe;
    fsw_real_t kr, b0;
    fsw_vec3_t axis;
    int i;

    s->t_s = t;
    s->t_ms = (fsw_time_ms_t)k * CANNED_DT_MS;
    s->r_eci_m = fsw_vec3_scale(&rhat, R_ORBIT_M);
    s->v_eci_m_s = fsw_vec3_scale(&vhat, vel);
    /* Orbital frame: z radial, y = r x v normal, x = y x z along-track. */
    z_o = rhat;
    y_o = fsw_vec3_cross(&rhat, &vhat);
    x_o = fsw_vec3_cross(&y_o, &z_o);
    for (i = 0; i < 3; ++i) {
        a_oe.m[0][i] = x_o.v[i];
        a_oe.m[1][i] = y_o.v[i];
        a_oe.m[2][i] = z_o.v[i];
    }
    s->q_orb_eci = fsw_dcm_to_quat(&a_oe);
    /* Axial dipole, pointing to geographic south: B = mu/r^3 (k - 3 (k.r^) r^)
     * (the EKF's onboard model is the inclined dipole; ~10 % apart is fine here). */
    kr = fsw_vec3_dot(&k_dip, &rhat);
    b0 = MU_E_M3_T / (R_ORBIT_M * R_ORBIT_M * R_ORBIT_M);
    for (i = 0; i < 3; ++i) {
        s->b_eci_T.v[i] = b0 * (k_dip.v[i] - FSW_C(3.0) * kr * rhat.v[i]);
    }
    s->b_orb_T = fsw_mat3_mul_vec(&a_oe, &s->b_eci_T);
    /* Tumble about a fixed axis at |Omega| = sqrt(3) deg/s. */
    axis = fsw_vec3(FSW_C(0.57735027), FSW_C(0.57735027), FSW_C(0.57735027));
    s->q_body_orb = fsw_quat_from_axis_angle(&axis, FSW_C(0.4) + RATE0_RAD_S * FSW_C(1.7320508) * t);
    s->rate_body_orb_rad_s = fsw_vec3(RATE0_RAD_S, RATE0_RAD_S, RATE0_RAD_S);
    s->b_body_T = fsw_quat_rotate(&s->q_body_orb, &s->b_orb_T);
    /* Satellite 2 ejected 10 s after satellite 1 at 0.5 m/s, with ~1.5 cm/s errors. */
    s->rel_pos_m = fsw_vec3(FSW_C(-5.1) + FSW_C(0.012) * t, FSW_C(0.15), FSW_C(-0.08));
    s->rel_vel_m_s = fsw_vec3(FSW_C(0.012), FSW_C(-0.015), FSW_C(0.009));
}

void canned_cycle_in(uint32_t k, fsw_cycle_in_t *in)
{
    canned_sample_t s;
    canned_sample(k, &s);
    in->t_ms = s.t_ms;
    in->mag_new = true;
    in->mag_body_T = s.b_body_T;
    in->gnss_new = true;
    in->r_eci_m = s.r_eci_m;
    in->v_eci_m_s = s.v_eci_m_s;
    in->rel_new = true;
    in->rel_pos_m = s.rel_pos_m;
    in->rel_vel_m_s = s.rel_vel_m_s;
    in->att_new = true;
    in->q_body_orb = s.q_body_orb;
    in->rate_body_orb_rad_s = s.rate_body_orb_rad_s;
}

#if FSW_HAVE_CODEC
uint32_t canned_frames(uint32_t k, uint8_t node_id, fsw_can_frame_t frames[CANNED_N_FRAMES])
{
    fsw_cycle_in_t in;
    fsw_can_mag_t mag;
    fsw_can_gnss_pos_t gp;
    fsw_can_gnss_vel_t gv;
    fsw_can_rel_pos_t rp;
    fsw_can_rel_vel_t rv;
    fsw_can_att_q_t aq;
    fsw_can_att_rate_t ar;
    fsw_can_tick_t tk;
    canned_cycle_in(k, &in);
    mag.b_x_T = in.mag_body_T.v[0];
    mag.b_y_T = in.mag_body_T.v[1];
    mag.b_z_T = in.mag_body_T.v[2];
    mag.status = 1u;
    mag.counter = (uint8_t)(k & 0xFFu);
    gp.r_x_m = in.r_eci_m.v[0];
    gp.r_y_m = in.r_eci_m.v[1];
    gp.r_z_m = in.r_eci_m.v[2];
    gv.v_x_m_s = in.v_eci_m_s.v[0];
    gv.v_y_m_s = in.v_eci_m_s.v[1];
    gv.v_z_m_s = in.v_eci_m_s.v[2];
    rp.rel_x_m = in.rel_pos_m.v[0];
    rp.rel_y_m = in.rel_pos_m.v[1];
    rp.rel_z_m = in.rel_pos_m.v[2];
    rv.rel_vx_m_s = in.rel_vel_m_s.v[0];
    rv.rel_vy_m_s = in.rel_vel_m_s.v[1];
    rv.rel_vz_m_s = in.rel_vel_m_s.v[2];
    aq.q_x = in.q_body_orb.x;
    aq.q_y = in.q_body_orb.y;
    aq.q_z = in.q_body_orb.z;
    aq.q_w = in.q_body_orb.w;
    ar.w_x_rad_s = in.rate_body_orb_rad_s.v[0];
    ar.w_y_rad_s = in.rate_body_orb_rad_s.v[1];
    ar.w_z_rad_s = in.rate_body_orb_rad_s.v[2];
    tk.counter = k & FSW_CAN_TICK_COUNTER_MAX;
    tk.t_ms = in.t_ms;
    (void)fsw_codec_pack_mag(&mag, node_id, &frames[0]);
    (void)fsw_codec_pack_gnss_pos(&gp, node_id, &frames[1]);
    (void)fsw_codec_pack_gnss_vel(&gv, node_id, &frames[2]);
    (void)fsw_codec_pack_rel_pos(&rp, node_id, &frames[3]);
    (void)fsw_codec_pack_rel_vel(&rv, node_id, &frames[4]);
    (void)fsw_codec_pack_att_q(&aq, node_id, &frames[5]);
    (void)fsw_codec_pack_att_rate(&ar, node_id, &frames[6]);
    (void)fsw_codec_pack_tick(&tk, FSW_CAN_NODE_BROADCAST, &frames[7]);
    return CANNED_N_FRAMES;
}

fsw_status_t canned_sink_send(void *ctx, const fsw_can_frame_t *frame)
{
    canned_sink_t *k = (canned_sink_t *)ctx;
    if (k == 0 || frame == 0) {
        return FSW_ERR_NULL;
    }
    if (k->n >= sizeof k->frames / sizeof k->frames[0]) {
        return FSW_ERR_NOT_READY;
    }
    k->frames[k->n++] = *frame;
    return FSW_OK;
}

fsw_status_t canned_sink_recv(void *ctx, fsw_can_frame_t *frame)
{
    (void)ctx;
    (void)frame;
    return FSW_ERR_NOT_READY;
}

void canned_sink_port(canned_sink_t *sink, fsw_can_port_t *port)
{
    sink->n = 0u;
    port->ctx = sink;
    port->send = canned_sink_send;
    port->recv = canned_sink_recv;
}
#endif
