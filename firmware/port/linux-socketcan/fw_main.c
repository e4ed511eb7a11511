/* fw_main.c - the firmware as a Linux SIL process on SocketCAN.
 *
 * The same app (firmware/app) as on a microcontroller; only the scheduler
 * differs: in lockstep each SYNC frame triggers one app_step, in real time a
 * timerfd of the calibration's period does (optionally under SCHED_FIFO). Its calibration is a
 * calibration file (firmware/config), read at start-up as a target has it
 * compiled in: --calib, or the one a scenario names in its [firmware]
 * section (the only part of a scenario the firmware reads). */
#ifndef _GNU_SOURCE
#define _GNU_SOURCE
#endif
#include <errno.h>
#include <getopt.h>
#include <poll.h>
#include <sched.h>
#include <signal.h>
#include <stdbool.h>
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/timerfd.h>
#include <unistd.h>

#include "../../app/app.h"
#include "../../config/calib_ini.h"
#include "../../config/json_out.h"
#include "../../protocol/iwip_msg.h"
#include "can_socketcan.h"
#include "rt_stats.h"

static volatile sig_atomic_t g_stop;

static void on_signal(int sig)
{
    g_stop = sig;
}

static void usage(FILE *f)
{
    (void)fprintf(f,
            "usage: iwip-fw [options] [SCENARIO]\n"
            "\n"
            "The IWIP controller firmware as a SIL process on a SocketCAN bus. Its calibration\n"
            "is --calib, or the one SCENARIO names ([firmware] calibration; nothing else of\n"
            "the scenario is read). It consumes SYNC, SIM_Encoder, SIM_MotorStatus and\n"
            "TOOL_FwControl, and sends FW_MotorCmd, telemetry, EMCY and its heartbeat (see\n"
            "firmware/protocol/iwip.dbc).\n"
            "\n"
            "options:\n"
            "  -i, --iface IF          CAN interface (default vcan0)\n"
            "  -m, --mode MODE         lockstep (default): one step per SYNC;\n"
            "                          realtime: one step per timerfd tick of the calibration's\n"
            "                          te_s (5 ms in paper.ini), the timer\n"
            "                          re-phased to Te/2 after each SYNC (free-running without)\n"
            "  -f, --fifo PRIO         realtime: run under SCHED_FIFO at PRIO (needs root)\n"
            "  -t, --idle-timeout MS   exit 4 when the simulator is silent this long\n"
            "                          (no SYNC in lockstep, no encoder in realtime; default 2000)\n"
            "  -w, --sync-timeout MS   the schedule watchdog (default 1000; 0 = off): in lockstep\n"
            "                          no SYNC for this long once running, or in either mode the\n"
            "                          process itself stalled this long (SIGSTOP, starved), is a\n"
            "                          SCHEDULE fault: drive off, EMCY 0x8200, and exit 5\n"
            "  -n, --steps N           stop after N steps (default: run until the simulator\n"
            "                          reports Stopped in its heartbeat)\n"
            "  -j, --json FILE         write counters (and realtime jitter) as JSON ('-' =\n"
            "                          stdout); a write failure is exit 3\n"
            "  -c, --calib NAME|PATH   the calibration (a name is looked up in the calibration\n"
            "                          directory)\n"
            "  -C, --calib-dir DIR     calibration directory (default $IWIP_CALIB_DIR or\n"
            "                          firmware/config)\n"
            "  -D, --scenario-dir DIR  where scenario names are looked up (default\n"
            "                          $IWIP_SCENARIO_DIR or scenarios)\n"
            "  -S, --set calib.KEY=VAL override a calibration key (repeatable), e.g.\n"
            "                          calib.arithmetic=fixed for the fixed-point core;\n"
            "                          firmware.calibration=NAME overrides the scenario's\n"
            "  -q, --quiet             no summary on stderr\n"
            "  -h, --help\n"
            "\n"
            "exit status (docs/exit-status.md): 0 done (simulator stopped, step limit, or\n"
            "SIGTERM), 2 bad arguments or calibration, 3 CAN error (no SocketCAN, no such\n"
            "interface) or the --json file not written, 4 simulator silent, 5 the schedule\n"
            "watchdog tripped (the run is not to be trusted; 4 wins when the simulator also\n"
            "fell silent), 130 SIGINT.\n");
}

