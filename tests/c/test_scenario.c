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
    "[perturbation]\nkind = constant\nvalue_nm = 0.005\n[noise]\nstd_rel = 0.038\nseed = 9\n"
    "[plant]\nactuator = ideal\n";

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
    const double mlg_a = plant_params_find("A")->mlg; /* paper.ini models set A */
    ck_assert_double_eq_tol(s.plant.mlg, 1.5 * mlg_a, 1e-15);
    ck_assert_double_eq(s.calib.c.mlg_nm, mlg_a); /* the model stays the calibration's */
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
    const plant_params_t *set_a = plant_params_find("A");
    ck_assert_double_eq(nominal.p.mlg, set_a->mlg); /* no tolerance: the set itself */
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
    ck_assert(fabs(t1.p.mlg / set_a->mlg - 1.0) <= 0.2 && fabs(t2.p.mlg / set_a->mlg - 1.0) <= 0.2);
    ck_assert(fabs(t1.theta1_bias) <= 0.5 * M_PI / 180.0 && t1.theta1_bias != 0.0);
    ck_assert_double_eq(t1.p.inertia, set_a->inertia); /* no tolerance on I */
    unlink(path);
}
END_TEST

/* ---- the drive and the sensors ------------------------------------------- */

/* k_good on set B with another actuator and extra text appended */
static const char *with_drive(const char *actuator, const char *extra)
{
    static char buf[2048];
    char line[64];
    snprintf(line, sizeof line, "params = B\nactuator = %s\n", actuator);
    snprintf(buf, sizeof buf, "%s%s", variant("actuator = ideal\n", line), extra);
    return buf;
}

static void expect_ok(const char *text, const char *const *sets, int n, scenario_t *s)
{
    char err[SCENARIO_ERR_LEN];
    const char *path = write_tmp(text);
    ck_assert_msg(open_sets(s, path, sets, n, err) == 0, "%s\n%s", err, text);
    unlink(path);
}

/* [plant] actuator has no default: a file without it is an error naming the
 * key (and the file); --set can give it; a bad name lists the good ones. */
START_TEST(test_actuator_required)
{
    expect_error(variant("actuator = ideal\n", ""), "[plant] actuator: required key is missing");
    expect_error(variant("actuator = ideal", "actuator = servo"),
                 "[plant] actuator: 'servo' is not one of: ideal, current, voltage");
    static scenario_t s;
    const char *sets[] = {"plant.actuator=voltage"};
    expect_ok(variant("actuator = ideal\n", ""), sets, 1, &s);
    ck_assert_int_eq(s.actuator, ACT_VOLTAGE);
    expect_ok(k_good, NULL, 0, &s);
    ck_assert_int_eq(s.actuator, ACT_IDEAL);
}
END_TEST

/* [motor] keys: refused when the file's actuator is ideal (the error names
 * where the key and the actuator were set), also from --set; accepted when
 * --set changed the actuator (either way); duty_bits only for voltage. */
