/* The flight cycle's configuration (fsw_cycle.h): the key registry that joins
 * every module's parameter table, the defaults, the derived members and the
 * whole-config check that fsw_cycle_init runs. */
#include <stddef.h>
#include "fsw_codec.h"
#include "fsw_cycle.h"
#include "fsw_libm.h"
#include "fsw_math.h"
#include "fsw_hw.h"

/* ---- the registry ------------------------------------------------------- */

/* The cycle's own keys: what no single module owns (the satellite, the
 * period, the torquer limit, the input plausibility, the EKF source's roll,
 * the box faces the guidance's areas are derived from, the field selector). */
/* The node_id row's range is FSW_CYCLE_NODE_MAX (FSW_C pastes a suffix, so
 * the literal is written out): this fails to compile if they part. */
typedef char node_range_matches[(FSW_CYCLE_NODE_MAX == 254u && FSW_CYCLE_NODE_MAX == FSW_CAN_NODE_MAX) ? 1 : -1];

static const fsw_param_t CYCLE_PARAMS[] = {
    FSW_PARAM_U8("node_id", fsw_cycle_config_t, node_id, 1.0, 254.0),
    FSW_PARAM_P("dt_s", fsw_cycle_config_t, dt_s, 0.01, 60.0),
    FSW_PARAM_U8("att_source", fsw_cycle_config_t, att_source, 0.0, 1.0),
    /* The limit of the coils themselves (fsw_hw.h) is the top of the range. */
    FSW_PARAM("m_max_Am2", FSW_PARAM_REAL, fsw_cycle_config_t, m_max_Am2, FSW_C(1e-6), FSW_HW_TORQUER_MAX_AM2),
    FSW_PARAM_R("earth_rot_angle0_rad", fsw_cycle_config_t, earth_rot_angle0_rad, -1000.0, 1000.0),
    FSW_PARAM_U32("mag_age_max_cycles", fsw_cycle_config_t, mag_age_max_cycles, 1.0, 1e6),
    FSW_PARAM_U32("att_age_max_cycles", fsw_cycle_config_t, att_age_max_cycles, 1.0, 1e6),
    FSW_PARAM_U32("gnss_age_max_cycles", fsw_cycle_config_t, gnss_age_max_cycles, 1.0, 1e6),
    FSW_PARAM_U32("rel_age_max_cycles", fsw_cycle_config_t, rel_age_max_cycles, 1.0, 1e6),
    FSW_PARAM_R("att_rate_max_rad_s", fsw_cycle_config_t, att_rate_max_rad_s, 1e-3, 10.0),
    FSW_PARAM_R("att_qnorm_tol", fsw_cycle_config_t, att_qnorm_tol, 1e-6, 0.5),
    FSW_PARAM_R("gnss_r_min_m", fsw_cycle_config_t, gnss_r_min_m, 6.0e6, 5.0e7),
    FSW_PARAM_R("gnss_r_max_m", fsw_cycle_config_t, gnss_r_max_m, 6.0e6, 5.0e7),
    FSW_PARAM_R("gnss_v_min_m_s", fsw_cycle_config_t, gnss_v_min_m_s, 0.0, 2.0e4),
    FSW_PARAM_R("gnss_v_max_m_s", fsw_cycle_config_t, gnss_v_max_m_s, 0.0, 2.0e4),
    FSW_PARAM_R("rel_pos_max_m", fsw_cycle_config_t, rel_pos_max_m, 1.0, 1e7),
    FSW_PARAM_R("rel_vel_max_m_s", fsw_cycle_config_t, rel_vel_max_m_s, 1e-3, 1e4),
    FSW_PARAM_R("alpha_acq_rad", fsw_cycle_config_t, alpha_acq_rad, 0.0, 1.5707963267948966),
    FSW_PARAM_R("ekf_roll_rate_rad_s", fsw_cycle_config_t, ekf_roll_rate_rad_s, -0.05, 0.05),
    FSW_PARAM_R("ekf_roll_alpha_min_rad", fsw_cycle_config_t, ekf_roll_alpha_min_rad, 0.0, 1.5708),
    FSW_PARAM_R("guid_area_end_m2", fsw_cycle_config_t, guid_area_end_m2, 0.0, 100.0),
    FSW_PARAM_R("guid_area_side_m2", fsw_cycle_config_t, guid_area_side_m2, 0.0, 100.0),
    FSW_PARAM_R("guid_area_side2_m2", fsw_cycle_config_t, guid_area_side2_m2, 0.0, 100.0),
    FSW_PARAM_U8("ekf_aero_by_area", fsw_cycle_config_t, ekf_aero_by_area, 0.0, 1.0),
    FSW_PARAM_U8("field_model", fsw_cycle_config_t, field_model, 0.0, 1.0)
};