typedef struct {
    const char *iface;
    const char *json;
    const char *dir;
    const char *calib;
    const char *calib_dir;
    int realtime;
    int fifo;
    int quiet;
    long idle_ms;
    long steps;
    long sync_ms;
} opts_t;

/* The part of a scenario the firmware reads: [firmware] calibration. */
typedef struct {
    char calibration[INI_KEYS_TEXT_LEN];
} fw_section_t;
/* Read SCENARIO's [firmware] section (and --set firmware.KEY=VALUE) into sec;
 * path receives the scenario file. -1 missing, -2 bad. */
static int read_firmware_section(const char *arg, const char *dir, const char *const *sets,
                                 int nsets, fw_section_t *sec, int line[1], char *path,
                                 size_t len, char err[INI_KEYS_ERR_LEN])
{
    static const ini_key_t k_fw_keys[] = {{"firmware", "calibration", IK_TEXT,
                                           offsetof(fw_section_t, calibration), 0, 0, 0, NULL,
                                           "", ""}};
    ini_keys_t t = {k_fw_keys, 1u, sec, NULL, true};
    t.line = line; /* written by the loader */
    int rc = ini_keys_resolve(arg, dir, NULL, "scenario", path, len, err);
    if (rc == 0) {
        rc = ini_keys_load(&t, path, err);
    }
    for (int i = 0; (rc == 0) && (i < nsets); i++) {
        if (strncmp(sets[i], "firmware.calibration=", 21) == 0) {
            rc = ini_keys_set(&t, 0, sets[i] + 21, "--set", err);
        }
    }
    return rc;
}

static const char *bus_state_name(uint8_t st)
{
    static const char *const k_names[] = {"error-active", "error-warning", "error-passive",
                                          "bus-off"};
    return (st < 4u) ? k_names[st] : "unknown";
}

static void summary(const app_t *a, const can_socketcan_t *s, FILE *f)
{
    (void)fprintf(f,
            "iwip-fw: %u steps, state %d; rx sync %u encoder %u motor %u control %u other %u; "
            "rejected: unknown id %u, bad dlc %u, bad crc %u, repeated %u, wrong sequence %u; "
            "lost (counter gaps) %u; encoder: missing %u, stale max %u, invalid %u, "
            "implausible %u (range %u, jump %u), sync mismatch %u; waiting to engage %u, "
            "drive mode mismatch %u; SYNC refused %u, missing %u; own ids from another node %u; "
            "control refused %u; watchdog %u; faults 0x%x",
            a->n.steps, (int)a->state, a->n.sync, a->n.encoder, a->n.motor, a->n.control,
            a->n.other, a->n.unknown, a->n.bad_dlc, a->n.bad_crc, a->n.repeated, a->n.wrong_seq,
            a->n.lost, a->n.enc_missing, a->n.enc_stale_max, a->n.enc_invalid,
            a->n.enc_range + a->n.enc_jump, a->n.enc_range, a->n.enc_jump,
            a->n.enc_sync_mismatch, a->n.engage_wait, a->n.mode_mismatch, a->n.sync_bad,
            a->n.sync_missing, a->n.id_clash, a->n.fwctl_refused, a->n.watchdog,
            (unsigned)a->faults);
    if (a->safe_state_step >= 0) {
        (void)fprintf(f, " (safe state at step %lld, cause 0x%x)", (long long)a->safe_state_step,
                (unsigned)a->fault_cause);
    }
    (void)fprintf(f, "; port: rx %u, dropped %u, malformed %u, tx %u, tx errors %u; bus %s, bus-off %u, "
            "error-passive %u, error frames %u\n", s->st.rx_frames, s->st.rx_dropped,
            s->st.rx_malformed, s->st.tx_frames, s->st.tx_dropped, bus_state_name(a->bus.state),
            a->n.bus_off, a->n.bus_passive, s->err_frames);
}

