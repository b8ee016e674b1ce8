/* One flight cycle: the composition of every module that the node runs once
 * per control period (lockstep tick, or wall-clock pacing). This header is the
 * seam between the flight library and everything that drives it: the Linux
 * node (fsw/app), the in-process harness port, and the bare-metal image.
 *
 * Inputs carry a *_new flag: true when a fresh sample arrived this cycle.
 * The cycle tracks the age of every input itself and declares it stale past
 * its limit (fault flag + fallback), so callers never pass ages. */
#ifndef FSW_CYCLE_H
#define FSW_CYCLE_H

#include "fsw_types.h"
#include "fsw_time.h"
#include "fsw_magfilter.h"
#include "fsw_bdot.h"
#include "fsw_pd.h"
#include "fsw_guidance.h"
#include "fsw_dragest.h"
#include "fsw_modes.h"
#include "fsw_orbit.h"
#include "fsw_field.h"
#include "fsw_igrf.h"
#include "fsw_ekf.h"
#include "fsw_density.h"
#include "fsw_param.h"
#include "fsw_target.h"
#include "fsw_slots.h"

/* Node ids 1..254: the 8-bit node field of the CAN identifiers (0 = broadcast, 255 unused;
 * FSW_CAN_NODE_MAX). Ids 1 and 2 are the pair of the C1 guidance; ids above 2 need
 * slot_mode = 1 (fsw_slots.h). */
#define FSW_CYCLE_NODE_MAX 254u

typedef enum {
    FSW_ATT_SOURCE_TRUTH = 0, /* attitude + rate frames (as from a star tracker) */
    FSW_ATT_SOURCE_EKF = 1    /* magnetometer-only EKF */
} fsw_att_source_t;

typedef struct {
    fsw_time_ms_t t_ms;           /* mission time of this cycle (the tick's), integer ms */
    bool mag_new;
    fsw_vec3_t mag_body_T;        /* raw magnetometer reading, body frame */
    bool gnss_new;
    fsw_vec3_t r_eci_m;           /* own position, ECI */
    fsw_vec3_t v_eci_m_s;         /* own velocity, ECI */
    bool rel_new;
    fsw_vec3_t rel_pos_m;         /* satellite 2 minus satellite 1, orbital frame (x along-track, y normal, z radial) */
    fsw_vec3_t rel_vel_m_s;
    bool att_new;                 /* truth source only */
    fsw_quat_t q_body_orb;        /* A(q) = A_body_orb */
    fsw_vec3_t rate_body_orb_rad_s; /* Omega: body rate relative to the orbital frame, body axes */
    bool isl_new;                 /* ISL_SLOT frame (swarm slot guidance, fsw_slots.h) */
    fsw_real_t isl_dx_m;          /* own along-track offset from the formation reference */
    fsw_real_t isl_c1_m;          /* own drift constant relative to the reference */
    fsw_real_t isl_age_s;         /* age of that measurement when sent */
} fsw_cycle_in_t;

typedef struct {
    fsw_vec3_t dipole_Am2;        /* command for the magnetorquers over the next period */
    uint8_t mode;                 /* fsw_mode_t */
    uint32_t faults;              /* FSW_FAULT_* bits raised this cycle */
    fsw_quat_t q_target_orb;      /* target attitude, A_target_orb */
    fsw_quat_t q_est_orb;         /* attitude in use, A_body_orb */
    fsw_vec3_t rate_est_rad_s;    /* Omega in use */
    fsw_vec3_t rate_ref_rad_s;    /* motion reference held this cycle (fsw_cycle_motion_ref) */
    fsw_real_t alpha_req_rad;     /* this satellite's required angle to the airflow */
    fsw_real_t alpha_est_rad;     /* angle to the airflow of the attitude in use */
    fsw_real_t c1_m;              /* drift constant the guidance steers (the mean one when guid_mean_valid) */
    fsw_real_t u_req_m_s2;        /* required differential acceleration (before limit) */
    fsw_real_t c1_raw_m;          /* instantaneous drift constant from the last relative state */
    fsw_real_t guid_gain;         /* learned drag authority k (1 without learning) */
    uint32_t guid_gain_updates;   /* fits of k so far */
    bool guid_mean_valid;         /* c1_m is the orbit average */
    uint8_t ekf_status;           /* fsw_ekf status enum; 0 when not used */
    fsw_real_t ekf_sigma_att_rad; /* 1-sigma attitude uncertainty (max axis); 0 when not used */
} fsw_cycle_out_t;

