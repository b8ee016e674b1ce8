/* One flight cycle: magnetometer filter -> attitude -> guidance -> modes ->
 * B-dot / PD -> outputs (fsw_cycle.h). */
#include <stddef.h>
#include "fsw_cycle.h"
#include "fsw_math.h"
#include "fsw_libm.h"
#include "fsw_hw.h"

#define CYCLE_MAGIC 0x4359434cu /* "CYCL" */
#define AGE_NEVER 0xffffffffu

/* ---- parameter table: the one place parameter names live --------------- */

/* KT_PERIOD: seconds that must be a whole number of milliseconds (the control
 * period: k periods must be exact in integer mission time). */
typedef enum { KT_REAL, KT_PERIOD, KT_U8, KT_U16, KT_U32 } key_type_t;

typedef struct {
    const char *key;
    key_type_t type;
    size_t offset;
    fsw_real_t lo, hi;   /* accepted range, inclusive */
} key_def_t;

#define KR(name, field, lo, hi) { name, KT_REAL, offsetof(fsw_cycle_config_t, field), FSW_C(lo), FSW_C(hi) }
#define KP(name, field, lo, hi) { name, KT_PERIOD, offsetof(fsw_cycle_config_t, field), FSW_C(lo), FSW_C(hi) }
#define KU8(name, field, lo, hi) { name, KT_U8, offsetof(fsw_cycle_config_t, field), FSW_C(lo), FSW_C(hi) }
#define KU16(name, field, lo, hi) { name, KT_U16, offsetof(fsw_cycle_config_t, field), FSW_C(lo), FSW_C(hi) }
#define KU32(name, field, lo, hi) { name, KT_U32, offsetof(fsw_cycle_config_t, field), FSW_C(lo), FSW_C(hi) }

/* The igrf_* key ranges above are fsw_igrf.h's limits, written as literals
 * (FSW_C pastes a suffix); these fail to compile if the module's change. */
typedef char igrf_degree_range_matches[(FSW_IGRF_DEGREE_MAX == 13) ? 1 : -1];
typedef char igrf_day_range_matches[(FSW_IGRF_DAY_MAX == 3652u) ? 1 : -1];
typedef char node_range_matches[(FSW_CYCLE_NODE_MAX == 15u) ? 1 : -1];
typedef char igrf_interval_range_matches[(FSW_IGRF_INTERVAL_MS_MAX == 300000u) ? 1 : -1];

/* Ranges catch unit slips and nonsense; finer cross-checks live in each
 * module's *_config_check, run by fsw_cycle_init. */