/* @retval 0  @retval -1 the file could not be written (said on stderr) */
static int json(const opts_t *o, const calib_file_t *cal, const app_t *a,
                const can_socketcan_t *s, rt_stats_t *rt)
{
    const bool to_stdout = (strcmp(o->json, "-") == 0);
    FILE *f = to_stdout ? stdout : fopen(o->json, "w");
    if (f == NULL) {
        (void)fprintf(stderr, "iwip-fw: %s: %s\n", o->json, strerror(errno));
        return -1;
    }
    (void)fprintf(f, "{\"calibration\": ");
    json_str(f, cal->path);
    (void)fprintf(f, ", \"calibration_cvn\": \"0x%08x\", ", (unsigned)calib_cvn(&cal->c));
    (void)fprintf(f,
            "\"steps\": %u, \"state\": %d, \"faults\": %u, \"rx_sync\": %u, \"rx_encoder\": %u, "
            "\"rx_motor\": %u, \"rx_unknown\": %u, \"rx_bad_dlc\": %u, \"rx_bad_crc\": %u, "
            "\"rx_repeated\": %u, \"rx_wrong_seq\": %u, \"rx_lost\": %u, \"port_rx\": %u, "
            "\"port_rx_dropped\": %u, \"port_rx_malformed\": %u, \"port_tx\": %u, "
            "\"port_tx_dropped\": %u",
            a->n.steps, (int)a->state, a->faults, a->n.sync, a->n.encoder, a->n.motor,
            a->n.unknown, a->n.bad_dlc, a->n.bad_crc, a->n.repeated, a->n.wrong_seq, a->n.lost,
            s->st.rx_frames, s->st.rx_dropped, s->st.rx_malformed, s->st.tx_frames,
            s->st.tx_dropped);
    /* receive path and degraded behaviour (firmware/app/app.h); enc_implausible
     * = enc_range + enc_jump */
    (void)fprintf(f,
            ", \"enc_missing\": %u, \"enc_stale_max\": %u, \"enc_invalid\": %u, "
            "\"enc_implausible\": %u, \"enc_range\": %u, \"enc_jump\": %u, "
            "\"enc_sync_mismatch\": %u, \"enc_sync_skew\": %u, \"mot_stale_max\": %u, \"torque_clamped\": %u, "
            "\"fault_entries\": %u, \"resets\": %u, \"reset_rejected\": %u, "
            "\"engage_wait\": %u, \"mode_mismatch\": %u, \"rx_flood\": %u, "
            "\"safe_state_step\": %lld, \"fault_cause\": %u, \"sync_bad\": %u, "
            "\"sync_missing\": %u, \"id_clash\": %u, \"fwctl_refused\": %u, \"watchdog\": %u",
            a->n.enc_missing, a->n.enc_stale_max, a->n.enc_invalid,
            a->n.enc_range + a->n.enc_jump, a->n.enc_range, a->n.enc_jump,
            a->n.enc_sync_mismatch, a->n.enc_sync_skew, a->n.mot_stale_max, a->n.torque_clamped, a->n.fault_entries,
            a->n.resets, a->n.reset_rejected, a->n.engage_wait, a->n.mode_mismatch, a->n.rx_flood,
            (long long)a->safe_state_step,
            (unsigned)a->fault_cause, a->n.sync_bad, a->n.sync_missing, a->n.id_clash,
            a->n.fwctl_refused, a->n.watchdog);
    /* the bus state (hal/can_port.h; counted, not a fault: app.h) */
    (void)fprintf(f, ", \"bus_state\": \"%s\", \"bus_off\": %u, \"bus_passive\": %u, "
            "\"bus_tx_err\": %u, \"bus_rx_err\": %u, \"port_err_frames\": %u",
            bus_state_name(a->bus.state), a->n.bus_off, a->n.bus_passive,
            (unsigned)a->bus.tx_err, (unsigned)a->bus.rx_err, s->err_frames);
    if (rt != NULL) {
        (void)fprintf(f, ", ");
        rt_stats_json(rt, f);
    }
    (void)fprintf(f, "}\n");
    bool bad = (fflush(f) != 0) || (ferror(f) != 0);
    if (!to_stdout && (fclose(f) != 0)) {
        bad = true;
    }
    if (bad) {
        (void)fprintf(stderr, "iwip-fw: %s: write failed\n", o->json);
        return -1;
    }
    return 0;
}