static const fsw_param_table_t cycle_params = FSW_PARAM_TABLE(CYCLE_PARAMS);

/* Each module's table, placed at its config in fsw_cycle_config_t. Keys are
 * listed (fsw_cycle_config_key) in this order, each table in its own. */
typedef struct {
    const fsw_param_table_t *table;
    size_t offset;
} param_group_t;

static const param_group_t GROUPS[] = {
    { &cycle_params, 0u },
    { &fsw_magfilter_params, offsetof(fsw_cycle_config_t, mag) },
    { &fsw_bdot_params, offsetof(fsw_cycle_config_t, bdot) },
    { &fsw_pd_params, offsetof(fsw_cycle_config_t, pd) },
    { &fsw_guid_params, offsetof(fsw_cycle_config_t, guid) },
    { &fsw_modes_params, offsetof(fsw_cycle_config_t, modes) },
    { &fsw_ekf_params, offsetof(fsw_cycle_config_t, ekf) },
    { &fsw_igrf_params, offsetof(fsw_cycle_config_t, igrf) },
    { &fsw_slots_params, offsetof(fsw_cycle_config_t, slots) },
    { &fsw_density_params, offsetof(fsw_cycle_config_t, rho) }
};

#define N_GROUPS (sizeof(GROUPS) / sizeof(GROUPS[0]))

/* A key's row and where its struct starts inside fsw_cycle_config_t. */
typedef struct {
    const fsw_param_t *p;
    size_t base;
} key_ref_t;

static key_ref_t find_key(const char *key)
{
    key_ref_t r = { 0, 0u };
    size_t g;
    uint32_t i;
    for (g = 0; g < N_GROUPS; ++g) {
        const fsw_param_table_t t = *GROUPS[g].table;
        for (i = 0u; i < t.n; ++i) {
            if (fsw_param_key_eq(t.rows[i].key, key)) {
                r.p = &t.rows[i];
                r.base = GROUPS[g].offset;
                return r;
            }
        }
    }
    return r;
}

static bool is_m_max(const fsw_param_t *p)
{
    return fsw_param_key_eq(p->key, "m_max_Am2");
}

const char *fsw_cycle_config_key(uint32_t index)
{
    size_t g;
    for (g = 0; g < N_GROUPS; ++g) {
        const fsw_param_table_t t = *GROUPS[g].table;
        if (index < t.n) {
            return t.rows[index].key;
        }
        index -= t.n;
    }
    return 0;
}

fsw_status_t fsw_cycle_config_range(const char *key, fsw_real_t *lo, fsw_real_t *hi)
{
    key_ref_t k;
    if (key == 0 || lo == 0 || hi == 0) {
        return FSW_ERR_NULL;
    }
    k = find_key(key);
    if (k.p == 0) {
        return FSW_ERR_CONFIG;
    }
    *lo = k.p->lo;
    *hi = k.p->hi;
    return FSW_OK;
}

const char *fsw_cycle_config_error(const char *key, fsw_real_t value)
{
    key_ref_t k;
    if (key == 0) {
        return "no key";
    }
    k = find_key(key);
    if (k.p == 0) {
        return "unknown key";
    }
    if (fsw_isfinite(value) && is_m_max(k.p) && value > k.p->hi) {
        return "above the torquer's hard limit (FSW_HW_TORQUER_MAX_AM2 of this hardware, fsw_hw.h)";
    }
    return fsw_param_error(k.p, value);
}

fsw_status_t fsw_cycle_config_set(fsw_cycle_config_t *cfg, const char *key, fsw_real_t value)
{
    key_ref_t k;
    fsw_status_t st;
    if (cfg == 0 || key == 0) {
        return FSW_ERR_NULL;
    }
    k = find_key(key);
    if (k.p == 0) {
        return FSW_ERR_CONFIG;
    }
    st = fsw_param_write(k.p, (unsigned char *)cfg + k.base, value);
    if (st != FSW_OK) {
        return st;
    }
    return fsw_cycle_derive(cfg);
}

fsw_status_t fsw_cycle_config_get(const fsw_cycle_config_t *cfg, const char *key, fsw_real_t *value)
{
    key_ref_t k;
    if (cfg == 0 || key == 0 || value == 0) {
        return FSW_ERR_NULL;
    }
    k = find_key(key);
    if (k.p == 0) {
        return FSW_ERR_CONFIG;
    }
    return fsw_param_read(k.p, (const unsigned char *)cfg + k.base, value);
}