static const key_def_t KEYS[] = {
    KU8("node_id", node_id, 1.0, 15.0),
    KP("dt_s", dt_s, 0.01, 60.0),
    KU8("att_source", att_source, 0.0, 1.0),
    /* The limit of the coils themselves (fsw_hw.h) is the top of the range. */
    { "m_max_Am2", KT_REAL, offsetof(fsw_cycle_config_t, m_max_Am2), FSW_C(1e-6), FSW_HW_TORQUER_MAX_AM2 },
    KR("earth_rot_angle0_rad", earth_rot_angle0_rad, -1000.0, 1000.0),
    KU32("mag_age_max_cycles", mag_age_max_cycles, 1.0, 1e6),
    KU32("att_age_max_cycles", att_age_max_cycles, 1.0, 1e6),
    KU32("gnss_age_max_cycles", gnss_age_max_cycles, 1.0, 1e6),
    KU32("rel_age_max_cycles", rel_age_max_cycles, 1.0, 1e6),
    KR("att_rate_max_rad_s", att_rate_max_rad_s, 1e-3, 10.0),
    KR("att_qnorm_tol", att_qnorm_tol, 1e-6, 0.5),
    KR("gnss_r_min_m", gnss_r_min_m, 6.0e6, 5.0e7),
    KR("gnss_r_max_m", gnss_r_max_m, 6.0e6, 5.0e7),
    KR("gnss_v_min_m_s", gnss_v_min_m_s, 0.0, 2.0e4),
    KR("gnss_v_max_m_s", gnss_v_max_m_s, 0.0, 2.0e4),
    KR("rel_pos_max_m", rel_pos_max_m, 1.0, 1e7),
    KR("rel_vel_max_m_s", rel_vel_max_m_s, 1e-3, 1e4),
    KR("alpha_acq_rad", alpha_acq_rad, 0.0, 1.5707963267948966),
    KR("ekf_roll_rate_rad_s", ekf_roll_rate_rad_s, -0.05, 0.05),
    KR("mag_bias_x_T", mag.bias_T.v[0], -1e-3, 1e-3),
    KR("mag_bias_y_T", mag.bias_T.v[1], -1e-3, 1e-3),
    KR("mag_bias_z_T", mag.bias_T.v[2], -1e-3, 1e-3),
    KR("mag_scale_xx", mag.scale.m[0][0], -10.0, 10.0),
    KR("mag_scale_xy", mag.scale.m[0][1], -10.0, 10.0),
    KR("mag_scale_xz", mag.scale.m[0][2], -10.0, 10.0),
    KR("mag_scale_yx", mag.scale.m[1][0], -10.0, 10.0),
    KR("mag_scale_yy", mag.scale.m[1][1], -10.0, 10.0),
    KR("mag_scale_yz", mag.scale.m[1][2], -10.0, 10.0),
    KR("mag_scale_zx", mag.scale.m[2][0], -10.0, 10.0),
    KR("mag_scale_zy", mag.scale.m[2][1], -10.0, 10.0),
    KR("mag_scale_zz", mag.scale.m[2][2], -10.0, 10.0),
    KR("mag_b_min_T", mag.b_min_T, 1e-7, 1e-3),
    KR("mag_b_max_T", mag.b_max_T, 1e-7, 1e-3),
    KR("mag_tau_s", mag.tau_s, 0.0, 1000.0),
    KR("mag_gap_max_s", mag.gap_max_s, 1e-3, 1e4),
    KR("mag_spin_max_rad_s", mag.spin_max_rad_s, 0.0, 10.0),
    KR("mag_noise_T", mag.noise_T, 0.0, 1e-4),
    KU32("mag_spike_max_rejects", mag.spike_max_rejects, 1.0, 1000.0),
    KR("bdot_gain", bdot.gain_Am2_s_T, 0.0, 1e9),
    KR("pd_k_w", pd.k_w, 0.0, 1e10),
    KR("pd_k_a", pd.k_a, 0.0, 1e9),
    KU8("pd_norm", pd.norm, 0.0, 1.0),
    KR("pd_b_ref_T", pd.b_ref_T, 1e-6, 1e-4),
    KU8("pd_gg_ff", pd.gg_ff, 0.0, 1.0),
    KR("pd_k_i", pd.k_i, 0.0, 1e9),
    KR("pd_i_max_Nm", pd.i_max_Nm, 0.0, 1e-3),
    KR("pd_i_err_max_rad", pd.i_err_max_rad, 0.0, 3.141592653589793),
    KU8("pd_reduced", pd.reduced, 0.0, 1.0),
    KU8("pd_law", pd.law, 0.0, 1.0),
    KR("pd_alpha_wn_rad_s", pd.alpha_wn_rad_s, 1e-5, 1.0),
    KR("pd_alpha_zeta", pd.alpha_zeta, 0.0, 10.0),
    KR("pd_alpha_eps", pd.alpha_eps, 1e-4, 10.0),
    KR("pd_alpha_ti_s", pd.alpha_ti_s, 0.0, 1e6),
    KR("pd_alpha_q_roll", pd.alpha_q_roll, 0.01, 1e4),
    KR("pd_alpha_k_roll", pd.alpha_k_roll, 0.0, 1e10),
    KR("pd_alpha_k_w", pd.alpha_k_w, 0.0, 1e10),
    KR("guid_dT_s", guid.dT_s, 1.0, 1e6),
    KR("guid_rho_kg_m3", guid.rho_kg_m3, 1e-16, 1e-6),
    KR("guid_Ca", guid.Ca, 0.1, 10.0),
    KR("guid_dS_m2", guid.dS_m2, 1e-4, 100.0),
    KR("guid_mass_kg", guid.mass_kg, 0.1, 1e4),
    KU8("guid_alloc", guid.alloc, 0.0, 2.0),
    KU8("guid_mean_drift", guid.mean_drift, 0.0, 1.0),
    KU8("guid_gain_learn", guid.gain_learn, 0.0, 1.0),
    KR("guid_gain_min", guid.gain_min, 0.01, 1.0),
    KR("guid_gain_max", guid.gain_max, 1.0, 100.0),
    KR("guid_gain_memory_orbits", guid.gain_memory_orbits, 0.5, 1000.0),
    KR("guid_area_end_m2", guid_area_end_m2, 0.0, 100.0),
    KR("guid_area_side_m2", guid_area_side_m2, 0.0, 100.0),
    KR("guid_area_side2_m2", guid_area_side2_m2, 0.0, 100.0),
    KR("guid_r_nominal_m", guid.r_nominal_m, 6.0e6, 5.0e7),
    KR("mode_rate_acq_enter_rad_s", modes.rate_acq_enter_rad_s, 0.0, 1.0),
    KR("mode_rate_detumble_enter_rad_s", modes.rate_detumble_enter_rad_s, 0.0, 1.0),
    KR("mode_acq_dwell_s", modes.acq_dwell_s, 0.0, 1e6),
    KR("mode_detumble_dwell_s", modes.detumble_dwell_s, 0.0, 1e6),
    KR("mode_err_form_enter_rad", modes.err_form_enter_rad, 0.0, 3.141592653589793),
    KR("mode_err_form_exit_rad", modes.err_form_exit_rad, 0.0, 3.141592653589793),
    KR("mode_form_dwell_s", modes.form_dwell_s, 0.0, 1e6),
    KR("mode_form_exit_dwell_s", modes.form_exit_dwell_s, 0.0, 1e6),
    KR("mode_fault_reset_s", modes.fault_reset_s, 0.0, 1e6),
    KR("inertia_x_kg_m2", ekf.inertia_kg_m2.v[0], 1e-5, 10.0),
    KR("inertia_y_kg_m2", ekf.inertia_kg_m2.v[1], 1e-5, 10.0),
    KR("inertia_z_kg_m2", ekf.inertia_kg_m2.v[2], 1e-5, 10.0),
    KR("ekf_ctrl_duty", ekf.ctrl_duty, 1e-3, 1.0),
    KR("ekf_mag_sigma_T", ekf.mag_sigma_T, 1e-9, 1e-5),
    KR("ekf_q_torque_Nm2_s", ekf.q_torque_Nm2_s, 0.0, 1e-8),
    KR("ekf_q_tau_Nm2_s", ekf.q_tau_Nm2_s, 0.0, 1e-8),
    KR("ekf_q_bias_T2_s", ekf.q_bias_T2_s, 0.0, 1e-10),
    KR("ekf_conv_sigma_rad", ekf.conv_sigma_rad, 1e-4, 1.0),
    KU16("ekf_conv_updates", ekf.conv_updates, 1.0, 60000.0),
    KR("ekf_gate_nis", ekf.gate_nis, 1.0, 1e4),
    KU8("ekf_n_hyp", ekf.n_hyp, 1.0, 8.0),
    KR("ekf_sigma0_tau_Nm", ekf.sigma0_tau_Nm, 1e-11, 1.0),
    KU8("ekf_dist_model", ekf.dist_model, 0.0, 2.0),
    KU8("ekf_dist2_model", ekf.dist2_model, 0.0, 3.0),
    KR("ekf_sigma0_dist2", ekf.sigma0_dist2, 1e-11, 1.0),
    KR("ekf_q_dist2", ekf.q_dist2, 0.0, 1e-10),
    KR("ekf_use_sigma_rad", ekf.use_sigma_rad, 1e-4, 4.0),
    KU8("field_model", field_model, 0.0, 1.0),
    KU8("igrf_degree", igrf.degree, 1.0, 13.0),
    KU8("igrf_secular_variation", igrf.secular_variation, 0.0, 1.0),
    KU16("igrf_epoch_day", igrf.epoch_day, 0.0, 3652.0),
    KU32("igrf_interval_ms", igrf.interval_ms, 0.0, 300000.0)
};

#define N_KEYS (sizeof(KEYS) / sizeof(KEYS[0]))

static bool str_eq(const char *a, const char *b)
{
    while (*a != '\0' && *a == *b) {
        ++a;
        ++b;
    }
    return *a == *b;
}

static const key_def_t *find_key(const char *key)
{
    size_t i;
    for (i = 0; i < N_KEYS; ++i) {
        if (str_eq(KEYS[i].key, key)) {
            return &KEYS[i];
        }
    }
    return 0;
}

