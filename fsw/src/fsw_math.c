/* Conventions are documented in fsw_math.h (Shuster/Markley quaternion
 * product, scalar last, A(q) maps reference coordinates to body). */
#include "fsw_math.h"
#include "fsw_math_inline.h"
#include "fsw_libm.h"

bool fsw_vec3_isfinite(const fsw_vec3_t *a)
{
    return fsw_isfinite(a->v[0]) && fsw_isfinite(a->v[1]) && fsw_isfinite(a->v[2]);
}

fsw_vec3_t fsw_vec3(fsw_real_t x, fsw_real_t y, fsw_real_t z)
{
    fsw_vec3_t r;
    r.v[0] = x;
    r.v[1] = y;
    r.v[2] = z;
    return r;
}

fsw_vec3_t fsw_vec3_add(const fsw_vec3_t *a, const fsw_vec3_t *b)
{
    return fsw_vec3_add_inl(a, b);
}

fsw_vec3_t fsw_vec3_sub(const fsw_vec3_t *a, const fsw_vec3_t *b)
{
    return fsw_vec3(a->v[0] - b->v[0], a->v[1] - b->v[1], a->v[2] - b->v[2]);
}

fsw_vec3_t fsw_vec3_scale(const fsw_vec3_t *a, fsw_real_t s)
{
    return fsw_vec3(a->v[0] * s, a->v[1] * s, a->v[2] * s);
}

fsw_real_t fsw_vec3_dot(const fsw_vec3_t *a, const fsw_vec3_t *b)
{
    return a->v[0] * b->v[0] + a->v[1] * b->v[1] + a->v[2] * b->v[2];
}

fsw_vec3_t fsw_vec3_cross(const fsw_vec3_t *a, const fsw_vec3_t *b)
{
    return fsw_vec3_cross_inl(a, b);
}

fsw_real_t fsw_vec3_norm(const fsw_vec3_t *a)
{
    return fsw_sqrt(fsw_vec3_dot(a, a));
}

fsw_status_t fsw_vec3_normalize(const fsw_vec3_t *a, fsw_vec3_t *out)
{
    fsw_real_t n;
    if (a == 0 || out == 0) {
        return FSW_ERR_NULL;
    }
    n = fsw_vec3_norm(a);
    if (!fsw_isfinite(n) || n < FSW_NORM_EPS) {
        *out = fsw_vec3(FSW_C(0.0), FSW_C(0.0), FSW_C(0.0));
        return FSW_ERR_INPUT;
    }
    *out = fsw_vec3_scale(a, FSW_C(1.0) / n);
    return FSW_OK;
}

fsw_mat3_t fsw_mat3_identity(void)
{
    fsw_mat3_t r = {{{FSW_C(1.0), FSW_C(0.0), FSW_C(0.0)},
                     {FSW_C(0.0), FSW_C(1.0), FSW_C(0.0)},
                     {FSW_C(0.0), FSW_C(0.0), FSW_C(1.0)}}};
    return r;
}

fsw_mat3_t fsw_mat3_mul(const fsw_mat3_t *a, const fsw_mat3_t *b)
{
    fsw_mat3_t r;
    int i, j;
    for (i = 0; i < 3; ++i) {
        for (j = 0; j < 3; ++j) {
            r.m[i][j] = a->m[i][0] * b->m[0][j] + a->m[i][1] * b->m[1][j] + a->m[i][2] * b->m[2][j];
        }
    }
    return r;
}

fsw_mat3_t fsw_mat3_transpose(const fsw_mat3_t *a)
{
    fsw_mat3_t r;
    int i, j;
    for (i = 0; i < 3; ++i) {
        for (j = 0; j < 3; ++j) {
            r.m[i][j] = a->m[j][i];
        }
    }
    return r;
}

fsw_vec3_t fsw_mat3_mul_vec(const fsw_mat3_t *a, const fsw_vec3_t *v)
{
    return fsw_mat3_mul_vec_inl(a, v);
}

fsw_vec3_t fsw_mat3_tmul_vec(const fsw_mat3_t *a, const fsw_vec3_t *v)
{
    return fsw_vec3(a->m[0][0] * v->v[0] + a->m[1][0] * v->v[1] + a->m[2][0] * v->v[2],
                    a->m[0][1] * v->v[0] + a->m[1][1] * v->v[1] + a->m[2][1] * v->v[2],
                    a->m[0][2] * v->v[0] + a->m[1][2] * v->v[1] + a->m[2][2] * v->v[2]);
}

