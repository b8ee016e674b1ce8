/* Node core (fsw_node.c) in C with a fake port: the lockstep contract and a
 * long random-frame run, in the float, double and ASan/UBSan builds. The fault
 * table frame by frame is tests/py/test_can_node.py (same code, inproc port). */
#include "fsw_test.h"
#include <string.h>
#include "fsw_node.h"

/* The bare-metal port, with this file as its "driver" (can_baremetal.h). */
#define FSW_BM_CAN_HAVE_DRIVER 1
#include "../../fsw/port/can_baremetal.c"

#define QCAP 64u

typedef struct {
    fsw_can_frame_t rx[QCAP];
    unsigned rx_head, rx_len;
    fsw_can_frame_t tx[QCAP];
    unsigned tx_len;
    unsigned refuse_after;   /* send() fails once tx_len reaches this */
} fake_port_t;

static fsw_status_t fake_send(void *ctx, const fsw_can_frame_t *f)
{
    fake_port_t *p = (fake_port_t *)ctx;
    if (p->tx_len >= p->refuse_after || p->tx_len >= QCAP) {
        return FSW_ERR_NOT_READY;
    }
    p->tx[p->tx_len++] = *f;
    return FSW_OK;
}

static fsw_status_t fake_recv(void *ctx, fsw_can_frame_t *f)
{
    fake_port_t *p = (fake_port_t *)ctx;
    if (p->rx_len == 0u) {
        return FSW_ERR_NOT_READY;
    }
    *f = p->rx[p->rx_head];
    p->rx_head = (p->rx_head + 1u) % QCAP;
    p->rx_len--;
    return FSW_OK;
}

static void put(fake_port_t *p, const fsw_can_frame_t *f)
{
    assert_true(p->rx_len < QCAP);
    p->rx[(p->rx_head + p->rx_len) % QCAP] = *f;
    p->rx_len++;
}

static void put_cycle_mag(fake_port_t *p, uint32_t counter, fsw_time_ms_t t_ms, fsw_vec3_t b)
{
    fsw_can_frame_t f;
    fsw_can_mag_t m = {b.v[0], b.v[1], b.v[2], 0u, (uint8_t)(counter & 0xFFu)};
    fsw_can_gnss_pos_t r = {FSW_C(6711e3), FSW_C(0.0), FSW_C(0.0)};
    fsw_can_gnss_vel_t v = {FSW_C(0.0), FSW_C(4790.0), FSW_C(6037.0)};
    fsw_can_tick_t t;
    t.counter = counter;
    t.t_ms = t_ms;
    assert_int_equal(fsw_codec_pack_mag(&m, 1u, &f), FSW_OK);
    put(p, &f);
    assert_int_equal(fsw_codec_pack_gnss_pos(&r, 1u, &f), FSW_OK);
    put(p, &f);
    assert_int_equal(fsw_codec_pack_gnss_vel(&v, 1u, &f), FSW_OK);
    put(p, &f);
    assert_int_equal(fsw_codec_pack_tick(&t, 0u, &f), FSW_OK);
    put(p, &f);
}

static void put_cycle_at(fake_port_t *p, uint32_t counter, fsw_time_ms_t t_ms)
{
    put_cycle_mag(p, counter, t_ms, fsw_vec3(FSW_C(2e-5), FSW_C(-5e-6), FSW_C(3e-5)));
}

static void put_cycle(fake_port_t *p, uint32_t counter)
{
    put_cycle_at(p, counter, (fsw_time_ms_t)counter * 1000u);
}

typedef struct {
    fake_port_t port;
    fsw_node_t node;
} rig_t;

static void rig_init(rig_t *g, fsw_node_pacing_t pacing)
{
    fsw_cycle_config_t cfg;
    fsw_can_port_t port;
    memset(g, 0, sizeof(*g));
    g->port.refuse_after = QCAP;
    assert_int_equal(fsw_cycle_config_default(&cfg, 1u), FSW_OK);
    port.ctx = &g->port;
    port.send = fake_send;
    port.recv = fake_recv;
    assert_int_equal(fsw_node_init(&g->node, 1u, pacing, &cfg, &port), FSW_OK);
}

