/* test_scenario.c - scenario and calibration files: every kind of bad input
 * gets its own one-line error naming file, line, key and problem; good files
 * load the right values; the loader's known defects stay fixed (each case
 * below failed on the inih-only loader this one replaced). */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "../../host_sim/scenario.h"
#include "fixture.h"
#include "suites.h"

#define CALIB_DIR "firmware/config"

static const char *k_good =
    "[firmware]\ncalibration = paper\n[run]\nduration_s = 7\n"
    "[perturbation]\nkind = constant\nvalue_nm = 0.005\n[noise]\nstd_rel = 0.038\nseed = 9\n";

static const char *tmp_path(const char *suffix)
{
    static char path[96];
    snprintf(path, sizeof path, "/tmp/iwip_scn_%d%s", (int)getpid(), suffix);
    return path;
}

static const char *write_file(const char *path, const char *text)
{
    FILE *f = fopen(path, "w");
    ck_assert_ptr_nonnull(f);
    fputs(text, f);
    fclose(f);
    return path;
}

static const char *write_tmp(const char *text)
{
    return write_file(tmp_path(".ini"), text);
}

/* Replace the first occurrence of `from` in `base` with `to`. */
static const char *variant_of(const char *base, const char *from, const char *to)
{
    static char buf[4096];
    const char *p = strstr(base, from);
    ck_assert_msg(p != NULL, "'%s' not in the base text", from);
    snprintf(buf, sizeof buf, "%.*s%s%s", (int)(p - base), base, to, p + strlen(from));
    return buf;
}

static const char *variant(const char *from, const char *to)
{
    return variant_of(k_good, from, to);
}

static int open_sets(scenario_t *s, const char *path, const char *const *sets, int n, char *err)
{
    return scenario_open(s, path, "scenarios", NULL, CALIB_DIR, sets, n, err);
}

static void expect_rc(const char *text, const char *const *sets, int n, int want,
                      const char *needle)
{
    static scenario_t s;
    char err[SCENARIO_ERR_LEN];
    const char *path = write_tmp(text);
    const int rc = open_sets(&s, path, sets, n, err);
    ck_assert_msg(rc == want, "rc %d for '%s' (%s)", rc, needle, err);
    ck_assert_msg(strstr(err, needle) != NULL, "want '%s' in: %s", needle, err);
    ck_assert_ptr_null(strchr(err, '\n'));
    unlink(path);
}

static void expect_error_sets(const char *text, const char *const *sets, int n, const char *needle)
{
    expect_rc(text, sets, n, -2, needle);
}

static void expect_error(const char *text, const char *needle)
{
    expect_error_sets(text, NULL, 0, needle);
    /* the file's own errors name the file */
    static scenario_t s;
    char err[SCENARIO_ERR_LEN];
    const char *path = write_tmp(text);
    (void)open_sets(&s, path, NULL, 0, err);
    if (strstr(needle, "--set") == NULL) {
        ck_assert_msg(strstr(err, path) != NULL || strstr(err, "paper.ini") != NULL,
                      "error names no file: %s", err);
    }
    unlink(path);
}

START_TEST(test_good_file)
{
    static scenario_t s;
    char err[SCENARIO_ERR_LEN];
    const char *path = write_tmp(k_good);
    ck_assert_msg(open_sets(&s, path, NULL, 0, err) == 0, "%s", err);
    ck_assert_double_eq_tol(s.ref_amplitude, 5.0 * M_PI / 180.0, 1e-12); /* the calibration's */
    ck_assert_double_eq_tol(s.noise_std, 0.038 * 5.0 * M_PI / 180.0, 1e-12);
    ck_assert_uint_eq(s.seed, 9);
    ck_assert_int_eq(s.pert.kind, PERT_CONSTANT);
    ck_assert_double_eq(s.pert.value, 0.005);
    ck_assert_double_eq(s.te, 0.005); /* the calibration's te_s */
    ck_assert_str_eq(s.calib.path, CALIB_DIR "/paper.ini");
    ck_assert_double_eq(s.calib.c.alpha, 900.0);
    const char *sets[] = {"noise.seed=42", "noise.std_rad=0.001", "calib.alpha=700",
                          "plant.mlg_scale=1.5"};
    ck_assert_msg(open_sets(&s, path, sets, 4, err) == 0, "%s", err);
    ck_assert_uint_eq(s.seed, 42);
    ck_assert_double_eq(s.noise_std, 0.001);
    ck_assert_double_eq(s.calib.c.alpha, 700.0);
    ck_assert_double_eq_tol(s.plant.mlg, 1.5 * 0.3549, 1e-15);
    ck_assert_double_eq(s.calib.c.mlg_nm, 0.3549); /* the model stays the calibration's */
    unlink(path);
}
END_TEST

