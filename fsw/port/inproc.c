/* In-process CAN port: the node core and flight cycle as a shared object for
 * the Python harness (sil/transport.py, kind "inproc", through ctypes).
 *
 * Frames cross the library boundary as arrays of fsw_can_frame_t. The
 * harness pushes a cycle's frames, runs them (a TICK inside runs the flight
 * cycle), and pops the reply frames the node "transmitted": all in one call
 * (fsw_inproc_exchange) so the per-cycle cost is one foreign call per node.
 * No threads, no clocks: the same inputs give the same outputs, bit for bit,
 * as the fsw_node program (built from the same objects, mk/can.mk).
 *
 * This is a port (it may use the OS): each node is one heap block, created
 * and destroyed by the harness. */
#include <float.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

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
        (void)snprintf(msg, sizeof(msg), "node id %u: fsw_cycle_config_default accepts only 1 or 2",
                       (unsigned)node_id);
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
