/* fmi2_wrap.c - the FMI 2.0 co-simulation API over an fmu_model_t
 * (fmu_model.h), once for both FMUs.
 *
 * State machine (FMI 2.0.4, 4.2.4): instantiated -> (fmi2SetupExperiment)
 * -> initialization mode -> step mode -> terminated; any fmi2Error puts the
 * instance in the error state, which fmi2Reset or fmi2FreeInstance leave.
 * Every call checks its state, every value reference its type and causality,
 * and every refusal is logged (category logStatusError, whatever
 * fmi2SetDebugLogging says) before fmi2Error is returned: nothing an importer
 * passes makes this code crash or abort. Parameters (variability fixed) are
 * set in the instantiated state or in initialization mode; inputs at any time
 * before termination; outputs are read from initialization mode on (the
 * model is built from its parameters then, so a master that propagates
 * outputs before fmi2ExitInitializationMode, as fmpy's container does, sees
 * the values at the start time). Memory comes from the importer's
 * allocateMemory, once per instance. */
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2/fmi2Functions.h"
#include "fmu_keys.h"
#include "fmu_model.h"

typedef enum { ST_INSTANTIATED, ST_INIT, ST_STEP, ST_TERMINATED, ST_ERROR } state_t;

struct fmu_log {
    fmi2CallbackFunctions cb;
    const char *name;
    int on; /* fmi2SetDebugLogging: info messages too */
};

typedef struct {
    struct fmu_log log;
    char name[128];
    state_t state;
    int built;           /* the model is built from the current parameters */
    double time;         /* the next communication point */
    void *m;             /* the model's instance, after this header */
} inst_t;

static const char *const state_names[] = {"instantiated", "initialization mode", "step mode",
                                          "terminated", "error"};

void fmu_logf(fmu_log_t *log, int status, const char *fmt, ...)
{
    if (log == NULL || log->cb.logger == NULL || (status == FMU_LOG_INFO && !log->on)) {
        return;
    }
    char buf[768], msg[2 * sizeof buf];
    va_list ap;
    va_start(ap, fmt);
    (void)vsnprintf(buf, sizeof buf, fmt, ap);
    va_end(ap);
    /* The message is formatted here and passed as the format with no
     * arguments, its '%' doubled: a printf-style logger prints it as is, and
     * a logger that cannot take C varargs (a Python ctypes callback) gets it
     * whole, with no need for a formatting proxy (fmpy's keeps one global
     * logger, which a freed callback leaves dangling). */
    size_t n = 0;
    for (const char *p = buf; *p != '\0' && n + 2u < sizeof msg; p++) {
        msg[n++] = *p;
        if (*p == '%') {
            msg[n++] = '%';
        }
    }
    msg[n] = '\0';
    const char *cat = status >= FMU_LOG_ERROR ? "logStatusError"
                      : status == FMU_LOG_WARNING ? "logStatusWarning" : "logAll";
    log->cb.logger(log->cb.componentEnvironment, log->name, (fmi2Status)status, cat, msg);
}

static fmi2Status fail(inst_t *in)
{
    in->state = ST_ERROR;
    return fmi2Error;
}

/* is the call allowed in this state? (logs and fails it otherwise) */
static int allowed(inst_t *in, const char *fn, unsigned mask)
{
    if ((mask >> in->state) & 1u) {
        return 1;
    }
    fmu_logf(&in->log, FMU_LOG_ERROR, "%s: not allowed in the %s state", fn,
             state_names[in->state]);
    in->state = ST_ERROR;
    return 0;
}
#define S(x) (1u << (x))
#define ANY_LIVE (S(ST_INSTANTIATED) | S(ST_INIT) | S(ST_STEP) | S(ST_TERMINATED) | S(ST_ERROR))

static void var_name(unsigned i, char *out, size_t len)
{
    fmu_var_t v;
    fmu_model.var(i, &v);
    fmu_var_name(&v, out, len);
}

