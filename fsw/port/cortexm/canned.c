#include "canned.h"
#include "fsw_libm.h"
#include "fsw_math.h"

/* Paper Table 1 / (14): h = 340 km; mu_e = 7.812e6 km^3 kg s^-2 A^-1 = 7.812e15 m^3 T. */
#define R_ORBIT_M FSW_C(6711000.0)
#define MU_EARTH_M3_S2 FSW_C(3.986004418e14)
#define MU_E_M3_T FSW_C(7.812e15)
#define INCL_RAD FSW_C(0.9006)
#define RATE0_RAD_S FSW_C(0.017453293)

void canned_sample(uint32_t k, canned_sample_t *s)
{
    const fsw_real_t t = (fsw_real_t)k * CANNED_DT_S;
    const fsw_real_t w0 = fsw_sqrt(MU_EARTH_M3_S2 / (R_ORBIT_M * R_ORBIT_M * R_ORBIT_M));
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
    in->t_s = s.t_s;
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
