/* Onboard density proxy (fsw_density.h). */
#include "fsw_density.h"
#include "fsw_constants.h"
#include "fsw_libm.h"
#include "fsw_math.h"

#define R_EARTH_M ((fsw_real_t)FSW_R_EARTH_M_VALUE)
#define FLATTENING ((fsw_real_t)FSW_EARTH_FLATTENING_VALUE)
#define DEG FSW_C(0.017453292519943295)
/* The proxy's exponent is held here: e^10 = 2.2e4, far beyond a density's
 * change along any orbit the position check accepts, and finite in float. */
#define EXPONENT_MAX FSW_C(10.0)

fsw_status_t fsw_density_config_default(fsw_density_config_t *c)
{
    if (c == 0) {
        return FSW_ERR_NULL;
    }
    c->enabled = 0u;
    c->scale_height_m = FSW_C(45.0e3);
    c->ref_alt_m = FSW_C(340.0e3);
    c->bulge_amp = FSW_C(0.3);
    c->bulge_lag_rad = FSW_C(30.0) * DEG;
    return FSW_OK;
}

fsw_status_t fsw_density_config_check(const fsw_density_config_t *c)
{
    if (c == 0) {
        return FSW_ERR_NULL;
    }
    if (c->enabled > 1u || !(c->scale_height_m >= FSW_C(5.0e3) && c->scale_height_m <= FSW_C(200.0e3))
        || !(c->ref_alt_m >= FSW_C(100.0e3) && c->ref_alt_m <= FSW_C(2000.0e3))
        || !(c->bulge_amp >= FSW_C(0.0) && c->bulge_amp <= FSW_C(0.9))
        || !(c->bulge_lag_rad >= -FSW_PI && c->bulge_lag_rad <= FSW_PI)) {
        return FSW_ERR_CONFIG;
    }
    return FSW_OK;
}

fsw_status_t fsw_density_sun_dir(fsw_real_t days_j2000, fsw_vec3_t *sun)
{
    /* Astronomical Almanac, low precision: mean longitude L, mean anomaly g,
     * ecliptic longitude lambda, obliquity eps (its drift of 0.013 deg per
     * century left out). The angles are not reduced: sinf and cosf reduce
     * them exactly, and at 2e4 days a float angle of ~350 rad is resolved
     * to 3e-5 rad. */
    fsw_real_t L, g, sg, cg, lam, sl, cl;
    const fsw_real_t eps = FSW_C(23.439) * DEG;
    if (sun == 0) {
        return FSW_ERR_NULL;
    }
    if (!(days_j2000 >= FSW_C(-20000.0) && days_j2000 <= FSW_C(20000.0))) {
        return FSW_ERR_INPUT;
    }
    L = (FSW_C(280.460) + FSW_C(0.9856474) * days_j2000) * DEG;
    g = (FSW_C(357.528) + FSW_C(0.9856003) * days_j2000) * DEG;
    sg = fsw_sin(g);
    cg = fsw_cos(g);
    lam = L + (FSW_C(1.915) * sg + FSW_C(0.040) * sg * cg) * DEG;   /* 0.020 sin 2g */
    sl = fsw_sin(lam);
    cl = fsw_cos(lam);
    *sun = fsw_vec3(cl, fsw_cos(eps) * sl, fsw_sin(eps) * sl);
    return FSW_OK;
}

fsw_status_t fsw_density_bulge_axis(const fsw_density_config_t *c, fsw_real_t days_j2000, fsw_vec3_t *axis)
{
    fsw_vec3_t s;
    fsw_status_t st;
    fsw_real_t cl, sl;
    if (c == 0 || axis == 0) {
        return FSW_ERR_NULL;
    }
    if (fsw_density_config_check(c) != FSW_OK) {
        return FSW_ERR_CONFIG;
    }
    st = fsw_density_sun_dir(days_j2000, &s);
    if (st != FSW_OK) {
        return st;
    }
    cl = fsw_cos(c->bulge_lag_rad);
    sl = fsw_sin(c->bulge_lag_rad);
    *axis = fsw_vec3(cl * s.v[0] - sl * s.v[1], sl * s.v[0] + cl * s.v[1], s.v[2]);
    return FSW_OK;
}

fsw_status_t fsw_density_factor(const fsw_density_config_t *c, const fsw_vec3_t *r_eci_m, const fsw_vec3_t *axis,
                                fsw_real_t *f)
{
    fsw_real_t rn, an, sphi, h, e;
    if (c == 0 || r_eci_m == 0 || axis == 0 || f == 0) {
        return FSW_ERR_NULL;
    }
    if (fsw_density_config_check(c) != FSW_OK) {
        return FSW_ERR_CONFIG;
    }
    if (!fsw_vec3_isfinite(r_eci_m) || !fsw_vec3_isfinite(axis)) {
        return FSW_ERR_INPUT;
    }
    rn = fsw_vec3_norm(r_eci_m);
    an = fsw_vec3_norm(axis);
    if (!(rn >= FSW_C(6.0e6) && rn <= FSW_C(5.0e7)) || !(an >= FSW_C(0.99) && an <= FSW_C(1.01))) {
        return FSW_ERR_INPUT;
    }
    /* Radius of the ellipsoid at the geocentric latitude, to first order in
     * the flattening (the second order is 10 m). */
    sphi = r_eci_m->v[2] / rn;
    h = rn - R_EARTH_M * (FSW_C(1.0) - FLATTENING * sphi * sphi);
    e = fsw_clamp(-(h - c->ref_alt_m) / c->scale_height_m, -EXPONENT_MAX, EXPONENT_MAX);
    *f = fsw_exp(e) * (FSW_C(1.0) + c->bulge_amp * fsw_vec3_dot(r_eci_m, axis) / rn);
    return FSW_OK;
}

static const fsw_param_t PARAMS[] = {
    FSW_PARAM_U8("rho_proxy", fsw_density_config_t, enabled, 0.0, 1.0),
    FSW_PARAM_R("rho_scale_height_m", fsw_density_config_t, scale_height_m, 5.0e3, 200.0e3),
    FSW_PARAM_R("rho_ref_alt_m", fsw_density_config_t, ref_alt_m, 100.0e3, 2000.0e3),
    FSW_PARAM_R("rho_bulge_amp", fsw_density_config_t, bulge_amp, 0.0, 0.9),
    FSW_PARAM_R("rho_bulge_lag_rad", fsw_density_config_t, bulge_lag_rad, -3.141592653589793, 3.141592653589793)
};

const fsw_param_table_t fsw_density_params = FSW_PARAM_TABLE(PARAMS);