static void test_lockstep_one_reply_per_tick(void **st)
{
    static rig_t g;
    fsw_can_dipole_t d;
    uint32_t k;
    (void)st;
    rig_init(&g, FSW_NODE_LOCKSTEP);
    for (k = 100u; k < 110u; ++k) {
        g.port.tx_len = 0u;
        put_cycle(&g.port, k);
        assert_int_equal(fsw_node_poll(&g.node, 100u), 4u);
        assert_int_equal(g.port.tx_len, FSW_NODE_REPLY_FRAMES);
        assert_int_equal(g.port.tx[0].id, FSW_CAN_ID_DIPOLE | 1u);
        assert_int_equal(fsw_codec_unpack_dipole(&g.port.tx[0], &d), FSW_OK);
        assert_int_equal(d.counter, k);
        assert_true(test_vec_finite(&g.node.last_out.dipole_Am2));
    }
    assert_int_equal(g.node.counters.cycles, 10u);
    assert_int_equal(g.node.counters.counter_jump, 0u);
    assert_int_equal(fsw_node_run_cycle(&g.node, 0u), FSW_ERR_INPUT);
}

static void test_port_refusals_are_counted(void **st)
{
    static rig_t g;
    (void)st;
    rig_init(&g, FSW_NODE_LOCKSTEP);
    g.port.refuse_after = 2u;
    put_cycle(&g.port, 1u);
    (void)fsw_node_poll(&g.node, 100u);
    assert_int_equal(g.node.counters.tx_frames, 2u);
    assert_int_equal(g.node.counters.tx_errors, FSW_NODE_REPLY_FRAMES - 2u);
}

static void test_init_checks(void **st)
{
    static fsw_node_t n;
    fsw_cycle_config_t cfg;
    fsw_can_port_t port = {NULL, fake_send, fake_recv}, noport = {NULL, NULL, fake_recv};
    fsw_can_frame_t f;
    (void)st;
    assert_int_equal(fsw_cycle_config_default(&cfg, 2u), FSW_OK);
    assert_int_equal(fsw_node_init(&n, 1u, FSW_NODE_LOCKSTEP, &cfg, &port), FSW_ERR_CONFIG);   /* id mismatch */
    assert_int_equal(fsw_node_init(&n, 2u, FSW_NODE_LOCKSTEP, &cfg, &noport), FSW_ERR_NULL);
    assert_int_equal(fsw_node_init(NULL, 2u, FSW_NODE_LOCKSTEP, &cfg, &port), FSW_ERR_NULL);
    assert_int_equal(fsw_node_init(&n, 2u, (fsw_node_pacing_t)7, &cfg, &port), FSW_ERR_CONFIG);
    /* an unusable node only counts */
    memset(&f, 0, sizeof(f));
    assert_int_equal(fsw_node_handle(&n, &f), FSW_OK);
    assert_int_equal(n.counters.ignored, 1u);
    assert_int_equal(fsw_node_handle(&n, NULL), FSW_ERR_NULL);
    assert_null(fsw_node_counter_name(FSW_NODE_N_COUNTERS));
    assert_string_equal(fsw_node_counter_name(0u), "rx_frames");
    assert_int_equal(fsw_node_counter_value(&n.counters, 2u), 1u);
}

/* 20,000 random frames (our ids, random lengths, flags and bytes) between
 * valid cycles: no crash, no UB, and every valid tick still answered. */
