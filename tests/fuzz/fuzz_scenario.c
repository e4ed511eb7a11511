/* fuzz_scenario.c - the scenario and calibration loaders (host_sim/scenario.c,
 * firmware/config over inih) under arbitrary files.
 *
 * Input: up to the first NUL, the scenario file; up to the second NUL, the
 * calibration file (no second NUL: firmware/config/paper.ini, so that inputs
 * of the scenario-only format still exercise the whole path); after it, up to
 * four '\n'-separated "section.key=value" overrides (calib.KEY=VALUE for the
 * calibration), as --set gives them. Each file is written to an in-memory file
 * (memfd; an unlinked temp file where memfd is missing) and opened by path,
 * /proc/self/fd/N, so the loaders' own reader is exercised; the calibration
 * is passed as --calib would be.
 *
 * Per input: scenario_open; on success the canonical re-serialisation of both
 * files (scenario_write, calib_ini_write) is loaded again and written again;
 * then ctrl_f32_init, ctrl_q31_cfg_from_f32 (+ ctrl_q31_init) and a few steps
 * of each core that accepted the configuration.
 *
 * Invariants: no sanitizer finding; every non-zero return is -2 (both files
 * exist) and leaves a non-empty, NUL-terminated, one-line (no '\n' or '\r')
 * message shorter than SCENARIO_ERR_LEN; a success leaves the cross-key
 * checks true (te <= duration, t0 < duration); the canonical form loads
 * without error, gives the same canonical text again (so every value
 * survived: reals are written to round-trip) and the same derived run (noise
 * std, initial angle, plant, seed); C2 of every accepted core is finite and
 * within c2_max when set.
 *
 * Set FUZZ_SCENARIO_VERBOSE=1 (replay build) to print each input's verdict. */
#define _GNU_SOURCE 1
#include <math.h>
#include <string.h>
#include <sys/mman.h>
#include <unistd.h>

#include "../../firmware/core/ctrl_f32.h"
#include "../../firmware/core/ctrl_q31_cfg.h"
#include "../../firmware/core/iwip_err.h"
#include "../../host_sim/scenario.h"
#include "fuzz.h"

#define MAX_SETS 4
#define N_STEPS 8

typedef struct {
    int fd;
    char path[64];
} memfile_t;

static memfile_t g_scn, g_cal, g_scn2, g_cal2;
static int g_verbose, g_init;

static void memfile_open(memfile_t *m, const char *name)
{
    m->fd = -1;
#ifdef MFD_CLOEXEC
    m->fd = memfd_create(name, MFD_CLOEXEC);
#endif
    if (m->fd < 0) {
        char tmpl[] = "/tmp/iwip-fuzz-scenario-XXXXXX";
        m->fd = mkstemp(tmpl);
        if (m->fd >= 0) {
            (void)unlink(tmpl); /* still reachable through /proc/self/fd */
        }
    }
    if (m->fd < 0) {
        perror("fuzz_scenario: memfd/mkstemp");
        abort();
    }
    snprintf(m->path, sizeof m->path, "/proc/self/fd/%d", m->fd);
}

int LLVMFuzzerInitialize(int *argc, char ***argv)
{
    (void)argc;
    (void)argv;
    memfile_open(&g_scn, "iwip-fuzz-scenario");
    memfile_open(&g_cal, "iwip-fuzz-calib");
    memfile_open(&g_scn2, "iwip-fuzz-scenario-canon");
    memfile_open(&g_cal2, "iwip-fuzz-calib-canon");
    g_verbose = getenv("FUZZ_SCENARIO_VERBOSE") != NULL;
    g_init = 1;
    return 0;
}

static void memfile_write(const memfile_t *m, const void *p, size_t n)
{
    FUZZ_CHECK(ftruncate(m->fd, 0) == 0, "ftruncate");
    size_t off = 0u;
    while (off < n) {
        const ssize_t w = pwrite(m->fd, (const char *)p + off, n - off, (off_t)off);
        FUZZ_CHECK(w > 0, "pwrite");
        off += (size_t)w;
    }
}

