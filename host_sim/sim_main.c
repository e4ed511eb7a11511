/* sim_main.c - the plant simulator as a SIL CAN node on SocketCAN.
 *
 * Plays pendulum, wheel, motor drive and encoder from a scenario (the same
 * files as MIL) and writes the same trace CSV. Lockstep: publish the step's
 * frames, SYNC last, and wait for that step's command and telemetry; real
 * time: its own 5 ms timerfd, applying whatever command is latest. */
#ifndef _GNU_SOURCE
#define _GNU_SOURCE
#endif
#include <errno.h>
#include <getopt.h>
#include <math.h>
#include <poll.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/timerfd.h>
#include <unistd.h>

#include "../firmware/port/linux-socketcan/can_socketcan.h"
#include "../firmware/port/linux-socketcan/rt_stats.h"
#include "../firmware/protocol/gen/iwip.h"
#include "metrics.h"
#include "outfile.h"
#include "run_args.h"
#include "scenario.h"
#include "simnode.h"
#include "trace.h"

static volatile sig_atomic_t g_stop;

static void on_signal(int sig)
{
    g_stop = sig;
}

static void usage(FILE *f)
{
    fprintf(f,
            "usage: iwip-sim [options] SCENARIO\n"
            "\n"
            "The IWIP plant (pendulum, wheel, motor and its drive, sensors) as a SIL node on\n"
            "a SocketCAN bus, driven by SCENARIO (as for 'mil'). Writes the same trace CSV\n"
            "and summary as 'mil'. Applies TOOL_Disturbance frames as extra C1 on top of the\n"
            "scenario's own; the drive takes the command of its own mode only, checks each\n"
            "FW_MotorCmd's E2E (CRC, alive counter), ignores rejected ones, turns the motor\n"
            "off when valid commands stop for 20 ms and reports it in\n"
            "SIM_MotorStatus.MotorStatusBits (bit0 the motor on, bit1 watchdog tripped, bit2\n"
            "the current at its limit, bit3 the voltage at its limit, bit4 drive fault (never\n"
            "set), bit5 a command rejected in the period) and in the --json summary (drive_*).\n"
            "\n"
            "options:\n"
            "  -i, --iface IF          CAN interface (default vcan0)\n"
            "  -m, --mode MODE         lockstep (default) or realtime\n"
            "  -o, --trace FILE        trace CSV (rows so far are kept in FILE.part on failure)\n"
            "  -j, --json FILE         summary as JSON ('-' = stdout)\n"
            "  -s, --seed N            override [noise] seed\n"
            "  -d, --duration S        override [run] duration_s\n"
            "  -S, --set SEC.KEY=VAL   override a scenario key, or calib.KEY=VAL a key of the\n"
            "                          firmware's calibration (repeatable; for the record and\n"
            "                          the reference amplitude: the firmware has its own)\n"
            "  -c, --calib NAME|PATH   the firmware's calibration instead of the scenario's\n"
            "  -C, --calib-dir DIR     where calibration names are looked up (default\n"
            "                          $IWIP_CALIB_DIR or firmware/config)\n"
            "  -t, --timeout MS        lockstep: wait at most MS for a step's command; realtime:\n"
            "                          exit when no command arrives for MS (default 1000)\n"
            "  -T, --step-timeout MS   lockstep: advance a step whose command has not come\n"
            "                          within MS (the drive holds its last command, its\n"
            "                          watchdog zeroes the torque after 20 ms; counted as\n"
            "                          lockstep_step_timeouts); exit 4 only after --timeout\n"
            "                          without any valid command. For lossy buses (a fault\n"
            "                          gateway dropping SYNC or FW_MotorCmd). Default: off\n"
            "  -w, --wait-fw MS        wait at most MS for the firmware's heartbeat before\n"
            "                          starting (default 10000)\n"
            "  -I, --sync-inject       lockstep: also wait, every step, for a TOOL_Disturbance\n"
            "                          set-point for that step (DistApplyAt = SYNC counter), as\n"
            "                          'iwip-inject --sync' sends: deterministic injection\n"
            "  -W, --wait-inject MS    --sync-inject: before SYNC 0, wait at most MS for the\n"
            "                          injector's first frame (iwip-inject sends one at\n"
            "                          start-up; a Python tool takes seconds to start, 5-13 s\n"
            "                          in the vcan guest), then exit 4 (default 30000)\n"
            "  -D, --scenario-dir DIR  where names are looked up (default scenarios)\n"
            "  -M, --allow-calibration-mismatch\n"
            "                          go on (exit 0) when the firmware announces another\n"
            "                          calibration (FW_CalibInfo CVN) than the scenario names;\n"
            "                          by default that is exit 5, as the record would lie\n"
            "      --allow-long        run beyond the size guard (3e8 evaluations, a 1e6-row\n"
            "                          trace), which refuses a mistyped te_s or duration\n"
            "  -q, --quiet             no summary on stdout\n"
            "  -h, --help\n"
            "\n"
            "exit status (docs/exit-status.md): 0 ran (see the summary for falls), 2 bad\n"
            "arguments or scenario, 3 CAN error (no SocketCAN, no such interface, transmit\n"
            "queue stuck) or I/O error (trace, JSON), 4 a peer silent (no firmware\n"
            "heartbeat within --wait-fw, a step's command missing past --timeout, with\n"
            "--sync-inject no injector within --wait-inject or a set-point missing past\n"
            "--timeout), 5 the firmware runs another calibration, 6 stopped by\n"
            "TOOL_SimControl before the duration,\n"
            "7 drive fault: a second commander on the bus (the run's data is not one\n"
            "firmware's; --json has drive_fault_step) (4 to 7: --json is still written;\n"
            "4 and 6: with \"complete\": false, the trace stays FILE.part), 130 SIGINT,\n"
            "143 SIGTERM.\n");
}

