/* trace.h - the trace CSV written by MIL and SIL: comment lines recording the
 * run (scenario, the plant's truth, the firmware's calibration), the header
 * row, then SI units, one row per control period. Written as "<path>.part"
 * and renamed on success (outfile.h), so a run that fails never leaves a
 * file that looks complete, and loses no row. */
#ifndef TRACE_H
#define TRACE_H

#include "outfile.h"

typedef struct {
    double t;          /* [s] */
    double theta1;     /* [rad] */
    double theta1_dot; /* [rad/s] */
    double theta2_dot; /* wheel speed [rad/s] */
    double ref, ref_dot;
    double y;          /* measurement [rad] */
    double z[3];       /* estimates of theta1, theta1', theta1'' */
    double sigma[3];
    double psi;
    double u;          /* [rad/s^2] */
    double zeta;       /* true C1/I [rad/s^2] */
    double zeta_hat;
    double c1;         /* perturbation [N m] */
    double c2;         /* net torque on the wheel over [t, t + Te), its mean [N m] */
    double i_motor;    /* motor current at t + Te [A] */
    double v_motor;    /* terminal voltage at t + Te [V] */
    double t_motor;    /* motor torque Kt i at t + Te [N m] */
    unsigned drive_bits; /* MotorStatusBits of [t, t + Te) */
    double lean;       /* the firmware's momentum lean [rad] */
    double wheel_err;  /* the firmware's wheel speed error [rad/s] */
} trace_row_t;

typedef struct {
    outfile_t out;
    int on;
    unsigned long rows;
} trace_t;

/* The header line (no newline), for tools that check it. */
extern const char *const trace_header;

/* path NULL or "" disables tracing (all calls become no-ops). `preamble` is
 * written first (comment lines, each "# ...\n"; NULL for none).
 * @retval 0 ok; -1 with errno set if the file cannot be created. */
int trace_open(trace_t *tr, const char *path, const char *preamble);
void trace_write(trace_t *tr, const trace_row_t *r);
/* Flush, close, and on ok != 0 rename into place. On ok == 0 (a failed or
 * interrupted run) the rows written so far stay in "<path>.part", which never
 * looks like a complete trace. @retval 0 ok; -1 on a write error. */
int trace_close(trace_t *tr, int ok);

#endif /* TRACE_H */
