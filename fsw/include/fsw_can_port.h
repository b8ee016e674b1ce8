/* The CAN port: how the node core reaches a CAN controller without knowing
 * which one. A port is two function pointers and the driver's own context,
 * filled in by the platform (as libcsp's interface drivers are): Linux
 * SocketCAN (fsw/port/socketcan.c), the in-process harness port
 * (fsw/port/inproc.c) and an OBC's controller (fsw/port/can_baremetal.c).
 *
 * Contract for every port:
 *  - send() queues one frame for transmission and returns at once: FSW_OK
 *    queued; FSW_ERR_NOT_READY no room in the transmit queue right now (the
 *    node drops the frame and counts it; it never retries, so a cycle's reply
 *    can never delay the next cycle); any other negative status is a driver
 *    failure, also counted.
 *  - recv() never blocks: FSW_OK one frame written to *frame (the oldest
 *    received), FSW_ERR_NOT_READY none pending, other negative = failure.
 *    Frames come out in bus order. Error frames, if the driver reports them,
 *    carry FSW_CAN_FRAME_ERR.
 *  - Neither is called from an interrupt by the node core; a driver that
 *    receives in an ISR keeps its own queue between the ISR and recv().
 *  - Waiting (poll(), sleep-until-interrupt) is the platform's business: the
 *    node core only ever drains what is there. */
#ifndef FSW_CAN_PORT_H
#define FSW_CAN_PORT_H

#include "fsw_codec.h"

typedef struct {
    void *ctx;
    fsw_status_t (*send)(void *ctx, const fsw_can_frame_t *frame);
    fsw_status_t (*recv)(void *ctx, fsw_can_frame_t *frame);
} fsw_can_port_t;

#endif /* FSW_CAN_PORT_H */
