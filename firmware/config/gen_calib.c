/* gen_calib.c - host tool: a calibration file -> what a target needs of it.
 *
 *   gen_calib [--fixed] [-C DIR] CALIB [KEY=VALUE ...] > calib.c   the C of fw_calib.h
 *   gen_calib --cvn [-C DIR] CALIB [KEY=VALUE ...]                 its CVN (0x........)
 *   gen_calib --canonical [-C DIR] CALIB [KEY=VALUE ...]           every key, canonical INI
 *   gen_calib --doc                                                the keys as Markdown
 * (an override may also be written calib.KEY=VALUE, as --set takes it)
 *
 * CALIB is a name (looked up as DIR/NAME.ini, DIR = -C, $IWIP_CALIB_DIR or
 * firmware/config) or a path; KEY=VALUE overrides single keys. It is read
 * exactly as iwip-fw reads it (calib_ini_load + calib_check); --fixed sets
 * arithmetic = fixed (the image's core decides) and runs ctrl_q31_cfg_from_f32
 * here on the host, so a Cortex-M0 image links no float code. Every value is
 * printed exactly (floats as hexadecimal literals). The field lists below
 * must name every member of the structs they print: a copy built from them
 * is compared byte for byte with the original, so a member added to a struct
 * but missing here stops the build instead of silently becoming 0 on the
 * target. Exit status: 0; 2 bad arguments or calibration; 3 unknown member. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "../core/ctrl_q31_cfg.h"
#include "../core/iwip_err.h"
#include "calib_ini.h"

/* X(member path, kind): F float, U unsigned, L int64, B bool, E enum red_mode, I int32; the
 * float core's list is CTRL_F32_CFG_FIELDS (ctrl_f32.h, shared with the PIL vector) */
#define Q31_FIELDS(X)                                                                             \
    X(dt, I) X(inertia, I)                                                                       \
    X(act.mode, U) X(act.a_cap, I) X(act.a_lim, I) X(act.a0, I) X(act.a1, I) X(act.inv_kt, I)     \
    X(act.d_c2, I) X(act.d_w, I) X(act.tc, I) X(act.b, I) X(act.w_c, I) X(act.inv_i, I)          \
    X(diff.tau, I) X(diff.half_tau2, I) X(diff.l13, I) X(diff.l12, I) X(diff.tl1, I)              \
    X(diff.eps_ang, I) X(diff.eps_rate, I) X(diff.eps_acc, I) X(diff.substeps, U)                 \
    X(diff.taylor, B) X(diff.mode, E) X(diff.model_a, I) X(diff.filter, U)                        \
    X(qc.dta, I) X(qc.k0, U) X(qc.implicit, U) X(qc.scaled, U) X(qc.ik, I) X(qc.ik2, I)      \
    X(qc.hak, I)                                                                      \
    X(ref.offset, I) X(ref.amplitude, I) X(ref.amp_w, I) X(ref.amp_w2, I) X(ref.dphase, U)        \
    X(ref.phase0, U) X(ref.step_k, U) X(ref.step, I)                                              \
    X(mom.k_ff, I) X(mom.kp, I) X(mom.kidt, I) X(mom.a, I) X(mom.lean_max, I) X(mom.e_on, I)

#define APP_FIELDS(X)                                                                             \
    X(enc_timeout, U) X(heartbeat_steps, U) X(enc_jump_max, U) X(enc_theta_max, U)                \
    X(cmd_max_raw, U) X(cmd_absurd_raw, U) X(wheel_speed_max, U) X(mot_timeout, U)               \
    X(cmd_mode, U) X(need_motor, U) X(engage_raw, U) X(abort_raw, U)                              \
    X(info.cvn, U) X(info.mlg, L) X(info.inertia, L) X(info.wheel_inertia, L)                     \
    X(info.amplitude, L)

