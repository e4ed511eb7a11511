/* lqg_f32.c - the LQG yardstick (lqg_f32.h). */
#include "lqg_f32.h"

#include <math.h>
#include <stdbool.h>
#include <string.h>

#include "fmath_f32.h"
#include "iwip_err.h"

#define NX 4u
#define SERIES_TERMS 16u

/* the continuous model: A x + B v (lqg_f32.h) */
static void model(const lqg_f32_cfg_t *cfg, float a[NX][NX], float b[NX])
{
    const float ma = cfg->model_a;
    (void)memset(a, 0, sizeof(float) * NX * NX);
    a[0][1] = 1.0f;
    a[1][0] = ma;
    a[1][3] = 1.0f;
    a[2][0] = -ma;
    a[2][3] = -1.0f;
    b[0] = 0.0f;
    b[1] = -1.0f / cfg->inertia;
    b[2] = (1.0f / cfg->inertia) + (1.0f / cfg->wheel_inertia);
    b[3] = 0.0f;
}

/* Ad = exp(A dt), Bd = int_0^dt exp(A s) ds B of the model (lqg_f32.h) */
static void discretise(const lqg_f32_cfg_t *cfg, float ad[NX][NX], float bd[NX])
{
    /* Ad = sum (A dt)^n / n!, Bd = sum A^n dt^(n+1) / (n+1)! B, in double: at
     * 5 ms |A dt| is about 0.05, so 16 terms are exact to the last bit */
    float af[NX][NX];
    float bf[NX];
    model(cfg, af, bf);
    double term[NX][NX];
    double sum_a[NX][NX];
    double sum_g[NX][NX]; /* int_0^dt exp(A s) ds */
    const double dt = (double)cfg->dt;
    for (unsigned i = 0u; i < NX; i++) {
        for (unsigned j = 0u; j < NX; j++) {
            term[i][j] = (i == j) ? 1.0 : 0.0;
            sum_a[i][j] = term[i][j];
            sum_g[i][j] = term[i][j] * dt;
        }
    }
    for (unsigned n = 1u; n < SERIES_TERMS; n++) {
        double next[NX][NX];
        for (unsigned i = 0u; i < NX; i++) {
            for (unsigned j = 0u; j < NX; j++) {
                double s = 0.0;
                for (unsigned l = 0u; l < NX; l++) {
                    s += term[i][l] * (double)af[l][j];
                }
                next[i][j] = s * dt / (double)n; /* (A dt)^n / n! */
            }
        }
        for (unsigned i = 0u; i < NX; i++) {
            for (unsigned j = 0u; j < NX; j++) {
                term[i][j] = next[i][j];
                sum_a[i][j] += term[i][j];
                sum_g[i][j] += term[i][j] * dt / ((double)n + 1.0);
            }
        }
    }
    for (unsigned i = 0u; i < NX; i++) {
        double s = 0.0;
        for (unsigned j = 0u; j < NX; j++) {
            ad[i][j] = (float)sum_a[i][j];
            s += sum_g[i][j] * (double)bf[j];
        }
        bd[i] = (float)s;
    }
}

int lqg_f32_init(lqg_f32_t *c, const lqg_f32_cfg_t *cfg)
{
    bool ok = isfinite(cfg->dt) && (cfg->dt > 0.0f) && isfinite(cfg->inertia) &&
             (cfg->inertia > 0.0f) && isfinite(cfg->wheel_inertia) &&
             (cfg->wheel_inertia > 0.0f) && isfinite(cfg->model_a) && isfinite(cfg->t0) &&
             (cfg->t0 >= 0.0f) && isfinite(cfg->kd);
    for (unsigned i = 0u; i < 3u; i++) {
        ok = ok && (isfinite(cfg->k[i]) != 0);
    }
    for (unsigned i = 0u; i < NX; i++) {
        ok = ok && (isfinite(cfg->m[i][0]) != 0) && (isfinite(cfg->m[i][1]) != 0);
    }
    if (!ok || (act_f32_check(&cfg->act) != (int)IWIP_OK)) {
        return IWIP_EINVAL;
    }
    (void)memset(c, 0, sizeof(*c));
    if (refgen_f32_init(&c->ref, &cfg->ref, cfg->dt) != (int)IWIP_OK) {
        return IWIP_EINVAL;
    }
    c->cfg = *cfg;
    discretise(cfg, c->ad, c->bd);
    /* t0 in whole periods, as the HOSM's warm-up (qc3_f32) */
    c->k_hold = (uint32_t)lroundf(cfg->t0 / cfg->dt);
    lqg_f32_reset(c, 0.0f);
    return IWIP_OK;
}

