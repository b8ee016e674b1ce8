/* Node core: frames -> fsw_cycle_in_t -> one fsw_cycle_step -> reply frames
 * (fsw_node.h; fault table in docs/icd.md). */
#include "fsw_node.h"

#include <stddef.h>
#include <string.h>

/* Bits of fsw_node_t.have: which sensor frames arrived since the last cycle. */
enum {
    HAVE_MAG = 1u << 0,
    HAVE_GNSS_POS = 1u << 1,
    HAVE_GNSS_VEL = 1u << 2,
    HAVE_REL_POS = 1u << 3,
    HAVE_REL_VEL = 1u << 4,
    HAVE_ATT_Q = 1u << 5,
    HAVE_ATT_RATE = 1u << 6,
    HAVE_ISL = 1u << 7
};

#define MAG_STATUS_OK 0u

static const char *const k_counter_name[FSW_NODE_N_COUNTERS] = {
    "rx_frames", "accepted", "ignored", "bad_length", "unknown_id", "bad_range", "counter_jump",
    "duplicate_tick", "stale_sensor", "missing_sensor", "duplicate_sensor", "sensor_invalid",
    "cycles", "cycle_errors", "tx_frames", "tx_errors", "tx_clamped", "time_faults", "act_limited"
};

static const size_t k_counter_off[FSW_NODE_N_COUNTERS] = {
    offsetof(fsw_node_counters_t, rx_frames), offsetof(fsw_node_counters_t, accepted),
    offsetof(fsw_node_counters_t, ignored), offsetof(fsw_node_counters_t, bad_length),
    offsetof(fsw_node_counters_t, unknown_id), offsetof(fsw_node_counters_t, bad_range),
    offsetof(fsw_node_counters_t, counter_jump), offsetof(fsw_node_counters_t, duplicate_tick),
    offsetof(fsw_node_counters_t, stale_sensor), offsetof(fsw_node_counters_t, missing_sensor),
    offsetof(fsw_node_counters_t, duplicate_sensor), offsetof(fsw_node_counters_t, sensor_invalid),
    offsetof(fsw_node_counters_t, cycles), offsetof(fsw_node_counters_t, cycle_errors),
    offsetof(fsw_node_counters_t, tx_frames), offsetof(fsw_node_counters_t, tx_errors),
    offsetof(fsw_node_counters_t, tx_clamped), offsetof(fsw_node_counters_t, time_faults),
    offsetof(fsw_node_counters_t, act_limited)
};

const char *fsw_node_counter_name(uint32_t index)
{
    return (index < FSW_NODE_N_COUNTERS) ? k_counter_name[index] : NULL;
}

uint32_t fsw_node_counter_value(const fsw_node_counters_t *c, uint32_t index)
{
    uint32_t v;
    if (c == NULL || index >= FSW_NODE_N_COUNTERS) {
        return 0u;
    }
    memcpy(&v, (const uint8_t *)c + k_counter_off[index], sizeof(v));
    return v;
}

fsw_status_t fsw_node_init(fsw_node_t *n, uint8_t node_id, fsw_node_pacing_t pacing,
                           const fsw_cycle_config_t *cfg, const fsw_can_port_t *port)
{
    fsw_status_t st;
    if (n == NULL || cfg == NULL || port == NULL) {
        return FSW_ERR_NULL;
    }
    memset(n, 0, sizeof(*n));
    if (port->send == NULL || port->recv == NULL) {
        return FSW_ERR_NULL;
    }
    if (node_id < 1u || node_id > FSW_CAN_NODE_MAX || cfg->node_id != node_id
        || (pacing != FSW_NODE_LOCKSTEP && pacing != FSW_NODE_FREE_RUN)) {
        return FSW_ERR_CONFIG;
    }
    n->port = *port;
    n->pacing = (uint8_t)pacing;
    st = fsw_cycle_init(&n->cycle, cfg);
    if (st != FSW_OK) {
        return st;
    }
    n->node_id = node_id;
    return FSW_OK;
}