const char *fsw_cycle_config_key(uint32_t index)
{
    return (index < N_KEYS) ? KEYS[index].key : fsw_slots_config_key(index - (uint32_t)N_KEYS);
}

/* The pair guidance's satellite: the node for 1 and 2; a swarm node above 2 has none (slot mode). */
static uint8_t guid_sat_index(uint8_t node_id)
{
    return (node_id <= 2u) ? node_id : 2u;
}

fsw_status_t fsw_cycle_config_range(const char *key, fsw_real_t *lo, fsw_real_t *hi)
{
    const key_def_t *k;
    if (key == 0 || lo == 0 || hi == 0) {
        return FSW_ERR_NULL;
    }
    if (fsw_slots_is_key(key)) {
        return fsw_slots_config_range(key, lo, hi);
    }
    k = find_key(key);
    if (k == 0) {
        return FSW_ERR_CONFIG;
    }
    *lo = k->lo;
    *hi = k->hi;
    return FSW_OK;
}

const char *fsw_cycle_config_error(const char *key, fsw_real_t value)
{
    const key_def_t *k;
    uint32_t ms;
    if (key == 0) {
        return "no key";
    }
    if (fsw_slots_is_key(key)) {
        fsw_slots_config_t tmp;
        (void)fsw_slots_config_default(&tmp);
        return !fsw_isfinite(value) ? "not a finite number"
               : (fsw_slots_config_set(&tmp, key, value) != FSW_OK) ? "outside the key's range or not an integer" : 0;
    }
    k = find_key(key);
    if (k == 0) {
        return "unknown key";
    }
    if (!fsw_isfinite(value)) {
        return "not a finite number";
    }
    if (k->offset == offsetof(fsw_cycle_config_t, m_max_Am2) && value > k->hi) {
        return "above the torquer's hard limit (FSW_HW_TORQUER_MAX_AM2 of this hardware, fsw_hw.h)";
    }
    if (!(value >= k->lo && value <= k->hi)) {
        return "outside the key's range";
    }
    if (k->type == KT_PERIOD && fsw_time_ms_of_s_exact(value, &ms) != FSW_OK) {
        return "not a whole number of milliseconds";
    }
    if ((k->type == KT_U8 && (fsw_real_t)(uint8_t)value != value)
        || (k->type == KT_U16 && (fsw_real_t)(uint16_t)value != value)
        || (k->type == KT_U32 && (fsw_real_t)(uint32_t)value != value)) {
        return "not an integer";
    }
    return 0;
}

fsw_status_t fsw_cycle_config_set(fsw_cycle_config_t *cfg, const char *key, fsw_real_t value)
{
    const key_def_t *k;
    unsigned char *base;
    if (cfg == 0 || key == 0) {
        return FSW_ERR_NULL;
    }
    if (fsw_slots_is_key(key)) {
        return fsw_slots_config_set(&cfg->slots, key, value);
    }
    k = find_key(key);
    if (k == 0 || !(value >= k->lo && value <= k->hi)) {
        return FSW_ERR_CONFIG;
    }
    base = (unsigned char *)cfg + k->offset;
    switch (k->type) {
    case KT_REAL:
        *(fsw_real_t *)(void *)base = value;
        break;
    case KT_PERIOD: {
        uint32_t ms;
        if (fsw_time_ms_of_s_exact(value, &ms) != FSW_OK) {
            return FSW_ERR_CONFIG;
        }
        *(fsw_real_t *)(void *)base = value;
        break;
    }
    case KT_U8: {
        const uint8_t u = (uint8_t)value;
        if ((fsw_real_t)u != value) {
            return FSW_ERR_CONFIG;
        }
        *(uint8_t *)base = u;
        break;
    }
    case KT_U16: {
        const uint16_t u = (uint16_t)value;
        if ((fsw_real_t)u != value) {
            return FSW_ERR_CONFIG;
        }
        *(uint16_t *)(void *)base = u;
        break;
    }
    case KT_U32: {
        const uint32_t u = (uint32_t)value;
        if ((fsw_real_t)u != value) {
            return FSW_ERR_CONFIG;
        }
        *(uint32_t *)(void *)base = u;
        break;
    }
    default:
        return FSW_ERR_CONFIG;
    }
    if (k->offset == offsetof(fsw_cycle_config_t, m_max_Am2)) {
        cfg->bdot.m_max_Am2 = value;
        cfg->pd.m_max_Am2 = value;
    } else if (k->offset == offsetof(fsw_cycle_config_t, node_id)) {
        cfg->guid.sat_index = guid_sat_index(cfg->node_id);
    }
    return FSW_OK;
}

fsw_status_t fsw_cycle_config_get(const fsw_cycle_config_t *cfg, const char *key, fsw_real_t *value)
{
    const key_def_t *k;
    const unsigned char *base;
    if (cfg == 0 || key == 0 || value == 0) {
        return FSW_ERR_NULL;
    }
    if (fsw_slots_is_key(key)) {
        return fsw_slots_config_get(&cfg->slots, key, value);
    }
    k = find_key(key);
    if (k == 0) {
        return FSW_ERR_CONFIG;
    }
    base = (const unsigned char *)cfg + k->offset;
    switch (k->type) {
    case KT_REAL:
    case KT_PERIOD:
        *value = *(const fsw_real_t *)(const void *)base;
        break;
    case KT_U8:
        *value = (fsw_real_t)*(const uint8_t *)base;
        break;
    case KT_U16:
        *value = (fsw_real_t)*(const uint16_t *)(const void *)base;
        break;
    case KT_U32:
        *value = (fsw_real_t)*(const uint32_t *)(const void *)base;
        break;
    default:
        return FSW_ERR_CONFIG;
    }
    return FSW_OK;
}

/* ---- defaults and init -------------------------------------------------- */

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
    cfg->guid_area_end_m2 = FSW_C(0.0);
    cfg->guid_area_side_m2 = FSW_C(0.0);
    cfg->guid_area_side2_m2 = FSW_C(0.0);
    (void)fsw_magfilter_config_default(&cfg->mag);
    (void)fsw_bdot_config_default(&cfg->bdot);
    (void)fsw_pd_config_default(&cfg->pd);
    (void)fsw_guid_config_default(&cfg->guid, guid_sat_index(node_id));
    (void)fsw_slots_config_default(&cfg->slots);
    (void)fsw_modes_config_default(&cfg->modes);
    cfg->field_model = (uint8_t)FSW_FIELD_MODEL_DIPOLE;
    (void)fsw_field_config_default(&cfg->field);
    (void)fsw_igrf_config_default(&cfg->igrf);
    (void)fsw_ekf_config_default(&cfg->ekf);
    cfg->bdot.m_max_Am2 = cfg->m_max_Am2;
    cfg->pd.m_max_Am2 = cfg->m_max_Am2;
    cfg->pd.inertia_kg_m2 = cfg->ekf.inertia_kg_m2;
    cfg->pd.dt_s = cfg->dt_s;
    return st;
}

