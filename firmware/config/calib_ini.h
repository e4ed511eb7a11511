/* calib_ini.h - a calibration file on the host: load it (inih, through the
 * field list's key table), override single keys, check, write it back.
 *
 * A calibration file is INI: sections [law], [model], [hosm], [reference],
 * [app]; the keys, units, defaults and ranges are CALIB_FIELDS (calib.h) and
 * docs/calibration.md. Keys are unique across sections, so an override names
 * the key alone ("alpha=700", from --set calib.alpha=700). Errors are one line
 * "FILE:LINE: [section] key: problem", as for scenario files. */
#ifndef CALIB_INI_H
#define CALIB_INI_H

#include <stdio.h>

#include "calib.h"

#define CALIB_DIR_DEFAULT "firmware/config"

typedef struct {
    calib_t c;
    int line[CALIB_NKEYS];  /* where each key was set (ini_keys_t.line) */
    char path[4096];        /* the file */
} calib_file_t;

/* Defaults, then the file; every required key must be given.
 * @retval 0  @retval -1 cannot open or read  @retval -2 bad content */
int calib_ini_load(calib_file_t *f, const char *path, char err[INI_KEYS_ERR_LEN]);

/* The same from a text in memory named `name` (its path in messages).
 * @retval 0  @retval -2 bad content */
int calib_ini_load_text(calib_file_t *f, const char *text, const char *name,
                        char err[INI_KEYS_ERR_LEN]);

/* One override "calib.KEY=VALUE" (or "KEY=VALUE"): the key alone, any
 * section. origin names it in messages ("--set").
 * @retval 0  @retval -2 unknown key or bad value */
int calib_ini_set(calib_file_t *f, const char *assignment, const char *origin,
                  char err[INI_KEYS_ERR_LEN]);

/* Does an override assignment belong to the calibration ("calib.")? */
int calib_ini_is_override(const char *assignment);

/* calib_check on the loaded and overridden values, naming the file (and
 * saying when overrides took part). */
int calib_ini_check(const calib_file_t *f, char err[INI_KEYS_ERR_LEN]);

/* What every program does: resolve `arg` (a NAME is DIR/NAME.ini; a path is
 * relative to BASE when BASE is not NULL: the directory of the file that
 * names it), load it, apply each of `sets` that is a calibration override
 * (calib_ini_is_override; the others are skipped; `origin` names them in
 * messages, e.g. "--set"), check once.
 * @retval 0  @retval -1 no such file  @retval -2 a bad value */
int calib_ini_open(calib_file_t *f, const char *arg, const char *dir, const char *base,
                   const char *const *sets, int nsets, const char *origin,
                   char err[INI_KEYS_ERR_LEN]);

/* The calibration directory: $IWIP_CALIB_DIR, else CALIB_DIR_DEFAULT (relative
 * to the working directory). */
const char *calib_ini_dir(void);

/* Did an override change any key? */
int calib_ini_overridden(const calib_file_t *f);

/* Every key, canonical form (calib_ini_load of it gives the same values).
 * @retval 0  @retval -1 write error */
int calib_ini_write(FILE *out, const calib_file_t *f);

/* The calibration as JSON members ("key": value, ...), one per line with
 * `indent`, no braces, no trailing comma. Reals in their shortest exact
 * form, enums by name. */
void calib_ini_json(FILE *out, const calib_file_t *f, const char *indent);

#endif /* CALIB_INI_H */