static int send_all(const can_port_t *p, int fd, const can_frame_t *f, unsigned n)
{
    for (unsigned i = 0; i < n; i++) {
        int tries = 0;
        for (;;) {
            const int r = can_port_send(p, &f[i]);
            if (r == 0) {
                break;
            }
            if (++tries > 200) {
                return -1;
            }
            struct pollfd pf = {fd, POLLOUT, 0};
            (void)poll(&pf, 1, 1); /* tx queue full: wait for room */
        }
    }
    return 0;
}

/* The command line. */
typedef struct {
    const char *iface, *trace_path, *json_path;
    run_args_t ra;
    int realtime, quiet, sync_inject, allow_mismatch, allow_long;
    long timeout_ms, wait_ms, step_timeout_ms, wait_inject_ms;
} sim_args_t;

/* One run: what its phases share. */
typedef struct {
    sim_args_t a;
    scenario_t sc;
    can_socketcan_t sock;
    can_port_t port;
    simnode_t sim;
    trace_t tr;
    rt_stats_t rt;
    int tfd;               /* realtime: the period's timerfd, else -1 */
    uint32_t n;            /* steps to run */
    uint64_t last_cmd;     /* when the count of valid commands last moved [ns] */
    uint32_t last_n_cmd;
} sim_run_t;

