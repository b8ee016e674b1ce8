/* The flight node: CAN frames in, one flight cycle per tick, CAN frames out.
 *
 * The node core sits between a CAN port (fsw_can_port.h) and the flight cycle
 * (fsw_cycle.h). It decodes harness frames into an fsw_cycle_in_t, runs
 * exactly one fsw_cycle_step per new tick (lockstep) or per call of
 * fsw_node_run_cycle (free-running, paced by the platform's clock), and
 * answers with DIPOLE + five telemetry frames carrying the tick's counter.
 * Every malformed or unexpected frame has a defined outcome and a counter
 * (docs/icd.md, "Faults"); CAN faults also raise FSW_FAULT_CAN_* in the
 * telemetry of the next cycle.
 *
 * No heap, no stdio, no global state: the caller owns fsw_node_t. */
#ifndef FSW_NODE_H
#define FSW_NODE_H

#include "fsw_can_port.h"
#include "fsw_cycle.h"

typedef enum {
    FSW_NODE_LOCKSTEP = 0,   /* one cycle per new TICK counter */
    FSW_NODE_FREE_RUN = 1    /* one cycle per fsw_node_run_cycle call; TICK ignored */
} fsw_node_pacing_t;

/* Cumulative counters (wrap at 2^32). Order = fsw_node_counter_name(). */
typedef struct {
    uint32_t rx_frames;        /* frames handled */
    uint32_t accepted;         /* ours, decoded, used */
    uint32_t ignored;          /* another node's, 11-bit or other block, error frames, TICK when self-paced */
    uint32_t bad_length;       /* our id with dlc != 8, or a remote frame */
    uint32_t unknown_id;       /* our block and node (or 0), type undefined or not a harness frame */
    uint32_t bad_range;        /* a raw value outside its signal's range: frame dropped */
    uint32_t counter_jump;     /* tick counter != last + 1 */
    uint32_t duplicate_tick;   /* tick counter == last: dropped */
    uint32_t stale_sensor;     /* MAG counter is not the tick's: sample dropped */
    uint32_t missing_sensor;   /* no MAG at a cycle, or half of a pair */
    uint32_t duplicate_sensor; /* a sensor frame repeated before the cycle: later one used */
    uint32_t sensor_invalid;   /* MAG status INVALID: sample not used */
    uint32_t cycles;           /* fsw_cycle_step calls */
    uint32_t cycle_errors;     /* fsw_cycle_step returned an error (its fallback output is sent) */
    uint32_t tx_frames;        /* frames the port accepted */
    uint32_t tx_errors;        /* frames the port refused (dropped) */
    uint32_t tx_clamped;       /* reply frames with a value clamped to its signal's range */
    uint32_t time_faults;      /* cycles whose mission time was refused (FSW_FAULT_TIME) */
    uint32_t act_limited;      /* cycles whose dipole was clamped to the hardware limit (FSW_FAULT_ACT_LIMIT) */
} fsw_node_counters_t;

#define FSW_NODE_N_COUNTERS 19u

typedef struct {
    uint8_t node_id;                 /* 1..FSW_CAN_NODE_MAX (254): our id on the bus */
    uint8_t pacing;                  /* fsw_node_pacing_t */
    fsw_can_port_t port;
    fsw_cycle_state_t cycle;
    fsw_cycle_in_t in;               /* sensor values collected since the last cycle */
    uint16_t have;                   /* one bit per sensor frame collected */
    uint8_t mag_counter;             /* counter and status of the collected MAG */
    uint8_t mag_status;
    uint8_t isl_counter;             /* counter of the collected ISL_SLOT */
    bool have_tick;                  /* a tick has been run: last_counter is valid */
    uint32_t last_counter;           /* TICK counter, modulo FSW_CAN_TICK_COUNTER_MAX + 1 */
    uint32_t free_counter;           /* cycle number when self-paced (no TICK) */
    uint32_t pending_faults;         /* FSW_FAULT_CAN_* for the next cycle's telemetry */
    fsw_node_counters_t counters;
    fsw_cycle_out_t last_out;        /* outputs of the last cycle run */
} fsw_node_t;

