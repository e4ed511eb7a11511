/* run_args.c - shared simulator arguments. */
#include "run_args.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "../firmware/config/calib_ini.h"

static const char *env_or(const char *name, const char *dflt)
{
    const char *v = getenv(name);
    return (v != NULL && v[0] != '\0') ? v : dflt;
}

void run_args_init(run_args_t *a)
{
    memset(a, 0, sizeof *a);
    a->dir = env_or("IWIP_SCENARIO_DIR", "scenarios");
    a->calib_dir = env_or("IWIP_CALIB_DIR", CALIB_DIR_DEFAULT);
}

int run_args_set(run_args_t *a, const char *assignment)
{
    if (a->nsets == a->cap) {
        const int cap = a->cap > 0 ? 2 * a->cap : 16;
        const char **p = realloc(a->sets, (size_t)cap * sizeof *p);
        if (p == NULL) {
            return -1;
        }
        a->sets = p;
        a->cap = cap;
    }
    a->sets[a->nsets++] = assignment;
    return 0;
}

static int shorthand(run_args_t *a, char *buf, size_t len, const char *prefix, const char *v)
{
    if ((size_t)snprintf(buf, len, "%s%s", prefix, v) >= len) {
        return -1;
    }
    return run_args_set(a, buf);
}

int run_args_seed(run_args_t *a, const char *value)
{
    return shorthand(a, a->seed_set, sizeof a->seed_set, "noise.seed=", value);
}

int run_args_duration(run_args_t *a, const char *value)
{
    return shorthand(a, a->dur_set, sizeof a->dur_set, "run.duration_s=", value);
}

void run_args_free(run_args_t *a)
{
    free(a->sets);
    a->sets = NULL;
    a->nsets = a->cap = 0;
}
