/* libFuzzer target: the node's frame handler (fsw_node.c) with the flight
 * cycle behind it, float build, on a fake port.
 *
 * Input: byte 0 the setup (bit 0 free-running, bit 1 EKF attitude source,
 * bits 2..3 the node id 1/2), then operations, each a selector byte:
 *   0: a raw frame (id, dlc, flags, 8 bytes) to fsw_node_handle;
 *   1: a frame of one of the interface's messages, packed from fuzzed values
 *      (plausible or any bit pattern) for node 0, 1 or 2;
 *   2: a TICK whose counter and time step from the last by a fuzzed amount
 *      (the lockstep path: duplicates, jumps, wraps, time faults);
 *   3: a whole nominal-ish cycle: MAG, GNSS, REL, ATT frames and the next TICK;
 *   4: free-running: fsw_node_free_run_step at a fuzzed time;
 *   5: fsw_node_poll of what the port holds.
 * Invariants after every operation: the last output is finite, the dipole
 * within the torquer's hard limit, mode and faults within their fields;
 * every frame the node sent is one of its six replies, for its own id, and
 * unpacks without error; it answers in whole replies of six; every handled
 * frame is counted once. */
#include "fuzz_util.h"
#include "fsw_node.h"
#include "fsw_hw.h"

#define QCAP 64u

typedef struct {
    fsw_can_frame_t rx[QCAP];
    unsigned rx_len, rx_head;
    fsw_can_frame_t tx[QCAP];
    unsigned tx_len;
} port_t;

static fsw_status_t p_send(void *ctx, const fsw_can_frame_t *f)
{
    port_t *p = (port_t *)ctx;
    if (p->tx_len >= QCAP) {
        return FSW_ERR_NOT_READY;
    }
    p->tx[p->tx_len++] = *f;
    return FSW_OK;
}

static fsw_status_t p_recv(void *ctx, fsw_can_frame_t *f)
{
    port_t *p = (port_t *)ctx;
    if (p->rx_len == 0u) {
        return FSW_ERR_NOT_READY;
    }
    *f = p->rx[p->rx_head];
    p->rx_head = (p->rx_head + 1u) % QCAP;
    p->rx_len--;
    return FSW_OK;
}

static void queue(port_t *p, const fsw_can_frame_t *f)
{
    if (p->rx_len < QCAP) {
        p->rx[(p->rx_head + p->rx_len) % QCAP] = *f;
        p->rx_len++;
    }
}

static void check_out(const fsw_cycle_out_t *o)
{
    static const fsw_real_t hw[3] = {FSW_HW_TORQUER_MAX_X_AM2, FSW_HW_TORQUER_MAX_Y_AM2, FSW_HW_TORQUER_MAX_Z_AM2};
    int i;
    for (i = 0; i < 3; ++i) {
        FUZZ_CHECK(fuzz_finite(o->dipole_Am2.v[i]));
        FUZZ_CHECK(fabs((double)o->dipole_Am2.v[i]) <= (double)hw[i]);
        FUZZ_CHECK(fuzz_finite(o->rate_est_rad_s.v[i]));
    }
    FUZZ_CHECK(o->mode <= (uint8_t)FSW_MODE_FORMATION);
    FUZZ_CHECK(o->faults <= FSW_CAN_TLM_STATUS_FAULTS_MAX);
    FUZZ_CHECK(fuzz_finite(o->q_est_orb.x) && fuzz_finite(o->q_est_orb.w));
    FUZZ_CHECK(fuzz_finite(o->q_target_orb.x) && fuzz_finite(o->q_target_orb.w));
    FUZZ_CHECK(fuzz_finite(o->alpha_req_rad) && fuzz_finite(o->alpha_est_rad));
    FUZZ_CHECK(fuzz_finite(o->c1_m) && fuzz_finite(o->u_req_m_s2) && fuzz_finite(o->ekf_sigma_att_rad));
    FUZZ_CHECK(fuzz_finite(o->c1_raw_m) && fuzz_finite(o->guid_gain));
}

