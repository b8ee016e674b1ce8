/* Drag-angle guidance, paper (1)-(5).
 *
 * From the relative state of satellite 2 w.r.t. satellite 1 (satellite 1's
 * orbital frame: x along-track, z radial, rates seen in that rotating frame):
 *   omega = sqrt(mu/|r|^3), V = sqrt(mu/|r|)           circular-orbit rate and airspeed
 *   C1    = xdot/omega + 2 z                           drift constant of (2)
 *   u     = -omega C1 / dT                             (5): C1(dT) = 0 under HCW
 *   u_max = Ca rho V^2 dS / (2 m)                      largest differential acceleration
 *   u     = f/m = -u_max (sin a2 - sin a1)             (1), u = accel. of sat 2 w.r.t. sat 1 along x
 * so the allocation must give sin a2 - sin a1 = -u/u_max; with |u| > u_max it
 * is clipped to +-1: the extreme attitudes alpha = 0 and 90 deg.
 *
 * A box (config area_cos_m2 > 0): the drag area is A(alpha) = A_c cos(alpha)
 * + A_s sin(alpha) (end face A_c, side faces A_s, roll-averaged by the cycle
 * when the body rolls), largest at alpha_pk = atan2(A_s, A_c) < 90 deg, so
 * beyond alpha_pk less alpha means MORE drag: the allocation works on the
 * monotonic range [0, alpha_pk] only, in the normalised level
 * s = (A(alpha) - A_c) / (|A| - A_c) in [0, 1] where |A| = sqrt(A_c^2 + A_s^2),
 * with u_max = Ca rho V^2 (|A| - A_c) / (2 m) and alpha = alpha_pk -
 * acos(A / |A|). The levels take the place of sin a1, sin a2 below (the
 * paper's law is the case A_c = 0, where s = sin alpha).
 *
 * Allocation rules (config alloc):
 *   FSW_GUID_ALLOC_MAX_DRAG (0, default): the satellite that must drag less
 *     leaves 90 deg, the other stays at 90 deg. At u = 0 both fly alpha = 90
 *     deg (long axis radial: gravity-gradient stable, and sin(alpha) is
 *     stationary there, so a pointing error changes the drag only to second
 *     order). Cost: the most total drag (faster orbit decay).
 *   FSW_GUID_ALLOC_MIN_DRAG (1): the satellite that must drag more leaves 0 deg.
 *   FSW_GUID_ALLOC_SYMMETRIC (2): sin a1,2 = 1/2 -+ (-u/u_max)/2.
 *
 * Timing: u and the angles are held for dT and recomputed when the time
 * crosses a multiple of dT (boundaries aligned on t = k dT, dT rounded to the
 * millisecond and k counted in integer mission time, so both nodes
 * switch together even if one restarted), and immediately when the first
 * valid relative state arrives. With no valid relative state at a boundary
 * u = 0 (C1 was driven to ~0 by the interval just flown; holding u longer
 * would overshoot) and the update is pending until one arrives.
 *
 * Mean drift (config mean_drift = 1): under J2 and with the launch's relative
 * eccentricity the instantaneous C1 swings at once and twice the orbital rate
 * by about a metre per km of separation, which is no drift; steering it
 * drives the true (mean-element) drift by as much. The guidance then steers
 * the orbit average of C1 instead: C1~ = C1 - I, with I the C1 change its own
 * commands caused (dC1/dt = u_cmd / omega, integrated each step), is averaged
 * in 60 s buckets over the last orbital period (2 pi / omega), and
 * C1_mean = mean(C1~) + I. I grows only while this satellite flies the
 * allocation (input executing: FORMATION mode). Until a full period of
 * buckets is in (after boot or a long gap), the instantaneous C1 is used.
 *
 * Drift observer (config mean_drift = 2): the window mean lags the present
 * by half a period, and mean(C1~) + I is right only while the realised
 * authority equals the model's. Where it is not (a density x0.3..x3 off the
 * assumed one, an attitude that does not reach the commanded area) the
 * estimate lags the truth by the difference over half a period and the law
 * eases off hours early. A Kalman filter over the 60 s buckets instead
 * estimates the secular C1, the realised authority k (c moves by k dI) and
 * the once- and twice-per-orbit swing (amplitudes as states, so no window
 * is needed to cancel it): C1_mean = c + k (I - I_ref). The allocation then
 * believes u_max = k times the model's (unless gain_learn sets k), and the
 * gain reported is the observer's k. It steers once a full period of buckets
 * is in, as the window mean does; a gap longer than the ring restarts it.
 *
 * Learned authority (config gain_learn = 1, with mean_drift): the density and
 * the drag law on board are assumptions (x0.3..x3 off over the solar cycle),
 * so the realised C1 change is k times the model's I. At each bucket the
 * window means obey mean(C1) = a + k mean(I); a recursive least-squares fit
 * of (a, k) with forgetting (memory gain_memory_orbits periods), k bounded to
 * [gain_min, gain_max], gives k; the allocation then divides by k (u_max
 * believed = k u_max) and C1_mean = mean(C1) + k (I - mean(I)).
 * gain_learn = 2 takes k from the caller instead (input gain_ext: the
 * satellite's own orbital-energy decay against the assumed drag,
 * fsw_dragest.h), used in the same two places; 1 until gain_ext_valid. */