/* ---- configuration and state ------------------------------------------ */
typedef enum {
    FSW_FIELD_MODEL_DIPOLE = 0,   /* fsw_field.h: IGRF-14 2025 degree 1 */
    FSW_FIELD_MODEL_IGRF = 1      /* fsw_igrf.h: IGRF-14 to a configured degree, with secular variation */
} fsw_field_model_t;

typedef struct {
    uint8_t node_id;              /* 1..FSW_CYCLE_NODE_MAX: 1 or 2 of the pair, any with slot_mode */
    uint8_t att_source;           /* fsw_att_source_t */
    fsw_real_t dt_s;              /* control period, a whole number of ms (period_ms of the state) */
    fsw_real_t m_max_Am2;         /* per-axis dipole limit, <= the hardware's (fsw_hw.h); copied into bdot and pd */
    fsw_real_t earth_rot_angle0_rad; /* theta(0) for the onboard field model (EKF) */
    /* Age limits, in cycles since the last accepted sample. */
    uint32_t mag_age_max_cycles;
    uint32_t att_age_max_cycles;
    uint32_t gnss_age_max_cycles;
    uint32_t rel_age_max_cycles;
    /* Plausibility of the inputs. */
    fsw_real_t att_rate_max_rad_s;   /* |Omega| of an attitude frame */
    fsw_real_t att_qnorm_tol;        /* accepted | |q| - 1 | before normalising */
    fsw_real_t gnss_r_min_m, gnss_r_max_m;
    fsw_real_t gnss_v_min_m_s, gnss_v_max_m_s;
    fsw_real_t rel_pos_max_m, rel_vel_max_m_s;
    fsw_real_t alpha_acq_rad;        /* target alpha of ACQUIRE */
    /* With att_source = EKF: roll rate about the long axis (body z, relative to
     * the orbital frame) held in every mode (B-dot spin reference, law-1 roll
     * reference, mode rates measured from it). Drag depends only on alpha; a
     * magnetometer-only filter needs the motion (docs/fsw-ekf.md, "Closed loop"). */
    fsw_real_t ekf_roll_rate_rad_s;
    /* ... except in FORMATION with a target alpha below this (0: never): law 1 does not hold
     * alpha near 0 with the roll (docs/fsw-pd.md, "Known limits of law 1"), and there the end
     * face is square, so the roll changes no drag (fsw_cycle_roll_ref). */
    fsw_real_t ekf_roll_alpha_min_rad;
    /* A box's faces for the guidance's drag law (0: the paper's law, guid.dS_m2): the end face
     * (across the long axis), the side the flow meets at roll 0 (the one across body y), the other
     * side. fsw_cycle_derive sets guid.area_cos_m2 = end and guid.area_sin_m2 = side, or the
     * roll average 2/pi (side + side2) when the body rolls (the EKF source); all
     * three 0: both areas 0 (fsw_cycle_derive). */
    fsw_real_t guid_area_end_m2, guid_area_side_m2, guid_area_side2_m2;
    /* 1: the EKF's aerodynamic state scales with the area these faces show the flow
     * (fsw_cycle_derive sets ekf.aero_face_m2: side2 across x, side across y, end
     * across z); 0, or no faces: it is the torque itself (docs/fsw-ekf.md). */
    uint8_t ekf_aero_by_area;
    /* Modules, each with its own parameter table (fsw_param.h). Members that
     * follow from the cycle's keys are written by fsw_cycle_derive. */
    fsw_magfilter_config_t mag;
    fsw_bdot_config_t bdot;
    fsw_pd_config_t pd;
    fsw_guid_config_t guid;
    fsw_modes_config_t modes;
    /* Magnetometer-only attitude (att_source = EKF). field.earth_rot_angle0_rad and
     * igrf.earth_rot_angle0_rad are derived from earth_rot_angle0_rad by
     * fsw_cycle_derive. field_model picks the EKF's model field: the inclined
     * dipole (fsw_field.h, the paper's) or IGRF to igrf.degree (fsw_igrf.h,
     * tracked once per igrf.interval_ms); docs/fsw-field.md has the accuracy
     * and cost of each. */
    uint8_t field_model;          /* fsw_field_model_t */
    fsw_field_config_t field;
    fsw_igrf_config_t igrf;
    fsw_ekf_config_t ekf;
    fsw_slots_config_t slots;     /* swarm slot guidance: its own slot_* keys (fsw_slots.h) */
    /* The density proxy the EKF's aerodynamic state follows (att_source = EKF,
     * rho_* keys, fsw_density.h): evaluated on the carried orbit every 10 s,
     * dated by igrf.epoch_day and the mission time. */
    fsw_density_config_t rho;
} fsw_cycle_config_t;

