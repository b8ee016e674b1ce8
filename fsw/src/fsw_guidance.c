/* Drag-angle guidance, paper (1)-(5) (fsw_guidance.h). */
#include "fsw_guidance.h"
#include "fsw_math.h"
#include "fsw_libm.h"

#define GUID_MAGIC 0x47554944u /* "GUID" */

/* Plausible orbit radius for the circular-orbit rates: below the surface
 * plus margin nothing flies; 5e7 m is beyond GEO, far outside this mission. */
#define R_MIN_M FSW_C(6.0e6)
#define R_MAX_M FSW_C(5.0e7)
#define R_NOMINAL_M FSW_C(6.711e6) /* 6371 km + 340 km (Table 1) */

fsw_status_t fsw_guid_config_default(fsw_guid_config_t *cfg, uint8_t sat_index)
{
    if (cfg == 0) {
        return FSW_ERR_NULL;
    }
    cfg->sat_index = sat_index;
    cfg->alloc = (uint8_t)FSW_GUID_ALLOC_MAX_DRAG;
    cfg->dT_s = FSW_C(3600.0);
    cfg->rho_kg_m3 = FSW_C(1e-11);
    cfg->Ca = FSW_C(2.0);
    cfg->dS_m2 = FSW_C(0.02);
    cfg->mass_kg = FSW_C(3.0);
    cfg->r_nominal_m = R_NOMINAL_M;
    return (sat_index == 1u || sat_index == 2u) ? FSW_OK : FSW_ERR_CONFIG;
}

static bool in_range(fsw_real_t x, fsw_real_t lo, fsw_real_t hi)
{
    return x >= lo && x <= hi; /* false for NaN */
}

fsw_status_t fsw_guid_config_check(const fsw_guid_config_t *cfg)
{
    if (cfg == 0) {
        return FSW_ERR_NULL;
    }
    if (cfg->sat_index != 1u && cfg->sat_index != 2u) {
        return FSW_ERR_CONFIG;
    }
    if (cfg->alloc > (uint8_t)FSW_GUID_ALLOC_SYMMETRIC) {
        return FSW_ERR_CONFIG;
    }
    /* Ranges: wide enough for any LEO drag case, narrow enough to catch a
     * unit slip (rho in g/cm^3, area in cm^2, mass in g). */
    if (!in_range(cfg->dT_s, FSW_C(1.0), FSW_C(1e6))
        || !in_range(cfg->rho_kg_m3, FSW_C(1e-16), FSW_C(1e-6))
        || !in_range(cfg->Ca, FSW_C(0.1), FSW_C(10.0))
        || !in_range(cfg->dS_m2, FSW_C(1e-4), FSW_C(100.0))
        || !in_range(cfg->mass_kg, FSW_C(0.1), FSW_C(1e4))
        || !in_range(cfg->r_nominal_m, R_MIN_M, R_MAX_M)) {
        return FSW_ERR_CONFIG;
    }
    return FSW_OK;
}

fsw_status_t fsw_guid_orbit_rates(fsw_real_t r_m, fsw_real_t *omega_rad_s, fsw_real_t *v_m_s)
{
    fsw_status_t st = FSW_OK;
    fsw_real_t v;
    if (omega_rad_s == 0 || v_m_s == 0) {
        return FSW_ERR_NULL;
    }
    if (!in_range(r_m, R_MIN_M, R_MAX_M)) {
        r_m = R_NOMINAL_M;
        st = FSW_ERR_INPUT;
    }
    /* sqrt(mu/r)/r rather than sqrt(mu/r^3): r^3 ~ 3e20 is fine in float,
     * but the division first keeps every intermediate near 1e7. */
    v = fsw_sqrt(FSW_MU_EARTH_M3_S2 / r_m);
    *v_m_s = v;
    *omega_rad_s = v / r_m;
    return st;
}

fsw_real_t fsw_guid_c1(const fsw_vec3_t *rel_pos_m, const fsw_vec3_t *rel_vel_m_s, fsw_real_t omega_rad_s,
                       fsw_real_t r_m)
{
    /* The paper's C1 = xdot/w + 2 z, taken in curvilinear coordinates about satellite 1's radius r:
     * z_c = |r2| - r (the radius difference) and x_c = r atan2(x, r + z) (the along-track arc). In
     * straight-line coordinates z is short of z_c by ~x^2/(2 r): steering that C1 to zero leaves a true
     * drift growing with the square of the separation (a run-away over weeks, docs/fsw-guidance.md). */
    const fsw_real_t x = rel_pos_m->v[0];
    const fsw_real_t y = rel_pos_m->v[1];
    const fsw_real_t z = rel_pos_m->v[2];
    const fsw_real_t a = r_m + z;                          /* satellite 2's radial coordinate */
    const fsw_real_t h2 = x * x + y * y;
    const fsw_real_t zc = z + h2 / (fsw_sqrt(a * a + h2) + a);   /* |r2| - r without cancellation */
    const fsw_real_t xdc = r_m * (a * rel_vel_m_s->v[0] - x * rel_vel_m_s->v[2]) / (a * a + x * x);
    return xdc / omega_rad_s + FSW_C(2.0) * zc;
}