static void send_frame(fsw_node_t *n, const fsw_can_frame_t *f, fsw_status_t pack_status)
{
    if (pack_status == FSW_ERR_RANGE) {
        n->counters.tx_clamped++;
    }
    if (n->port.send(n->port.ctx, f) == FSW_OK) {
        n->counters.tx_frames++;
    } else {
        n->counters.tx_errors++;
    }
}

/* DIPOLE then the five TLM frames, all carrying `counter`. A value out of its
 * signal's range is clamped by the codec and the frame still goes out: the
 * harness must always get a complete answer. */
static void send_reply(fsw_node_t *n, uint32_t counter, const fsw_cycle_out_t *o)
{
    fsw_can_frame_t f;
    fsw_can_dipole_t d;
    fsw_can_tlm_status_t ts;
    fsw_can_tlm_guid_t tg;
    fsw_can_tlm_q_target_t tq;
    fsw_can_tlm_q_est_t te;
    fsw_can_tlm_rate_t tr;
    fsw_can_tlm_guid2_t t2;
    const uint8_t c8 = (uint8_t)(counter & 0xFFu);
    fsw_status_t st;

    d.m_x_Am2 = o->dipole_Am2.v[0];
    d.m_y_Am2 = o->dipole_Am2.v[1];
    d.m_z_Am2 = o->dipole_Am2.v[2];
    d.counter = (uint16_t)(counter & 0xFFFFu);
    st = fsw_codec_pack_dipole(&d, n->node_id, &f);
    send_frame(n, &f, st);

    ts.counter = c8;
    ts.mode = o->mode;
    ts.ekf_status = o->ekf_status;
    ts.faults = o->faults & FSW_CAN_TLM_STATUS_FAULTS_MAX;
    ts.alpha_req_rad = o->alpha_req_rad;
    ts.alpha_est_rad = o->alpha_est_rad;
    st = fsw_codec_pack_tlm_status(&ts, n->node_id, &f);
    send_frame(n, &f, st);

    tg.counter = c8;
    tg.c1_m = o->c1_m;
    tg.u_req_m_s2 = o->u_req_m_s2;
    tg.ekf_sigma_att_rad = o->ekf_sigma_att_rad;
    st = fsw_codec_pack_tlm_guid(&tg, n->node_id, &f);
    send_frame(n, &f, st);

    tq.counter = c8;
    tq.qt_x = o->q_target_orb.x;
    tq.qt_y = o->q_target_orb.y;
    tq.qt_z = o->q_target_orb.z;
    tq.qt_w = o->q_target_orb.w;
    st = fsw_codec_pack_tlm_q_target(&tq, n->node_id, &f);
    send_frame(n, &f, st);

    te.counter = c8;
    te.qe_x = o->q_est_orb.x;
    te.qe_y = o->q_est_orb.y;
    te.qe_z = o->q_est_orb.z;
    te.qe_w = o->q_est_orb.w;
    st = fsw_codec_pack_tlm_q_est(&te, n->node_id, &f);
    send_frame(n, &f, st);

    tr.counter = c8;
    tr.we_x_rad_s = o->rate_est_rad_s.v[0];
    tr.we_y_rad_s = o->rate_est_rad_s.v[1];
    tr.we_z_rad_s = o->rate_est_rad_s.v[2];
    /* Modular: the ground differences successive frames (one event per cycle at most). */
    tr.act_limit_count = (uint8_t)(n->counters.act_limited & FSW_CAN_TLM_RATE_ACT_LIMIT_COUNT_MAX);
    st = fsw_codec_pack_tlm_rate(&tr, n->node_id, &f);
    send_frame(n, &f, st);

    t2.counter = c8;
    t2.gain = o->guid_gain;
    t2.c1_raw_m = o->c1_raw_m;
    t2.gain_updates = (uint16_t)((o->guid_gain_updates > FSW_CAN_TLM_GUID2_GAIN_UPDATES_MAX)
                                     ? FSW_CAN_TLM_GUID2_GAIN_UPDATES_MAX : o->guid_gain_updates);
    t2.mean_valid = o->guid_mean_valid ? 1u : 0u;
    st = fsw_codec_pack_tlm_guid2(&t2, n->node_id, &f);
    send_frame(n, &f, st);
}

