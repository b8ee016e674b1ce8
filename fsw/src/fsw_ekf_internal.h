/* Internal interface of the EKF's layers (not part of the public API):
 *   fsw_ekf.c         public API: init, seed, update (filter algebra), predict, get
 *   fsw_ekf_config.c  defaults, config check, parameter table
 *   fsw_ekf_model.c   process model, Jacobian blocks, covariance propagation, process noise
 *   fsw_ekf_health.c  seeding hypotheses, convergence, divergence
 * The small helpers every layer uses are static inline here, so that splitting
 * the file did not turn them into calls. */
#ifndef FSW_EKF_INTERNAL_H
#define FSW_EKF_INTERNAL_H

#include "fsw_ekf.h"
#include "fsw_math.h"
#include "fsw_libm.h"

#define N FSW_EKF_N
#define IA FSW_EKF_IX_ATT
#define IW FSW_EKF_IX_RATE
#define IB FSW_EKF_IX_BIAS
#define IT FSW_EKF_IX_TORQUE
#define IX2 FSW_EKF_IX_DIST2

/* Internal units of the bias (uT) and disturbance torque (uN m) states. */
#define UT_PER_T FSW_C(1e6)
#define T_PER_UT FSW_C(1e-6)
/* The dipole model's state is kept in mA m^2: with B in uT, p x B is then in nN m
 * (1e-3 uN m), and a typical 1e-3..1e-2 A m^2 residual is 1..10 in the state. */
#define MAM2_PER_AM2 FSW_C(1e3)
#define UNM_PER_MAM2_UT FSW_C(1e-3)

/* Covariance diagonal floors: below these the filter would trust itself more
 * than float arithmetic can represent a correction (1e-5 rad, 1e-7 rad/s,
 * 1 nT, 1e-11 N m), and a zero variance would make P singular. */
#define FLOOR_ATT FSW_C(1e-10)
#define FLOOR_RATE FSW_C(1e-14)
#define FLOOR_BIAS FSW_C(1e-6)
#define FLOOR_TAU FSW_C(1e-10)

static inline bool in_range(fsw_real_t x, fsw_real_t lo, fsw_real_t hi)
{
    return x >= lo && x <= hi; /* false for NaN */
}

/* State units per SI unit of a disturbance state of this model (uN m per N m, or mA m^2 per A m^2). */
static inline fsw_real_t model_unit(uint8_t model)
{
    return (model == (uint8_t)FSW_EKF_DIST_DIPOLE) ? MAM2_PER_AM2 : UT_PER_T;
}

static inline fsw_real_t dist_unit(const fsw_ekf_config_t *c)
{
    return model_unit(c->dist_model);
}

/* Limit of a disturbance state's norm, in state units. */
static inline fsw_real_t model_max(const fsw_ekf_config_t *c, uint8_t model)
{
    return (model == (uint8_t)FSW_EKF_DIST_DIPOLE) ? c->dipole_max_Am2 * MAM2_PER_AM2 : c->tau_max_Nm * UT_PER_T;
}

/* Initial variance of the second disturbance state (a NONE state keeps the floor). */
static inline fsw_real_t dist2_var0(const fsw_ekf_config_t *c)
{
    const fsw_real_t sg = c->sigma0_dist2 * model_unit(c->dist2_model);
    return (c->dist2_model == (uint8_t)FSW_EKF_DIST_NONE) ? FLOOR_TAU : sg * sg;
}

/* Written as "below the floor" so that a NaN stays NaN and is caught by
 * state_finite instead of being silently replaced by the floor. */
static inline void floor_one(fsw_real_t *p, fsw_real_t floor)
{
    if (*p < floor) {
        *p = floor;
    }
}

static inline void floor_diag(fsw_real_t P[N][N])
{
    int i;
    for (i = 0; i < 3; ++i) {
        floor_one(&P[IA + i][IA + i], FLOOR_ATT);
        floor_one(&P[IW + i][IW + i], FLOOR_RATE);
        floor_one(&P[IB + i][IB + i], FLOOR_BIAS);
        floor_one(&P[IT + i][IT + i], FLOOR_TAU);
        floor_one(&P[IX2 + i][IX2 + i], FLOOR_TAU);
    }
}

/* --------------------------------------------------------------- model (fsw_ekf_model.c) */

typedef struct {
    fsw_vec3_t J;
    fsw_vec3_t Jinv;      /* 1/J, rad/s^2 per N m */
    fsw_vec3_t Jinv_u;    /* 1e-6/J, rad/s^2 per uN m */
    fsw_vec3_t m_Am2;     /* duty-weighted dipole: the period-averaged moment */
    fsw_vec3_t b_orb_uT;  /* control field, orbital axes (zero when unknown) */
    fsw_vec3_t tau_uNm;   /* sum of the constant-model states, uN m */
    fsw_vec3_t aero_uNm;  /* sum of the aerodynamic-model states p = F r_cp, uN m */
    uint8_t dist[2];      /* fsw_ekf_dist_t of the two disturbance states (the dipole ones are in m_Am2) */
    fsw_real_t omega0;
    fsw_real_t n2;
} ekf_model_t;

/* Builds the period's model; false when the commanded dipole was not finite (still used, clamped). */
bool fsw_ekf_model_build(const fsw_ekf_state_t *s, const fsw_vec3_t *dipole_Am2, fsw_real_t dt_s, ekf_model_t *md);
/* P <- Phi P Phi^T + Q over one sub-step h. */
void fsw_ekf_cov_step(fsw_ekf_state_t *s, const ekf_model_t *md, fsw_real_t h);
/* Reference state (q, omega) over one sub-step h (RK4). */
void fsw_ekf_state_step(fsw_ekf_state_t *s, const ekf_model_t *md, fsw_real_t h);

/* -------------------------------------------------------------- health (fsw_ekf_health.c) */

fsw_real_t fsw_ekf_att_sigma_max(const fsw_ekf_state_t *s);
bool fsw_ekf_state_blown(const fsw_ekf_state_t *s);
void fsw_ekf_unseed(fsw_ekf_state_t *s, uint8_t status);
void fsw_ekf_divergence(fsw_ekf_state_t *s, uint32_t *faults);
void fsw_ekf_seed_finish(fsw_ekf_state_t *s);
void fsw_ekf_seed_field(fsw_ekf_state_t *s, const fsw_vec3_t *b_body, const fsw_vec3_t *b_orb);
bool fsw_ekf_health(fsw_ekf_state_t *s, fsw_real_t nis, uint32_t *faults);

#endif /* FSW_EKF_INTERNAL_H */