/* @retval -1 go on  @retval >= 0 exit with it */
static int parse_args(sim_args_t *a, int argc, char **argv)
{
    static const struct option lo[] = {
        {"iface", required_argument, NULL, 'i'}, {"mode", required_argument, NULL, 'm'},
        {"trace", required_argument, NULL, 'o'}, {"json", required_argument, NULL, 'j'},
        {"seed", required_argument, NULL, 's'}, {"duration", required_argument, NULL, 'd'},
        {"set", required_argument, NULL, 'S'}, {"timeout", required_argument, NULL, 't'},
        {"wait-fw", required_argument, NULL, 'w'}, {"scenario-dir", required_argument, NULL, 'D'},
        {"sync-inject", no_argument, NULL, 'I'}, {"step-timeout", required_argument, NULL, 'T'},
        {"calib", required_argument, NULL, 'c'}, {"calib-dir", required_argument, NULL, 'C'},
        {"allow-calibration-mismatch", no_argument, NULL, 'M'},
        {"wait-inject", required_argument, NULL, 'W'},
        {"allow-long", no_argument, NULL, 'L'},
        {"quiet", no_argument, NULL, 'q'}, {"help", no_argument, NULL, 'h'}, {NULL, 0, NULL, 0}};
    memset(a, 0, sizeof *a);
    a->iface = "vcan0";
    a->timeout_ms = 1000;
    a->wait_ms = 10000;
    a->wait_inject_ms = 30000;
    run_args_init(&a->ra);
    int c;
    char *end;
    while ((c = getopt_long(argc, argv, "i:m:o:j:s:d:S:c:C:t:w:D:IT:W:MLqh", lo, NULL)) != -1) {
        switch (c) {
        case 'i': a->iface = optarg; break;
        case 'm':
            if (strcmp(optarg, "realtime") == 0) {
                a->realtime = 1;
            } else if (strcmp(optarg, "lockstep") != 0) {
                fprintf(stderr, "iwip-sim: --mode: '%s' is not lockstep or realtime\n", optarg);
                return 2;
            }
            break;
        case 'o': a->trace_path = optarg; break;
        case 'j': a->json_path = optarg; break;
        case 's':
        case 'd':
        case 'S': {
            const int r = (c == 's')   ? run_args_seed(&a->ra, optarg)
                          : (c == 'd') ? run_args_duration(&a->ra, optarg)
                                       : run_args_set(&a->ra, optarg);
            if (r != 0) {
                fprintf(stderr, "iwip-sim: %s: argument too long or out of memory\n", optarg);
                return 2;
            }
            break;
        }
        case 'c': a->ra.calib = optarg; break;
        case 'C': a->ra.calib_dir = optarg; break;
        case 't':
        case 'T':
        case 'W':
        case 'w': {
            const long v = strtol(optarg, &end, 10);
            if (*end != '\0' || v < 1) {
                fprintf(stderr, "iwip-sim: --%s: expected milliseconds > 0\n",
                        c == 't' ? "timeout" : c == 'T' ? "step-timeout"
                                   : c == 'W' ? "wait-inject" : "wait-fw");
                return 2;
            }
            *(c == 't' ? &a->timeout_ms : c == 'T' ? &a->step_timeout_ms
                       : c == 'W' ? &a->wait_inject_ms : &a->wait_ms) = v;
            break;
        }
        case 'D': a->ra.dir = optarg; break;
        case 'I': a->sync_inject = 1; break;
        case 'M': a->allow_mismatch = 1; break;
        case 'L': a->allow_long = 1; break;
        case 'q': a->quiet = 1; break;
        case 'h': usage(stdout); return 0;
        default: usage(stderr); return 2;
        }
    }
    if (optind != argc - 1) {
        fprintf(stderr, "iwip-sim: expected exactly one SCENARIO (try --help)\n");
        return 2;
    }
    return -1;
}

/* The scenario, the bus, the plant's node, the trace, the signals.
 * @retval 0  @retval 2 bad scenario  @retval 3 CAN or trace error */
