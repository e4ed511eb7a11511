/* ini_keys.c - table-driven INI files over inih (host side). */
#include "ini_keys.h"

#include <errno.h>
#include <ini.h>
#include <math.h>
#include <stdarg.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>
#include <sys/stat.h>

typedef struct {
    ini_keys_t *t;
    const char *origin;
    char *err;
    FILE *f;           /* the file, or NULL: */
    const char *text;  /* the text (ini_keys_load_text), read from text[pos] */
    size_t pos;
    unsigned line;     /* lines handed to inih so far */
    unsigned long bytes;
    int err_line;      /* line of the recorded error */
    int stop;          /* an error is recorded: feed inih no more lines */
} parse_t;

static void *slot(const ini_keys_t *t, int idx)
{
    return (char *)t->target + t->keys[idx].off;
}

/* "ORIGIN[:LINE]: [section] key: what" into err, unless an error is recorded */
static int vfail(char *err, const char *origin, int line, const ini_key_t *k, const char *section,
                 const char *key, const char *fmt, va_list ap)
{
    char what[300];
    (void)vsnprintf(what, sizeof what, fmt, ap);
    char at[32] = "";
    if (line > 0) {
        (void)snprintf(at, sizeof at, ":%d", line);
    }
    if (k != NULL) {
        section = k->section;
        key = k->key;
    }
    if (key != NULL) {
        (void)snprintf(err, INI_KEYS_ERR_LEN, "%s%s: [%s] %s: %s", origin, at, section, key, what);
    } else {
        (void)snprintf(err, INI_KEYS_ERR_LEN, "%s%s: %s", origin, at, what);
    }
    return -2;
}

static int fail(char *err, const char *origin, int line, const ini_key_t *k, const char *section,
                const char *key, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    const int rc = vfail(err, origin, line, k, section, key, fmt, ap);
    va_end(ap);
    return rc;
}

int ini_keys_one_line(int rc, char err[INI_KEYS_ERR_LEN])
{
    if (rc != 0) {
        for (char *p = err; *p != '\0'; p++) {
            const unsigned char ch = (unsigned char)*p;
            if (ch < 0x20u || ch == 0x7Fu) {
                *p = '?';
            }
        }
    }
    return rc;
}

int ini_keys_errorf(char err[INI_KEYS_ERR_LEN], const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    (void)vsnprintf(err, INI_KEYS_ERR_LEN, fmt, ap);
    va_end(ap);
    return ini_keys_one_line(-2, err);
}

/* --- values -------------------------------------------------------------- */

static const char *skip_digits(const char *p, int *n)
{
    *n = 0;
    while (*p >= '0' && *p <= '9') {
        p++;
        (*n)++;
    }
    return p;
}

/* [+-] (d+ [. d*] | . d+) [(e|E) [+-] d+], nothing else */
static int is_decimal_real(const char *s)
{
    int a, b, c;
    const char *p = s;
    if (*p == '+' || *p == '-') {
        p++;
    }
    p = skip_digits(p, &a);
    b = 0;
    if (*p == '.') {
        p = skip_digits(p + 1, &b);
    }
    if (a + b == 0) {
        return 0;
    }
    if (*p == 'e' || *p == 'E') {
        p++;
        if (*p == '+' || *p == '-') {
            p++;
        }
        p = skip_digits(p, &c);
        if (c == 0) {
            return 0;
        }
    }
    return *p == '\0';
}

static int is_decimal_uint(const char *s)
{
    int n;
    return *skip_digits(s, &n) == '\0' && n > 0;
}

/* Why a value that is not a decimal number was refused. */
static const char *not_decimal_why(const char *v)
{
    char *end = NULL;
    const double x = strtod(v, &end);
    if (end != v && *end == '\0') {
        if (!isfinite(x)) {
            return "is not a finite number";
        }
        return "is not a decimal number (hexadecimal is not accepted)";
    }
    return NULL;
}