static void check_err(int rc, const char err[SCENARIO_ERR_LEN], const char *where)
{
    if (rc == 0) {
        return;
    }
    FUZZ_CHECK(rc == -2, "%s returned %d (both files exist): %s", where, rc, err);
    const void *nul = memchr(err, '\0', SCENARIO_ERR_LEN);
    FUZZ_CHECK(nul != NULL, "%s: message not NUL-terminated", where);
    FUZZ_CHECK(err[0] != '\0', "%s: error %d without a message", where, rc);
    FUZZ_CHECK(strpbrk(err, "\n\r") == NULL, "%s: message is not one line: '%s'", where, err);
}

static void check_c2(float c2, float c2_max, const char *core)
{
    FUZZ_CHECK(isfinite(c2), "%s: C2 not finite", core);
    if (c2_max > 0.0f) {
        FUZZ_CHECK(fabsf(c2) <= c2_max * 1.0001f, "%s: C2 %g beyond c2_max %g", core, (double)c2,
                   (double)c2_max);
    }
}

static void run_cores(const scenario_t *s)
{
    ctrl_f32_cfg_t fc;
    calib_ctrl_f32_cfg(&s->calib.c, &fc);

    static ctrl_f32_t cf;
    const int rf = ctrl_f32_init(&cf, &fc);
    /* calib_check ran ctrl_f32_init: a loaded calibration is one the core accepts */
    FUZZ_CHECK(rf == IWIP_OK, "ctrl_f32_init returned %d on an accepted calibration", rf);
    ctrl_f32_reset(&cf, (float)s->th1_0);
    for (int k = 0; k < N_STEPS; k++) {
        /* a missing angle at k = 3, a missing wheel speed at k = 5 */
        const float y = (k == 3) ? NAN : (float)s->th1_0;
        const float w = (k == 5) ? NAN : (float)s->th2d_0;
        check_c2(ctrl_f32_step(&cf, y, k != 3, w, k != 5), fc.act.c2_max, "ctrl_f32");
    }

    ctrl_q31_cfg_t qc;
    const int rq = ctrl_q31_cfg_from_f32(&qc, &fc);
    FUZZ_CHECK(rq == IWIP_OK || rq == IWIP_EINVAL, "ctrl_q31_cfg_from_f32 returned %d", rq);
    FUZZ_CHECK(rq == IWIP_OK || s->calib.c.arithmetic != CALIB_ARITH_FIXED,
               "a fixed-point calibration was accepted that does not fit the formats");
    int ri = IWIP_EINVAL;
    if (rq == IWIP_OK) {
        static ctrl_q31_t cq;
        ri = ctrl_q31_init(&cq, &qc);
        FUZZ_CHECK(ri == IWIP_OK || ri == IWIP_EINVAL, "ctrl_q31_init returned %d", ri);
        if (ri == IWIP_OK) {
            const int32_t y = ctrl_q31_from_double(s->th1_0, CTRL_Q31_Y_FRAC);
            const int32_t w = ctrl_q31_from_double(s->th2d_0, CTRL_Q31_W_FRAC);
            ctrl_q31_reset(&cq, y);
            for (int k = 0; k < N_STEPS; k++) {
                const int32_t c2 = ctrl_q31_step(&cq, y, k != 3, w, k != 5);
                check_c2((float)ctrl_q31_to_double(c2, CTRL_Q31_C2_FRAC), fc.act.c2_max,
                         "ctrl_q31");
            }
        }
    }
    if (g_verbose) {
        fprintf(stderr, "  valid: ctrl_f32_init %d, q31 cfg %d, q31 init %d\n", rf, rq, ri);
    }
}