START_TEST(test_motor_keys_per_actuator)
{
    static scenario_t s;
    char want[256];
    static char ideal_kt[2048]; /* a copy: with_drive's buffer is reused below */
    snprintf(ideal_kt, sizeof ideal_kt, "%s", with_drive("ideal", "[motor]\nkt_nm_per_a = 0.04\n"));
    const char *path = write_tmp(ideal_kt);
    char err[SCENARIO_ERR_LEN];
    ck_assert_int_eq(open_sets(&s, path, NULL, 0, err), -2);
    snprintf(want, sizeof want, "%s:15: [motor] kt_nm_per_a: does not apply to actuator = ideal "
             "(set at %s:13)", path, path);
    ck_assert_msg(strstr(err, want) != NULL, "want '%s' in: %s", want, err);
    unlink(path);
    /* every [motor] key, not just one */
    const char *keys[] = {"resistance_ohm = 1", "inductance_h = 0", "vbus_v = 12",
                          "current_max_a = 2", "duty_bits = 8", "friction_coulomb_nm = 0",
                          "friction_viscous_nms = 0", "friction_drag_nms2 = 0", "kt_tol_rel = 0.1",
                          "resistance_tol_rel = 0.1"};
    for (unsigned i = 0; i < sizeof keys / sizeof keys[0]; i++) {
        char extra[96];
        snprintf(extra, sizeof extra, "[motor]\n%s\n", keys[i]);
        expect_error(with_drive("ideal", extra), "does not apply to actuator = ideal");
    }
    /* --set: changing the actuator accepts the file's motor keys */
    const char *to_current[] = {"plant.actuator=current"};
    expect_ok(ideal_kt, to_current, 1, &s);
    ck_assert_int_eq(s.actuator, ACT_CURRENT);
    ck_assert_double_eq(s.plant.motor.kt, 0.04);
    ck_assert_double_eq(s.plant.motor.r, plant_params_find("B")->motor.r); /* the rest: set B's */
    ck_assert_str_eq(s.plant.motor_source, "the set's motor with scenario overrides");
    /* ... and the other way round: the file's keys are then unused */
    const char *to_ideal[] = {"plant.actuator=ideal"};
    expect_ok(with_drive("current", "[motor]\nkt_nm_per_a = 0.04\n"), to_ideal, 1, &s);
    ck_assert_int_eq(s.actuator, ACT_IDEAL);
    /* a motor key given by --set on an ideal file: refused, naming --set */
    const char *kt_set[] = {"motor.kt_nm_per_a=0.04"};
    expect_error_sets(k_good, kt_set, 1,
                      "--set: [motor] kt_nm_per_a: does not apply to actuator = ideal");
    /* current: the motor keys apply, duty_bits does not */
    expect_ok(with_drive("current", "[motor]\nvbus_v = 12\ncurrent_max_a = 2\n"), NULL, 0, &s);
    ck_assert_double_eq(s.plant.motor.vbus, 12.0);
    ck_assert_double_eq(s.plant.motor.i_max, 2.0);
    expect_error(with_drive("current", "[motor]\nduty_bits = 10\n"),
                 "[motor] duty_bits: does not apply to actuator = current");
    /* voltage: duty_bits too (0 = continuous) */
    expect_ok(with_drive("voltage", "[motor]\nduty_bits = 10\n"), NULL, 0, &s);
    ck_assert_uint_eq(s.plant.motor.duty_bits, 10u);
    expect_ok(with_drive("voltage", ""), NULL, 0, &s);
    ck_assert_uint_eq(s.plant.motor.duty_bits, 12u); /* set B's 12-bit PWM */
    expect_ok(with_drive("voltage", "[motor]\nduty_bits = 0\n"), NULL, 0, &s);
    ck_assert_uint_eq(s.plant.motor.duty_bits, 0u);
    expect_ok(with_drive("voltage", "[motor]\nduty_bits = 10\n"), to_current, 1, &s);
    ck_assert_int_eq(s.actuator, ACT_CURRENT);
    expect_error(with_drive("voltage", "[motor]\nduty_bits = 17\n"), "[motor] duty_bits");
    expect_error(with_drive("current", "[motor]\nkt_nm_per_a = 20\n"),
                 "[motor] kt_nm_per_a: 20 is out of range");
    expect_error(with_drive("current", "[motor]\nkt_tol_rel = 0.6\n"),
                 "[motor] kt_tol_rel: 0.6 is out of range");
}
END_TEST

/* [sensors]: the angle continuous (angle_cpr 0) or an encoder of angle_cpr
 * counts (default 16384); angle_cpr only with angle = encoder, unless --set
 * changed the angle; wheel_cpr any (0 = exact). */