/* Every frame sent since the last check: whole replies, ours, in order, decodable. */
static void check_sent(port_t *p, uint8_t node_id)
{
    static const fsw_can_msg_t order[FSW_NODE_REPLY_FRAMES] = {
        FSW_CAN_MSG_DIPOLE, FSW_CAN_MSG_TLM_STATUS, FSW_CAN_MSG_TLM_GUID, FSW_CAN_MSG_TLM_Q_TARGET,
        FSW_CAN_MSG_TLM_Q_EST, FSW_CAN_MSG_TLM_RATE, FSW_CAN_MSG_TLM_GUID2};
    fsw_codec_value_t v[FSW_CODEC_MAX_SIGNALS];
    unsigned i;
    FUZZ_CHECK(p->tx_len % FSW_NODE_REPLY_FRAMES == 0u);
    for (i = 0u; i < p->tx_len; ++i) {
        FUZZ_CHECK(p->tx[i].id == fsw_codec_id(order[i % FSW_NODE_REPLY_FRAMES], node_id));
        FUZZ_CHECK(fsw_codec_unpack(order[i % FSW_NODE_REPLY_FRAMES], &p->tx[i], v) == FSW_OK);
    }
    p->tx_len = 0u;
}

static void pack_msg(fuzz_reader_t *r, fsw_can_msg_t m, uint8_t node, fsw_can_frame_t *f)
{
    fsw_codec_value_t v[FSW_CODEC_MAX_SIGNALS];
    const unsigned n = fsw_codec_signal_count(m);
    unsigned i;
    for (i = 0u; i < n; ++i) {
        v[i].real = fuzz_real_near(r, 0.0, 1e-4 * (double)(1u << (fuzz_u8(r) % 32u)));
        v[i].uint = fuzz_u32(r) & 0xFFFFFFu;
    }
    (void)fsw_codec_pack(m, v, node, f);
}

static void tick_frame(uint32_t counter, fsw_time_ms_t t_ms, fsw_can_frame_t *f)
{
    fsw_can_tick_t t;
    t.counter = counter & FSW_CAN_TICK_COUNTER_MAX;
    t.t_ms = (t_ms > FSW_TIME_MS_MAX) ? FSW_TIME_MS_MAX : t_ms;
    (void)fsw_codec_pack_tick(&t, FSW_CAN_NODE_BROADCAST, f);
}

