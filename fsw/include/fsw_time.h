/* Mission time: one integer representation, from the TICK frame to every
 * onboard model.
 *
 * Mission time is a count of whole milliseconds since the mission epoch
 * (fsw_time_ms_t). Every control period the cycle accepts is a whole number
 * of milliseconds (10 ms .. 60 s), so k periods after the epoch is exactly
 * k * period_ms at any k: nothing accumulates, nothing rounds. The TICK frame
 * carries 40 bits of it (FSW_TIME_MS_MAX, 34.8 years).
 *
 * A float holds 24 bits: as seconds it would resolve 10 ms only up to
 * 2^24 x 10 ms / 2 = 23 h, 0.1 s up to 9.7 days. So the flight code keeps time
 * as this integer and turns only *spans* (the time since the last sample,
 * the period) into fsw_real_t seconds; the field model reduces the Earth
 * rotation angle in integer arithmetic (fsw_field.h). */
#ifndef FSW_TIME_H
#define FSW_TIME_H

#include "fsw_types.h"

typedef uint64_t fsw_time_ms_t;

#define FSW_TIME_MS_PER_S 1000u
/* Latest representable mission time: 2^40 - 1 ms = 34.8 years (the width of
 * TICK.t_ms; test_codec holds the two equal). */
#define FSW_TIME_MS_MAX UINT64_C(0xFFFFFFFFFF)

/** @brief A span in seconds: (fsw_real_t)span_ms / 1000, correctly rounded below
 * 2^24 ms (4.66 h) and within 2 float roundings above. No 64-bit integer to
 * float conversion (a library call on the Cortex-M4F).
 * @param[in] span_ms  the span [ms], any value (2^64 - 1 ms gives 1.8e16 s).
 * @return span_ms / 1000 [s]. */
fsw_real_t fsw_time_span_s(fsw_time_ms_t span_ms);

/** @brief The whole number of ms nearest to s seconds. FSW_ERR_INPUT (and *ms = 0)
 * for NaN, negative or s >= 4.29e6 s (no uint32_t).
 * @param[in]  s   time [s], valid in [0, 4.29e6) (s * 1000 below 4294967040).
 * @param[out] ms  the rounded milliseconds, or 0 on FSW_ERR_INPUT; caller-owned.
 * @return FSW_OK; FSW_ERR_INPUT for NaN, negative or too large s (*ms = 0);
 *         FSW_ERR_NULL when ms is NULL. */
fsw_status_t fsw_time_ms_of_s(fsw_real_t s, uint32_t *ms);

/** @brief Like fsw_time_ms_of_s, but also FSW_ERR_INPUT unless s is a whole number of
 * milliseconds (within 0.01 ms: float resolution at 60 s is 0.004 ms). For
 * the control period, whose multiples must be exact.
 * @param[in]  s   time [s], a whole number of ms in [0, 4.29e6).
 * @param[out] ms  the milliseconds, or 0 on FSW_ERR_INPUT; caller-owned.
 * @return FSW_OK; FSW_ERR_INPUT (*ms = 0) when s is out of range or more than
 *         0.01 ms from a whole millisecond; FSW_ERR_NULL when ms is NULL. */
fsw_status_t fsw_time_ms_of_s_exact(fsw_real_t s, uint32_t *ms);

/** @brief The index of the period t_ms falls in, t_ms / period_ms, given k_prev, an index this
 * returned before (or 0): the 64-bit division only when t_ms has left period k_prev. A cycle
 * that stays in its period (59 of 60 for the 60 s buckets) pays a multiply and two compares
 * instead of a library division (42 Cortex-M4F instructions in __udivmoddi4, the same at 60 days,
 * past 2^32 ms: docs/timing.md, cycle.ekf.real.formation.day60). Exact for any t_ms and any
 * order of calls.
 * @param[in] t_ms       mission time [ms].
 * @param[in] k_prev     an earlier result (or 0); k_prev * period_ms must not exceed t_ms's type.
 * @param[in] period_ms  the period [ms], > 0.
 * @return t_ms / period_ms. */
static inline fsw_time_ms_t fsw_time_period_index(fsw_time_ms_t t_ms, fsw_time_ms_t k_prev, uint32_t period_ms)
{
    const fsw_time_ms_t lo_ms = k_prev * (fsw_time_ms_t)period_ms;
    if (t_ms >= lo_ms && t_ms - lo_ms < (fsw_time_ms_t)period_ms) {
        return k_prev;
    }
    return t_ms / (fsw_time_ms_t)period_ms;
}

#endif /* FSW_TIME_H */
