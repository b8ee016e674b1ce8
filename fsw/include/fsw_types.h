/* magdrag flight library: the one scalar type, status codes and fault flags.
 * Everything in fsw/src and fsw/include builds as C99 with no heap, no stdio
 * and no global mutable state. */
#ifndef FSW_TYPES_H
#define FSW_TYPES_H

#include <stdint.h>
#include <stdbool.h>

/* One scalar type. float by default (the Cortex-M4F FPU is single precision);
 * -DFSW_REAL_DOUBLE selects double for validation against the simulator. */
#ifdef FSW_REAL_DOUBLE
typedef double fsw_real_t;
#define FSW_C(x) (x)
#else
typedef float fsw_real_t;
/* Literal of type fsw_real_t: FSW_C(0.5) is 0.5f in the float build, so no
 * expression is silently promoted to double on the target. */
#define FSW_C(x) (x##f)
#endif

/* Status returned by every *_init and *_step. Negative = the call did not do
 * its job (outputs hold the defined fallback); FSW_OK = nominal. */
typedef enum {
    FSW_OK = 0,
    FSW_ERR_NULL = -1,      /* a required pointer was NULL; nothing written */
    FSW_ERR_CONFIG = -2,    /* configuration out of its valid range */
    FSW_ERR_INPUT = -3,     /* input NaN/inf or out of range; fallback applied */
    FSW_ERR_STALE = -4,     /* input older than its age limit; fallback applied */
    FSW_ERR_NOT_READY = -5, /* not enough history yet (e.g. first sample) */
    FSW_ERR_NUMERIC = -6,   /* numerical failure (singular, divergence) */
    FSW_ERR_RANGE = -7      /* value does not fit the target representation */
} fsw_status_t;

/* Fault flags, one bit each, carried in telemetry (TLM_STATUS.faults, 18 bits).
 * One place for all modules. */
enum {
    FSW_FAULT_MAG_INVALID   = 1u << 0,  /* magnetometer sample NaN/inf/out of range */
    FSW_FAULT_MAG_STALE     = 1u << 1,  /* no valid magnetometer sample within age limit */
    FSW_FAULT_GNSS_INVALID  = 1u << 2,
    FSW_FAULT_GNSS_STALE    = 1u << 3,
    FSW_FAULT_REL_INVALID   = 1u << 4,  /* inter-satellite relative state */
    FSW_FAULT_REL_STALE     = 1u << 5,
    FSW_FAULT_ATT_INVALID   = 1u << 6,  /* attitude source (star tracker or EKF) */
    FSW_FAULT_ATT_STALE     = 1u << 7,
    FSW_FAULT_EKF_DIVERGED  = 1u << 8,
    FSW_FAULT_EKF_OUTLIER   = 1u << 9,  /* innovation gate rejected a sample */
    FSW_FAULT_CTRL_SAT      = 1u << 10, /* dipole command saturated */
    FSW_FAULT_GUID_SAT      = 1u << 11, /* required u beyond u_max */
    FSW_FAULT_CAN_BAD_FRAME = 1u << 12, /* wrong length / undecodable / out of range */
    FSW_FAULT_CAN_COUNTER   = 1u << 13, /* tick counter jump or duplicate */
    FSW_FAULT_CAN_MISSING   = 1u << 14, /* sensor frame missing at tick */
    FSW_FAULT_CONFIG        = 1u << 15,
    FSW_FAULT_TIME          = 1u << 16, /* mission time refused (not advancing, backwards, jump): dead-reckoned */
    FSW_FAULT_ACT_LIMIT     = 1u << 17  /* a dipole command beyond the torquer's hard limit (fsw_hw.h): clamped */
};

typedef struct { fsw_real_t v[3]; } fsw_vec3_t;
/* Row-major: m[r][c]. */
typedef struct { fsw_real_t m[3][3]; } fsw_mat3_t;
/* Scalar last, as the paper's (10): Lambda = (q, q0) = (x, y, z, w). */
typedef struct { fsw_real_t x, y, z, w; } fsw_quat_t;

#endif /* FSW_TYPES_H */