static bool real_in(fsw_real_t x, fsw_real_t lo, fsw_real_t hi)
{
    return x >= lo && x <= hi;
}

static fsw_status_t check_cycle_config(const fsw_cycle_config_t *c)
{
    size_t i;
    fsw_real_t v;
    uint32_t ms;
    /* Every key within its range (catches a struct filled by hand). */
    for (i = 0; i < N_KEYS; ++i) {
        if (fsw_cycle_config_get(c, KEYS[i].key, &v) != FSW_OK || !real_in(v, KEYS[i].lo, KEYS[i].hi)) {
            return FSW_ERR_CONFIG;
        }
        if (KEYS[i].type == KT_PERIOD && fsw_time_ms_of_s_exact(v, &ms) != FSW_OK) {
            return FSW_ERR_CONFIG;
        }
    }
    if (!(c->gnss_r_min_m < c->gnss_r_max_m) || !(c->gnss_v_min_m_s < c->gnss_v_max_m_s)) {
        return FSW_ERR_CONFIG;
    }
    /* The EKF predicts one period per cycle: a period beyond its longest step
     * would be refused every cycle and the filter never propagated. */
    if (c->att_source == (uint8_t)FSW_ATT_SOURCE_EKF && !(c->dt_s <= c->ekf.dt_max_s)) {
        return FSW_ERR_CONFIG;
    }
    return FSW_OK;
}

static fsw_vec3_t zero3(void)
{
    return fsw_vec3(FSW_C(0.0), FSW_C(0.0), FSW_C(0.0));
}

fsw_status_t fsw_cycle_init(fsw_cycle_state_t *s, const fsw_cycle_config_t *cfg)
{
    fsw_cycle_config_t c;
    if (s == 0 || cfg == 0) {
        return FSW_ERR_NULL;
    }
    s->magic = 0u;
    c = *cfg;
    c.bdot.m_max_Am2 = c.m_max_Am2;
    c.pd.m_max_Am2 = c.m_max_Am2;
    c.pd.inertia_kg_m2 = c.ekf.inertia_kg_m2;   /* one J for the EKF and the PD feed-forward */
    c.pd.dt_s = c.dt_s;
    c.pd.alpha_roll_rate_rad_s = (c.att_source == (uint8_t)FSW_ATT_SOURCE_EKF) ? c.ekf_roll_rate_rad_s : FSW_C(0.0);
    c.guid.sat_index = guid_sat_index(c.node_id);
    if (c.node_id > 2u && c.slots.enabled == 0u) {
        return FSW_ERR_CONFIG;              /* no pair guidance for a third satellite */
    }
    if (c.guid_area_end_m2 > FSW_C(0.0)) {
        const bool rolls = c.pd.alpha_roll_rate_rad_s != FSW_C(0.0);
        c.guid.area_cos_m2 = c.guid_area_end_m2;
        c.guid.area_sin_m2 = rolls ? (FSW_C(2.0) / FSW_PI) * (c.guid_area_side_m2 + c.guid_area_side2_m2)
                                   : c.guid_area_side_m2;
    }
    c.field.earth_rot_angle0_rad = c.earth_rot_angle0_rad;
    c.igrf.earth_rot_angle0_rad = c.earth_rot_angle0_rad;
    if (check_cycle_config(&c) != FSW_OK
        || fsw_magfilter_init(&s->mag, &c.mag) != FSW_OK
        || fsw_bdot_init(&s->bdot, &c.bdot) != FSW_OK
        || fsw_pd_init(&s->pd, &c.pd) != FSW_OK
        || fsw_guid_init(&s->guid, &c.guid) != FSW_OK
        || fsw_modes_init(&s->modes, &c.modes) != FSW_OK
        || fsw_field_config_check(&c.field) != FSW_OK
        || fsw_igrf_init(&s->igrf, &c.igrf) != FSW_OK
        || fsw_ekf_init(&s->ekf, &c.ekf) != FSW_OK
        || fsw_slots_init(&s->slots, &c.slots) != FSW_OK) {
        return FSW_ERR_CONFIG;
    }
    s->cfg = c;
    s->counter = 0u;
    (void)fsw_time_ms_of_s_exact(c.dt_s, &s->period_ms);   /* checked above */
    if (fsw_time_ms_of_s(c.ekf.dt_max_s, &s->ekf_step_max_ms) != FSW_OK || s->ekf_step_max_ms == 0u) {
        return FSW_ERR_CONFIG;
    }
    s->have_t = false;
    s->t_ms = 0u;
    s->elapsed_ms = s->period_ms;
    s->t_bad_ms = 0u;
    s->t_mismatch = 0u;
    s->mag_age = AGE_NEVER;
    s->att_age = AGE_NEVER;
    s->gnss_age = AGE_NEVER;
    s->rel_age = AGE_NEVER;
    s->mag_rejected = false;
    s->att_rejected = false;
    s->gnss_rejected = false;
    s->rel_rejected = false;
    s->mag_last.b_cal_T = zero3();
    s->mag_last.b_filt_T = zero3();
    s->mag_last.dbdt_T_s = zero3();
    s->mag_last.b_valid = false;
    s->mag_last.dbdt_valid = false;
    s->mag_last.faults = 0u;
    s->q_body_orb = fsw_quat_identity();
    s->rate_body_orb_rad_s = zero3();
    s->r_eci_m = zero3();
    s->v_eci_m_s = zero3();
    s->rel_pos_m = zero3();
    s->rel_vel_m_s = zero3();
    s->orb_ok = false;
    s->r_prop_m = zero3();
    s->v_prop_m_s = zero3();
    (void)fsw_ekf_get(&s->ekf, &s->ekf_out);
    s->magic = CYCLE_MAGIC;
    return FSW_OK;
}

/* ---- the cycle ---------------------------------------------------------- */

