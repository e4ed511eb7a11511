/* calib_ini.c - calibration files on the host. */
#include "calib_ini.h"

#include <stdlib.h>
#include <string.h>

#include "json_out.h"

static void bind(ini_keys_t *t, calib_file_t *f)
{
    calib_keys_bind(t, &f->c, f->line);
}

/* defaults, then the file (path) or the text (text != NULL, named path) */
static int load(calib_file_t *f, const char *path, const char *text, char err[INI_KEYS_ERR_LEN])
{
    memset(f, 0, sizeof *f);
    calib_defaults(&f->c);
    (void)snprintf(f->path, sizeof f->path, "%s", path);
    ini_keys_t t;
    bind(&t, f);
    const int rc = (text != NULL) ? ini_keys_load_text(&t, text, path, err)
                                  : ini_keys_load(&t, path, err);
    if (rc != 0) {
        return rc;
    }
    return ini_keys_require(&t, path, err);
}

int calib_ini_load(calib_file_t *f, const char *path, char err[INI_KEYS_ERR_LEN])
{
    return load(f, path, NULL, err);
}

int calib_ini_load_text(calib_file_t *f, const char *text, const char *name,
                        char err[INI_KEYS_ERR_LEN])
{
    return load(f, name, text, err);
}

int calib_ini_is_override(const char *assignment)
{
    return strncmp(assignment, "calib.", 6) == 0;
}

int calib_ini_set(calib_file_t *f, const char *assignment, const char *origin,
                  char err[INI_KEYS_ERR_LEN])
{
    const char *kv = calib_ini_is_override(assignment) ? assignment + 6 : assignment;
    char key[64];
    const char *eq = strchr(kv, '=');
    const size_t klen = (eq != NULL) ? (size_t)(eq - kv) : 0u;
    if (eq == NULL || klen == 0u) {
        return ini_keys_errorf(err, "%s: expected calib.KEY=VALUE, got '%.80s'", origin,
                               assignment);
    }
    ini_keys_t t;
    bind(&t, f);
    int idx = -1;
    if (klen < sizeof key) {
        memcpy(key, kv, klen);
        key[klen] = '\0';
        idx = ini_keys_find(&t, NULL, key);
    }
    if (idx < 0) {
        return ini_keys_errorf(err, "%s: calib.%.*s: not a calibration key (docs/calibration.md "
                               "lists them)", origin, (int)(klen < 60u ? klen : 60u), kv);
    }
    return ini_keys_set(&t, idx, eq + 1, origin, err);
}

int calib_ini_overridden(const calib_file_t *f)
{
    for (unsigned i = 0; i < CALIB_NKEYS; i++) {
        if (f->line[i] == INI_KEYS_SET_BY_OVERRIDE) {
            return 1;
        }
    }
    return 0;
}

int calib_ini_check(const calib_file_t *f, char err[INI_KEYS_ERR_LEN])
{
    char origin[4200];
    (void)snprintf(origin, sizeof origin, "%s%s", f->path,
                   calib_ini_overridden(f) ? " with its overrides" : "");
    return calib_check(&f->c, origin, err);
}

const char *calib_ini_dir(void)
{
    return ini_keys_env_or("IWIP_CALIB_DIR", CALIB_DIR_DEFAULT);
}

int calib_ini_open(calib_file_t *f, const char *arg, const char *dir, const char *base,
                   const char *const *sets, int nsets, const char *origin,
                   char err[INI_KEYS_ERR_LEN])
{
    char path[4096];
    int rc = ini_keys_resolve(arg, dir, base, "calibration", path, sizeof path, err);
    if (rc == 0) {
        rc = calib_ini_load(f, path, err);
    }
    for (int i = 0; rc == 0 && i < nsets; i++) {
        if (calib_ini_is_override(sets[i])) {
            rc = calib_ini_set(f, sets[i], origin, err);
        }
    }
    return (rc == 0) ? calib_ini_check(f, err) : rc;
}

int calib_ini_write(FILE *out, const calib_file_t *f)
{
    ini_keys_t t;
    bind(&t, (calib_file_t *)f);
    return ini_keys_write(out, &t, NULL, NULL);
}

void calib_ini_json(FILE *out, const calib_file_t *f, const char *indent)
{
    ini_keys_t t;
    bind(&t, (calib_file_t *)f);
    char v[INI_KEYS_TEXT_LEN + 8];
    for (unsigned i = 0; i < CALIB_NKEYS; i++) {
        ini_keys_format(&t, (int)i, v, sizeof v);
        const int last = i + 1u == CALIB_NKEYS;
        switch (calib_keys[i].type) {
        case IK_ENUM:
        case IK_TEXT: json_kv_str(out, indent, calib_keys[i].key, v, last); break;
        case IK_BOOL: fprintf(out, "%s\"%s\": %s%s\n", indent, calib_keys[i].key, v, last ? "" : ","); break;
        default: json_kv_num(out, indent, calib_keys[i].key, strtod(v, NULL), last); break;
        }
    }
}