typedef struct {
    fsw_cycle_config_t cfg;
    fsw_magfilter_state_t mag;
    fsw_bdot_state_t bdot;
    fsw_pd_state_t pd;
    fsw_guid_state_t guid;
    fsw_modes_state_t modes;
    uint32_t counter;             /* cycles run */
    uint32_t period_ms;           /* cfg.dt_s in ms: every span the cycle assumes is a multiple */
    bool have_t;
    fsw_time_ms_t t_ms;           /* time of this cycle (validated or dead-reckoned) */
    uint32_t elapsed_ms;          /* since the previous cycle: what timers, ages and propagation use */
    uint32_t ekf_step_max_ms;     /* cfg.ekf.dt_max_s in ms: chunk of the EKF's catch-up over lost ticks */
    fsw_time_ms_t t_bad_ms;       /* last refused input time */
    uint32_t t_mismatch;          /* consecutive consistent refused times (resync after 10) */
    /* Ages in control periods of mission time since the last accepted sample
     * (saturating; "never" = max). */
    uint32_t mag_age, att_age, gnss_age, rel_age;
    /* true when the most recent sample of that input was rejected */
    bool mag_rejected, att_rejected, gnss_rejected, rel_rejected;
    fsw_magfilter_out_t mag_last; /* last accepted magnetometer result */
    fsw_quat_t q_body_orb;        /* attitude in use (propagated between frames) */
    fsw_vec3_t rate_body_orb_rad_s;
    fsw_vec3_t r_eci_m, v_eci_m_s;
    fsw_vec3_t rel_pos_m, rel_vel_m_s;
    /* EKF path: the orbit is carried between GNSS fixes so the field model
     * and the orbital frame exist every cycle. */
    fsw_ekf_state_t ekf;
    fsw_orbit_frame_t orb;
    bool orb_ok;
    fsw_igrf_state_t igrf;        /* field_model = IGRF: the interpolation segment */
    fsw_vec3_t r_prop_m, v_prop_m_s;
    fsw_ekf_out_t ekf_out;        /* estimate of this cycle (telemetry) */
    fsw_slots_state_t slots;
    fsw_dragest_state_t dragest;  /* guid.gain_learn = 2: the authority from the orbit's energy decay */
    fsw_vec3_t rho_axis;          /* cfg.rho: the bulge's axis, and when it and the factor were last made */
    fsw_time_ms_t rho_axis_t_ms, rho_t_ms;
    bool rho_axis_ok, rho_done;
    uint32_t magic;
} fsw_cycle_state_t;