/* Periods of mission time in this cycle's elapsed time, at least one: a tick
 * that skipped cycles ages every input by what it skipped. */
static uint32_t periods_elapsed(const fsw_cycle_state_t *s)
{
    const uint32_t n = (s->elapsed_ms + s->period_ms / 2u) / s->period_ms;
    return (n == 0u) ? 1u : n;
}

static uint32_t age_next(const fsw_cycle_state_t *s, uint32_t age)
{
    const uint32_t n = periods_elapsed(s);
    return (age >= AGE_NEVER - n) ? AGE_NEVER : age + n;
}

static bool fresh(uint32_t age, uint32_t limit)
{
    return age != AGE_NEVER && age <= limit;
}

static void safe_out(fsw_cycle_out_t *out, uint32_t faults)
{
    out->dipole_Am2 = zero3();
    out->mode = (uint8_t)FSW_MODE_SAFE;
    out->faults = faults;
    out->q_target_orb = fsw_guid_target_quat(FSW_C(0.5) * FSW_PI);
    out->q_est_orb = fsw_quat_identity();
    out->rate_est_rad_s = zero3();
    out->alpha_req_rad = FSW_C(0.5) * FSW_PI;
    out->alpha_est_rad = FSW_C(0.0);
    out->c1_m = FSW_C(0.0);
    out->u_req_m_s2 = FSW_C(0.0);
    out->c1_raw_m = FSW_C(0.0);
    out->guid_gain = FSW_C(1.0);
    out->guid_gain_updates = 0u;
    out->guid_mean_valid = false;
    out->ekf_status = 0u;
    out->ekf_sigma_att_rad = FSW_C(0.0);
}

/* Time plausibility: a tick may skip some cycles, but not jump further
 * ahead than this; a time that does not advance, a larger jump or a step
 * backwards is refused (FSW_FAULT_TIME) and the time dead-reckoned by one
 * period until the source has been consistent for TIME_RESYNC_CYCLES (a
 * restarted harness), then adopted. */
#define TIME_JUMP_MAX_CYCLES 100u
#define TIME_RESYNC_CYCLES 10u

/* Dead reckoning saturates at the end of the representation (34.8 years). */
static fsw_time_ms_t time_add(fsw_time_ms_t t_ms, uint32_t d_ms)
{
    return (t_ms > FSW_TIME_MS_MAX - d_ms) ? FSW_TIME_MS_MAX : t_ms + d_ms;
}

static void step_time(fsw_cycle_state_t *s, const fsw_cycle_in_t *in, uint32_t *faults)
{
    /* Mission time comes with the tick (as from GNSS time). */
    const fsw_time_ms_t t = in->t_ms;
    const fsw_time_ms_t jump_max = (fsw_time_ms_t)TIME_JUMP_MAX_CYCLES * s->period_ms;
    const bool ok = t <= FSW_TIME_MS_MAX;
    s->elapsed_ms = s->period_ms;
    if (!s->have_t) {
        s->t_ms = ok ? t : 0u;
        if (!ok) {
            *faults |= FSW_FAULT_TIME;
        }
        s->have_t = true;
        s->t_mismatch = 0u;
        return;
    }
    if (ok && t > s->t_ms && t - s->t_ms <= jump_max) {
        s->elapsed_ms = (uint32_t)(t - s->t_ms);
        s->t_ms = t;
        s->t_mismatch = 0u;
        return;
    }
    *faults |= FSW_FAULT_TIME;
    if (ok) {
        const bool consistent = s->t_mismatch > 0u && t > s->t_bad_ms && t - s->t_bad_ms <= jump_max;
        s->t_mismatch = consistent ? s->t_mismatch + 1u : 1u;
        s->t_bad_ms = t;
        if (s->t_mismatch >= TIME_RESYNC_CYCLES) {
            /* The source moved for good: adopt it, and restart what keeps
             * time stamps (the filter would refuse "older" samples). The
             * satellite itself moved on by one period, not by the jump. */
            s->t_ms = t;
            s->t_mismatch = 0u;
            (void)fsw_magfilter_reset(&s->mag);
            s->mag_last.dbdt_valid = false;
            s->mag_last.dbdt_T_s = zero3();
            return;
        }
    } else {
        s->t_mismatch = 0u;
    }
    s->t_ms = time_add(s->t_ms, s->period_ms);
}

static void step_mag(fsw_cycle_state_t *s, const fsw_cycle_in_t *in, uint32_t *faults)
{
    if (in->mag_new) {
        fsw_magfilter_in_t mi;
        fsw_magfilter_out_t mo;
        mi.t_ms = s->t_ms;
        mi.b_raw_T = in->mag_body_T;
        if (fsw_magfilter_step(&s->mag, &mi, &mo) == FSW_OK) {
            s->mag_last = mo;
            s->mag_age = 0u;
            s->mag_rejected = false;
        } else {
            s->mag_rejected = true;
            s->mag_age = age_next(s, s->mag_age);
            *faults |= FSW_FAULT_MAG_INVALID;
        }
    } else {
        s->mag_age = age_next(s, s->mag_age);
    }
    if (!fresh(s->mag_age, s->cfg.mag_age_max_cycles)) {
        *faults |= FSW_FAULT_MAG_STALE;
        /* Next sample re-seeds: no derivative across an outage. */
        (void)fsw_magfilter_reset(&s->mag);
        s->mag_last.dbdt_valid = false;
        s->mag_last.dbdt_T_s = zero3();
    }
}

static bool quat_plausible(const fsw_quat_t *q, fsw_real_t tol)
{
    fsw_real_t n;
    if (!fsw_quat_isfinite(q)) {
        return false;
    }
    n = fsw_quat_norm(q);
    return fsw_fabs(n - FSW_C(1.0)) <= tol;
}