/* look vr up: its variable, checked against the type asked for */
static int lookup(inst_t *in, const char *fn, fmi2ValueReference vr, fmu_type_t type,
                  fmu_var_t *v)
{
    if (vr < 1u || vr > fmu_model.nvars) {
        fmu_logf(&in->log, FMU_LOG_ERROR, "%s: no variable has value reference %u", fn,
                 (unsigned)vr);
        return 0;
    }
    fmu_model.var(vr - 1u, v);
    if (v->type != type) {
        char name[160];
        var_name(vr - 1u, name, sizeof name);
        fmu_logf(&in->log, FMU_LOG_ERROR, "%s: %s (value reference %u) is a%s %s", fn, name,
                 (unsigned)vr, v->type == FMU_INTEGER ? "n" : "", fmu_type_names[v->type]);
        return 0;
    }
    return 1;
}

static int build(inst_t *in)
{
    if (!in->built) {
        if (fmu_model.build(in->m, &in->log) != 0) {
            return -1;
        }
        in->built = 1;
    }
    return 0;
}

static fmi2Status set_value(inst_t *in, const char *fn, fmi2ValueReference vr, fmu_type_t type,
                            const fmu_value_t *val)
{
    fmu_var_t v;
    if (!lookup(in, fn, vr, type, &v)) {
        return fail(in);
    }
    char name[160];
    var_name(vr - 1u, name, sizeof name);
    if (v.causality == FMU_OUTPUT) {
        fmu_logf(&in->log, FMU_LOG_ERROR, "%s: %s is an output: it cannot be set", fn, name);
        return fail(in);
    }
    if (v.causality == FMU_INPUT) {
        return fmu_model.set_input(in->m, v.index, val, &in->log) == 0 ? fmi2OK : fail(in);
    }
    if (in->state != ST_INSTANTIATED && in->state != ST_INIT) {
        fmu_logf(&in->log, FMU_LOG_ERROR, "%s: %s is a fixed parameter: set it before "
                 "fmi2ExitInitializationMode", fn, name);
        return fail(in);
    }
    char text[INI_KEYS_TEXT_LEN + 8], now[INI_KEYS_TEXT_LEN + 8], err[INI_KEYS_ERR_LEN];
    if (fmu_key_text(v.key, val, text, sizeof text, err) != 0) {
        fmu_logf(&in->log, FMU_LOG_ERROR, "%s: %s", fn, err);
        return fail(in);
    }
    ini_keys_t t;
    fmu_model.keys(in->m, &t);
    ini_keys_format(&t, v.index, now, sizeof now);
    if (strcmp(text, now) == 0) {
        return fmi2OK; /* its value already: not an override (a master setting every start value) */
    }
    if (fmu_model.set_param(in->m, v.index, text, &in->log) != 0) {
        return fail(in);
    }
    fmu_logf(&in->log, FMU_LOG_INFO, "%s = %s", name, text);
    in->built = 0;
    return fmi2OK;
}

static fmi2Status get_value(inst_t *in, const char *fn, fmi2ValueReference vr, fmu_type_t type,
                            fmu_value_t *val)
{
    fmu_var_t v;
    if (!lookup(in, fn, vr, type, &v)) {
        return fail(in);
    }
    if (v.causality == FMU_PARAMETER) {
        ini_keys_t t;
        fmu_model.keys(in->m, &t);
        fmu_key_get(&t, v.index, val);
        return fmi2OK;
    }
    if (v.causality == FMU_INPUT) {
        fmu_model.get_input(in->m, v.index, val);
        return fmi2OK;
    }
    if (in->state == ST_INSTANTIATED) {
        fmu_logf(&in->log, FMU_LOG_ERROR, "%s: outputs are available from "
                 "fmi2EnterInitializationMode on", fn);
        return fail(in);
    }
    if (build(in) != 0) {
        return fail(in);
    }
    return fmu_model.get_output(in->m, v.index, val, &in->log) == 0 ? fmi2OK : fail(in);
}

void *fmu_instance_model(void *c)
{
    return c != NULL ? ((inst_t *)c)->m : NULL;
}

/* --- the API ------------------------------------------------------------- */

const char *fmi2GetTypesPlatform(void)
{
    return fmi2TypesPlatform;
}