START_TEST(test_sensor_keys)
{
    static scenario_t s;
    expect_ok(k_good, NULL, 0, &s);
    ck_assert_uint_eq(s.angle_cpr, 0u);
    ck_assert_uint_eq(s.wheel_cpr, 0u);
    expect_ok(with_drive("current", "[sensors]\nangle = encoder\n"), NULL, 0, &s);
    ck_assert_uint_eq(s.angle_cpr, 16384u);
    expect_ok(with_drive("current",
                         "[sensors]\nangle = encoder\nangle_cpr = 4096\nwheel_cpr = 48\n"),
              NULL, 0, &s);
    ck_assert_uint_eq(s.angle_cpr, 4096u);
    ck_assert_uint_eq(s.wheel_cpr, 48u);
    expect_error(with_drive("current", "[sensors]\nangle_cpr = 4096\n"),
                 ":15: [sensors] angle_cpr: applies to angle = encoder only");
    expect_error(with_drive("current", "[sensors]\nangle = continuous\nangle_cpr = 4096\n"),
                 "applies to angle = encoder only");
    const char *to_cont[] = {"sensors.angle=continuous"};
    expect_ok(with_drive("current", "[sensors]\nangle = encoder\nangle_cpr = 4096\n"), to_cont, 1,
              &s);
    ck_assert_uint_eq(s.angle_cpr, 0u);
    const char *to_enc[] = {"sensors.angle=encoder"};
    expect_ok(with_drive("current", "[sensors]\nangle_cpr = 1024\n"), to_enc, 1, &s);
    ck_assert_uint_eq(s.angle_cpr, 1024u);
    expect_error(with_drive("current", "[sensors]\nangle = encoder\nangle_cpr = 2\n"),
                 "[sensors] angle_cpr: 2 is out of range");
    expect_error(with_drive("current", "[sensors]\nangle = resolver\n"),
                 "not one of: continuous, encoder");
    /* the ideal drive may still have a wheel sensor */
    expect_ok(variant("[noise]", "[sensors]\nwheel_cpr = 4096\n[noise]"), NULL, 0, &s);
    ck_assert_uint_eq(s.wheel_cpr, 4096u);
}
END_TEST

/* kt_tol_rel / resistance_tol_rel: the true Kt and R drawn per seed within
 * +-tol (the same for the same seed, spread over the band), drawn after the
 * earlier ones: adding them leaves the draws of mlg, I, i2 and the bias
 * exactly as they were, seed by seed. */
