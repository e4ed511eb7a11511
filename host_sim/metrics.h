/* metrics.h - the run summary shared by MIL, SIL and the tests: tracking error
 * after a settling time, fall detection, wheel speed, control activity. */
#ifndef METRICS_H
#define METRICS_H

#include <stdio.h>

#define METRICS_SETTLE_S 3.0          /* errors are measured for t >= this */
#define METRICS_FALL_RAD (30.0 * 3.14159265358979323846 / 180.0)

typedef struct {
    double amplitude;   /* reference amplitude [rad], for the % figures */
    double sum_e2;
    unsigned long n_err;
    double max_err;
    int fell;
    double fall_time;
    double max_wheel;
    double max_torque;  /* |motor torque| [N m] (the ideal drive: |C2|) */
    double max_current; /* |motor current| [A] */
    double sat_time;    /* time at a current or voltage limit [s] */
    double law_sat_time; /* periods the firmware's torque sat at its actuator bound (TlmSat) [s] */
    double final_wheel; /* wheel speed at the end of the run [rad/s] */
    double tv_u;        /* sum |u_k - u_{k-1}| */
    double u_prev;
    int have_u;
    double t_last;
    unsigned long steps;
} metrics_t;

void metrics_init(metrics_t *m, double amplitude);
void metrics_add(metrics_t *m, double t, double theta1, double ref, double wheel, double u);
/* The drive over one period: its peak |motor torque| and |current|, the time
 * it spent at a limit, the wheel speed at the period's end. */
void metrics_add_drive(metrics_t *m, double torque, double current, double sat_time,
                       double wheel_end);

typedef struct {
    double rms_err, max_err;          /* [rad] */
    double rms_pct, max_pct;          /* % of amplitude (NaN if amplitude is 0) */
    int fell;
    double fall_time;                 /* [s], NaN if it did not fall */
    double max_wheel;                 /* [rad/s] */
    double max_torque, max_current;   /* [N m], [A] */
    double saturated;                 /* [s] */
    double law_saturated;             /* [s] */
    double final_wheel;               /* [rad/s] */
    double tv_u_per_s;                /* [rad/s^2 per s] */
    double duration;
    unsigned long steps;
} metrics_summary_t;

void metrics_summary(const metrics_t *m, double duration, metrics_summary_t *s);
void metrics_print(FILE *f, const char *name, unsigned long long seed, const metrics_summary_t *s);
/* The summary as JSON members (steps, fell, duration_s, rms_err_rad, rms_err_pct,
 * max_err_rad, max_err_pct, fall_time_s, max_abs_wheel_speed_rad_s,
 * final_wheel_speed_rad_s, max_abs_torque_nm, max_abs_current_a, saturated_s,
 * law_saturated_s, u_tv_per_s), each line starting with indent; a comma after the last unless
 * `last`. */
void metrics_json_members(FILE *f, const metrics_summary_t *s, const char *indent, int last);

#endif /* METRICS_H */
