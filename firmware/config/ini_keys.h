/* ini_keys.h - table-driven INI files (host side): each key is declared once,
 * with its section, type, range and where its value lives, and from that one
 * table a file is loaded and checked, overridden key by key, written back in
 * canonical form and documented.
 *
 * The syntax is inih's (Debian libinih): "[section]", "key = value", comments
 * with '#' or ';' at the start of a line and ';' after a value. On top of it
 * this loader defines what inih leaves open or gets wrong:
 *   - a line longer than INI_KEYS_MAX_LINE characters is an error naming the
 *     line (inih would split it and parse its tail as a line of its own);
 *   - a file larger than INI_KEYS_MAX_BYTES, or one with a NUL byte, is an
 *     error (an endless input such as /dev/zero ends at the bound);
 *   - leading blanks are insignificant (inih would join an indented line to
 *     the key above as a continuation), and a CRLF line end is a line end;
 *   - a section line is exactly "[name]" (a comment may follow) naming a
 *     section the table knows, even when it holds no key (inih reports
 *     neither); keys separate from values with '=' only (inih also takes ':');
 *   - parsing stops at the first error, and the error names the line;
 *   - numbers are decimal only: a real is [sign] digits [. digits] [e [sign]
 *     digits], an integer is digits; hexadecimal, inf, nan are refused for
 *     both. A real that underflows is taken as its nearest double (0 or a
 *     subnormal) and then range-checked like any other value; one that
 *     overflows is out of range.
 * Every error is one line "ORIGIN:LINE: [section] key: problem" ("ORIGIN:
 * [section] key: problem" where there is no line, as for overrides), with
 * control characters shown as '?'. */
#ifndef INI_KEYS_H
#define INI_KEYS_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>

#define INI_KEYS_ERR_LEN 512
#define INI_KEYS_MAX_LINE 198u    /* characters, without the newline: inih's 200-byte buffer */
#define INI_KEYS_MAX_BYTES 65536u /* largest file accepted */
#define INI_KEYS_TEXT_LEN 256u    /* IK_TEXT storage: char[INI_KEYS_TEXT_LEN] */

enum ini_ktype {
    IK_REAL, /* double, as written (the unit is in the key's name) */
    IK_UINT, /* unsigned */
    IK_U64,  /* uint64_t, full range */
    IK_BOOL, /* bool: true/false, yes/no, 1/0 */
    IK_ENUM, /* int: index into names */
    IK_TEXT  /* char[INI_KEYS_TEXT_LEN]: a name or a path, no control characters */
};

enum {
    IK_REQUIRED = 1u,   /* must be given */
    IK_DERIVED = 2u     /* not given: derived from elsewhere (the doc says from where) */
};

typedef struct {
    const char *section;
    const char *key;
    enum ini_ktype type;
    size_t off;              /* offset of the value in the target struct */
    double lo, hi;           /* IK_REAL, IK_UINT: range of the written value */
    unsigned flags;          /* IK_REQUIRED */
    const char *const *names; /* IK_ENUM: NULL-terminated */
    const char *unit;        /* for the docs ("" = none) */
    const char *doc;         /* one line, for the docs */
} ini_key_t;

/* Field lists (CALIB_FIELDS in calib.h, SCENARIO_FIELDS in scenario.h) are
 * X-macros X(section, key, type, default, lo, hi, flags, names, unit, doc)
 * with type one of REAL UINT U64 BOOL ENUM TEXT; these expand one into the
 * struct's members (IK_MEMBER), the key table's rows (IK_ENTRY, with the
 * struct type first) and the defaults (IK_DEFAULT, with the struct pointer
 * first). */
