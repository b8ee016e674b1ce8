/* One flight cycle (fsw_cycle.h), in the order it runs: mission time ->
 * magnetometer -> GNSS -> attitude (truth frames | EKF) -> relative state ->
 * guidance -> target -> mode manager -> B-dot | PD | zero -> limits ->
 * (EKF predict) -> outputs. The inputs' checks are in fsw_inputs.c, the EKF's
 * orbit and field glue in fsw_nav_glue.c, the config in fsw_cycle_config.c.
 * Every module status reaches out->faults (docs/fsw-cycle.md, "Statuses and
 * faults"). */
#include "fsw_cycle_parts.h"
#include "fsw_math.h"
#include "fsw_libm.h"
#include "fsw_hw.h"

#define CYCLE_MAGIC 0x4359434cu /* "CYCL" */

static fsw_vec3_t zero3(void)
{
    return fsw_vec3(FSW_C(0.0), FSW_C(0.0), FSW_C(0.0));
}

uint32_t fsw_cycle_fault_of(fsw_status_t st, uint32_t fault)
{
    return (st == FSW_OK) ? 0u : fault;
}

/* A controller's status: FSW_ERR_INPUT is reported in its own faults (which
 * input), anything else not FSW_OK is a state it cannot run on. */
static uint32_t fault_of_controller(fsw_status_t st, uint32_t module_faults)
{
    return (st == FSW_OK || st == FSW_ERR_INPUT) ? module_faults : (module_faults | (uint32_t)FSW_FAULT_CONFIG);
}

/* The energy-decay estimator believes what the guidance believes: its
 * density, drag coefficient, mass and box areas. Initialised with its
 * defaults for every other configuration so that the state is always
 * defined; stepped only with gain_learn = 2, which needs the box law. */
static fsw_status_t dragest_init(fsw_dragest_state_t *d, const fsw_guid_config_t *g)
{
    fsw_dragest_config_t dc;
    (void)fsw_dragest_config_default(&dc);
    if (g->gain_learn != 2u) {
        return fsw_dragest_init(d, &dc);
    }
    dc.rho_kg_m3 = g->rho_kg_m3;
    dc.Ca = g->Ca;
    dc.mass_kg = g->mass_kg;
    dc.area_cos_m2 = g->area_cos_m2;
    dc.area_sin_m2 = g->area_sin_m2;
    dc.k_min = g->gain_min;
    dc.k_max = g->gain_max;
    return fsw_dragest_init(d, &dc);
}

fsw_status_t fsw_cycle_init(fsw_cycle_state_t *s, const fsw_cycle_config_t *cfg)
{
    fsw_cycle_config_t c;
    if (s == 0 || cfg == 0) {
        return FSW_ERR_NULL;
    }
    s->magic = 0u;
    c = *cfg;
    if (fsw_cycle_derive(&c) != FSW_OK || fsw_cycle_config_check(&c) != FSW_OK
        || fsw_magfilter_init(&s->mag, &c.mag) != FSW_OK
        || fsw_bdot_init(&s->bdot, &c.bdot) != FSW_OK
        || fsw_pd_init(&s->pd, &c.pd) != FSW_OK
        || fsw_guid_init(&s->guid, &c.guid) != FSW_OK
        || fsw_modes_init(&s->modes, &c.modes) != FSW_OK
        || fsw_igrf_init(&s->igrf, &c.igrf) != FSW_OK
        || fsw_ekf_init(&s->ekf, &c.ekf) != FSW_OK
        || fsw_slots_init(&s->slots, &c.slots) != FSW_OK
        || dragest_init(&s->dragest, &c.guid) != FSW_OK
        || fsw_time_ms_of_s_exact(c.dt_s, &s->period_ms) != FSW_OK
        || fsw_time_ms_of_s(c.ekf.dt_max_s, &s->ekf_step_max_ms) != FSW_OK || s->ekf_step_max_ms == 0u) {
        return FSW_ERR_CONFIG;
    }
    s->cfg = c;
    s->counter = 0u;
    fsw_inputs_reset(s);
    s->orb_ok = false;
    s->r_prop_m = zero3();
    s->v_prop_m_s = zero3();
    s->rho_axis = zero3();
    s->rho_axis_t_ms = 0u;
    s->rho_t_ms = 0u;
    s->rho_axis_ok = false;
    s->rho_done = false;
    if (fsw_nav_get(s) != FSW_OK) {
        return FSW_ERR_CONFIG;
    }
    s->magic = CYCLE_MAGIC;
    return FSW_OK;
}

