/* fmu_model.h - what an FMU of this repository is made of: a list of
 * variables and a few hooks. fmi2_wrap.c implements the FMI 2.0
 * co-simulation API once over it (the state machine, the value references,
 * the type and causality checks, the logging), in the structure of the
 * Modelica Association's Reference-FMUs (a generic fmi2Functions.c over a
 * model's own calculateValues/doStep); gen_md.c writes modelDescription.xml
 * from the same list, so the XML and the binary cannot disagree.
 *
 * Variables: value reference = index + 1. A parameter is a key of a field
 * list (calib.h CALIB_FIELDS, scenario.h SCENARIO_FIELDS): its type, range,
 * unit and text come from the key; it is set as an override of that key,
 * with the same checks as `--set`. Inputs and outputs are the model's
 * signals. */
#ifndef FMU_MODEL_H
#define FMU_MODEL_H

#include <stdarg.h>
#include <stddef.h>

#include "../firmware/config/ini_keys.h"

typedef enum { FMU_REAL, FMU_INTEGER, FMU_BOOLEAN, FMU_STRING } fmu_type_t;
typedef enum { FMU_PARAMETER, FMU_INPUT, FMU_OUTPUT } fmu_causality_t;

/* An input or output. */
typedef struct {
    const char *name;
    fmu_type_t type;
    const char *unit; /* "" none */
    double start;     /* inputs (Boolean: 0/1) */
    const char *doc;
} fmu_signal_t;

/* One variable, as the wrapper and the generator see it. */
typedef struct {
    fmu_causality_t causality;
    fmu_type_t type;
    const ini_key_t *key;       /* parameters: the key */
    const fmu_signal_t *signal; /* inputs and outputs */
    int index;                  /* the key's index in its table, or the signal's in its list */
} fmu_var_t;

/* A value in the FMI base type of its variable. */
typedef struct {
    double r;      /* Real */
    int i;         /* Integer, Boolean (0/1), an enumeration's item (1-based) */
    const char *s; /* String */
} fmu_value_t;

/* Messages go to the importer's logger: fmu_logf(log, FMU_LOG_ERROR, ...). */
enum { FMU_LOG_INFO = 0, FMU_LOG_WARNING = 1, FMU_LOG_ERROR = 3 };
typedef struct fmu_log fmu_log_t;
void fmu_logf(fmu_log_t *log, int status, const char *fmt, ...)
    __attribute__((format(printf, 3, 4)));

typedef struct {
    const char *id;          /* modelIdentifier: the shared library's name */
    const char *guid;
    const char *description;
    size_t size;             /* of an instance */
    unsigned nvars;
    void (*var)(unsigned i, fmu_var_t *v);
    /* fill an instance (zeroed) with its defaults; 0, or -1 logged */
    int (*init)(void *m, fmu_log_t *log);
    /* the parameters' key table, bound to the instance's current values */
    void (*keys)(void *m, ini_keys_t *t);
    /* an override of key idx by its text (checked); 0, or -1 logged */
    int (*set_param)(void *m, int idx, const char *text, fmu_log_t *log);
    /* build what the parameters describe (called before outputs are read in
     * initialization mode and at its exit, again after a parameter changed);
     * 0, or -1 logged */
    int (*build)(void *m, fmu_log_t *log);
    /* inputs: 0, or -1 logged (a value the signal cannot take) */
    int (*set_input)(void *m, int idx, const fmu_value_t *v, fmu_log_t *log);
    /* an input's current value */
    void (*get_input)(void *m, int idx, fmu_value_t *v);
    /* outputs, once built: 0, or -1 logged */
    int (*get_output)(void *m, int idx, fmu_value_t *v, fmu_log_t *log);
    /* one communication step from t over h; 0, or -1 logged */
    int (*step)(void *m, double t, double h, fmu_log_t *log);
    /* the DefaultExperiment: stop time and step size of the defaults */
    void (*experiment)(void *m, double *stop, double *step);
    /* a parameter's text where the key's own does not fit an FMU (NULL: the
     * key's); may itself be NULL */
    const char *(*param_doc)(int idx);
    /* outputs that depend on inputs at the same communication point */
    int feedthrough;
} fmu_model_t;

/* An instance's model (for gen_md, which reads the default experiment). */
void *fmu_instance_model(void *c);

/* The model this library is (controller.c or plant.c defines it). */
extern const fmu_model_t fmu_model;

#endif /* FMU_MODEL_H */