void lqg_f32_reset(lqg_f32_t *c, float y0)
{
    float r[3];
    refgen_f32_eval(&c->ref, 0u, r);
    (void)memset(c->x, 0, sizeof(c->x));
    c->x[0] = isfinite(y0) ? (y0 - r[0]) : 0.0f;
    c->w = 0.0f;
    c->w_ref = 0.0f;
    c->k = 0u;
    (void)memset(&c->tlm, 0, sizeof(c->tlm));
}

float lqg_f32_step(lqg_f32_t *c, float y, float w)
{
    const lqg_f32_cfg_t *g = &c->cfg;
    lqg_f32_tlm_t *tl = &c->tlm;
    const float t = (float)c->k * g->dt;
    float r[3];
    refgen_f32_eval(&c->ref, c->k, r);
    const float c2_ff = (g->model_a * g->inertia * fm_sinf(r[0])) - (g->inertia * r[2]);

    /* the measurement update, per available measurement */
    float xf[NX];
    (void)memcpy(xf, c->x, sizeof(xf));
    const int y_ok = isfinite(y);
    const int w_ok = isfinite(w);
    if (w_ok != 0) {
        c->w = w;
    }
    const float inn_e = (y_ok != 0) ? ((y - r[0]) - c->x[0]) : 0.0f;
    const float inn_w = (w_ok != 0) ? ((w - c->w_ref) - c->x[2]) : 0.0f;
    for (unsigned i = 0u; i < NX; i++) {
        xf[i] += (g->m[i][0] * inn_e) + (g->m[i][1] * inn_w);
    }

    /* the control, within the drive's bounds at this wheel speed */
    const float v = -((g->k[0] * xf[0]) + (g->k[1] * xf[1]) + (g->k[2] * xf[2])) +
                    (g->kd * g->inertia * xf[3]);
    float lo;
    float hi;
    act_f32_bounds(&g->act, c->w, &lo, &hi);
    const uint8_t running = (c->k > c->k_hold) ? 1u : 0u;
    float c2 = 0.0f;
    if (running != 0u) {
        c2 = fm_clampf(c2_ff + v, lo, hi);
    }

    /* the prediction with the torque applied */
    const float va = c2 - c2_ff;
    for (unsigned i = 0u; i < NX; i++) {
        float s = c->bd[i] * va;
        for (unsigned j = 0u; j < NX; j++) {
            s += c->ad[i][j] * xf[j];
        }
        c->x[i] = s;
    }
    /* w_ref over the period: w_ref' = C2_ff / i2 - r'' (rectangle) */
    c->w_ref += g->dt * ((c2_ff / g->wheel_inertia) - r[2]);

    tl->t = t;
    tl->y = (y_ok != 0) ? y : (xf[0] + r[0]);
    tl->ref[0] = r[0];
    tl->ref[1] = r[1];
    tl->ref[2] = r[2];
    (void)memcpy(tl->x, xf, sizeof(tl->x));
    tl->c2_ff = c2_ff;
    tl->c2 = c2;
    tl->cmd = act_f32_command(&g->act, c2, c->w);
    tl->w = c->w;
    tl->w_ref = c->w_ref;
    tl->running = running;
    tl->sat = act_f32_sat_bits(running, c2, lo, hi);
    if (c->k < UINT32_MAX) {
        c->k++;
    }
    return c2;
}