static void safe_out(fsw_cycle_out_t *out, uint32_t faults)
{
    out->dipole_Am2 = zero3();
    out->mode = (uint8_t)FSW_MODE_SAFE;
    out->faults = faults;
    out->q_target_orb = fsw_target_quat(FSW_C(0.5) * FSW_PI);
    out->q_est_orb = fsw_quat_identity();
    out->rate_est_rad_s = zero3();
    out->rate_ref_rad_s = zero3();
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

static fsw_real_t finite_or(fsw_real_t x, fsw_real_t fallback)
{
    return fsw_isfinite(x) ? x : fallback;
}

/* Slot mode (fsw_slots.h): the swarm slot law takes the place of the pair's C1 law in *go: its
 * alpha, and in telemetry c1_m = own C1 relative to the formation reference, c1_raw_m = the slot
 * error, u_req = the commanded own acceleration relative to the reference; mean_valid = in hold,
 * gain = the learned authority k. The pair's REL faults do not apply to a swarm node: its own are. */
static void step_slots(fsw_cycle_state_t *s, const fsw_cycle_in_t *in, bool executing, fsw_guid_out_t *go,
                       uint32_t *faults)
{
    fsw_slots_in_t si;
    fsw_slots_out_t so;
    fsw_real_t omega = FSW_C(0.0), v = FSW_C(0.0);
    /* the guidance keeps its radius in range (nominal until GNSS); beyond it the nominal is used */
    *faults |= fsw_cycle_fault_of(fsw_guid_orbit_rates(s->guid.r_m, &omega, &v), FSW_FAULT_GNSS_INVALID);
    si.t_ms = s->t_ms;
    si.isl_new = in->isl_new;
    si.dx_m = in->isl_dx_m;
    si.c1_m = in->isl_c1_m;
    si.age_s = in->isl_age_s;
    si.omega_rad_s = omega;
    si.u_max_m_s2 = fsw_guid_u_max(&s->cfg.guid, v);
    si.executing = executing;
    *faults |= fsw_cycle_fault_of(fsw_slots_step(&s->slots, &si, &so), FSW_FAULT_CONFIG);
    go->alpha_rad = fsw_guid_alpha_of_level(&s->cfg.guid, so.level);
    go->c1_m = so.c1_m;
    go->c1_raw_m = so.err_m;
    go->u_req_m_s2 = so.u_cmd_m_s2;
    go->u_cmd_m_s2 = so.u_cmd_m_s2;
    go->mean_valid = so.hold;
    go->gain = so.k;
    go->active = so.valid;
    go->saturated = false;
    go->faults = so.faults;
}

/* Guidance runs in every mode so that C1 is always in telemetry and the
 * interval boundaries stay aligned. */
static void step_dragest(fsw_cycle_state_t *s, const fsw_inputs_valid_t *v, bool att_valid,
                         fsw_guid_in_t *gi, uint32_t *faults)
{
    fsw_dragest_in_t di;
    fsw_dragest_out_t dout;
    fsw_real_t omega, vc, a;
    (void)fsw_guid_orbit_rates(fsw_vec3_norm(&s->r_eci_m), &omega, &vc);
    di.t_ms = s->t_ms;
    di.fix_new = v->gnss_new;
    di.r_eci_m = s->r_eci_m;
    di.v_eci_m_s = s->v_eci_m_s;
    di.att_valid = att_valid && fsw_target_alpha_of_attitude(&s->q_body_orb, &a);
    di.alpha_rad = di.att_valid ? a : FSW_C(0.0);
    di.period_s = FSW_C(2.0) * FSW_PI / omega;
    *faults |= fsw_cycle_fault_of(fsw_dragest_step(&s->dragest, &di, &dout), FSW_FAULT_CONFIG) | dout.faults;
    gi->gain_ext_valid = dout.valid;
    gi->gain_ext = dout.k;
}

static void step_guidance(fsw_cycle_state_t *s, const fsw_cycle_in_t *in, const fsw_inputs_valid_t *v,
                          bool att_valid, fsw_guid_out_t *go, uint32_t *faults)
{
    fsw_guid_in_t gi;
    gi.t_ms = s->t_ms;
    gi.rel_valid = v->rel;
    gi.rel_pos_m = s->rel_pos_m;
    gi.rel_vel_m_s = s->rel_vel_m_s;
    gi.executing = s->modes.nominal == (uint8_t)FSW_MODE_FORMATION;   /* as of the last cycle */
    gi.r_valid = v->gnss;
    gi.r_norm_m = fsw_vec3_norm(&s->r_eci_m);
    gi.gain_ext_valid = false;
    gi.gain_ext = FSW_C(1.0);
    if (s->cfg.guid.gain_learn == 2u) {
        step_dragest(s, v, att_valid, &gi, faults);
    }
    *faults |= fsw_cycle_fault_of(fsw_guid_step(&s->guid, &gi, go), FSW_FAULT_CONFIG);
    if (s->cfg.guid.gain_learn == 2u) {
        go->gain_updates = s->dragest.updates;
    }
    if (s->cfg.slots.enabled != 0u) {
        step_slots(s, in, gi.executing, go, faults);
    }
}

/* Target attitude of a nominal mode (fsw_target.h): alpha_acq unless
 * FORMATION, then the guidance's. pd_reduced, implied by pd_law 1 (which
 * servoes alpha only), flies the nearest member of the alpha family; when the
 * attitude in use cannot give one, the canonical target is flown and
 * FSW_FAULT_ATT_INVALID raised. */
static fsw_quat_t cycle_target(const fsw_cycle_state_t *s, uint8_t nominal, const fsw_guid_out_t *go,
                               fsw_real_t *alpha_rad, uint32_t *faults)
{
    fsw_quat_t q;
    *alpha_rad = (nominal == (uint8_t)FSW_MODE_FORMATION) ? go->alpha_rad : s->cfg.alpha_acq_rad;
    *faults |= fsw_cycle_fault_of(fsw_target_select(*alpha_rad, s->cfg.pd.reduced != 0u || s->cfg.pd.law == 1u,
                                                    &s->q_body_orb, &q),
                                  FSW_FAULT_ATT_INVALID);
    return q;
}

/* The mode decision uses the error to the target of the current nominal
 * mode and the rate relative to the motion reference; a non-finite rate or
 * error (FSW_ERR_INPUT: no advance) is the attitude's. On a change of the
 * nominal mode the target follows. */
static void step_modes(fsw_cycle_state_t *s, const fsw_inputs_valid_t *v, bool att_valid, const fsw_vec3_t *rate_ref,
                       const fsw_guid_out_t *go, fsw_modes_out_t *mo, fsw_quat_t *q_target, fsw_real_t *alpha_t,
                       uint32_t *faults)
{
    fsw_modes_in_t mi;
    fsw_status_t st;
    const fsw_vec3_t dw = fsw_vec3_sub(&s->rate_body_orb_rad_s, rate_ref);
    *q_target = cycle_target(s, s->modes.nominal, go, alpha_t, faults);
    mi.dt_ms = s->elapsed_ms;
    mi.b_valid = v->b;
    mi.dbdt_valid = v->dbdt;
    mi.att_valid = att_valid;
    mi.rate_norm_rad_s = fsw_vec3_norm(&dw);
    mi.att_err_rad = fsw_quat_angle_between(&s->q_body_orb, q_target);
    st = fsw_modes_step(&s->modes, &mi, mo);
    *faults |= fsw_cycle_fault_of(st, (st == FSW_ERR_INPUT) ? (uint32_t)FSW_FAULT_ATT_INVALID
                                                             : (uint32_t)FSW_FAULT_CONFIG);
    if (mo->changed) {
        *q_target = cycle_target(s, mo->nominal, go, alpha_t, faults);
    }
}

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
 * ACQUIRE and FORMATION, zero in SAFE. Its faults are ORed into *faults; each
 * reports a refused input in its own faults (FSW_ERR_INPUT), and a state
 * that is not initialised as FSW_FAULT_CONFIG. */
static fsw_vec3_t step_control(fsw_cycle_state_t *s, uint8_t mode, const fsw_inputs_valid_t *v, bool att_valid,
                               const fsw_vec3_t *rate_ref, const fsw_quat_t *q_target, fsw_real_t omega0_rad_s,
                               uint32_t *faults)
{
    if (mode == (uint8_t)FSW_MODE_DETUMBLE) {
        fsw_bdot_in_t bi;
        fsw_bdot_out_t bo;
        fsw_status_t st;
        bi.dbdt_T_s = s->mag_last.dbdt_T_s;
        bi.dbdt_valid = v->dbdt;
        bi.b_T = s->mag_last.b_filt_T;
        bi.spin_ref_rad_s = *rate_ref;
        st = fsw_bdot_step(&s->bdot, &bi, &bo);
        *faults |= fault_of_controller(st, bo.faults);
        return bo.dipole_Am2;
    }
    if (mode == (uint8_t)FSW_MODE_ACQUIRE || mode == (uint8_t)FSW_MODE_FORMATION) {
        fsw_pd_in_t pdi;
        fsw_pd_out_t po;
        fsw_status_t st;
        pdi.b_body_T = s->mag_last.b_filt_T;
        pdi.b_valid = v->b;
        pdi.q_body_orb = s->q_body_orb;
        pdi.rate_body_orb_rad_s = s->rate_body_orb_rad_s;
        pdi.att_valid = att_valid;
        pdi.q_target_orb = *q_target;
        pdi.omega0_rad_s = omega0_rad_s;
        pdi.rate_ref_rad_s = *rate_ref;
        st = fsw_pd_step(&s->pd, &pdi, &po);
        *faults |= fault_of_controller(st, po.faults);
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
    out->alpha_est_rad = fsw_target_alpha_of_attitude(&s->q_body_orb, &a) ? a : FSW_C(0.0);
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

fsw_status_t fsw_cycle_step(fsw_cycle_state_t *s, const fsw_cycle_in_t *in, fsw_cycle_out_t *out)
{
    uint32_t faults = 0u;
    fsw_inputs_valid_t v;
    bool att_valid;
    fsw_guid_out_t go;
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

    fsw_inputs_time(s, in, &faults);
    fsw_inputs_mag(s, in, &v, &faults);
    fsw_inputs_gnss(s, in, &v, &faults);
    att_valid = (s->cfg.att_source == (uint8_t)FSW_ATT_SOURCE_EKF) ? fsw_nav_attitude(s, &v, &faults)
                                                                     : fsw_inputs_att_truth(s, in, &faults);
    fsw_inputs_rel(s, in, &v, &faults);
    /* The motion every controller holds: the EKF source's roll (B-dot follows
     * it as a spin reference, law 1 as its roll reference), else rest; the
     * modes measure rates from it, and FORMATION near alpha 0 may fly rest
     * instead (fsw_cycle_roll_ref). */
    rate_ref = fsw_cycle_motion_ref(&s->cfg);

    step_guidance(s, in, &v, att_valid, &go, &faults);
    step_modes(s, &v, att_valid, &rate_ref, &go, &mo, &q_target, &alpha_t, &faults);
    fsw_cycle_roll_ref(&s->cfg, mo.mode, alpha_t, &rate_ref);
    out->dipole_Am2 = step_control(s, mo.mode, &v, att_valid, &rate_ref, &q_target, go.omega_rad_s, &faults);
    faults |= go.faults;

    /* Last line of defence: nothing non-finite or beyond the torquers leaves. */
    if (!fsw_vec3_isfinite(&out->dipole_Am2)) {
        out->dipole_Am2 = zero3();
    }
    if (fsw_vec3_saturate_axis(&out->dipole_Am2, s->cfg.m_max_Am2, &out->dipole_Am2)) {
        faults |= FSW_FAULT_CTRL_SAT;
    }
    clamp_to_hardware(&out->dipole_Am2, &faults);
    if (s->cfg.att_source == (uint8_t)FSW_ATT_SOURCE_EKF) {
        fsw_nav_predict(s, &out->dipole_Am2, &faults);
    }

    fill_telemetry(s, mo.mode, faults, &q_target, alpha_t, &go, out);
    out->rate_ref_rad_s = rate_ref;
    return FSW_OK;
}