static void test_random_frames_between_cycles(void **st)
{
    static rig_t g;
    test_rng_t r = test_rng(7u);
    uint32_t k, answered = 0u, i;
    (void)st;
    rig_init(&g, FSW_NODE_LOCKSTEP);
    for (k = 1u; k <= 2000u; ++k) {
        for (i = 0u; i < 10u; ++i) {
            fsw_can_frame_t f;
            uint64_t w = test_rng_u64(&r), w2 = test_rng_u64(&r);
            unsigned b;
            f.id = (w2 & 1u) ? (FSW_CAN_ID_BLOCK | (uint32_t)((w2 >> 8) & ~FSW_CAN_ID_BLOCK_MASK & 0x1FFFFFFFu))
                             : (uint32_t)(w2 >> 35);
            if ((f.id & FSW_CAN_ID_BLOCK_MASK) == FSW_CAN_ID_BLOCK && FSW_CAN_TYPE_OF(f.id) == FSW_CAN_TYPE_TICK) {
                f.id ^= 1u << FSW_CAN_ID_TYPE_SHIFT;   /* no random ticks: they would be counter jumps by design */
            }
            f.dlc = (uint8_t)((w2 >> 20) % 10u);
            f.flags = (uint8_t)((w2 >> 24) & 0x7u);
            for (b = 0u; b < 8u; ++b) {
                f.data[b] = (uint8_t)(w >> (8u * b));
            }
            (void)fsw_node_handle(&g.node, &f);
        }
        g.port.tx_len = 0u;
        put_cycle(&g.port, k);
        (void)fsw_node_poll(&g.node, 100u);
        if (g.port.tx_len == FSW_NODE_REPLY_FRAMES) {
            answered++;
        }
        assert_true(test_vec_finite(&g.node.last_out.dipole_Am2));
    }
    assert_int_equal(answered, 2000u);
    assert_int_equal(g.node.counters.cycles, 2000u);
    assert_true(g.node.counters.bad_length + g.node.counters.unknown_id + g.node.counters.bad_range > 0u);
}

static void test_free_run(void **st)
{
    static rig_t g;
    fsw_can_dipole_t d;
    uint32_t k;
    (void)st;
    rig_init(&g, FSW_NODE_FREE_RUN);
    for (k = 0u; k < 5u; ++k) {
        g.port.tx_len = 0u;
        put_cycle(&g.port, 77u);             /* its TICK is ignored, its MAG counter not checked */
        (void)fsw_node_poll(&g.node, 100u);
        assert_int_equal(g.port.tx_len, 0u);
        assert_int_equal(fsw_node_run_cycle(&g.node, (fsw_time_ms_t)k * 1000u), FSW_OK);
        assert_int_equal(g.port.tx_len, FSW_NODE_REPLY_FRAMES);
        assert_int_equal(fsw_codec_unpack_dipole(&g.port.tx[0], &d), FSW_OK);
        assert_int_equal(d.counter, k);
    }
    assert_int_equal(g.node.counters.stale_sensor, 0u);
    assert_int_equal(g.node.counters.ignored, 5u);
    /* the node's own 32-bit cycle number wraps; the replies carry its low 16 bits */
    g.node.free_counter = 0xFFFFFFFEu;
    for (k = 0u; k < 3u; ++k) {
        g.port.tx_len = 0u;
        assert_int_equal(fsw_node_run_cycle(&g.node, (fsw_time_ms_t)(10u + k) * 1000u), FSW_OK);
        assert_int_equal(fsw_codec_unpack_dipole(&g.port.tx[0], &d), FSW_OK);
        assert_int_equal(d.counter, (k == 0u) ? 0xFFFEu : (k == 1u) ? 0xFFFFu : 0u);
    }
}

/* Lockstep across the TICK counter's 24-bit wrap: no counter jump, every tick
 * answered, the MAG counter's 8 bits wrap with it (no stale sample). */
