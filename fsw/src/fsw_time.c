/* Mission time helpers (fsw_time.h). */
#include "fsw_time.h"
#include "fsw_libm.h"

/* Largest float below 2^32: q below it converts to uint32_t without overflow
 * in both builds (in float, 4294967295.0 would round up to 2^32). */
#define MS_U32_LIMIT FSW_C(4294967040.0)
/* Whole-ms tolerance of fsw_time_ms_of_s_exact: above float rounding of
 * s * 1000 for s <= 60 s (0.004 ms), far below any real fraction. */
#define MS_WHOLE_TOL FSW_C(0.01)

fsw_real_t fsw_time_span_s(fsw_time_ms_t span_ms)
{
    const uint32_t hi = (uint32_t)(span_ms >> 32);
    const uint32_t lo = (uint32_t)(span_ms & 0xFFFFFFFFu);
    fsw_real_t ms = (fsw_real_t)lo;
    if (hi != 0u) {
        ms += (fsw_real_t)hi * FSW_C(4294967296.0);
    }
    return ms / (fsw_real_t)FSW_TIME_MS_PER_S;
}

fsw_status_t fsw_time_ms_of_s(fsw_real_t s, uint32_t *ms)
{
    fsw_real_t q;
    if (ms == 0) {
        return FSW_ERR_NULL;
    }
    q = s * (fsw_real_t)FSW_TIME_MS_PER_S;
    if (!(q >= FSW_C(0.0) && q < MS_U32_LIMIT)) {
        *ms = 0u;
        return FSW_ERR_INPUT;
    }
    *ms = (uint32_t)(q + FSW_C(0.5));
    return FSW_OK;
}

fsw_status_t fsw_time_ms_of_s_exact(fsw_real_t s, uint32_t *ms)
{
    fsw_status_t st = fsw_time_ms_of_s(s, ms);
    if (st != FSW_OK) {
        return st;
    }
    if (fsw_fabs(s * (fsw_real_t)FSW_TIME_MS_PER_S - (fsw_real_t)*ms) > MS_WHOLE_TOL) {
        *ms = 0u;
        return FSW_ERR_INPUT;
    }
    return FSW_OK;
}
