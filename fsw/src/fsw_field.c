/* Inclined-dipole field model; formulas and conventions in fsw_field.h. */
#include "fsw_field.h"
#include "fsw_igrf_table.h"
#include "fsw_math.h"
#include "fsw_libm.h"

#define FIELD_T_MAX_S FSW_C(1.0e8)
#define FIELD_TWO_PI (FSW_C(2.0) * FSW_PI)
/* FSW_C pastes its argument: one level more lets the rate macro expand first. */
#define FIELD_REAL(x) FSW_C(x)
#define EARTH_RATE_RAD_S FIELD_REAL(FSW_FIELD_EARTH_RATE_RAD_S_VALUE)

/* Earth rotation per ms in 2^-64 revolutions, folded by the compiler from the
 * one rate constant (a static initializer is a constant expression: no double
 * arithmetic reaches the target). 214088511773.4 -> 214088511773 units,
 * rounded by 0.4: 4.3e-8 rad after 10 years, below float resolution. */
static const uint64_t k_earth_q64_per_ms =
    (uint64_t)(FSW_FIELD_EARTH_RATE_RAD_S_VALUE / (2.0 * 3.14159265358979323846 * 1000.0)
               * 18446744073709551616.0 + 0.5);

fsw_status_t fsw_field_config_default(fsw_field_config_t *cfg)
{
    if (cfg == 0) {
        return FSW_ERR_NULL;
    }
    cfg->g10_nT = (fsw_real_t)FSW_FIELD_G10_NT_VALUE;
    cfg->g11_nT = (fsw_real_t)FSW_FIELD_G11_NT_VALUE;
    cfg->h11_nT = (fsw_real_t)FSW_FIELD_H11_NT_VALUE;
    cfg->r_ref_m = (fsw_real_t)FSW_IGRF_R_REF_M_VALUE;
    cfg->earth_rot_angle0_rad = FSW_C(0.0);
    return FSW_OK;
}

fsw_status_t fsw_field_config_check(const fsw_field_config_t *cfg)
{
    fsw_real_t m2;
    if (cfg == 0) {
        return FSW_ERR_NULL;
    }
    if (!fsw_isfinite(cfg->g10_nT) || !fsw_isfinite(cfg->g11_nT) || !fsw_isfinite(cfg->h11_nT) ||
        !fsw_isfinite(cfg->r_ref_m) || !fsw_isfinite(cfg->earth_rot_angle0_rad)) {
        return FSW_ERR_CONFIG;
    }
    m2 = cfg->g10_nT * cfg->g10_nT + cfg->g11_nT * cfg->g11_nT + cfg->h11_nT * cfg->h11_nT;
    if (!(m2 >= FSW_C(1.0e6) && m2 <= FSW_C(1.0e10))) {
        return FSW_ERR_CONFIG;
    }
    if (!(cfg->r_ref_m >= FSW_C(6.0e6) && cfg->r_ref_m <= FSW_C(7.0e6))) {
        return FSW_ERR_CONFIG;
    }
    if (!(fsw_fabs(cfg->earth_rot_angle0_rad) <= FSW_C(1.0e3))) {
        return FSW_ERR_CONFIG;
    }
    return FSW_OK;
}

/* theta to [-pi, pi] before sin/cos: float sin/cos of a few thousand radians
 * are accurate only to the argument's own rounding, and reducing first keeps
 * both builds' libm on their well-tested range. |theta| <= 2e4 rad. */
static fsw_real_t reduce_angle(fsw_real_t theta)
{
    const int32_t k = (int32_t)(theta / FIELD_TWO_PI + ((theta >= FSW_C(0.0)) ? FSW_C(0.5) : -FSW_C(0.5)));
    return theta - (fsw_real_t)k * FIELD_TWO_PI;
}

/* The fixed-point turns of the Earth at t_ms, in [-pi, pi). */
static fsw_real_t earth_turn_rad(fsw_time_ms_t t_ms)
{
    /* Unsigned wrap of the product is exactly the whole turns dropped. */
    const uint64_t turn_q64 = t_ms * k_earth_q64_per_ms;
    /* Top 32 bits: the fraction of a turn, as a signed value in [-1/2, 1/2);
     * the low 32 add what a double can still hold (nothing in float). */
    const uint32_t hi = (uint32_t)(turn_q64 >> 32);
    const uint32_t lo = (uint32_t)(turn_q64 & 0xFFFFFFFFu);
    const int32_t turn_q32 = (hi >= 0x80000000u) ? -(int32_t)(0xFFFFFFFFu - hi) - 1 : (int32_t)hi;
    const fsw_real_t turn = (fsw_real_t)turn_q32 + (fsw_real_t)lo * (FSW_C(1.0) / FSW_C(4294967296.0));
    return turn * (FIELD_TWO_PI / FSW_C(4294967296.0));
}

fsw_real_t fsw_field_earth_angle_of(fsw_real_t earth_rot_angle0_rad, fsw_time_ms_t t_ms)
{
    /* Both terms are in [-pi, pi]: one turn more or less brings the sum back. */
    fsw_real_t theta = reduce_angle(earth_rot_angle0_rad) + earth_turn_rad(t_ms);
    if (theta > FSW_PI) {
        theta -= FIELD_TWO_PI;
    } else if (theta < -FSW_PI) {
        theta += FIELD_TWO_PI;
    }
    return theta;
}

