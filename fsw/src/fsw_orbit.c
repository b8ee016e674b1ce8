/* Orbital frame and two-body propagation; conventions in fsw_orbit.h. */
#include "fsw_orbit.h"
#include "fsw_math.h"
#include "fsw_libm.h"

/* cos(30 deg): |r.v| above this fraction of |r||v| means a flight-path angle
 * over 60 deg, which no orbit that stays in LEO has. */
#define ORBIT_MAX_RADIAL_FRACTION FSW_C(0.87)
#define ORBIT_SUBSTEP_MAX_S FSW_C(10.0)
#define ORBIT_DT_MAX_S FSW_C(600.0)

static bool orbit_state_valid(const fsw_vec3_t *r, const fsw_vec3_t *v)
{
    fsw_real_t rn, vn;
    if (!fsw_vec3_isfinite(r) || !fsw_vec3_isfinite(v)) {
        return false;
    }
    rn = fsw_vec3_norm(r);
    vn = fsw_vec3_norm(v);
    /* The comparisons are written so that a NaN norm fails them. */
    if (!(rn >= FSW_ORBIT_R_MIN_M && rn <= FSW_ORBIT_R_MAX_M)) {
        return false;
    }
    if (!(vn >= FSW_ORBIT_V_MIN_M_S && vn <= FSW_ORBIT_V_MAX_M_S)) {
        return false;
    }
    return fsw_fabs(fsw_vec3_dot(r, v)) < ORBIT_MAX_RADIAL_FRACTION * rn * vn;
}

fsw_status_t fsw_orbit_frame(const fsw_vec3_t *r_eci_m, const fsw_vec3_t *v_eci_m_s,
                             fsw_orbit_frame_t *out)
{
    fsw_vec3_t x, y, z, h;
    fsw_real_t rn, hn;
    int c;
    if (r_eci_m == 0 || v_eci_m_s == 0 || out == 0) {
        return FSW_ERR_NULL;
    }
    if (!orbit_state_valid(r_eci_m, v_eci_m_s)) {
        return FSW_ERR_INPUT;
    }
    rn = fsw_vec3_norm(r_eci_m);
    h = fsw_vec3_cross(r_eci_m, v_eci_m_s);
    hn = fsw_vec3_norm(&h);
    z = fsw_vec3_scale(r_eci_m, FSW_C(1.0) / rn);
    y = fsw_vec3_scale(&h, FSW_C(1.0) / hn);
    x = fsw_vec3_cross(&y, &z);
    for (c = 0; c < 3; ++c) {
        out->A_orb_eci.m[0][c] = x.v[c];
        out->A_orb_eci.m[1][c] = y.v[c];
        out->A_orb_eci.m[2][c] = z.v[c];
    }
    out->r_eci_m = *r_eci_m;
    out->r_m = rn;
    out->speed_m_s = fsw_vec3_norm(v_eci_m_s);
    /* |r x v| / r^2 = (hn / rn) / rn keeps every intermediate near 1e3..1e10. */
    out->omega0_rad_s = (hn / rn) / rn;
    /* mu / r^3 formed in km (r^3 ~ 3e11 km^3) to stay far from float limits. */
    {
        const fsw_real_t r_km = rn * FSW_C(1e-3);
        out->n2_rad2_s2 = (FSW_MU_EARTH_M3_S2 * FSW_C(1e-9)) / (r_km * r_km * r_km);
    }
    return FSW_OK;
}

static void orbit_accel(const fsw_vec3_t *r, fsw_vec3_t *a)
{
    const fsw_real_t r_km = fsw_vec3_norm(r) * FSW_C(1e-3);
    /* -mu r / |r|^3 with mu in km^3/s^2 and r in km, scaled back to m/s^2. */
    const fsw_real_t k = -(FSW_MU_EARTH_M3_S2 * FSW_C(1e-9)) / (r_km * r_km * r_km);
    *a = fsw_vec3_scale(r, k);
}

fsw_status_t fsw_orbit_propagate(fsw_vec3_t *r_eci_m, fsw_vec3_t *v_eci_m_s, fsw_real_t dt_s)
{
    fsw_vec3_t r, v;
    fsw_real_t left;
    int i;
    if (r_eci_m == 0 || v_eci_m_s == 0) {
        return FSW_ERR_NULL;
    }
    if (!(dt_s >= FSW_C(0.0) && dt_s <= ORBIT_DT_MAX_S) || !orbit_state_valid(r_eci_m, v_eci_m_s)) {
        return FSW_ERR_INPUT;
    }
    r = *r_eci_m;
    v = *v_eci_m_s;
    left = dt_s;
    /* At most 60 sub-steps (600 s / 10 s): a fixed bound, no open loop. */
    for (i = 0; i < 64 && left > FSW_C(0.0); ++i) {
        const fsw_real_t h = (left > ORBIT_SUBSTEP_MAX_S) ? ORBIT_SUBSTEP_MAX_S : left;
        const fsw_real_t h2 = FSW_C(0.5) * h;
        fsw_vec3_t k1r, k1v, k2r, k2v, k3r, k3v, k4r, k4v, tmp, step;
        int c;
        k1r = v;
        orbit_accel(&r, &k1v);
        for (c = 0; c < 3; ++c) {
            tmp.v[c] = r.v[c] + h2 * k1r.v[c];
        }
        k2r = fsw_vec3_scale(&k1v, h2);
        k2r = fsw_vec3_add(&v, &k2r);
        orbit_accel(&tmp, &k2v);
        for (c = 0; c < 3; ++c) {
            tmp.v[c] = r.v[c] + h2 * k2r.v[c];
        }
        k3r = fsw_vec3_scale(&k2v, h2);
        k3r = fsw_vec3_add(&v, &k3r);
        orbit_accel(&tmp, &k3v);
        for (c = 0; c < 3; ++c) {
            tmp.v[c] = r.v[c] + h * k3r.v[c];
        }
        k4r = fsw_vec3_scale(&k3v, h);
        k4r = fsw_vec3_add(&v, &k4r);
        orbit_accel(&tmp, &k4v);
        for (c = 0; c < 3; ++c) {
            /* The increment is summed before it touches r so that the
             * 6.7e6 m magnitude of r rounds once per sub-step, not four times. */
            step.v[c] = (h / FSW_C(6.0)) * (k1r.v[c] + FSW_C(2.0) * (k2r.v[c] + k3r.v[c]) + k4r.v[c]);
            r.v[c] += step.v[c];
            v.v[c] += (h / FSW_C(6.0)) * (k1v.v[c] + FSW_C(2.0) * (k2v.v[c] + k3v.v[c]) + k4v.v[c]);
        }
        left -= h;
    }
    if (!orbit_state_valid(&r, &v)) {
        return FSW_ERR_NUMERIC;
    }
    *r_eci_m = r;
    *v_eci_m_s = v;
    return FSW_OK;
}