/** @brief Defaults for satellite node_id (1..FSW_CYCLE_NODE_MAX; else FSW_ERR_CONFIG, cfg still
 * filled with node_id 1). Every default is listed in docs/fsw-cycle.md.
 * @param[out] cfg      the config to fill (every module's part, derived members
 *                      included), caller-owned.
 * @param[in]  node_id  the satellite's node id, 1..FSW_CYCLE_NODE_MAX.
 * @return FSW_OK; FSW_ERR_CONFIG (defaults for node 1 written) for node_id out of
 *         range; FSW_ERR_NULL when cfg is NULL. */
fsw_status_t fsw_cycle_config_default(fsw_cycle_config_t *cfg, uint8_t node_id);
/** @brief Set one parameter by name. Unknown key, non-finite value, value outside
 * the key's range, or a non-integer for an integer key -> FSW_ERR_CONFIG
 * and cfg unchanged. Cross-parameter rules (e.g. mag_b_min_T < mag_b_max_T)
 * are checked by fsw_cycle_init, so keys may be set in any order.
 * @param[in,out] cfg    the config; the key's member is written, then fsw_cycle_derive.
 * @param[in]     key    NUL-terminated key name (docs/fsw-cycle.md), caller-owned.
 * @param[in]     value  the value in the key's unit, within its range.
 * @return FSW_OK; FSW_ERR_CONFIG (cfg unchanged) as above; FSW_ERR_NULL when cfg
 *         or key is NULL. */
fsw_status_t fsw_cycle_config_set(fsw_cycle_config_t *cfg, const char *key, fsw_real_t value);
/** @brief Writes the members that follow from the cycle's own keys, the one place
 * they are computed: bdot.m_max_Am2 and pd.m_max_Am2 = m_max_Am2,
 * pd.inertia_kg_m2 = ekf.inertia_kg_m2, pd.dt_s = dt_s, guid.sat_index =
 * node_id, guid.area_cos_m2 / area_sin_m2 from the guid_area_* faces, and
 * field / igrf earth_rot_angle0_rad. config_default, config_set and init
 * call it, so a config read back is always consistent.
 * @param[in,out] cfg  the config; only the derived members are written.
 * @return FSW_OK; FSW_ERR_NULL when cfg is NULL. */
fsw_status_t fsw_cycle_derive(fsw_cycle_config_t *cfg);
/** @brief The motion reference: the body rate relative to the orbital frame that
 * every controller holds instead of rest, (0, 0, ekf_roll_rate_rad_s) with
 * the EKF source, else zero. fsw_cycle_step gives it to B-dot (spin
 * reference), the PD law (rate reference) and the mode manager (rates are
 * measured from it), and reports it in out->rate_ref_rad_s.
 * @param[in] cfg  the config; NULL gives zero.
 * @return the reference rate [rad/s], body axes. */
fsw_vec3_t fsw_cycle_motion_ref(const fsw_cycle_config_t *cfg);
/** @brief The reference the controller of this cycle flies: the motion reference, or rest in
 * FORMATION while the target alpha is below ekf_roll_alpha_min_rad (a NaN alpha keeps the roll).
 * fsw_cycle_step gives it to B-dot and the PD law and reports it in out->rate_ref_rad_s; the
 * mode manager measures rates from the motion reference.
 * @param[in] cfg  the config; NULL leaves *rate_ref as it is.
 * @param[in] mode  the mode of this cycle (fsw_mode_t).
 * @param[in] alpha_t_rad  the target alpha of this cycle.
 * @param[in,out] rate_ref  the motion reference (fsw_cycle_motion_ref) in, the flown one out [rad/s]. */