static void put_F(const char *name, float v)
{
    printf("    .%s = %af, /* %.9g */\n", name, (double)v, (double)v);
}
static void put_U(const char *name, unsigned long v)
{
    printf("    .%s = %luu,\n", name, v);
}
#define put_U16 put_U
#define put_U8 put_U
static void put_L(const char *name, long long v)
{
    printf("    .%s = %lldLL,\n", name, v);
}
static void put_B(const char *name, bool v)
{
    printf("    .%s = %s,\n", name, v ? "true" : "false");
}
static void put_E(const char *name, int v)
{
    printf("    .%s = (enum red_mode)%d,\n", name, v);
}
static void put_I(const char *name, long v)
{
    /* INT32_MIN has no literal of type int32_t */
    if (v == -2147483647L - 1L) {
        printf("    .%s = -2147483647 - 1,\n", name);
    } else {
        printf("    .%s = %ld,\n", name, v);
    }
}

static int usage(void)
{
    fprintf(stderr, "usage: gen_calib [--fixed] [--cvn | --canonical] [-C DIR] CALIB "
                    "[KEY=VALUE ...]\n       gen_calib --doc\n");
    return 2;
}

static int member_missing(const char *type)
{
    fprintf(stderr, "gen_calib: %s has a member that the field list in "
                    "firmware/config/gen_calib.c does not name: add it\n", type);
    return 3;
}

/* Print `const TYPE SYMBOL = {...};` of the struct at VAL member by member
 * from the field list LIST, after checking that LIST names every member: a
 * copy built from it (both zeroed first) must equal the original byte for
 * byte. Evaluates to 0, or 3 from member_missing. */
