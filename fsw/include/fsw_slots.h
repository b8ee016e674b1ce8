/* Slot guidance of a swarm (issue 16): each satellite steers its own
 * along-track offset from the formation reference (the mean of the swarm)
 * to a target slot with zero drift, by differential drag.
 *
 * Input: the ISL_SLOT frame of the inter-satellite link (fsw/can/magdrag.dbc):
 *   dx_m   own along-track arc minus the reference's, at the measurement;
 *   c1_m   own drift constant minus the reference's (C1 = (a - a_ref) / 2,
 *          the HCW C1 = xdot/omega + 2 z of the pair), at the measurement;
 *   age_s  how old the measurement was when the frame left the link.
 * Linear model (HCW, along-track mean motion): with e = dx - target_m,
 *   de/dt  = v = -3 omega c1          (secular drift: -6 pi c1 per orbit)
 *   dc1/dt = u / omega                (u: own along-track acceleration minus the reference's)
 * so e'' = -3 u: a double integrator with |e''| <= A = 3 auth_frac u_half,
 * u_half = (level_max - level_min) u_max / 2 (own drag authority about a
 * reference held at the mid level, the neutral; u_max = Ca rho V^2 dS / (2 m)
 * of fsw_guidance.h; the level range keeps alpha where the attitude law holds
 * it: near alpha = 0 the long axis along the flow is gravity-gradient unstable).
 * Law (bang-bang with a switching rule): s = e + v |v| / (2 A) + tau_d v,
 * e'' = -A clamp(s / lin_m, -1, 1); the linear band lin_m and the damping
 * term tau_d = 2 sqrt(lin_m / A) make the small-signal loop critically
 * damped instead of chattering on the switching curve. u = -e''/3 and the
 * drag level is neutral - u / u_max (clamped to [level_min, level_max]); alpha
 * follows from the guidance's drag law (fsw_guid_alpha_of_level).
 * Maintenance: the hold is entered inside |e| < db_enter_m and |c1| < db_c1_m.
 * hold_law 0 (dead band, hysteresis): the neutral level (one constant attitude,
 *   no attitude activity) until |e| > db_exit_m or |c1| > 2 db_c1_m; the
 *   reference's motion then makes a limit cycle whose drift reaches the switching
 *   law's linear band (tens of metres per orbit at 70 m).
 * hold_law 1 (regulator, the default): a continuous cascade that keeps the drift
 *   small instead of re-engaging the phasing law: the wanted drift constant
 *   c1_ref = clamp(e_mean / (3 omega tau_e), +-c1_lim), c1_lim = hold_drift_max_m
 *   / (6 pi) (the largest drift per orbit the hold asks for), and the wanted
 *   rate c1' = (c1_ref - c1) / tau_c - d, with d the estimated rate of c1 that is
 *   not the own command (the reference's motion: the others' commands and
 *   attitude drops; an error of k). Linear closed loop e'' + e'/tau_c +
 *   e / (tau_e tau_c) = 0: critically damped at tau_e = 4 tau_c. Without an
 *   orbit mean (a full period of buckets) c1_ref = 0 (damping only). d: a
 *   disturbance observer at every accepted frame while executing, d += r / tau_d,
 *   r = the measured c1 minus the propagated one (the propagation includes k u
 *   and d); |d| <= u_max / omega; reset to 0 at each hold entry. The command is
 *   the wanted rate over the k learned while phasing (k is not learned in the
 *   hold: d carries what is left of the mismatch), clamped to the level range
 *   like the phasing law's; the hold is left only beyond db_exit_m (the phasing
 *   law again). A step d0 of the disturbance leaves a c1 error
 *   that peaks below d0 tau_d and decays (test_hold_regulator).
 * Learned authority (slot_k_window_s > 0): what the commands realise
 * relative to the reference is less than planned (the attitude law leaves
 * FORMATION at times and then flies alpha = 90 deg; the reference's own drag
 * moves with every satellite's command), so over each window the measured
 * change of c1 is compared with the commanded one (integral of u / omega):
 * k = dc1_measured / dc1_commanded, bounded to [k_min, 1.5], low-passed
 * (gain 0.5), when the commanded change is at least 1 m (no update in the
 * hold); the switching rule then plans with k A (a smaller k brakes
 * earlier) and the command is the wanted acceleration over k (so a bang
 * flies auth_frac of the way from the neutral to the extreme level, whatever
 * k: 0.95 for levels 0.5 .. 1 and auth_frac 0.8).
 * Mean along-track error: the instantaneous dx swings once per orbit with
 * the relative eccentricity (hundreds of metres once the commands have
 * pumped it), which is no slot error; chasing it makes the bangs follow the
 * orbit. The law steers the orbit average instead: q = e - D, with D the
 * drift integrated on board (D' = -3 omega c1), is averaged in 60 s buckets
 * over the last orbital period (2 pi / omega) and e_mean = mean(q) + D; until
 * a full period of buckets is in (after boot or a gap) the instantaneous e.
 * Between frames the state is propagated on board (e += v dt, c1 += u dt /
 * omega of its own command while executing). Fallback: a frame with a
 * non-finite or out-of-range value is refused (FSW_FAULT_REL_INVALID); with
 * no accepted measurement younger than isl_age_max_s the satellite flies
 * the neutral level (the swarm's: it moves the reference least) and raises
 * FSW_FAULT_REL_STALE. */