static int parse_enum(const ini_key_t *k, void *f, const char *value, char *err,
                      const char *origin, int line)
{
    char list[160] = "";
    for (int i = 0; k->names[i] != NULL; i++) {
        if (strcmp(value, k->names[i]) == 0) {
            *(int *)f = i;
            return 0;
        }
        strncat(list, (i > 0) ? ", " : "", sizeof list - strlen(list) - 1u);
        strncat(list, k->names[i], sizeof list - strlen(list) - 1u);
    }
    return fail(err, origin, line, k, NULL, NULL, "'%.40s' is not one of: %s", value, list);
}

static int parse_text(const ini_key_t *k, void *f, const char *value, char *err,
                      const char *origin, int line)
{
    const size_t n = strlen(value);
    if (n >= INI_KEYS_TEXT_LEN) {
        return fail(err, origin, line, k, NULL, NULL, "longer than %u characters",
                    INI_KEYS_TEXT_LEN - 1u);
    }
    for (size_t i = 0; i < n; i++) {
        if ((unsigned char)value[i] < 0x20u || value[i] == 0x7F) {
            return fail(err, origin, line, k, NULL, NULL, "control character in '%.60s'", value);
        }
        if (value[i] == ';' && (i == 0u || value[i - 1u] == ' ' || value[i - 1u] == '\t')) {
            /* in a file that ';' starts a comment: such a value cannot be written back */
            return fail(err, origin, line, k, NULL, NULL, "' ;' in '%.60s' (a comment in a file)",
                        value);
        }
    }
    memcpy(f, value, n + 1u);
    return 0;
}

static int parse_into(const ini_keys_t *t, int idx, const char *value, char *err,
                      const char *origin, int line)
{
    const ini_key_t *k = &t->keys[idx];
    void *f = slot(t, idx);
    if (value[0] == '\0') {
        return fail(err, origin, line, k, NULL, NULL, "empty value");
    }
    switch (k->type) {
    case IK_REAL: {
        if (!is_decimal_real(value)) {
            const char *why = not_decimal_why(value);
            if (why != NULL) {
                return fail(err, origin, line, k, NULL, NULL, "'%.60s' %s", value, why);
            }
            return fail(err, origin, line, k, NULL, NULL, "expected a number, got '%.60s'", value);
        }
        errno = 0;
        const double v = strtod(value, NULL);
        /* an underflow (1e-400) is its nearest double, range-checked below;
         * an overflow is +-HUGE_VAL and fails the range check */
        if (!(v >= k->lo && v <= k->hi)) {
            return fail(err, origin, line, k, NULL, NULL, "%.60s is out of range [%g, %g]", value,
                        k->lo, k->hi);
        }
        *(double *)f = v;
        return 0;
    }
    case IK_UINT:
    case IK_U64: {
        if (!is_decimal_uint(value)) {
            return fail(err, origin, line, k, NULL, NULL,
                        "expected a non-negative decimal integer, got '%.60s'", value);
        }
        errno = 0;
        const unsigned long long v = strtoull(value, NULL, 10);
        if (errno == ERANGE) {
            return fail(err, origin, line, k, NULL, NULL, "'%.60s' does not fit in 64 bits", value);
        }
        if (k->type == IK_U64) {
            *(uint64_t *)f = (uint64_t)v;
            return 0;
        }
        if ((double)v < k->lo || (double)v > k->hi) {
            return fail(err, origin, line, k, NULL, NULL, "%.60s is out of range [%g, %g]", value,
                        k->lo, k->hi);
        }
        *(unsigned *)f = (unsigned)v;
        return 0;
    }
    case IK_BOOL:
        if (strcasecmp(value, "true") == 0 || strcasecmp(value, "yes") == 0 ||
            strcmp(value, "1") == 0) {
            *(bool *)f = true;
            return 0;
        }
        if (strcasecmp(value, "false") == 0 || strcasecmp(value, "no") == 0 ||
            strcmp(value, "0") == 0) {
            *(bool *)f = false;
            return 0;
        }
        return fail(err, origin, line, k, NULL, NULL, "expected true or false, got '%.60s'", value);
    case IK_ENUM:
        return parse_enum(k, f, value, err, origin, line);
    case IK_TEXT:
        return parse_text(k, f, value, err, origin, line);
    }
    return fail(err, origin, line, k, NULL, NULL, "unknown key type");
}

