/* motor.c - motor, drive and bearing model (motor.h). */
#include "motor.h"

#include <math.h>

double motor_friction(const motor_params_t *m, double w)
{
    const double coulomb = (m->tc > 0.0) ? m->tc * tanh(w / m->w_s) : 0.0;
    return coulomb + m->b * w + m->cd * w * fabs(w);
}

void motor_eval(const motor_params_t *m, const drive_cmd_t *cmd, double w, motor_out_t *o)
{
    o->i_limit = 0u;
    o->v_limit = 0u;
    if (cmd->kind == ACT_IDEAL) {
        /* a torque source: no current, no voltage, no friction */
        o->tm = cmd->on ? cmd->value : 0.0;
        o->tf = 0.0;
        o->i = 0.0;
        o->v = 0.0;
        return;
    }
    const double emf = m->kt * w;
    o->tf = motor_friction(m, w);
    if (!cmd->on) {
        o->i = 0.0;
        o->v = emf; /* open terminals */
    } else if (cmd->kind == ACT_CURRENT) {
        double i = cmd->value;
        if (i > m->i_max || i < -m->i_max) {
            i = (i > 0.0) ? m->i_max : -m->i_max;
        }
        const double v = m->r * i + emf;
        if (v > m->vbus || v < -m->vbus) {
            o->v = (v > 0.0) ? m->vbus : -m->vbus;
            o->i = (o->v - emf) / m->r;
            o->v_limit = 1u;
        } else {
            o->v = v;
            o->i = i;
        }
    } else {
        o->v = cmd->value * m->vbus;
        o->i = (o->v - emf) / m->r;
    }
    /* at the limit, whoever put it there (the drive's clamp, or a firmware
     * that asks for the limit itself): within 1 % of it */
    o->i_limit = (fabs(o->i) >= MOTOR_AT_LIMIT * m->i_max) ? 1u : 0u;
    o->tm = m->kt * o->i;
}

double motor_duty(const motor_params_t *m, double d, int *clipped)
{
    *clipped = 0;
    if (!(d == d)) {
        return 0.0;
    }
    if (d > 1.0 || d < -1.0) {
        d = (d > 0.0) ? 1.0 : -1.0;
        *clipped = 1;
    }
    if (m->duty_bits == 0u) {
        return d;
    }
    const double levels = ldexp(1.0, (int)m->duty_bits) - 1.0;
    const double q = round(fabs(d) * levels) / levels;
    return (d < 0.0) ? -q : q;
}

double motor_torque_limit(const motor_params_t *m, enum act_kind kind)
{
    if (kind == ACT_IDEAL) {
        return (double)INFINITY;
    }
    const double stall = m->vbus / m->r;
    return m->kt * ((m->i_max < stall) ? m->i_max : stall);
}

double motor_speed_limit(const motor_params_t *m, enum act_kind kind)
{
    return (kind == ACT_IDEAL) ? (double)INFINITY : m->vbus / m->kt;
}
