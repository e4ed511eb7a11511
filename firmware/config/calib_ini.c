/* calib_ini.c - calibration files on the host. */
#include "calib_ini.h"

#include <stdlib.h>
#include <string.h>

#include "json_out.h"

static void bind(ini_keys_t *t, calib_file_t *f)
{
    calib_keys_bind(t, &f->c, f->line);
}

int calib_ini_load(calib_file_t *f, const char *path, char err[INI_KEYS_ERR_LEN])
{
    memset(f, 0, sizeof *f);
    calib_defaults(&f->c);
    (void)snprintf(f->path, sizeof f->path, "%s", path);
    ini_keys_t t;
    bind(&t, f);
    const int rc = ini_keys_load(&t, path, err);
    if (rc != 0) {
        return rc;
    }
    return ini_keys_require(&t, path, err);
}

int calib_ini_set(calib_file_t *f, const char *assignment, const char *origin,
                  char err[INI_KEYS_ERR_LEN])
{
    char key[64];
    const char *eq = strchr(assignment, '=');
    const size_t klen = (eq != NULL) ? (size_t)(eq - assignment) : 0u;
    if (eq == NULL || klen == 0u || klen >= sizeof key) {
        return ini_keys_errorf(err, "%s: expected calib.KEY=VALUE, got '%.80s'", origin,
                               assignment);
    }
    memcpy(key, assignment, klen);
    key[klen] = '\0';
    ini_keys_t t;
    bind(&t, f);
    const int idx = ini_keys_find(&t, NULL, key);
    if (idx < 0) {
        return ini_keys_errorf(err, "%s: calib.%s: not a calibration key (docs/calibration.md "
                               "lists them)", origin, key);
    }
    return ini_keys_set(&t, idx, eq + 1, origin, err);
}

int calib_ini_check(const calib_file_t *f, char err[INI_KEYS_ERR_LEN])
{
    return calib_check(&f->c, f->path, err);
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