int ini_keys_find(const ini_keys_t *t, const char *section, const char *key)
{
    for (unsigned i = 0; i < t->nkeys; i++) {
        if ((section == NULL || strcmp(t->keys[i].section, section) == 0) &&
            strcmp(t->keys[i].key, key) == 0) {
            return (int)i;
        }
    }
    return -1;
}

static int section_known(const ini_keys_t *t, const char *section)
{
    for (unsigned i = 0; i < t->nkeys; i++) {
        if (strcmp(t->keys[i].section, section) == 0) {
            return 1;
        }
    }
    return 0;
}

/* --- loading ------------------------------------------------------------- */

static int handler(void *user, const char *section, const char *name, const char *value)
{
    parse_t *p = user;
    ini_keys_t *t = p->t;
    const int line = (int)p->line;
    if (p->stop) {
        return 0;
    }
    if (section[0] == '\0') {
        p->stop = 1;
        p->err_line = line;
        (void)fail(p->err, p->origin, line, NULL, NULL, NULL, "key '%.60s' outside any [section]",
                    name);
        return 0;
    }
    if (!section_known(t, section)) {
        if (t->only_known_sections) {
            return 1;
        }
        p->stop = 1;
        p->err_line = line;
        (void)fail(p->err, p->origin, line, NULL, section, name, "unknown section [%.60s]",
                    section);
        return 0;
    }
    const int idx = ini_keys_find(t, section, name);
    p->err_line = line;
    if (idx < 0) {
        p->stop = 1;
        (void)fail(p->err, p->origin, line, NULL, section, name, "unknown key");
        return 0;
    }
    if (t->line[idx] > 0) {
        p->stop = 1;
        (void)fail(p->err, p->origin, line, NULL, section, name, "duplicate key (first on line %d)",
                    t->line[idx]);
        return 0;
    }
    if (parse_into(t, idx, value, p->err, p->origin, line) != 0) {
        p->stop = 1;
        return 0;
    }
    t->line[idx] = line;
    return 1;
}

static int reader_fail(parse_t *p, const char *fmt, const char *a)
{
    p->stop = 1;
    p->err_line = (int)p->line + 1;
    return fail(p->err, p->origin, (int)p->line + 1, NULL, NULL, NULL, fmt, a);
}

/* What inih would accept but this format does not: a section line must be
 * exactly "[name]" (and a comment), the section must be one the table knows
 * (inih never reports an empty section), and a key line separates with '='
 * (inih also takes ':'). The line is str[0..n), leading blanks removed. */
static int line_ok(parse_t *p, const char *str, unsigned n)
{
    char buf[INI_KEYS_MAX_LINE + 2u];
    memcpy(buf, str, n);
    buf[n] = '\0';
    while (n > 0u && (buf[n - 1u] == ' ' || buf[n - 1u] == '\t' || buf[n - 1u] == '\r')) {
        buf[--n] = '\0';
    }
    if (n == 0u || buf[0] == '#' || buf[0] == ';') {
        return 1;
    }
    if (buf[0] == '[') {
        const char *close = strchr(buf, ']');
        if (close == NULL) {
            return 1; /* inih's own syntax error */
        }
        const char *rest = close + 1;
        while (*rest == ' ' || *rest == '\t') {
            rest++;
        }
        if (*rest != '\0' && *rest != ';' && *rest != '#') {
            (void)reader_fail(p, "text after the section name: '%.60s'", rest);
            return 0;
        }
        char sec[96];
        const size_t len = (size_t)(close - buf - 1);
        if (len == 0u || len >= sizeof sec) {
            (void)reader_fail(p, "bad section name '%.60s'", buf);
            return 0;
        }
        memcpy(sec, buf + 1, len);
        sec[len] = '\0';
        if (!p->t->only_known_sections && !section_known(p->t, sec)) {
            (void)reader_fail(p, "unknown section [%.60s]", sec);
            return 0;
        }
        return 1;
    }
    const char *eq = strchr(buf, '=');
    const char *colon = strchr(buf, ':');
    if (colon != NULL && (eq == NULL || colon < eq)) {
        (void)reader_fail(p, "expected key = value, not key: value ('%.60s')", buf);
        return 0;
    }
    return 1;
}