static void test_tick_counter_wrap(void **st)
{
    static rig_t g;
    fsw_can_dipole_t d;
    uint32_t k, i = 0u;
    (void)st;
    rig_init(&g, FSW_NODE_LOCKSTEP);
    for (k = FSW_CAN_TICK_COUNTER_MAX - 2u; k != 3u; k = (k + 1u) & FSW_CAN_TICK_COUNTER_MAX) {
        g.port.tx_len = 0u;
        put_cycle_at(&g.port, k, UINT64_C(16777213000) + 1000u * i++);
        assert_int_equal(fsw_node_poll(&g.node, 100u), 4u);
        assert_int_equal(g.port.tx_len, FSW_NODE_REPLY_FRAMES);
        assert_int_equal(fsw_codec_unpack_dipole(&g.port.tx[0], &d), FSW_OK);
        assert_int_equal(d.counter, k & 0xFFFFu);
    }
    assert_int_equal(g.node.counters.counter_jump, 0u);
    assert_int_equal(g.node.counters.stale_sensor, 0u);
    assert_int_equal(g.node.counters.time_faults, 0u);
    assert_int_equal(g.node.counters.cycles, 6u);
}

/* A port that never runs dry: a babbling node (another node's id and block,
 * so every frame is handled and ignored). Counts what it handed out. */
typedef struct {
    fake_port_t out;
    uint32_t given;
} babble_port_t;

static fsw_status_t babble_recv(void *ctx, fsw_can_frame_t *f)
{
    babble_port_t *p = (babble_port_t *)ctx;
    memset(f, 0, sizeof(*f));
    f->id = FSW_CAN_ID_MAG | 3u;
    f->dlc = 8u;
    f->flags = FSW_CAN_FRAME_EXT;
    p->given++;
    return FSW_OK;
}

static fsw_status_t babble_send(void *ctx, const fsw_can_frame_t *f)
{
    return fake_send(&((babble_port_t *)ctx)->out, f);
}

/* The free-running node at its deadline with a bus that never goes quiet:
 * it takes FSW_NODE_FREE_RUN_POLL_MAX frames, no more, and runs its cycle
 * on time, every period. (fsw_node_poll(n, 0xFFFFFFFF), the loop before,
 * would not return at all on this port.) */
static void test_free_run_babbler_cannot_starve_the_cycle(void **st)
{
    static babble_port_t bp;
    static fsw_node_t node;
    fsw_cycle_config_t cfg;
    fsw_can_port_t port;
    uint32_t k;
    (void)st;
    memset(&bp, 0, sizeof(bp));
    bp.out.refuse_after = QCAP;
    assert_int_equal(fsw_cycle_config_default(&cfg, 1u), FSW_OK);
    port.ctx = &bp;
    port.send = babble_send;
    port.recv = babble_recv;
    assert_int_equal(fsw_node_init(&node, 1u, FSW_NODE_FREE_RUN, &cfg, &port), FSW_OK);
    for (k = 0u; k < 5u; ++k) {
        bp.out.tx_len = 0u;
        assert_int_equal(fsw_node_free_run_step(&node, (fsw_time_ms_t)k * 1000u, FSW_NODE_FREE_RUN_POLL_MAX), FSW_OK);
        assert_int_equal(bp.given, (k + 1u) * FSW_NODE_FREE_RUN_POLL_MAX);
        assert_int_equal(bp.out.tx_len, FSW_NODE_REPLY_FRAMES);               /* the reply of this cycle */
    }
    assert_int_equal(node.counters.cycles, 5u);
    assert_int_equal(node.counters.ignored, 5u * FSW_NODE_FREE_RUN_POLL_MAX);
    /* only free-running nodes step this way */
    {
        static rig_t g;
        rig_init(&g, FSW_NODE_LOCKSTEP);
        assert_int_equal(fsw_node_free_run_step(&g.node, 0u, 1u), FSW_ERR_INPUT);
        assert_int_equal(fsw_node_free_run_step(NULL, 0u, 1u), FSW_ERR_NULL);
    }
}

