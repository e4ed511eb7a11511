/* sta_f32.c - the super-twisting yardstick (sta_f32.h). */
#include "sta_f32.h"

#include <math.h>
#include <stdbool.h>
#include <string.h>

#include "fmath_f32.h"
#include "iwip_err.h"

int sta_f32_init(sta_f32_t *c, const sta_f32_cfg_t *cfg)
{
    const float pos[] = {cfg->dt, cfg->inertia, cfg->c, cfg->k1, cfg->k2, cfg->L, cfg->l0,
                         cfg->l1};
    bool ok = (isfinite(cfg->model_a) != 0) && (isfinite(cfg->t0) != 0) && (cfg->t0 >= 0.0f) &&
              (cfg->substeps >= 1u);
    for (unsigned i = 0u; i < (sizeof(pos) / sizeof(pos[0])); i++) {
        ok = ok && (isfinite(pos[i]) != 0) && (pos[i] > 0.0f);
    }
    if (!ok || (act_f32_check(&cfg->act) != (int)IWIP_OK)) {
        return IWIP_EINVAL;
    }
    (void)memset(c, 0, sizeof(*c));
    const sta_f32_cfg_t k = *cfg;
    if ((refgen_f32_init(&c->ref, &k.ref, k.dt) != (int)IWIP_OK) ||
        (mom_f32_init(&c->mom, &k.mom, k.dt) != (int)IWIP_OK)) {
        return IWIP_EINVAL;
    }
    c->cfg = k;
    c->k_hold = (uint32_t)lroundf(k.t0 / k.dt);
    sta_f32_reset(c, 0.0f);
    return IWIP_OK;
}

void sta_f32_reset(sta_f32_t *c, float y0)
{
    float r[3];
    refgen_f32_eval(&c->ref, 0u, r);
    c->y = (isfinite(y0) != 0) ? y0 : 0.0f;
    c->z[0] = c->y - r[0];
    c->z[1] = 0.0f;
    c->q = 0.0f;
    c->w = 0.0f;
    c->k = 0u;
    mom_f32_reset(&c->mom);
    (void)memset(&c->tlm, 0, sizeof(c->tlm));
}

float sta_f32_step(sta_f32_t *c, float y, float w)
{
    const sta_f32_cfg_t *g = &c->cfg;
    sta_f32_tlm_t *tl = &c->tlm;
    const float t = (float)c->k * g->dt;
    float r[3];
    refgen_f32_eval(&c->ref, c->k, r);
    if (isfinite(w) != 0) {
        c->w = w;
    }
    const float lean = mom_f32_step(&c->mom, w, 1, r[1]); /* a NaN w: none */
    const int fresh = isfinite(y);
    if (fresh != 0) {
        c->y = y;
    }

    /* the differentiator on e = y - (r + lean); a missing sample: prediction */
    const float h = g->dt / (float)g->substeps;
    const float e = c->y - (r[0] + lean);
    const float sl = sqrtf(g->L);
    for (uint16_t i = 0u; i < g->substeps; i++) {
        const float d = c->z[0] - e;
        const float corr0 = (fresh != 0) ? (-g->l1 * sl * fm_sqrtabs(d) * fm_sg(d, 0.0f)) : 0.0f;
        const float corr1 = (fresh != 0) ? (-g->l0 * g->L * fm_sg(d, 0.0f)) : 0.0f;
        c->z[0] += h * (corr0 + c->z[1]);
        c->z[1] += h * corr1;
    }
    if (fresh == 0) {
        c->y = c->z[0] + r[0] + lean; /* the prediction stands for the sample */
    }

    const float s = c->z[1] + (g->c * c->z[0]);
    const float v = (-g->k1 * fm_sqrtabs(s) * fm_sg(s, 0.0f)) + c->q;
    float lo;
    float hi;
    act_f32_bounds(&g->act, c->w, &lo, &hi);
    const uint8_t running = (c->k > c->k_hold) ? 1u : 0u;
    float c2 = 0.0f;
    if (running != 0u) {
        const float want = g->inertia * (((g->model_a * fm_sinf(c->y)) - r[2]) +
                                         (g->c * c->z[1]) - v);
        c2 = fm_clampf(want, lo, hi);
        /* q integrates unless C2 is held at the bound q's step would push it past
         * (a larger q means a smaller C2) */
        const float dq = -g->k2 * fm_sg(s, 0.0f) * g->dt;
        const bool wind = ((dq > 0.0f) && (c2 <= lo)) || ((dq < 0.0f) && (c2 >= hi));
        if (!wind) {
            c->q += dq;
        }
    }

    tl->t = t;
    tl->y = c->y;
    tl->ref[0] = r[0];
    tl->ref[1] = r[1];
    tl->ref[2] = r[2];
    tl->z[0] = c->z[0];
    tl->z[1] = c->z[1];
    tl->s = s;
    tl->v = v;
    tl->c2 = c2;
    tl->cmd = act_f32_command(&g->act, c2, c->w);
    tl->w = c->w;
    tl->lean = lean;
    tl->wheel_err = c->mom.e;
    tl->running = running;
    tl->sat = (uint8_t)(act_f32_sat_bits(running, c2, lo, hi) | (c->mom.sat ? 4u : 0u));
    if (c->k < UINT32_MAX) {
        c->k++;
    }
    return c2;
}
