/* ctrl_q31_cfg.c - float config -> Q-format config, and float <-> Q helpers.
 * Host / init-time only: this is the one q31 file that uses float/double. */
#include <math.h>
#include <string.h>

#include "ctrl_q31_cfg.h"
#include "iwip_err.h"

int32_t ctrl_q31_from_double(double x, unsigned frac)
{
    const double v = ldexp(x, (int)frac);
    if (!(v == v)) {
        return 0;
    }
    if (v >= 2147483647.0) {
        return INT32_MAX;
    }
    if (v <= -2147483648.0) {
        return INT32_MIN;
    }
    return (int32_t)llround(v);
}

double ctrl_q31_to_double(int32_t raw, unsigned frac)
{
    return ldexp((double)raw, -(int)frac);
}

/* round(x 2^frac) into *out; fails if x is non-finite or does not fit (or,
 * with pos, is not > 0 after rounding). */
static int fit(double x, unsigned frac, int32_t *out, int pos)
{
    if (!isfinite(x)) {
        return -1;
    }
    const double v = ldexp(x, (int)frac);
    if (!((v < 2147483647.0) && (v > -2147483648.0))) {
        return -1;
    }
    *out = (int32_t)llround(v);
    if (pos && (*out <= 0)) {
        return -1;
    }
    return 0;
}

static int finite_pos(float x)
{
    return isfinite(x) && (x > 0.0f);
}

