/* ctrl_q31.c - the IWIP control law (fixed point). */
#include "ctrl_q31.h"

#include <string.h>

#include "iwip_err.h"
#include "qmath_q31.h"

/* the fixed-point law's headers are free of the float ones (twin APIs that
 * share only red_mode.h and act_mode.h) */
#if defined(CTRL_F32_H) || defined(RED_F32_H) || defined(ACT_F32_H) || defined(MOM_F32_H) ||     \
    defined(QC3_F32_H) || defined(REFGEN_F32_H)
#error "a q31 header includes a float header"
#endif

int ctrl_q31_init(ctrl_q31_t *c, const ctrl_q31_cfg_t *cfg)
{
    const ctrl_q31_cfg_t k = *cfg;
    if ((k.dt <= 0) || (k.inertia <= 0)) {
        return IWIP_EINVAL;
    }
    int rc = act_q31_init(&c->act, &k.act);
    if (rc == (int)IWIP_OK) {
        rc = red_q31_init(&c->diff, &k.diff);
    }
    if (rc == (int)IWIP_OK) {
        rc = qc3_q31_init(&c->qc, &k.qc);
    }
    if (rc == (int)IWIP_OK) {
        rc = refgen_q31_init(&c->ref, &k.ref);
    }
    if (rc == (int)IWIP_OK) {
        rc = mom_q31_init(&c->mom, &k.mom);
    }
    if (rc != (int)IWIP_OK) {
        return rc;
    }
    c->cfg = k;
    (void)q_gain_make(&c->g_inertia, k.inertia, 31u, 23u, 27u); /* u Q23 -> C2 Q27 */
    ctrl_q31_reset(c, 0);
    return IWIP_OK;
}

void ctrl_q31_reset(ctrl_q31_t *c, int32_t y0)
{
    red_q31_reset(&c->diff, y0, 0, 0);
    qc3_q31_reset(&c->qc);
    mom_q31_reset(&c->mom);
    c->w = 0;
    c->k = 0u;
    memset(&c->tlm, 0, sizeof(c->tlm));
    refgen_q31_eval(&c->ref, 0u, c->ref_next);
}

int32_t ctrl_q31_step(ctrl_q31_t *c, int32_t y, int y_fresh, int32_t w, int w_fresh)
{
    ctrl_q31_tlm_t *tl = &c->tlm;
    const int32_t u_prev = c->qc.u;

    tl->k = c->k;
    if (y_fresh == 0) {
        y = c->diff.z[0];
    }
    tl->y = y;
    tl->z[0] = c->diff.z[0];
    tl->z[1] = c->diff.z[1];
    tl->z[2] = red_q31_accel(&c->diff, u_prev);
    tl->ref[0] = c->ref_next[0];
    tl->ref[1] = c->ref_next[1];
    tl->ref[2] = c->ref_next[2];

    red_q31_step(&c->diff, y, 1, u_prev);

    if (w_fresh != 0) {
        c->w = w;
    }
    const int32_t lean = mom_q31_step(&c->mom, w, w_fresh, tl->ref[1]);

    int32_t *r1 = c->ref_next;
    refgen_q31_eval(&c->ref, c->k + 1u, r1);
    tl->sigma[0] = q_sub(c->diff.z[0], q_add(r1[0], lean));
    tl->sigma[1] = q_sub(c->diff.z[1], r1[1]);
    tl->sigma[2] = q_sub(red_q31_accel(&c->diff, u_prev), r1[2]);

    /* the torque the actuator can give now, as bounds on u */
    int32_t u_lo;
    int32_t u_hi;
    act_q31_u_bounds(&c->act, c->w, &u_lo, &u_hi);
    const int32_t u = qc3_q31_step(&c->qc, tl->sigma[0], tl->sigma[1], tl->sigma[2], u_lo, u_hi);
    const int32_t c2 = q_neg(q_gain(u, &c->g_inertia)); /* Q23 * Q31 -> Q27 */
    tl->psi = c->qc.psi;
    tl->u = u;
    tl->zeta_hat = red_q31_zeta(&c->diff, u_prev);
    tl->c2 = c2;
    tl->cmd = act_q31_command(&c->act, c2, c->w);
    tl->w = c->w;
    tl->wheel_err = c->mom.e;
    tl->lean = lean;
    tl->running = (c->qc.k > c->qc.cfg.k0) ? 1u : 0u;
    /* u at its lower bound is C2 at its upper one */
    tl->sat = (uint8_t)((((tl->running != 0u) && (u <= u_lo)) ? 1u : 0u) |
                        (((tl->running != 0u) && (u >= u_hi)) ? 2u : 0u) | (c->mom.sat ? 4u : 0u));
    if (c->k < UINT32_MAX) {
        c->k++;
    }
    return c2;
}