const char *fmi2GetVersion(void)
{
    return fmi2Version;
}

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories,
                               const fmi2String categories[])
{
    inst_t *in = c;
    if (in == NULL) {
        return fmi2Error;
    }
    (void)nCategories;
    (void)categories;
    in->log.on = loggingOn ? 1 : 0;
    return fmi2OK;
}

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation,
                              const fmi2CallbackFunctions *functions, fmi2Boolean visible,
                              fmi2Boolean loggingOn)
{
    (void)fmuResourceLocation; /* everything is compiled in: a container passes none */
    (void)visible;
    struct fmu_log early = {{0}, instanceName != NULL ? instanceName : "?", 1};
    if (functions != NULL) {
        early.cb = *functions;
    }
    if (functions == NULL || functions->logger == NULL) {
        return NULL; /* the standard requires both; nothing to report to */
    }
    if (fmuType != fmi2CoSimulation) {
        fmu_logf(&early, FMU_LOG_ERROR, "fmi2Instantiate: %s is a co-simulation FMU only",
                 fmu_model.id);
        return NULL;
    }
    if (fmuGUID == NULL || strcmp(fmuGUID, fmu_model.guid) != 0) {
        fmu_logf(&early, FMU_LOG_ERROR, "fmi2Instantiate: GUID %s is not this FMU's (%s): "
                 "the modelDescription.xml is from another build", fmuGUID ? fmuGUID : "(null)",
                 fmu_model.guid);
        return NULL;
    }
    const size_t size = sizeof(inst_t) + fmu_model.size;
    inst_t *in = functions->allocateMemory != NULL ? functions->allocateMemory(1u, size) : NULL;
    if (in == NULL) {
        fmu_logf(&early, FMU_LOG_ERROR, "fmi2Instantiate: out of memory (%zu bytes)", size);
        return NULL;
    }
    memset(in, 0, size);
    in->log.cb = *functions;
    (void)snprintf(in->name, sizeof in->name, "%s", instanceName != NULL ? instanceName : "?");
    in->log.name = in->name;
    in->log.on = loggingOn ? 1 : 0;
    in->m = (char *)in + sizeof(inst_t);
    if (fmu_model.init(in->m, &in->log) != 0) {
        functions->freeMemory(in);
        return NULL;
    }
    in->state = ST_INSTANTIATED;
    return in;
}

void fmi2FreeInstance(fmi2Component c)
{
    inst_t *in = c;
    if (in != NULL && in->log.cb.freeMemory != NULL) {
        in->log.cb.freeMemory(in);
    }
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined, fmi2Real tolerance,
                               fmi2Real startTime, fmi2Boolean stopTimeDefined,
                               fmi2Real stopTime)
{
    inst_t *in = c;
    (void)toleranceDefined;
    (void)tolerance;
    (void)stopTimeDefined;
    (void)stopTime;
    if (in == NULL || !allowed(in, "fmi2SetupExperiment", S(ST_INSTANTIATED))) {
        return fmi2Error;
    }
    if (!isfinite(startTime)) {
        fmu_logf(&in->log, FMU_LOG_ERROR, "fmi2SetupExperiment: start time %g", startTime);
        return fail(in);
    }
    in->time = startTime;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c)
{
    inst_t *in = c;
    if (in == NULL || !allowed(in, "fmi2EnterInitializationMode", S(ST_INSTANTIATED))) {
        return fmi2Error;
    }
    in->state = ST_INIT;
    return fmi2OK;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c)
{
    inst_t *in = c;
    if (in == NULL || !allowed(in, "fmi2ExitInitializationMode", S(ST_INIT))) {
        return fmi2Error;
    }
    if (build(in) != 0) {
        return fail(in);
    }
    in->state = ST_STEP;
    return fmi2OK;
}

fmi2Status fmi2Terminate(fmi2Component c)
{
    inst_t *in = c;
    if (in == NULL || !allowed(in, "fmi2Terminate", S(ST_STEP) | S(ST_INIT))) {
        return fmi2Error;
    }
    in->state = ST_TERMINATED;
    return fmi2OK;
}

