/* red_f32.c - Levant's second-order robust exact differentiator (float build). */
#include "red_f32.h"

#include <math.h>

#include "fmath_f32.h"
#include "iwip_err.h"

void red_f32_cfg_default(red_f32_cfg_t *cfg)
{
    cfg->L = 100.0f;
    cfg->lambda0 = 1.1f;
    cfg->lambda1 = 1.5f;
    cfg->lambda2 = 2.0f;
    cfg->eps = 1.0e-4f;
    cfg->substeps = 1u;
    cfg->taylor = false;
    cfg->mode = RED_MODE_PLAIN;
    cfg->model_a = 0.0f;
    cfg->filter = 0u;
    cfg->k[0] = 1.1f;
    cfg->k[1] = 3.06f;
    cfg->k[2] = 4.16f;
    cfg->k[3] = 3.0f;
    cfg->disc = RED_DISC_EXPLICIT;
}

static int finite_pos(float x)
{
    return isfinite(x) && (x > 0.0f);
}

int red_f32_init(red_f32_t *d, const red_f32_cfg_t *cfg, float dt)
{
    if (!finite_pos(dt) || !finite_pos(cfg->L) || !finite_pos(cfg->lambda0) ||
        !finite_pos(cfg->lambda1) || !finite_pos(cfg->lambda2) || !isfinite(cfg->eps) ||
        (cfg->eps < 0.0f) || (cfg->substeps == 0u) || !isfinite(cfg->model_a) ||
        ((cfg->mode != RED_MODE_PLAIN) && (cfg->mode != RED_MODE_OBSERVER)) ||
        (cfg->filter > 1u) || (cfg->disc > (uint8_t)RED_DISC_IMPLICIT)) {
        return IWIP_EINVAL;
    }
    if ((cfg->disc == (uint8_t)RED_DISC_IMPLICIT) &&
        ((cfg->filter != 0u) || (cfg->substeps != 1u) || (cfg->eps != 0.0f))) {
        return IWIP_EINVAL; /* the set-valued sign is exact: no smoothing, no sub-steps */
    }
    for (int i = 0; i < 4; i++) {
        if ((cfg->filter == 1u) && !finite_pos(cfg->k[i])) {
            return IWIP_EINVAL;
        }
    }
    d->cfg = *cfg;
    d->l13 = cfg->lambda2 * fm_cbrtf(cfg->L);
    d->l12 = cfg->lambda1 * sqrtf(cfg->L);
    d->l1 = cfg->lambda0 * cfg->L;
    d->tau = dt / (float)cfg->substeps;
    {
        const float q = sqrtf(sqrtf(cfg->L)); /* L^(1/4) */
        d->g[0] = cfg->k[0] * cfg->L;
        d->g[1] = cfg->k[1] * q * q * q;
        d->g[2] = cfg->k[2] * q * q;
        d->g[3] = cfg->k[3] * q;
    }
    {
        const float h = d->tau;
        const float h3L = h * h * h * cfg->L;
        d->ik[0] = cfg->lambda2;
        d->ik[1] = cfg->lambda1 * sqrtf(cfg->lambda2);
        d->ik[2] = cfg->lambda0;
        d->ih3L = 1.0f / h3L;
        d->ic[0] = h3L;
        d->ic[1] = h * h * cfg->L * d->ik[1];
        d->ic[2] = h * cfg->L * d->ik[2];
    }
    red_f32_reset(d, 0.0f, 0.0f, 0.0f);
    return IWIP_OK;
}

void red_f32_reset(red_f32_t *d, float y0, float y1, float y2)
{
    d->z[0] = y0;
    d->z[1] = y1;
    d->z[2] = y2;
    d->w = 0.0f;
    d->sin_z0 = fm_sinf(y0);
    d->zp[0] = y0;
    d->zp[1] = y1;
    d->zp[2] = y2;
    d->ix = 0.0f;
    d->is = 0.0f;
}