fsw_mat3_t fsw_skew_paper(const fsw_vec3_t *y)
{
    fsw_mat3_t r = {{{FSW_C(0.0), y->v[2], -y->v[1]},
                     {-y->v[2], FSW_C(0.0), y->v[0]},
                     {y->v[1], -y->v[0], FSW_C(0.0)}}};
    return r;
}

fsw_mat3_t fsw_skew(const fsw_vec3_t *y)
{
    fsw_mat3_t r = {{{FSW_C(0.0), -y->v[2], y->v[1]},
                     {y->v[2], FSW_C(0.0), -y->v[0]},
                     {-y->v[1], y->v[0], FSW_C(0.0)}}};
    return r;
}

fsw_quat_t fsw_quat_identity(void)
{
    fsw_quat_t q = {FSW_C(0.0), FSW_C(0.0), FSW_C(0.0), FSW_C(1.0)};
    return q;
}

bool fsw_quat_isfinite(const fsw_quat_t *q)
{
    return fsw_isfinite(q->x) && fsw_isfinite(q->y) && fsw_isfinite(q->z) && fsw_isfinite(q->w);
}

fsw_real_t fsw_quat_norm(const fsw_quat_t *q)
{
    return fsw_sqrt(q->x * q->x + q->y * q->y + q->z * q->z + q->w * q->w);
}

fsw_status_t fsw_quat_normalize(const fsw_quat_t *q, fsw_quat_t *out)
{
    fsw_real_t n, s;
    if (q == 0 || out == 0) {
        return FSW_ERR_NULL;
    }
    n = fsw_quat_norm(q);
    if (!fsw_isfinite(n) || n < FSW_NORM_EPS) {
        *out = fsw_quat_identity();
        return FSW_ERR_INPUT;
    }
    /* q and -q are the same rotation; w >= 0 makes the representation unique. */
    s = (q->w < FSW_C(0.0)) ? -FSW_C(1.0) / n : FSW_C(1.0) / n;
    out->x = q->x * s;
    out->y = q->y * s;
    out->z = q->z * s;
    out->w = q->w * s;
    return FSW_OK;
}

fsw_quat_t fsw_quat_conj(const fsw_quat_t *q)
{
    fsw_quat_t r = {-q->x, -q->y, -q->z, q->w};
    return r;
}

fsw_quat_t fsw_quat_mul(const fsw_quat_t *p, const fsw_quat_t *q)
{
    /* vec = p.w q + q.w p - p x q ; w = p.w q.w - p.q  (A(p(x)q) = A(p)A(q)) */
    fsw_quat_t r;
    r.x = p->w * q->x + q->w * p->x - (p->y * q->z - p->z * q->y);
    r.y = p->w * q->y + q->w * p->y - (p->z * q->x - p->x * q->z);
    r.z = p->w * q->z + q->w * p->z - (p->x * q->y - p->y * q->x);
    r.w = p->w * q->w - (p->x * q->x + p->y * q->y + p->z * q->z);
    return r;
}

fsw_mat3_t fsw_quat_to_dcm(const fsw_quat_t *q)
{
    return fsw_quat_to_dcm_inl(q);
}

