/* fmu_keys.c - a field list's key as an FMI variable (fmu_keys.h). */
#include "fmu_keys.h"

#include <limits.h>
#include <math.h>
#include <stdio.h>
#include <string.h>

fmu_type_t fmu_key_type(const ini_key_t *k)
{
    switch (k->type) {
    case IK_REAL: return FMU_REAL;
    case IK_BOOL: return FMU_BOOLEAN;
    case IK_TEXT: return FMU_STRING;
    default: return FMU_INTEGER; /* IK_UINT, IK_U64, IK_ENUM (an enumeration) */
    }
}

int fmu_key_nnames(const ini_key_t *k)
{
    int n = 0;
    while (k->names != NULL && k->names[n] != NULL) {
        n++;
    }
    return n;
}

void fmu_key_range(const ini_key_t *k, double *lo, double *hi)
{
    switch (k->type) {
    case IK_REAL: *lo = k->lo; *hi = k->hi; break;
    case IK_UINT: *lo = k->lo; *hi = fmin(k->hi, (double)INT_MAX); break;
    case IK_U64: *lo = 0.0; *hi = (double)INT_MAX; break;
    case IK_ENUM: *lo = 1.0; *hi = (double)fmu_key_nnames(k); break;
    default: *lo = 0.0; *hi = 0.0; break;
    }
}

void fmu_key_get(const ini_keys_t *t, int idx, fmu_value_t *v)
{
    const ini_key_t *k = &t->keys[idx];
    const void *p = (const char *)t->target + k->off;
    memset(v, 0, sizeof *v);
    switch (k->type) {
    case IK_REAL: v->r = *(const double *)p; break;
    case IK_UINT: {
        const unsigned u = *(const unsigned *)p;
        v->i = u > (unsigned)INT_MAX ? INT_MAX : (int)u;
        break;
    }
    case IK_U64: {
        const uint64_t u = *(const uint64_t *)p;
        v->i = u > (uint64_t)INT_MAX ? INT_MAX : (int)u;
        break;
    }
    case IK_BOOL: v->i = *(const bool *)p ? 1 : 0; break;
    case IK_ENUM: v->i = *(const int *)p + 1; break;
    case IK_TEXT: v->s = (const char *)p; break;
    }
}

int fmu_key_text(const ini_key_t *k, const fmu_value_t *v, char *out, size_t len,
                 char err[INI_KEYS_ERR_LEN])
{
    int w = 0;
    switch (k->type) {
    case IK_REAL:
        if (!isfinite(v->r)) {
            return ini_keys_errorf(err, "[%s] %s: %g is not a finite number", k->section, k->key,
                                   v->r);
        }
        ini_keys_real_str(out, len, v->r);
        return 0;
    case IK_UINT:
    case IK_U64:
        if (v->i < 0) {
            return ini_keys_errorf(err, "[%s] %s: %d: must not be negative", k->section, k->key,
                                   v->i);
        }
        w = snprintf(out, len, "%d", v->i);
        break;
    case IK_BOOL: w = snprintf(out, len, "%s", v->i ? "true" : "false"); break;
    case IK_ENUM: {
        const int n = fmu_key_nnames(k);
        if (v->i < 1 || v->i > n) {
            return ini_keys_errorf(err, "[%s] %s: %d: not an item of the enumeration (1 = %s .. "
                                   "%d = %s)", k->section, k->key, v->i, k->names[0], n,
                                   k->names[n - 1]);
        }
        w = snprintf(out, len, "%s", k->names[v->i - 1]);
        break;
    }
    case IK_TEXT:
        if (v->s == NULL) {
            return ini_keys_errorf(err, "[%s] %s: a NULL string", k->section, k->key);
        }
        w = snprintf(out, len, "%s", v->s);
        break;
    }
    if (w < 0 || (size_t)w >= len) {
        return ini_keys_errorf(err, "[%s] %s: value too long", k->section, k->key);
    }
    return 0;
}

unsigned fmu_vars_count(const fmu_vars_t *d)
{
    return (unsigned)(d->nkeys - (d->skip >= 0 ? 1 : 0) + d->nin + d->nout);
}

void fmu_vars_get(const fmu_vars_t *d, unsigned i, fmu_var_t *v)
{
    memset(v, 0, sizeof *v);
    const int np = d->nkeys - (d->skip >= 0 ? 1 : 0);
    int j = (int)i;
    if (j < np) {
        const int k = (d->skip >= 0 && j >= d->skip) ? j + 1 : j;
        v->causality = FMU_PARAMETER;
        v->key = &d->keys[k];
        v->index = k;
        v->type = fmu_key_type(v->key);
        return;
    }
    j -= np;
    const int is_in = j < d->nin;
    v->causality = is_in ? FMU_INPUT : FMU_OUTPUT;
    v->index = is_in ? j : j - d->nin;
    v->signal = is_in ? &d->in[v->index] : &d->out[v->index];
    v->type = v->signal->type;
}

const char *const fmu_type_names[4] = {"Real", "Integer", "Boolean", "String"};

void fmu_var_name(const fmu_var_t *v, char *out, size_t len)
{
    if (v->causality == FMU_PARAMETER) {
        (void)snprintf(out, len, "%s.%s", v->key->section, v->key->key);
    } else {
        (void)snprintf(out, len, "%s", v->signal->name);
    }
}

void fmu_vars_start(const fmu_vars_t *d, fmu_value_t *in)
{
    for (int i = 0; i < d->nin; i++) {
        memset(&in[i], 0, sizeof in[i]);
        in[i].r = d->in[i].start;
        in[i].i = (int)d->in[i].start;
    }
}
