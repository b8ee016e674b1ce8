/* In-process CAN port: the node core and flight cycle as a shared object for
 * the Python harness (sil/transport.py, kind "inproc", through ctypes).
 *
 * Frames cross the library boundary as arrays of fsw_can_frame_t. The
 * harness pushes a cycle's frames, runs them (a TICK inside runs the flight
 * cycle), and pops the reply frames the node "transmitted": all in one call
 * (fsw_inproc_exchange) so the per-cycle cost is one foreign call per node.
 * No threads, and no clock but the optional timing of the bus cycle (which changes
 * no output): the same inputs give the same outputs, bit for bit,
 * as the fsw_node program (built from the same objects, mk/can.mk).
 *
 * The harness's bus (fsw_inproc_bus_*, fsw_inproc.h) sits on top: one call per
 * control cycle for all nodes, with the frames' encoding, the acceptance filter,
 * the decoding of the replies and the candump lines of python-can's virtual bus.
 *
 * This is a port (it may use the OS): each node and each bus is one heap block,
 * created and destroyed by the harness. */
#include <float.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "fsw_inproc.h"
#include "fsw_node.h"

#define RX_CAP 256u
#define TX_CAP 64u
#define N_EXTRA_COUNTERS 2u

typedef struct {
    fsw_node_t node;
    fsw_can_frame_t rx[RX_CAP];
    uint32_t rx_head, rx_len;
    fsw_can_frame_t tx[TX_CAP];
    uint32_t tx_head, tx_len;
    uint32_t rx_overflow;   /* frames pushed while the receive queue was full (dropped) */
    uint32_t tx_overflow;   /* frames the node sent while the transmit queue was full (dropped) */
} inproc_t;

static fsw_status_t port_send(void *ctx, const fsw_can_frame_t *f)
{
    inproc_t *p = (inproc_t *)ctx;
    if (p->tx_len >= TX_CAP) {
        p->tx_overflow++;
        return FSW_ERR_NOT_READY;
    }
    p->tx[(p->tx_head + p->tx_len) % TX_CAP] = *f;
    p->tx_len++;
    return FSW_OK;
}

static fsw_status_t port_recv(void *ctx, fsw_can_frame_t *f)
{
    inproc_t *p = (inproc_t *)ctx;
    if (p->rx_len == 0u) {
        return FSW_ERR_NOT_READY;
    }
    *f = p->rx[p->rx_head];
    p->rx_head = (p->rx_head + 1u) % RX_CAP;
    p->rx_len--;
    return FSW_OK;
}

static void set_err(char *err, uint32_t errlen, const char *msg)
{
    if (err != NULL && errlen > 0u) {
        (void)snprintf(err, errlen, "%s", msg);
    }
}

/* Defaults for node_id, then keys[i] = values[i] in order, then the node.
 * pacing: 0 lockstep, 1 free-running. NULL and a message in err on failure. */