/* Returns 1 if the frame says the simulator has stopped. */
static int sim_stopped(const can_frame_t *f)
{
    return ((f->id == IWIP_SIM_HEARTBEAT_FRAME_ID) && (f->dlc == 1u) &&
            (f->data[0] == NMT_STOPPED)) ? 1 : 0;
}

#define FW_MAX_SETS 256

typedef struct {
    opts_t o;
    const char *scenario;      /* NULL: --calib only */
    const char *sets[FW_MAX_SETS];
    int nsets;
} args_t;

static int parse_long(const char *arg, long lo, long hi, long *out)
{
    char *end = NULL;
    const long v = strtol(arg, &end, 10);
    if ((end == arg) || (*end != '\0') || (v < lo) || (v > hi)) {
        return -1;
    }
    *out = v;
    return 0;
}

/* @retval -1 go on  @retval >= 0 exit with it */
static int parse_args(args_t *a, int argc, char **argv)
{
    static const struct option lo[] = {
        {"iface", required_argument, NULL, 'i'}, {"mode", required_argument, NULL, 'm'},
        {"fifo", required_argument, NULL, 'f'}, {"idle-timeout", required_argument, NULL, 't'},
        {"sync-timeout", required_argument, NULL, 'w'},
        {"steps", required_argument, NULL, 'n'}, {"json", required_argument, NULL, 'j'},
        {"scenario-dir", required_argument, NULL, 'D'}, {"quiet", no_argument, NULL, 'q'},
        {"set", required_argument, NULL, 'S'}, {"calib", required_argument, NULL, 'c'},
        {"calib-dir", required_argument, NULL, 'C'}, {"help", no_argument, NULL, 'h'},
        {NULL, 0, NULL, 0}};
    const opts_t dflt = {"vcan0", NULL, ini_keys_env_or("IWIP_SCENARIO_DIR", "scenarios"), NULL,
                         calib_ini_dir(), 0, 0, 0, 2000, -1, 1000};
    opts_t *o = &a->o;
    long v = 0;
    int c;
    *o = dflt;
    while ((c = getopt_long(argc, argv, "i:m:f:t:w:n:j:D:S:c:C:qh", lo, NULL)) != -1) {
        switch (c) {
        case 'i': o->iface = optarg; break;
        case 'm':
            if (strcmp(optarg, "lockstep") != 0 && strcmp(optarg, "realtime") != 0) {
                (void)fprintf(stderr, "iwip-fw: --mode: '%s' is not lockstep or realtime\n", optarg);
                return 2;
            }
            o->realtime = strcmp(optarg, "realtime") == 0;
            break;
        case 'f':
            if (parse_long(optarg, 1, 99, &v) != 0) {
                (void)fprintf(stderr, "iwip-fw: --fifo: priority must be 1..99\n");
                return 2;
            }
            o->fifo = (int)v;
            break;
        case 't':
            if (parse_long(optarg, 1, 86400000L, &o->idle_ms) != 0) {
                (void)fprintf(stderr, "iwip-fw: --idle-timeout: expected milliseconds > 0\n");
                return 2;
            }
            break;
        case 'w':
            if (parse_long(optarg, 0, 86400000L, &o->sync_ms) != 0) {
                (void)fprintf(stderr, "iwip-fw: --sync-timeout: expected milliseconds >= 0\n");
                return 2;
            }
            break;
        case 'n':
            if (parse_long(optarg, 1, 2147483647L, &o->steps) != 0) {
                (void)fprintf(stderr, "iwip-fw: --steps: expected a count > 0\n");
                return 2;
            }
            break;
        case 'j': o->json = optarg; break;
        case 'D': o->dir = optarg; break;
        case 'S':
            if (!calib_ini_is_override(optarg) &&
                strncmp(optarg, "firmware.calibration=", 21) != 0) {
                (void)fprintf(stderr, "iwip-fw: --set %s: the firmware takes only calib.KEY=VALUE and "
                        "firmware.calibration=NAME (the other sections are the simulator's)\n",
                        optarg);
                return 2;
            }
            if (a->nsets == FW_MAX_SETS) {
                (void)fprintf(stderr, "iwip-fw: more than %d --set options\n", FW_MAX_SETS);
                return 2;
            }
            a->sets[a->nsets++] = optarg;
            break;
        case 'c': o->calib = optarg; break;
        case 'C': o->calib_dir = optarg; break;
        case 'q': o->quiet = 1; break;
        case 'h': usage(stdout); return 0;
        default: usage(stderr); return 2;
        }
    }
    if ((optind < (argc - 1)) || ((optind == argc) && (o->calib == NULL))) {
        (void)fprintf(stderr, "iwip-fw: expected a SCENARIO or --calib (try --help)\n");
        return 2;
    }
    a->scenario = (optind < argc) ? argv[optind] : NULL;
    return -1;
}