/* the next character of the file or the text, EOF at its end */
static int next_char(parse_t *p)
{
    if (p->f != NULL) {
        return getc(p->f);
    }
    return p->text[p->pos] != '\0' ? (unsigned char)p->text[p->pos++] : EOF;
}

static int read_error(const parse_t *p)
{
    return p->f != NULL && ferror(p->f);
}

/* inih's reader: one line per call, bounded, leading blanks removed; stops
 * (returns NULL, which inih takes as the end) after the first error. */
static char *reader(char *str, int num, void *stream)
{
    parse_t *p = stream;
    if (p->stop) {
        return NULL;
    }
    if (num < (int)INI_KEYS_MAX_LINE + 2) {
        /* an inih built with a smaller line buffer than Debian's */
        (void)reader_fail(p, "the INI library's line buffer is too small%s", "");
        return NULL;
    }
    unsigned n = 0, len = 0;
    int c, lead = 1, cr = 0;
    while ((c = next_char(p)) != EOF) {
        if (++p->bytes > INI_KEYS_MAX_BYTES) {
            (void)fail(p->err, p->origin, (int)p->line + 1, NULL, NULL, NULL,
                       "file larger than %u bytes", INI_KEYS_MAX_BYTES);
            p->stop = 1;
            p->err_line = (int)p->line + 1;
            return NULL;
        }
        if (c == '\0') {
            (void)reader_fail(p, "NUL byte (not a text file)%s", "");
            return NULL;
        }
        if (c == '\n') {
            break;
        }
        if (cr) { /* a CR not followed by LF counts as a character */
            len++;
            cr = 0;
        }
        if (c == '\r') {
            cr = 1; /* a CRLF line end is not part of the line */
            continue;
        }
        if (++len > INI_KEYS_MAX_LINE) {
            (void)fail(p->err, p->origin, (int)p->line + 1, NULL, NULL, NULL,
                       "line longer than %u characters", INI_KEYS_MAX_LINE);
            p->stop = 1;
            p->err_line = (int)p->line + 1;
            return NULL;
        }
        if (lead && (c == ' ' || c == '\t')) {
            continue;
        }
        lead = 0;
        str[n++] = (char)c;
    }
    if (c == EOF && (read_error(p) || (n == 0u && len == 0u))) {
        if (read_error(p)) {
            (void)reader_fail(p, "read error: %s", strerror(errno));
        }
        return NULL;
    }
    if (!line_ok(p, str, n)) {
        return NULL;
    }
    str[n++] = '\n';
    str[n] = '\0';
    p->line++;
    return str;
}

int ini_keys_check_file(const char *path, char err[INI_KEYS_ERR_LEN])
{
    struct stat st;
    if (stat(path, &st) != 0) {
        (void)snprintf(err, INI_KEYS_ERR_LEN, "%s: cannot open: %s", path, strerror(errno));
        return ini_keys_one_line(-1, err);
    }
    if (S_ISDIR(st.st_mode)) {
        (void)snprintf(err, INI_KEYS_ERR_LEN, "%s: is a directory, not a file", path);
        return ini_keys_one_line(-1, err);
    }
    return 0;
}

const char *ini_keys_env_or(const char *name, const char *dflt)
{
    const char *v = getenv(name);
    return (v != NULL && v[0] != '\0') ? v : dflt;
}

void ini_keys_dir_of(const char *path, char *out, size_t len)
{
    const char *slash = strrchr(path, '/');
    if (slash == NULL) {
        (void)snprintf(out, len, ".");
    } else if (slash == path) {
        (void)snprintf(out, len, "/");
    } else {
        (void)snprintf(out, len, "%.*s", (int)(slash - path), path);
    }
}