void *fsw_inproc_create(uint8_t node_id, uint32_t pacing, uint32_t n_keys, const char *const *keys,
                        const double *values, char *err, uint32_t errlen)
{
    fsw_cycle_config_t cfg;
    fsw_can_port_t port;
    inproc_t *p;
    fsw_status_t st;
    char msg[256];
    uint32_t i;

    if (pacing > 1u) {
        set_err(err, errlen, "pacing must be 0 (lockstep) or 1 (free-running)");
        return NULL;
    }
    if (fsw_cycle_config_default(&cfg, node_id) != FSW_OK) {
        (void)snprintf(msg, sizeof(msg), "node id %u: fsw_cycle_config_default accepts only 1 .. %u",
                       (unsigned)node_id, (unsigned)FSW_CYCLE_NODE_MAX);
        set_err(err, errlen, msg);
        return NULL;
    }
    for (i = 0u; i < n_keys; ++i) {
        if (keys == NULL || values == NULL || keys[i] == NULL) {
            set_err(err, errlen, "NULL key or value array");
            return NULL;
        }
        if (strcmp(keys[i], "node_id") == 0 && values[i] != (double)node_id) {
            (void)snprintf(msg, sizeof(msg), "config node_id = %.17g contradicts node id %u", values[i],
                           (unsigned)node_id);
            set_err(err, errlen, msg);
            return NULL;
        }
        /* A double beyond fsw_real_t has no value here (the float conversion would be undefined). */
        const double v = values[i];
        const int fits = isfinite(v) && fabs(v) <= ((sizeof(fsw_real_t) == sizeof(float)) ? (double)FLT_MAX : DBL_MAX);
        if (!fits || fsw_cycle_config_set(&cfg, keys[i], (fsw_real_t)v) != FSW_OK) {
            fsw_real_t lo = FSW_C(0.0), hi = FSW_C(0.0);
            const char *why = !isfinite(v) ? "not a finite number"
                              : !fits      ? "outside the key's range"
                                           : fsw_cycle_config_error(keys[i], (fsw_real_t)v);
            if (fsw_cycle_config_range(keys[i], &lo, &hi) == FSW_OK) {
                (void)snprintf(msg, sizeof(msg), "config key '%s' = %.17g rejected: %s (accepted: %g .. %g)",
                               keys[i], values[i], why != NULL ? why : "refused", (double)lo, (double)hi);
            } else {
                (void)snprintf(msg, sizeof(msg), "config key '%s' = %.17g rejected: %s", keys[i], values[i],
                               why != NULL ? why : "refused");
            }
            set_err(err, errlen, msg);
            return NULL;
        }
    }
    p = (inproc_t *)calloc(1u, sizeof(*p));
    if (p == NULL) {
        set_err(err, errlen, "out of memory");
        return NULL;
    }
    port.ctx = p;
    port.send = port_send;
    port.recv = port_recv;
    st = fsw_node_init(&p->node, node_id, pacing == 0u ? FSW_NODE_LOCKSTEP : FSW_NODE_FREE_RUN, &cfg, &port);
    if (st != FSW_OK && node_id > 2u && cfg.slots.enabled == 0u) {
        (void)snprintf(msg, sizeof(msg), "node id %u: a satellite beyond the pair needs slot_mode = 1 "
                       "(the C1 guidance is the pair's; fsw_slots.h)", (unsigned)node_id);
        set_err(err, errlen, msg);
        free(p);
        return NULL;
    }
    if (st != FSW_OK) {
        (void)snprintf(msg, sizeof(msg),
                       "fsw_node_init failed (status %d): fsw_cycle_init rejected the configuration "
                       "(a cross-parameter check, see docs/fsw-cycle.md)", (int)st);
        set_err(err, errlen, msg);
        free(p);
        return NULL;
    }
    set_err(err, errlen, "");
    return p;
}

void fsw_inproc_destroy(void *h)
{
    free(h);
}

/* Copies frames into the node's receive queue; returns how many fitted
 * (the rest are dropped and counted as rx_overflow). */
uint32_t fsw_inproc_push(void *h, const fsw_can_frame_t *frames, uint32_t n)
{
    inproc_t *p = (inproc_t *)h;
    uint32_t i;
    if (p == NULL || (frames == NULL && n > 0u)) {
        return 0u;
    }
    for (i = 0u; i < n; ++i) {
        if (p->rx_len >= RX_CAP) {
            p->rx_overflow += n - i;
            return i;
        }
        p->rx[(p->rx_head + p->rx_len) % RX_CAP] = frames[i];
        p->rx_len++;
    }
    return n;
}

/* Handles every queued frame; returns how many. */
uint32_t fsw_inproc_run(void *h)
{
    inproc_t *p = (inproc_t *)h;
    return (p == NULL) ? 0u : fsw_node_poll(&p->node, RX_CAP);
}

/* Free-running node: one cycle now at mission time t_ms (integer ms). */
int fsw_inproc_run_cycle(void *h, uint64_t t_ms)
{
    inproc_t *p = (inproc_t *)h;
    return (p == NULL) ? (int)FSW_ERR_NULL : (int)fsw_node_run_cycle(&p->node, t_ms);
}

/* Takes up to max transmitted frames, oldest first; returns how many. */
uint32_t fsw_inproc_pop(void *h, fsw_can_frame_t *out, uint32_t max)
{
    inproc_t *p = (inproc_t *)h;
    uint32_t i = 0u;
    if (p == NULL || out == NULL) {
        return 0u;
    }
    while (i < max && p->tx_len > 0u) {
        out[i++] = p->tx[p->tx_head];
        p->tx_head = (p->tx_head + 1u) % TX_CAP;
        p->tx_len--;
    }
    return i;
}