fsw_real_t fsw_guid_u_max(const fsw_guid_config_t *cfg, fsw_real_t v_m_s)
{
    /* Grouped so that no float intermediate underflows: rho V^2 ~ 6e-4. */
    return FSW_C(0.5) * cfg->Ca * (cfg->rho_kg_m3 * v_m_s * v_m_s) * cfg->dS_m2 / cfg->mass_kg;
}

bool fsw_guid_allocate(fsw_real_t u_m_s2, fsw_real_t u_max_m_s2, uint8_t alloc,
                       fsw_real_t *sin1, fsw_real_t *sin2)
{
    bool sat = false;
    fsw_real_t d; /* required sin2 - sin1 */
    if (sin1 == 0 || sin2 == 0) {
        return true;
    }
    if (!fsw_isfinite(u_m_s2) || !(u_max_m_s2 > FSW_C(0.0)) || !fsw_isfinite(u_max_m_s2)) {
        d = FSW_C(0.0);
        sat = true;
    } else {
        sat = fsw_fabs(u_m_s2) > u_max_m_s2;
        d = sat ? ((u_m_s2 > FSW_C(0.0)) ? -FSW_C(1.0) : FSW_C(1.0)) : -u_m_s2 / u_max_m_s2;
        d = fsw_clamp(d, -FSW_C(1.0), FSW_C(1.0));
    }
    switch (alloc) {
    case FSW_GUID_ALLOC_MIN_DRAG:
        if (d >= FSW_C(0.0)) {
            *sin1 = FSW_C(0.0);
            *sin2 = d;
        } else {
            *sin1 = -d;
            *sin2 = FSW_C(0.0);
        }
        break;
    case FSW_GUID_ALLOC_SYMMETRIC:
        *sin1 = FSW_C(0.5) - FSW_C(0.5) * d;
        *sin2 = FSW_C(0.5) + FSW_C(0.5) * d;
        break;
    case FSW_GUID_ALLOC_MAX_DRAG:
    default: /* config_check refuses other values; max-drag is the safe one */
        if (d >= FSW_C(0.0)) {
            *sin1 = FSW_C(1.0) - d;
            *sin2 = FSW_C(1.0);
        } else {
            *sin1 = FSW_C(1.0);
            *sin2 = FSW_C(1.0) + d;
        }
        break;
    }
    return sat;
}

fsw_quat_t fsw_guid_target_quat(fsw_real_t alpha_rad)
{
    fsw_mat3_t a;
    fsw_real_t c, s;
    if (!(alpha_rad == alpha_rad)) {
        alpha_rad = FSW_C(0.5) * FSW_PI;
    }
    alpha_rad = fsw_clamp(alpha_rad, FSW_C(0.0), FSW_C(0.5) * FSW_PI);
    c = fsw_cos(alpha_rad);
    s = fsw_sin(alpha_rad);
    /* Rows of A_target_orb are the target axes in orbital coordinates. */
    a.m[0][0] = FSW_C(0.0); a.m[0][1] = FSW_C(1.0); a.m[0][2] = FSW_C(0.0); /* x_t = y_orb */
    a.m[1][0] = -s;         a.m[1][1] = FSW_C(0.0); a.m[1][2] = c;          /* y_t = z_t x x_t */
    a.m[2][0] = c;          a.m[2][1] = FSW_C(0.0); a.m[2][2] = s;          /* z_t */
    return fsw_dcm_to_quat(&a);
}

bool fsw_guid_alpha_of_attitude(const fsw_quat_t *q_body_orb, fsw_real_t *alpha_rad)
{
    fsw_quat_t q;
    fsw_mat3_t a;
    fsw_real_t perp;
    if (alpha_rad == 0) {
        return false;
    }
    if (q_body_orb == 0 || fsw_quat_normalize(q_body_orb, &q) != FSW_OK) {
        *alpha_rad = FSW_C(0.5) * FSW_PI;
        return false;
    }
    a = fsw_quat_to_dcm(&q);
    /* Row 2 of A_body_orb is body z in orbital coordinates; atan2 of the
     * components across and along the flow is accurate at both ends, where
     * acos would lose half the digits. */
    perp = fsw_sqrt(a.m[2][1] * a.m[2][1] + a.m[2][2] * a.m[2][2]);
    *alpha_rad = fsw_atan2(perp, fsw_fabs(a.m[2][0]));
    return true;
}