START_TEST(test_motor_tolerance_draws)
{
    static scenario_t s;
    const char *text = with_drive("current", "");
    const plant_params_t *set_b = plant_params_find("B");
    const motor_params_t *mb = &set_b->motor;
    double kt_lo = 1.0, kt_hi = 0.0, r_lo = 10.0, r_hi = 0.0;
    for (int seed = 1; seed <= 60; seed++) {
        char sd[32];
        snprintf(sd, sizeof sd, "noise.seed=%d", seed);
        const char *base[] = {"plant.mlg_tol_rel=0.2", "plant.inertia_tol_rel=0.1",
                              "plant.wheel_inertia_tol_rel=0.15", "plant.theta1_bias_tol_deg=0.5",
                              sd};
        const char *more[] = {"plant.mlg_tol_rel=0.2", "plant.inertia_tol_rel=0.1",
                              "plant.wheel_inertia_tol_rel=0.15", "plant.theta1_bias_tol_deg=0.5",
                              sd, "motor.kt_tol_rel=0.1", "motor.resistance_tol_rel=0.2"};
        plant_truth_t a, b, b2;
        expect_ok(text, base, 5, &s);
        scenario_plant_truth(&s, &a);
        expect_ok(text, more, 7, &s);
        scenario_plant_truth(&s, &b);
        scenario_plant_truth(&s, &b2);
        ck_assert_double_eq(a.p.mlg, b.p.mlg);
        ck_assert_double_eq(a.p.inertia, b.p.inertia);
        ck_assert_double_eq(a.p.wheel_inertia, b.p.wheel_inertia);
        ck_assert_double_eq(a.theta1_bias, b.theta1_bias);
        ck_assert_double_ne(a.p.mlg, set_b->mlg); /* the earlier draws are there */
        ck_assert_double_eq(a.p.motor.kt, mb->kt); /* no tolerance: the set's */
        ck_assert_double_eq(a.p.motor.r, mb->r);
        ck_assert_double_eq(b.p.motor.kt, b2.p.motor.kt);
        ck_assert_double_eq(b.p.motor.r, b2.p.motor.r);
        ck_assert(fabs(b.p.motor.kt / mb->kt - 1.0) <= 0.1);
        ck_assert(fabs(b.p.motor.r / mb->r - 1.0) <= 0.2);
        ck_assert_double_eq(b.p.motor.vbus, mb->vbus); /* the rest untouched */
        ck_assert_double_eq(b.p.motor.i_max, mb->i_max);
        kt_lo = fmin(kt_lo, b.p.motor.kt);
        kt_hi = fmax(kt_hi, b.p.motor.kt);
        r_lo = fmin(r_lo, b.p.motor.r);
        r_hi = fmax(r_hi, b.p.motor.r);
    }
    /* spread over the band, independently: both ends reached to within a third */
    ck_assert_msg(kt_lo < mb->kt * (1.0 - 0.066) && kt_hi > mb->kt * (1.0 + 0.066), "Kt in [%g, %g]",
                  kt_lo, kt_hi);
    ck_assert_msg(r_lo < mb->r * (1.0 - 0.133) && r_hi > mb->r * (1.0 + 0.133), "R in [%g, %g]",
                  r_lo, r_hi);
    /* and they are the draws the pre-motor code (commit 1df2eb8, the same
     * rng.c) made for these seeds: seed, mlg, I, i2, bias [deg] */
    static const double k_hist[3][5] = {
        {1, 0.49774221499041749, 0.0050293440677798276, 0.0005695540133595485,
         -0.021260149424889907},
        {2, 0.43110234708134254, 0.0044247626958447521, 0.00059077014697998787,
         -0.37856134903285882},
        {3, 0.44978299075172051, 0.0051997360130733652, 0.00059890084532345195,
         0.0031048824274917397}};
    for (int i = 0; i < 3; i++) {
        char sd[32];
        snprintf(sd, sizeof sd, "noise.seed=%d", (int)k_hist[i][0]);
        const char *more[] = {"plant.mlg_tol_rel=0.2", "plant.inertia_tol_rel=0.1",
                              "plant.wheel_inertia_tol_rel=0.15", "plant.theta1_bias_tol_deg=0.5",
                              sd, "motor.kt_tol_rel=0.1", "motor.resistance_tol_rel=0.2"};
        plant_truth_t h;
        expect_ok(text, more, 7, &s);
        scenario_plant_truth(&s, &h);
        ck_assert_double_eq_tol(h.p.mlg, k_hist[i][1], 1e-15);
        ck_assert_double_eq_tol(h.p.inertia, k_hist[i][2], 1e-17);
        ck_assert_double_eq_tol(h.p.wheel_inertia, k_hist[i][3], 1e-18);
        ck_assert_double_eq_tol(h.theta1_bias / (M_PI / 180.0), k_hist[i][4], 1e-14);
    }
    /* only a motor tolerance: the truth is "drawn", mlg stays nominal */
    const char *only[] = {"motor.kt_tol_rel=0.1"};
    plant_truth_t t;
    expect_ok(text, only, 1, &s);
    scenario_plant_truth(&s, &t);
    ck_assert_str_eq(t.p.name, "drawn");
    ck_assert_double_eq(t.p.mlg, set_b->mlg);
    ck_assert_double_ne(t.p.motor.kt, mb->kt);
}
END_TEST

/* Set B's motor is the maxon EC 45 flat 50 W 24 V of the catalogue with the
 * Cubli's current limit (its values: host_sim/plant_sets.h, checked against
 * the table by test_plant.c), and a scenario on set B gets it unchanged; the
 * figures derived from it are the ones docs/plant.md and motor.h give. */
START_TEST(test_set_b_motor_catalogue)
{
    const plant_params_t *b = plant_params_find("B");
    ck_assert_ptr_nonnull(b);
    const motor_params_t *m = &b->motor;
    ck_assert_double_eq_tol(m->kt * m->i_max, 0.1255, 1e-12); /* the Cubli's torque limit */
    ck_assert_double_eq_tol(m->i_max, 3.486, 1e-3);
    ck_assert_double_eq_tol(m->l / m->r, 0.385e-3, 0.001e-3);           /* L/R, motor.h: 0.39 ms */
    ck_assert_double_eq_tol(motor_speed_limit(m, ACT_CURRENT), 666.67, 0.01); /* 24 V / Kt */
    ck_assert_double_eq_tol(motor_torque_limit(m, ACT_CURRENT), 0.1255, 1e-9);
    ck_assert_double_eq_tol(m->kt * m->vbus / m->r, 0.917, 0.001);        /* stall torque */
    ck_assert(isinf(motor_torque_limit(m, ACT_IDEAL)) && isinf(motor_speed_limit(m, ACT_IDEAL)));
    static scenario_t s;
    expect_ok(with_drive("current", ""), NULL, 0, &s);
    ck_assert_str_eq(s.plant.name, "B");
    ck_assert_int_eq(memcmp(&s.plant.motor, m, sizeof *m), 0);
    ck_assert_str_eq(s.plant.motor_source, b->motor_source);
    /* set A's kit motor: limit = stall (Kt 12 V / R), no-load speed 12 V / Kb */
    const motor_params_t *a = &plant_params_find("A")->motor;
    ck_assert_double_eq(a->i_max, a->vbus / a->r);
    ck_assert_double_eq_tol(motor_torque_limit(a, ACT_CURRENT), 0.0272, 0.0001);
    ck_assert_double_eq_tol(motor_speed_limit(a, ACT_VOLTAGE), 438.0, 0.5);
}
END_TEST