START_TEST(test_bad_inputs)
{
    expect_error(variant("duration_s = 7", "duration_s = seven"), "[run] duration_s: expected a number");
    expect_error(variant("duration_s = 7", "duration_s = nan"), "not a finite number");
    expect_error(variant("duration_s = 7", "duration_s = inf"), "not a finite number");
    expect_error(variant("duration_s = 7", "duration_s = 1e400"), "out of range");
    expect_error(variant("duration_s = 7", "duration_s = 1e9"), "out of range");
    expect_error(variant("duration_s = 7", "duration_s = 7 s"), "expected a number");
    expect_error(variant("duration_s = 7", "duration_s ="), "empty value");
    expect_error(variant("duration_s = 7\n", ""), "[run] duration_s: required key is missing");
    expect_error(variant("kind = constant", "kind = square"), "not one of: none, constant, step, sine");
    expect_error(variant("seed = 9", "seed = -3"), "non-negative decimal integer");
    expect_error(variant("seed = 9", "seed = 99999999999999999999999"), "64 bits");
    expect_error(variant("seed = 9", "sed = 9"), "[noise] sed: unknown key");
    expect_error(variant("[noise]", "[nosie]"), "unknown section [nosie]");
    expect_error(variant("duration_s = 7", "duration_s = 7\nduration_s = 8"), "duplicate key");
    expect_error(variant("value_nm = 0.005", "freq_hz = 2"), "does not apply to kind = constant");
    expect_error(variant("std_rel = 0.038", "std_rel = 0.038\nstd_rad = 0.01"), "not both");
    expect_error(variant("[run]", "[run"), "syntax error");
    expect_error(variant("[firmware]\n", "stray = 1\n[firmware]\n"), "outside any [section]");
    expect_error(variant("duration_s = 7", "duration_s = 0.004"),
                 ":4: [run] duration_s: 0.004 s is shorter than one period (te_s 0.005 s, the "
                 "calibration's)");
    expect_error(variant("value_nm = 0.005", "value_nm = 0.005\nfreq_hz = 2"),
                 ":8: [perturbation] freq_hz: does not apply to kind = constant (set at ");
    /* sections: exactly [name], known even when empty; '=' separates */
    expect_error(variant("[noise]", "[nosuch]\n[noise]"), ":8: unknown section [nosuch]");
    expect_error(variant("[noise]", "[controller]\n[noise]"),
                 "[controller] is the firmware's calibration now");
    expect_error(variant("[noise]", "[noise] trailing"), ":8: text after the section name");
    expect_error(variant("[noise]", "[]\n[noise]"), ":8: bad section name '[]'");
    expect_error(variant("seed = 9", "seed: 9"), "expected key = value, not key: value");
    expect_rc(variant("calibration = paper", "calibration = nosuch"), NULL, 0, -1,
              ":2: [firmware] calibration: nosuch: no such calibration");
    expect_error(variant("[firmware]\ncalibration = paper\n", ""),
                 "[firmware] calibration: required key is missing");
    /* the old [controller] / [reference] sections say where they went */
    expect_error(variant("[noise]", "[controller]\nalpha = 9\n[noise]"),
                 "[controller] is the firmware's calibration now");
}
END_TEST