/* --calib, else the scenario's [firmware] calibration (a path in it relative
 * to the scenario); then the calib.* overrides; then the checks, once. A
 * scenario given with --calib is still read, so that a wrong one is an error. */
static int load_calibration(const args_t *a, calib_file_t *cal, char err[INI_KEYS_ERR_LEN])
{
    static fw_section_t sec;
    int line[1] = {0};
    char path[4096];
    char base[4096];
    char e2[INI_KEYS_ERR_LEN];
    path[0] = '\0';
    if (a->scenario != NULL) {
        const int rc = read_firmware_section(a->scenario, a->o.dir, a->sets, a->nsets, &sec, line,
                                             path, sizeof path, err);
        if (rc != 0) {
            return rc;
        }
        if ((a->o.calib == NULL) && (line[0] == 0)) {
            return ini_keys_errorf(err, "%s: [firmware] calibration: required key is missing "
                                   "(or give --calib NAME)", path);
        }
    }
    ini_keys_dir_of(path, base, sizeof base);
    const bool from_scenario = (a->o.calib == NULL);
    const int rc = calib_ini_open(cal, from_scenario ? sec.calibration : a->o.calib,
                                  a->o.calib_dir, from_scenario ? base : NULL, a->sets, a->nsets,
                                  "--set", e2);
    if (rc == -1) {
        if (from_scenario && (line[0] > 0)) {
            (void)ini_keys_errorf(err, "%s:%d: [firmware] calibration: %s", path, line[0], e2);
        } else if (from_scenario) {
            (void)ini_keys_errorf(err, "--set: [firmware] calibration: %s", e2);
        } else {
            (void)ini_keys_errorf(err, "--calib: %s", e2);
        }
        return -1;
    }
    if (rc != 0) {
        (void)snprintf(err, INI_KEYS_ERR_LEN, "%s", e2);
    }
    return rc;
}

typedef struct {
    uint64_t last_pass;   /* start of the loop's last pass */
    uint64_t last_sync;   /* the last SYNC accepted */
    int armed;            /* a SYNC since the last trip: the no-SYNC check is on */
    int started;          /* the simulator has been heard: the stall check is on, the
                           * pre-operational heartbeat off */
} watchdog_t;

/* The schedule watchdog. With check_stall, at the start of each pass of the
 * loop (before its frames) and once after it: a pass takes at most its
 * 100 ms poll, so a longer gap, once the simulator has been heard, is this
 * process stalled (SIGSTOP, starved). With check_sync, after a pass has
 * drained its frames, in lockstep: no SYNC for the timeout once running is
 * a dead or stuck simulator. Either way the step schedule broke: a SCHEDULE
 * fault (drive off, EMCY), and iwip-fw exits 5 (unless a more specific
 * status, 4, ends it). @retval 1 it tripped */
static int schedule_watchdog(app_t *app, const opts_t *o, watchdog_t *w, bool check_stall,
                             bool check_sync)
{
    const uint64_t sync_ns = (uint64_t)o->sync_ms * 1000000ULL;
    const uint64_t now = rt_now_ns();
    const bool stalled = check_stall && (sync_ns > 0u) && (w->started != 0) &&
                         ((now - w->last_pass) > sync_ns);
    const bool no_sync = check_sync && (sync_ns > 0u) && (o->realtime == 0) && (w->armed != 0) &&
                         ((now - w->last_sync) > sync_ns);
    if (check_stall) {
        w->last_pass = now;
    }
    if (!stalled && !no_sync) {
        return 0;
    }
    (void)fprintf(stderr, "iwip-fw: schedule watchdog: %s for more than %ld ms; SCHEDULE fault, "
                  "drive off\n", stalled ? "this process was stalled" : "no SYNC", o->sync_ms);
    app_watchdog(app);
    w->armed = 0; /* once per silence; the next SYNC re-arms it */
    return 1;
}

