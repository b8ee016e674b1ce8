/* obc_can_hw_* for the emulated image (can_capture.h). Port code: a driver
 * owns its controller, so its state is a file-scope static. */
#include "can_capture.h"
#include "can_baremetal.h"

static can_capture_t cap;

can_capture_t *can_capture(void)
{
    return &cap;
}

void can_capture_clear(void)
{
    cap.n = 0u;
}

fsw_status_t obc_can_hw_init(uint32_t bitrate_bps, const fsw_bm_can_filter_t *filters, uint32_t n_filters)
{
    /* A bxCAN has 14 filter banks; more would not fit a real part either. */
    if (filters == 0 || n_filters == 0u || n_filters > 14u || bitrate_bps == 0u) {
        return FSW_ERR_CONFIG;
    }
    cap.bitrate_bps = bitrate_bps;
    cap.n_filters = n_filters;
    cap.n = 0u;
    return FSW_OK;
}

/* Like a full transmit FIFO when the buffer is full: the node counts and drops. */
fsw_status_t obc_can_hw_transmit(const fsw_can_frame_t *f)
{
    if (f == 0) {
        return FSW_ERR_NULL;
    }
    if (cap.n >= CAN_CAPTURE_MAX) {
        return FSW_ERR_NOT_READY;
    }
    cap.frames[cap.n++] = *f;
    return FSW_OK;
}

fsw_status_t obc_can_hw_status(void)
{
    return FSW_OK;
}
