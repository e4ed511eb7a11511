/* act_f32.c - the firmware's actuator model (float build). */
#include "act_f32.h"

#include <float.h>
#include <math.h>

#include "fmath_f32.h"
#include "iwip_err.h"

/* the smaller of two finite floats (no libm call, as fm_clampf) */
static float min2(float a, float b)
{
    return (a < b) ? a : b;
}

int act_f32_check(const act_f32_cfg_t *cfg)
{
    if (!isfinite(cfg->c2_max) || (cfg->c2_max < 0.0f)) {
        return IWIP_EINVAL;
    }
    if (cfg->mode == (uint8_t)ACT_MODE_TORQUE) {
        return IWIP_OK;
    }
    if ((cfg->mode != (uint8_t)ACT_MODE_CURRENT) && (cfg->mode != (uint8_t)ACT_MODE_DUTY)) {
        return IWIP_EINVAL;
    }
    if (!isfinite(cfg->kt) || !(cfg->kt > 0.0f) || !isfinite(cfg->r) || !(cfg->r > 0.0f) ||
        !isfinite(cfg->vbus) || !(cfg->vbus > 0.0f) || !isfinite(cfg->i_max) ||
        !(cfg->i_max > 0.0f) || !isfinite(cfg->tc) || (cfg->tc < 0.0f) || !isfinite(cfg->b) ||
        (cfg->b < 0.0f) || !isfinite(cfg->w_c) || (cfg->w_c < 0.0f) ||
        ((cfg->tc > 0.0f) && !(cfg->w_c > 0.0f))) {
        return IWIP_EINVAL;
    }
    return IWIP_OK;
}

float act_f32_friction(const act_f32_cfg_t *cfg, float w)
{
    if ((cfg->mode == (uint8_t)ACT_MODE_TORQUE) || !isfinite(w)) {
        return 0.0f;
    }
    const float coulomb = (cfg->tc > 0.0f) ? ((cfg->tc * w) / (fabsf(w) + cfg->w_c)) : 0.0f;
    return coulomb + (cfg->b * w);
}

void act_f32_bounds(const act_f32_cfg_t *cfg, float w, float *lo, float *hi)
{
    const float cap = (cfg->c2_max > 0.0f) ? cfg->c2_max : FLT_MAX;
    if (cfg->mode == (uint8_t)ACT_MODE_TORQUE) {
        *lo = -cap;
        *hi = cap;
        return;
    }
    const float emf = isfinite(w) ? (cfg->kt * w) : 0.0f;
    const float f = act_f32_friction(cfg, w);
    const float i_up = min2((cfg->vbus - emf) / cfg->r, cfg->i_max);
    const float i_dn = min2((cfg->vbus + emf) / cfg->r, cfg->i_max);
    float h = min2((cfg->kt * i_up) - f, cap);
    float l = -min2((cfg->kt * i_dn) + f, cap);
    if (h < l) {
        /* beyond the no-load speed the supply decides, whatever is asked: for
         * w > 0 the current (vbus - Kt w) / R of the upper formula, for w < 0
         * the lower one's */
        if (w > 0.0f) {
            l = h;
        } else {
            h = l;
        }
    }
    *lo = l;
    *hi = h;
}

float act_f32_command(const act_f32_cfg_t *cfg, float c2, float w)
{
    const float tm = c2 + act_f32_friction(cfg, w);
    if (cfg->mode == (uint8_t)ACT_MODE_CURRENT) {
        return tm / cfg->kt;
    }
    if (cfg->mode == (uint8_t)ACT_MODE_DUTY) {
        const float emf = isfinite(w) ? (cfg->kt * w) : 0.0f;
        return fm_clampf((((cfg->r * tm) / cfg->kt) + emf) / cfg->vbus, -1.0f, 1.0f);
    }
    return c2;
}
