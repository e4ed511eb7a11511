/* plant.c - IWIP plant model and RK4 integrator. */
#include "plant.h"

#include <math.h>
#include <string.h>

#include "plant_sets.h"

/* The named sets, their values and provenance: plant_sets.h (read by Python too). */
#define PLANT_FIELD(member, key, value) .member = value,
#define PLANT_SET(id) {.name = #id, PLANT_SET_##id(PLANT_FIELD)},
static const plant_params_t k_sets[] = {PLANT_SETS(PLANT_SET)};
#undef PLANT_SET
#undef PLANT_FIELD

const plant_params_t *plant_params_find(const char *name)
{
    for (size_t i = 0; i < sizeof(k_sets) / sizeof(k_sets[0]); i++) {
        if (strcmp(k_sets[i].name, name) == 0) {
            return &k_sets[i];
        }
    }
    return NULL;
}

double pert_eval(const pert_t *p, double t)
{
    switch (p->kind) {
    case PERT_CONSTANT:
        return (t >= p->start) ? p->value : 0.0;
    case PERT_STEP:
        return (t >= p->start) ? p->value : 0.0;
    case PERT_SINE:
        return (t >= p->start) ? p->offset + p->amplitude * sin(2.0 * M_PI * p->freq * t + p->phase)
                               : 0.0;
    case PERT_NONE:
    default:
        return 0.0;
    }
}

void plant_deriv(const plant_params_t *p, const plant_state_t *x, double c1, double c2,
                 plant_state_t *dx)
{
    const double th1dd = (p->mlg * sin(x->th1) + c1 - c2) / p->inertia;
    dx->th1 = x->th1d;
    dx->th1d = th1dd;
    dx->th2 = x->th2d;
    dx->th2d = c2 / p->wheel_inertia - th1dd;
}

static void axpy(plant_state_t *out, const plant_state_t *x, double h, const plant_state_t *d)
{
    out->th1 = x->th1 + h * d->th1;
    out->th1d = x->th1d + h * d->th1d;
    out->th2 = x->th2 + h * d->th2;
    out->th2d = x->th2d + h * d->th2d;
}

void plant_step(const plant_params_t *p, plant_state_t *x, double t, double T, unsigned n,
                const pert_t *pert, double c1_extra, double c2)
{
    if (n == 0u) {
        n = 1u;
    }
    const double h = T / (double)n;
    for (unsigned i = 0; i < n; i++) {
        const double ti = t + (double)i * h;
        const double c1a = pert_eval(pert, ti) + c1_extra;
        const double c1m = pert_eval(pert, ti + 0.5 * h) + c1_extra;
        const double c1b = pert_eval(pert, ti + h) + c1_extra;
        plant_state_t k1, k2, k3, k4, tmp;
        plant_deriv(p, x, c1a, c2, &k1);
        axpy(&tmp, x, 0.5 * h, &k1);
        plant_deriv(p, &tmp, c1m, c2, &k2);
        axpy(&tmp, x, 0.5 * h, &k2);
        plant_deriv(p, &tmp, c1m, c2, &k3);
        axpy(&tmp, x, h, &k3);
        plant_deriv(p, &tmp, c1b, c2, &k4);
        x->th1 += h / 6.0 * (k1.th1 + 2.0 * k2.th1 + 2.0 * k3.th1 + k4.th1);
        x->th1d += h / 6.0 * (k1.th1d + 2.0 * k2.th1d + 2.0 * k3.th1d + k4.th1d);
        x->th2 += h / 6.0 * (k1.th2 + 2.0 * k2.th2 + 2.0 * k3.th2 + k4.th2);
        x->th2d += h / 6.0 * (k1.th2d + 2.0 * k2.th2d + 2.0 * k3.th2d + k4.th2d);
    }
}

double plant_momentum(const plant_params_t *p, const plant_state_t *x)
{
    return (p->inertia + p->wheel_inertia) * x->th1d + p->wheel_inertia * x->th2d;
}

double plant_energy(const plant_params_t *p, const plant_state_t *x)
{
    const double w = x->th1d + x->th2d;
    return 0.5 * p->inertia * x->th1d * x->th1d + 0.5 * p->wheel_inertia * w * w +
           p->mlg * cos(x->th1);
}

/* The state plus the energy integrals, for one RK4 over all of them. */
typedef struct {
    plant_state_t x;
    double e_in, e_cu, e_fr, w_c1;
} aug_t;

static void aug_deriv(const plant_params_t *p, const drive_cmd_t *cmd, const aug_t *a, double c1,
                      aug_t *d, motor_out_t *mo)
{
    motor_eval(&p->motor, cmd, a->x.th2d, mo);
    plant_deriv(p, &a->x, c1, mo->tm - mo->tf, &d->x);
    d->e_in = mo->v * mo->i;
    d->e_cu = p->motor.r * mo->i * mo->i;
    d->e_fr = mo->tf * a->x.th2d;
    d->w_c1 = c1 * a->x.th1d;
}

