/* Bare-metal CAN port: the seam an on-board computer's CAN driver fills in.
 *
 * What is here: the fsw_can_port_t for the node core, and a single-producer /
 * single-consumer receive queue between the controller's receive interrupt
 * (producer) and the main loop (consumer), so the node core never runs in an
 * interrupt. What the driver writes: the four obc_can_hw_* functions declared
 * below, for its controller (bxCAN, FDCAN in classic mode, MCAN, SJA1000...).
 *
 * Main loop of an OBC image, lockstep or free-running:
 *
 *     static fsw_bm_can_t can;            // static: no heap
 *     static fsw_node_t node;
 *     fsw_bm_can_init(&can, node_id);     // programs bit rate and acceptance filters
 *     fsw_can_port_t port = fsw_bm_can_port(&can);
 *     fsw_node_init(&node, node_id, FSW_NODE_LOCKSTEP, &cfg, &port);
 *     for (;;) {
 *         wait_for_interrupt();           // the receive ISR calls fsw_bm_can_rx_isr()
 *         fsw_node_poll(&node, FSW_BM_CAN_RXQ);
 *         // free-running instead: on the timer tick, fsw_node_run_cycle(&node, t_s)
 *     }
 */
#ifndef FSW_PORT_CAN_BAREMETAL_H
#define FSW_PORT_CAN_BAREMETAL_H

#include "fsw_can_port.h"

/* Receive queue depth: one cycle is at most 8 frames for a node (7 sensor + TICK); 32 gives
 * four cycles of slack before a slow main loop loses frames (counted in rx_dropped). Power of 2. */
#define FSW_BM_CAN_RXQ 32u

typedef struct {
    fsw_can_frame_t rxq[FSW_BM_CAN_RXQ];
    volatile uint32_t rx_head;     /* written by the consumer (main loop) only */
    volatile uint32_t rx_tail;     /* written by the producer (ISR) only */
    volatile uint32_t rx_dropped;  /* ISR: queue full */
    uint32_t tx_refused;           /* obc_can_hw_transmit had no free mailbox */
    uint8_t node_id;
    bool hw_ok;
} fsw_bm_can_t;

/* ---- provided here --------------------------------------------------------- */

/* Zeroes the queue and calls obc_can_hw_init with the acceptance filters of
 * node_id (our block, 29-bit, node id = node_id or 0). FSW_OK, or the driver's error. */
fsw_status_t fsw_bm_can_init(fsw_bm_can_t *c, uint8_t node_id);

/* The port to hand to fsw_node_init. */
fsw_can_port_t fsw_bm_can_port(fsw_bm_can_t *c);

/* Called by the driver's receive ISR for every frame it read from the
 * controller's FIFO. Never blocks; a full queue drops the frame (counted). */
void fsw_bm_can_rx_isr(fsw_bm_can_t *c, const fsw_can_frame_t *f);

/* ---- written by the OBC's driver ----------------------------------------- */

/* One acceptance filter: a frame passes when (id & mask) == (filter_id & mask)
 * and it is a 29-bit frame. */
typedef struct {
    uint32_t id;
    uint32_t mask;
} fsw_bm_can_filter_t;

/* Bring the controller up: classic CAN 2.0B, bitrate_bps (the bus is
 * designed for 1 Mbit/s: a cycle's 14 frames per node take ~2 ms of bus time
 * at 130 bits a frame), the given filters for 29-bit frames (anything not
 * matching never reaches the ISR), automatic retransmission on, receive
 * interrupt enabled. Return FSW_OK or FSW_ERR_CONFIG (bit timing impossible,
 * too many filters for the hardware). */
fsw_status_t obc_can_hw_init(uint32_t bitrate_bps, const fsw_bm_can_filter_t *filters, uint32_t n_filters);

/* Put one frame into a free transmit mailbox and return at once: FSW_OK, or
 * FSW_ERR_NOT_READY when every mailbox is busy (the node counts and drops it;
 * it never waits). Frames must leave in the order given: with several
 * mailboxes use the controller's FIFO transmit mode or one mailbox only,
 * otherwise identifier priority reorders a reply. */
fsw_status_t obc_can_hw_transmit(const fsw_can_frame_t *f);

/* Bus-off recovery and error counters belong to the driver; it may report a
 * bus-off through this (FSW_OK = error-active or passive, FSW_ERR_INPUT = bus-off). */
fsw_status_t obc_can_hw_status(void);

#endif /* FSW_PORT_CAN_BAREMETAL_H */