static int setup(sim_run_t *r, const char *scenario)
{
    sim_args_t *a = &r->a;
    char err[SCENARIO_ERR_LEN];
    const int orc = scenario_open(&r->sc, scenario, a->ra.dir, a->ra.calib, a->ra.calib_dir,
                                  a->ra.sets, a->ra.nsets, err);
    run_args_free(&a->ra);
    if (orc != 0) {
        fprintf(stderr, "iwip-sim: %s\n", err);
        return 2;
    }
    if (scenario_check_size(&r->sc, a->trace_path != NULL, a->allow_long, err) != 0) {
        fprintf(stderr, "iwip-sim: %s\n", err);
        return 2;
    }
    if (can_socketcan_open(&r->sock, a->iface) != 0) {
        fprintf(stderr, "iwip-sim: %s: %s\n", a->iface, can_socketcan_strerror(&r->sock));
        return 3;
    }
    r->port = can_socketcan_port(&r->sock);
    simnode_init(&r->sim, &r->sc, &r->tr);
    char *pre = NULL;
    size_t plen = 0;
    FILE *m = open_memstream(&pre, &plen);
    if (m != NULL) {
        simnode_record_comment(&r->sim, m);
        fclose(m);
    }
    const int topen = trace_open(&r->tr, a->trace_path, pre);
    free(pre);
    if (topen != 0) {
        fprintf(stderr, "iwip-sim: %s: cannot create trace: %s\n", a->trace_path,
                strerror(errno));
        return 3;
    }
    struct sigaction sa;
    memset(&sa, 0, sizeof sa);
    sa.sa_handler = on_signal;
    sigaction(SIGINT, &sa, NULL);
    sigaction(SIGTERM, &sa, NULL);
    r->sim.sync_inject = (uint8_t)(a->sync_inject && !a->realtime);
    r->n = simnode_steps(&r->sim);
    r->tfd = -1;
    return 0;
}

/* Wait for the firmware to be on the bus and, with --sync-inject, for the
 * injector's first frame (iwip-inject sends one at start-up, the set-point
 * for step 0): once SYNC 0 is out the firmware's schedule watchdog allows
 * no long wait for a step. @retval 0  @retval 4 a peer silent */
static int wait_for_peers(sim_run_t *r)
{
    const sim_args_t *a = &r->a;
    simnode_t *sim = &r->sim;
    can_frame_t f;
    const uint64_t t0 = rt_now_ns();
    int seen = 0;
    while (!(seen && (!sim->sync_inject || sim->n.disturbance > 0u)) && !g_stop) {
        struct pollfd p = {r->sock.fd, POLLIN, 0};
        (void)poll(&p, 1, 50);
        while (can_port_recv(&r->port, &f) == 0) {
            seen |= (f.id == IWIP_FW_HEARTBEAT_FRAME_ID);
            simnode_rx(sim, &f); /* e.g. a disturbance set-point sent early */
        }
        if (!seen && rt_now_ns() - t0 > (uint64_t)a->wait_ms * 1000000ull) {
            fprintf(stderr, "iwip-sim: no heartbeat from the firmware (id 0x701) on %s within "
                    "%ld ms: is iwip-fw running? (status 4)\n", a->iface, a->wait_ms);
            return 4;
        }
        if (sim->sync_inject && sim->n.disturbance == 0u &&
            rt_now_ns() - t0 > (uint64_t)a->wait_inject_ms * 1000000ull) {
            fprintf(stderr, "iwip-sim: --sync-inject: no frame from the injector "
                    "(TOOL_Disturbance 0x200) on %s within %ld ms (--wait-inject): is "
                    "'iwip-inject --sync' running? (status 4)\n", a->iface, a->wait_inject_ms);
            return 4;
        }
    }
    return 0;
}

/* realtime: the period's timer and its statistics */
static void start_timer(sim_run_t *r)
{
    r->tfd = timerfd_create(CLOCK_MONOTONIC, 0);
    const long ns = (long)(r->sc.te * 1e9);
    struct itimerspec its = {{0, ns}, {0, ns}};
    if (ns >= 1000000000L) {
        its.it_interval.tv_sec = its.it_value.tv_sec = ns / 1000000000L;
        its.it_interval.tv_nsec = its.it_value.tv_nsec = ns % 1000000000L;
    }
    timerfd_settime(r->tfd, 0, &its, NULL);
    rt_stats_init(&r->rt, r->sc.te);
}

