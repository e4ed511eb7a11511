/* gen_md.c - writes an FMU's modelDescription.xml from the model it is
 * linked with (make fmu links it once with controller.c, once with
 * plant.c): the variables are the model's list (fmu_model.h), the
 * parameters' types, ranges, units and texts their keys' in the field lists,
 * and every start value is read through the FMI API from an instance, as an
 * importer would, so that the XML states what the binary does.
 *
 *   gen_md SOURCE...    the XML on stdout; SOURCE... are the files of the
 *                       FMU's sources/ folder (its <SourceFiles>)
 * Exit status 0, 2 when the model cannot be instantiated or initialised, 3
 * on a write error. */
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2/fmi2Functions.h"
#include "fmu_keys.h"
#include "fmu_model.h"

static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status,
                   fmi2String category, fmi2String message, ...)
{
    (void)env;
    (void)category;
    va_list ap;
    va_start(ap, message);
    fprintf(stderr, "gen_md: %s: status %d: ", name, (int)status);
    vfprintf(stderr, message, ap);
    fputc('\n', stderr);
    va_end(ap);
}

static void xml(FILE *f, const char *s)
{
    for (; *s != '\0'; s++) {
        switch (*s) {
        case '&': fputs("&amp;", f); break;
        case '<': fputs("&lt;", f); break;
        case '>': fputs("&gt;", f); break;
        case '"': fputs("&quot;", f); break;
        default:
            if ((unsigned char)*s < 32u) {
                fputc(' ', f);
            } else {
                fputc(*s, f);
            }
        }
    }
}

/* The variable's unit as FMI (and Modelica) importers spell one: the docs'
 * "kg m²", "N m s/rad", "rad/s³" as "kg.m2", "N.m.s/rad", "rad/s3"; a unit
 * that has no such spelling ("rad^½/s^3/2") is left out (its text says it). */
static const char *unit_of(const fmu_var_t *v, char *out, size_t len)
{
    const char *u = v->causality == FMU_PARAMETER ? v->key->unit : v->signal->unit;
    size_t n = 0;
    for (const char *p = u; *p != '\0'; p++) {
        const char *rep = NULL;
        char one[2] = {*p, '\0'};
        if (strncmp(p, "\xc2\xb2", 2) == 0) { /* superscript 2 */
            rep = "2";
            p++;
        } else if (strncmp(p, "\xc2\xb3", 2) == 0) { /* superscript 3 */
            rep = "3";
            p++;
        } else if (*p == ' ') {
            rep = ".";
        } else if (*p == '^' || (unsigned char)*p >= 0x80u) {
            return ""; /* a fractional power, or another character */
        } else {
            rep = one;
        }
        const size_t k = strlen(rep);
        if (n + k >= len) {
            return "";
        }
        memcpy(out + n, rep, k);
        n += k;
    }
    out[n] = '\0';
    return out;
}

static void real_str(char *out, size_t len, double x)
{
    if (isnan(x)) {
        (void)snprintf(out, len, "NaN");
    } else {
        ini_keys_real_str(out, len, x);
    }
}

/* the parameter's start value, through the API */
static int start_of(fmi2Component c, unsigned i, const fmu_var_t *v, char *out, size_t len)
{
    const fmi2ValueReference vr = i + 1u;
    fmi2Real r;
    fmi2Integer n;
    fmi2Boolean b;
    fmi2String s;
    switch (v->type) {
    case FMU_REAL:
        if (fmi2GetReal(c, &vr, 1, &r) != fmi2OK) return -1;
        real_str(out, len, r);
        return 0;
    case FMU_INTEGER:
        if (fmi2GetInteger(c, &vr, 1, &n) != fmi2OK) return -1;
        (void)snprintf(out, len, "%d", (int)n);
        return 0;
    case FMU_BOOLEAN:
        if (fmi2GetBoolean(c, &vr, 1, &b) != fmi2OK) return -1;
        (void)snprintf(out, len, "%s", b ? "true" : "false");
        return 0;
    default:
        if (fmi2GetString(c, &vr, 1, &s) != fmi2OK || s == NULL) return -1;
        (void)snprintf(out, len, "%s", s);
        return 0;
    }
}

static void units(FILE *f)
{
    fputs("  <UnitDefinitions>\n", f);
    for (unsigned i = 0; i < fmu_model.nvars; i++) {
        fmu_var_t v;
        fmu_model.var(i, &v);
        char ub[64], wb[64];
        const char *u = unit_of(&v, ub, sizeof ub);
        int seen = u[0] == '\0';
        for (unsigned j = 0; j < i && !seen; j++) {
            fmu_var_t w;
            fmu_model.var(j, &w);
            seen = strcmp(unit_of(&w, wb, sizeof wb), u) == 0;
        }
        if (!seen) {
            fputs("    <Unit name=\"", f);
            xml(f, u);
            fputs("\"/>\n", f);
        }
    }
    fputs("  </UnitDefinitions>\n", f);
}