fsw_vec3_t fsw_cycle_motion_ref(const fsw_cycle_config_t *c)
{
    fsw_vec3_t ref = fsw_vec3(FSW_C(0.0), FSW_C(0.0), FSW_C(0.0));
    if (c != 0 && c->att_source == (uint8_t)FSW_ATT_SOURCE_EKF) {
        ref.v[2] = c->ekf_roll_rate_rad_s;
    }
    return ref;
}

void fsw_cycle_roll_ref(const fsw_cycle_config_t *c, uint8_t mode, fsw_real_t alpha_t_rad, fsw_vec3_t *rate_ref)
{
    if (c != 0 && rate_ref != 0 && mode == (uint8_t)FSW_MODE_FORMATION && alpha_t_rad < c->ekf_roll_alpha_min_rad) {
        *rate_ref = fsw_vec3(FSW_C(0.0), FSW_C(0.0), FSW_C(0.0));
    }
}

/* ---- defaults, derived members, the whole-config check ---------------- */

/* The pair guidance's satellite: the node for 1 and 2; a swarm node above 2
 * has none (it flies slot_mode, fsw_slots.h). */
static uint8_t guid_sat_index(uint8_t node_id)
{
    return (node_id <= 2u) ? node_id : 2u;
}

fsw_status_t fsw_cycle_derive(fsw_cycle_config_t *c)
{
    if (c == 0) {
        return FSW_ERR_NULL;
    }
    c->bdot.m_max_Am2 = c->m_max_Am2;
    c->pd.m_max_Am2 = c->m_max_Am2;
    c->pd.inertia_kg_m2 = c->ekf.inertia_kg_m2;   /* one J for the EKF and the PD feed-forward */
    c->pd.dt_s = c->dt_s;
    c->guid.sat_index = guid_sat_index(c->node_id);
    if (c->guid_area_end_m2 > FSW_C(0.0)) {
        /* A rolling body shows the guidance the roll average of its two sides. */
        const fsw_vec3_t ref = fsw_cycle_motion_ref(c);
        const bool rolls = ref.v[2] != FSW_C(0.0);
        c->guid.area_cos_m2 = c->guid_area_end_m2;
        c->guid.area_sin_m2 = rolls ? (FSW_C(2.0) / FSW_PI) * (c->guid_area_side_m2 + c->guid_area_side2_m2)
                                    : c->guid_area_side_m2;
    } else {
        c->guid.area_cos_m2 = FSW_C(0.0);
        c->guid.area_sin_m2 = FSW_C(0.0);
    }
    if (c->ekf_aero_by_area != 0u && c->guid_area_end_m2 > FSW_C(0.0)) {
        c->ekf.aero_face_m2 = fsw_vec3(c->guid_area_side2_m2, c->guid_area_side_m2, c->guid_area_end_m2);
    } else {
        c->ekf.aero_face_m2 = fsw_vec3(FSW_C(0.0), FSW_C(0.0), FSW_C(0.0));
    }
    c->field.earth_rot_angle0_rad = c->earth_rot_angle0_rad;
    c->igrf.earth_rot_angle0_rad = c->earth_rot_angle0_rad;
    return FSW_OK;
}

/* Worst of two statuses: the first that is not FSW_OK. */
static fsw_status_t first_error(fsw_status_t a, fsw_status_t b)
{
    return (a != FSW_OK) ? a : b;
}

