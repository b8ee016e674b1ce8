/* In-process CAN port: the ABI of build/can/libfsw_inproc*.so for the Python harness
 * (sil/transport.py, through ctypes). fsw/port/inproc.c implements it.
 *
 * Two layers:
 * - one node (fsw_inproc_create ... fsw_inproc_counters): frames in, frames out, one
 *   node's flight cycle per TICK;
 * - the harness's bus (fsw_inproc_bus_*): one call per control cycle encodes the
 *   harness's frames from signal values, hands every node what its acceptance filter
 *   takes, runs the nodes, collects and decodes their replies and formats the candump
 *   lines of the cycle. The frame layouts come from the caller (the DBC as
 *   sil/can_defs.py reads it), so this file knows no message.
 *
 * This is a port (it may use the OS): the handles are heap blocks the harness creates
 * and destroys; a clock is read only when the caller asks for timing; the arithmetic of the bus layer is the harness's (double, round half to
 * even), not the flight code's fsw_real_t. */
#ifndef FSW_INPROC_H
#define FSW_INPROC_H

#include <stdint.h>

#include "fsw_codec.h"

/* ---------------------------------------------------------------- one node */
void *fsw_inproc_create(uint8_t node_id, uint32_t pacing, uint32_t n_keys, const char *const *keys,
                        const double *values, char *err, uint32_t errlen);
void fsw_inproc_destroy(void *h);
uint32_t fsw_inproc_push(void *h, const fsw_can_frame_t *frames, uint32_t n);
uint32_t fsw_inproc_run(void *h);
int fsw_inproc_run_cycle(void *h, uint64_t t_ms);
uint32_t fsw_inproc_pop(void *h, fsw_can_frame_t *out, uint32_t max);
uint32_t fsw_inproc_exchange(void *h, const fsw_can_frame_t *in, uint32_t n_in, fsw_can_frame_t *out,
                             uint32_t max_out);
uint32_t fsw_inproc_n_counters(void);
const char *fsw_inproc_counter_name(uint32_t i);
uint32_t fsw_inproc_counters(void *h, uint32_t *out, uint32_t n);

/* ---------------------------------------------------------------- the harness's bus */
#define FSW_INPROC_BUS_NODES_MAX 64u      /* node ids 1..64: a harness's swarm (the CAN field allows 254) */
#define FSW_INPROC_BUS_NODE_RX_MAX 32u    /* frames one node receives per cycle (its receive FIFO) */
#define FSW_INPROC_BUS_NODE_TX_MAX 64u    /* reply frames taken from one node per cycle */
#define FSW_INPROC_BUS_TX_MAX 512u        /* harness frames per cycle (64 nodes x their sensor and link frames) */
#define FSW_INPROC_BUS_VALUES_MAX 4096u   /* their signal values */
#define FSW_INPROC_BUS_SIGNALS_MAX 128u   /* signals of the interface */
#define FSW_INPROC_BUS_MESSAGES_MAX 32u   /* messages of the interface */
#define FSW_INPROC_BUS_REPLIES_MAX 8u     /* messages of one node's reply set */
#define FSW_INPROC_BUS_REPLY_VALUES_MAX 64u   /* their signal values, per node */
#define FSW_INPROC_BUS_FRAMES_MAX (FSW_INPROC_BUS_TX_MAX + FSW_INPROC_BUS_NODES_MAX * FSW_INPROC_BUS_NODE_TX_MAX)
#define FSW_INPROC_BUS_CHANNEL_MAX 16u    /* log channel name, with its NUL */
#define FSW_INPROC_BUS_LINE_MAX 80u       /* one candump line */
#define FSW_INPROC_BUS_LOG_MAX (FSW_INPROC_BUS_FRAMES_MAX * FSW_INPROC_BUS_LINE_MAX)
#define FSW_INPROC_BUS_NO_COUNTER 0xFFu   /* fsw_inproc_message_t.counter_signal of a message without one */
#define FSW_INPROC_BUS_NOT_A_REPLY 0xFFu  /* fsw_inproc_message_t.reply_slot of a harness frame */

