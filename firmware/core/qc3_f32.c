/* qc3_f32.c - quasi-continuous 3-sliding controller (float build). */
#include "qc3_f32.h"

#include <math.h>

#include "fmath_f32.h"
#include "iwip_err.h"

/* N1 = |s1| + |s0|^(2/3) (into *n1), W = 2 N1^(1/2) (into *w) and Psi1 (0 at
 * N1 = 0): the part of Psi both steps share */
static inline float f32_psi1_w(float s0, float s1, float *n1, float *w)
{
    const float p0 = fm_pow23(s0);
    *n1 = fabsf(s1) + p0;
    *w = 2.0f * sqrtf(*n1);
    const float phi1 = s1 + ((s0 < 0.0f) ? -p0 : p0);
    return (*n1 > 0.0f) ? (phi1 / *n1) : 0.0f;
}

float qc3_f32_psi(float s0, float s1, float s2)
{
    /* one test for all three: a NaN or an infinity in any of them makes the
     * sum non-finite (inf - inf is NaN); so does a sum beyond FLT_MAX, which
     * needs |s| > 1e38 and is treated as non-finite too (Psi = 0) */
    if (!isfinite(s0 + s1 + s2)) {
        return 0.0f;
    }
    float n1;
    float w;
    const float psi1 = f32_psi1_w(s0, s1, &n1, &w);
    const float den = fabsf(s2) + w;
    if (!(den > 0.0f) || !isfinite(den)) {
        return 0.0f;
    }
    return fm_clampf((s2 + (w * psi1)) / den, -1.0f, 1.0f);
}

float qc3_f32_psi_implicit(float s0, float s1, float s2, float ha)
{
    if (!isfinite(s0 + s1 + s2) || !(ha > 0.0f)) {
        return 0.0f;
    }
    float n1;
    float w;
    const float psi1 = f32_psi1_w(s0, s1, &n1, &w);
    if (!(n1 > 0.0f)) { /* Psi = Sgn(v): v = 0 when the step can reach it */
        return (fabsf(s2) <= ha) ? (s2 / ha) : ((s2 < 0.0f) ? -1.0f : 1.0f);
    }
    const float g0 = (ha * psi1) - s2; /* the equation at v = 0 */
    if (g0 == 0.0f) {
        return psi1;
    }
    /* the root v has the sign of -g0; mirrored to v > 0 (c = sg s2, q1 = sg Psi1),
     * Psi (v + w) = v + w q1 with v = c - ha Psi is ha Psi^2 - M Psi + N = 0,
     * M = c + w + ha > 0, N = c + w q1; v > 0 is its smaller root */
    const float sg = (g0 < 0.0f) ? 1.0f : -1.0f;
    const float c = sg * s2;
    const float n = c + (w * (sg * psi1));
    const float m = c + w + ha;
    float disc = (m * m) - (4.0f * ha * n);
    disc = (disc > 0.0f) ? disc : 0.0f;
    const float psi = (2.0f * n) / (m + sqrtf(disc));
    if (!isfinite(psi)) {
        return qc3_f32_psi(s0, s1, s2);
    }
    return sg * fm_clampf(psi, -1.0f, 1.0f);
}

int qc3_f32_init(qc3_f32_t *c, const qc3_f32_cfg_t *cfg, float dt)
{
    if (!isfinite(dt) || !(dt > 0.0f) || !isfinite(cfg->alpha) ||
        !isfinite(cfg->t0) || (cfg->t0 < 0.0f) || (cfg->implicit > 1u) ||
        !isfinite(cfg->kappa) || !(cfg->kappa > 0.0f) ||
        ((cfg->implicit == 1u) && !(cfg->alpha > 0.0f))) {
        return IWIP_EINVAL;
    }
    c->cfg = *cfg;
    c->dt = dt;
    /* k_hold: the last k with k*dt <= t0 as the step evaluates it in float,
     * so the step compares integers (same decisions, no conversion per step) */
    const float kf = cfg->t0 / dt;
    uint32_t k = (kf >= 4.0e9f) ? 4000000000u : (uint32_t)kf;
    while ((k > 0u) && (((float)k * dt) > cfg->t0)) {
        k--;
    }
    while ((k < 4000000000u) && (((float)(k + 1u) * dt) <= cfg->t0)) {
        k++;
    }
    c->k_hold = k;
    c->k2 = cfg->kappa * cfg->kappa;
    c->hak = (dt * cfg->alpha) / c->k2; /* as the step would compute it: same bits */
    qc3_f32_reset(c);
    return IWIP_OK;
}

void qc3_f32_reset(qc3_f32_t *c)
{
    c->k = 0u;
    c->u = 0.0f;
    c->psi = 0.0f;
}

float qc3_f32_step(qc3_f32_t *c, float s0, float s1, float s2, float u_lo, float u_hi)
{
    if (c->k < UINT32_MAX) {
        c->k++;
    }
    {
        const float k = c->cfg.kappa;
        c->psi = (c->cfg.implicit == 1u) ? qc3_f32_psi_implicit(s0, s1 / k, s2 / c->k2, c->hak)
                                         : qc3_f32_psi(s0, s1 / k, s2 / c->k2);
    }
    if (c->k <= c->k_hold) { /* (float)k * dt <= t0 */
        c->u = 0.0f;
        return 0.0f;
    }
    const float u = fm_clampf(c->u - (c->dt * c->cfg.alpha * c->psi), u_lo, u_hi);
    c->u = u;
    return u;
}