static void drain(sim_run_t *r)
{
    can_frame_t f;
    while (can_port_recv(&r->port, &f) == 0) {
        simnode_rx(&r->sim, &f);
    }
}

/* Publish the step's frames (SYNC last). @retval 0  @retval 3 transmit queue stuck */
static int publish(sim_run_t *r)
{
    can_frame_t out[SIMNODE_MAX_OUT];
    const unsigned no = simnode_publish(&r->sim, out);
    if (send_all(&r->port, r->sock.fd, out, no) != 0) {
        fprintf(stderr, "iwip-sim: %s: transmit queue stuck\n", r->a.iface);
        return 3;
    }
    return 0;
}

/* Real time, one timer tick: take what arrived, sample and publish, integrate
 * the period. Missed ticks are caught up (one step per expiration), so
 * simulated time stays locked to the wall clock as a real plant's does.
 * @retval 0  @retval 3 CAN error  @retval 4 the firmware silent */
static int tick_realtime(sim_run_t *r)
{
    simnode_t *sim = &r->sim;
    uint64_t exp = 0;
    struct pollfd pt = {r->tfd, POLLIN, 0};
    if (poll(&pt, 1, 1000) <= 0 || read(r->tfd, &exp, sizeof exp) != (ssize_t)sizeof exp) {
        return 0;
    }
    rt_stats_wake(&r->rt, exp);
    for (uint64_t e = 0; e < exp && sim->k < r->n; e++) {
        drain(r);
        if (sim->n.cmd != r->last_n_cmd) {
            r->last_n_cmd = sim->n.cmd;
            r->last_cmd = rt_now_ns();
        } else if (sim->k > 0 &&
                   rt_now_ns() - r->last_cmd > (uint64_t)r->a.timeout_ms * 1000000ull) {
            fprintf(stderr, "iwip-sim: no torque command for %ld ms at step %u: the "
                    "firmware stopped or died (drive torque zeroed by its watchdog); "
                    "status 4\n", r->a.timeout_ms, sim->k);
            return 4;
        }
        if (publish(r) != 0) {
            return 3;
        }
        /* the command answering this sample applies to this period if it
         * arrives within 0.9 of a period (the compute-delay budget); else
         * the drive holds the previous one. No wait while catching up. */
        const uint64_t until = rt_now_ns() + (e + 1 == exp ? (uint64_t)(r->sc.te * 0.9e9) : 0u);
        while (!simnode_step_done(sim)) {
            const uint64_t now = rt_now_ns();
            if (now >= until) {
                break;
            }
            struct pollfd p = {r->sock.fd, POLLIN, 0};
            (void)poll(&p, 1, (int)((until - now) / 1000000ull) + 1);
            drain(r);
        }
        simnode_advance(sim);
    }
    return 0;
}

/* Lockstep, one step: publish, wait for that step's command and telemetry,
 * advance. @retval 0  @retval 3 CAN error  @retval 4 a peer silent */