#ifndef FSW_SLOTS_H
#define FSW_SLOTS_H

#include "fsw_types.h"
#include "fsw_time.h"
#include "fsw_param.h"

/* Mean-error buckets: 60 s each, up to 128 (an orbital period up to 2 h 8 min). */
#define FSW_SLOTS_BUCKET_MS 60000u
#define FSW_SLOTS_BUCKETS 128u

typedef struct {
    uint8_t enabled;            /* slot_mode: 0 the pair's C1 guidance (default), 1 slot guidance */
    fsw_real_t target_m;        /* slot_target_m: the slot's along-track offset from the reference */
    fsw_real_t auth_frac;       /* slot_auth_frac: share of u_half the profile plans with (0.8) */
    fsw_real_t lin_m;           /* slot_lin_m: linear band of the switching function (100 m) */
    fsw_real_t db_enter_m;      /* slot_db_enter_m: hold entered inside this error (50 m) */
    fsw_real_t db_exit_m;       /* slot_db_exit_m: hold left beyond this error (90 m) */
    fsw_real_t db_c1_m;         /* slot_db_c1_m: hold entered below this |c1| (0.5 m: 9.4 m per orbit) */
    fsw_real_t isl_age_max_s;   /* slot_isl_age_max_s: oldest usable measurement (600 s) */
    fsw_real_t dx_max_m;        /* slot_dx_max_m: |dx| accepted (2e5 m) */
    fsw_real_t c1_max_m;        /* slot_c1_max_m: |c1| accepted (1e4 m) */
    fsw_real_t level_min;       /* slot_level_min: lowest drag level flown (0) */
    fsw_real_t level_max;       /* slot_level_max: highest (1); neutral = the middle */
    fsw_real_t k_window_s;      /* slot_k_window_s: window of the learned authority (5400 s; 0 = off) */
    fsw_real_t k_min;           /* slot_k_min: lowest learned authority (0.2) */
    uint8_t hold_law;           /* slot_hold_law: 0 dead band, 1 regulator (1) */
    fsw_real_t hold_tau_c_s;    /* slot_hold_tau_c_s: c1 loop time constant (1800 s) */
    fsw_real_t hold_tau_e_s;    /* slot_hold_tau_e_s: position loop (7200 s = 4 tau_c: critically damped) */
    fsw_real_t hold_drift_max_m;/* slot_hold_drift_max_m: largest drift per orbit the hold asks for (4 m) */
    fsw_real_t hold_tau_d_s;    /* slot_hold_tau_d_s: disturbance observer time constant (3600 s; 0 = off) */
} fsw_slots_config_t;

typedef struct {
    fsw_time_ms_t t_ms;         /* mission time of this cycle */
    bool isl_new;               /* an ISL_SLOT frame arrived this cycle */
    fsw_real_t dx_m, c1_m, age_s;
    fsw_real_t omega_rad_s;     /* own mean motion (fsw_guid_orbit_rates) */
    fsw_real_t u_max_m_s2;      /* own drag authority, max - min along-track acceleration */
    bool executing;             /* flying the commanded alpha (FORMATION) */
} fsw_slots_in_t;

typedef struct {
    fsw_real_t level;           /* drag level in [0, 1] */
    fsw_real_t u_cmd_m_s2;      /* own along-track acceleration relative to the reference */
    fsw_real_t err_m;           /* e the law steers (the orbit mean when mean_valid), 0 while not valid */
    fsw_real_t err_raw_m;       /* instantaneous e now (predicted) */
    bool mean_valid;            /* err_m is the orbit mean */
    fsw_real_t c1_m;            /* c1 now (predicted) */
    bool valid;                 /* a usable measurement (not stale) */
    bool hold;                  /* in the hold (dead band or regulator) */
    fsw_real_t k;               /* learned authority (1 until learned or when off) */
    fsw_real_t dist_m_s;        /* the hold regulator's estimated disturbance rate of c1 (0 outside it) */
    uint32_t faults;            /* FSW_FAULT_REL_INVALID / FSW_FAULT_REL_STALE */
} fsw_slots_out_t;

