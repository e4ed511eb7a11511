/* mil.c - model-in-the-loop runner: the firmware (app + control law, with
 * the calibration the scenario names) and the plant in one process, stepped
 * in lockstep every control period. The two nodes talk through the in-memory
 * loopback port with the same frames and codec as SIL, so MIL and a lockstep
 * SIL run see exactly the same quantised values. */
#include <errno.h>
#include <getopt.h>
#include <limits.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "../firmware/app/app.h"
#include "../firmware/config/calib.h"
#include "../firmware/port/loopback/can_loopback.h"
#include "law_record.h"
#include "metrics.h"
#include "outfile.h"
#include "run_args.h"
#include "scenario.h"
#include "simnode.h"
#include "trace.h"

static void usage(FILE *f)
{
    fprintf(f,
            "usage: mil [options] SCENARIO\n"
            "\n"
            "Run one scenario model-in-the-loop (the firmware's app and control law with its\n"
            "calibration, and the IWIP plant, in one process) and print the run summary.\n"
            "SCENARIO is a path (it has a '/' or ends in .ini) or a name looked up in the\n"
            "scenario directory (e.g. paper_sine). The firmware's calibration is the one the\n"
            "scenario names ([firmware] calibration) unless --calib says otherwise.\n"
            "\n"
            "options:\n"
            "  -o, --trace FILE       write the per-step trace CSV to FILE ('-' = stdout, -q\n"
            "                         implied)\n"
            "  -s, --seed N           override [noise] seed\n"
            "  -d, --duration S       override [run] duration_s\n"
            "  -S, --set SEC.KEY=VAL  override a scenario key, or calib.KEY=VAL a key of the\n"
            "                         firmware's calibration (repeatable, applied in order,\n"
            "                         the result checked once)\n"
            "  -c, --calib NAME|PATH  the firmware's calibration (a name is looked up in the\n"
            "                         calibration directory)\n"
            "  -C, --calib-dir DIR    where calibration names are looked up (default:\n"
            "                         $IWIP_CALIB_DIR or ./firmware/config)\n"
            "  -j, --json FILE        also write the summary as JSON ('-' = stdout, which then\n"
            "                         carries the JSON alone: -q is implied)\n"
            "  -P, --pil-vec FILE     record what the control law was fed (a processor-in-\n"
            "                         the-loop vector, firmware/port/cortex-m/pil_vec.h)\n"
            "  -D, --scenario-dir DIR where names are looked up (default: $IWIP_SCENARIO_DIR\n"
            "                         or ./scenarios)\n"
            "      --dump             print the scenario as loaded (canonical INI, overrides\n"
            "                         applied) and exit\n"
            "      --dump-calib       print the calibration as loaded and exit\n"
            "      --keys             print the scenario keys as a Markdown table and exit\n"
            "  -q, --quiet            no summary on stdout\n"
            "      --allow-long       run beyond the size guard (3e8 evaluations, a 1e6-row\n"
            "                         trace): a mistyped te_s or duration otherwise refused\n"
            "  -h, --help             this help\n"
            "\n"
            "exit status: 0 ran (whether or not the pendulum fell; see the summary),\n"
            "             2 bad arguments, scenario or calibration, 3 I/O error.\n");
}

typedef struct {
    const char *trace, *json, *vec, *scenario;
    int quiet, dump, dump_calib, allow_long;
    run_args_t ra;
} mil_args_t;

enum { OPT_DUMP = 1000, OPT_DUMP_CALIB, OPT_KEYS, OPT_ALLOW_LONG };