static void step_att_truth(fsw_cycle_state_t *s, const fsw_cycle_in_t *in, uint32_t *faults)
{
    if (in->att_new) {
        const fsw_real_t w = fsw_vec3_norm(&in->rate_body_orb_rad_s);
        fsw_quat_t q;
        if (quat_plausible(&in->q_body_orb, s->cfg.att_qnorm_tol)
            && fsw_quat_normalize(&in->q_body_orb, &q) == FSW_OK
            && fsw_vec3_isfinite(&in->rate_body_orb_rad_s) && w <= s->cfg.att_rate_max_rad_s) {
            s->q_body_orb = q;
            s->rate_body_orb_rad_s = in->rate_body_orb_rad_s;
            s->att_age = 0u;
            s->att_rejected = false;
            return;
        }
        s->att_rejected = true;
        *faults |= FSW_FAULT_ATT_INVALID;
    }
    s->att_age = age_next(s, s->att_age);
    if (s->att_age != AGE_NEVER && !s->att_rejected) {
        /* Hold by propagation: exact for a constant Omega, A(t+dt) = R(Omega dt) A(t). */
        const fsw_real_t w = fsw_vec3_norm(&s->rate_body_orb_rad_s);
        fsw_vec3_t axis;
        if (fsw_vec3_normalize(&s->rate_body_orb_rad_s, &axis) == FSW_OK) {
            const fsw_quat_t dq = fsw_quat_from_axis_angle(&axis, w * fsw_time_span_s(s->elapsed_ms));
            const fsw_quat_t q = fsw_quat_mul(&dq, &s->q_body_orb);
            (void)fsw_quat_normalize(&q, &s->q_body_orb);
        }
    }
}

/* Chunks of the EKF's longest step over which one cycle may carry the filter
 * after lost ticks: with the default 10 s step, 100 s (100 periods at 1 Hz). */
#define EKF_CATCHUP_MAX_STEPS 10u

/* The last cycle predicted one period; a tick that came later (lost ticks)
 * leaves the rest of the elapsed time. A dipole command holds for one period
 * (DIPOLE, docs/icd.md), so the torquers were off: carry the filter over it
 * with zero dipole before it takes this cycle's sample. Longer than the
 * chunks allow: the estimate is too old to carry, the filter restarts. */
static void ekf_catch_up(fsw_cycle_state_t *s, uint32_t *faults)
{
    const fsw_vec3_t off = zero3();
    uint32_t left_ms, n = 0u;
    if (s->elapsed_ms <= s->period_ms) {
        return;
    }
    left_ms = s->elapsed_ms - s->period_ms;
    while (left_ms > 0u && n < EKF_CATCHUP_MAX_STEPS) {
        const uint32_t step_ms = (left_ms < s->ekf_step_max_ms) ? left_ms : s->ekf_step_max_ms;
        (void)fsw_ekf_predict(&s->ekf, &off, s->orb_ok ? &s->orb : NULL, fsw_time_span_s(step_ms), faults);
        left_ms -= step_ms;
        ++n;
    }
    if (left_ms > 0u) {
        (void)fsw_ekf_init(&s->ekf, &s->cfg.ekf);
    }
}

/* Magnetometer-only attitude (docs/fsw-ekf.md): measurement with the torquers
 * off -> update -> (control) -> predict with the dipole just commanded. The
 * orbit is carried between GNSS fixes so the field model always has a frame. */
static bool step_att_ekf(fsw_cycle_state_t *s, uint32_t *faults)
{
    const bool gnss_new_ok = s->gnss_age == 0u && !s->gnss_rejected;
    const bool gnss_fresh = fresh(s->gnss_age, s->cfg.gnss_age_max_cycles) && !s->gnss_rejected;
    fsw_vec3_t b_orb_T;
    bool model_ok = false;
    ekf_catch_up(s, faults);
    if (gnss_new_ok) {
        s->r_prop_m = s->r_eci_m;
        s->v_prop_m_s = s->v_eci_m_s;
    } else if (gnss_fresh && s->orb_ok) {
        (void)fsw_orbit_propagate(&s->r_prop_m, &s->v_prop_m_s, fsw_time_span_s(s->elapsed_ms));
    }
    s->orb_ok = gnss_fresh && fsw_orbit_frame(&s->r_prop_m, &s->v_prop_m_s, &s->orb) == FSW_OK;
    if (s->orb_ok) {
        model_ok = ((s->cfg.field_model == (uint8_t)FSW_FIELD_MODEL_IGRF)
                        ? fsw_igrf_track_orb(&s->igrf, &s->orb, &s->v_prop_m_s, s->t_ms, &b_orb_T)
                        : fsw_field_orb(&s->cfg.field, &s->orb, s->t_ms, &b_orb_T)) == FSW_OK;
    }
    /* Calibrated, not low-passed: a filter lag would read as attitude error. */
    if (model_ok && s->mag_age == 0u && !s->mag_rejected) {
        (void)fsw_ekf_update(&s->ekf, &s->mag_last.b_cal_T, &b_orb_T, faults);
    }
    (void)fsw_ekf_get(&s->ekf, &s->ekf_out);
    s->q_body_orb = s->ekf_out.q_body_orb;
    s->rate_body_orb_rad_s = s->ekf_out.rate_body_orb_rad_s;
    if (!s->ekf_out.usable) {
        *faults |= FSW_FAULT_ATT_INVALID;
        return false;
    }
    return true;
}

static bool step_att(fsw_cycle_state_t *s, const fsw_cycle_in_t *in, uint32_t *faults)
{
    if (s->cfg.att_source == (uint8_t)FSW_ATT_SOURCE_EKF) {
        return step_att_ekf(s, faults);
    }
    step_att_truth(s, in, faults);
    if (!fresh(s->att_age, s->cfg.att_age_max_cycles)) {
        *faults |= FSW_FAULT_ATT_STALE;
        return false;
    }
    return !s->att_rejected;
}

static void step_gnss(fsw_cycle_state_t *s, const fsw_cycle_in_t *in, uint32_t *faults)
{
    if (in->gnss_new) {
        const fsw_real_t r = fsw_vec3_norm(&in->r_eci_m);
        const fsw_real_t v = fsw_vec3_norm(&in->v_eci_m_s);
        if (fsw_vec3_isfinite(&in->r_eci_m) && fsw_vec3_isfinite(&in->v_eci_m_s)
            && real_in(r, s->cfg.gnss_r_min_m, s->cfg.gnss_r_max_m)
            && real_in(v, s->cfg.gnss_v_min_m_s, s->cfg.gnss_v_max_m_s)) {
            s->r_eci_m = in->r_eci_m;
            s->v_eci_m_s = in->v_eci_m_s;
            s->gnss_age = 0u;
            s->gnss_rejected = false;
            return;
        }
        s->gnss_rejected = true;
        *faults |= FSW_FAULT_GNSS_INVALID;
    }
    s->gnss_age = age_next(s, s->gnss_age);
}