/* A dipole beyond the torquer's hard limit (here from a corrupted limit in the
 * cycle's state, B-dot driven hard) goes out clamped to it, with ACT_LIMIT in
 * TLM_STATUS and the count in TLM_RATE and the node's counters. */
static void test_act_limit_in_telemetry(void **st)
{
    static rig_t g;
    fsw_can_dipole_t d;
    fsw_can_tlm_status_t ts;
    fsw_can_tlm_rate_t tr;
    uint32_t k, limited = 0u;
    (void)st;
    rig_init(&g, FSW_NODE_LOCKSTEP);
    g.node.cycle.cfg.bdot.gain_Am2_s_T = FSW_C(1e9);
    g.node.cycle.bdot.cfg.gain_Am2_s_T = FSW_C(1e9);
    for (k = 1u; k <= 12u; ++k) {
        const double a = -0.05 * (double)k;
        if (k == 6u) {
            g.node.cycle.cfg.m_max_Am2 = FSW_C(0.45);
            g.node.cycle.bdot.cfg.m_max_Am2 = FSW_C(0.45);
        }
        g.port.tx_len = 0u;
        put_cycle_mag(&g.port, k, (fsw_time_ms_t)k * 1000u,
                      fsw_vec3(FSW_C(10e-6), (fsw_real_t)(30e-6 * cos(a)), (fsw_real_t)(30e-6 * sin(a))));
        (void)fsw_node_poll(&g.node, 100u);
        assert_int_equal(g.port.tx_len, FSW_NODE_REPLY_FRAMES);
        assert_int_equal(fsw_codec_unpack_dipole(&g.port.tx[0], &d), FSW_OK);
        assert_int_equal(fsw_codec_unpack_tlm_status(&g.port.tx[1], &ts), FSW_OK);
        assert_int_equal(fsw_codec_unpack_tlm_rate(&g.port.tx[5], &tr), FSW_OK);
        {
            /* on the wire: the limit rounded to the DIPOLE LSB (2^-16), half an LSB at most above */
            const double wire_max = 0.3 + 0.5 / 65536.0;
            assert_true(fabs((double)d.m_x_Am2) <= wire_max && fabs((double)d.m_y_Am2) <= wire_max
                        && fabs((double)d.m_z_Am2) <= wire_max);
        }
        limited += (ts.faults & FSW_FAULT_ACT_LIMIT) != 0u;
        assert_int_equal(tr.act_limit_count, limited);
        if (k < 6u) {
            assert_false(ts.faults & FSW_FAULT_ACT_LIMIT);
        }
    }
    assert_true(limited >= 5u);
    assert_int_equal(g.node.counters.act_limited, limited);
    assert_string_equal(fsw_node_counter_name(FSW_NODE_N_COUNTERS - 1u), "act_limited");
}

/* ---- the bare-metal port with a fake controller -------------------------- */
static fsw_bm_can_filter_t g_hw_filters[4];
static uint32_t g_hw_n_filters, g_hw_bitrate, g_hw_tx_count;

fsw_status_t obc_can_hw_init(uint32_t bitrate_bps, const fsw_bm_can_filter_t *filters, uint32_t n_filters)
{
    uint32_t i;
    g_hw_bitrate = bitrate_bps;
    g_hw_n_filters = n_filters;
    for (i = 0u; i < n_filters && i < 4u; ++i) {
        g_hw_filters[i] = filters[i];
    }
    return FSW_OK;
}

fsw_status_t obc_can_hw_transmit(const fsw_can_frame_t *f)
{
    (void)f;
    g_hw_tx_count++;
    return (g_hw_tx_count % 6u == 0u) ? FSW_ERR_NOT_READY : FSW_OK;   /* every 6th: mailboxes full */
}

fsw_status_t obc_can_hw_status(void)
{
    return FSW_OK;
}