/* @retval -1 go on  @retval >= 0 exit with it */
static int parse_args(mil_args_t *a, int argc, char **argv)
{
    static const struct option opts[] = {
        {"trace", required_argument, NULL, 'o'},   {"seed", required_argument, NULL, 's'},
        {"duration", required_argument, NULL, 'd'}, {"set", required_argument, NULL, 'S'},
        {"calib", required_argument, NULL, 'c'},   {"calib-dir", required_argument, NULL, 'C'},
        {"json", required_argument, NULL, 'j'},    {"scenario-dir", required_argument, NULL, 'D'},
        {"pil-vec", required_argument, NULL, 'P'}, {"dump", no_argument, NULL, OPT_DUMP},
        {"dump-calib", no_argument, NULL, OPT_DUMP_CALIB}, {"keys", no_argument, NULL, OPT_KEYS},
        {"quiet", no_argument, NULL, 'q'},         {"help", no_argument, NULL, 'h'},
        {"allow-long", no_argument, NULL, OPT_ALLOW_LONG},
        {NULL, 0, NULL, 0}};
    int c, rc = 0;
    memset(a, 0, sizeof *a);
    run_args_init(&a->ra);
    while ((c = getopt_long(argc, argv, "o:s:d:S:c:C:j:D:P:qh", opts, NULL)) != -1) {
        switch (c) {
        case 'o': a->trace = optarg; break;
        case 's': rc = run_args_seed(&a->ra, optarg); break;
        case 'd': rc = run_args_duration(&a->ra, optarg); break;
        case 'S': rc = run_args_set(&a->ra, optarg); break;
        case 'c': a->ra.calib = optarg; break;
        case 'C': a->ra.calib_dir = optarg; break;
        case 'j': a->json = optarg; break;
        case 'D': a->ra.dir = optarg; break;
        case 'P': a->vec = optarg; break;
        case OPT_DUMP: a->dump = 1; break;
        case OPT_DUMP_CALIB: a->dump_calib = 1; break;
        case OPT_KEYS: scenario_doc(stdout); return 0;
        case OPT_ALLOW_LONG: a->allow_long = 1; break;
        case 'q': a->quiet = 1; break;
        case 'h': usage(stdout); return 0;
        default: usage(stderr); return 2;
        }
        if (rc != 0) {
            fprintf(stderr, "mil: %s: argument too long or out of memory\n", optarg);
            return 2;
        }
    }
    if (optind != argc - 1) {
        fprintf(stderr, "mil: expected exactly one SCENARIO (try --help)\n");
        return 2;
    }
    const int trace_out = a->trace != NULL && strcmp(a->trace, "-") == 0;
    const int json_out = a->json != NULL && strcmp(a->json, "-") == 0;
    if (trace_out && json_out) {
        fprintf(stderr, "mil: --trace - and --json - cannot both write to stdout\n");
        return 2;
    }
    if (trace_out || json_out) {
        a->quiet = 1; /* stdout carries that file alone */
    }
    a->scenario = argv[optind];
    return -1;
}

/* The summary JSON: the run's record (both sides), the metrics. */
static int write_json(const char *path, const simnode_t *sim, const metrics_summary_t *s)
{
    outfile_t o;
    if (outfile_open(&o, path) != 0) {
        fprintf(stderr, "mil: %s: %s\n", path, strerror(errno));
        return 3;
    }
    fputs("{\n", o.f);
    simnode_record_json(sim, o.f, "  ");
    metrics_json_members(o.f, s, "  ", 1);
    fputs("}\n", o.f);
    if (outfile_close(&o, OUTFILE_COMMIT) != 0) {
        fprintf(stderr, "mil: %s: write failed: %s\n", path, strerror(errno));
        return 3;
    }
    return 0;
}

static char *record_preamble(const simnode_t *sim)
{
    char *buf = NULL;
    size_t len = 0;
    FILE *m = open_memstream(&buf, &len);
    if (m == NULL) {
        return NULL;
    }
    simnode_record_comment(sim, m);
    fclose(m);
    return buf;
}

/* --dump: the scenario, its calibration named by absolute path so that the
 * dump reads back from anywhere; --dump-calib: the calibration as loaded. */
static int dump(const mil_args_t *a, const scenario_t *sc)
{
    int w;
    if (a->dump) {
        char abs[PATH_MAX];
        if (realpath(sc->calib.path, abs) == NULL) {
            fprintf(stderr, "mil: %s: %s\n", sc->calib.path, strerror(errno));
            return 3;
        }
        if (calib_ini_overridden(&sc->calib)) {
            fprintf(stderr, "mil: --dump: the calibration has --set calib.* overrides, which a "
                            "scenario cannot hold: save them with --dump-calib and name that "
                            "file\n");
        }
        w = scenario_write(stdout, sc, abs);
    } else {
        w = calib_ini_write(stdout, &sc->calib);
    }
    if (w != 0 || fflush(stdout) != 0 || ferror(stdout)) {
        fprintf(stderr, "mil: stdout: write failed\n");
        return 3;
    }
    return 0;
}

/* Run the loop; 0, or 3 after an internal error (the firmware did not answer). */
static int run_loop(app_t *app, simnode_t *sim, const can_port_t *sim_port)
{
    const uint32_t n = simnode_steps(sim);
    can_frame_t out[SIMNODE_MAX_OUT], f;
    for (uint32_t k = 0; k < n; k++) {
        const unsigned nout = simnode_publish(sim, out);
        for (unsigned i = 0; i < nout; i++) {
            (void)can_port_send(sim_port, &out[i]);
        }
        while (can_port_recv(&app->port, &f) == 0) {
            if (app_rx(app, &f) == APP_RX_SYNC) {
                app_step(app);
            }
        }
        while (can_port_recv(sim_port, &f) == 0) {
            simnode_rx(sim, &f);
        }
        if (!simnode_step_done(sim)) {
            fprintf(stderr, "mil: step %u: the firmware did not answer (internal error)\n", k);
            return 3;
        }
        simnode_advance(sim);
    }
    return 0;
}

/* One run: the firmware and the plant, their bus, what records them. */
typedef struct {
    mil_args_t a;
    scenario_t sc;
    calib_law_storage_t store;
    simnode_t sim;
    trace_t tr;
    law_record_t rec;
    can_loopback_t bus;
    can_port_t sim_port;
    app_t app;
} mil_run_t;