/* A pair (position + velocity, attitude + rate) is used only whole: half a
 * state would mix this cycle's and an older sample in the cycle. */
static bool take_pair(fsw_node_t *n, uint16_t a, uint16_t b)
{
    const uint16_t both = (uint16_t)(a | b);
    const uint16_t got = (uint16_t)(n->have & both);
    if (got == both) {
        return true;
    }
    if (got != 0u) {
        n->counters.missing_sensor++;
        n->pending_faults |= FSW_FAULT_CAN_MISSING;
    }
    return false;
}

static void run_cycle(fsw_node_t *n, uint32_t counter, fsw_time_ms_t t_ms, bool check_mag_counter)
{
    fsw_cycle_in_t in = n->in;
    fsw_cycle_out_t out;

    in.t_ms = t_ms;
    in.mag_new = false;
    if ((n->have & HAVE_MAG) == 0u) {
        n->counters.missing_sensor++;
        n->pending_faults |= FSW_FAULT_CAN_MISSING;
    } else if (check_mag_counter && n->mag_counter != (uint8_t)(counter & 0xFFu)) {
        n->counters.stale_sensor++;
        n->pending_faults |= FSW_FAULT_CAN_COUNTER;
    } else if (n->mag_status != MAG_STATUS_OK) {
        n->counters.sensor_invalid++;
    } else {
        in.mag_new = true;
    }
    in.gnss_new = take_pair(n, HAVE_GNSS_POS, HAVE_GNSS_VEL);
    in.rel_new = take_pair(n, HAVE_REL_POS, HAVE_REL_VEL);
    in.att_new = take_pair(n, HAVE_ATT_Q, HAVE_ATT_RATE);
    in.isl_new = false;
    if ((n->have & HAVE_ISL) != 0u) {
        if (check_mag_counter && n->isl_counter != (uint8_t)(counter & 0xFFu)) {
            n->counters.stale_sensor++;     /* a late or replayed link frame: dropped */
            n->pending_faults |= FSW_FAULT_CAN_COUNTER;
        } else {
            in.isl_new = true;
        }
    }
    n->have = 0u;

    n->counters.cycles++;
    if (fsw_cycle_step(&n->cycle, &in, &out) != FSW_OK) {
        /* fsw_cycle_step still wrote its fallback (zero dipole, SAFE) unless a
         * pointer was NULL, which cannot happen here; send what it wrote. */
        n->counters.cycle_errors++;
    }
    if ((out.faults & (uint32_t)FSW_FAULT_TIME) != 0u) {
        n->counters.time_faults++;
    }
    if ((out.faults & (uint32_t)FSW_FAULT_ACT_LIMIT) != 0u) {
        n->counters.act_limited++;
    }
    out.faults |= n->pending_faults;
    n->pending_faults = 0u;
    n->last_out = out;
    send_reply(n, counter, &out);
}

static fsw_status_t bad_frame(fsw_node_t *n, uint32_t *counter)
{
    (*counter)++;
    n->pending_faults |= FSW_FAULT_CAN_BAD_FRAME;
    return FSW_ERR_INPUT;
}

static void collect(fsw_node_t *n, uint16_t bit)
{
    if ((n->have & bit) != 0u) {
        n->counters.duplicate_sensor++;
    }
    n->have = (uint16_t)(n->have | bit);
    n->counters.accepted++;
}

static fsw_status_t handle_tick(fsw_node_t *n, const fsw_can_frame_t *f)
{
    fsw_can_tick_t t;
    if (n->pacing != FSW_NODE_LOCKSTEP) {
        n->counters.ignored++;
        return FSW_OK;
    }
    if (fsw_codec_unpack_tick(f, &t) != FSW_OK) {
        return bad_frame(n, &n->counters.bad_range);
    }
    if (n->have_tick && t.counter == n->last_counter) {
        /* A repeated tick (a retransmission or a replay) must not run the
         * cycle twice; its sensor frames go with it. */
        n->counters.duplicate_tick++;
        n->pending_faults |= FSW_FAULT_CAN_COUNTER;
        n->have = 0u;
        return FSW_ERR_INPUT;
    }
    if (n->have_tick && t.counter != ((n->last_counter + 1u) & FSW_CAN_TICK_COUNTER_MAX)) {
        /* Missed or reordered ticks: run this one anyway and resynchronise,
         * the harness is the master of time. The counter is modular: its
         * wrap is the expected successor, not a jump. */
        n->counters.counter_jump++;
        n->pending_faults |= FSW_FAULT_CAN_COUNTER;
    }
    n->counters.accepted++;
    n->have_tick = true;
    n->last_counter = t.counter;
    run_cycle(n, t.counter, t.t_ms, true);
    return FSW_OK;
}