/* push + run + pop: the harness's one call per node and cycle. */
uint32_t fsw_inproc_exchange(void *h, const fsw_can_frame_t *in, uint32_t n_in, fsw_can_frame_t *out,
                             uint32_t max_out)
{
    (void)fsw_inproc_push(h, in, n_in);
    (void)fsw_inproc_run(h);
    return fsw_inproc_pop(h, out, max_out);
}

uint32_t fsw_inproc_n_counters(void)
{
    return FSW_NODE_N_COUNTERS + N_EXTRA_COUNTERS;
}

const char *fsw_inproc_counter_name(uint32_t i)
{
    if (i < FSW_NODE_N_COUNTERS) {
        return fsw_node_counter_name(i);
    }
    if (i == FSW_NODE_N_COUNTERS) {
        return "rx_overflow";
    }
    return (i == FSW_NODE_N_COUNTERS + 1u) ? "tx_overflow" : NULL;
}

/* Writes min(n, fsw_inproc_n_counters()) counters; returns how many. */
uint32_t fsw_inproc_counters(void *h, uint32_t *out, uint32_t n)
{
    inproc_t *p = (inproc_t *)h;
    uint32_t i;
    if (p == NULL || out == NULL) {
        return 0u;
    }
    for (i = 0u; i < n && i < FSW_NODE_N_COUNTERS + N_EXTRA_COUNTERS; ++i) {
        if (i < FSW_NODE_N_COUNTERS) {
            out[i] = fsw_node_counter_value(&p->node.counters, i);
        } else {
            out[i] = (i == FSW_NODE_N_COUNTERS) ? p->rx_overflow : p->tx_overflow;
        }
    }
    return i;
}

/* ================================================================ the harness's bus */

typedef struct {
    fsw_inproc_signal_t sig[FSW_INPROC_BUS_SIGNALS_MAX];
    fsw_inproc_message_t msg[FSW_INPROC_BUS_MESSAGES_MAX];
    uint32_t n_sig, n_msg, n_replies;
    uint32_t reply_offset[FSW_INPROC_BUS_REPLIES_MAX];   /* first value of each reply slot in a node's row */
    uint8_t by_type[256];                                 /* message type -> message index + 1, 0: none */
    uint64_t clamp_count[FSW_INPROC_BUS_SIGNALS_MAX];
    uint64_t clamp_first[FSW_INPROC_BUS_SIGNALS_MAX];
    uint64_t clamp_seq;
    char channel[FSW_INPROC_BUS_CHANNEL_MAX];
} inproc_bus_t;

static uint64_t sig_mask(const fsw_inproc_signal_t *s)
{
    return (UINT64_C(1) << s->length) - 1u;
}

