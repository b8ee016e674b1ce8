/* Target attitudes for a drag angle (fsw_target.h). */
#include "fsw_target.h"
#include "fsw_math.h"
#include "fsw_libm.h"

fsw_quat_t fsw_target_quat(fsw_real_t alpha_rad)
{
    fsw_mat3_t a;
    fsw_real_t c, s;
    if (!(alpha_rad == alpha_rad)) {
        alpha_rad = FSW_C(0.5) * FSW_PI;
    }
    alpha_rad = fsw_clamp(alpha_rad, FSW_C(0.0), FSW_C(0.5) * FSW_PI);
    c = fsw_cos(alpha_rad);
    s = fsw_sin(alpha_rad);
    /* Rows of A_target_orb are the target axes in orbital coordinates. */
    a.m[0][0] = FSW_C(0.0); a.m[0][1] = FSW_C(1.0); a.m[0][2] = FSW_C(0.0); /* x_t = y_orb */
    a.m[1][0] = -s;         a.m[1][1] = FSW_C(0.0); a.m[1][2] = c;          /* y_t = z_t x x_t */
    a.m[2][0] = c;          a.m[2][1] = FSW_C(0.0); a.m[2][2] = s;          /* z_t */
    return fsw_dcm_to_quat(&a);
}

bool fsw_target_alpha_of_attitude(const fsw_quat_t *q_body_orb, fsw_real_t *alpha_rad)
{
    fsw_quat_t q;
    fsw_mat3_t a;
    fsw_real_t perp;
    if (alpha_rad == 0) {
        return false;
    }
    if (q_body_orb == 0 || fsw_quat_normalize(q_body_orb, &q) != FSW_OK) {
        *alpha_rad = FSW_C(0.5) * FSW_PI;
        return false;
    }
    a = fsw_quat_to_dcm(&q);
    /* Row 2 of A_body_orb is body z in orbital coordinates; atan2 of the
     * components across and along the flow is accurate at both ends, where
     * acos would lose half the digits. */
    perp = fsw_sqrt(a.m[2][1] * a.m[2][1] + a.m[2][2] * a.m[2][2]);
    *alpha_rad = fsw_atan2(perp, fsw_fabs(a.m[2][0]));
    return true;
}

fsw_status_t fsw_target_nearest(fsw_real_t alpha_rad, const fsw_quat_t *q_body_orb,
                                fsw_quat_t *q_target_orb)
{
    fsw_quat_t qb;
    fsw_mat3_t a, q, at;
    fsw_vec3_t zb, p, zt, k;
    fsw_real_t a_t, c, pn, ca, sa, cz;
    int i, j;
    if (q_body_orb == 0 || q_target_orb == 0) {
        return FSW_ERR_NULL;
    }
    if (!fsw_isfinite(alpha_rad) || fsw_quat_normalize(q_body_orb, &qb) != FSW_OK) {
        *q_target_orb = fsw_target_quat(alpha_rad);
        return FSW_ERR_INPUT;
    }
    a_t = fsw_clamp(alpha_rad, FSW_C(0.0), FSW_C(0.5) * FSW_PI);
    a = fsw_quat_to_dcm(&qb);
    /* Row 2 of A_body_orb: the long axis in orbital coordinates. */
    zb = fsw_vec3(a.m[2][0], a.m[2][1], a.m[2][2]);
    c = zb.v[0];
    p = fsw_vec3(FSW_C(0.0), zb.v[1], zb.v[2]);
    pn = fsw_vec3_norm(&p);
    if (pn > FSW_C(1e-6)) {
        p = fsw_vec3_scale(&p, FSW_C(1.0) / pn);
    } else {
        /* Long axis on the flow line: no azimuth, take the guidance's (radial). */
        p = fsw_vec3(FSW_C(0.0), FSW_C(0.0), FSW_C(1.0));
    }
    ca = fsw_cos(a_t);
    sa = fsw_sin(a_t);
    zt = fsw_vec3(c < FSW_C(0.0) ? -ca : ca, sa * p.v[1], sa * p.v[2]);
    /* Smallest rotation Q (orbital axes) with Q zb = zt: Rodrigues in the
     * form I + K + K^2 / (1 + cos), well conditioned since the angle between
     * zb and zt is at most 90 deg. */
    k = fsw_vec3_cross(&zb, &zt);
    cz = fsw_vec3_dot(&zb, &zt);
    q = fsw_skew(&k);
    {
        const fsw_mat3_t k2 = fsw_mat3_mul(&q, &q);
        const fsw_real_t f = FSW_C(1.0) / (FSW_C(1.0) + cz);
        for (i = 0; i < 3; ++i) {
            for (j = 0; j < 3; ++j) {
                q.m[i][j] += k2.m[i][j] * f + ((i == j) ? FSW_C(1.0) : FSW_C(0.0));
            }
        }
    }
    /* Every body axis turned by Q: rows of A_target_orb = Q rows of A_body_orb. */
    {
        const fsw_mat3_t qt = fsw_mat3_transpose(&q);
        at = fsw_mat3_mul(&a, &qt);
    }
    qb = fsw_dcm_to_quat(&at);
    if (fsw_quat_normalize(&qb, q_target_orb) != FSW_OK) {
        *q_target_orb = fsw_target_quat(a_t);
        return FSW_ERR_NUMERIC;
    }
    return FSW_OK;
}

fsw_status_t fsw_target_select(fsw_real_t alpha_rad, bool reduced, const fsw_quat_t *q_body_orb,
                               fsw_quat_t *q_target_orb)
{
    if (q_body_orb == 0 || q_target_orb == 0) {
        return FSW_ERR_NULL;
    }
    if (!reduced) {
        *q_target_orb = fsw_target_quat(alpha_rad);
        return FSW_OK;
    }
    return fsw_target_nearest(alpha_rad, q_body_orb, q_target_orb);
}
