/* magdrag.elf: the bare-metal image. Runs the flight cycle on canned inputs
 * (canned.h) and checks that every output is finite and plausible; the exit
 * status (semihosting) is 0 only if all checks pass, so `make cross-run`
 * under QEMU proves the startup code, the FPU enable and the library on the
 * target. With the node and codec built it then runs the same through the
 * node core as the OBC application does: canned CAN frames queued by the
 * bare-metal port's receive-ISR entry, fsw_node_poll in the main loop, one
 * cycle per tick, reply frames to the controller (can_capture.c stands in
 * for the CAN driver, which QEMU's AN386 lacks). Until the
 * cycle module exists it exercises fsw_math only. */
#include "canned.h"
#include "fsw_math.h"
#include "fsw_libm.h"
#include "port.h"

static int fails;

static void expect(int ok, const char *what)
{
    if (!ok) {
        port_puts("FAIL: ");
        port_puts(what);
        port_puts("\n");
        ++fails;
    }
}

/* Micro-units for printing without printf / float formatting. */
static int32_t micro(fsw_real_t x)
{
    if (!fsw_isfinite(x) || fsw_fabs(x) > FSW_C(2.0e3)) {
        return INT32_MIN;
    }
    return (int32_t)(x * FSW_C(1.0e6));
}

static void math_smoke(void)
{
    canned_sample_t s;
    fsw_mat3_t a;
    fsw_quat_t q;
    fsw_vec3_t b_orb;
    canned_sample(10u, &s);
    a = fsw_quat_to_dcm(&s.q_body_orb);
    q = fsw_dcm_to_quat(&a);
    expect(fsw_quat_angle_between(&q, &s.q_body_orb) < FSW_C(1e-3), "quat -> dcm -> quat round trip");
    b_orb = fsw_mat3_tmul_vec(&a, &s.b_body_T);
    expect(fsw_fabs(fsw_vec3_norm(&b_orb) - fsw_vec3_norm(&s.b_orb_T)) < FSW_C(1e-9), "rotation keeps |B|");
    expect(fsw_vec3_norm(&s.b_body_T) > FSW_C(1.5e-5) && fsw_vec3_norm(&s.b_body_T) < FSW_C(6e-5),
           "|B| of the canned field in 15..60 uT");
    port_put_kv("math: |B| nT = ", (int32_t)(fsw_vec3_norm(&s.b_body_T) * FSW_C(1e9)));
}

#if FSW_HAVE_CYCLE
#include "fsw_cycle.h"

/* The state is the application's memory: static, not on the stack. */
static fsw_cycle_config_t cfg;
static fsw_cycle_state_t state;

#define INPUT_FAULTS (FSW_FAULT_MAG_INVALID | FSW_FAULT_GNSS_INVALID | FSW_FAULT_REL_INVALID | \
                      FSW_FAULT_ATT_INVALID | FSW_FAULT_CONFIG)

static bool quat_ok(const fsw_quat_t *q)
{
    return fsw_quat_isfinite(q) && fsw_fabs(fsw_quat_norm(q) - FSW_C(1.0)) < FSW_C(1e-3);
}

static void check_out(const fsw_cycle_out_t *o)
{
    int i;
    for (i = 0; i < 3; ++i) {
        expect(fsw_isfinite(o->dipole_Am2.v[i]), "dipole finite");
        expect(fsw_fabs(o->dipole_Am2.v[i]) <= CANNED_M_MAX_AM2 * FSW_C(1.000001), "|dipole| <= m_max per axis");
    }
    expect(o->mode <= (uint8_t)FSW_MODE_FORMATION, "mode is a fsw_mode_t");
    expect(quat_ok(&o->q_target_orb), "target quaternion unit");
    expect(fsw_isfinite(o->alpha_req_rad) && o->alpha_req_rad >= FSW_C(0.0) &&
               o->alpha_req_rad <= FSW_C(0.5) * FSW_PI + FSW_C(1e-6), "alpha_req in [0, pi/2]");
    expect(fsw_isfinite(o->c1_m) && fsw_isfinite(o->u_req_m_s2), "C1 and u finite");
    expect(fsw_isfinite(o->ekf_sigma_att_rad), "EKF sigma finite");
}

static void print_out(const char *what, const fsw_cycle_out_t *o)
{
    port_puts(what);
    port_put_kv(" mode ", (int32_t)o->mode);
    port_put_kv("  faults ", (int32_t)o->faults);
    port_put_kv("  dipole_x uAm2 ", micro(o->dipole_Am2.v[0]));
    port_put_kv("  dipole_y uAm2 ", micro(o->dipole_Am2.v[1]));
    port_put_kv("  dipole_z uAm2 ", micro(o->dipole_Am2.v[2]));
    port_put_kv("  c1 um ", micro(o->c1_m));
    port_put_kv("  alpha_req urad ", micro(o->alpha_req_rad));
}

/* Ten nominal cycles of the tumbling satellite (truth attitude), then one
 * with a NaN magnetometer reading, which must raise MAG_INVALID and still
 * give a finite, limited command. */