#ifndef FSW_GUIDANCE_H
#define FSW_GUIDANCE_H

#include "fsw_types.h"
#include "fsw_param.h"
#include "fsw_time.h"
#include "fsw_constants.h"

typedef enum {
    FSW_GUID_ALLOC_MAX_DRAG = 0,
    FSW_GUID_ALLOC_MIN_DRAG = 1,
    FSW_GUID_ALLOC_SYMMETRIC = 2
} fsw_guid_alloc_t;

typedef struct {
    uint8_t sat_index;         /* 1 or 2: which alpha of the pair is ours */
    uint8_t alloc;             /* fsw_guid_alloc_t */
    fsw_real_t dT_s;           /* guidance interval of (5) */
    fsw_real_t rho_kg_m3;      /* density assumed by the guidance (Table 1: 1e-11) */
    fsw_real_t Ca;             /* drag coefficient (2) */
    fsw_real_t dS_m2;          /* max - min cross-section (0.02) */
    fsw_real_t mass_kg;        /* (3) */
    fsw_real_t r_nominal_m;    /* |r| used until the first valid GNSS fix */
    uint8_t mean_drift;        /* 1: steer the orbit-averaged C1, 2: the drift observer's (above); 0: the instantaneous one (paper) */
    uint8_t gain_learn;        /* authority k: 0 none (k = 1), 1 fitted here (RLS), 2 input gain_ext (fsw_dragest.h); 1, 2 need mean_drift */
    fsw_real_t gain_min, gain_max;      /* bounds of k (0.2, 5) */
    fsw_real_t gain_memory_orbits;      /* RLS memory in orbital periods (3) */
    fsw_real_t area_cos_m2;    /* box law A_c (0: the paper's law with dS_m2) */
    fsw_real_t area_sin_m2;    /* box law A_s */
} fsw_guid_config_t;

/* Mean-drift buckets: 60 s each, up to 128 (an orbital period up to 2 h 8 min, a LEO to ~2000 km). */
#define FSW_GUID_BUCKET_MS 60000u
#define FSW_GUID_BUCKETS 128
/* Drift observer (mean_drift 2) states: secular C1, authority k, once- and twice-per-orbit swing. */
#define FSW_GUID_KF_N 6

typedef struct {
    fsw_time_ms_t t_ms;        /* mission time */
    bool rel_valid;            /* fresh and checked by the caller */
    fsw_vec3_t rel_pos_m;      /* x along-track, y normal, z radial */
    fsw_vec3_t rel_vel_m_s;
    bool executing;            /* this satellite is flying the allocated alpha (FORMATION) */
    bool r_valid;
    fsw_real_t r_norm_m;       /* own |r| from GNSS */
    bool gain_ext_valid;       /* gain_learn = 2: gain_ext is an estimate */
    fsw_real_t gain_ext;       /* gain_learn = 2: true / assumed authority (clamped to [gain_min, gain_max]) */
} fsw_guid_in_t;

typedef struct {
    fsw_real_t alpha_rad;      /* ours */
    fsw_real_t alpha1_rad, alpha2_rad;
    fsw_real_t sin1, sin2;
    fsw_real_t u_req_m_s2;     /* (5) at the last update, before the limit */
    fsw_real_t u_cmd_m_s2;     /* what the allocation realises: -u_max (sin2 - sin1) */
    fsw_real_t u_max_m_s2;
    fsw_real_t c1_m;           /* the C1 the law steers: the mean one when mean_valid, else c1_raw_m */
    fsw_real_t c1_raw_m;       /* instantaneous C1 of the latest valid relative state */
    bool mean_valid;           /* c1_m is the orbit average (mean_drift on and a full period of buckets) */
    fsw_real_t gain;           /* authority k in use (1 without gain_learn) */
    uint32_t gain_updates;     /* RLS updates so far */
    fsw_real_t omega_rad_s;
    bool saturated;            /* |u_req| > u_max at the last update */
    bool updated;              /* recomputed this step */
    bool active;               /* angles come from a relative state (false: u = 0 default) */
    uint32_t faults;           /* FSW_FAULT_GUID_SAT */
} fsw_guid_out_t;