static void aug_axpy(aug_t *out, const aug_t *a, double h, const aug_t *d)
{
    axpy(&out->x, &a->x, h, &d->x);
    out->e_in = a->e_in + h * d->e_in;
    out->e_cu = a->e_cu + h * d->e_cu;
    out->e_fr = a->e_fr + h * d->e_fr;
    out->w_c1 = a->w_c1 + h * d->w_c1;
}

static double rk4_sum(double y, double h, double k1, double k2, double k3, double k4)
{
    return y + h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
}

void plant_step_drive(const plant_params_t *p, plant_state_t *x, double t, double T, unsigned n,
                      const pert_t *pert, double c1_extra, const drive_cmd_t *cmd,
                      drive_acc_t *acc)
{
    if (n == 0u) {
        n = 1u;
    }
    acc->max_abs_i = 0.0;
    acc->max_abs_tm = 0.0;
    acc->i_limit = 0u;
    acc->v_limit = 0u;
    if (cmd->kind == ACT_IDEAL) {
        /* the paper's plant, bit for bit */
        const double c2 = cmd->on ? cmd->value : 0.0;
        plant_step(p, x, t, T, n, pert, c1_extra, c2);
        motor_eval(&p->motor, cmd, x->th2d, &acc->end);
        acc->max_abs_i = fabs(acc->end.i);
        acc->max_abs_tm = fabs(c2);
        acc->c2_mean = c2;
        return;
    }
    const double h = T / (double)n;
    aug_t a = {*x, acc->e_in, acc->e_cu, acc->e_fr, acc->w_c1};
    double c2_sum = 0.0;
    for (unsigned i = 0; i < n; i++) {
        const double ti = t + (double)i * h;
        const double c1a = pert_eval(pert, ti) + c1_extra;
        const double c1m = pert_eval(pert, ti + 0.5 * h) + c1_extra;
        const double c1b = pert_eval(pert, ti + h) + c1_extra;
        aug_t k1, k2, k3, k4, tmp;
        motor_out_t m1, m2, m3, m4;
        aug_deriv(p, cmd, &a, c1a, &k1, &m1);
        if (m1.i_limit || m1.v_limit) {
            acc->sat_time += h;
        }
        acc->i_limit |= m1.i_limit;
        acc->v_limit |= m1.v_limit;
        aug_axpy(&tmp, &a, 0.5 * h, &k1);
        aug_deriv(p, cmd, &tmp, c1m, &k2, &m2);
        aug_axpy(&tmp, &a, 0.5 * h, &k2);
        aug_deriv(p, cmd, &tmp, c1m, &k3, &m3);
        aug_axpy(&tmp, &a, h, &k3);
        aug_deriv(p, cmd, &tmp, c1b, &k4, &m4);
        c2_sum += ((m1.tm - m1.tf) + 2.0 * (m2.tm - m2.tf) + 2.0 * (m3.tm - m3.tf) +
                   (m4.tm - m4.tf)) / 6.0;
        a.x.th1 = rk4_sum(a.x.th1, h, k1.x.th1, k2.x.th1, k3.x.th1, k4.x.th1);
        a.x.th1d = rk4_sum(a.x.th1d, h, k1.x.th1d, k2.x.th1d, k3.x.th1d, k4.x.th1d);
        a.x.th2 = rk4_sum(a.x.th2, h, k1.x.th2, k2.x.th2, k3.x.th2, k4.x.th2);
        a.x.th2d = rk4_sum(a.x.th2d, h, k1.x.th2d, k2.x.th2d, k3.x.th2d, k4.x.th2d);
        a.e_in = rk4_sum(a.e_in, h, k1.e_in, k2.e_in, k3.e_in, k4.e_in);
        a.e_cu = rk4_sum(a.e_cu, h, k1.e_cu, k2.e_cu, k3.e_cu, k4.e_cu);
        a.e_fr = rk4_sum(a.e_fr, h, k1.e_fr, k2.e_fr, k3.e_fr, k4.e_fr);
        a.w_c1 = rk4_sum(a.w_c1, h, k1.w_c1, k2.w_c1, k3.w_c1, k4.w_c1);
        motor_out_t me;
        motor_eval(&p->motor, cmd, a.x.th2d, &me);
        if (fabs(me.i) > acc->max_abs_i) {
            acc->max_abs_i = fabs(me.i);
        }
        if (fabs(me.tm) > acc->max_abs_tm) {
            acc->max_abs_tm = fabs(me.tm);
        }
        acc->end = me;
    }
    *x = a.x;
    acc->e_in = a.e_in;
    acc->e_cu = a.e_cu;
    acc->e_fr = a.e_fr;
    acc->w_c1 = a.w_c1;
    acc->c2_mean = c2_sum / (double)n;
}