START_TEST(test_bad_overrides)
{
    const char *a[] = {"noise.seed"};
    expect_error_sets(k_good, a, 1, "expected section.key=value");
    const char *b[] = {"calib.alpha=abc"};
    expect_error_sets(k_good, b, 1, "--set: [hosm] alpha: expected a number, got 'abc'");
    const char *c[] = {"calib.alpah=1"};
    expect_error_sets(k_good, c, 1, "calib.alpah: not a calibration key");
    const char *d[] = {"controller.alpha=1"};
    expect_error_sets(k_good, d, 1, "is the firmware's calibration now");
    const char *e[] = {"calib.alpha=2e6"};
    expect_error_sets(k_good, e, 1, "[hosm] alpha: 2e6 is out of range");
    const char *f[] = {"plant.mlg=1"};
    expect_error_sets(k_good, f, 1, "[plant] mlg: unknown key");
    /* a value longer than a line may be is refused, not cut and misread */
    static char longv[400];
    memset(longv, '0', sizeof longv - 1u);
    memcpy(longv, "calib.eps=0.", 12);
    memcpy(longv + sizeof longv - 8u, "1e+380", 7);
    const char *g[] = {longv};
    expect_error_sets(k_good, g, 1, "--set: [hosm] eps: value longer than 198 characters");
    memcpy(longv, "noise.seed=0", 12);
    const char *h[] = {longv};
    expect_error_sets(k_good, h, 1, "--set: [noise] seed: value longer than 198 characters");
    const char *e2[] = {"calib.=5"};
    expect_error_sets(k_good, e2, 1, "expected calib.KEY=VALUE");
}
END_TEST

START_TEST(test_error_names_line)
{
    static scenario_t s;
    char err[SCENARIO_ERR_LEN], want[160];
    const char *path = write_tmp(variant("duration_s = 7", "duration_s = x"));
    ck_assert_int_eq(open_sets(&s, path, NULL, 0, err), -2);
    snprintf(want, sizeof want, "%s:4: [run] duration_s", path);
    ck_assert_msg(strstr(err, want) != NULL, "want '%s' in: %s", want, err);
    unlink(path);
}
END_TEST

/* inih reads 200 bytes per line: a longer comment used to be split and its
 * tail ("c2_max_nm = 0.001") applied, and later line numbers were off */
START_TEST(test_long_line_is_an_error)
{
    static scenario_t s;
    char err[SCENARIO_ERR_LEN], text[2048], want[160];
    char pad[300];
    memset(pad, 'x', 250);
    pad[250] = '\0';
    snprintf(text, sizeof text, "# %s duration_s = 1\n%s", pad, k_good);
    const char *path = write_tmp(text);
    ck_assert_int_eq(open_sets(&s, path, NULL, 0, err), -2);
    snprintf(want, sizeof want, "%s:1: line longer than 198 characters", path);
    ck_assert_msg(strstr(err, want) != NULL, "want '%s' in: %s", want, err);
    /* one over the limit, then exactly at it (fine, and the next lines keep
     * their numbers), also with a CRLF line end */
    memset(pad, 'x', 197);
    pad[197] = '\0';
    snprintf(text, sizeof text, "#%s.\n%s", pad, k_good);
    ck_assert_uint_eq(strchr(text, '\n') - text, 199u);
    write_tmp(text);
    ck_assert_int_eq(open_sets(&s, path, NULL, 0, err), -2);
    ck_assert_msg(strstr(err, ":1: line longer than 198 characters") != NULL, "%s", err);
    memset(pad, 'x', 196);
    pad[196] = '\0';
    snprintf(text, sizeof text, "#%s.\r\n%s", pad, k_good);
    write_tmp(text);
    ck_assert_msg(open_sets(&s, path, NULL, 0, err) == 0, "CRLF at the limit: %s", err);
    memset(pad, 'x', 196);
    pad[196] = '\0';
    snprintf(text, sizeof text, "#%s.\n%s", pad, variant("duration_s = 7", "duration_s = x"));
    ck_assert_uint_eq(strchr(text, '\n') - text, 198u);
    write_tmp(text);
    ck_assert_int_eq(open_sets(&s, path, NULL, 0, err), -2);
    snprintf(want, sizeof want, "%s:5: [run] duration_s", path);
    ck_assert_msg(strstr(err, want) != NULL, "want '%s' in: %s", want, err);
    unlink(path);
}
END_TEST