fsw_quat_t fsw_dcm_to_quat(const fsw_mat3_t *a)
{
    /* Shepperd: pick the largest of w^2, x^2, y^2, z^2 for conditioning. */
    const fsw_real_t tr = a->m[0][0] + a->m[1][1] + a->m[2][2];
    fsw_quat_t q;
    fsw_quat_t out;
    fsw_real_t s;
    if (tr >= a->m[0][0] && tr >= a->m[1][1] && tr >= a->m[2][2]) {
        s = fsw_sqrt(FSW_C(1.0) + tr) * FSW_C(2.0);
        q.w = FSW_C(0.25) * s;
        q.x = (a->m[1][2] - a->m[2][1]) / s;
        q.y = (a->m[2][0] - a->m[0][2]) / s;
        q.z = (a->m[0][1] - a->m[1][0]) / s;
    } else if (a->m[0][0] >= a->m[1][1] && a->m[0][0] >= a->m[2][2]) {
        s = fsw_sqrt(FSW_C(1.0) + a->m[0][0] - a->m[1][1] - a->m[2][2]) * FSW_C(2.0);
        q.x = FSW_C(0.25) * s;
        q.w = (a->m[1][2] - a->m[2][1]) / s;
        q.y = (a->m[0][1] + a->m[1][0]) / s;
        q.z = (a->m[0][2] + a->m[2][0]) / s;
    } else if (a->m[1][1] >= a->m[2][2]) {
        s = fsw_sqrt(FSW_C(1.0) + a->m[1][1] - a->m[0][0] - a->m[2][2]) * FSW_C(2.0);
        q.y = FSW_C(0.25) * s;
        q.w = (a->m[2][0] - a->m[0][2]) / s;
        q.x = (a->m[0][1] + a->m[1][0]) / s;
        q.z = (a->m[1][2] + a->m[2][1]) / s;
    } else {
        s = fsw_sqrt(FSW_C(1.0) + a->m[2][2] - a->m[0][0] - a->m[1][1]) * FSW_C(2.0);
        q.z = FSW_C(0.25) * s;
        q.w = (a->m[0][1] - a->m[1][0]) / s;
        q.x = (a->m[0][2] + a->m[2][0]) / s;
        q.y = (a->m[1][2] + a->m[2][1]) / s;
    }
    (void)fsw_quat_normalize(&q, &out);
    return out;
}

fsw_vec3_t fsw_quat_rotate(const fsw_quat_t *q, const fsw_vec3_t *v)
{
    const fsw_mat3_t a = fsw_quat_to_dcm(q);
    return fsw_mat3_mul_vec(&a, v);
}

fsw_quat_t fsw_quat_from_axis_angle(const fsw_vec3_t *axis, fsw_real_t angle_rad)
{
    const fsw_real_t s = fsw_sin(FSW_C(0.5) * angle_rad);
    fsw_quat_t q;
    q.x = axis->v[0] * s;
    q.y = axis->v[1] * s;
    q.z = axis->v[2] * s;
    q.w = fsw_cos(FSW_C(0.5) * angle_rad);
    return q;
}

fsw_real_t fsw_quat_angle_between(const fsw_quat_t *p, const fsw_quat_t *q)
{
    /* |w| of p^-1 (x) q is |p . q|; the angle is 2 acos(|p . q|). */
    fsw_real_t d = fsw_fabs(p->x * q->x + p->y * q->y + p->z * q->z + p->w * q->w);
    d = fsw_clamp(d, FSW_C(0.0), FSW_C(1.0));
    return FSW_C(2.0) * fsw_acos(d);
}

fsw_quat_t fsw_quat_derivative(const fsw_quat_t *q, const fsw_vec3_t *omega_rad_s)
{
    return fsw_quat_derivative_inl(q, omega_rad_s);
}

fsw_real_t fsw_clamp(fsw_real_t x, fsw_real_t lo, fsw_real_t hi)
{
    if (!(x == x)) {
        return FSW_C(0.0);
    }
    if (x < lo) {
        return lo;
    }
    if (x > hi) {
        return hi;
    }
    return x;
}

bool fsw_vec3_saturate_axis(const fsw_vec3_t *a, fsw_real_t limit, fsw_vec3_t *out)
{
    bool clipped = false;
    int i;
    for (i = 0; i < 3; ++i) {
        const fsw_real_t c = fsw_clamp(a->v[i], -limit, limit);
        if (c != a->v[i]) {
            clipped = true;
        }
        out->v[i] = c;
    }
    return clipped;
}

bool fsw_vec3_saturate_dir(const fsw_vec3_t *a, fsw_real_t limit, fsw_vec3_t *out)
{
    fsw_real_t peak = FSW_C(0.0);
    int i;
    if (!fsw_vec3_isfinite(a)) {
        *out = fsw_vec3(FSW_C(0.0), FSW_C(0.0), FSW_C(0.0));
        return true;
    }
    for (i = 0; i < 3; ++i) {
        const fsw_real_t m = fsw_fabs(a->v[i]);
        if (m > peak) {
            peak = m;
        }
    }
    if (peak <= limit) {
        *out = *a;
        return false;
    }
    *out = fsw_vec3_scale(a, limit / peak);
    return true;
}