/* ISL_SLOT (swarm slot guidance): the link's relative state of this satellite. */
static fsw_status_t take_isl(fsw_node_t *n, const fsw_can_frame_t *f)
{
    fsw_can_isl_slot_t m;
    const fsw_status_t st = fsw_codec_unpack_isl_slot(f, &m);
    if (st == FSW_OK) {
        n->in.isl_dx_m = m.dx_m;
        n->in.isl_c1_m = m.c1_m;
        n->in.isl_age_s = m.age_s;
        n->isl_counter = m.counter;
        collect(n, HAVE_ISL);
    }
    return st;
}

static fsw_status_t handle_sensor(fsw_node_t *n, fsw_can_msg_t msg, const fsw_can_frame_t *f)
{
    fsw_status_t st = FSW_OK;
    switch (msg) {
    case FSW_CAN_MSG_MAG: {
        fsw_can_mag_t m;
        st = fsw_codec_unpack_mag(f, &m);
        if (st == FSW_OK) {
            n->in.mag_body_T.v[0] = m.b_x_T;
            n->in.mag_body_T.v[1] = m.b_y_T;
            n->in.mag_body_T.v[2] = m.b_z_T;
            n->mag_status = m.status;
            n->mag_counter = m.counter;
            collect(n, HAVE_MAG);
        }
        break;
    }
    case FSW_CAN_MSG_ISL_SLOT:
        st = take_isl(n, f);
        break;
    case FSW_CAN_MSG_GNSS_POS: {
        fsw_can_gnss_pos_t m;
        st = fsw_codec_unpack_gnss_pos(f, &m);
        if (st == FSW_OK) {
            n->in.r_eci_m.v[0] = m.r_x_m;
            n->in.r_eci_m.v[1] = m.r_y_m;
            n->in.r_eci_m.v[2] = m.r_z_m;
            collect(n, HAVE_GNSS_POS);
        }
        break;
    }
    case FSW_CAN_MSG_GNSS_VEL: {
        fsw_can_gnss_vel_t m;
        st = fsw_codec_unpack_gnss_vel(f, &m);
        if (st == FSW_OK) {
            n->in.v_eci_m_s.v[0] = m.v_x_m_s;
            n->in.v_eci_m_s.v[1] = m.v_y_m_s;
            n->in.v_eci_m_s.v[2] = m.v_z_m_s;
            collect(n, HAVE_GNSS_VEL);
        }
        break;
    }
    case FSW_CAN_MSG_REL_POS: {
        fsw_can_rel_pos_t m;
        st = fsw_codec_unpack_rel_pos(f, &m);
        if (st == FSW_OK) {
            n->in.rel_pos_m.v[0] = m.rel_x_m;
            n->in.rel_pos_m.v[1] = m.rel_y_m;
            n->in.rel_pos_m.v[2] = m.rel_z_m;
            collect(n, HAVE_REL_POS);
        }
        break;
    }
    case FSW_CAN_MSG_REL_VEL: {
        fsw_can_rel_vel_t m;
        st = fsw_codec_unpack_rel_vel(f, &m);
        if (st == FSW_OK) {
            n->in.rel_vel_m_s.v[0] = m.rel_vx_m_s;
            n->in.rel_vel_m_s.v[1] = m.rel_vy_m_s;
            n->in.rel_vel_m_s.v[2] = m.rel_vz_m_s;
            collect(n, HAVE_REL_VEL);
        }
        break;
    }
    case FSW_CAN_MSG_ATT_Q: {
        fsw_can_att_q_t m;
        st = fsw_codec_unpack_att_q(f, &m);
        if (st == FSW_OK) {
            n->in.q_body_orb.x = m.q_x;
            n->in.q_body_orb.y = m.q_y;
            n->in.q_body_orb.z = m.q_z;
            n->in.q_body_orb.w = m.q_w;
            collect(n, HAVE_ATT_Q);
        }
        break;
    }
    case FSW_CAN_MSG_ATT_RATE: {
        fsw_can_att_rate_t m;
        st = fsw_codec_unpack_att_rate(f, &m);
        if (st == FSW_OK) {
            n->in.rate_body_orb_rad_s.v[0] = m.w_x_rad_s;
            n->in.rate_body_orb_rad_s.v[1] = m.w_y_rad_s;
            n->in.rate_body_orb_rad_s.v[2] = m.w_z_rad_s;
            collect(n, HAVE_ATT_RATE);
        }
        break;
    }
    default:
        return bad_frame(n, &n->counters.unknown_id);
    }
    /* Shape was checked by the caller, so any unpack error is a range error;
     * the whole frame is dropped (a clamped sensor value would be a lie). */
    return (st == FSW_OK) ? FSW_OK : bad_frame(n, &n->counters.bad_range);
}