/* an endless or huge input ends at the bound, with an error */
START_TEST(test_bounded_input)
{
    static scenario_t s;
    char err[SCENARIO_ERR_LEN];
    ck_assert_int_eq(open_sets(&s, "/dev/zero", NULL, 0, err), -2);
    ck_assert_msg(strstr(err, "/dev/zero:1: NUL byte") != NULL, "%s", err);
    const char *path = tmp_path(".big");
    FILE *f = fopen(path, "w");
    ck_assert_ptr_nonnull(f);
    for (int i = 0; i < 4000; i++) {
        fputs("# a comment line of about forty bytes...\n", f);
    }
    fputs(k_good, f);
    fclose(f);
    ck_assert_int_eq(open_sets(&s, path, NULL, 0, err), -2);
    ck_assert_msg(strstr(err, "file larger than 65536 bytes") != NULL, "%s", err);
    unlink(path);
}
END_TEST

/* decimal only: a real refuses hex as an integer does (0x10 used to run 16 s) */
START_TEST(test_numbers_are_decimal)
{
    expect_error(variant("duration_s = 7", "duration_s = 0x10"), "not a decimal number");
    expect_error(variant("duration_s = 7", "duration_s = 0x1p4"), "not a decimal number");
    expect_error(variant("seed = 9", "seed = 0x10"), "non-negative decimal integer");
    expect_error(variant("seed = 9", "seed = 1e3"), "non-negative decimal integer");
    static scenario_t s;
    char err[SCENARIO_ERR_LEN];
    const char *path = write_tmp(variant("duration_s = 7", "duration_s = +7.25e0"));
    ck_assert_msg(open_sets(&s, path, NULL, 0, err) == 0, "%s", err);
    ck_assert_double_eq(s.duration, 7.25);
    unlink(path);
}
END_TEST

/* 1e-400 underflows: it is its nearest double (0), not "not a finite number" */
START_TEST(test_underflow_is_range_checked)
{
    static scenario_t s;
    char err[SCENARIO_ERR_LEN];
    const char *path = write_tmp(variant("std_rel = 0.038", "std_rad = 1e-400"));
    ck_assert_msg(open_sets(&s, path, NULL, 0, err) == 0, "%s", err);
    ck_assert_double_eq(s.noise_std, 0.0);
    unlink(path);
    expect_error(variant("duration_s = 7", "duration_s = 1e-400"),
                 "[run] duration_s: 1e-400 is out of range [0.001, 3600]");
}
END_TEST

/* inih joined an indented line to the key above ("duplicate key") */
START_TEST(test_indentation_is_insignificant)
{
    static scenario_t s;
    char err[SCENARIO_ERR_LEN], want[160];
    const char *path = write_tmp(variant("seed = 9", "  seed = 11\n\t# indented comment"));
    ck_assert_msg(open_sets(&s, path, NULL, 0, err) == 0, "%s", err);
    ck_assert_uint_eq(s.seed, 11);
    write_tmp(variant("[run]\nduration_s = 7", "  [run]\n    duration_s = x"));
    ck_assert_int_eq(open_sets(&s, path, NULL, 0, err), -2);
    snprintf(want, sizeof want, "%s:4: [run] duration_s: expected a number", path);
    ck_assert_msg(strstr(err, want) != NULL, "want '%s' in: %s", want, err);
    unlink(path);
}
END_TEST

