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
 * would overshoot) and the update is pending until one arrives. */
#ifndef FSW_GUIDANCE_H
#define FSW_GUIDANCE_H

#include "fsw_types.h"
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
} fsw_guid_config_t;

typedef struct {
    fsw_time_ms_t t_ms;        /* mission time */
    bool rel_valid;            /* fresh and checked by the caller */
    fsw_vec3_t rel_pos_m;      /* x along-track, y normal, z radial */
    fsw_vec3_t rel_vel_m_s;
    bool r_valid;
    fsw_real_t r_norm_m;       /* own |r| from GNSS */
} fsw_guid_in_t;

typedef struct {
    fsw_real_t alpha_rad;      /* ours */
    fsw_real_t alpha1_rad, alpha2_rad;
    fsw_real_t sin1, sin2;
    fsw_real_t u_req_m_s2;     /* (5) at the last update, before the limit */
    fsw_real_t u_cmd_m_s2;     /* what the allocation realises: -u_max (sin2 - sin1) */
    fsw_real_t u_max_m_s2;
    fsw_real_t c1_m;           /* from the latest valid relative state */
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
    uint32_t magic;
} fsw_guid_state_t;

/* Table 1: rho 1e-11, Ca 2, dS 0.02, m 3; dT 3600 s; max-drag; r 6711 km. */
fsw_status_t fsw_guid_config_default(fsw_guid_config_t *cfg, uint8_t sat_index);
fsw_status_t fsw_guid_config_check(const fsw_guid_config_t *cfg);
fsw_status_t fsw_guid_init(fsw_guid_state_t *s, const fsw_guid_config_t *cfg);
/* FSW_OK; FSW_ERR_CONFIG not initialised; FSW_ERR_NULL. */
fsw_status_t fsw_guid_step(fsw_guid_state_t *s, const fsw_guid_in_t *in, fsw_guid_out_t *out);

/* Pure pieces, each tested on its own. */
/* omega and V of a circular orbit of radius r. FSW_ERR_INPUT if r is not
 * finite or below 6.0e6 m / above 5.0e7 m (outputs then for r_nominal of the default). */
fsw_status_t fsw_guid_orbit_rates(fsw_real_t r_m, fsw_real_t *omega_rad_s, fsw_real_t *v_m_s);
/* C1 = xdot/omega + 2 z in curvilinear coordinates about satellite 1's orbit radius r_m: the
 * along-track arc r atan2(x, r + z) and the radius difference |r2| - r (the straight-line form
 * misses the curvature by ~x^2/r). Equals xdot/omega + 2 z to O(separation/r). */
fsw_real_t fsw_guid_c1(const fsw_vec3_t *rel_pos_m, const fsw_vec3_t *rel_vel_m_s, fsw_real_t omega_rad_s,
                       fsw_real_t r_m);
/* Ca rho V^2 dS / (2 m). */
fsw_real_t fsw_guid_u_max(const fsw_guid_config_t *cfg, fsw_real_t v_m_s);
/* sin a1, sin a2 in [0, 1] with -u_max (sin2 - sin1) = clip(u). Returns true if
 * |u| > u_max (saturated). u NaN or u_max not > 0: the u = 0 allocation and true. */
bool fsw_guid_allocate(fsw_real_t u_m_s2, fsw_real_t u_max_m_s2, uint8_t alloc,
                       fsw_real_t *sin1, fsw_real_t *sin2);
/* A_target_orb for alpha: x_t = y_orb, z_t = cos(a) x_orb + sin(a) z_orb,
 * y_t = z_t x x_t. alpha is clamped to [0, pi/2]; NaN gives pi/2. */
fsw_quat_t fsw_guid_target_quat(fsw_real_t alpha_rad);
/* alpha of any attitude: angle between body z and x_orb folded to [0, pi/2]
 * (the long axis is a line: both ends present the same area). Non-finite or
 * zero quaternion -> pi/2 and false. */
bool fsw_guid_alpha_of_attitude(const fsw_quat_t *q_body_orb, fsw_real_t *alpha_rad);

#endif /* FSW_GUIDANCE_H */
