/* Bodies of the small vector and quaternion helpers of fsw_math.h, as static inline
 * functions: the extern functions of fsw_math.c are these, and a hot loop that calls
 * them several times per step (the EKF's RK4 derivative, fsw_ekf_model.c) includes
 * this header instead, because there the call and the by-value results cost more
 * than the arithmetic. One body each, so both give the same bits. */
#ifndef FSW_MATH_INLINE_H
#define FSW_MATH_INLINE_H

#include "fsw_math.h"

static inline fsw_vec3_t fsw_vec3_add_inl(const fsw_vec3_t *a, const fsw_vec3_t *b)
{
    fsw_vec3_t r;
    r.v[0] = a->v[0] + b->v[0];
    r.v[1] = a->v[1] + b->v[1];
    r.v[2] = a->v[2] + b->v[2];
    return r;
}

static inline fsw_vec3_t fsw_vec3_cross_inl(const fsw_vec3_t *a, const fsw_vec3_t *b)
{
    fsw_vec3_t r;
    r.v[0] = a->v[1] * b->v[2] - a->v[2] * b->v[1];
    r.v[1] = a->v[2] * b->v[0] - a->v[0] * b->v[2];
    r.v[2] = a->v[0] * b->v[1] - a->v[1] * b->v[0];
    return r;
}

static inline fsw_vec3_t fsw_mat3_mul_vec_inl(const fsw_mat3_t *a, const fsw_vec3_t *v)
{
    fsw_vec3_t r;
    r.v[0] = a->m[0][0] * v->v[0] + a->m[0][1] * v->v[1] + a->m[0][2] * v->v[2];
    r.v[1] = a->m[1][0] * v->v[0] + a->m[1][1] * v->v[1] + a->m[1][2] * v->v[2];
    r.v[2] = a->m[2][0] * v->v[0] + a->m[2][1] * v->v[1] + a->m[2][2] * v->v[2];
    return r;
}

static inline fsw_mat3_t fsw_quat_to_dcm_inl(const fsw_quat_t *q)
{
    /* A = (w^2 - |q|^2) I + 2 q q^T - 2 w [q x] */
    const fsw_real_t x = q->x, y = q->y, z = q->z, w = q->w;
    fsw_mat3_t a;
    a.m[0][0] = w * w + x * x - y * y - z * z;
    a.m[0][1] = FSW_C(2.0) * (x * y + w * z);
    a.m[0][2] = FSW_C(2.0) * (x * z - w * y);
    a.m[1][0] = FSW_C(2.0) * (x * y - w * z);
    a.m[1][1] = w * w - x * x + y * y - z * z;
    a.m[1][2] = FSW_C(2.0) * (y * z + w * x);
    a.m[2][0] = FSW_C(2.0) * (x * z + w * y);
    a.m[2][1] = FSW_C(2.0) * (y * z - w * x);
    a.m[2][2] = w * w - x * x - y * y + z * z;
    return a;
}

static inline fsw_quat_t fsw_quat_derivative_inl(const fsw_quat_t *q, const fsw_vec3_t *omega_rad_s)
{
    /* (10): qdot = 1/2 (q0 W + W_W q) with W_W q = q x W; q0dot = -1/2 q.W */
    const fsw_real_t wx = omega_rad_s->v[0], wy = omega_rad_s->v[1], wz = omega_rad_s->v[2];
    fsw_quat_t d;
    d.x = FSW_C(0.5) * (q->w * wx + (q->y * wz - q->z * wy));
    d.y = FSW_C(0.5) * (q->w * wy + (q->z * wx - q->x * wz));
    d.z = FSW_C(0.5) * (q->w * wz + (q->x * wy - q->y * wx));
    d.w = -FSW_C(0.5) * (q->x * wx + q->y * wy + q->z * wz);
    return d;
}

#endif /* FSW_MATH_INLINE_H */