typedef struct {
    fsw_slots_config_t cfg;
    bool have;                  /* a measurement accepted since init */
    fsw_time_ms_t t_meas_ms;    /* mission time of that measurement */
    fsw_time_ms_t t_last_ms;    /* time the state below refers to */
    fsw_real_t e_m, c1_m;       /* propagated state */
    fsw_real_t u_last_m_s2;     /* command of the last cycle */
    bool hold;
    fsw_real_t k;               /* learned authority */
    fsw_real_t d_m_s;           /* hold regulator: estimated rate of c1 not from the own command */
    bool d_have;                /* a frame accepted in the hold since its entry (the observer's base) */
    bool win_have;              /* a window is open */
    fsw_time_ms_t win_t0_ms;    /* its first measurement's time */
    fsw_real_t win_c1_0_m;      /* and c1 */
    fsw_real_t win_i_m;         /* commanded c1 change since (integral of u / omega) */
    /* orbit mean of e (above) */
    fsw_real_t drift_int_m;     /* D: integral of -3 omega c1 dt since init */
    bool have_bucket;
    fsw_time_ms_t bucket_k;     /* t_ms / FSW_SLOTS_BUCKET_MS of the bucket being filled */
    fsw_real_t cur_sum;         /* sum of e - D over it */
    uint16_t cur_n;
    uint16_t head, filled;
    fsw_real_t ring_sum[FSW_SLOTS_BUCKETS];
    uint16_t ring_n[FSW_SLOTS_BUCKETS];
    uint32_t magic;
} fsw_slots_state_t;

/** @brief Fills the defaults (in the comments of fsw_slots_config_t; slot guidance off).
 * @param[out] cfg  the config to fill, caller-owned.
 * @return FSW_OK; FSW_ERR_NULL when cfg is NULL. */
fsw_status_t fsw_slots_config_default(fsw_slots_config_t *cfg);
/** @brief Every key within its range of fsw_slots_params, db_exit_m >= db_enter_m,
 * |target_m| <= dx_max_m, level_max - level_min >= 0.05, and for hold_law 1
 * hold_tau_e_s >= hold_tau_c_s (slower outer loop).
 * @param[in] cfg  the config to check.
 * @return FSW_OK; FSW_ERR_CONFIG for a rule above; FSW_ERR_NULL when cfg is NULL. */
fsw_status_t fsw_slots_config_check(const fsw_slots_config_t *cfg);
/* Its parameter table: the slot_* keys (fsw_param.h), joined by the cycle's registry. */
extern const fsw_param_table_t fsw_slots_params;
/** @brief Initialises the slot guidance with no measurement, k = 1 and empty mean buckets.
 * @param[out] s    the state, caller-owned; holds a copy of cfg.
 * @param[in]  cfg  the config, checked with fsw_slots_config_check.
 * @return FSW_OK; FSW_ERR_CONFIG (s marked uninitialised) when cfg fails its
 *         check; FSW_ERR_NULL when s or cfg is NULL (nothing written). */
fsw_status_t fsw_slots_init(fsw_slots_state_t *s, const fsw_slots_config_t *cfg);
/** @brief One guidance step at in->t_ms: propagates the state, takes a new ISL_SLOT
 * measurement, and commands the drag level (file comment).
 * @param[in,out] s    the state, initialised by fsw_slots_init.
 * @param[in]     in   this cycle's time [ms], ISL values [m, m, s], mean motion
 *                     [rad/s], drag authority [m/s^2], executing flag.
 * @param[out]    out  drag level in [level_min, level_max], command, errors, faults.
 * @return FSW_OK, also for a refused frame (FSW_FAULT_REL_INVALID) and for a stale
 *         or missing measurement (neutral level, FSW_FAULT_REL_STALE);
 *         FSW_ERR_CONFIG when not initialised (level 0.5, not valid);
 *         FSW_ERR_NULL when a pointer is NULL (nothing written). */
fsw_status_t fsw_slots_step(fsw_slots_state_t *s, const fsw_slots_in_t *in, fsw_slots_out_t *out);
/** @brief The law alone (tested against the closed-form bang-bang): e'' for (e, v) and A.
 * @param[in] e_m         along-track error [m], finite.
 * @param[in] v_m_s       its rate [m/s], finite.
 * @param[in] a_max_m_s2  the authority A [m/s^2], > 0.
 * @param[in] lin_m       linear band of the switching function [m], > 0.
 * @return e'' [m/s^2] in [-A, A]; 0 when an argument is outside its range. */
fsw_real_t fsw_slots_accel(fsw_real_t e_m, fsw_real_t v_m_s, fsw_real_t a_max_m_s2, fsw_real_t lin_m);

#endif /* FSW_SLOTS_H */
