/* act_q31.c - the firmware's actuator model (fixed point). */
#include "act_q31.h"

#include "iwip_err.h"

int act_q31_init(act_q31_t *a, const act_q31_cfg_t *cfg)
{
    const act_q31_cfg_t *c = cfg;
    if ((c->a_cap < 0) || ((c->mode != (uint8_t)ACT_MODE_TORQUE) &&
                           (c->mode != (uint8_t)ACT_MODE_CURRENT) &&
                           (c->mode != (uint8_t)ACT_MODE_DUTY))) {
        return IWIP_EINVAL;
    }
    if ((c->mode != (uint8_t)ACT_MODE_TORQUE) &&
        ((c->a_lim <= 0) || (c->a0 <= 0) || (c->a1 < 0) || (c->inv_kt <= 0) || (c->d_c2 < 0) ||
         (c->d_w < 0) || (c->tc < 0) || (c->b < 0) || (c->w_c < 0) ||
         ((c->tc > 0) && (c->w_c <= 0)) || (c->inv_i <= 0))) {
        return IWIP_EINVAL;
    }
    a->cfg = *cfg;
    int bad = q_gain_make(&a->g_a1, c->a1, 23u, (unsigned)ACT_Q31_W_FRAC, 21u);
    bad |= q_gain_make(&a->g_b, c->b, 40u, (unsigned)ACT_Q31_W_FRAC, 27u);
    bad |= q_gain_make(&a->g_inv_i, c->inv_i, 15u, 27u, 23u);
    if (c->tc > 0) {
        bad |= q_sgk_make(&a->k_tc, c->tc, 27u, c->w_c, (unsigned)ACT_Q31_W_FRAC, 27u);
    }
    bad |= q_gain_make(&a->g_i, c->inv_kt, 23u, 27u, (unsigned)ACT_Q31_I_FRAC);
    bad |= q_gain_make(&a->g_dc2, c->d_c2, 23u, 27u, (unsigned)ACT_Q31_D_FRAC);
    bad |= q_gain_make(&a->g_dw, c->d_w, 31u, (unsigned)ACT_Q31_W_FRAC, (unsigned)ACT_Q31_D_FRAC);
    return (bad != 0) ? IWIP_EINVAL : IWIP_OK;
}

static int32_t min32(int32_t a, int32_t b)
{
    return (a < b) ? a : b;
}

/* Q21 -> Q23, saturated (32-bit only) */
static int32_t shl2_sat(int32_t x)
{
    const int32_t lim = q_asr32(INT32_MAX, 2u);
    return (x > lim) ? INT32_MAX : (x < (-lim - 1)) ? INT32_MIN : q_u2s((uint32_t)x << 2);
}

int32_t act_q31_friction(const act_q31_t *a, int32_t w)
{
    const act_q31_cfg_t *c = &a->cfg;
    if (c->mode == (uint8_t)ACT_MODE_TORQUE) {
        return 0;
    }
    int32_t f = 0;
    if (c->tc > 0) {
        const int32_t m = q_sgk(q_absu(w), &a->k_tc);
        f = (w < 0) ? q_neg(m) : m;
    }
    return q_add(f, q_gain(w, &a->g_b));
}

void act_q31_u_bounds(const act_q31_t *a, int32_t w, int32_t *lo, int32_t *hi)
{
    const act_q31_cfg_t *c = &a->cfg;
    const int32_t cap = (c->a_cap > 0) ? c->a_cap : INT32_MAX;
    if (c->mode == (uint8_t)ACT_MODE_TORQUE) {
        *lo = -cap;
        *hi = cap;
        return;
    }
    /* u = -C2 / I with C2 = the motor torque less f: the motor's bounds + f / I,
     * formed in Q10.21 (a0 +- a1 w reaches past +-256 beyond the no-load speed)
     * and saturated back to Q8.23 */
    const int32_t t = q_gain(w, &a->g_a1);
    const int32_t fu = q_asr32(q_gain(act_q31_friction(a, w), &a->g_inv_i), 2u);
    const int32_t lim = q_asr32(c->a_lim, 2u);
    const int32_t a0 = q_asr32(c->a0, 2u);
    const int32_t cap21 = q_asr32(cap, 2u);
    int32_t h = min32(q_add(min32(lim, q_add(a0, t)), fu), cap21);
    int32_t l = q_neg(min32(q_sub(min32(lim, q_sub(a0, t)), fu), cap21));
    if (l > h) {
        /* crossed beyond the no-load speed: the supply decides (act_f32.h); for
         * w > 0 the C2 upper bound, which is the bound on u from below */
        if (w > 0) {
            h = l;
        } else {
            l = h;
        }
    }
    *lo = shl2_sat(l);
    *hi = shl2_sat(h);
}

int32_t act_q31_command(const act_q31_t *a, int32_t c2, int32_t w)
{
    if (a->cfg.mode == (uint8_t)ACT_MODE_TORQUE) {
        return c2;
    }
    const int32_t tm = q_add(c2, act_q31_friction(a, w));
    if (a->cfg.mode == (uint8_t)ACT_MODE_CURRENT) {
        return q_gain(tm, &a->g_i);
    }
    const int32_t d = q_add(q_gain(tm, &a->g_dc2), q_gain(w, &a->g_dw));
    return q_clamp(d, -Q_ONE30, Q_ONE30);
}