static void step_rel(fsw_cycle_state_t *s, const fsw_cycle_in_t *in, uint32_t *faults)
{
    if (in->rel_new) {
        if (fsw_vec3_isfinite(&in->rel_pos_m) && fsw_vec3_isfinite(&in->rel_vel_m_s)
            && fsw_vec3_norm(&in->rel_pos_m) <= s->cfg.rel_pos_max_m
            && fsw_vec3_norm(&in->rel_vel_m_s) <= s->cfg.rel_vel_max_m_s) {
            s->rel_pos_m = in->rel_pos_m;
            s->rel_vel_m_s = in->rel_vel_m_s;
            s->rel_age = 0u;
            s->rel_rejected = false;
            return;
        }
        s->rel_rejected = true;
        *faults |= FSW_FAULT_REL_INVALID;
    }
    s->rel_age = age_next(s, s->rel_age);
}

static fsw_real_t finite_or(fsw_real_t x, fsw_real_t fallback)
{
    return fsw_isfinite(x) ? x : fallback;
}

/* Target attitude for alpha: the guidance's (x_t = y_orb), or with pd_reduced
 * (implied by pd_law 1, which servoes alpha only) the member of the alpha
 * family nearest the attitude in use (docs/fsw-pd.md). */
static fsw_quat_t cycle_target(const fsw_cycle_state_t *s, fsw_real_t alpha_rad)
{
    fsw_quat_t q = fsw_guid_target_quat(alpha_rad);
    if (s->cfg.pd.reduced != 0u || s->cfg.pd.law == 1u) {
        (void)fsw_pd_nearest_target(alpha_rad, &s->q_body_orb, &q);
    }
    return q;
}

/* The coils' own limit, independent of the config: cfg.m_max_Am2 never
 * exceeds it (set and init refuse), so a command beyond it means the state
 * was corrupted (a bit flip in the config copy, a code path that skipped the
 * saturation). Clamped per axis, and reported. */
static void clamp_to_hardware(fsw_vec3_t *m_Am2, uint32_t *faults)
{
    static const fsw_real_t k_max_Am2[3] = {FSW_HW_TORQUER_MAX_X_AM2, FSW_HW_TORQUER_MAX_Y_AM2,
                                            FSW_HW_TORQUER_MAX_Z_AM2};
    int i;
    for (i = 0; i < 3; ++i) {
        if (m_Am2->v[i] > k_max_Am2[i]) {
            m_Am2->v[i] = k_max_Am2[i];
            *faults |= FSW_FAULT_ACT_LIMIT;
        } else if (m_Am2->v[i] < -k_max_Am2[i]) {
            m_Am2->v[i] = -k_max_Am2[i];
            *faults |= FSW_FAULT_ACT_LIMIT;
        }
    }
}

/* The controller of the effective mode: B-dot in DETUMBLE, the PD law in
 * ACQUIRE and FORMATION, zero in SAFE. Its faults are ORed into *faults. */
static fsw_vec3_t step_control(fsw_cycle_state_t *s, uint8_t mode, bool b_valid, bool dbdt_valid, bool att_valid,
                               const fsw_vec3_t *rate_ref, const fsw_quat_t *q_target, fsw_real_t omega0_rad_s,
                               uint32_t *faults)
{
    if (mode == (uint8_t)FSW_MODE_DETUMBLE) {
        fsw_bdot_in_t bi;
        fsw_bdot_out_t bo;
        bi.dbdt_T_s = s->mag_last.dbdt_T_s;
        bi.dbdt_valid = dbdt_valid;
        bi.b_T = s->mag_last.b_filt_T;
        bi.spin_ref_rad_s = *rate_ref;
        (void)fsw_bdot_step(&s->bdot, &bi, &bo);
        *faults |= bo.faults;
        return bo.dipole_Am2;
    }
    if (mode == (uint8_t)FSW_MODE_ACQUIRE || mode == (uint8_t)FSW_MODE_FORMATION) {
        fsw_pd_in_t pdi;
        fsw_pd_out_t po;
        pdi.b_body_T = s->mag_last.b_filt_T;
        pdi.b_valid = b_valid;
        pdi.q_body_orb = s->q_body_orb;
        pdi.rate_body_orb_rad_s = s->rate_body_orb_rad_s;
        pdi.att_valid = att_valid;
        pdi.q_target_orb = *q_target;
        pdi.omega0_rad_s = omega0_rad_s;
        (void)fsw_pd_step(&s->pd, &pdi, &po);
        *faults |= po.faults;
        return po.dipole_Am2;
    }
    return zero3();
}

/* Everything of *out but the dipole: mode, faults, attitudes, guidance and
 * EKF telemetry, each finite. */
static void fill_telemetry(const fsw_cycle_state_t *s, uint8_t mode, uint32_t faults, const fsw_quat_t *q_target,
                           fsw_real_t alpha_t, const fsw_guid_out_t *go, fsw_cycle_out_t *out)
{
    fsw_real_t a;
    out->mode = mode;
    out->faults = faults;
    out->q_target_orb = *q_target;
    out->q_est_orb = s->q_body_orb;
    out->rate_est_rad_s = s->rate_body_orb_rad_s;
    out->alpha_req_rad = finite_or(alpha_t, FSW_C(0.5) * FSW_PI);
    out->alpha_est_rad = fsw_guid_alpha_of_attitude(&s->q_body_orb, &a) ? a : FSW_C(0.0);
    out->c1_m = finite_or(go->c1_m, FSW_C(0.0));
    out->u_req_m_s2 = finite_or(go->u_req_m_s2, FSW_C(0.0));
    out->c1_raw_m = finite_or(go->c1_raw_m, FSW_C(0.0));
    out->guid_gain = finite_or(go->gain, FSW_C(1.0));
    out->guid_gain_updates = go->gain_updates;
    out->guid_mean_valid = go->mean_valid;
    if (s->cfg.att_source == (uint8_t)FSW_ATT_SOURCE_EKF) {
        out->ekf_status = s->ekf_out.status;
        out->ekf_sigma_att_rad = finite_or(s->ekf_out.sigma_att_max_rad, FSW_C(0.0));
    } else {
        out->ekf_status = 0u;
        out->ekf_sigma_att_rad = FSW_C(0.0);
    }
}

/* Slot mode (fsw_slots.h): the swarm slot law takes the place of the pair's C1 law in *go: its
 * alpha, and in telemetry c1_m = own C1 relative to the formation reference, c1_raw_m = the slot
 * error, u_req = the commanded own acceleration relative to the reference; mean_valid = in hold,
 * gain = the learned authority k. */