/* overrides are merged, then checked once: their order does not matter */
START_TEST(test_overrides_checked_once)
{
    static scenario_t s;
    char err[SCENARIO_ERR_LEN];
    const char *path = write_tmp(k_good);
    const char *ab[] = {"calib.t0_s=10", "run.duration_s=10.001"};
    const char *ba[] = {"run.duration_s=10.001", "calib.t0_s=10"};
    ck_assert_msg(open_sets(&s, path, ab, 2, err) == 0, "%s", err);
    ck_assert_msg(open_sets(&s, path, ba, 2, err) == 0, "%s", err);
    const char *bad[] = {"calib.t0_s=10", "run.duration_s=9"};
    ck_assert_int_eq(open_sets(&s, path, bad, 2, err), -2);
    ck_assert_msg(strstr(err, "--set: [run] duration_s: 9 s leaves no time to control after the "
                              "calibration's t0_s = 10 s") != NULL, "%s", err);
    unlink(path);
}
END_TEST

/* a bare name is looked up in the scenario directory only: a directory (or
 * a file) of that name in the working directory does not shadow it */
START_TEST(test_names_are_not_shadowed)
{
    static scenario_t s;
    char err[SCENARIO_ERR_LEN], cwd[4096], scn_dir[4200], cal_dir[4200], tmp[96];
    ck_assert_ptr_nonnull(getcwd(cwd, sizeof cwd));
    snprintf(scn_dir, sizeof scn_dir, "%s/scenarios", cwd);
    snprintf(cal_dir, sizeof cal_dir, "%s/firmware/config", cwd);
    snprintf(tmp, sizeof tmp, "/tmp/iwip_shadow_%d", (int)getpid());
    ck_assert_int_eq(mkdir(tmp, 0700), 0);
    ck_assert_int_eq(chdir(tmp), 0);
    /* a directory and a file named like the scenario, in the working directory */
    ck_assert_int_eq(mkdir("paper_sine", 0700), 0);
    write_file("paper_noise", "not a scenario\n");
    const int rc1 = scenario_open(&s, "paper_sine", scn_dir, NULL, cal_dir, NULL, 0, err);
    const int rc2 = scenario_open(&s, "paper_noise", scn_dir, NULL, cal_dir, NULL, 0, err);
    rmdir("paper_sine");
    unlink("paper_noise");
    ck_assert_int_eq(chdir(cwd), 0);
    rmdir(tmp);
    ck_assert_msg(rc1 == 0 && rc2 == 0, "%s", err);
    ck_assert_int_eq(scenario_open(&s, "/tmp", "scenarios", NULL, CALIB_DIR, NULL, 0, err), -1);
    ck_assert_msg(strstr(err, "/tmp: is a directory") != NULL, "%s", err);
    ck_assert_int_eq(scenario_open(&s, "nosuch", "scenarios", NULL, CALIB_DIR, NULL, 0, err), -1);
    ck_assert_msg(strstr(err, "nosuch: no such scenario (looked for scenarios/nosuch.ini)") != NULL,
                  "%s", err);
}
END_TEST

/* a scenario's calibration path is relative to the scenario file */
START_TEST(test_calibration_path_relative_to_scenario)
{
    static scenario_t s;
    char err[SCENARIO_ERR_LEN], dir[96], sub[128], cal[160], scn[160], text[512];
    snprintf(dir, sizeof dir, "/tmp/iwip_rel_%d", (int)getpid());
    snprintf(sub, sizeof sub, "%s/cal", dir);
    ck_assert_int_eq(mkdir(dir, 0700), 0);
    ck_assert_int_eq(mkdir(sub, 0700), 0);
    snprintf(cal, sizeof cal, "%s/mine.ini", sub);
    write_file(cal, "[model]\ninertia_kgm2 = 0.005\nwheel_inertia_kgm2 = 3e-5\nmlg_nm = 0.4\n"
                    "[hosm]\nalpha = 800\n");
    snprintf(scn, sizeof scn, "%s/s.ini", dir);
    snprintf(text, sizeof text, "%s", variant("calibration = paper", "calibration = cal/mine.ini"));
    write_file(scn, text);
    const int rc = scenario_open(&s, scn, "scenarios", NULL, CALIB_DIR, NULL, 0, err);
    ck_assert_msg(rc == 0, "%s", err);
    ck_assert_double_eq(s.calib.c.mlg_nm, 0.4);
    ck_assert_double_eq(s.calib.c.alpha, 800.0);
    ck_assert_double_eq(s.calib.c.L, 15.0); /* the defaults are the paper tuning */
    unlink(cal);
    unlink(scn);
    rmdir(sub);
    rmdir(dir);
}
END_TEST