void *fsw_inproc_bus_create(const fsw_inproc_signal_t *signals, uint32_t n_signals,
                            const fsw_inproc_message_t *messages, uint32_t n_messages, uint32_t n_replies,
                            const char *channel, char *err, uint32_t errlen)
{
    inproc_bus_t *b;
    uint32_t i, n_slots = 0u, off = 0u;
    char msg[160];

    if (signals == NULL || messages == NULL || channel == NULL) {
        set_err(err, errlen, "NULL table or channel");
        return NULL;
    }
    if (n_signals > FSW_INPROC_BUS_SIGNALS_MAX || n_messages > FSW_INPROC_BUS_MESSAGES_MAX
        || n_replies == 0u || n_replies > FSW_INPROC_BUS_REPLIES_MAX
        || strlen(channel) >= FSW_INPROC_BUS_CHANNEL_MAX) {
        set_err(err, errlen, "more signals, messages or replies than the bus holds, or a channel name too long");
        return NULL;
    }
    for (i = 0u; i < n_signals; ++i) {
        const fsw_inproc_signal_t *s = &signals[i];
        if (s->length == 0u || s->length > 52u || s->start + s->length > 64u || s->raw_min > s->raw_max
            || !(s->scale > 0.0) || s->nan_raw < s->raw_min || s->nan_raw > s->raw_max) {
            (void)snprintf(msg, sizeof(msg), "signal %u: bad layout (start %u, length %u, scale %g)",
                           (unsigned)i, (unsigned)s->start, (unsigned)s->length, s->scale);
            set_err(err, errlen, msg);
            return NULL;
        }
    }
    b = (inproc_bus_t *)calloc(1u, sizeof(*b));
    if (b == NULL) {
        set_err(err, errlen, "out of memory");
        return NULL;
    }
    memcpy(b->sig, signals, n_signals * sizeof(*signals));
    memcpy(b->msg, messages, n_messages * sizeof(*messages));
    b->n_sig = n_signals;
    b->n_msg = n_messages;
    b->n_replies = n_replies;
    for (i = 0u; i < n_messages; ++i) {
        const fsw_inproc_message_t *m = &messages[i];
        const uint32_t type = FSW_CAN_TYPE_OF(m->base_id);
        if ((uint32_t)m->first_signal + m->n_signals > n_signals || b->by_type[type] != 0u
            || (m->counter_signal != FSW_INPROC_BUS_NO_COUNTER && m->counter_signal >= m->n_signals)
            || (m->reply_slot != FSW_INPROC_BUS_NOT_A_REPLY && m->reply_slot >= n_replies)) {
            (void)snprintf(msg, sizeof(msg), "message %u (id 0x%08X): bad signal run, type, counter or slot",
                           (unsigned)i, (unsigned)m->base_id);
            set_err(err, errlen, msg);
            free(b);
            return NULL;
        }
        b->by_type[type] = (uint8_t)(i + 1u);
        if (m->reply_slot != FSW_INPROC_BUS_NOT_A_REPLY) {
            n_slots++;
        }
    }
    /* every slot once, rows of reply values within REPLY_VALUES_MAX */
    for (i = 0u; i < n_replies; ++i) {
        uint32_t k, found = 0u;
        for (k = 0u; k < n_messages; ++k) {
            if (messages[k].reply_slot == i) {
                found++;
                b->reply_offset[i] = off;
                off += messages[k].n_signals;
            }
        }
        if (found != 1u) {
            n_slots = 0u;
        }
    }
    if (n_slots != n_replies || off > FSW_INPROC_BUS_REPLY_VALUES_MAX) {
        set_err(err, errlen, "reply slots are not 0..n_replies-1 once each, or too many reply values");
        free(b);
        return NULL;
    }
    (void)snprintf(b->channel, sizeof(b->channel), "%s", channel);
    set_err(err, errlen, "");
    return b;
}

void fsw_inproc_bus_destroy(void *bus)
{
    free(bus);
}

/* The harness's encoding rule (sil/can_defs.py MessageDef.encode): raw = round-half-even(v / LSB),
 * clamped to the range; NaN -> nan_raw; either counts as clamped. */
static uint64_t encode_signal(inproc_bus_t *b, uint32_t si, double v)
{
    const fsw_inproc_signal_t *s = &b->sig[si];
    const double q = v / s->scale;
    int64_t raw;
    int clamped = 1;
    if (q >= (double)(s->raw_max + 1)) {
        raw = s->raw_max;
    } else if (q <= (double)(s->raw_min - 1)) {
        raw = s->raw_min;
    } else if (q != q) {
        raw = s->nan_raw;
    } else {
        raw = (int64_t)nearbyint(q);
        if (raw > s->raw_max) {
            raw = s->raw_max;
        } else if (raw < s->raw_min) {
            raw = s->raw_min;
        } else {
            clamped = 0;
        }
    }
    if (clamped) {
        b->clamp_seq++;
        if (b->clamp_count[si]++ == 0u) {
            b->clamp_first[si] = b->clamp_seq;
        }
    }
    return ((uint64_t)raw & sig_mask(s)) << s->start;
}

/* The decoding rule (MessageDef.decode); 0 when the raw value is out of range. */
static int decode_signal(const fsw_inproc_signal_t *s, uint64_t word, double *value, int64_t *raw_out)
{
    const uint64_t mask = sig_mask(s);
    const uint64_t u = (word >> s->start) & mask;
    int64_t raw = (int64_t)u;
    if (s->is_signed && (u & (UINT64_C(1) << (s->length - 1u))) != 0u) {
        raw -= (int64_t)(mask + 1u);
    }
    if (raw > s->raw_max || raw < s->raw_min) {
        return 0;
    }
    *raw_out = raw;
    *value = s->is_int ? (double)raw : (double)raw * s->scale;
    return 1;
}

static const char HEX[] = "0123456789ABCDEF";