static void step_slots(fsw_cycle_state_t *s, const fsw_cycle_in_t *in, bool executing, fsw_guid_out_t *go)
{
    fsw_slots_in_t si;
    fsw_slots_out_t so;
    fsw_real_t omega = FSW_C(0.0), v = FSW_C(0.0);
    (void)fsw_guid_orbit_rates(s->guid.r_m, &omega, &v);
    si.t_ms = s->t_ms;
    si.isl_new = in->isl_new;
    si.dx_m = in->isl_dx_m;
    si.c1_m = in->isl_c1_m;
    si.age_s = in->isl_age_s;
    si.omega_rad_s = omega;
    si.u_max_m_s2 = fsw_guid_u_max(&s->cfg.guid, v);
    si.executing = executing;
    (void)fsw_slots_step(&s->slots, &si, &so);
    go->alpha_rad = fsw_guid_alpha_of_level(&s->cfg.guid, so.level);
    go->c1_m = so.c1_m;
    go->c1_raw_m = so.err_m;
    go->u_req_m_s2 = so.u_cmd_m_s2;
    go->u_cmd_m_s2 = so.u_cmd_m_s2;
    go->mean_valid = so.hold;
    go->gain = so.k;
    go->active = so.valid;
    go->saturated = false;
    go->faults = so.faults;      /* the pair's REL faults do not apply to a swarm node */
}

fsw_status_t fsw_cycle_step(fsw_cycle_state_t *s, const fsw_cycle_in_t *in, fsw_cycle_out_t *out)
{
    uint32_t faults = 0u;
    bool att_valid, b_valid, dbdt_valid, gnss_valid, rel_valid;
    fsw_guid_in_t gi;
    fsw_guid_out_t go;
    fsw_modes_in_t mi;
    fsw_modes_out_t mo;
    fsw_real_t alpha_t;
    fsw_quat_t q_target;
    fsw_vec3_t rate_ref;

    if (s == 0 || in == 0 || out == 0) {
        return FSW_ERR_NULL;
    }
    if (s->magic != CYCLE_MAGIC) {
        safe_out(out, FSW_FAULT_CONFIG);
        return FSW_ERR_CONFIG;
    }
    ++s->counter;

    step_time(s, in, &faults);
    step_mag(s, in, &faults);
    b_valid = fresh(s->mag_age, s->cfg.mag_age_max_cycles) && !s->mag_rejected;
    dbdt_valid = b_valid && s->mag_last.dbdt_valid;

    step_gnss(s, in, &faults);
    gnss_valid = fresh(s->gnss_age, s->cfg.gnss_age_max_cycles) && !s->gnss_rejected;
    if (!fresh(s->gnss_age, s->cfg.gnss_age_max_cycles)) {
        faults |= FSW_FAULT_GNSS_STALE;
    }

    att_valid = step_att(s, in, &faults);
    /* The motion every controller holds: the EKF source's roll (B-dot follows
     * it as a spin reference, law 1 as its roll reference), else rest. */
    rate_ref = zero3();
    rate_ref.v[2] = s->cfg.pd.alpha_roll_rate_rad_s;

    step_rel(s, in, &faults);
    rel_valid = fresh(s->rel_age, s->cfg.rel_age_max_cycles) && !s->rel_rejected;
    if (!fresh(s->rel_age, s->cfg.rel_age_max_cycles) && s->cfg.slots.enabled == 0u) {
        faults |= FSW_FAULT_REL_STALE;      /* a swarm node has no pair frames: fsw_slots judges its ISL */
    }

    /* Guidance runs in every mode so that C1 is always in telemetry and the
     * interval boundaries stay aligned. */
    gi.t_ms = s->t_ms;
    gi.rel_valid = rel_valid;
    gi.rel_pos_m = s->rel_pos_m;
    gi.rel_vel_m_s = s->rel_vel_m_s;
    gi.executing = s->modes.nominal == (uint8_t)FSW_MODE_FORMATION;   /* as of the last cycle */
    gi.r_valid = gnss_valid;
    gi.r_norm_m = fsw_vec3_norm(&s->r_eci_m);
    (void)fsw_guid_step(&s->guid, &gi, &go);
    if (s->cfg.slots.enabled != 0u) {
        step_slots(s, in, gi.executing, &go);
    }

    /* The mode decision uses the error to the target of the current nominal mode. */
    alpha_t = (s->modes.nominal == (uint8_t)FSW_MODE_FORMATION) ? go.alpha_rad : s->cfg.alpha_acq_rad;
    q_target = cycle_target(s, alpha_t);
    mi.dt_ms = s->elapsed_ms;
    mi.b_valid = b_valid;
    mi.dbdt_valid = dbdt_valid;
    mi.att_valid = att_valid;
    {
        const fsw_vec3_t dw = fsw_vec3_sub(&s->rate_body_orb_rad_s, &rate_ref);
        mi.rate_norm_rad_s = fsw_vec3_norm(&dw);
    }
    mi.att_err_rad = fsw_quat_angle_between(&s->q_body_orb, &q_target);
    (void)fsw_modes_step(&s->modes, &mi, &mo);
    if (mo.changed) {
        alpha_t = (mo.nominal == (uint8_t)FSW_MODE_FORMATION) ? go.alpha_rad : s->cfg.alpha_acq_rad;
        q_target = cycle_target(s, alpha_t);
    }

    out->dipole_Am2 = step_control(s, mo.mode, b_valid, dbdt_valid, att_valid, &rate_ref, &q_target,
                                   go.omega_rad_s, &faults);
    faults |= go.faults;

    /* Last line of defence: nothing non-finite or beyond the torquers leaves. */
    if (!fsw_vec3_isfinite(&out->dipole_Am2)) {
        out->dipole_Am2 = zero3();
    }
    (void)fsw_vec3_saturate_axis(&out->dipole_Am2, s->cfg.m_max_Am2, &out->dipole_Am2);
    clamp_to_hardware(&out->dipole_Am2, &faults);
    if (s->cfg.att_source == (uint8_t)FSW_ATT_SOURCE_EKF) {
        /* Prior of the next cycle: the dipole held over exactly this period. */
        (void)fsw_ekf_predict(&s->ekf, &out->dipole_Am2, s->orb_ok ? &s->orb : NULL,
                              fsw_time_span_s(s->period_ms), &faults);
    }

    fill_telemetry(s, mo.mode, faults, &q_target, alpha_t, &go, out);
    return FSW_OK;
}