/* One signal: little-endian integer field, value = raw * scale (raw alone when is_int). */
typedef struct {
    double scale;       /* LSB */
    int64_t raw_min;
    int64_t raw_max;
    int64_t nan_raw;    /* what NaN encodes as */
    uint8_t start;      /* first bit, 0..63 */
    uint8_t length;     /* bits, 1..52 */
    uint8_t is_signed;
    uint8_t is_int;
    uint8_t pad[4];
} fsw_inproc_signal_t;

/* One message: its node-0 identifier and its signals (a run of the signal table). */
typedef struct {
    uint32_t base_id;
    uint8_t first_signal;
    uint8_t n_signals;
    uint8_t counter_signal;   /* replies: the signal (index within the message) that must equal the
                                 tick's counter modulo raw_max + 1; FSW_INPROC_BUS_NO_COUNTER: none */
    uint8_t reply_slot;       /* position in a node's reply set, 0..n_replies-1, or FSW_INPROC_BUS_NOT_A_REPLY */
} fsw_inproc_message_t;

/* One control cycle's input and output (the caller owns it; one per bus). */
typedef struct {
    /* in */
    uint64_t counter;                          /* the tick's counter (any value: compared modulo) */
    double log_t_s;                            /* timestamp of the cycle's candump lines */
    uint32_t n_tx;                             /* harness frames to encode and send, in order */
    uint32_t log;                              /* 0: no candump lines */
    uint32_t timing;                           /* 1: measure the nodes' time (node_ns); outputs unchanged */
    uint8_t tx_msg[FSW_INPROC_BUS_TX_MAX];     /* message index of each */
    uint8_t tx_node[FSW_INPROC_BUS_TX_MAX];    /* node id of each (0: broadcast) */
    double values[FSW_INPROC_BUS_VALUES_MAX];  /* their signal values, frame after frame */
    /* out */
    uint32_t n_frames_tx;                      /* frames[0 .. n_frames_tx): sent by the harness */
    uint32_t n_frames_rx;                      /* then n_frames_rx: received from the nodes, node by node */
    uint32_t nominal;                          /* 1: every node sent its whole reply set once, every frame
                                                  valid, in range and carrying the counter: reply_values hold
                                                  the decoded signals; 0: the caller sorts the frames out */
    uint32_t log_len;                          /* bytes of log_text */
    uint64_t node_ns;                          /* timing: monotonic ns inside the nodes (fsw_inproc_exchange),
                                                  summed over the cycles (the caller zeroes it) */
    fsw_can_frame_t frames[FSW_INPROC_BUS_FRAMES_MAX];
    double reply_values[FSW_INPROC_BUS_NODES_MAX * FSW_INPROC_BUS_REPLY_VALUES_MAX];  /* per node: the reply
                                                  set's signals in reply-slot order, a row of REPLY_VALUES_MAX */
    char log_text[FSW_INPROC_BUS_LOG_MAX];     /* candump -L lines, not NUL-terminated */
} fsw_inproc_cycle_t;

/* The interface's layout (copied; n_replies messages have a reply_slot) and the candump channel.
 * NULL and a message in err when the tables are inconsistent. */
void *fsw_inproc_bus_create(const fsw_inproc_signal_t *signals, uint32_t n_signals,
                            const fsw_inproc_message_t *messages, uint32_t n_messages, uint32_t n_replies,
                            const char *channel, char *err, uint32_t errlen);
void fsw_inproc_bus_destroy(void *bus);
/* One cycle with nodes[0 .. n_nodes) as node ids 1 .. n_nodes. FSW_OK, or FSW_ERR_INPUT (bad index,
 * too many frames or values: nothing sent) / FSW_ERR_NULL. */
int fsw_inproc_bus_cycle(void *bus, void *const *nodes, uint32_t n_nodes, fsw_inproc_cycle_t *io);
/* Per signal: how many values were clamped (or NaN) when encoding, and the sequence number of the
 * first such value (0: never), for n = min(n, n_signals) signals; returns n. */
uint32_t fsw_inproc_bus_clamped(const void *bus, uint64_t *count, uint64_t *first, uint32_t n);
/* sizeof(fsw_inproc_cycle_t): the caller's declaration of it must have the same size. */
uint32_t fsw_inproc_bus_abi_size(void);

#endif