/** @brief Initialises a node: node_id must be 1..FSW_CAN_NODE_MAX (254) and equal cfg->node_id; the
 * cycle is initialised from cfg (its FSW_ERR_CONFIG is returned). port's send
 * and recv must be set. On error n is left unusable: fsw_node_handle then only
 * counts frames.
 * @param[out] n        the node, caller-owned storage (zeroed first once n, cfg and
 *                      port are non-NULL).
 * @param[in]  node_id  our id on the bus, 1..FSW_CAN_NODE_MAX, equal to cfg->node_id.
 * @param[in]  pacing   FSW_NODE_LOCKSTEP or FSW_NODE_FREE_RUN.
 * @param[in]  cfg      the flight cycle's configuration, copied (fsw_cycle_init).
 * @param[in]  port     the CAN port, copied; its send and recv must be set, its
 *                      ctx must outlive the node.
 * @return FSW_OK; FSW_ERR_NULL when n, cfg or port is NULL (nothing written) or
 *         send or recv is not set; FSW_ERR_CONFIG for node_id or pacing out of
 *         range; fsw_cycle_init's error (FSW_ERR_CONFIG) for cfg. */
fsw_status_t fsw_node_init(fsw_node_t *n, uint8_t node_id, fsw_node_pacing_t pacing,
                           const fsw_cycle_config_t *cfg, const fsw_can_port_t *port);

/** @brief Handles one received frame. In lockstep a new TICK runs the cycle and sends
 * the reply before returning.
 * @param[in,out] n  the node (initialised; an unusable one only counts the frame).
 * @param[in]     f  the received frame, caller-owned, read only during the call.
 * @return FSW_OK: used or ignored by design (another node's, foreign, a TICK when
 *         free-running); FSW_ERR_INPUT: a faulty frame (unknown type, wrong length
 *         or RTR, value out of range, duplicate TICK), dropped and counted;
 *         FSW_ERR_NULL when n or f is NULL. */
fsw_status_t fsw_node_handle(fsw_node_t *n, const fsw_can_frame_t *f);

/** @brief Takes up to max_frames frames from the port and handles each; returns how
 * many were taken (fewer when the port ran dry or failed).
 * @param[in,out] n           the node; NULL (or no recv) takes nothing.
 * @param[in]     max_frames  most frames to take, any value.
 * @return the number of frames taken, 0..max_frames. */
uint32_t fsw_node_poll(fsw_node_t *n, uint32_t max_frames);

/** @brief Free-running: one cycle now at mission time t_ms with what was collected,
 * reply numbered by the node's own cycle counter. FSW_ERR_INPUT in lockstep.
 * @param[in,out] n     the node, initialised with FSW_NODE_FREE_RUN.
 * @param[in]     t_ms  mission time of the cycle [ms] (the cycle checks it:
 *                      FSW_FAULT_TIME when refused).
 * @return FSW_OK once the cycle ran and the reply was offered to the port (a
 *         cycle error is counted in cycle_errors, not returned); FSW_ERR_INPUT
 *         for a lockstep or uninitialised node; FSW_ERR_NULL when n is NULL. */
fsw_status_t fsw_node_run_cycle(fsw_node_t *n, fsw_time_ms_t t_ms);

/* Frames a free-running node takes from the port at its deadline before it
 * runs the cycle: four cycles' worth of sensor frames (7 per cycle, plus the
 * TICKs it ignores). What is left stays queued for after the cycle, so a
 * babbling node on the bus delays the cycle by at most this many frames. */
/* Frames of one reply: DIPOLE and the six TLM frames (TLM_STATUS .. TLM_GUID2), in that order. */
#define FSW_NODE_REPLY_FRAMES 7u
#define FSW_NODE_FREE_RUN_POLL_MAX 32u

/** @brief Free-running, at the deadline: takes at most max_frames pending frames,
 * then runs the cycle at t_ms (fsw_node_run_cycle). Returns its status.
 * @param[in,out] n           the node, initialised with FSW_NODE_FREE_RUN.
 * @param[in]     t_ms        mission time of the cycle [ms].
 * @param[in]     max_frames  most frames to take first (FSW_NODE_FREE_RUN_POLL_MAX).
 * @return fsw_node_run_cycle's status; FSW_ERR_INPUT (nothing taken) for a
 *         lockstep or uninitialised node; FSW_ERR_NULL when n is NULL. */
fsw_status_t fsw_node_free_run_step(fsw_node_t *n, fsw_time_ms_t t_ms, uint32_t max_frames);

/** @brief Name of the index-th counter, in the order of fsw_node_counters_t.
 * @param[in] index  0 .. FSW_NODE_N_COUNTERS - 1.
 * @return a static string (never freed), or NULL past the last. */
const char *fsw_node_counter_name(uint32_t index);
/** @brief Value of the index-th counter.
 * @param[in] c      the counters, caller-owned; NULL gives 0.
 * @param[in] index  0 .. FSW_NODE_N_COUNTERS - 1.
 * @return the counter, or 0 past the last or for NULL. */
uint32_t fsw_node_counter_value(const fsw_node_counters_t *c, uint32_t index);

#endif /* FSW_NODE_H */