static void types(FILE *f)
{
    fputs("  <TypeDefinitions>\n", f);
    for (unsigned i = 0; i < fmu_model.nvars; i++) {
        fmu_var_t v;
        fmu_model.var(i, &v);
        if (v.causality != FMU_PARAMETER || v.key->type != IK_ENUM) {
            continue;
        }
        fprintf(f, "    <SimpleType name=\"%s.%s\">\n      <Enumeration>\n", v.key->section,
                v.key->key);
        for (int k = 0; k < fmu_key_nnames(v.key); k++) {
            fputs("        <Item name=\"", f);
            xml(f, v.key->names[k]);
            fprintf(f, "\" value=\"%d\"/>\n", k + 1);
        }
        fputs("      </Enumeration>\n    </SimpleType>\n", f);
    }
    fputs("  </TypeDefinitions>\n", f);
}

static int variable(FILE *f, fmi2Component c, unsigned i)
{
    fmu_var_t v;
    fmu_model.var(i, &v);
    char name[160], start[INI_KEYS_TEXT_LEN + 8];
    fmu_var_name(&v, name, sizeof name);
    const char *doc = v.causality == FMU_PARAMETER ? v.key->doc : v.signal->doc;
    char pdoc[600];
    if (v.causality == FMU_PARAMETER) {
        if (start_of(c, i, &v, start, sizeof start) != 0) {
            return -1;
        }
        if (fmu_model.param_doc != NULL && fmu_model.param_doc(v.index) != NULL) {
            doc = fmu_model.param_doc(v.index);
        } else if ((v.key->flags & IK_DERIVED) && strcmp(start, "0") == 0) {
            /* a key derived when not given: its 0 is "not given", not a value */
            (void)snprintf(pdoc, sizeof pdoc, "0 = not given: derived; %s", doc);
            doc = pdoc;
        }
    }
    fprintf(f, "    <!-- %u --><ScalarVariable name=\"%s\" valueReference=\"%u\" ", i + 1u, name,
            i + 1u);
    switch (v.causality) {
    case FMU_PARAMETER:
        fputs("causality=\"parameter\" variability=\"fixed\" initial=\"exact\"", f);
        break;
    case FMU_INPUT:
        fprintf(f, "causality=\"input\" variability=\"%s\"",
                v.type == FMU_REAL ? "continuous" : "discrete");
        break;
    default:
        fprintf(f, "causality=\"output\" variability=\"%s\"",
                v.type == FMU_REAL ? "continuous" : "discrete");
        break;
    }
    fputs(" description=\"", f);
    xml(f, doc);
    fputs("\">\n      <", f);
    const int is_enum = v.causality == FMU_PARAMETER && v.key->type == IK_ENUM;
    fputs(is_enum ? "Enumeration" : fmu_type_names[v.type], f);
    if (is_enum) {
        fprintf(f, " declaredType=\"%s.%s\"", v.key->section, v.key->key);
    }
    if (v.causality == FMU_PARAMETER) {
        fputs(" start=\"", f);
        xml(f, start);
        fputc('"', f);
        double lo, hi;
        fmu_key_range(v.key, &lo, &hi);
        const double x = v.type == FMU_REAL ? strtod(start, NULL) : atof(start);
        /* a derived key's 0 ("not given") lies outside its range: no bounds then */
        if (!is_enum && lo < hi && x >= lo && x <= hi && v.type != FMU_BOOLEAN) {
            char a[40], b[40];
            real_str(a, sizeof a, lo);
            real_str(b, sizeof b, hi);
            if (v.type == FMU_INTEGER) {
                fprintf(f, " min=\"%.0f\" max=\"%.0f\"", lo, hi);
            } else {
                fprintf(f, " min=\"%s\" max=\"%s\"", a, b);
            }
        }
    } else if (v.causality == FMU_INPUT) {
        if (v.type == FMU_BOOLEAN) {
            fprintf(f, " start=\"%s\"", v.signal->start != 0.0 ? "true" : "false");
        } else if (v.type == FMU_INTEGER) {
            fprintf(f, " start=\"%d\"", (int)v.signal->start);
        } else {
            real_str(start, sizeof start, v.signal->start);
            fprintf(f, " start=\"%s\"", start);
        }
    }
    char ub[64];
    const char *u = unit_of(&v, ub, sizeof ub);
    if (v.type == FMU_REAL && u[0] != '\0') {
        fputs(" unit=\"", f);
        xml(f, u);
        fputc('"', f);
    }
    fputs("/>\n    </ScalarVariable>\n", f);
    return 0;
}

