/* trace.c - trace CSV writer. */
#include "trace.h"

#include <stdio.h>
#include <string.h>

const char *const trace_header =
    "t,theta1,theta1_dot,theta2_dot,theta1_ref,theta1_ref_dot,y,z0,z1,z2,"
    "sigma,sigma_dot,sigma_ddot,psi,u,zeta,zeta_hat,c1,c2,i_motor,v_motor,t_motor,drive_bits,"
    "lean,wheel_err";

int trace_open(trace_t *tr, const char *path, const char *preamble)
{
    memset(tr, 0, sizeof(*tr));
    if (path == NULL || path[0] == '\0') {
        return 0;
    }
    if (outfile_open(&tr->out, path) != 0) {
        return -1;
    }
    tr->on = 1;
    fprintf(tr->out.f, "%s%s\n", preamble != NULL ? preamble : "", trace_header);
    return 0;
}

void trace_write(trace_t *tr, const trace_row_t *r)
{
    if (!tr->on) {
        return;
    }
    /* %.9g round-trips a float exactly; plant doubles keep 12 significant digits. */
    fprintf(tr->out.f,
            "%.6f,%.12g,%.12g,%.12g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,"
            "%.12g,%.9g,%.12g,%.9g,%.9g,%.9g,%.9g,%u,%.9g,%.9g\n",
            r->t, r->theta1, r->theta1_dot, r->theta2_dot, r->ref, r->ref_dot, r->y, r->z[0],
            r->z[1], r->z[2], r->sigma[0], r->sigma[1], r->sigma[2], r->psi, r->u, r->zeta,
            r->zeta_hat, r->c1, r->c2, r->i_motor, r->v_motor, r->t_motor, r->drive_bits, r->lean,
            r->wheel_err);
    tr->rows++;
}

int trace_close(trace_t *tr, int ok)
{
    if (!tr->on) {
        return 0;
    }
    tr->on = 0;
    return outfile_close(&tr->out, ok ? OUTFILE_COMMIT : OUTFILE_KEEP_PART);
}