int ini_keys_resolve(const char *arg, const char *dir, const char *base, const char *what,
                     char *out, size_t out_len, char err[INI_KEYS_ERR_LEN])
{
    const size_t n = strlen(arg);
    const int is_path = strchr(arg, '/') != NULL || (n >= 4u && strcmp(arg + n - 4u, ".ini") == 0);
    int w;
    if (n == 0u) {
        (void)snprintf(err, INI_KEYS_ERR_LEN, "empty %s name", what);
        return ini_keys_one_line(-1, err);
    }
    if (!is_path) {
        w = snprintf(out, out_len, "%s/%s.ini", dir, arg);
    } else if (arg[0] != '/' && base != NULL && base[0] != '\0') {
        w = snprintf(out, out_len, "%s/%s", base, arg);
    } else {
        w = snprintf(out, out_len, "%s", arg);
    }
    if (w < 0 || (size_t)w >= out_len) {
        (void)snprintf(err, INI_KEYS_ERR_LEN, "%.80s...: %s path too long", arg, what);
        return ini_keys_one_line(-1, err);
    }
    if (ini_keys_check_file(out, err) != 0) {
        if (!is_path) {
            (void)snprintf(err, INI_KEYS_ERR_LEN, "%s: no such %s (looked for %s)", arg, what, out);
        }
        return ini_keys_one_line(-1, err);
    }
    return 0;
}

/* inih over p (a file or a text), then the verdict */
static int load(parse_t *p, char err[INI_KEYS_ERR_LEN])
{
    const int line = ini_parse_stream(reader, p, handler, p);
    if (line != 0 && (!p->stop || line < p->err_line)) {
        /* inih's own (syntax) error came first */
        (void)fail(err, p->origin, line, NULL, NULL, NULL,
                   "syntax error (expected [section] or key = value)");
        return ini_keys_one_line(-2, err);
    }
    return ini_keys_one_line(p->stop ? -2 : 0, err);
}

int ini_keys_load(ini_keys_t *t, const char *path, char err[INI_KEYS_ERR_LEN])
{
    err[0] = '\0';
    if (ini_keys_check_file(path, err) != 0) {
        return -1;
    }
    parse_t p;
    memset(&p, 0, sizeof p);
    p.t = t;
    p.origin = path;
    p.err = err;
    p.f = fopen(path, "r");
    if (p.f == NULL) {
        (void)snprintf(err, INI_KEYS_ERR_LEN, "%s: cannot open: %s", path, strerror(errno));
        return ini_keys_one_line(-1, err);
    }
    const int rc = load(&p, err);
    (void)fclose(p.f);
    return rc;
}

int ini_keys_load_text(ini_keys_t *t, const char *text, const char *origin,
                       char err[INI_KEYS_ERR_LEN])
{
    err[0] = '\0';
    parse_t p;
    memset(&p, 0, sizeof p);
    p.t = t;
    p.origin = origin;
    p.err = err;
    p.text = text;
    return load(&p, err);
}

int ini_keys_set(ini_keys_t *t, int idx, const char *value, const char *origin,
                 char err[INI_KEYS_ERR_LEN])
{
    /* as a file's line would give it: without the blanks around it, and no
     * longer than a line may be */
    char v[INI_KEYS_MAX_LINE + 1u];
    while (*value == ' ' || *value == '\t') {
        value++;
    }
    size_t n = strlen(value);
    while (n > 0u && (value[n - 1u] == ' ' || value[n - 1u] == '\t')) {
        n--;
    }
    err[0] = '\0';
    if (n >= sizeof v) {
        (void)fail(err, origin, 0, &t->keys[idx], NULL, NULL, "value longer than %u characters",
                   INI_KEYS_MAX_LINE);
        return ini_keys_one_line(-2, err);
    }
    memcpy(v, value, n);
    v[n] = '\0';
    if (parse_into(t, idx, v, err, origin, 0) != 0) {
        return ini_keys_one_line(-2, err);
    }
    t->line[idx] = INI_KEYS_SET_BY_OVERRIDE;
    return 0;
}

int ini_keys_require(const ini_keys_t *t, const char *origin, char err[INI_KEYS_ERR_LEN])
{
    for (unsigned i = 0; i < t->nkeys; i++) {
        if ((t->keys[i].flags & IK_REQUIRED) != 0u && t->line[i] == 0) {
            (void)fail(err, origin, 0, &t->keys[i], NULL, NULL, "required key is missing");
            return ini_keys_one_line(-2, err);
        }
    }
    return 0;
}

/* --- writing and docs ---------------------------------------------------- */