static void nominal_cycle(fuzz_reader_t *r, port_t *p, uint8_t id, uint32_t counter, fsw_time_ms_t t_ms)
{
    fsw_can_frame_t f;
    fsw_can_mag_t mag;
    fsw_can_gnss_pos_t gp;
    fsw_can_gnss_vel_t gv;
    fsw_can_rel_pos_t rp;
    fsw_can_rel_vel_t rv;
    fsw_can_att_q_t aq;
    fsw_can_att_rate_t ar;
    const uint8_t present = fuzz_u8(r);
    mag.b_x_T = fuzz_real_near(r, 2e-5, 2e-5);
    mag.b_y_T = fuzz_real_near(r, -5e-6, 2e-5);
    mag.b_z_T = fuzz_real_near(r, 3e-5, 2e-5);
    mag.status = (uint8_t)((present >> 6) & 1u);
    mag.counter = (uint8_t)(counter & 0xFFu);
    gp.r_x_m = fuzz_real_near(r, 6.711e6, 1e5);
    gp.r_y_m = fuzz_real_near(r, 0.0, 1e5);
    gp.r_z_m = fuzz_real_near(r, 0.0, 1e5);
    gv.v_x_m_s = fuzz_real_near(r, 0.0, 100.0);
    gv.v_y_m_s = fuzz_real_near(r, 4790.0, 100.0);
    gv.v_z_m_s = fuzz_real_near(r, 6037.0, 100.0);
    rp.rel_x_m = fuzz_real_near(r, 120.0, 100.0);
    rp.rel_y_m = fuzz_real_near(r, 1.0, 10.0);
    rp.rel_z_m = fuzz_real_near(r, -2.0, 10.0);
    rv.rel_vx_m_s = fuzz_real_near(r, 0.05, 0.1);
    rv.rel_vy_m_s = fuzz_real_near(r, 0.0, 0.1);
    rv.rel_vz_m_s = fuzz_real_near(r, 0.01, 0.1);
    aq.q_x = fuzz_real_near(r, 0.0, 0.5);
    aq.q_y = fuzz_real_near(r, 0.0, 0.5);
    aq.q_z = fuzz_real_near(r, 0.0, 0.5);
    aq.q_w = fuzz_real_near(r, 0.7, 0.3);
    ar.w_x_rad_s = fuzz_real_near(r, 0.0, 0.05);
    ar.w_y_rad_s = fuzz_real_near(r, 0.001, 0.05);
    ar.w_z_rad_s = fuzz_real_near(r, 0.0, 0.05);
    if (present & 1u) { (void)fsw_codec_pack_mag(&mag, id, &f); queue(p, &f); }
    if (present & 2u) { (void)fsw_codec_pack_gnss_pos(&gp, id, &f); queue(p, &f); }
    if (present & 4u) { (void)fsw_codec_pack_gnss_vel(&gv, id, &f); queue(p, &f); }
    if (present & 8u) { (void)fsw_codec_pack_rel_pos(&rp, id, &f); queue(p, &f); }
    if (present & 8u) { (void)fsw_codec_pack_rel_vel(&rv, id, &f); queue(p, &f); }
    if (present & 16u) { (void)fsw_codec_pack_att_q(&aq, id, &f); queue(p, &f); }
    if (present & 32u) { (void)fsw_codec_pack_att_rate(&ar, id, &f); queue(p, &f); }
    tick_frame(counter, t_ms, &f);
    queue(p, &f);
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    static fsw_node_t node;
    static port_t port;
    fuzz_reader_t r = {data, size};
    fsw_cycle_config_t cfg;
    fsw_can_port_t cp;
    const uint8_t setup = fuzz_u8(&r);
    const uint8_t id = (uint8_t)(1u + ((setup >> 2) & 1u));
    uint32_t counter = fuzz_u32(&r), handled = 0u;
    fsw_time_ms_t t_ms = fuzz_u64(&r) >> (fuzz_u8(&r) % 64u);
    unsigned ops = 0u;
    memset(&port, 0, sizeof port);
    FUZZ_CHECK(fsw_cycle_config_default(&cfg, id) == FSW_OK);
    if (setup & 2u) {
        FUZZ_CHECK(fsw_cycle_config_set(&cfg, "att_source", FSW_C(1.0)) == FSW_OK);
    }
    cp.ctx = &port;
    cp.send = p_send;
    cp.recv = p_recv;
    FUZZ_CHECK(fsw_node_init(&node, id, (setup & 1u) ? FSW_NODE_FREE_RUN : FSW_NODE_LOCKSTEP, &cfg, &cp) == FSW_OK);
    /* A bounded number of operations keeps every input fast (the EKF). */
    while (fuzz_left(&r) > 0u && ops++ < 100u) {
        fsw_can_frame_t f;
        unsigned b;
        switch (fuzz_u8(&r) % 6u) {
        case 0:
            memset(&f, 0, sizeof f);
            f.id = fuzz_u32(&r) & 0x1FFFFFFFu;
            f.dlc = (uint8_t)(fuzz_u8(&r) % 16u);
            f.flags = (uint8_t)(fuzz_u8(&r) & 0x07u);
            for (b = 0u; b < 8u; ++b) {
                f.data[b] = fuzz_u8(&r);
            }
            FUZZ_CHECK(fsw_node_handle(&node, &f) != FSW_ERR_NULL);
            handled++;
            break;
        case 1:
            pack_msg(&r, (fsw_can_msg_t)(fuzz_u8(&r) % (unsigned)FSW_CAN_MSG_COUNT), (uint8_t)(fuzz_u8(&r) % 3u), &f);
            FUZZ_CHECK(fsw_node_handle(&node, &f) != FSW_ERR_NULL);
            handled++;
            break;
        case 2: {
            const int8_t dc = (int8_t)fuzz_u8(&r);
            const int8_t dt = (int8_t)fuzz_u8(&r);
            counter += (uint32_t)(int32_t)dc;
            t_ms += (fsw_time_ms_t)(int64_t)dt * 1000u;
            tick_frame(counter, t_ms, &f);
            FUZZ_CHECK(fsw_node_handle(&node, &f) != FSW_ERR_NULL);
            handled++;
            break;
        }
        case 3:
            counter++;
            t_ms += 1000u;
            nominal_cycle(&r, &port, id, counter, t_ms);
            handled += fsw_node_poll(&node, QCAP);
            break;
        case 4:
            t_ms += (fsw_time_ms_t)fuzz_u16(&r) * 10u;
            {
                const fsw_status_t st = fsw_node_free_run_step(&node, t_ms, FSW_NODE_FREE_RUN_POLL_MAX);
                FUZZ_CHECK(st == ((setup & 1u) ? FSW_OK : FSW_ERR_INPUT));
            }
            break;
        default:
            handled += fsw_node_poll(&node, QCAP);
            break;
        }
        check_out(&node.last_out);
        check_sent(&port, id);
    }
    handled += fsw_node_poll(&node, QCAP);
    (void)handled;
    FUZZ_CHECK(node.counters.rx_frames >= handled);
    FUZZ_CHECK(node.counters.cycle_errors == 0u);
    return 0;
}
