/* json_out.h - the few JSON pieces the host programs write (run summaries,
 * counters): strings escaped per RFC 8259, numbers that round-trip, and null
 * for what JSON cannot hold (NaN, infinities). */
#ifndef JSON_OUT_H
#define JSON_OUT_H

#include <stdio.h>

/* "s" with '"', '\\' and control characters escaped (\uXXXX); bytes >= 0x80
 * are copied (UTF-8 passes through). */
void json_str(FILE *f, const char *s);

/* The shortest text that reads back as v, or null if not finite. */
void json_num(FILE *f, double v);

/* "key": "value" / "key": number, preceded by indent, followed by ",\n"
 * unless last (then "\n"). */
void json_kv_str(FILE *f, const char *indent, const char *key, const char *value, int last);
void json_kv_num(FILE *f, const char *indent, const char *key, double value, int last);

#endif /* JSON_OUT_H */