/* bad calibration input: the same one-line errors, naming the calibration */
START_TEST(test_bad_calibration)
{
    static scenario_t s;
    char err[SCENARIO_ERR_LEN], text[512], cal[96];
    snprintf(cal, sizeof cal, "%s", tmp_path(".cal.ini"));
    write_file(cal, "[model]\ninertia_kgm2 = 0.005\nmlg_nm = 0.4\n");
    ck_assert_int_eq(scenario_open(&s, write_tmp(k_good), "scenarios", cal, CALIB_DIR, NULL, 0, err),
                     -2);
    ck_assert_msg(strstr(err, ": [model] wheel_inertia_kgm2: required key is missing") != NULL,
                  "%s", err);
    snprintf(text, sizeof text, "[model]\ninertia_kgm2 = 0.005\nwheel_inertia_kgm2 = 1e-5\n"
                                "mlg_nm = 0.4\n[hosm]\nL = -1\n");
    write_file(cal, text);
    ck_assert_int_eq(scenario_open(&s, tmp_path(".ini"), "scenarios", cal, CALIB_DIR, NULL, 0, err),
                     -2);
    ck_assert_msg(strstr(err, ":6: [hosm] L: -1 is out of range") != NULL, "%s", err);
    write_file(cal, "[hosm]\nalpah = 3\n");
    ck_assert_int_eq(scenario_open(&s, tmp_path(".ini"), "scenarios", cal, CALIB_DIR, NULL, 0, err),
                     -2);
    ck_assert_msg(strstr(err, ":2: [hosm] alpah: unknown key") != NULL, "%s", err);
    ck_assert_int_eq(
        scenario_open(&s, tmp_path(".ini"), "scenarios", "/nonexistent/c.ini", CALIB_DIR, NULL, 0, err),
        -1);
    ck_assert_msg(strstr(err, "/nonexistent/c.ini: cannot open") != NULL, "%s", err);
    unlink(cal);
    unlink(tmp_path(".ini"));
}
END_TEST

/* fuzzing finding F1: control characters from the file must not break the
 * one-line message (tests/fuzz/regressions/scenario/F1-*) */
START_TEST(test_error_is_one_line)
{
    static scenario_t s;
    char err[SCENARIO_ERR_LEN];
    const char *path = write_tmp(variant("duration_s = 7", "dura\rtion\x1b[2K_s = 7"));
    ck_assert_int_eq(open_sets(&s, path, NULL, 0, err), -2);
    for (const char *p = err; *p != '\0'; p++) {
        ck_assert_msg((unsigned char)*p >= 0x20u && *p != 0x7F, "control byte 0x%02x in: %s",
                      (unsigned)(unsigned char)*p, err);
    }
    ck_assert_msg(strstr(err, path) == err, "the file name must lead: %s", err);
    write_tmp(k_good);
    const char *sets[] = {"run.dura\ntion_s=3"};
    ck_assert_int_ne(open_sets(&s, path, sets, 1, err), 0);
    ck_assert_ptr_null(strchr(err, '\n'));
    unlink(path);
}
END_TEST

