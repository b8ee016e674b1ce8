/* Magnetometer-only attitude determination: a multiplicative extended Kalman
 * filter (docs/fsw-ekf.md has the design, constants and the cycle recipe).
 *
 * Reference state (full):  q = q_body_orb (A(q) = A_body_orb), omega = absolute
 * body rate (body axes, rad/s), b = magnetometer bias (T), tau = slowly varying
 * disturbance torque (body axes, N m: aerodynamic / solar pressure / residual
 * dipole, the paper's "constant 1e-7 .. 5e-7 N m" cases).
 * Error state (15): dtheta (3, body axes, q_true = dq(dtheta) (x) q, so
 * A_true = (I - [dtheta x]) A), d omega (3), d b (3), d p (3), d p2 (3): two
 * disturbance states, each a structure of the body torque (fsw_ekf_dist_t).
 * Dynamics: Euler (7) with gravity gradient (13), the known control torque
 * m x B (duty-cycled) and tau; kinematics (10) with Omega = omega - A (0, w0, 0) (6).
 * Measurement (15): b_meas = A(q) b_orb_model + b + noise.
 *
 * Each cycle: fsw_ekf_update (torquers off) -> controller -> fsw_ekf_predict
 * over the period with the dipole just commanded. No heap, no recursion, no
 * global state; the state struct is caller-owned (1252 bytes in float, 2472 in double). */
#ifndef FSW_EKF_H
#define FSW_EKF_H

#include "fsw_types.h"
#include "fsw_param.h"
#include "fsw_orbit.h"

#define FSW_EKF_N 15
enum { FSW_EKF_IX_ATT = 0, FSW_EKF_IX_RATE = 3, FSW_EKF_IX_BIAS = 6, FSW_EKF_IX_TORQUE = 9, FSW_EKF_IX_DIST2 = 12 };

/* Telemetry status (fsw_cycle_out_t.ekf_status carries this value). */
typedef enum {
    FSW_EKF_OFF = 0,          /* not initialised (fsw_ekf_init not called or failed) */
    FSW_EKF_INITIALISING = 1, /* waiting for a first fix, or trying an attitude hypothesis */
    FSW_EKF_CONVERGING = 2,   /* hypothesis survived its trial, covariance still large */
    FSW_EKF_CONVERGED = 3,    /* attitude sigma below threshold and innovations consistent */
    FSW_EKF_DIVERGED = 4      /* reset this cycle (FSW_FAULT_EKF_DIVERGED); re-initialises on the next fix */
} fsw_ekf_status_t;

/* What the 3-vector disturbance state p means (docs/fsw-ekf.md, "Disturbance models"). Each is a
 * structure of the torque the body feels, so that a torque turning in body axes with the field or
 * with the roll is one constant to estimate instead of a signal to track. */
typedef enum {
    FSW_EKF_DIST_CONST = 0,  /* tau = p (N m): constant in body axes */
    FSW_EKF_DIST_DIPOLE = 1, /* tau = p x B_body (p: residual dipole, A m^2), B as for the control torque */
    FSW_EKF_DIST_AERO = 2,   /* tau = x_flow x p (p = F_drag r_cp, N m; x_flow = A e1, the orbital
                                along-track axis in body axes: the air comes from there) */
    FSW_EKF_DIST_NONE = 3    /* no disturbance (second slot only): the state stays 0 */
} fsw_ekf_dist_t;
#define FSW_EKF_DIST_COUNT 4