#define IK_DECL_REAL(k) double k
#define IK_DECL_UINT(k) unsigned k
#define IK_DECL_U64(k) uint64_t k
#define IK_DECL_BOOL(k) bool k
#define IK_DECL_ENUM(k) int k
#define IK_DECL_TEXT(k) char k[INI_KEYS_TEXT_LEN]
#define IK_MEMBER(sec, key, type, def, lo, hi, flags, names, unit, doc) IK_DECL_##type(key);
#define IK_ENTRY(stype, sec, key, type, def, lo, hi, flags, names, unit, doc)                       \
    {#sec, #key, IK_##type, offsetof(stype, key), lo, hi, flags, names, unit, doc},
#define IK_SET_REAL(p, k, v) ((p)->k = (double)(v))
#define IK_SET_UINT(p, k, v) ((p)->k = (unsigned)(v))
#define IK_SET_U64(p, k, v) ((p)->k = (uint64_t)(v))
#define IK_SET_BOOL(p, k, v) ((p)->k = (bool)(v))
#define IK_SET_ENUM(p, k, v) ((p)->k = (int)(v))
#define IK_SET_TEXT(p, k, v) ((void)snprintf((p)->k, sizeof (p)->k, "%s", (v)))
#define IK_DEFAULT(p, sec, key, type, def, lo, hi, flags, names, unit, doc) IK_SET_##type(p, key, def);

/* A table bound to the struct it fills. `line` has one slot per key: the line
 * it was set on (> 0), INI_KEYS_SET_BY_OVERRIDE, or 0 = not given. */
#define INI_KEYS_SET_BY_OVERRIDE (-1)
typedef struct {
    const ini_key_t *keys;
    unsigned nkeys;
    void *target;
    int *line;
    bool only_known_sections; /* skip sections the table does not name (else an error) */
} ini_keys_t;

/* Find a key by section and name; section NULL matches any section (keys of
 * such tables are unique across sections). Returns the index or -1. */
int ini_keys_find(const ini_keys_t *t, const char *section, const char *key);

/* Parse `path` into t->target (which holds its defaults already); marks the
 * keys given. Stops at the first error.
 * @retval 0  @retval -1 cannot open/read (err says why)  @retval -2 bad content */
int ini_keys_load(ini_keys_t *t, const char *path, char err[INI_KEYS_ERR_LEN]);

/* The same from a text in memory (a file compiled in: the FMUs' defaults);
 * `origin` names it in messages. @retval 0  @retval -2 bad content */
int ini_keys_load_text(ini_keys_t *t, const char *text, const char *origin,
                       char err[INI_KEYS_ERR_LEN]);

/* Set key `idx` from text, as the file would (same checks), marking it as an
 * override. `origin` names the source in the message (e.g. "--set calib.alpha").
 * @retval 0  @retval -2 */
int ini_keys_set(ini_keys_t *t, int idx, const char *value, const char *origin,
                 char err[INI_KEYS_ERR_LEN]);

/* Each required key that was not given is an error naming `origin`.
 * @retval 0  @retval -2 */
int ini_keys_require(const ini_keys_t *t, const char *origin, char err[INI_KEYS_ERR_LEN]);

/* The value of key idx as canonical text (the form ini_keys_write writes:
 * reals by ini_keys_real_str, which reads back as the same double; enums by
 * name). */
void ini_keys_format(const ini_keys_t *t, int idx, char *out, size_t len);

/* The shortest of %.15g .. %.17g that reads back as exactly v ("0.3549", not
 * "0.35489999999999999"). */
void ini_keys_real_str(char *out, size_t len, double v);

/* Write every key for which keep(idx, ctx) is true (all if keep is NULL) in
 * table order, a [section] line before each new section. Reading the result
 * back gives the same values. @retval 0  @retval -1 write error */
int ini_keys_write(FILE *f, const ini_keys_t *t, bool (*keep)(int idx, void *ctx), void *ctx);

/* The keys as a Markdown table: section, key, unit, default (from t->target),
 * range, meaning. */
void ini_keys_doc(FILE *f, const ini_keys_t *t);

/* printf into err, made one line; returns -2 (for "return ini_keys_errorf(...)"). */
int ini_keys_errorf(char err[INI_KEYS_ERR_LEN], const char *fmt, ...)
    __attribute__((format(printf, 2, 3)));

/* One-line message: control characters replaced by '?'. Returns rc. */
int ini_keys_one_line(int rc, char err[INI_KEYS_ERR_LEN]);

/* Where a file argument points: a NAME (no '/', not ending in ".ini") is
 * DIR/NAME.ini, never a file of the working directory; anything else is a
 * path, taken relative to BASE when BASE is given (the directory of the file
 * that names it) and the path is relative. 0, or -1 with a message (the name
 * or path and where it was looked for) when the result is not a readable file.
 * `what` names the kind in messages ("scenario", "calibration"). */
int ini_keys_resolve(const char *arg, const char *dir, const char *base, const char *what,
                     char *out, size_t out_len, char err[INI_KEYS_ERR_LEN]);

/* getenv(name) if set and not empty, else dflt. */
const char *ini_keys_env_or(const char *name, const char *dflt);

/* The directory part of a path ("." for a bare name, "/" for a root file). */
void ini_keys_dir_of(const char *path, char *out, size_t len);

/* Is `path` usable as an input file? 0, or -1 with a reason in err (it does
 * not exist, is a directory). FIFOs and devices are accepted: the size bound
 * stops an endless one. */
int ini_keys_check_file(const char *path, char err[INI_KEYS_ERR_LEN]);

#endif /* INI_KEYS_H */