void ini_keys_real_str(char *out, size_t len, double v)
{
    for (int prec = 15; prec <= 17; prec++) {
        (void)snprintf(out, len, "%.*g", prec, v);
        if (prec == 17 || strtod(out, NULL) == v) {
            return;
        }
    }
}

void ini_keys_format(const ini_keys_t *t, int idx, char *out, size_t len)
{
    const ini_key_t *k = &t->keys[idx];
    const void *f = slot(t, idx);
    switch (k->type) {
    case IK_REAL: ini_keys_real_str(out, len, *(const double *)f); break;
    case IK_UINT: (void)snprintf(out, len, "%u", *(const unsigned *)f); break;
    case IK_U64: (void)snprintf(out, len, "%llu", (unsigned long long)*(const uint64_t *)f); break;
    case IK_BOOL: (void)snprintf(out, len, "%s", *(const bool *)f ? "true" : "false"); break;
    case IK_ENUM: {
        const int v = *(const int *)f;
        int n = 0;
        while (k->names[n] != NULL) {
            n++;
        }
        (void)snprintf(out, len, "%s", (v >= 0 && v < n) ? k->names[v] : "?");
        break;
    }
    case IK_TEXT: (void)snprintf(out, len, "%s", (const char *)f); break;
    }
}

int ini_keys_write(FILE *f, const ini_keys_t *t, bool (*keep)(int idx, void *ctx), void *ctx)
{
    const char *sec = NULL;
    char v[INI_KEYS_TEXT_LEN + 8];
    for (unsigned i = 0; i < t->nkeys; i++) {
        if (keep != NULL && !keep((int)i, ctx)) {
            continue;
        }
        if (sec == NULL || strcmp(sec, t->keys[i].section) != 0) {
            sec = t->keys[i].section;
            if (fprintf(f, "%s[%s]\n", (i > 0) ? "\n" : "", sec) < 0) {
                return -1;
            }
        }
        ini_keys_format(t, (int)i, v, sizeof v);
        if (fprintf(f, "%s = %s\n", t->keys[i].key, v) < 0) {
            return -1;
        }
    }
    return (fflush(f) == 0 && !ferror(f)) ? 0 : -1;
}

void ini_keys_doc(FILE *f, const ini_keys_t *t)
{
    fprintf(f, "| section | key | unit | default | range | meaning |\n");
    fprintf(f, "|---|---|---|---|---|---|\n");
    for (unsigned i = 0; i < t->nkeys; i++) {
        const ini_key_t *k = &t->keys[i];
        char def[INI_KEYS_TEXT_LEN + 8], range[200];
        if ((k->flags & IK_REQUIRED) != 0u) {
            (void)snprintf(def, sizeof def, "**required**");
        } else if ((k->flags & IK_DERIVED) != 0u) {
            (void)snprintf(def, sizeof def, "—");
        } else {
            ini_keys_format(t, (int)i, def, sizeof def);
            if (k->type == IK_REAL) {
                (void)snprintf(def, sizeof def, "%.10g", *(const double *)slot(t, (int)i));
            }
            if (def[0] == '\0') {
                (void)snprintf(def, sizeof def, "(none)");
            }
        }
        switch (k->type) {
        case IK_REAL:
        case IK_UINT: (void)snprintf(range, sizeof range, "%g..%g", k->lo, k->hi); break;
        case IK_U64: (void)snprintf(range, sizeof range, "0..2^64-1"); break;
        case IK_BOOL: (void)snprintf(range, sizeof range, "true, false"); break;
        case IK_ENUM:
            range[0] = '\0';
            for (int j = 0; k->names[j] != NULL; j++) {
                strncat(range, (j > 0) ? ", " : "", sizeof range - strlen(range) - 1u);
                strncat(range, k->names[j], sizeof range - strlen(range) - 1u);
            }
            break;
        case IK_TEXT: (void)snprintf(range, sizeof range, "name or path"); break;
        }
        fprintf(f, "| %s | %s | %s | %s | %s | %s |\n", k->section, k->key,
                (k->unit != NULL && k->unit[0] != '\0') ? k->unit : "", def, range,
                (k->doc != NULL) ? k->doc : "");
    }
}
