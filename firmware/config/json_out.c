/* json_out.c - JSON strings and numbers. */
#include "json_out.h"

#include <math.h>

#include "ini_keys.h"

void json_str(FILE *f, const char *s)
{
    fputc('"', f);
    for (const unsigned char *p = (const unsigned char *)s; *p != 0u; p++) {
        switch (*p) {
        case '"': fputs("\\\"", f); break;
        case '\\': fputs("\\\\", f); break;
        case '\n': fputs("\\n", f); break;
        case '\r': fputs("\\r", f); break;
        case '\t': fputs("\\t", f); break;
        default:
            if (*p < 0x20u || *p == 0x7Fu) {
                fprintf(f, "\\u%04x", (unsigned)*p);
            } else {
                fputc((int)*p, f);
            }
            break;
        }
    }
    fputc('"', f);
}

void json_num(FILE *f, double v)
{
    if (isfinite(v)) {
        char b[32];
        ini_keys_real_str(b, sizeof b, v);
        fputs(b, f);
    } else {
        fputs("null", f);
    }
}

void json_kv_str(FILE *f, const char *indent, const char *key, const char *value, int last)
{
    fprintf(f, "%s\"%s\": ", indent, key);
    json_str(f, value);
    fputs(last ? "\n" : ",\n", f);
}

void json_kv_num(FILE *f, const char *indent, const char *key, double value, int last)
{
    fprintf(f, "%s\"%s\": ", indent, key);
    json_num(f, value);
    fputs(last ? "\n" : ",\n", f);
}