static void cycle_run(void)
{
    fsw_cycle_in_t in;
    fsw_cycle_out_t out;
    uint32_t k;
    expect(fsw_cycle_config_default(&cfg, 1u) == FSW_OK, "fsw_cycle_config_default");
    expect(fsw_cycle_config_set(&cfg, "att_source", FSW_C(0.0)) == FSW_OK, "att_source = truth");
    expect(fsw_cycle_init(&state, &cfg) == FSW_OK, "fsw_cycle_init");
    for (k = 0u; k < 10u; ++k) {
        canned_cycle_in(k, &in);
        expect(fsw_cycle_step(&state, &in, &out) == FSW_OK, "fsw_cycle_step nominal");
        check_out(&out);
        expect((out.faults & INPUT_FAULTS) == 0u, "no input fault on nominal inputs");
        if (k == 0u || k == 9u) {
            print_out(k == 0u ? "cycle 0:" : "cycle 9:", &out);
        }
    }
    /* At 1.7 deg/s after separation the mode manager must be detumbling. */
    expect(out.mode == (uint8_t)FSW_MODE_DETUMBLE, "tumbling satellite is in DETUMBLE");
    expect(fsw_vec3_norm(&out.dipole_Am2) > FSW_C(0.0), "B-dot commands a dipole");
    canned_cycle_in(10u, &in);
    in.mag_body_T.v[0] = (fsw_real_t)NAN;
    expect(fsw_cycle_step(&state, &in, &out) == FSW_OK, "fsw_cycle_step with NaN field");
    check_out(&out);
    expect((out.faults & FSW_FAULT_MAG_INVALID) != 0u, "NaN field raises MAG_INVALID");
    print_out("cycle 10 (NaN field):", &out);
}
#endif

#if FSW_HAVE_CYCLE && FSW_HAVE_NODE && FSW_HAVE_CODEC
#include "fsw_node.h"

static fsw_node_t node;

#if PORT_HAVE_CAN_BAREMETAL
/* The OBC application's structure (fsw/port/can_baremetal.h): the receive ISR
 * queues frames, the main loop polls the node, replies go to the controller. */
#include "can_baremetal.h"
#include "can_capture.h"
static fsw_bm_can_t can;

static void port_open(fsw_can_port_t *port)
{
    expect(fsw_bm_can_init(&can, 1u) == FSW_OK, "fsw_bm_can_init");
    *port = fsw_bm_can_port(&can);
}
static void port_deliver(const fsw_can_frame_t *frames, uint32_t n)
{
    uint32_t i;
    can_capture_clear();
    for (i = 0u; i < n; ++i) {
        fsw_bm_can_rx_isr(&can, &frames[i]); /* what the receive interrupt does */
    }
    expect(fsw_node_poll(&node, FSW_BM_CAN_RXQ) == n, "fsw_node_poll takes every queued frame");
}
static uint32_t port_sent(const fsw_can_frame_t **frames)
{
    *frames = can_capture()->frames;
    return can_capture()->n;
}
#else
/* No bare-metal port in the tree: a sink port, frames handed over directly. */
static canned_sink_t sink;

static void port_open(fsw_can_port_t *port)
{
    canned_sink_port(&sink, port);
}
static void port_deliver(const fsw_can_frame_t *frames, uint32_t n)
{
    uint32_t i;
    sink.n = 0u;
    for (i = 0u; i < n; ++i) {
        expect(fsw_node_handle(&node, &frames[i]) == FSW_OK, "fsw_node_handle accepts canned frames");
    }
}
static uint32_t port_sent(const fsw_can_frame_t **frames)
{
    *frames = sink.frames;
    return sink.n;
}
#endif

/* Three lockstep ticks: each must answer with DIPOLE + 5 telemetry frames,
 * the DIPOLE carrying the tick's counter and a finite command within m_max. */
static void node_run(void)
{
    fsw_can_port_t port;
    fsw_can_frame_t frames[CANNED_N_FRAMES];
    const fsw_can_frame_t *sent;
    uint32_t k, n;
    port_open(&port);
    expect(fsw_cycle_config_default(&cfg, 1u) == FSW_OK, "node: config default");
    expect(fsw_cycle_config_set(&cfg, "att_source", FSW_C(0.0)) == FSW_OK, "node: att_source = truth");
    expect(fsw_node_init(&node, 1u, FSW_NODE_LOCKSTEP, &cfg, &port) == FSW_OK, "fsw_node_init");
    for (k = 1u; k <= 3u; ++k) {
        fsw_can_dipole_t d;
        n = canned_frames(k, 1u, frames);
        port_deliver(frames, n);
        n = port_sent(&sent);
        expect(n == FSW_NODE_REPLY_FRAMES, "node: DIPOLE + 6 telemetry frames per tick");
        expect(n > 0u && fsw_codec_unpack_dipole(&sent[0], &d) == FSW_OK, "node: first reply is DIPOLE");
        expect(d.counter == (uint16_t)k, "node: DIPOLE carries the tick counter");
        expect(fsw_isfinite(d.m_x_Am2) && fsw_fabs(d.m_x_Am2) <= CANNED_M_MAX_AM2 * FSW_C(1.0001) &&
                   fsw_fabs(d.m_y_Am2) <= CANNED_M_MAX_AM2 * FSW_C(1.0001) &&
                   fsw_fabs(d.m_z_Am2) <= CANNED_M_MAX_AM2 * FSW_C(1.0001), "node: DIPOLE within m_max");
    }
    expect(node.counters.cycles == 3u, "node: one cycle per tick");
    expect(node.counters.tx_errors == 0u, "node: no reply frame refused");
    port_put_kv("node: cycles ", (int32_t)node.counters.cycles);
    port_put_kv("node: frames sent ", (int32_t)node.counters.tx_frames);
}
#endif

int main(void)
{
    math_smoke();
#if FSW_HAVE_CYCLE
    cycle_run();
#if FSW_HAVE_NODE && FSW_HAVE_CODEC
    node_run();
#endif
#else
    port_puts("magdrag.elf: fsw_cycle not built yet, math only\n");
#endif
    if (fails != 0) {
        port_put_kv("magdrag.elf: checks failed: ", fails);
        return 1;
    }
    port_puts("magdrag.elf: all checks passed\n");
    return 0;
}
