/* trace.c - trace CSV writer. */
#include "trace.h"

#include <stdio.h>
#include <string.h>

const char *const trace_header =
    "t,theta1,theta1_dot,theta2_dot,theta1_ref,theta1_ref_dot,y,z0,z1,z2,"
    "sigma,sigma_dot,sigma_ddot,psi,u,zeta,zeta_hat,c1,c2";

int trace_open(trace_t *tr, const char *path)
{
    memset(tr, 0, sizeof(*tr));
    if (path == NULL || path[0] == '\0') {
        return 0;
    }
    snprintf(tr->path, sizeof tr->path, "%s", path);
    snprintf(tr->part, sizeof tr->part, "%s.part", path);
    tr->f = fopen(tr->part, "w");
    if (tr->f == NULL) {
        return -1;
    }
    fprintf(tr->f, "%s\n", trace_header);
    return 0;
}

void trace_write(trace_t *tr, const trace_row_t *r)
{
    if (tr->f == NULL) {
        return;
    }
    /* %.9g round-trips a float exactly; plant doubles keep 12 significant digits. */
    fprintf(tr->f,
            "%.6f,%.12g,%.12g,%.12g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,"
            "%.12g,%.9g,%.12g,%.9g\n",
            r->t, r->theta1, r->theta1_dot, r->theta2_dot, r->ref, r->ref_dot, r->y, r->z[0],
            r->z[1], r->z[2], r->sigma[0], r->sigma[1], r->sigma[2], r->psi, r->u, r->zeta,
            r->zeta_hat, r->c1, r->c2);
    tr->rows++;
}

int trace_close(trace_t *tr, int ok)
{
    if (tr->f == NULL) {
        return 0;
    }
    int bad = ferror(tr->f);
    bad |= fclose(tr->f);
    tr->f = NULL;
    if (!ok) {
        return 0; /* keep the rows written so far in the .part file */
    }
    if (!bad && rename(tr->part, tr->path) == 0) {
        return 0;
    }
    remove(tr->part);
    return -1;
}