/* The positive root of x^3 + k1 x^2 + k2 x = q (q > 0, k1, k2 > 0): Newton
 * from the smallest of three upper bounds (each term alone <= q), so the
 * iterates decrease monotonically (the cubic is convex for x >= 0); four
 * steps reach float precision from there (the bound is within 3x of the root). */
static float cubic_root(float k1, float k2, float q)
{
    float x = fm_cbrtf(q);
    const float b2 = sqrtf(q / k1);
    const float b1 = q / k2;
    x = (b2 < x) ? b2 : x;
    x = (b1 < x) ? b1 : x;
    for (int i = 0; i < 4; i++) {
        const float f = ((((x + k1) * x) + k2) * x) - q;
        const float df = ((((3.0f * x) + (2.0f * k1)) * x) + k2);
        x -= f / df;
    }
    return (x > 0.0f) ? x : 0.0f;
}

/* Known part b of y'' (observer mode): the model term of eq. (2). */
static float known_accel(const red_f32_t *d, float z0, float u)
{
    return (d->cfg.mode == RED_MODE_OBSERVER) ? ((d->cfg.model_a * fm_sinf(z0)) + u) : 0.0f;
}

/* One Euler sub-step of the filtering form (filter = 1). */
static void step_filter(red_f32_t *d, float y, float u, float tau)
{
    const float eps = d->cfg.eps;
    const float w = d->w;
    const float s = fm_sg(w, eps);
    const float r2 = sqrtf(fabsf(w)); /* |w|^(1/2) */
    const float r4 = sqrtf(r2);       /* |w|^(1/4) */
    const float acc = d->z[2] + known_accel(d, y, u);
    const float dw = (((-d->g[3] * r2 * r4 * s) + d->z[0]) - y);
    const float v0 = (-d->g[2] * r2 * s) + d->z[1];
    const float v1 = (-d->g[1] * r4 * s) + acc;
    const float dz2 = -d->g[0] * s;
    d->w = w + (tau * dw);
    d->z[0] += tau * v0;
    if (d->cfg.taylor) {
        d->z[0] += 0.5f * tau * tau * acc;
    }
    d->z[1] += tau * v1;
    d->z[2] += tau * dz2;
}

/* Smoothed sign t/(|t|+eps) when smooth, else the exact sign. */
static inline float sg(float t, float eps, int smooth)
{
    return smooth ? t / (fabsf(t) + eps) : fm_sg(t, 0.0f);
}

/* One Euler sub-step of eq. (Levant 2003) in the form of red_f32.h; b is the
 * known part of y'' (observer mode), constant over the period. */
static inline void substep(const red_f32_t *d, float z[3], float y,
                                                          float b, float tau, float eps,
                                                          int smooth, int taylor)
{
    const float acc = z[2] + b; /* Z2: estimate of y'' */
    const float e = z[0] - y;
    const float v0 = -d->l13 * fm_pow23(e) * sg(e, eps, smooth) + z[1];
    const float d1 = z[1] - v0;
    const float r1 = d->l12 * fm_sqrtabs(d1) * sg(d1, eps, smooth); /* = Z2 - v1 */
    const float v1 = acc - r1;
    const float dz2 = -d->l1 * sg(r1, eps, smooth);
    z[0] += tau * v0;
    if (taylor) {
        z[0] += (0.5f * tau * tau) * acc;
    }
    z[1] += tau * v1;
    z[2] += tau * dz2;
}

/* z = the one-period prediction of the posterior zp (Z2 = zp2 + b held) */
static void predict(red_f32_t *d, float b)
{
    const float h = d->tau;
    const float acc = d->zp[2] + b;
    d->z[0] = (d->zp[0] + (h * d->zp[1])) + (d->cfg.taylor ? ((0.5f * h * h) * acc) : 0.0f);
    d->z[1] = d->zp[1] + (h * acc);
    d->z[2] = d->zp[2];
}