void fsw_cycle_roll_ref(const fsw_cycle_config_t *cfg, uint8_t mode, fsw_real_t alpha_t_rad, fsw_vec3_t *rate_ref);
/** @brief What fsw_cycle_init validates: every key within its range, the
 * cross-parameter rules and every module's *_config_check (on a derived
 * config).
 * @param[in] cfg  the config to check, derived (fsw_cycle_derive); not modified.
 * @return FSW_OK; FSW_ERR_CONFIG for any rule broken; FSW_ERR_NULL when cfg is NULL. */
fsw_status_t fsw_cycle_config_check(const fsw_cycle_config_t *cfg);
/** @brief Read one parameter by name (FSW_ERR_CONFIG for an unknown key).
 * @param[in]  cfg    the config.
 * @param[in]  key    NUL-terminated key name, caller-owned.
 * @param[out] value  the member as fsw_real_t; caller-owned.
 * @return FSW_OK; FSW_ERR_CONFIG for an unknown key; FSW_ERR_NULL when a pointer is NULL. */
fsw_status_t fsw_cycle_config_get(const fsw_cycle_config_t *cfg, const char *key, fsw_real_t *value);
/** @brief Name of the index-th key, NULL past the last (to list or dump the config).
 * @param[in] index  0-based key index, any value.
 * @return a static string (never freed), or NULL past the last key. */
const char *fsw_cycle_config_key(uint32_t index);
/** @brief The accepted range of a key, inclusive (FSW_ERR_CONFIG for an unknown key).
 * @param[in]  key  NUL-terminated key name, caller-owned.
 * @param[out] lo   lowest accepted value, in the key's unit; caller-owned.
 * @param[out] hi   highest accepted value; caller-owned.
 * @return FSW_OK; FSW_ERR_CONFIG for an unknown key; FSW_ERR_NULL when a pointer is NULL. */
fsw_status_t fsw_cycle_config_range(const char *key, fsw_real_t *lo, fsw_real_t *hi);
/** @brief Why fsw_cycle_config_set would refuse key = value, as a fixed sentence
 * ("unknown key", "outside the key's range", "above the torquer's hard limit
 * ..."), or NULL when it would accept it. For error messages.
 * @param[in] key    NUL-terminated key name; NULL gives "no key".
 * @param[in] value  the candidate value, in the key's unit.
 * @return NULL when accepted, else a static string (never freed). */
const char *fsw_cycle_config_error(const char *key, fsw_real_t value);
/** @brief Validates the whole config (every module's check) and starts in nominal
 * DETUMBLE with no input history. FSW_ERR_CONFIG leaves s unusable (step
 * then commands zero dipole).
 * @param[out] s    the cycle state, caller-owned (every module's state inside).
 * @param[in]  cfg  the config, copied and derived, checked as fsw_cycle_config_check.
 * @return FSW_OK; FSW_ERR_CONFIG (s unusable); FSW_ERR_NULL when s or cfg is NULL
 *         (nothing written). */
fsw_status_t fsw_cycle_init(fsw_cycle_state_t *s, const fsw_cycle_config_t *cfg);
/** @brief One control cycle. Always writes a complete, finite *out (unless a pointer
 * is NULL: FSW_ERR_NULL, nothing written); input problems are reported in
 * out->faults with the fallback applied, and the return is FSW_OK.
 * @param[in,out] s    the cycle state, initialised by fsw_cycle_init.
 * @param[in]     in   this cycle's mission time and sensor inputs (fsw_cycle_in_t),
 *                     any values (each one validated).
 * @param[out]    out  dipole [A m^2] within m_max_Am2, mode, estimate, telemetry, faults.
 * @return FSW_OK (input faults in out->faults); FSW_ERR_CONFIG when s is not
 *         initialised (zero dipole, mode SAFE); FSW_ERR_NULL when a pointer is NULL. */
fsw_status_t fsw_cycle_step(fsw_cycle_state_t *s, const fsw_cycle_in_t *in, fsw_cycle_out_t *out);

#endif /* FSW_CYCLE_H */
