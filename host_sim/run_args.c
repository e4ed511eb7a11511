/* run_args.c - shared simulator arguments. */
#include "run_args.h"

#include <stdlib.h>
#include <string.h>

#include "../firmware/config/calib_ini.h"

void run_args_init(run_args_t *a)
{
    memset(a, 0, sizeof *a);
    a->dir = ini_keys_env_or("IWIP_SCENARIO_DIR", "scenarios");
    a->calib_dir = calib_ini_dir();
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

static int shorthand(run_args_t *a, const char *prefix, const char *v)
{
    char **o = realloc(a->owned, (size_t)(a->nowned + 1) * sizeof *o);
    if (o == NULL) {
        return -1;
    }
    a->owned = o;
    const size_t n = strlen(prefix) + strlen(v) + 1u;
    char *s = malloc(n);
    if (s == NULL) {
        return -1;
    }
    memcpy(s, prefix, strlen(prefix));
    memcpy(s + strlen(prefix), v, strlen(v) + 1u);
    a->owned[a->nowned++] = s;
    return run_args_set(a, s);
}

int run_args_seed(run_args_t *a, const char *value)
{
    return shorthand(a, "noise.seed=", value);
}

int run_args_duration(run_args_t *a, const char *value)
{
    return shorthand(a, "run.duration_s=", value);
}

void run_args_free(run_args_t *a)
{
    for (int i = 0; i < a->nowned; i++) {
        free(a->owned[i]);
    }
    free(a->owned);
    free(a->sets);
    a->owned = NULL;
    a->sets = NULL;
    a->nsets = a->cap = a->nowned = 0;
}
