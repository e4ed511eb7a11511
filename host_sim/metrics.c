/* metrics.c - run summary. */
#include "metrics.h"

#include <math.h>
#include <string.h>

#include "../firmware/config/json_out.h"

void metrics_init(metrics_t *m, double amplitude)
{
    memset(m, 0, sizeof(*m));
    m->amplitude = amplitude;
    m->fall_time = (double)NAN;
}

void metrics_add(metrics_t *m, double t, double theta1, double ref, double wheel, double u)
{
    if (t >= METRICS_SETTLE_S - 1e-9) {
        const double e = theta1 - ref;
        m->sum_e2 += e * e;
        m->n_err++;
        if (fabs(e) > m->max_err) {
            m->max_err = fabs(e);
        }
    }
    if (!m->fell && fabs(theta1) > METRICS_FALL_RAD) {
        m->fell = 1;
        m->fall_time = t;
    }
    if (fabs(wheel) > m->max_wheel) {
        m->max_wheel = fabs(wheel);
    }
    if (m->have_u) {
        m->tv_u += fabs(u - m->u_prev);
    }
    m->u_prev = u;
    m->have_u = 1;
    m->t_last = t;
    m->steps++;
}

void metrics_add_drive(metrics_t *m, double torque, double current, double sat_time,
                       double wheel_end)
{
    m->max_torque = fmax(m->max_torque, fabs(torque));
    m->max_current = fmax(m->max_current, fabs(current));
    m->sat_time += sat_time;
    m->final_wheel = wheel_end;
    if (fabs(wheel_end) > m->max_wheel) {
        m->max_wheel = fabs(wheel_end);
    }
}

void metrics_summary(const metrics_t *m, double duration, metrics_summary_t *s)
{
    s->rms_err = m->n_err ? sqrt(m->sum_e2 / (double)m->n_err) : (double)NAN;
    s->max_err = m->n_err ? m->max_err : (double)NAN;
    s->rms_pct = m->amplitude > 0 ? 100.0 * s->rms_err / m->amplitude : (double)NAN;
    s->max_pct = m->amplitude > 0 ? 100.0 * s->max_err / m->amplitude : (double)NAN;
    s->fell = m->fell;
    s->fall_time = m->fall_time;
    s->max_wheel = m->max_wheel;
    s->max_torque = m->max_torque;
    s->max_current = m->max_current;
    s->saturated = m->sat_time;
    s->law_saturated = m->law_sat_time;
    s->final_wheel = m->final_wheel;
    s->tv_u_per_s = duration > 0 ? m->tv_u / duration : (double)NAN;
    s->duration = duration;
    s->steps = m->steps;
}

void metrics_print(FILE *f, const char *name, unsigned long long seed, const metrics_summary_t *s)
{
    fprintf(f, "scenario          %s (seed %llu, %.3f s, %lu steps)\n", name, seed, s->duration,
            s->steps);
    fprintf(f, "rms error t>=%.0fs  %.6g rad  (%.3f %% of amplitude)\n", METRICS_SETTLE_S,
            s->rms_err, s->rms_pct);
    fprintf(f, "max error t>=%.0fs  %.6g rad  (%.3f %% of amplitude)\n", METRICS_SETTLE_S,
            s->max_err, s->max_pct);
    if (s->fell) {
        fprintf(f, "fell              YES, |theta1| > 30 deg at t = %.3f s\n", s->fall_time);
    } else {
        fprintf(f, "fell              no\n");
    }
    fprintf(f, "max |wheel speed| %.6g rad/s (final %.6g)\n", s->max_wheel, s->final_wheel);
    fprintf(f, "max |torque|      %.6g N m, max |current| %.6g A, at a limit %.3f s (%.2f %%)\n",
            s->max_torque, s->max_current, s->saturated,
            s->duration > 0 ? 100.0 * s->saturated / s->duration : 0.0);
    fprintf(f, "TV(u) per second  %.6g rad/s^2/s\n", s->tv_u_per_s);
}

void metrics_json_members(FILE *f, const metrics_summary_t *s, const char *in, int last)
{
    fprintf(f, "%s\"steps\": %lu,\n%s\"fell\": %s,\n", in, s->steps, in, s->fell ? "true" : "false");
    json_kv_num(f, in, "duration_s", s->duration, 0);
    json_kv_num(f, in, "rms_err_rad", s->rms_err, 0);
    json_kv_num(f, in, "rms_err_pct", s->rms_pct, 0);
    json_kv_num(f, in, "max_err_rad", s->max_err, 0);
    json_kv_num(f, in, "max_err_pct", s->max_pct, 0);
    json_kv_num(f, in, "fall_time_s", s->fall_time, 0);
    json_kv_num(f, in, "max_abs_wheel_speed_rad_s", s->max_wheel, 0);
    json_kv_num(f, in, "final_wheel_speed_rad_s", s->final_wheel, 0);
    json_kv_num(f, in, "max_abs_torque_nm", s->max_torque, 0);
    json_kv_num(f, in, "max_abs_current_a", s->max_current, 0);
    json_kv_num(f, in, "saturated_s", s->saturated, 0);
    json_kv_num(f, in, "law_saturated_s", s->law_saturated, 0);
    json_kv_num(f, in, "u_tv_per_s", s->tv_u_per_s, last);
}