static void structure(FILE *f)
{
    const char *deps = fmu_model.feedthrough ? "" : " dependencies=\"\"";
    fputs("  <ModelStructure>\n    <Outputs>\n", f);
    for (unsigned i = 0; i < fmu_model.nvars; i++) {
        fmu_var_t v;
        fmu_model.var(i, &v);
        if (v.causality == FMU_OUTPUT) {
            fprintf(f, "      <Unknown index=\"%u\"%s/>\n", i + 1u, deps);
        }
    }
    fputs("    </Outputs>\n    <InitialUnknowns>\n", f);
    for (unsigned i = 0; i < fmu_model.nvars; i++) {
        fmu_var_t v;
        fmu_model.var(i, &v);
        if (v.causality == FMU_OUTPUT) {
            fprintf(f, "      <Unknown index=\"%u\"/>\n", i + 1u);
        }
    }
    fputs("    </InitialUnknowns>\n  </ModelStructure>\n", f);
}

int main(int argc, char **argv)
{
    const fmi2CallbackFunctions cb = {logger, calloc, free, NULL, NULL};
    fmi2Component c =
        fmi2Instantiate("gen_md", fmi2CoSimulation, fmu_model.guid, NULL, &cb, fmi2False,
                        fmi2False);
    if (c == NULL) {
        return 2;
    }
    FILE *f = stdout;
    fprintf(f, "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n"
               "<!-- written by fmu/gen_md.c from the model's variables (make fmu): do not "
               "edit -->\n"
               "<fmiModelDescription fmiVersion=\"2.0\" modelName=\"%s\" guid=\"%s\"\n"
               "  description=\"",
            fmu_model.id, fmu_model.guid);
    xml(f, fmu_model.description);
    fprintf(f, "\"\n  generationTool=\"iwip fmu/gen_md.c\" variableNamingConvention=\"structured\" "
               "numberOfEventIndicators=\"0\">\n"
               "  <CoSimulation modelIdentifier=\"%s\" needsExecutionTool=\"false\" "
               "canHandleVariableCommunicationStepSize=\"%s\"\n"
               "    canInterpolateInputs=\"false\" maxOutputDerivativeOrder=\"0\" "
               "canRunAsynchronuously=\"false\" canBeInstantiatedOnlyOncePerProcess=\"false\"\n"
               "    canNotUseMemoryManagementFunctions=\"false\" canGetAndSetFMUstate=\"false\" "
               "canSerializeFMUstate=\"false\" providesDirectionalDerivative=\"false\">\n",
            fmu_model.id, fmu_model.feedthrough ? "false" : "true");
    if (argc > 1) {
        fputs("    <SourceFiles>\n", f);
        for (int i = 1; i < argc; i++) {
            fputs("      <File name=\"", f);
            xml(f, argv[i]);
            fputs("\"/>\n", f);
        }
        fputs("    </SourceFiles>\n", f);
    }
    fputs("  </CoSimulation>\n", f);
    units(f);
    types(f);
    fputs("  <LogCategories>\n"
          "    <Category name=\"logStatusError\" description=\"why a call returned fmi2Error\"/>\n"
          "    <Category name=\"logStatusWarning\" description=\"warnings\"/>\n"
          "    <Category name=\"logAll\" description=\"parameters set (with "
          "fmi2SetDebugLogging on)\"/>\n  </LogCategories>\n", f);
    /* the model built from its defaults: the default experiment */
    if (fmi2EnterInitializationMode(c) != fmi2OK || fmi2ExitInitializationMode(c) != fmi2OK) {
        return 2;
    }
    double stop, step;
    fmu_model.experiment(fmu_instance_model(c), &stop, &step);
    char a[40], b[40];
    real_str(a, sizeof a, stop);
    real_str(b, sizeof b, step);
    fprintf(f, "  <DefaultExperiment startTime=\"0\" stopTime=\"%s\" stepSize=\"%s\"/>\n", a, b);
    fputs("  <ModelVariables>\n", f);
    for (unsigned i = 0; i < fmu_model.nvars; i++) {
        if (variable(f, c, i) != 0) {
            return 2;
        }
    }
    fputs("  </ModelVariables>\n", f);
    structure(f);
    fputs("</fmiModelDescription>\n", f);
    fmi2FreeInstance(c);
    return (fflush(f) == 0 && !ferror(f)) ? 0 : 3;
}