/* python-can CanutilsLogWriter's line of an extended data frame: "(T) CHAN 01AD000F#0011..EEFF T\n". */
static uint32_t log_line(char *out, const char *prefix, uint32_t prefix_len, const fsw_can_frame_t *f, int rx)
{
    uint32_t n = prefix_len, k;
    memcpy(out, prefix, prefix_len);
    for (k = 0u; k < 8u; ++k) {
        out[n++] = HEX[(f->id >> (28u - 4u * k)) & 0xFu];
    }
    out[n++] = '#';
    for (k = 0u; k < 8u; ++k) {
        out[n++] = HEX[f->data[k] >> 4];
        out[n++] = HEX[f->data[k] & 0xFu];
    }
    out[n++] = ' ';
    out[n++] = rx ? 'R' : 'T';
    out[n++] = '\n';
    return n;
}

static void put_word(fsw_can_frame_t *f, uint32_t id, uint64_t word)
{
    uint32_t k;
    f->id = id;
    f->dlc = 8u;
    f->flags = FSW_CAN_FRAME_EXT;
    for (k = 0u; k < 8u; ++k) {
        f->data[k] = (uint8_t)(word >> (8u * k));
    }
}

static uint64_t get_word(const fsw_can_frame_t *f)
{
    uint64_t w = 0u;
    uint32_t k;
    for (k = 0u; k < 8u; ++k) {
        w |= (uint64_t)f->data[k] << (8u * k);
    }
    return w;
}

/* Sorts one reply frame into its node's row; 0 when the harness would not take it as it is
 * (not a reply, unknown node, out of range, another counter, repeated). */
static int take_reply(const inproc_bus_t *b, uint32_t n_nodes, uint64_t counter, const fsw_can_frame_t *f,
                      double *rows, uint32_t *seen)
{
    const uint32_t node = FSW_CAN_NODE_OF(f->id);
    const uint64_t word = get_word(f);
    const fsw_inproc_message_t *m;
    double *row;
    uint32_t k, mi;
    if ((f->id & FSW_CAN_ID_BLOCK_MASK) != FSW_CAN_ID_BLOCK || node < 1u || node > n_nodes) {
        return 0;
    }
    mi = b->by_type[FSW_CAN_TYPE_OF(f->id)];
    if (mi == 0u || b->msg[mi - 1u].reply_slot == FSW_INPROC_BUS_NOT_A_REPLY) {
        return 0;
    }
    m = &b->msg[mi - 1u];
    if ((seen[node - 1u] >> m->reply_slot) & 1u) {
        return 0;
    }
    row = &rows[(node - 1u) * FSW_INPROC_BUS_REPLY_VALUES_MAX + b->reply_offset[m->reply_slot]];
    for (k = 0u; k < m->n_signals; ++k) {
        const fsw_inproc_signal_t *s = &b->sig[m->first_signal + k];
        int64_t raw;
        if (!decode_signal(s, word, &row[k], &raw)) {
            return 0;
        }
        if (k == m->counter_signal && (uint64_t)raw != counter % ((uint64_t)s->raw_max + 1u)) {
            return 0;
        }
    }
    seen[node - 1u] |= 1u << m->reply_slot;
    return 1;
}