static bool hw_accepts(const fsw_can_frame_t *f)
{
    uint32_t i;
    for (i = 0u; i < g_hw_n_filters; ++i) {
        if ((f->flags & FSW_CAN_FRAME_EXT) && (f->id & g_hw_filters[i].mask) == (g_hw_filters[i].id & g_hw_filters[i].mask)) {
            return true;
        }
    }
    return false;
}

static void test_baremetal_port(void **st)
{
    static fsw_bm_can_t can;
    static fsw_node_t node;
    static fake_port_t gen;          /* only used to build a cycle's frames */
    fsw_cycle_config_t cfg;
    fsw_can_port_t port;
    fsw_can_frame_t f;
    unsigned i;
    (void)st;
    assert_int_equal(fsw_bm_can_init(&can, 255u), FSW_ERR_CONFIG);
    assert_int_equal(fsw_bm_can_init(&can, 1u), FSW_OK);
    assert_int_equal(g_hw_bitrate, 1000000u);
    assert_int_equal(g_hw_n_filters, 2u);
    assert_int_equal(fsw_cycle_config_default(&cfg, 1u), FSW_OK);
    port = fsw_bm_can_port(&can);
    assert_int_equal(fsw_node_init(&node, 1u, FSW_NODE_LOCKSTEP, &cfg, &port), FSW_OK);
    /* the filters pass our frames and the broadcast tick, not the other node's */
    memset(&f, 0, sizeof(f));
    f.flags = FSW_CAN_FRAME_EXT;
    f.id = FSW_CAN_ID_MAG | 1u;
    assert_true(hw_accepts(&f));
    f.id = FSW_CAN_ID_TICK;
    assert_true(hw_accepts(&f));
    f.id = FSW_CAN_ID_MAG | 2u;
    assert_false(hw_accepts(&f));
    f.flags = 0u;
    f.id = FSW_CAN_ID_MAG | 1u;
    assert_false(hw_accepts(&f));
    /* "ISR" delivers a cycle; the main loop polls: one reply, its 6th frame refused */
    memset(&gen, 0, sizeof(gen));
    put_cycle(&gen, 5u);
    for (i = 0u; i < gen.rx_len; ++i) {
        fsw_bm_can_rx_isr(&can, &gen.rx[i]);
    }
    assert_int_equal(fsw_node_poll(&node, FSW_BM_CAN_RXQ), 4u);
    assert_int_equal(node.counters.cycles, 1u);
    assert_int_equal(g_hw_tx_count, FSW_NODE_REPLY_FRAMES);
    assert_int_equal(node.counters.tx_frames, FSW_NODE_REPLY_FRAMES - 1u);
    assert_int_equal(node.counters.tx_errors, 1u);
    assert_int_equal(can.tx_refused, 1u);
    /* a full queue drops and counts; the queue stays consistent after wrapping */
    for (i = 0u; i < FSW_BM_CAN_RXQ + 3u; ++i) {
        fsw_bm_can_rx_isr(&can, &gen.rx[0]);
    }
    assert_int_equal(can.rx_dropped, 3u);
    assert_int_equal(fsw_node_poll(&node, 1000u), FSW_BM_CAN_RXQ);
    assert_int_equal(fsw_node_poll(&node, 1000u), 0u);
    assert_int_equal(node.counters.duplicate_sensor, FSW_BM_CAN_RXQ - 1u);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_lockstep_one_reply_per_tick),
        cmocka_unit_test(test_port_refusals_are_counted),
        cmocka_unit_test(test_init_checks),
        cmocka_unit_test(test_random_frames_between_cycles),
        cmocka_unit_test(test_free_run),
        cmocka_unit_test(test_tick_counter_wrap),
        cmocka_unit_test(test_act_limit_in_telemetry),
        cmocka_unit_test(test_free_run_babbler_cannot_starve_the_cycle),
        cmocka_unit_test(test_baremetal_port),
    };
    return cmocka_run_group_tests_name("node (" FSW_TEST_VARIANT ")", tests, NULL, NULL);
}