/* The process: its options, calibration, socket, app and scheduler state. */
typedef struct {
    opts_t o;
    calib_file_t cal;
    can_socketcan_t sock;
    can_port_t port;
    app_t app;
    rt_stats_t rt;
    double te;            /* the calibration's period [s] */
    int tfd;              /* realtime: the period's timerfd (-1 lockstep) */
    uint64_t last_heard;  /* the last SYNC or encoder frame */
    uint64_t last_hb;     /* the last pre-operational heartbeat */
    uint64_t last_step;   /* realtime: the last timer step */
    watchdog_t wd;
    int done;             /* stop: the simulator stopped, or the step limit */
    int rearmed;          /* realtime: a SYNC re-armed the timer since the last step */
    int tripped;          /* the schedule watchdog tripped */
} fw_t;

/* The kernel filters: the app's ids and the simulator's heartbeat (its
 * Stopped ends the run). The list is bounded: a longer one is refused
 * (exit 2); a port that cannot filter receives everything (said once). */
static int set_filters(fw_t *fw)
{
    const uint32_t *ids;
    const unsigned nids = app_rx_ids(&ids);
    uint32_t flt[CAN_PORT_MAX_FILTERS];
    if (nids >= CAN_PORT_MAX_FILTERS) {
        (void)fprintf(stderr, "iwip-fw: %u receive ids do not fit the filter table (%u)\n",
                      nids + 1u, CAN_PORT_MAX_FILTERS);
        return 2;
    }
    (void)memcpy(flt, ids, nids * sizeof ids[0]);
    flt[nids] = IWIP_SIM_HEARTBEAT_FRAME_ID;
    const int rc = can_port_set_filters(&fw->port, flt, nids + 1u);
    if (rc != (int)IWIP_OK) {
        (void)fprintf(stderr, "iwip-fw: %s: kernel filters not set (%s); receiving every id\n",
                      fw->o.iface, (rc == (int)IWIP_EIO) ? can_socketcan_strerror(&fw->sock)
                                                          : "refused");
    }
    return -1;
}

/* realtime: SCHED_FIFO if asked, and the period's timer */
static void timer_start(fw_t *fw)
{
    if (fw->o.fifo > 0) {
        struct sched_param sp = {.sched_priority = fw->o.fifo};
        if (sched_setscheduler(0, SCHED_FIFO, &sp) != 0) {
            (void)fprintf(stderr, "iwip-fw: SCHED_FIFO %d: %s (continuing without)\n", fw->o.fifo,
                          strerror(errno));
        }
    }
    fw->tfd = timerfd_create(CLOCK_MONOTONIC, 0);
    const double ns_f = fw->te * 1e9;
    const long ns = (long)ns_f;
    struct itimerspec its = {{ns / 1000000000L, ns % 1000000000L},
                             {ns / 1000000000L, ns % 1000000000L}};
    (void)timerfd_settime(fw->tfd, 0, &its, NULL);
    rt_stats_init(&fw->rt, fw->te);
}

/* Calibration, law, socket, filters, app, signals, timer.
 * @retval -1 go on  @retval >= 0 exit with it */
