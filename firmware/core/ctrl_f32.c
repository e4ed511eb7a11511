/* ctrl_f32.c - the IWIP control law (float build). */
#include "ctrl_f32.h"

#include <math.h>
#include <string.h>

#include "fmath_f32.h"
#include "iwip_err.h"

void ctrl_f32_cfg_default(ctrl_f32_cfg_t *cfg, float dt)
{
    memset(cfg, 0, sizeof(*cfg));
    cfg->dt = dt;
    cfg->inertia = 1.0f;
    cfg->act.mode = (uint8_t)ACT_MODE_TORQUE;
    red_f32_cfg_default(&cfg->diff);
    cfg->qc.kappa = 1.0f;
    cfg->mom.a = 1.0f;
}

int ctrl_f32_init(ctrl_f32_t *c, const ctrl_f32_cfg_t *cfg)
{
    const ctrl_f32_cfg_t k = *cfg;
    if (!isfinite(k.dt) || !(k.dt > 0.0f) || !isfinite(k.inertia) || !(k.inertia > 0.0f)) {
        return IWIP_EINVAL;
    }
    int rc = act_f32_check(&k.act);
    if (rc == (int)IWIP_OK) {
        rc = red_f32_init(&c->diff, &k.diff, k.dt); /* checks model_a too */
    }
    if (rc == (int)IWIP_OK) {
        rc = qc3_f32_init(&c->qc, &k.qc, k.dt);
    }
    if (rc == (int)IWIP_OK) {
        rc = refgen_f32_init(&c->ref, &k.ref, k.dt);
    }
    if (rc == (int)IWIP_OK) {
        rc = mom_f32_init(&c->mom, &k.mom, k.dt);
    }
    if (rc != (int)IWIP_OK) {
        return rc;
    }
    c->cfg = k;
    c->inv_inertia = 1.0f / k.inertia;
    ctrl_f32_reset(c, 0.0f);
    return IWIP_OK;
}

void ctrl_f32_reset(ctrl_f32_t *c, float y0)
{
    red_f32_reset(&c->diff, isfinite(y0) ? y0 : 0.0f, 0.0f, 0.0f);
    qc3_f32_reset(&c->qc);
    mom_f32_reset(&c->mom);
    c->w = 0.0f;
    c->k = 0u;
    memset(&c->tlm, 0, sizeof(c->tlm));
    refgen_f32_eval(&c->ref, 0u, c->ref_next);
}

float ctrl_f32_step(ctrl_f32_t *c, float y, int y_fresh, float w, int w_fresh)
{
    ctrl_f32_tlm_t *tl = &c->tlm;
    const float dt = c->cfg.dt;
    const float u_prev = c->qc.u;

    tl->t = (float)c->k * dt;
    if ((y_fresh == 0) || (isfinite(y) == 0)) {
        y = c->diff.z[0];
    }
    tl->y = y;
    tl->z[0] = c->diff.z[0];
    tl->z[1] = c->diff.z[1];
    tl->z[2] = red_f32_accel(&c->diff, u_prev);
    /* ref(t_k) was computed as ref(t_{k+1}) by the previous step */
    tl->ref[0] = c->ref_next[0];
    tl->ref[1] = c->ref_next[1];
    tl->ref[2] = c->ref_next[2];

    red_f32_step(&c->diff, y, 1, u_prev);

    int w_ok = 0;
    if ((w_fresh != 0) && (isfinite(w) != 0)) {
        w_ok = 1;
        c->w = w;
    }
    const float lean = mom_f32_step(&c->mom, w, w_ok, tl->ref[1]);

    float *r1 = c->ref_next;
    refgen_f32_eval(&c->ref, c->k + 1u, r1);
    tl->sigma[0] = c->diff.z[0] - (r1[0] + lean);
    tl->sigma[1] = c->diff.z[1] - r1[1];
    tl->sigma[2] = red_f32_accel(&c->diff, u_prev) - r1[2];

    /* the torque the actuator can give now, as bounds on u = -C2 / I */
    float c2_lo;
    float c2_hi;
    act_f32_bounds(&c->cfg.act, c->w, &c2_lo, &c2_hi);
    const float u = qc3_f32_step(&c->qc, tl->sigma[0], tl->sigma[1], tl->sigma[2],
                                 -c2_hi * c->inv_inertia, -c2_lo * c->inv_inertia);
    /* within the bounds (u is; this removes the rounding of -I u); 0 while u is
     * held at 0 in the warm-up, as the q31 core, even where 0 is out of bounds */
    const float c2 = (c->qc.k > c->qc.k_hold) ? fm_clampf(-c->cfg.inertia * u, c2_lo, c2_hi)
                                              : 0.0f;
    tl->psi = c->qc.psi;
    tl->u = u;
    tl->zeta_hat = red_f32_zeta(&c->diff, u_prev);
    tl->c2 = c2;
    tl->cmd = act_f32_command(&c->cfg.act, c2, c->w);
    tl->w = c->w;
    tl->wheel_err = c->mom.e;
    tl->lean = lean;
    tl->running = (c->qc.k > c->qc.k_hold) ? 1u : 0u; /* qc.k * dt > t0 */
    tl->sat = (uint8_t)(act_f32_sat_bits(tl->running, c2, c2_lo, c2_hi) | (c->mom.sat ? 4u : 0u));
    if (c->k < UINT32_MAX) {
        c->k++;
    }
    return c2;
}