typedef struct {
    /* Plant model */
    fsw_vec3_t inertia_kg_m2;       /* principal moments J = diag(...) */
    fsw_real_t ctrl_duty;           /* fraction of the period the torquers are on, (0, 1] */
    /* Measurement */
    fsw_real_t mag_sigma_T;         /* per-axis white noise + model error, 1 sigma */
    fsw_real_t mag_min_T;           /* plausible |B| range for the measured and the model field */
    fsw_real_t mag_max_T;
    /* Process noise (power spectral densities) */
    fsw_real_t q_att_rad2_s;        /* attitude random walk (integration / kinematic model error) */
    fsw_real_t q_torque_Nm2_s;      /* white disturbance torque -> rate random walk */
    fsw_real_t q_bias_T2_s;         /* magnetometer bias random walk (15) */
    fsw_real_t q_tau_Nm2_s;         /* random walk of the disturbance state (N^2 m^2/s, or A^2 m^4/s for
                                       FSW_EKF_DIST_DIPOLE) */
    /* Initialisation */
    uint8_t n_hyp;                  /* hypotheses for the rotation about the first measured field, 1..8 */
    fsw_real_t sigma0_att_perp_rad; /* initial 1 sigma across the measured field direction */
    fsw_real_t sigma0_att_about_rad;/* initial 1 sigma about it (~ hypothesis spacing / 2) */
    fsw_real_t sigma0_rate_rad_s;
    fsw_real_t sigma0_bias_T;
    fsw_real_t sigma0_tau_Nm;       /* initial 1 sigma of the disturbance state (N m, or A m^2) */
    uint8_t dist_model;             /* fsw_ekf_dist_t (not NONE): what the disturbance state is */
    uint8_t dist2_model;            /* fsw_ekf_dist_t: the second disturbance state, NONE by default */
    fsw_real_t sigma0_dist2;        /* its initial 1 sigma (N m, or A m^2 for the dipole model) */
    fsw_real_t q_dist2;             /* its random walk (N^2 m^2/s, or A^2 m^4/s) */
    /* Gating and health */
    fsw_real_t gate_nis;            /* chi-square(3) gate on the NIS */
    fsw_real_t nis_window;          /* updates in the NIS moving average (time constant) */
    uint16_t trial_updates;         /* length of a hypothesis trial */
    fsw_real_t trial_nis_max;       /* average NIS that fails a trial */
    fsw_real_t conv_sigma_rad;      /* max 1-sigma attitude for CONVERGED */
    fsw_real_t conv_nis_max;        /* average NIS for CONVERGED */
    uint16_t conv_updates;          /* consecutive good updates for CONVERGED */
    fsw_real_t div_nis;             /* average NIS that declares divergence (after the trial) */
    fsw_real_t div_sigma_rad;       /* 1-sigma attitude that declares divergence (after the trial) */
    uint16_t max_rejects;           /* consecutive gated samples that declare divergence */
    fsw_vec3_t aero_cp_m;           /* centre of pressure minus centre of mass, body axes (m), as measured
                                       on the ground; zero: unknown, the drag-sign test is off */
    fsw_vec3_t aero_face_m2;        /* a box's face area across each body axis (m^2): an AERO state's torque
                                       then scales with the area the flow sees, A_x |f_x| + A_y |f_y| + A_z |f_z|
                                       (f = x_flow); zeros: the state is the torque itself (a random walk) */
    uint16_t aero_sign_updates;     /* consecutive updates whose aerodynamic state points against aero_cp_m
                                       by more than 3 sigma that declare divergence; 0: the test is off */
    fsw_real_t underweight;         /* Lear underweighting factor while sigma_att > underweight_sigma_rad */
    fsw_real_t underweight_sigma_rad;
    fsw_real_t use_sigma_rad;       /* usable only while sigma_att_max is below this (weak observability) */
    /* Input / state limits */
    fsw_real_t dt_max_s;            /* longest accepted prediction step */
    fsw_real_t rate_max_rad_s;      /* |omega| beyond this = divergence */
    fsw_real_t bias_max_T;          /* |b| beyond this = divergence */
    fsw_real_t tau_max_Nm;          /* |tau| beyond this = divergence */
    fsw_real_t dipole_max_Am2;      /* per-axis plausibility of the commanded dipole */
} fsw_ekf_config_t;

typedef struct {
    fsw_ekf_config_t cfg;
    /* Reference state */
    fsw_quat_t q_body_orb;
    fsw_vec3_t omega_rad_s;         /* absolute rate, body axes */
    /* Bias and torque are kept in uT and uN m, and P in those units, so that
     * every covariance entry stays within a few decades of 1 in float. */
    fsw_vec3_t bias_uT;
    fsw_vec3_t tau_uNm;             /* disturbance state p, in uN m (or mA m^2 for FSW_EKF_DIST_DIPOLE) */
    fsw_vec3_t dist2;               /* second disturbance state, same units by its model */
    fsw_real_t P[FSW_EKF_N][FSW_EKF_N];
    /* Inputs carried from update to predict */
    fsw_vec3_t b_ctrl_orb_uT;       /* field for m x B, orbital axes (rotated to body during predict) */
    fsw_real_t b_ctrl_age_s;
    bool b_ctrl_valid;
    fsw_real_t omega0_rad_s;        /* last valid orbital rate */
    fsw_real_t n2_rad2_s2;          /* last valid mu / r^3 */
    bool orbit_valid;
    /* Health */
    uint8_t status;                 /* fsw_ekf_status_t */
    bool seeded;                    /* false: next valid sample seeds the state */
    uint8_t hyp;                    /* hypothesis in use */
    fsw_real_t nis_last;
    fsw_real_t nis_avg;
    fsw_real_t sigma_att_max_rad;   /* sqrt(max eigenvalue of P_att), refreshed by update and predict */
    uint16_t phase_updates;         /* updates since the last seed */
    uint16_t good_updates;          /* consecutive updates meeting the CONVERGED test */
    uint16_t consecutive_rejects;
    uint16_t aero_wrong_updates;    /* consecutive updates failing the drag-sign test */
    bool aero_restarted;            /* the drag-sign test restarted the aerodynamic state since the
                                       seed: its next failure resets the filter */
    fsw_real_t aero_ref_m2;         /* the projected area, times the density factor, an AERO state's value
                                       refers to (0: not yet set) */
    fsw_real_t aero_rho_rel;        /* the density factor (fsw_ekf_set_density), 1 until one is given */
    fsw_vec3_t prior_p1;            /* the next seed's disturbance states (internal units): what a */
    fsw_vec3_t prior_p2;            /* divergence reset kept of the structured ones, else 0 */
    bool converged_once;            /* CONVERGED reached since the last seed */
    /* Counters (wrap at 2^32) */
    uint32_t n_updates;             /* accepted measurements */
    uint32_t n_outliers;            /* gated by the chi-square test */
    uint32_t n_input_rejects;       /* NaN / inf / out of range inputs */
    uint32_t n_resets;              /* divergence resets */
    uint32_t n_hyp_switches;        /* failed hypothesis trials */
    uint32_t n_sign_resets;         /* of n_resets: by the drag-sign test */
    uint32_t n_aero_restarts;       /* aerodynamic state restarts by the drag-sign test (no reset) */
} fsw_ekf_state_t;