#define COPY_MEMBER(m, kind) copy.m = (VAL).m;
#define PUT_MEMBER(m, kind) put_##kind(#m, (VAL).m);
#define PRINT_CHECKED(TYPE, LIST, SYMBOL)                                                         \
    do {                                                                                         \
        TYPE copy;                                                                               \
        memset(&copy, 0, sizeof copy);                                                           \
        LIST(COPY_MEMBER)                                                                        \
        if (memcmp(&copy, &(VAL), sizeof copy) != 0) {                                           \
            return member_missing(#TYPE);                                                        \
        }                                                                                        \
        printf("const " #TYPE " " SYMBOL " = {\n");                                              \
        LIST(PUT_MEMBER)                                                                         \
        printf("};\n");                                                                          \
    } while (0)

static int print_app(const calib_t *c)
{
    app_cfg_t a;
    memset(&a, 0, sizeof a);
    calib_app_cfg(c, &a);
#define VAL a
    PRINT_CHECKED(app_cfg_t, APP_FIELDS, "fw_calib_app");
#undef VAL
    printf("\n");
    return 0;
}

/* --fixed: the fixed-point core's configuration, converted here on the host */
static int print_law_q31(const ctrl_f32_cfg_t *cfg)
{
    ctrl_q31_cfg_t q;
    memset(&q, 0, sizeof q);
    if (ctrl_q31_cfg_from_f32(&q, cfg) != IWIP_OK) {
        fprintf(stderr, "gen_calib: does not fit the fixed-point formats\n");
        return 2;
    }
#define VAL q
    PRINT_CHECKED(ctrl_q31_cfg_t, Q31_FIELDS, "fw_calib_law_q31");
#undef VAL
    return 0;
}

static int print_law(const calib_t *c, int fixed)
{
    ctrl_f32_cfg_t cfg;
    calib_ctrl_f32_cfg(c, &cfg);
    if (!fixed) {
#define VAL cfg
        PRINT_CHECKED(ctrl_f32_cfg_t, CTRL_F32_CFG_FIELDS, "fw_calib_law_f32");
#undef VAL
        return 0;
    }
    return print_law_q31(&cfg);
}

/* A C string literal of s (a path: printable, but escape what C needs). */
static void put_cstr(const char *s)
{
    putchar('"');
    for (; *s != '\0'; s++) {
        if (*s == '"' || *s == '\\') {
            putchar('\\');
        }
        putchar(*s);
    }
    putchar('"');
}

/* The overrides of the command line as "calib.KEY=VALUE" (KEY=VALUE is taken
 * too), plus arithmetic=fixed with --fixed. */
#define GEN_MAX_SETS 256

int main(int argc, char **argv)
{
    enum { GEN_C, GEN_CVN, GEN_CANON } mode = GEN_C;
    int fixed = 0, modes = 0, i = 1;
    const char *dir = calib_ini_dir();
    for (; i < argc && argv[i][0] == '-'; i++) {
        if (strcmp(argv[i], "--fixed") == 0) {
            fixed = 1;
        } else if (strcmp(argv[i], "--cvn") == 0) {
            mode = GEN_CVN;
            modes++;
        } else if (strcmp(argv[i], "--canonical") == 0) {
            mode = GEN_CANON;
            modes++;
        } else if (strcmp(argv[i], "--doc") == 0 && argc == 2) {
            static calib_t d;
            static int line[CALIB_NKEYS];
            calib_defaults(&d);
            ini_keys_t t;
            calib_keys_bind(&t, &d, line);
            ini_keys_doc(stdout, &t);
            return (fflush(stdout) == 0 && !ferror(stdout)) ? 0 : 3;
        } else if (strcmp(argv[i], "-C") == 0 && i + 1 < argc) {
            dir = argv[++i];
        } else {
            return usage();
        }
    }
    if (i >= argc || modes > 1 || argc - i - 1 > GEN_MAX_SETS - 1) {
        return usage();
    }
    static char buf[GEN_MAX_SETS][INI_KEYS_MAX_LINE + 8u];
    static const char *sets[GEN_MAX_SETS];
    int nsets = 0;
    for (int k = i + 1; k < argc; k++, nsets++) {
        if (argv[k][0] == '-') {
            return usage(); /* options come before CALIB */
        }
        const int n = snprintf(buf[nsets], sizeof buf[nsets], "%s%s",
                               calib_ini_is_override(argv[k]) ? "" : "calib.", argv[k]);
        if (n < 0 || (size_t)n >= sizeof buf[nsets]) {
            fprintf(stderr, "gen_calib: %.60s...: override too long\n", argv[k]);
            return 2;
        }
        sets[nsets] = buf[nsets];
    }
    if (fixed) {
        sets[nsets++] = "calib.arithmetic=fixed";
    }
    static calib_file_t f;
    char err[INI_KEYS_ERR_LEN];
    if (calib_ini_open(&f, argv[i], dir, NULL, sets, nsets, "argument", err) != 0) {
        fprintf(stderr, "gen_calib: %s\n", err);
        return 2;
    }
    const char *path = f.path;
    const uint32_t cvn = calib_cvn(&f.c);
    const double te_us = f.c.te_s * 1e6;
    if (mode == GEN_CVN) {
        printf("0x%08x\n", (unsigned)cvn);
        return (fflush(stdout) == 0 && !ferror(stdout)) ? 0 : 3;
    }
    if (mode == GEN_CANON) {
        return calib_ini_write(stdout, &f) == 0 ? 0 : 3;
    }
    if (f.c.law != CALIB_LAW_HOSM) {
        /* the targets link the HOSM cores only (law_f32 / law_q31) */
        fprintf(stderr, "gen_calib: %s: [law] law: %s runs on the host only (MIL, SIL); the "
                        "target images carry law = hosm\n", path, calib_law_names[f.c.law]);
        return 2;
    }
    if (fabs(te_us - (double)llround(te_us)) > 1e-6) {
        /* a target's timer counts whole microseconds at best */
        fprintf(stderr, "gen_calib: %s: [law] te_s: %.9g s is not a whole number of "
                        "microseconds, which a target's period must be\n", path, f.c.te_s);
        return 2;
    }
    printf("/* generated by firmware/config/gen_calib%s from %s: do not edit */\n",
           fixed ? " --fixed" : "", path);
    printf("#include <stdbool.h>\n\n#include \"fw_calib.h\"\n\n");
    printf("const char fw_calib_source[] = ");
    put_cstr(path);
    printf(";\nconst uint32_t fw_calib_cvn = 0x%08xu;\n", (unsigned)cvn);
    printf("const uint32_t fw_calib_te_us = %ldu;\n\n", (long)llround(te_us));
    int rc = print_app(&f.c);
    if (rc == 0) {
        rc = print_law(&f.c, fixed);
    }
    if (fflush(stdout) != 0 || ferror(stdout)) {
        fprintf(stderr, "gen_calib: stdout: write failed\n");
        return 3;
    }
    return rc;
}
