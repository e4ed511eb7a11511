/* refgen_f32.c - reference trajectory (float build). */
#include "refgen_f32.h"

#include <math.h>

#include "fmath_f32.h"
#include "iwip_err.h"

#define TWO_PI_F 6.28318530717958647692f

#define TURN_F 4294967296.0f /* 2^32: one turn of the phase accumulator */

int refgen_f32_init(refgen_f32_t *r, const refgen_f32_cfg_t *cfg, float dt)
{
    const refgen_f32_cfg_t *c = cfg;
    if (!isfinite(c->offset) || !isfinite(c->amplitude) || !isfinite(c->freq) ||
        !isfinite(c->phase) || !isfinite(c->step_time) || !isfinite(c->step) ||
        (c->amplitude < 0.0f) || (c->freq < 0.0f) || (c->step_time < 0.0f) || !isfinite(dt) ||
        !(dt > 0.0f) || !((c->freq * dt) < 0.5f) || !((c->step_time / dt) < 4.0e9f)) {
        return IWIP_EINVAL;
    }
    r->cfg = *cfg;
    r->w = TWO_PI_F * cfg->freq;
    /* the products a*w and -a*w*w of refgen_f32_eval, associated as there
     * ((a*w)*cos, ((-a*w)*w)*sin): precomputing them keeps the same bits */
    r->aw = cfg->amplitude * r->w;
    r->maww = -cfg->amplitude * r->w * r->w;
    const float dp = (cfg->freq * dt * TURN_F) + 0.5f; /* < 2^31 */
    r->dphase = (uint32_t)dp;
    {
        float ph = cfg->phase / TWO_PI_F;
        ph -= floorf(ph); /* [0, 1] */
        const float x = ph * TURN_F;
        r->phase0 = (x < TURN_F) ? (uint32_t)x : 0u;
    }
    {
        /* the first k with (float)k * dt >= step_time, as the q31 core's step_k */
        const float kf = floorf(cfg->step_time / dt);
        uint32_t k = (kf > 2.0f) ? ((uint32_t)kf - 2u) : 0u;
        while (!(((float)k * dt) >= cfg->step_time)) {
            k++;
        }
        r->step_k = k;
    }
    return IWIP_OK;
}

void refgen_f32_eval(const refgen_f32_t *r, uint32_t k, float out[3])
{
    const float a = r->cfg.amplitude;
    /* the phase modulo one turn, exactly; its top 24 bits convert to float exactly */
    const uint32_t ph = (r->cfg.freq > 0.0f) ? (r->phase0 + (k * r->dphase)) : r->phase0;
    const uint32_t top = ph >> 8u;
    const float th = (float)top * (TWO_PI_F / 16777216.0f);
    float s;
    float co;
    fm_sincosf(th, &s, &co);
    out[0] = r->cfg.offset + (a * s) +
             (((r->cfg.step != 0.0f) && (k >= r->step_k)) ? r->cfg.step : 0.0f);
    out[1] = r->aw * co;
    out[2] = r->maww * s;
}