/* Backward Euler with the set-valued sign (red_f32.h): the posterior zp at
 * the sample y from the previous one, then z = its one-period prediction.
 * A missing sample (fresh = 0): the posterior is the prediction itself. */
static void step_implicit(red_f32_t *d, float y, float b, int fresh)
{
    float *zp = d->zp;
    if (fresh == 0) {
        zp[0] = d->z[0];
        zp[1] = d->z[1];
        zp[2] = d->z[2];
        d->ix = 0.0f;
        d->is = 0.0f;
        predict(d, b);
        return;
    }
    const float h = d->tau;
    const float p = ((zp[0] + (h * zp[1])) + (h * h * (zp[2] + b))) - y;
    const float pn = p * d->ih3L; /* signed P */
    float x = 0.0f;
    float s;
    if (fabsf(pn) <= d->ik[2]) {
        s = pn / d->ik[2]; /* inside Sgn(0) = [-1, 1]: e+ = 0 */
    } else {
        s = (p < 0.0f) ? -1.0f : 1.0f;
        x = cubic_root(d->ik[0], d->ik[1], fabsf(pn) - d->ik[2]);
    }
    const float z2 = zp[2] - (d->ic[2] * s);
    const float z1 = (zp[1] + (h * (z2 + b))) - (d->ic[1] * x * s);
    /* z0+ = y + e+ with e+ = s h^3 L x^3: the equation's own solution (the same as
     * z0 + h (z1+ - k1 L^(1/3) |e+|^(2/3) s), without its cancellation) */
    zp[0] = y + (d->ic[0] * x * x * x * s);
    zp[1] = z1;
    zp[2] = z2;
    d->ix = x;
    d->is = s;
    predict(d, b);
}

void red_f32_step(red_f32_t *d, float y, int fresh, float u)
{
    const float eps = d->cfg.eps;
    const float tau = d->tau;
    float z0 = d->z[0], z1 = d->z[1], z2 = d->z[2];

    int have = fresh;
    if (isfinite(y) == 0) {
        have = 0;
    }
    if (have == 0) {
        y = z0; /* missing sample: zero innovation, pure prediction */
    }
    if (!isfinite(u)) {
        u = 0.0f;
    }
    if (d->cfg.disc == (uint8_t)RED_DISC_IMPLICIT) {
        step_implicit(d, y, known_accel(d, y, u), have);
        d->sin_z0 = fm_sinf(d->z[0]);
        return;
    }
    if (d->cfg.filter == 1u) {
        for (uint16_t i = 0; i < d->cfg.substeps; i++) {
            step_filter(d, y, u, tau);
        }
        d->sin_z0 = fm_sinf(d->z[0]);
        return;
    }
    /* y and u are held over the period: the known term is the same in every
     * sub-step, so it is evaluated once (one sine per period, not per sub-step) */
    const float b = known_accel(d, y, u);
    float z[3] = {z0, z1, z2};
    /* the sign smoothing and the Taylor term are fixed per configuration:
     * one specialised loop each, so the sub-step has no configuration branch */
    if (eps > 0.0f) {
        if (d->cfg.taylor) {
            for (uint16_t i = 0; i < d->cfg.substeps; i++) {
                substep(d, z, y, b, tau, eps, 1, 1);
            }
        } else {
            for (uint16_t i = 0; i < d->cfg.substeps; i++) {
                substep(d, z, y, b, tau, eps, 1, 0);
            }
        }
    } else {
        for (uint16_t i = 0; i < d->cfg.substeps; i++) {
            substep(d, z, y, b, tau, 0.0f, 0, d->cfg.taylor);
        }
    }
    z0 = z[0];
    z1 = z[1];
    z2 = z[2];
    d->z[0] = z0;
    d->z[1] = z1;
    d->z[2] = z2;
    d->sin_z0 = fm_sinf(z0);
}