fsw_status_t fsw_cycle_config_default(fsw_cycle_config_t *cfg, uint8_t node_id)
{
    fsw_status_t st = FSW_OK;
    if (cfg == 0) {
        return FSW_ERR_NULL;
    }
    if (node_id < 1u || node_id > FSW_CYCLE_NODE_MAX) {
        node_id = 1u;
        st = FSW_ERR_CONFIG;
    }
    cfg->node_id = node_id;
    cfg->att_source = (uint8_t)FSW_ATT_SOURCE_TRUTH;
    cfg->dt_s = FSW_C(1.0);
    cfg->m_max_Am2 = FSW_C(0.3);
    cfg->earth_rot_angle0_rad = FSW_C(0.0);
    /* A few missed samples are tolerated (the last value is held or, for the
     * attitude, propagated); beyond that the input is not trusted. GNSS and
     * the relative state change their guidance meaning slowly (C1 moves at
     * most u_max/omega ~ 3 mm/s), so a minute of hold is harmless. */
    cfg->mag_age_max_cycles = 5u;
    cfg->att_age_max_cycles = 5u;
    cfg->gnss_age_max_cycles = 60u;
    cfg->rel_age_max_cycles = 60u;
    cfg->att_rate_max_rad_s = FSW_C(0.5);
    cfg->att_qnorm_tol = FSW_C(0.05);
    cfg->gnss_r_min_m = FSW_C(6.471e6);  /* 100 km altitude */
    cfg->gnss_r_max_m = FSW_C(8.371e6);  /* 2000 km: LEO */
    cfg->gnss_v_min_m_s = FSW_C(6.0e3);
    cfg->gnss_v_max_m_s = FSW_C(8.5e3);
    cfg->rel_pos_max_m = FSW_C(1.0e5);   /* HCW is meaningless far beyond */
    cfg->rel_vel_max_m_s = FSW_C(100.0);
    cfg->alpha_acq_rad = FSW_C(0.5) * FSW_PI;
    cfg->ekf_roll_rate_rad_s = FSW_C(1.5) * FSW_PI / FSW_C(180.0);   /* paper scenario, docs/fsw-ekf.md */
    cfg->ekf_roll_alpha_min_rad = FSW_C(0.0);
    cfg->guid_area_end_m2 = FSW_C(0.0);
    cfg->guid_area_side_m2 = FSW_C(0.0);
    cfg->guid_area_side2_m2 = FSW_C(0.0);
    cfg->ekf_aero_by_area = 0u;
    cfg->field_model = (uint8_t)FSW_FIELD_MODEL_DIPOLE;
    st = first_error(st, fsw_magfilter_config_default(&cfg->mag));
    st = first_error(st, fsw_bdot_config_default(&cfg->bdot));
    st = first_error(st, fsw_pd_config_default(&cfg->pd));
    st = first_error(st, fsw_guid_config_default(&cfg->guid, guid_sat_index(node_id)));
    st = first_error(st, fsw_slots_config_default(&cfg->slots));
    st = first_error(st, fsw_density_config_default(&cfg->rho));
    st = first_error(st, fsw_modes_config_default(&cfg->modes));
    st = first_error(st, fsw_field_config_default(&cfg->field));
    st = first_error(st, fsw_igrf_config_default(&cfg->igrf));
    st = first_error(st, fsw_ekf_config_default(&cfg->ekf));
    return first_error(st, fsw_cycle_derive(cfg));
}

fsw_status_t fsw_cycle_config_check(const fsw_cycle_config_t *c)
{
    size_t g;
    uint32_t i, ms;
    fsw_real_t v;
    if (c == 0) {
        return FSW_ERR_NULL;
    }
    /* Every key within its range (catches a struct filled by hand). */
    for (g = 0; g < N_GROUPS; ++g) {
        const fsw_param_table_t t = *GROUPS[g].table;
        const unsigned char *base = (const unsigned char *)c + GROUPS[g].offset;
        for (i = 0u; i < t.n; ++i) {
            if (fsw_param_read(&t.rows[i], base, &v) != FSW_OK || !(v >= t.rows[i].lo && v <= t.rows[i].hi)) {
                return FSW_ERR_CONFIG;
            }
            if (t.rows[i].type == (uint8_t)FSW_PARAM_PERIOD && fsw_time_ms_of_s_exact(v, &ms) != FSW_OK) {
                return FSW_ERR_CONFIG;
            }
        }
    }
    if (!(c->gnss_r_min_m < c->gnss_r_max_m) || !(c->gnss_v_min_m_s < c->gnss_v_max_m_s)) {
        return FSW_ERR_CONFIG;
    }
    if (c->node_id > 2u && c->slots.enabled == 0u) {
        return FSW_ERR_CONFIG;              /* no pair guidance for a third satellite */
    }
    /* The EKF predicts one period per cycle: a period beyond its longest step
     * would be refused every cycle and the filter never propagated. */
    if (c->att_source == (uint8_t)FSW_ATT_SOURCE_EKF && !(c->dt_s <= c->ekf.dt_max_s)) {
        return FSW_ERR_CONFIG;
    }
    /* Every module's own rules (cross-parameter ones included). */
    if (fsw_magfilter_config_check(&c->mag) != FSW_OK || fsw_bdot_config_check(&c->bdot) != FSW_OK
        || fsw_pd_config_check(&c->pd) != FSW_OK || fsw_guid_config_check(&c->guid) != FSW_OK
        || fsw_modes_config_check(&c->modes) != FSW_OK || fsw_field_config_check(&c->field) != FSW_OK
        || fsw_igrf_config_check(&c->igrf) != FSW_OK || fsw_ekf_config_check(&c->ekf) != FSW_OK
        || fsw_slots_config_check(&c->slots) != FSW_OK || fsw_density_config_check(&c->rho) != FSW_OK) {
        return FSW_ERR_CONFIG;
    }
    return FSW_OK;
}