/* Canonical text of the scenario (which = 0) or of its calibration (1), malloc'd. */
static char *canonical(const scenario_t *s, int which)
{
    char *buf = NULL;
    size_t len = 0;
    FILE *m = open_memstream(&buf, &len);
    FUZZ_CHECK(m != NULL, "open_memstream");
    if (which == 0) {
        FUZZ_CHECK(scenario_write(m, s, NULL) == 0, "scenario_write");
    } else {
        FUZZ_CHECK(calib_ini_write(m, &s->calib) == 0, "calib_ini_write");
    }
    fclose(m);
    return buf;
}

static void check_round_trip(const scenario_t *s)
{
    char *s1 = canonical(s, 0), *c1 = canonical(s, 1);
    memfile_write(&g_scn2, s1, strlen(s1));
    memfile_write(&g_cal2, c1, strlen(c1));
    static scenario_t b;
    char err[SCENARIO_ERR_LEN];
    const int rc = scenario_open(&b, g_scn2.path, "scenarios", g_cal2.path, "firmware/config", NULL,
                                 0, err);
    FUZZ_CHECK(rc == 0, "the canonical form does not load: %s\n%s\n%s", err, s1, c1);
    char *s2 = canonical(&b, 0), *c2 = canonical(&b, 1);
    FUZZ_CHECK(strcmp(s1, s2) == 0 && strcmp(c1, c2) == 0,
               "canonical form not stable:\n%s%s\nthen\n%s%s", s1, c1, s2, c2);
    FUZZ_CHECK(b.noise_std == s->noise_std && b.th1_0 == s->th1_0 && b.seed == s->seed &&
                   b.plant.mlg == s->plant.mlg && b.plant.inertia == s->plant.inertia &&
                   b.te == s->te && b.duration == s->duration,
               "the canonical form is another run");
    free(s1);
    free(c1);
    free(s2);
    free(c2);
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    if (!g_init) {
        (void)LLVMFuzzerInitialize(NULL, NULL);
    }
    const uint8_t *end = data + size;
    const uint8_t *nul = memchr(data, '\0', size);
    memfile_write(&g_scn, data, (nul != NULL) ? (size_t)(nul - data) : size);
    const char *calib = "firmware/config/paper.ini";
    const uint8_t *sets = NULL;
    if (nul != NULL) {
        const uint8_t *c0 = nul + 1;
        const uint8_t *nul2 = memchr(c0, '\0', (size_t)(end - c0));
        if (nul2 != NULL) {
            memfile_write(&g_cal, c0, (size_t)(nul2 - c0));
            calib = g_cal.path;
            sets = nul2 + 1;
        } else {
            sets = c0; /* the scenario-only format: file NUL overrides */
        }
    }
    char setbuf[MAX_SETS][300];
    const char *setv[MAX_SETS];
    int nsets = 0;
    while (sets != NULL && sets < end && nsets < MAX_SETS) {
        const uint8_t *nl = memchr(sets, '\n', (size_t)(end - sets));
        const size_t len = (size_t)((nl != NULL ? nl : end) - sets);
        const size_t cl = len < sizeof setbuf[0] - 1u ? len : sizeof setbuf[0] - 1u;
        memcpy(setbuf[nsets], sets, cl);
        setbuf[nsets][cl] = '\0';
        setv[nsets] = setbuf[nsets];
        nsets++;
        sets = (nl != NULL) ? nl + 1 : end;
    }

    static scenario_t s;
    char err[SCENARIO_ERR_LEN];
    memset(err, 'x', sizeof err); /* a stale message must not pass for a new one */
    err[SCENARIO_ERR_LEN - 1] = '\0';
    const int rc = scenario_open(&s, g_scn.path, "scenarios", calib, "firmware/config", setv, nsets,
                                 err);
    check_err(rc, err, "scenario_open");
    if (g_verbose) {
        fprintf(stderr, "  scenario_open %d%s%s\n", rc, rc ? ": " : "", rc ? err : "");
    }
    if (rc != 0) {
        return 0;
    }
    FUZZ_CHECK(s.te <= s.duration && s.calib.c.t0_s < s.duration, "cross-key checks");
    check_round_trip(&s);
    run_cores(&s);
    return 0;
}