int fsw_inproc_bus_cycle(void *bus, void *const *nodes, uint32_t n_nodes, fsw_inproc_cycle_t *io)
{
    inproc_bus_t *b = (inproc_bus_t *)bus;
    fsw_can_frame_t in[FSW_INPROC_BUS_NODE_RX_MAX];
    uint32_t seen[FSW_INPROC_BUS_NODES_MAX];
    uint32_t i, j, v = 0u, n_rx = 0u, all = 0u, good = 1u;
    char prefix[FSW_INPROC_BUS_LINE_MAX];
    uint32_t prefix_len = 0u, log_len = 0u;

    if (b == NULL || nodes == NULL || io == NULL) {
        return (int)FSW_ERR_NULL;
    }
    if (n_nodes == 0u || n_nodes > FSW_INPROC_BUS_NODES_MAX || io->n_tx > FSW_INPROC_BUS_TX_MAX) {
        return (int)FSW_ERR_INPUT;
    }
    for (i = 0u; i < io->n_tx; ++i) {       /* check everything before anything is sent */
        if (io->tx_msg[i] >= b->n_msg || io->tx_node[i] > FSW_CAN_NODE_MAX) {
            return (int)FSW_ERR_INPUT;
        }
        v += b->msg[io->tx_msg[i]].n_signals;
    }
    if (v > FSW_INPROC_BUS_VALUES_MAX) {
        return (int)FSW_ERR_INPUT;
    }
    for (j = 0u; j < n_nodes; ++j) {
        if (nodes[j] == NULL) {
            return (int)FSW_ERR_NULL;
        }
    }
    if (io->log) {                         /* one timestamp for the cycle's lines */
        const int pn = snprintf(prefix, sizeof(prefix), "(%f) %s ", io->log_t_s, b->channel);
        if (pn <= 0 || (uint32_t)pn > FSW_INPROC_BUS_LINE_MAX - 32u) {
            return (int)FSW_ERR_INPUT;
        }
        prefix_len = (uint32_t)pn;
    }
    /* encode */
    v = 0u;
    for (i = 0u; i < io->n_tx; ++i) {
        const fsw_inproc_message_t *m = &b->msg[io->tx_msg[i]];
        uint64_t word = 0u;
        uint32_t k;
        for (k = 0u; k < m->n_signals; ++k) {
            word |= encode_signal(b, (uint32_t)m->first_signal + k, io->values[v++]);
        }
        put_word(&io->frames[i], m->base_id | io->tx_node[i], word);
    }
    io->n_frames_tx = io->n_tx;
    /* every node: what its acceptance filter takes (fsw/port/socketcan.c: our block, its id or
     * broadcast), up to its receive FIFO; then its replies */
    for (j = 0u; j < n_nodes; ++j) {
        uint32_t n_in = 0u, got;
        for (i = 0u; i < io->n_tx && n_in < FSW_INPROC_BUS_NODE_RX_MAX; ++i) {
            const uint32_t id = io->frames[i].id;
            const uint32_t dest = FSW_CAN_NODE_OF(id);
            if ((id & FSW_CAN_ID_BLOCK_MASK) == FSW_CAN_ID_BLOCK && (dest == 0u || dest == j + 1u)) {
                in[n_in++] = io->frames[i];
            }
        }
        if (io->timing) {
            struct timespec t0, t1;
            (void)clock_gettime(CLOCK_MONOTONIC, &t0);
            got = fsw_inproc_exchange(nodes[j], in, n_in, &io->frames[io->n_tx + n_rx], FSW_INPROC_BUS_NODE_TX_MAX);
            (void)clock_gettime(CLOCK_MONOTONIC, &t1);
            io->node_ns += (uint64_t)((int64_t)(t1.tv_sec - t0.tv_sec) * INT64_C(1000000000)
                                      + (int64_t)(t1.tv_nsec - t0.tv_nsec));
        } else {
            got = fsw_inproc_exchange(nodes[j], in, n_in, &io->frames[io->n_tx + n_rx], FSW_INPROC_BUS_NODE_TX_MAX);
        }
        n_rx += got;
        seen[j] = 0u;
    }
    io->n_frames_rx = n_rx;
    /* the harness's side */
    for (i = 0u; i < n_rx; ++i) {
        fsw_can_frame_t *f = &io->frames[io->n_tx + i];
        f->dlc = 8u;                        /* as the harness takes them: 8 data bytes, extended */
        f->flags = FSW_CAN_FRAME_EXT;
        if (good && !take_reply(b, n_nodes, io->counter, f, io->reply_values, seen)) {
            good = 0u;
        }
    }
    all = (1u << b->n_replies) - 1u;
    for (j = 0u; j < n_nodes && good; ++j) {
        good = seen[j] == all;
    }
    io->nominal = good;
    if (io->log) {
        for (i = 0u; i < io->n_tx + n_rx; ++i) {
            log_len += log_line(&io->log_text[log_len], prefix, prefix_len, &io->frames[i], i >= io->n_tx);
        }
    }
    io->log_len = log_len;
    return (int)FSW_OK;
}

uint32_t fsw_inproc_bus_abi_size(void)
{
    return (uint32_t)sizeof(fsw_inproc_cycle_t);
}

uint32_t fsw_inproc_bus_clamped(const void *bus, uint64_t *count, uint64_t *first, uint32_t n)
{
    const inproc_bus_t *b = (const inproc_bus_t *)bus;
    uint32_t i;
    if (b == NULL || count == NULL || first == NULL) {
        return 0u;
    }
    for (i = 0u; i < n && i < b->n_sig; ++i) {
        count[i] = b->clamp_count[i];
        first[i] = b->clamp_first[i];
    }
    return i;
}
