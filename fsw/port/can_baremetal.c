/* Bare-metal CAN port (can_baremetal.h): the ISR-to-main-loop queue and the
 * fsw_can_port_t over it, plus documented stubs of the hardware functions
 * that an OBC's driver replaces. Builds with the flight warning set on the
 * host and on arm-none-eabi (mk/can.mk, can-baremetal-check). */
#include "can_baremetal.h"

#include <stddef.h>
#include <string.h>

#define BM_BITRATE_BPS 1000000u

/* Single producer (ISR), single consumer (main loop): each index is written
 * by one side only, so no lock is needed on a single core. The memory
 * barrier makes the frame's bytes visible before the index that publishes
 * them (needed on cores with write buffers; a compiler barrier on M4). */
static void publish_barrier(void)
{
#if defined(__GNUC__)
    __asm__ volatile("" ::: "memory");
#endif
}

void fsw_bm_can_rx_isr(fsw_bm_can_t *c, const fsw_can_frame_t *f)
{
    uint32_t tail = c->rx_tail;
    if (tail - c->rx_head >= FSW_BM_CAN_RXQ) {
        c->rx_dropped = c->rx_dropped + 1u;
        return;
    }
    c->rxq[tail & (FSW_BM_CAN_RXQ - 1u)] = *f;
    publish_barrier();
    c->rx_tail = tail + 1u;
}

static fsw_status_t bm_recv(void *ctx, fsw_can_frame_t *f)
{
    fsw_bm_can_t *c = (fsw_bm_can_t *)ctx;
    uint32_t head = c->rx_head;
    if (head == c->rx_tail) {
        return FSW_ERR_NOT_READY;
    }
    publish_barrier();
    *f = c->rxq[head & (FSW_BM_CAN_RXQ - 1u)];
    publish_barrier();
    c->rx_head = head + 1u;
    return FSW_OK;
}

static fsw_status_t bm_send(void *ctx, const fsw_can_frame_t *f)
{
    fsw_bm_can_t *c = (fsw_bm_can_t *)ctx;
    fsw_status_t st;
    if (!c->hw_ok) {
        return FSW_ERR_NOT_READY;
    }
    st = obc_can_hw_transmit(f);
    if (st != FSW_OK) {
        c->tx_refused++;
    }
    return st;
}

fsw_status_t fsw_bm_can_init(fsw_bm_can_t *c, uint8_t node_id)
{
    fsw_bm_can_filter_t flt[2];
    fsw_status_t st;
    if (c == NULL) {
        return FSW_ERR_NULL;
    }
    memset(c, 0, sizeof(*c));
    if (node_id < 1u || node_id > FSW_CAN_NODE_MAX) {
        return FSW_ERR_CONFIG;
    }
    c->node_id = node_id;
    flt[0].id = FSW_CAN_ID_BLOCK | (uint32_t)node_id;
    flt[0].mask = FSW_CAN_ID_BLOCK_MASK | FSW_CAN_ID_NODE_MASK;
    flt[1].id = FSW_CAN_ID_BLOCK | FSW_CAN_NODE_BROADCAST;
    flt[1].mask = flt[0].mask;
    st = obc_can_hw_init(BM_BITRATE_BPS, flt, 2u);
    c->hw_ok = (st == FSW_OK);
    return st;
}

fsw_can_port_t fsw_bm_can_port(fsw_bm_can_t *c)
{
    fsw_can_port_t p;
    p.ctx = c;
    p.send = bm_send;
    p.recv = bm_recv;
    return p;
}

/* ---- stubs: an OBC driver replaces these (define FSW_BM_CAN_HAVE_DRIVER and
 * link its own). They keep the image linkable on a board without CAN: the
 * node then runs, receives nothing and counts every reply frame as refused. */
#ifndef FSW_BM_CAN_HAVE_DRIVER
fsw_status_t obc_can_hw_init(uint32_t bitrate_bps, const fsw_bm_can_filter_t *filters, uint32_t n_filters)
{
    /* Driver: compute the bit timing for bitrate_bps from the CAN kernel clock
     * (sample point ~87.5 %), program n_filters 29-bit mask filters, leave
     * init mode, enable the FIFO-0 receive interrupt whose handler reads each
     * frame into an fsw_can_frame_t (id without flag bits, dlc, FSW_CAN_FRAME_EXT
     * / _RTR) and calls fsw_bm_can_rx_isr(). */
    (void)bitrate_bps;
    (void)filters;
    (void)n_filters;
    return FSW_ERR_NOT_READY;
}

fsw_status_t obc_can_hw_transmit(const fsw_can_frame_t *f)
{
    /* Driver: if the transmit FIFO has room, write id | extended flag, dlc and
     * the 8 data bytes, request transmission, return FSW_OK; else FSW_ERR_NOT_READY. */
    (void)f;
    return FSW_ERR_NOT_READY;
}

fsw_status_t obc_can_hw_status(void)
{
    /* Driver: read the error status register; FSW_ERR_INPUT when bus-off. */
    return FSW_ERR_NOT_READY;
}
#endif