int ctrl_q31_cfg_from_f32(ctrl_q31_cfg_t *q, const ctrl_f32_cfg_t *f)
{
    const red_f32_cfg_t *d = &f->diff;
    ctrl_q31_cfg_t o;
    memset(&o, 0, sizeof(o));
    /* the float checks of ctrl_f32_init / red_f32_init / qc3 / refgen */
    const mom_f32_cfg_t *m = &f->mom;
    if ((act_f32_check(&f->act) != (int)IWIP_OK) || !isfinite(m->k_ff) || (m->k_ff < 0.0f) ||
        !isfinite(m->kp) || (m->kp < 0.0f) || !isfinite(m->ki) || (m->ki < 0.0f) ||
        !isfinite(m->a) || !(m->a > 0.0f) || (m->a > 1.0f) || !isfinite(m->lean_max) ||
        (m->lean_max < 0.0f) || !isfinite(m->e_on) || (m->e_on < 0.0f)) {
        return IWIP_EINVAL;
    }
    if (!finite_pos(f->dt) || !finite_pos(f->inertia) || !isfinite(d->model_a) ||
        !finite_pos(d->L) || !finite_pos(d->lambda0) ||
        !finite_pos(d->lambda1) || !finite_pos(d->lambda2) || !isfinite(d->eps) ||
        (d->eps < 0.0f) || (d->substeps == 0u) ||
        ((d->mode != RED_MODE_PLAIN) && (d->mode != RED_MODE_OBSERVER)) ||
        (d->filter != 0u) /* filtering differentiator: float build only */ ||
        (d->disc != 0u) /* the implicit differentiator: float build only */ ||
        (f->qc.implicit > 1u) || !isfinite(f->qc.kappa) || !(f->qc.kappa > 0.0f) ||
        !isfinite(f->qc.alpha) || !isfinite(f->qc.t0) || (f->qc.t0 < 0.0f) ||
        !isfinite(f->ref.offset) || !isfinite(f->ref.amplitude) || !isfinite(f->ref.freq) ||
        !isfinite(f->ref.phase) || !isfinite(f->ref.step_time) || !isfinite(f->ref.step) ||
        (f->ref.amplitude < 0.0f) || (f->ref.freq < 0.0f) || (f->ref.step_time < 0.0f)) {
        return IWIP_EINVAL;
    }
    const double dt = f->dt;
    const double tau = dt / (double)d->substeps;
    const double L = d->L;
    int bad = 0;
    bad |= fit(dt, 31u, &o.dt, 1);
    bad |= fit(f->inertia, CTRL_Q31_INERTIA_FRAC, &o.inertia, 1);
    {
        /* the actuator in u = -C2 / I units (act_q31.h) */
        const act_f32_cfg_t *a = &f->act;
        const double in = f->inertia;
        o.act.mode = a->mode;
        bad |= fit((double)a->c2_max / in, RED_Q31_ACC_FRAC, &o.act.a_cap, 0);
        if (a->mode != (uint8_t)ACT_MODE_TORQUE) {
            const double kt = a->kt;
            const double r = a->r;
            const double vb = a->vbus;
            bad |= fit(kt * (double)a->i_max / in, RED_Q31_ACC_FRAC, &o.act.a_lim, 1);
            /* a0 only matters below a_lim: saturate it rather than refuse */
            bad |= fit(fmin(kt * vb / (r * in), 255.0), RED_Q31_ACC_FRAC, &o.act.a0, 1);
            bad |= fit(kt * kt / (r * in), RED_Q31_ACC_FRAC, &o.act.a1, 0);
            bad |= fit(1.0 / kt, RED_Q31_ACC_FRAC, &o.act.inv_kt, 1);
            bad |= fit(r / (kt * vb), RED_Q31_ACC_FRAC, &o.act.d_c2, 0);
            bad |= fit(kt / vb, 31u, &o.act.d_w, 0);
            bad |= fit(a->tc, CTRL_Q31_C2_FRAC, &o.act.tc, 0);
            bad |= fit(a->b, 40u, &o.act.b, 0);
            bad |= fit(a->w_c, ACT_Q31_W_FRAC, &o.act.w_c, 0);
            bad |= fit(1.0 / in, 15u, &o.act.inv_i, 1);
        }
    }
    bad |= fit(m->k_ff, 15u, &o.mom.k_ff, 0);
    bad |= fit(m->kp, 31u, &o.mom.kp, 0);
    bad |= fit((double)m->ki * dt, 40u, &o.mom.kidt, 0);
    bad |= fit(m->a, 30u, &o.mom.a, 1);
    bad |= fit(m->lean_max, RED_Q31_ANG_FRAC, &o.mom.lean_max, 0);
    bad |= fit(m->e_on, MOM_Q31_W_FRAC, &o.mom.e_on, 0);

    bad |= fit(tau, 31u, &o.diff.tau, 1);
    bad |= fit(0.5 * tau * tau, 44u, &o.diff.half_tau2, 0);
    bad |= fit((double)d->lambda2 * cbrt(L), RED_Q31_ACC_FRAC, &o.diff.l13, 1);
    bad |= fit((double)d->lambda1 * sqrt(L), RED_Q31_ACC_FRAC, &o.diff.l12, 1);
    bad |= fit(tau * (double)d->lambda0 * L, 27u, &o.diff.tl1, 1);
    bad |= fit(d->eps, RED_Q31_ANG_FRAC, &o.diff.eps_ang, 0);
    bad |= fit(d->eps, RED_Q31_RATE_FRAC, &o.diff.eps_rate, 0);
    bad |= fit(d->eps, 26u, &o.diff.eps_acc, 0);
    o.diff.substeps = d->substeps;
    o.diff.taylor = d->taylor;
    o.diff.mode = d->mode;
    bad |= fit(d->model_a, RED_Q31_ACC_FRAC, &o.diff.model_a, 0);
    o.diff.filter = 0u;

    bad |= fit(dt * (double)f->qc.alpha, RED_Q31_ACC_FRAC, &o.qc.dta, 0);
    {
        const double ik = 1.0 / (double)f->qc.kappa;
        o.qc.implicit = f->qc.implicit;
        o.qc.scaled = (f->qc.kappa != 1.0f) ? 1u : 0u;
        bad |= fit(ik, 27u, &o.qc.ik, 1);
        bad |= fit(ik * ik, 24u, &o.qc.ik2, 1);
        bad |= fit(dt * (double)f->qc.alpha * ik * ik, RED_Q31_ACC_FRAC, &o.qc.hak,
                   f->qc.implicit);
        if ((f->qc.implicit != 0u) && (o.qc.hak >= 0x40000000)) {
            bad = 1;
        }
    }
    {
        /* k0 = the last k with (float)k * dt <= t0, exactly as qc3_f32_step tests it */
        double kk = floor((double)f->qc.t0 / dt);
        if (kk > 4.0e9) {
            return IWIP_EINVAL;
        }
        uint32_t k0 = (kk > 2.0) ? ((uint32_t)kk - 2u) : 0u;
        while (((float)(k0 + 1u) * f->dt) <= f->qc.t0) {
            k0++;
        }
        o.qc.k0 = k0;
    }

    const double w = 6.28318530717958647692 * (double)f->ref.freq;
    bad |= fit(f->ref.offset, RED_Q31_ANG_FRAC, &o.ref.offset, 0);
    bad |= fit(f->ref.amplitude, RED_Q31_ANG_FRAC, &o.ref.amplitude, 0);
    bad |= fit((double)f->ref.amplitude * w, RED_Q31_RATE_FRAC, &o.ref.amp_w, 0);
    bad |= fit((double)f->ref.amplitude * w * w, RED_Q31_ACC_FRAC, &o.ref.amp_w2, 0);
    {
        const double turns = (double)f->ref.freq * dt; /* per sample */
        if (!(turns < 0.5)) {
            return IWIP_EINVAL;
        }
        o.ref.dphase = (uint32_t)llround(ldexp(turns, 32));
        double ph = fmod((double)f->ref.phase / 6.28318530717958647692, 1.0);
        if (ph < 0.0) {
            ph += 1.0;
        }
        o.ref.phase0 = (uint32_t)(llround(ldexp(ph, 32)) & 0xFFFFFFFFll);
    }
    bad |= fit(f->ref.step, RED_Q31_ANG_FRAC, &o.ref.step, 0);
    {
        /* first k with (float)k * dt >= step_time, as refgen_f32_eval tests it */
        double kk = floor((double)f->ref.step_time / dt);
        if (kk > 4.0e9) {
            return IWIP_EINVAL;
        }
        uint32_t ks = (kk > 2.0) ? ((uint32_t)kk - 2u) : 0u;
        while (!(((float)ks * f->dt) >= f->ref.step_time)) {
            ks++;
        }
        o.ref.step_k = ks;
    }
    if (bad) {
        return IWIP_EINVAL;
    }
    *q = o;
    return IWIP_OK;
}