static int step_lockstep(sim_run_t *r)
{
    const sim_args_t *a = &r->a;
    simnode_t *sim = &r->sim;
    if (publish(r) != 0) {
        return 3;
    }
    const uint64_t t_pub = rt_now_ns();
    const uint64_t deadline = t_pub + (uint64_t)a->timeout_ms * 1000000ull;
    /* --step-timeout: give up on this step's command early, unless no valid
     * command at all came for --timeout (then the firmware is gone) */
    const uint64_t step_deadline =
        a->step_timeout_ms > 0 ? t_pub + (uint64_t)a->step_timeout_ms * 1000000ull : deadline;
    int rc = 0;
    while (!simnode_step_done(sim) && !g_stop) {
        const uint64_t now = rt_now_ns();
        if (sim->n.cmd != r->last_n_cmd) {
            r->last_n_cmd = sim->n.cmd;
            r->last_cmd = now;
        }
        if (a->step_timeout_ms > 0 && now >= step_deadline &&
            now - r->last_cmd <= (uint64_t)a->timeout_ms * 1000000ull) {
            sim->n.step_timeouts++;
            break;
        }
        if (a->step_timeout_ms > 0 && now >= step_deadline) {
            fprintf(stderr, "iwip-sim: step %u (t = %.3f s): no valid torque command from "
                    "the firmware for %ld ms (steps advanced without one: %u): it stopped "
                    "or died; status 4\n", sim->k, (double)sim->k * r->sc.te, a->timeout_ms,
                    sim->n.step_timeouts);
            rc = 4;
            break;
        }
        if (now >= deadline) {
            if (sim->got_cmd && sim->got_state) {
                fprintf(stderr, "iwip-sim: step %u (t = %.3f s): no disturbance set-point "
                        "within %ld ms (--sync-inject): the injector stopped or died; "
                        "status 4\n", sim->k, (double)sim->k * r->sc.te, a->timeout_ms);
            } else {
                fprintf(stderr, "iwip-sim: step %u (t = %.3f s): no torque command from the "
                        "firmware within %ld ms: it stopped or died; status 4\n", sim->k,
                        (double)sim->k * r->sc.te, a->timeout_ms);
            }
            rc = 4;
            break;
        }
        struct pollfd p = {r->sock.fd, POLLIN, 0};
        (void)poll(&p, 1, (int)(((step_deadline < deadline ? step_deadline : deadline) - now) /
                                1000000ull) + 1);
        drain(r);
    }
    if (sim->n.cmd != r->last_n_cmd) {
        r->last_n_cmd = sim->n.cmd;
        r->last_cmd = rt_now_ns();
    }
    if (rc != 0 || g_stop) {
        return rc;
    }
    simnode_advance(sim);
    return 0;
}

/* Every step until the duration, a stop, a signal or an error. */
static int run_loop(sim_run_t *r)
{
    int rc = 0;
    r->last_cmd = rt_now_ns();
    r->last_n_cmd = 0;
    while (rc == 0 && !g_stop && r->sim.k < r->n && !r->sim.stop_requested) {
        rc = r->a.realtime ? tick_realtime(r) : step_lockstep(r);
    }
    return rc;
}

/* After the loop: heartbeat Stopped, the trace, the counters, the checks that
 * set 5, 6 or 7, the summary and the JSON. Returns the exit status. */