/* The firmware's law and app from the calibration, the plant's node, the
 * trace, the PIL vector, the loopback bus. @retval 0  @retval 2 a calibration
 * its core rejects  @retval 3 a file that cannot be created */
static int setup(mil_run_t *r)
{
    const mil_args_t *a = &r->a;
    scenario_t *sc = &r->sc;
    app_cfg_t acfg;
    calib_app_cfg(&sc->calib.c, &acfg);
    law_t law;
    if (calib_law_bind(&sc->calib.c, &law, &r->store) != 0) {
        fprintf(stderr, "mil: %s: the calibration is rejected by its core\n", sc->calib.path);
        return 2;
    }
    simnode_init(&r->sim, sc, &r->tr);
    char *pre = record_preamble(&r->sim);
    const int topen = trace_open(&r->tr, a->trace, pre);
    free(pre);
    if (topen != 0) {
        fprintf(stderr, "mil: %s: cannot create trace: %s\n", a->trace, strerror(errno));
        return 3;
    }
    if (a->vec != NULL && sc->calib.c.law != CALIB_LAW_HOSM) {
        fprintf(stderr, "mil: --pil-vec: a PIL vector records the HOSM cores only (law = %s "
                        "runs on the host only)\n", calib_law_names[sc->calib.c.law]);
        (void)trace_close(&r->tr, 0);
        return 2;
    }
    if (a->vec != NULL) {
        ctrl_f32_cfg_t cc;
        calib_ctrl_f32_cfg(&sc->calib.c, &cc);
        if (law_record_open(&r->rec, &law, a->vec, (unsigned)sc->calib.c.arithmetic, &cc) != 0) {
            fprintf(stderr, "mil: %s: cannot create PIL vector: %s\n", a->vec, strerror(errno));
            (void)trace_close(&r->tr, 0);
            return 3;
        }
    }
    /* one process, two nodes, the same frames and codec as SIL */
    can_loopback_init(&r->bus);
    r->sim_port = can_loopback_port(&r->bus.a);
    if (app_init(&r->app, &acfg, law, can_loopback_port(&r->bus.b)) != 0) {
        fprintf(stderr, "mil: %s: app configuration rejected (EINVAL)\n", sc->calib.path);
        (void)trace_close(&r->tr, 0);
        if (a->vec != NULL) {
            (void)law_record_close(&r->rec, a->vec);
            (void)remove(a->vec);
        }
        return 2;
    }
    return 0;
}

/* Close the trace and the PIL vector (removed unless the run completed). */
static int close_outputs(mil_run_t *r, int rc)
{
    const mil_args_t *a = &r->a;
    if (trace_close(&r->tr, rc == 0) != 0) {
        fprintf(stderr, "mil: %s: write failed: %s\n", a->trace, strerror(errno));
        rc = 3;
    }
    if (a->vec != NULL) {
        if (law_record_close(&r->rec, a->vec) != 0 && rc == 0) {
            fprintf(stderr, "mil: %s: write failed\n", a->vec);
            rc = 3;
        }
        if (rc != 0) {
            (void)remove(a->vec); /* no partial vector left behind */
        }
    }
    return rc;
}

/* The summary on stdout (unless quiet) and as JSON (--json). */
static int report(const mil_run_t *r)
{
    const mil_args_t *a = &r->a;
    const scenario_t *sc = &r->sc;
    metrics_summary_t s;
    metrics_summary(&r->sim.m, (double)simnode_steps(&r->sim) * sc->te, &s);
    if (!a->quiet) {
        metrics_print(stdout, sc->path, (unsigned long long)sc->seed, &s);
        printf("actuator          %s\n", scenario_act_names[sc->actuator]);
        feasible_print(stdout, &r->sim.need);
        if (fflush(stdout) != 0 || ferror(stdout)) {
            fprintf(stderr, "mil: stdout: write failed: %s\n", strerror(errno));
            return 3;
        }
    }
    if (a->json != NULL) {
        return write_json(a->json, &r->sim, &s);
    }
    return 0;
}

int main(int argc, char **argv)
{
    static mil_run_t run;
    mil_args_t *a = &run.a;
    int rc = parse_args(a, argc, argv);
    if (rc >= 0) {
        run_args_free(&a->ra);
        return rc;
    }
    char err[SCENARIO_ERR_LEN];
    rc = scenario_open(&run.sc, a->scenario, a->ra.dir, a->ra.calib, a->ra.calib_dir, a->ra.sets,
                       a->ra.nsets, err);
    run_args_free(&a->ra);
    if (rc != 0) {
        fprintf(stderr, "mil: %s\n", err);
        return 2;
    }
    if (a->dump || a->dump_calib) {
        return dump(a, &run.sc);
    }
    if (scenario_check_size(&run.sc, a->trace != NULL, a->allow_long, err) != 0) {
        fprintf(stderr, "mil: %s\n", err);
        return 2;
    }
    rc = setup(&run);
    if (rc != 0) {
        return rc;
    }
    rc = close_outputs(&run, run_loop(&run.app, &run.sim, &run.sim_port));
    return rc != 0 ? rc : report(&run);
}