typedef struct {
    fsw_quat_t q_body_orb;          /* A(q) = A_body_orb */
    fsw_vec3_t rate_body_orb_rad_s; /* Omega = omega - A (0, w0, 0), body axes */
    fsw_vec3_t omega_rad_s;         /* absolute body rate */
    fsw_vec3_t bias_T;
    fsw_vec3_t tau_Nm;              /* the disturbance state p in SI (N m, or A m^2 for the dipole model) */
    fsw_vec3_t dist2;               /* the second one, in SI */
    fsw_vec3_t sigma_att_rad;       /* per-axis 1 sigma of dtheta (body axes) */
    fsw_vec3_t sigma_rate_rad_s;
    fsw_real_t sigma_att_max_rad;   /* sqrt of the largest eigenvalue of P_att: telemetry ekf_sigma_att_rad */
    uint8_t status;                 /* fsw_ekf_status_t: telemetry ekf_status */
    bool usable;                    /* CONVERGED at least once since the last (re)seed: the estimate may
                                       drive the controller (a later CONVERGING only means a phase of weak
                                       observability, with sigma_att_max_rad saying how weak) */
    fsw_real_t nis_avg;
} fsw_ekf_out_t;

/** @brief Defaults for the paper's 3U CubeSat (Table 1) at 1 s period.
 * @param[out] cfg  the config to fill, caller-owned.
 * @return FSW_OK; FSW_ERR_NULL when cfg is NULL. */
fsw_status_t fsw_ekf_config_default(fsw_ekf_config_t *cfg);
/** @brief FSW_ERR_CONFIG if any member is non-finite or outside its range.
 * @param[in] cfg  the config to check.
 * @return FSW_OK; FSW_ERR_CONFIG for a member out of range; FSW_ERR_NULL when cfg is NULL. */
fsw_status_t fsw_ekf_config_check(const fsw_ekf_config_t *cfg);

/** @brief Copies cfg, status INITIALISING, unseeded (the next valid update seeds the
 * attitude from the measured field). Bad config -> FSW_ERR_CONFIG, status OFF.
 * @param[out] s    the filter state, caller-owned.
 * @param[in]  cfg  the config, checked with fsw_ekf_config_check.
 * @return FSW_OK; FSW_ERR_CONFIG (status OFF: every later call returns
 *         FSW_ERR_NOT_READY); FSW_ERR_NULL when s or cfg is NULL (nothing written). */
fsw_status_t fsw_ekf_init(fsw_ekf_state_t *s, const fsw_ekf_config_t *cfg);

/** @brief The air density along the orbit relative to a reference of the caller's
 * (fsw_density_factor): with the box's faces the aerodynamic state is carried
 * over to area x factor each predict, as to the area alone without it
 * (docs/fsw-ekf.md, "The density along the orbit"). Kept across reseeds.
 * @param[in,out] s      the filter state, initialised.
 * @param[in]     rho_rel  the factor, finite, in [1e-4, 1e4].
 * @return FSW_OK; FSW_ERR_INPUT (factor kept) out of range; FSW_ERR_NOT_READY when
 *         the status is OFF; FSW_ERR_NULL. */
fsw_status_t fsw_ekf_set_density(fsw_ekf_state_t *s, fsw_real_t rho_rel);