static int finish(sim_run_t *r, int rc)
{
    const sim_args_t *a = &r->a;
    const scenario_t *sc = &r->sc;
    simnode_t *sim = &r->sim;
    /* tell the firmware we are done: heartbeat Stopped */
    can_frame_t f;
    memset(&f, 0, sizeof f);
    f.id = IWIP_SIM_HEARTBEAT_FRAME_ID;
    f.dlc = 1u;
    f.data[0] = 4u;
    (void)send_all(&r->port, r->sock.fd, &f, 1u);

    if (rc == 0 && !g_stop && sim->stop_requested && sim->k < r->n) {
        /* a TOOL_SimControl Stop ends the run early: not a complete run */
        fprintf(stderr, "iwip-sim: stopped by TOOL_SimControl at step %u of %u (t = %.3f s of "
                "%.3f s): the run is incomplete; status 6\n", sim->k, r->n,
                (double)sim->k * sc->te, sc->duration);
        rc = 6;
    }
    const int ok = (rc == 0 && !g_stop);
    if (trace_close(&r->tr, ok) != 0 && ok) {
        fprintf(stderr, "iwip-sim: %s: write failed\n", a->trace_path);
        rc = 3;
    } else if (!ok && a->trace_path != NULL) {
        fprintf(stderr, "iwip-sim: run incomplete: the %u rows written are in %s.part\n", sim->k,
                a->trace_path);
    }
    if (a->realtime && r->tfd >= 0) {
        rt_stats_report(&r->rt, stderr, "iwip-sim");
    }
    fprintf(stderr,
            "iwip-sim: rx cmd %u tlm %u disturbance %u control %u; rejected: unknown id %u, "
            "bad dlc %u, bad crc %u, repeated %u, wrong sequence %u; stale cmd %u; watchdog "
            "trips %u (%u periods motor off); commands in another mode %u; current limit %u, "
            "voltage limit %u periods; "
            "lockstep step timeouts %u; port: dropped %u, malformed %u\n",
            sim->n.cmd, sim->n.tlm, sim->n.disturbance, sim->n.control, sim->n.unknown,
            sim->n.bad_dlc, sim->n.bad_crc, sim->n.repeated, sim->n.wrong_seq, sim->n.stale_cmd,
            sim->n.watchdog_trips, sim->n.watchdog_steps, sim->n.cmd_wrong_mode,
            sim->n.current_limited, sim->n.voltage_limited, sim->n.step_timeouts,
            r->sock.st.rx_dropped, r->sock.st.rx_malformed);
    if (sim->fw_cvn_seen && sim->fw_cvn != calib_cvn(&sc->calib.c)) {
        fprintf(stderr, "iwip-sim: %s: the firmware announced calibration CVN 0x%08x, the "
                "scenario names %s (CVN 0x%08x): the record's calibration is not the one that "
                "ran%s\n", a->allow_mismatch ? "warning" : "error", (unsigned)sim->fw_cvn,
                sc->calib.path, (unsigned)calib_cvn(&sc->calib.c),
                a->allow_mismatch ? "" : " (status 5; --allow-calibration-mismatch to go on)");
        if (!a->allow_mismatch && rc == 0) {
            rc = 5;
        }
    }
    if (sim->drive_fault) {
        fprintf(stderr, "iwip-sim: drive fault at step %d: %u valid commands answered a SYNC "
                "already answered (a second commander on the bus); the motor was off from "
                "there; status 7\n", (int)sim->n.drive_fault_first, sim->n.cmd_conflict);
        if (rc == 0) {
            rc = 7;
        }
    }
    metrics_summary_t s;
    metrics_summary(&sim->m, (double)sim->k * sc->te, &s);
    if (!a->quiet && rc == 0) {
        metrics_print(stdout, sc->path, (unsigned long long)sc->seed, &s);
    }
    if (a->json_path != NULL && (rc == 0 || rc == 4 || rc == 5 || rc == 6 || rc == 7) &&
        sim->k > 0) {
        outfile_t o;
        if (outfile_open(&o, a->json_path) != 0) {
            fprintf(stderr, "iwip-sim: %s: %s\n", a->json_path, strerror(errno));
            rc = (rc == 0) ? 3 : rc;
        } else {
            fputs("{\n", o.f);
            simnode_record_json(sim, o.f, "  ");
            metrics_json_members(o.f, &s, "  ", 0);
            fprintf(o.f, "  \"complete\": %s,\n",
                    ((rc == 0 || rc == 5 || rc == 7) && !g_stop) ? "true" : "false");
            simnode_drive_json(sim, o.f, "  ");
            fputs("\n}\n", o.f);
            if (outfile_close(&o, OUTFILE_COMMIT) != 0) {
                fprintf(stderr, "iwip-sim: %s: write failed: %s\n", a->json_path,
                        strerror(errno));
                rc = (rc == 0) ? 3 : rc;
            }
        }
    }
    return rc;
}

int main(int argc, char **argv)
{
    static sim_run_t run;
    int rc = parse_args(&run.a, argc, argv);
    if (rc >= 0) {
        return rc;
    }
    rc = setup(&run, argv[optind]);
    if (rc != 0) {
        return rc;
    }
    rc = wait_for_peers(&run);
    if (rc == 0 && run.a.realtime) {
        start_timer(&run);
    }
    if (rc == 0) {
        rc = run_loop(&run);
    }
    rc = finish(&run, rc);
    can_socketcan_close(&run.sock);
    return g_stop ? 128 + (int)g_stop : rc;
}