typedef struct {
    fsw_guid_config_t cfg;
    bool active;
    bool pending;
    bool have_k;
    uint32_t dT_ms;            /* cfg.dT_s in whole milliseconds */
    uint32_t k_last;           /* index of the last boundary handled */
    fsw_real_t r_m;            /* last valid |r| (or nominal) */
    fsw_real_t c1_m;
    fsw_real_t u_req_m_s2;
    fsw_real_t sin1, sin2;
    bool saturated;
    /* mean drift (config mean_drift) */
    fsw_real_t c1_raw_m;
    fsw_real_t i_m;            /* C1 change caused by the commands so far (integral of u_cmd / omega) */
    bool have_t;
    fsw_time_ms_t t_last_ms;
    bool have_bucket;
    fsw_time_ms_t bucket_k;    /* t_ms / FSW_GUID_BUCKET_MS of the bucket being filled */
    fsw_real_t cur_sum;        /* sum of C1 - I over the bucket being filled */
    uint16_t cur_n;
    uint16_t head;             /* next ring slot */
    uint16_t filled;           /* ring slots written, up to FSW_GUID_BUCKETS */
    fsw_real_t ring_sum[FSW_GUID_BUCKETS];
    uint16_t ring_n[FSW_GUID_BUCKETS];
    bool mean_valid;
    fsw_real_t c1t_mean_m;     /* window mean of C1 - I at the last bucket push */
    fsw_real_t win_c1_m, win_i_m;       /* window means of C1 and of I at the last push */
    /* mean_drift 2: the drift observer (fsw_guidance.c, drift_kf_*) */
    bool kf_init;
    fsw_real_t kf_x[FSW_GUID_KF_N];     /* secular C1 at I = kf_i_ref (m), k, a1, b1, a2, b2 (m) */
    fsw_real_t kf_P[FSW_GUID_KF_N][FSW_GUID_KF_N];
    fsw_real_t kf_i_ref;       /* the I the secular C1 state refers to (m) */
    fsw_real_t kf_w;           /* the observer's weight in the steered C1, set at each plan (1 before) */
    fsw_real_t kf_cth, kf_sth;          /* cos and sin of the orbit phase of the last bucket */
    fsw_real_t cur_ref, cur_sq;         /* first C1 of the bucket, sum of squares about it */
    fsw_real_t ring_isum[FSW_GUID_BUCKETS];   /* sum of I per bucket */
    fsw_real_t cur_isum;
    fsw_real_t rls_a, rls_k;   /* fit of mean(C1) = a + k mean(I) */
    fsw_real_t rls_P[2][2];
    uint32_t gain_updates;
    uint32_t magic;
} fsw_guid_state_t;

/** @brief Table 1: rho 1e-11, Ca 2, dS 0.02, m 3; dT 3600 s; max-drag; r = R_E + 340 km (fsw_constants.h).
 * @param[out] cfg        the config to fill, caller-owned.
 * @param[in]  sat_index  which satellite of the pair, 1 or 2 (written as given).
 * @return FSW_OK; FSW_ERR_CONFIG (cfg still filled) when sat_index is not 1 or 2;
 *         FSW_ERR_NULL when cfg is NULL. */
fsw_status_t fsw_guid_config_default(fsw_guid_config_t *cfg, uint8_t sat_index);
/** @brief sat_index 1 or 2, allocation and switches in their sets, every real
 * member finite and within its range (fsw_guidance.c's rules).
 * @param[in] cfg  the config to check.
 * @return FSW_OK; FSW_ERR_CONFIG for a member out of range; FSW_ERR_NULL when cfg is NULL. */
fsw_status_t fsw_guid_config_check(const fsw_guid_config_t *cfg);
/** @brief Initialises the guidance with no relative state yet (inactive).
 * @param[out] s    the state, caller-owned; holds a copy of cfg.
 * @param[in]  cfg  the config, checked with fsw_guid_config_check.
 * @return FSW_OK; FSW_ERR_CONFIG (s marked uninitialised) when cfg fails its
 *         check; FSW_ERR_NULL when s or cfg is NULL (nothing written). */