/** @brief Warm start from a known estimate (e.g. a stored estimate after a reboot,
 * or a star-tracker attitude): q_body_orb, absolute body rate omega_rad_s,
 * isotropic 1-sigma attitude and rate; bias and torque restart at 0 with
 * their sigma0. Status INITIALISING: the estimate still has to pass the
 * trial and the convergence test. Bad values -> FSW_ERR_INPUT, state kept.
 * @param[in,out] s                 the filter state, initialised.
 * @param[in]     q_body_orb        attitude, finite with norm in [0.9, 1.1] (normalised here).
 * @param[in]     omega_rad_s       absolute body rate [rad/s], finite, |.| <= rate_max_rad_s.
 * @param[in]     sigma_att_rad     1-sigma attitude [rad], in [1e-5, 2].
 * @param[in]     sigma_rate_rad_s  1-sigma rate [rad/s], in [1e-7, 0.5].
 * @return FSW_OK; FSW_ERR_INPUT (state kept) for a value out of range;
 *         FSW_ERR_NOT_READY when the status is OFF; FSW_ERR_NULL when a pointer is NULL. */
fsw_status_t fsw_ekf_seed(fsw_ekf_state_t *s, const fsw_quat_t *q_body_orb, const fsw_vec3_t *omega_rad_s,
                          fsw_real_t sigma_att_rad, fsw_real_t sigma_rate_rad_s);

/** @brief Measurement update with the magnetometer sample taken with the torquers off
 * (raw, calibrated but not low-passed: a lag would be read as attitude) and
 * the model field at the same instant in the orbital frame (fsw_field_orb).
 * @param[in,out] s              the filter state, initialised.
 * @param[in]     b_meas_body_T  measured field [T], body axes; NULL, non-finite or
 *                               |B| out of the config's range is rejected.
 * @param[in]     b_model_orb_T  model field [T], orbital axes; same checks.
 * @param[in,out] faults         may be NULL; gets FSW_FAULT_MAG_INVALID (sample NaN/inf/|B|
 *                               out of range), FSW_FAULT_EKF_OUTLIER (gated),
 *                               FSW_FAULT_EKF_DIVERGED (reset) OR-ed in.
 * @return FSW_OK (accepted or gated: the NIS test is normal operation),
 *         FSW_ERR_INPUT (rejected: state untouched), FSW_ERR_NOT_READY (status OFF),
 *         FSW_ERR_NUMERIC (divergence reset), FSW_ERR_NULL (s NULL). */
fsw_status_t fsw_ekf_update(fsw_ekf_state_t *s, const fsw_vec3_t *b_meas_body_T, const fsw_vec3_t *b_model_orb_T,
                            uint32_t *faults);

/** @brief Propagates over dt_s (1e-6 <= dt_s <= dt_max_s, sub-steps of <= 1 s) with
 * the dipole commanded for this period and the orbit frame of this cycle.
 * Before the first seed it only stores the orbit rates. A non-finite or
 * out-of-envelope state, or (after the trial) an attitude covariance trace
 * above 3 div_sigma^2, resets the filter.
 * @param[in,out] s           the filter state, initialised.
 * @param[in]     dipole_Am2  the saturated command the torquers get [A m^2]; NaN
 *                            components count as 0, beyond dipole_max_Am2 is clipped;
 *                            NULL: no control torque.
 * @param[in]     orbit       the orbit frame of this cycle; NULL or invalid: the last
 *                            valid w0, n^2 (FSW_ERR_INPUT but propagated).
 * @param[in]     dt_s        step [s], in [1e-6, dt_max_s].
 * @param[in,out] faults      may be NULL; gets FSW_FAULT_EKF_DIVERGED on a reset.
 * @return FSW_OK; FSW_ERR_INPUT for a bad dt (nothing propagated) or a bad orbit
 *         (propagated with the last rates); FSW_ERR_NOT_READY before the first seed
 *         or when the status is OFF; FSW_ERR_NUMERIC (reset, FSW_FAULT_EKF_DIVERGED);
 *         FSW_ERR_NULL when s is NULL. */
fsw_status_t fsw_ekf_predict(fsw_ekf_state_t *s, const fsw_vec3_t *dipole_Am2, const fsw_orbit_frame_t *orbit,
                             fsw_real_t dt_s, uint32_t *faults);

/** @brief Estimate and covariance summary.
 * @param[in]  s    the filter state.
 * @param[out] out  the estimate; while unseeded zeroed with identity q and the status.
 * @return FSW_OK; FSW_ERR_NOT_READY (zeroed *out with identity q and the status)
 *         while unseeded; FSW_ERR_NULL when s or out is NULL. */
fsw_status_t fsw_ekf_get(const fsw_ekf_state_t *s, fsw_ekf_out_t *out);

/** @brief Cholesky test of P (true = symmetric positive definite); for tests and
 * for a ground command, not needed each cycle.
 * @param[in] s  the filter state; NULL gives false.
 * @return true when P is symmetric positive definite. */
bool fsw_ekf_covariance_spd(const fsw_ekf_state_t *s);

/* The EKF's keys (inertia_*, the one J of the EKF and the PD, and ekf_*). */
extern const fsw_param_table_t fsw_ekf_params;

#endif /* FSW_EKF_H */