fsw_real_t fsw_field_earth_angle(const fsw_field_config_t *cfg, fsw_time_ms_t t_ms)
{
    if (cfg == 0) {
        return earth_turn_rad(t_ms);
    }
    return fsw_field_earth_angle_of(cfg->earth_rot_angle0_rad, t_ms);
}

/* The dipole at an Earth rotation angle theta in [-pi, pi]; r checked here. */
static fsw_status_t field_at_angle(const fsw_field_config_t *cfg, const fsw_vec3_t *r_eci_m, fsw_real_t theta,
                                   fsw_vec3_t *b_eci_T)
{
    fsw_real_t rn, c, s, rho, f, mu_dot;
    fsw_vec3_t m, u;
    int i;
    rn = fsw_vec3_norm(r_eci_m);
    if (!(rn >= FSW_ORBIT_R_MIN_M && rn <= FSW_ORBIT_R_MAX_M)) {
        return FSW_ERR_INPUT;
    }
    c = fsw_cos(theta);
    s = fsw_sin(theta);
    /* Earth-fixed dipole (g11, h11, g10) rotated into ECI by Rz(theta). */
    m = fsw_vec3(c * cfg->g11_nT - s * cfg->h11_nT, s * cfg->g11_nT + c * cfg->h11_nT, cfg->g10_nT);
    /* Distances in reference radii (rho ~ 1.05): r^5 in metres would be
     * 1e34, close to the float limit, while (R/r)^3 is of order one. */
    u = fsw_vec3_scale(r_eci_m, FSW_C(1.0) / rn);
    rho = rn / cfg->r_ref_m;
    f = FSW_C(1.0e-9) / (rho * rho * rho);
    mu_dot = FSW_C(3.0) * fsw_vec3_dot(&m, &u);
    for (i = 0; i < 3; ++i) {
        b_eci_T->v[i] = f * (mu_dot * u.v[i] - m.v[i]);
    }
    return FSW_OK;
}

/* The checks both ECI entry points share: pointers, config, a finite
 * position (time_ok: the caller's own time check). *b_eci_T is zero unless
 * FSW_ERR_NULL. */
static fsw_status_t eci_checks(const fsw_field_config_t *cfg, const fsw_vec3_t *r_eci_m, bool time_ok,
                               fsw_vec3_t *b_eci_T)
{
    if (cfg == 0 || r_eci_m == 0 || b_eci_T == 0) {
        return FSW_ERR_NULL;
    }
    *b_eci_T = fsw_vec3(FSW_C(0.0), FSW_C(0.0), FSW_C(0.0));
    if (fsw_field_config_check(cfg) != FSW_OK) {
        return FSW_ERR_CONFIG;
    }
    return (fsw_vec3_isfinite(r_eci_m) && time_ok) ? FSW_OK : FSW_ERR_INPUT;
}

/* field_at_angle with the zero field on failure. */
static fsw_status_t field_at_angle_or_zero(const fsw_field_config_t *cfg, const fsw_vec3_t *r_eci_m,
                                           fsw_real_t theta, fsw_vec3_t *b_eci_T)
{
    const fsw_status_t st = field_at_angle(cfg, r_eci_m, theta, b_eci_T);
    if (st != FSW_OK) {
        *b_eci_T = fsw_vec3(FSW_C(0.0), FSW_C(0.0), FSW_C(0.0));
    }
    return st;
}

fsw_status_t fsw_field_eci_at(const fsw_field_config_t *cfg, const fsw_vec3_t *r_eci_m, fsw_time_ms_t t_ms,
                              fsw_vec3_t *b_eci_T)
{
    const fsw_status_t st = eci_checks(cfg, r_eci_m, true, b_eci_T);
    if (st != FSW_OK) {
        return st;
    }
    return field_at_angle_or_zero(cfg, r_eci_m, fsw_field_earth_angle(cfg, t_ms), b_eci_T);
}

fsw_status_t fsw_field_eci(const fsw_field_config_t *cfg, const fsw_vec3_t *r_eci_m, fsw_real_t t_s,
                           fsw_vec3_t *b_eci_T)
{
    const fsw_status_t st = eci_checks(cfg, r_eci_m, fsw_fabs(t_s) <= FIELD_T_MAX_S, b_eci_T);
    if (st != FSW_OK) {
        return st;
    }
    return field_at_angle_or_zero(cfg, r_eci_m, reduce_angle(cfg->earth_rot_angle0_rad + EARTH_RATE_RAD_S * t_s),
                                  b_eci_T);
}

fsw_status_t fsw_field_orb(const fsw_field_config_t *cfg, const fsw_orbit_frame_t *orbit, fsw_time_ms_t t_ms,
                           fsw_vec3_t *b_orb_T)
{
    fsw_vec3_t b_eci;
    fsw_status_t st;
    if (cfg == 0 || orbit == 0 || b_orb_T == 0) {
        return FSW_ERR_NULL;
    }
    st = fsw_field_eci_at(cfg, &orbit->r_eci_m, t_ms, &b_eci);
    if (st != FSW_OK) {
        *b_orb_T = fsw_vec3(FSW_C(0.0), FSW_C(0.0), FSW_C(0.0));
        return st;
    }
    *b_orb_T = fsw_mat3_mul_vec(&orbit->A_orb_eci, &b_eci);
    return FSW_OK;
}