/* read a file whole (for the text loaders) */
static char *slurp(const char *path)
{
    static char buf[3][65536];
    static int turn;
    char *b = buf[turn++ % 3];
    FILE *f = fopen(path, "rb");
    ck_assert_ptr_nonnull(f);
    const size_t n = fread(b, 1, sizeof buf[0] - 1u, f);
    fclose(f);
    b[n] = '\0';
    return b;
}

/* A scenario and its calibration compiled in (the FMUs) load exactly as the
 * files do, overrides and checks included; errors name the text's name; a
 * calibration not among the texts is an error, not a file lookup. */
START_TEST(test_text_loads_as_the_file)
{
    static scenario_t f, t;
    char err[SCENARIO_ERR_LEN];
    const char *sets[] = {"noise.seed=7", "calib.alpha=700", "plant.mlg_scale=1.1"};
    ck_assert_int_eq(scenario_open(&f, "paper_sine", "scenarios", NULL, "firmware/config", sets,
                                   3, err), 0);
    const scenario_text_t calibs[] = {{"paper", slurp("firmware/config/paper.ini")},
                                      {"cubli", slurp("firmware/config/cubli.ini")},
                                      {NULL, NULL}};
    ck_assert_int_eq(scenario_open_text(&t, slurp("scenarios/paper_sine.ini"), "paper_sine",
                                        calibs, sets, 3, err), 0);
    ck_assert_int_eq(memcmp(&t.k, &f.k, sizeof t.k), 0);
    ck_assert_int_eq(memcmp(&t.calib.c, &f.calib.c, sizeof t.calib.c), 0);
    ck_assert_double_eq(t.te, f.te);
    ck_assert_double_eq(t.noise_std, f.noise_std);
    ck_assert_double_eq(t.plant.mlg, f.plant.mlg);
    ck_assert_uint_eq((unsigned)t.seed, 7u);
    ck_assert_double_eq(t.calib.c.alpha, 700.0);
    /* a bad value in the text names it, with its line */
    ck_assert_int_eq(scenario_open_text(&t, "[run]\nduration_s = -1\n", "built-in", calibs, NULL,
                                        0, err), -2);
    ck_assert_msg(strstr(err, "built-in:2") != NULL, "%s", err);
    /* an unknown calibration name */
    const char *other[] = {"firmware.calibration=nope"};
    ck_assert_int_eq(scenario_open_text(&t, slurp("scenarios/paper_sine.ini"), "paper_sine",
                                        calibs, other, 1, err), -2);
    ck_assert_msg(strstr(err, "nope: no such calibration") != NULL, "%s", err);
    /* the limits of a file hold for a text: a NUL-free line too long */
    static char longline[400];
    memset(longline, 'x', sizeof longline - 1u);
    ck_assert_int_eq(scenario_open_text(&t, longline, "long", calibs, NULL, 0, err), -2);
    ck_assert_msg(strstr(err, "longer than") != NULL, "%s", err);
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
    tcase_add_test(tc, test_actuator_required);
    tcase_add_test(tc, test_motor_keys_per_actuator);
    tcase_add_test(tc, test_sensor_keys);
    tcase_add_test(tc, test_motor_tolerance_draws);
    tcase_add_test(tc, test_set_b_motor_catalogue);
    tcase_add_test(tc, test_text_loads_as_the_file);
    suite_add_tcase(s, tc);
    return s;
}
