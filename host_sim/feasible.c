/* feasible.c - the actuator demand of a scenario (feasible.h). */
#include "feasible.h"

#include <math.h>

#define DEG (M_PI / 180.0)

/* the calibration's reference r, r', r'' at t (refgen_f32.h, in double) */
static void reference(const calib_t *c, double t, double r[3])
{
    const double a = c->amplitude_deg * DEG, w = 2.0 * M_PI / c->period_s;
    const double ph = w * t + c->phase_deg * DEG;
    r[0] = c->offset_deg * DEG + a * sin(ph) + ((t >= c->step_time_s) ? c->step_deg * DEG : 0.0);
    r[1] = a * w * cos(ph);
    r[2] = -a * w * w * sin(ph);
}

void feasible_compute(const scenario_t *s, const plant_truth_t *t, feasible_t *f)
{
    const plant_params_t *p = &t->p;
    const calib_t *c = &s->calib.c;
    /* one sample per period: the trapezoid's error is ~ (h W)^2 / 12 relative on
     * a sine (1e-5 at 3 s) and half a sample at a jump; at te/10 a 600 s run
     * took 1.6 s to start in the vcan guest */
    const double h = s->te;
    const long n = lround(s->duration / h);
    double r[3];
    reference(c, 0.0, r);
    const double i_tot = p->inertia + p->wheel_inertia;
    double mom = i_tot * r[1] + p->wheel_inertia * s->th2d_0;
    double g_prev = p->mlg * sin(r[0]) + pert_eval(&s->pert, 0.0);
    double tq = 0.0, ws = 0.0;
    for (long k = 0; k <= n; k++) {
        const double tk = (double)k * h;
        reference(c, tk, r);
        const double g = p->mlg * sin(r[0]) + pert_eval(&s->pert, tk);
        if (k > 0) {
            mom += 0.5 * h * (g + g_prev); /* trapezoid */
        }
        g_prev = g;
        const double w = (mom - i_tot * r[1]) / p->wheel_inertia;
        double c2 = g - p->inertia * r[2];
        if (s->actuator != ACT_IDEAL) {
            c2 += motor_friction(&p->motor, w);
        }
        tq = fmax(tq, fabs(c2));
        ws = fmax(ws, fabs(w));
    }
    f->torque_nm = tq;
    f->wheel_speed_rad_s = ws;
    f->torque_limit_nm = motor_torque_limit(&p->motor, s->actuator);
    f->speed_limit_rad_s = motor_speed_limit(&p->motor, s->actuator);
}

void feasible_print(FILE *out, const feasible_t *f)
{
    fprintf(out, "needs (physics)   %.4g N m, wheel %.4g rad/s", f->torque_nm, f->wheel_speed_rad_s);
    if (isinf(f->torque_limit_nm)) {
        fprintf(out, " (ideal drive: no limit)\n");
        return;
    }
    const int t_ok = f->torque_nm <= f->torque_limit_nm;
    const int w_ok = f->wheel_speed_rad_s <= 0.8 * f->speed_limit_rad_s;
    fprintf(out, "; limits %.4g N m, %.4g rad/s (80 %%: %.4g): %s\n", f->torque_limit_nm,
            f->speed_limit_rad_s, 0.8 * f->speed_limit_rad_s,
            (t_ok && w_ok) ? "feasible"
            : !t_ok && !w_ok ? "torque and wheel speed beyond the limits"
            : !t_ok          ? "torque beyond the limit"
                             : "wheel speed beyond 80 % of the limit (only leaning keeps it bounded)");
}