/* canonical form: what scenario_write prints reads back as the same run */
START_TEST(test_canonical_round_trip)
{
    static scenario_t a, b;
    char err[SCENARIO_ERR_LEN];
    const char *path = write_tmp(k_good);
    const char *sets[] = {"plant.mlg_tol_rel=0.2", "noise.std_rad=0.0031", "plant.theta1_0_deg=1.7"};
    ck_assert_msg(open_sets(&a, path, sets, 3, err) == 0, "%s", err);
    char *t1 = NULL, *t2 = NULL;
    size_t n1 = 0, n2 = 0;
    FILE *m = open_memstream(&t1, &n1);
    ck_assert_int_eq(scenario_write(m, &a, NULL), 0);
    fclose(m);
    write_file(tmp_path(".canon.ini"), t1);
    ck_assert_msg(open_sets(&b, tmp_path(".canon.ini"), NULL, 0, err) == 0, "%s\n%s", err, t1);
    m = open_memstream(&t2, &n2);
    ck_assert_int_eq(scenario_write(m, &b, NULL), 0);
    fclose(m);
    ck_assert_str_eq(t1, t2);
    ck_assert_double_eq(a.noise_std, b.noise_std);
    ck_assert_double_eq(a.th1_0, b.th1_0);
    ck_assert_double_eq(a.k.mlg_tol_rel, b.k.mlg_tol_rel);
    ck_assert_uint_eq(a.seed, b.seed);
    free(t1);
    free(t2);
    unlink(tmp_path(".canon.ini"));
    unlink(path);
}
END_TEST

/* the plant's truth: tolerances drawn per seed, the same draw for the same
 * seed, from a stream that leaves the noise sequence alone */
START_TEST(test_plant_truth_draws)
{
    static scenario_t s;
    char err[SCENARIO_ERR_LEN];
    const char *path = write_tmp(k_good);
    plant_truth_t t1, t2, t1b, nominal;
    ck_assert_int_eq(open_sets(&s, path, NULL, 0, err), 0);
    scenario_plant_truth(&s, &nominal);
    ck_assert_double_eq(nominal.p.mlg, 0.3549); /* no tolerance: the set itself */
    ck_assert_double_eq(nominal.theta1_bias, 0.0);
    const char *s1[] = {"plant.mlg_tol_rel=0.2", "plant.theta1_bias_tol_deg=0.5", "noise.seed=1"};
    const char *s2[] = {"plant.mlg_tol_rel=0.2", "plant.theta1_bias_tol_deg=0.5", "noise.seed=2"};
    ck_assert_int_eq(open_sets(&s, path, s1, 3, err), 0);
    scenario_plant_truth(&s, &t1);
    scenario_plant_truth(&s, &t1b);
    ck_assert_int_eq(open_sets(&s, path, s2, 3, err), 0);
    scenario_plant_truth(&s, &t2);
    ck_assert_double_eq(t1.p.mlg, t1b.p.mlg);
    ck_assert_double_ne(t1.p.mlg, t2.p.mlg);
    ck_assert(fabs(t1.p.mlg / 0.3549 - 1.0) <= 0.2 && fabs(t2.p.mlg / 0.3549 - 1.0) <= 0.2);
    ck_assert(fabs(t1.theta1_bias) <= 0.5 * M_PI / 180.0 && t1.theta1_bias != 0.0);
    ck_assert_double_eq(t1.p.inertia, 0.004572); /* no tolerance on I */
    unlink(path);
}
END_TEST

Suite *scenario_suite(void)
{
    Suite *s = suite_create("scenario");
    TCase *tc = tcase_create("parse");
    tcase_add_test(tc, test_good_file);
    tcase_add_test(tc, test_bad_inputs);
    tcase_add_test(tc, test_bad_overrides);
    tcase_add_test(tc, test_error_names_line);
    tcase_add_test(tc, test_long_line_is_an_error);
    tcase_add_test(tc, test_bounded_input);
    tcase_add_test(tc, test_numbers_are_decimal);
    tcase_add_test(tc, test_underflow_is_range_checked);
    tcase_add_test(tc, test_indentation_is_insignificant);
    tcase_add_test(tc, test_overrides_checked_once);
    tcase_add_test(tc, test_names_are_not_shadowed);
    tcase_add_test(tc, test_calibration_path_relative_to_scenario);
    tcase_add_test(tc, test_bad_calibration);
    tcase_add_test(tc, test_error_is_one_line);
    tcase_add_test(tc, test_canonical_round_trip);
    tcase_add_test(tc, test_plant_truth_draws);
    suite_add_tcase(s, tc);
    return s;
}
