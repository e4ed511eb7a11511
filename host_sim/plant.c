/* plant.c - IWIP plant model and RK4 integrator. */
#include "plant.h"

#include <math.h>
#include <string.h>

/* Set A: reaction-wheel pendulum teaching kit (public MATLAB model, unattributed),
 * as docs/plant.md gives them. Motor Kt = Kb = 27.4e-3 N m/A, R = 12.1 Ohm:
 * at 12 V, stall torque Kt*12/R = 27.2 mN m and no-load speed 12/Kb = 438 rad/s.
 * Set B: Cubli 1-D (ETH), public re-implementations; body 3.34e-3 + wheel terms. */
static const plant_params_t k_sets[] = {
    {"A", "reaction-wheel pendulum teaching kit, public MATLAB model (docs/plant.md set A)",
     4.572e-3, 2.495e-5, 0.3549, 27.4e-3 * 12.0 / 12.1, 12.0 / 27.4e-3},
    {"B", "Cubli 1-D, ETH Zurich, public re-implementations (docs/plant.md set B)",
     4.81e-3, 0.57e-3, 0.478, 0.1255, 548.7},
};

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
