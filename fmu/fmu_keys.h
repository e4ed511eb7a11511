/* fmu_keys.h - a key of a field list (ini_keys.h) as an FMI variable: its
 * base type (IK_ENUM an enumeration, items 1..n in the order of its names;
 * IK_UINT and IK_U64 an Integer, IK_U64 within 0..2^31-1), its range, its
 * value, and an FMI value as the key's text (what an override is made of). */
#ifndef FMU_KEYS_H
#define FMU_KEYS_H

#include "fmu_model.h"

fmu_type_t fmu_key_type(const ini_key_t *k);
int fmu_key_nnames(const ini_key_t *k);
/* the FMI min/max (lo == hi: none) */
void fmu_key_range(const ini_key_t *k, double *lo, double *hi);
/* key idx's current value; a String points into the table's target */
void fmu_key_get(const ini_keys_t *t, int idx, fmu_value_t *v);
/* the text an override of k by v is (ini_keys_set checks its range); 0, or
 * -2 with a one-line err (not finite, negative, no such item) */
int fmu_key_text(const ini_key_t *k, const fmu_value_t *v, char *out, size_t len,
                 char err[INI_KEYS_ERR_LEN]);

/* A model's variables in order: its parameters (the keys of a table, but
 * for the one at index `skip`, -1 none), its inputs, its outputs. */
typedef struct {
    const ini_key_t *keys;
    int nkeys;
    int skip;
    const fmu_signal_t *in;
    int nin;
    const fmu_signal_t *out;
    int nout;
} fmu_vars_t;
unsigned fmu_vars_count(const fmu_vars_t *d);
void fmu_vars_get(const fmu_vars_t *d, unsigned i, fmu_var_t *v);
/* the variable's name: "section.key" for a parameter, the signal's own */
void fmu_var_name(const fmu_var_t *v, char *out, size_t len);
/* the FMI base types' names, by fmu_type_t */
extern const char *const fmu_type_names[4];
/* the inputs' start values */
void fmu_vars_start(const fmu_vars_t *d, fmu_value_t *in);

#endif /* FMU_KEYS_H */