fmi2Status fmi2Reset(fmi2Component c)
{
    inst_t *in = c;
    if (in == NULL) {
        return fmi2Error;
    }
    memset(in->m, 0, fmu_model.size);
    in->built = 0;
    in->time = 0.0;
    if (fmu_model.init(in->m, &in->log) != 0) {
        return fail(in);
    }
    in->state = ST_INSTANTIATED;
    return fmi2OK;
}

#define SETTER(FN, CTYPE, TYPE, FIELD, CONV)                                                       \
    fmi2Status FN(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const CTYPE value[]) \
    {                                                                                              \
        inst_t *in = c;                                                                            \
        if (in == NULL ||                                                                          \
            !allowed(in, #FN, S(ST_INSTANTIATED) | S(ST_INIT) | S(ST_STEP))) {                     \
            return fmi2Error;                                                                      \
        }                                                                                          \
        if (nvr > 0u && (vr == NULL || value == NULL)) {                                           \
            fmu_logf(&in->log, FMU_LOG_ERROR, "%s: NULL array", #FN);                              \
            return fail(in);                                                                       \
        }                                                                                          \
        for (size_t i = 0; i < nvr; i++) {                                                         \
            fmu_value_t v;                                                                         \
            memset(&v, 0, sizeof v);                                                               \
            v.FIELD = CONV(value[i]);                                                              \
            if (set_value(in, #FN, vr[i], TYPE, &v) != fmi2OK) {                                   \
                return fmi2Error;                                                                  \
            }                                                                                      \
        }                                                                                          \
        return fmi2OK;                                                                             \
    }
#define AS_IS(x) (x)
#define AS_BOOL(x) ((x) ? 1 : 0)
SETTER(fmi2SetReal, fmi2Real, FMU_REAL, r, AS_IS)
SETTER(fmi2SetInteger, fmi2Integer, FMU_INTEGER, i, AS_IS)
SETTER(fmi2SetBoolean, fmi2Boolean, FMU_BOOLEAN, i, AS_BOOL)
SETTER(fmi2SetString, fmi2String, FMU_STRING, s, AS_IS)

#define GETTER(FN, CTYPE, TYPE, EXPR)                                                              \
    fmi2Status FN(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, CTYPE value[])       \
    {                                                                                              \
        inst_t *in = c;                                                                            \
        if (in == NULL || !allowed(in, #FN, ANY_LIVE)) {                                           \
            return fmi2Error;                                                                      \
        }                                                                                          \
        if (nvr > 0u && (vr == NULL || value == NULL)) {                                           \
            fmu_logf(&in->log, FMU_LOG_ERROR, "%s: NULL array", #FN);                              \
            return fail(in);                                                                       \
        }                                                                                          \
        for (size_t i = 0; i < nvr; i++) {                                                         \
            fmu_value_t v;                                                                         \
            if (get_value(in, #FN, vr[i], TYPE, &v) != fmi2OK) {                                   \
                return fmi2Error;                                                                  \
            }                                                                                      \
            value[i] = EXPR;                                                                       \
        }                                                                                          \
        return fmi2OK;                                                                             \
    }
GETTER(fmi2GetReal, fmi2Real, FMU_REAL, v.r)
GETTER(fmi2GetInteger, fmi2Integer, FMU_INTEGER, v.i)
GETTER(fmi2GetBoolean, fmi2Boolean, FMU_BOOLEAN, v.i ? fmi2True : fmi2False)
GETTER(fmi2GetString, fmi2String, FMU_STRING, v.s)

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint,
                      fmi2Real communicationStepSize,
                      fmi2Boolean noSetFMUStatePriorToCurrentPoint)
{
    inst_t *in = c;
    (void)noSetFMUStatePriorToCurrentPoint;
    if (in == NULL || !allowed(in, "fmi2DoStep", S(ST_STEP))) {
        return fmi2Error;
    }
    const double t = currentCommunicationPoint, h = communicationStepSize;
    if (!isfinite(t) || !isfinite(h) || !(h > 0.0)) {
        fmu_logf(&in->log, FMU_LOG_ERROR, "fmi2DoStep: step %g s from %g s: the step must be "
                 "positive and finite", h, t);
        return fail(in);
    }
    if (fabs(t - in->time) > 1e-9 * fmax(1.0, fabs(in->time))) {
        fmu_logf(&in->log, FMU_LOG_ERROR, "fmi2DoStep: communication point %.17g s is not this "
                 "FMU's time %.17g s (no rollback: canGetAndSetFMUstate is false)", t, in->time);
        return fail(in);
    }
    if (fmu_model.step(in->m, t, h, &in->log) != 0) {
        return fail(in);
    }
    in->time = t + h;
    return fmi2OK;
}

fmi2Status fmi2CancelStep(fmi2Component c)
{
    inst_t *in = c;
    if (in != NULL) {
        fmu_logf(&in->log, FMU_LOG_ERROR, "fmi2CancelStep: fmi2DoStep is synchronous here");
        return fail(in);
    }
    return fmi2Error;
}

static fmi2Status unsupported(fmi2Component c, const char *fn)
{
    inst_t *in = c;
    if (in != NULL) {
        fmu_logf(&in->log, FMU_LOG_ERROR, "%s: not supported by this FMU (see its "
                 "modelDescription.xml capabilities)", fn);
        return fail(in);
    }
    return fmi2Error;
}

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value)
{
    (void)s;
    (void)value;
    return c != NULL ? fmi2Discard : fmi2Error; /* no asynchronous step: nothing pending */
}

fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value)
{
    inst_t *in = c;
    if (in == NULL || value == NULL) {
        return fmi2Error;
    }
    if (s == fmi2LastSuccessfulTime) {
        *value = in->time;
        return fmi2OK;
    }
    return fmi2Discard;
}

fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *value)
{
    (void)s;
    (void)value;
    return c != NULL ? fmi2Discard : fmi2Error;
}

fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value)
{
    if (c == NULL || value == NULL) {
        return fmi2Error;
    }
    if (s == fmi2Terminated) {
        *value = fmi2False; /* the FMU never ends a simulation by itself */
        return fmi2OK;
    }
    return fmi2Discard;
}

fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value)
{
    (void)s;
    (void)value;
    return c != NULL ? fmi2Discard : fmi2Error;
}

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *FMUstate)
{
    (void)FMUstate;
    return unsupported(c, "fmi2GetFMUstate");
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate FMUstate)
{
    (void)FMUstate;
    return unsupported(c, "fmi2SetFMUstate");
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *FMUstate)
{
    (void)FMUstate;
    return unsupported(c, "fmi2FreeFMUstate");
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate FMUstate, size_t *size)
{
    (void)FMUstate;
    (void)size;
    return unsupported(c, "fmi2SerializedFMUstateSize");
}

fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate FMUstate, fmi2Byte serializedState[],
                                 size_t size)
{
    (void)FMUstate;
    (void)serializedState;
    (void)size;
    return unsupported(c, "fmi2SerializeFMUstate");
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte serializedState[], size_t size,
                                   fmi2FMUstate *FMUstate)
{
    (void)serializedState;
    (void)size;
    (void)FMUstate;
    return unsupported(c, "fmi2DeSerializeFMUstate");
}

fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference vUnknown_ref[],
                                        size_t nUnknown, const fmi2ValueReference vKnown_ref[],
                                        size_t nKnown, const fmi2Real dvKnown[],
                                        fmi2Real dvUnknown[])
{
    (void)vUnknown_ref;
    (void)nUnknown;
    (void)vKnown_ref;
    (void)nKnown;
    (void)dvKnown;
    (void)dvUnknown;
    return unsupported(c, "fmi2GetDirectionalDerivative");
}

fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                       const fmi2Integer order[], const fmi2Real value[])
{
    (void)vr;
    (void)nvr;
    (void)order;
    (void)value;
    return unsupported(c, "fmi2SetRealInputDerivatives");
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                        const fmi2Integer order[], fmi2Real value[])
{
    (void)vr;
    (void)nvr;
    (void)order;
    (void)value;
    return unsupported(c, "fmi2GetRealOutputDerivatives");
}