static int setup(fw_t *fw, const args_t *args)
{
    char err[INI_KEYS_ERR_LEN];
    fw->o = args->o;
    fw->tfd = -1;
    if (load_calibration(args, &fw->cal, err) != 0) {
        (void)fprintf(stderr, "iwip-fw: %s\n", err);
        return 2;
    }
    app_cfg_t cfg;
    calib_app_cfg(&fw->cal.c, &cfg);
    law_t law;
    static calib_law_storage_t store;
    if (calib_law_bind(&fw->cal.c, &law, &store) != 0) {
        (void)fprintf(stderr, "iwip-fw: %s: the calibration is rejected by its core\n",
                      fw->cal.path);
        return 2;
    }
    fw->te = fw->cal.c.te_s;
    if (can_socketcan_open(&fw->sock, fw->o.iface) != 0) {
        (void)fprintf(stderr, "iwip-fw: %s: %s\n", fw->o.iface, can_socketcan_strerror(&fw->sock));
        return 3;
    }
    fw->port = can_socketcan_port(&fw->sock);
    const int frc = set_filters(fw);
    if (frc >= 0) {
        return frc;
    }
    if (app_init(&fw->app, &cfg, law, fw->port) != 0) {
        (void)fprintf(stderr, "iwip-fw: %s: app configuration rejected\n", fw->cal.path);
        return 2;
    }
    struct sigaction sa;
    (void)memset(&sa, 0, sizeof sa);
    sa.sa_handler = on_signal;
    (void)sigaction(SIGINT, &sa, NULL);
    (void)sigaction(SIGTERM, &sa, NULL);
    if (fw->o.realtime != 0) {
        timer_start(fw);
    }
    fw->last_heard = rt_now_ns();
    fw->last_hb = 0u;
    fw->last_step = 0u;
    fw->wd.last_pass = rt_now_ns();
    return -1;
}

/* realtime: the te_s clock is disciplined by the bus SYNC, as a CANopen
 * synchronous device's is: a SYNC re-arms it to fire half a period later;
 * without SYNCs it free-runs at Te. A SYNC less than half a period after the
 * last step is early and ignored, and only the first SYNC of a period re-arms
 * it, so that SYNCs faster than Te cannot keep re-arming the timer and starve
 * the step */
static void timer_rephase(fw_t *fw)
{
    const double half_f = fw->te * 0.5e9;
    const double ns_f = fw->te * 1e9;
    if ((fw->rearmed == 0) && ((rt_now_ns() - fw->last_step) >= (uint64_t)half_f)) {
        const long ns = (long)ns_f;
        struct itimerspec its = {{ns / 1000000000L, ns % 1000000000L}, {0, ns / 2}};
        (void)timerfd_settime(fw->tfd, 0, &its, NULL);
        fw->rearmed = 1;
    }
}

/* One pass's frames: at most APP_RX_MAX_PER_PERIOD + 1 (one more than a
 * period may bring, so that a flood is seen as one): then the timer and the
 * step run whatever the bus does (a flood livelocked this loop). In lockstep
 * each SYNC is a step. */
static void drain(fw_t *fw)
{
    can_frame_t f;
    unsigned budget = APP_RX_MAX_PER_PERIOD + 1u;
    while ((budget > 0u) && (can_port_recv(&fw->port, &f) == 0)) {
        budget--;
        if (sim_stopped(&f) != 0) {
            fw->done = 1;
            break;
        }
        const enum app_rx_kind k = app_rx(&fw->app, &f);
        if (k == APP_RX_SYNC) {
            fw->wd.last_sync = rt_now_ns();
            fw->wd.armed = 1;
        }
        if ((k == APP_RX_SYNC) || (k == APP_RX_ENCODER)) {
            fw->last_heard = rt_now_ns();
            if ((fw->o.realtime != 0) && (k == APP_RX_SYNC)) {
                timer_rephase(fw);
            }
            fw->wd.started = 1;
        }
        if ((fw->o.realtime == 0) && (k == APP_RX_SYNC)) {
            app_step(&fw->app);
            if ((fw->o.steps > 0) && ((long)fw->app.n.steps >= fw->o.steps)) {
                fw->done = 1;
                break;
            }
        }
    }
}

/* realtime: the timer's step, if it fired in this pass */
static void timer_step(fw_t *fw, const struct pollfd *pt)
{
    if ((pt->revents & POLLIN) != 0) {
        uint64_t exp = 0;
        if (read(fw->tfd, &exp, sizeof exp) == (ssize_t)sizeof exp) {
            rt_stats_wake(&fw->rt, exp);
            app_step(&fw->app);
            fw->last_step = rt_now_ns();
            fw->rearmed = 0;
            if ((fw->o.steps > 0) && ((long)fw->app.n.steps >= fw->o.steps)) {
                fw->done = 1;
            }
        }
    }
}