fsw_status_t fsw_guid_init(fsw_guid_state_t *s, const fsw_guid_config_t *cfg)
{
    fsw_status_t st;
    if (s == 0 || cfg == 0) {
        return FSW_ERR_NULL;
    }
    st = fsw_guid_config_check(cfg);
    if (st != FSW_OK) {
        s->magic = 0u;
        return st;
    }
    s->cfg = *cfg;
    /* dT_s <= 1e6 s (config_check): its ms fit a uint32_t; >= 1 s, so never 0. */
    (void)fsw_time_ms_of_s(cfg->dT_s, &s->dT_ms);
    s->active = false;
    s->pending = false;
    s->have_k = false;
    s->k_last = 0u;
    s->r_m = cfg->r_nominal_m;
    s->c1_m = FSW_C(0.0);
    s->u_req_m_s2 = FSW_C(0.0);
    s->saturated = false;
    (void)fsw_guid_allocate(FSW_C(0.0), FSW_C(1.0), cfg->alloc, &s->sin1, &s->sin2);
    s->magic = GUID_MAGIC;
    return FSW_OK;
}

static fsw_real_t alpha_of_sin(fsw_real_t s)
{
    return fsw_asin(fsw_clamp(s, FSW_C(0.0), FSW_C(1.0)));
}

fsw_status_t fsw_guid_step(fsw_guid_state_t *s, const fsw_guid_in_t *in, fsw_guid_out_t *out)
{
    fsw_real_t omega, v, u_max;
    bool rel_ok, crossing;
    uint32_t k;

    if (s == 0 || in == 0 || out == 0) {
        return FSW_ERR_NULL;
    }
    if (s->magic != GUID_MAGIC) {
        fsw_guid_config_t dflt;
        (void)fsw_guid_config_default(&dflt, 1u);
        out->sin1 = FSW_C(1.0);
        out->sin2 = FSW_C(1.0);
        out->alpha1_rad = FSW_C(0.5) * FSW_PI;
        out->alpha2_rad = out->alpha1_rad;
        out->alpha_rad = out->alpha1_rad;
        out->u_req_m_s2 = FSW_C(0.0);
        out->u_cmd_m_s2 = FSW_C(0.0);
        out->u_max_m_s2 = FSW_C(0.0);
        out->c1_m = FSW_C(0.0);
        out->omega_rad_s = FSW_C(0.0);
        out->saturated = false;
        out->updated = false;
        out->active = false;
        out->faults = FSW_FAULT_CONFIG;
        return FSW_ERR_CONFIG;
    }

    if (in->r_valid && in_range(in->r_norm_m, R_MIN_M, R_MAX_M)) {
        s->r_m = in->r_norm_m;
    }
    (void)fsw_guid_orbit_rates(s->r_m, &omega, &v);
    u_max = fsw_guid_u_max(&s->cfg, v);

    rel_ok = in->rel_valid && fsw_vec3_isfinite(&in->rel_pos_m) && fsw_vec3_isfinite(&in->rel_vel_m_s);
    if (rel_ok) {
        const fsw_real_t c1 = fsw_guid_c1(&in->rel_pos_m, &in->rel_vel_m_s, omega, s->r_m);
        if (fsw_isfinite(c1)) {
            s->c1_m = c1;
        } else {
            rel_ok = false;
        }
    }

    {
        /* Integer division: the boundary index is exact at any mission time
         * (a float t / dT loses the boundary once t has no fraction bits left). */
        const fsw_time_ms_t kq = in->t_ms / (fsw_time_ms_t)s->dT_ms;
        k = (kq > (fsw_time_ms_t)0xFFFFFFFFu) ? 0xFFFFFFFFu : (uint32_t)kq;
        crossing = !s->have_k || k != s->k_last;
    }

    out->updated = false;
    if (rel_ok && (!s->active || s->pending || crossing)) {
        s->u_req_m_s2 = -omega * s->c1_m / s->cfg.dT_s;
        s->saturated = fsw_guid_allocate(s->u_req_m_s2, u_max, s->cfg.alloc, &s->sin1, &s->sin2);
        s->active = true;
        s->pending = false;
        out->updated = true;
    } else if (crossing && s->have_k) {
        /* A boundary with no fresh relative state: stop pushing. */
        s->u_req_m_s2 = FSW_C(0.0);
        s->saturated = false;
        (void)fsw_guid_allocate(FSW_C(0.0), u_max, s->cfg.alloc, &s->sin1, &s->sin2);
        s->active = false;
        s->pending = true;
        out->updated = true;
    }
    if (crossing) {
        s->k_last = k;
        s->have_k = true;
    }

    out->sin1 = s->sin1;
    out->sin2 = s->sin2;
    out->alpha1_rad = alpha_of_sin(s->sin1);
    out->alpha2_rad = alpha_of_sin(s->sin2);
    out->alpha_rad = (s->cfg.sat_index == 2u) ? out->alpha2_rad : out->alpha1_rad;
    out->u_req_m_s2 = s->u_req_m_s2;
    out->u_cmd_m_s2 = -u_max * (s->sin2 - s->sin1);
    out->u_max_m_s2 = u_max;
    out->c1_m = s->c1_m;
    out->omega_rad_s = omega;
    out->saturated = s->saturated;
    out->active = s->active;
    out->faults = s->saturated ? (uint32_t)FSW_FAULT_GUID_SAT : 0u;
    return FSW_OK;
}