fsw_status_t fsw_node_handle(fsw_node_t *n, const fsw_can_frame_t *f)
{
    fsw_can_msg_t msg = FSW_CAN_MSG_TICK;
    fsw_codec_id_class_t cls;
    uint8_t dest;
    if (n == NULL || f == NULL) {
        return FSW_ERR_NULL;
    }
    n->counters.rx_frames++;
    cls = fsw_codec_classify(f, &msg);
    dest = FSW_CAN_NODE_OF(f->id);
    if (n->node_id == 0u || cls == FSW_CODEC_ID_FOREIGN
        || (dest != n->node_id && dest != FSW_CAN_NODE_BROADCAST)) {
        n->counters.ignored++;
        return FSW_OK;
    }
    if (cls == FSW_CODEC_ID_UNKNOWN_TYPE || !fsw_codec_from_harness(msg)
        || (dest == FSW_CAN_NODE_BROADCAST && msg != FSW_CAN_MSG_TICK)) {
        return bad_frame(n, &n->counters.unknown_id);
    }
    if ((f->flags & FSW_CAN_FRAME_RTR) != 0u || f->dlc != FSW_CAN_DLC) {
        return bad_frame(n, &n->counters.bad_length);
    }
    if (msg == FSW_CAN_MSG_TICK) {
        return handle_tick(n, f);
    }
    return handle_sensor(n, msg, f);
}

uint32_t fsw_node_poll(fsw_node_t *n, uint32_t max_frames)
{
    uint32_t taken = 0u;
    fsw_can_frame_t f;
    if (n == NULL || n->port.recv == NULL) {
        return 0u;
    }
    while (taken < max_frames && n->port.recv(n->port.ctx, &f) == FSW_OK) {
        taken++;
        (void)fsw_node_handle(n, &f);
    }
    return taken;
}

fsw_status_t fsw_node_free_run_step(fsw_node_t *n, fsw_time_ms_t t_ms, uint32_t max_frames)
{
    if (n == NULL) {
        return FSW_ERR_NULL;
    }
    if (n->node_id == 0u || n->pacing != FSW_NODE_FREE_RUN) {
        return FSW_ERR_INPUT;
    }
    (void)fsw_node_poll(n, max_frames);
    return fsw_node_run_cycle(n, t_ms);
}

fsw_status_t fsw_node_run_cycle(fsw_node_t *n, fsw_time_ms_t t_ms)
{
    if (n == NULL) {
        return FSW_ERR_NULL;
    }
    if (n->node_id == 0u || n->pacing != FSW_NODE_FREE_RUN) {
        return FSW_ERR_INPUT;
    }
    run_cycle(n, n->free_counter, t_ms, false);
    n->free_counter++;
    return FSW_OK;
}
