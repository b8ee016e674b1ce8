/* The image's stand-in for an OBC CAN controller driver (the obc_can_hw_*
 * functions of fsw/port/can_baremetal.h): QEMU's AN386 has no CAN
 * controller, so transmitted frames land in a capture buffer the image
 * checks, and received frames are injected through fsw_bm_can_rx_isr as the
 * receive interrupt would. */
#ifndef CAN_CAPTURE_H
#define CAN_CAPTURE_H

#include "fsw_codec.h"

#define CAN_CAPTURE_MAX 16u

typedef struct {
    fsw_can_frame_t frames[CAN_CAPTURE_MAX];
    uint32_t n;            /* frames captured since the last clear */
    uint32_t n_filters;    /* acceptance filters programmed by obc_can_hw_init */
    uint32_t bitrate_bps;
} can_capture_t;

/* The capture of the one controller (a driver's hardware state is global). */
can_capture_t *can_capture(void);
void can_capture_clear(void);

#endif /* CAN_CAPTURE_H */