/* Until the simulator stops, the step limit, a signal, a silence or a poll
 * error. @retval 0, 3 (poll), 4 (simulator silent) */
static int loop(fw_t *fw)
{
    const opts_t *o = &fw->o;
    while ((g_stop == 0) && (fw->done == 0)) {
        struct pollfd p[2] = {{fw->sock.fd, POLLIN, 0}, {fw->tfd, POLLIN, 0}};
        const int np = poll(p, (o->realtime != 0) ? 2 : 1, 100);
        if (np < 0 && errno != EINTR) {
            (void)fprintf(stderr, "iwip-fw: poll: %s\n", strerror(errno));
            return 3;
        }
        if (schedule_watchdog(&fw->app, o, &fw->wd, true, false) != 0) {
            fw->tripped = 1;
        }
        drain(fw);
        /* no SYNC for the timeout, counted after the queue is drained (a SYNC
         * already waiting is not a silence) */
        if ((fw->done == 0) && (schedule_watchdog(&fw->app, o, &fw->wd, false, true) != 0)) {
            fw->tripped = 1;
        }
        if (o->realtime != 0) {
            timer_step(fw, &p[1]);
        }
        const uint64_t now = rt_now_ns();
        if ((fw->wd.started == 0) && ((now - fw->last_hb) > 100000000ull)) {
            /* waiting for the simulator: announce ourselves (pre-operational) */
            can_frame_t f;
            msg_heartbeat_pack(&f, IWIP_FW_HEARTBEAT_FRAME_ID, NMT_PREOPERATIONAL);
            (void)can_port_send(&fw->port, &f);
            fw->last_hb = now;
        }
        if ((fw->done == 0) && ((now - fw->last_heard) > ((uint64_t)o->idle_ms * 1000000ull))) {
            (void)fprintf(stderr, "iwip-fw: no %s from the simulator for %ld ms on %s: it is not "
                          "running or died; torque off, exiting (status 4)\n",
                          (o->realtime != 0) ? "encoder sample" : "SYNC", o->idle_ms, o->iface);
            return 4;
        }
    }
    return 0;
}

/* The drive left with a zero command, the reports, the exit status. */
static int finish(fw_t *fw, int rc)
{
    const opts_t *o = &fw->o;
    int status = rc;
    /* a stall inside the last pass (stopped while draining, then the
     * simulator's Stopped heartbeat in the queue) is a stall all the same */
    if (schedule_watchdog(&fw->app, o, &fw->wd, true, false) != 0) {
        fw->tripped = 1;
    }
    /* leave the drive with a zero command: it answers the last step again,
     * with the next alive counter, which the drive takes as the firmware's
     * latest command (as a second answer in real time) */
    can_frame_t f;
    msg_cmd_pack(&f, 0, 0u, fw->app.sync, &fw->app.cmd_alive);
    (void)can_port_send(&fw->port, &f);
    msg_heartbeat_pack(&f, IWIP_FW_HEARTBEAT_FRAME_ID, NMT_STOPPED);
    (void)can_port_send(&fw->port, &f);
    if (o->realtime != 0) {
        rt_stats_report(&fw->rt, stderr, "iwip-fw");
    }
    if (o->quiet == 0) {
        summary(&fw->app, &fw->sock, stderr);
    }
    if ((o->json != NULL) &&
        (json(o, &fw->cal, &fw->app, &fw->sock, (o->realtime != 0) ? &fw->rt : NULL) != 0) &&
        (status == 0)) {
        status = 3;
    }
    can_socketcan_close(&fw->sock);
    if (g_stop == SIGINT) {
        status = 130;
    } else if ((status == 0) && (fw->tripped != 0)) {
        status = 5;
    } else {
        /* the status as it is */
    }
    return status;
}

int main(int argc, char **argv)
{
    static args_t args;
    static fw_t fw;
    int rc = parse_args(&args, argc, argv);
    if (rc < 0) {
        rc = setup(&fw, &args);
    }
    if (rc < 0) {
        rc = finish(&fw, loop(&fw));
    }
    return rc;
}