fsw_status_t fsw_guid_init(fsw_guid_state_t *s, const fsw_guid_config_t *cfg);
/** @brief One guidance step: the relative state in, each satellite's drag angle out.
 * @param[in,out] s    the state, initialised by fsw_guid_init.
 * @param[in]     in   this cycle's relative state, orbit and time.
 * @param[out]    out  the commanded drag angles and what they were derived from.
 * @return FSW_OK; FSW_ERR_CONFIG not initialised; FSW_ERR_NULL. */
fsw_status_t fsw_guid_step(fsw_guid_state_t *s, const fsw_guid_in_t *in, fsw_guid_out_t *out);

/* Pure pieces, each tested on its own. */
/** @brief omega and V of a circular orbit of radius r. FSW_ERR_INPUT if r is not
 * finite or below 6.0e6 m / above 5.0e7 m (outputs then for r_nominal of the default).
 * @param[in]  r_m          orbit radius [m], in [6.0e6, 5.0e7].
 * @param[out] omega_rad_s  mean motion sqrt(mu / r^3) [rad/s]; caller-owned.
 * @param[out] v_m_s        circular speed sqrt(mu / r) [m/s]; caller-owned.
 * @return FSW_OK; FSW_ERR_INPUT (outputs for the nominal radius) for r out of
 *         range; FSW_ERR_NULL when an output is NULL (nothing written). */
fsw_status_t fsw_guid_orbit_rates(fsw_real_t r_m, fsw_real_t *omega_rad_s, fsw_real_t *v_m_s);
/** @brief C1 = xdot/omega + 2 z in curvilinear coordinates about satellite 1's orbit radius r_m: the
 * along-track arc r atan2(x, r + z) and the radius difference |r2| - r (the straight-line form
 * misses the curvature by ~x^2/r). Equals xdot/omega + 2 z to O(separation/r).
 * @param[in] rel_pos_m    satellite 2 relative to 1, orbital axes [m], not NULL (not checked).
 * @param[in] rel_vel_m_s  its velocity, orbital axes [m/s], not NULL (not checked).
 * @param[in] omega_rad_s  mean motion [rad/s], > 0 (not checked).
 * @param[in] r_m          satellite 1's orbit radius [m], > 0 (not checked).
 * @return C1 [m] (not finite when an input is not). */
fsw_real_t fsw_guid_c1(const fsw_vec3_t *rel_pos_m, const fsw_vec3_t *rel_vel_m_s, fsw_real_t omega_rad_s,
                       fsw_real_t r_m);
/** @brief Ca rho V^2 dS / (2 m).
 * @param[in] cfg    the guidance config (checked), not NULL (not checked); with
 *                   box areas (area_cos_m2 > 0) dS is the box's A_max - A(0).
 * @param[in] v_m_s  airflow speed [m/s].
 * @return the drag authority u_max [m/s^2]. */
fsw_real_t fsw_guid_u_max(const fsw_guid_config_t *cfg, fsw_real_t v_m_s);
/** @brief sin a1, sin a2 in [0, 1] with -u_max (sin2 - sin1) = clip(u). Returns true if
 * |u| > u_max (saturated). u NaN or u_max not > 0: the u = 0 allocation and true.
 * @param[in]  u_m_s2      wanted relative acceleration [m/s^2].
 * @param[in]  u_max_m_s2  the authority [m/s^2], > 0 and finite.
 * @param[in]  alloc       the allocation rule, an FSW_GUID_ALLOC_* value.
 * @param[out] sin1        sin alpha of satellite 1, in [0, 1]; caller-owned.
 * @param[out] sin2        sin alpha of satellite 2, in [0, 1]; caller-owned.
 * @return true when saturated or the inputs were unusable (also when an output is
 *         NULL, with nothing written), false otherwise. */
bool fsw_guid_allocate(fsw_real_t u_m_s2, fsw_real_t u_max_m_s2, uint8_t alloc,
                       fsw_real_t *sin1, fsw_real_t *sin2);
/** @brief alpha of a normalised drag level in [0, 1] (clamped): asin for the paper's law, the inverse
 * of the box's A(alpha) on [0, alpha_pk] otherwise (above).
 * @param[in] cfg    the guidance config; NULL or no box areas means the paper's law.
 * @param[in] level  drag level, valid in [0, 1] (clamped).
 * @return alpha [rad], in [0, pi/2] (the paper's law) or [0, alpha_pk] (the box). */
fsw_real_t fsw_guid_alpha_of_level(const fsw_guid_config_t *cfg, fsw_real_t level);

/* The guidance's keys (guid_*; sat_index and the box areas are derived by the cycle). */
extern const fsw_param_table_t fsw_guid_params;

#endif /* FSW_GUIDANCE_H */
