"""Run one scenario software-in-the-loop on a SocketCAN bus.

Starts the firmware (build/iwip-fw) and the plant simulator (build/iwip-sim)
as two processes on the bus, records the whole bus with python-can's
can.Logger, waits for the run to end, and stops every process it started,
also on failure, Ctrl-C or SIGTERM. Needs a real vcan (or can) interface:
where the kernel has none, run it through tools/vcan run (make sil does).

With --gateway RULE (repeatable; 'none' = forward only) or --gateway-faults
FILE the firmware and the simulator sit on two buses, the firmware on
--channel (vcan0), the simulator on --plant-channel (vcan1), and the fault
gateway (python -m iwip_tools.gateway, rules as in its --help) forwards
between them. It is started first and waited for, and stopped (SIGTERM: it
drains, closes its fault log and writes its JSON) after the run. Its fault log
and counts land next to the trace (TRACE without .csv + .faults.csv and
.faults.json) unless --gateway-log / --gateway-json say otherwise. --log
records the firmware's side (what the controller received). Time windows: use
at_sync=/until_sync= (SYNC steps, exact in lockstep); at=/until= are wall
seconds since the first SYNC (--origin sync), which in lockstep are not
simulated seconds. In lockstep the simulator waits for each step's command; a
dropped SYNC or FW_MotorCmd would stall it for --timeout (1 s) and end the run
with status 4, so with a gateway iwip-sim gets --step-timeout (default 500 ms; 0 = off):
such a step advances without its command (the drive holds the last one and its
watchdog zeroes the torque after 20 ms) and is counted (lockstep_step_timeouts
in the simulator's JSON).

where things are (any working directory): --build DIR (default $IWIP_BUILD,
else the build/ of the repository these tools are in, else ./build) holds
iwip-fw and iwip-sim; scenario names are looked up in --scenario-dir (default
$IWIP_SCENARIO_DIR, else the repository's scenarios/), calibration names in
--calib-dir (default $IWIP_CALIB_DIR, else the repository's firmware/config);
a scenario given as a path is taken as it is.

exit status (docs/exit-status.md): 0 the run ended well, 2 usage error (or
build/iwip-fw, build/iwip-sim not built), 3 the bus: the logger or the gateway
cannot open it or failed (also the logger's disk); else the simulator's status
when not 0 (2 to 7: iwip-sim --help), else the firmware's (2 to 5: iwip-fw
--help); 130, 143 stopped by SIGINT, SIGTERM (both children stopped).
"""
from __future__ import annotations

import argparse
import os
import signal
import subprocess
import sys
import threading

# the repository these tools sit in (in-tree or editable install); None when installed
_ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
REPO = _ROOT if os.path.isfile(os.path.join(_ROOT, "firmware", "protocol", "iwip.dbc")) else None


def _repo_path(*parts: str) -> str | None:
    return os.path.join(REPO, *parts) if REPO else None


def default_build() -> str:
    """$IWIP_BUILD, else the repository's build/ (where make puts iwip-fw), else ./build."""
    return os.environ.get("IWIP_BUILD") or _repo_path("build") or "build"


def default_scenario_dir() -> str:
    return os.environ.get("IWIP_SCENARIO_DIR") or _repo_path("scenarios") or "scenarios"


def default_calib_dir() -> str:
    return os.environ.get("IWIP_CALIB_DIR") or _repo_path("firmware", "config") or "firmware/config"


BUILD = default_build()


class BusRecorder:
    """Record the bus with iwip-log's recorder (can.Logger) in a thread."""

    def __init__(self, channel: str, path: str):
        from . import log as canlog

        self.stop_evt, self.ready = threading.Event(), threading.Event()
        self.result: dict = {}

        def work():
            try:
                self.result["rc"] = canlog.run(["-i", "socketcan", "-c", channel, path],
                                               stop=self.stop_evt, ready=self.ready)
            except Exception as e:  # noqa: BLE001 - reported by the caller
                self.result["error"] = e
                self.ready.set()

        self.thread = threading.Thread(target=work, name="iwip-log", daemon=True)
        self.thread.start()
        self.ready.wait(60)
        if "error" in self.result:
            raise self.result["error"]

    def stop(self) -> int:
        self.stop_evt.set()
        self.thread.join(120)
        return self.result.get("rc", 1)


def _stop(proc: subprocess.Popen | None, grace: float = 3.0) -> int | None:
    if proc is None:
        return None
    if proc.poll() is None:
        proc.send_signal(signal.SIGTERM)
        try:
            proc.wait(grace)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
    return proc.returncode


class GatewayProc:
    """python -m iwip_tools.gateway as a child process: started, waited for
    (its 'forwarding' line on stderr, printed once both buses and the fault log
    are open), stopped with SIGTERM. Its stderr is echoed to ours as it comes,
    its stdout (summary and table) at the stop."""

    def __init__(self, fw_channel: str, plant_channel: str, rules, rule_files, log: str,
                 json_path: str, extra=(), ready_timeout: float = 120.0):
        tools_dir = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
        env = dict(os.environ)
        env["PYTHONPATH"] = tools_dir + (os.pathsep + env["PYTHONPATH"]
                                         if env.get("PYTHONPATH") else "")
        env["PYTHONUNBUFFERED"] = "1"
        cmd = [sys.executable, "-m", "iwip_tools.gateway", "--fw-channel", fw_channel,
               "--plant-channel", plant_channel, "--origin", "sync", "--log", log,
               "--json", json_path, *extra]
        for r in rules:
            if r.strip().lower() != "none":
                cmd += ["--fault", r]
        for f in rule_files:
            cmd += ["--faults", f]
        self.cmd = cmd
        self.json = json_path
        self.ready = threading.Event()
        self.proc = subprocess.Popen(cmd, env=env, stdout=subprocess.PIPE,
                                     stderr=subprocess.PIPE, text=True)
        self.out: list = []

        def pump_err():
            for line in self.proc.stderr:
                sys.stderr.write(line)
                sys.stderr.flush()
                if " forwarding " in line:
                    self.ready.set()
            self.ready.set()  # exited: let the waiter see it

        def pump_out():
            self.out.append(self.proc.stdout.read())

        self.threads = [threading.Thread(target=pump_err, daemon=True),
                        threading.Thread(target=pump_out, daemon=True)]
        for th in self.threads:
            th.start()
        self.ready.wait(ready_timeout)
        if self.proc.poll() is not None or not self.ready.is_set():
            rc = self.stop()
            raise RuntimeError(f"the gateway did not start (status {rc}): {' '.join(cmd)}")

    def stop(self, grace: float = 15.0) -> int | None:
        rc = _stop(self.proc, grace)
        for th in self.threads:
            th.join(5)
        if self.out and self.out[0]:
            sys.stdout.write(self.out[0])
            sys.stdout.flush()
            self.out = []
        return rc


def _where_args(a: argparse.Namespace) -> list:
    """--scenario-dir/--calib-dir for iwip-fw and iwip-sim, only where they would
    not find the same directory by themselves (their defaults are relative to
    the working directory; the paths they record stay as before in the repository)."""
    out = []
    for opt, given, env, default, own in (
            ("--scenario-dir", a.scenario_dir, "IWIP_SCENARIO_DIR", default_scenario_dir(),
             "scenarios"),
            ("--calib-dir", a.calib_dir, "IWIP_CALIB_DIR", default_calib_dir(), "firmware/config")):
        d = given or os.environ.get(env) or default
        if given or os.path.realpath(d) != os.path.realpath(os.environ.get(env) or own):
            out += [opt, d]
    return out


def _stem(path: str) -> str:
    return path[:-4] if path.lower().endswith(".csv") else os.path.splitext(path)[0]


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="iwip-sil", description=__doc__.splitlines()[0],
                                epilog="\n\n".join(__doc__.split("\n\n")[1:]),
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("scenario", help="scenario name or path (as for mil)")
    p.add_argument("--channel", default="vcan0", help="SocketCAN interface (default vcan0)")
    p.add_argument("--mode", choices=("lockstep", "realtime"), default="lockstep")
    p.add_argument("--trace", help="trace CSV written by the simulator")
    p.add_argument("--log", help="bus log (any can.Logger format: .log .asc .blf .csv ...)")
    p.add_argument("--json", help="simulator summary JSON")
    p.add_argument("--fw-json", help="firmware counters JSON")
    p.add_argument("--seed", help="override [noise] seed")
    p.add_argument("--duration", help="override [run] duration_s")
    p.add_argument("--set", action="append", default=[], metavar="SEC.KEY=VAL",
                   help="override (repeatable): calib.KEY=VAL and firmware.calibration=NAME go "
                        "to the firmware and to the simulator (for its record), any other "
                        "SEC.KEY=VAL to the simulator only, e.g. calib.arithmetic=fixed, "
                        "plant.mlg_scale=1.5")
    p.add_argument("--calib", metavar="NAME|PATH",
                   help="the firmware's calibration instead of the scenario's [firmware] one")
    p.add_argument("--fifo", type=int, help="realtime: SCHED_FIFO priority for the firmware")
    w = p.add_argument_group("where")
    w.add_argument("--build", metavar="DIR", default=None,
                   help=f"where iwip-fw and iwip-sim are (default {default_build()})")
    w.add_argument("--scenario-dir", metavar="DIR", default=None,
                   help=f"where scenario names are looked up (default {default_scenario_dir()})")
    w.add_argument("--calib-dir", metavar="DIR", default=None,
                   help=f"where calibration names are looked up (default {default_calib_dir()})")
    w.add_argument("--dbc", metavar="FILE",
                   help="the DBC for the bus logger and the gateway (default: as theirs)")
    g = p.add_argument_group("fault gateway")
    g.add_argument("--gateway", action="append", default=[], metavar="RULE",
                   help="run through the fault gateway with this rule (repeatable), e.g. "
                        "'id=0x110,dir=p2f,kind=drop,rate=0.05,seed=1'; 'none' = no rule")
    g.add_argument("--gateway-faults", action="append", default=[], metavar="FILE",
                   help="a gateway rule file (repeatable)")
    g.add_argument("--plant-channel", default="vcan1",
                   help="with a gateway: the simulator's interface (default vcan1)")
    g.add_argument("--gateway-log", metavar="FILE",
                   help="fault log (default: TRACE stem + .faults.csv)")
    g.add_argument("--gateway-json", metavar="FILE",
                   help="gateway counts JSON (default: TRACE stem + .faults.json)")
    g.add_argument("--step-timeout", type=int, metavar="MS",
                   help="lockstep: iwip-sim --step-timeout (default 500 with a gateway, "
                        "off without; 0 = off)")
    g.add_argument("--sim-timeout", type=int, metavar="MS",
                   help="iwip-sim --timeout (default its own, 1000)")
    a = p.parse_args(argv)
    if a.dbc:
        from .common import use_dbc

        use_dbc(a.dbc)  # the logger here, the gateway through $IWIP_DBC
    build = a.build or default_build()
    where = _where_args(a)
    use_gw = bool(a.gateway or a.gateway_faults)
    if use_gw:
        stem = _stem(a.trace or a.log or a.json or "iwip-sil")
        a.gateway_log = a.gateway_log or stem + ".faults.csv"
        a.gateway_json = a.gateway_json or stem + ".faults.json"
        if a.plant_channel == a.channel:
            print(f"iwip-sil: --plant-channel must differ from --channel ({a.channel})",
                  file=sys.stderr)
            return 2
    step_timeout = a.step_timeout
    if step_timeout is None and use_gw and a.mode == "lockstep":
        step_timeout = 500

    for exe in ("iwip-fw", "iwip-sim"):
        if not os.access(os.path.join(build, exe), os.X_OK):
            print(f"iwip-sil: {os.path.join(build, exe)} is not built (make all, or --build DIR)",
                  file=sys.stderr)
            return 2
    for path in (a.trace, a.log, a.json, a.fw_json, a.gateway_log, a.gateway_json):
        if path:
            os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)

    fw = sim = rec = gw = None
    interrupted = []

    def on_signal(signum, _frame):
        interrupted.append(signum)
        raise KeyboardInterrupt

    # SIGINT too, explicitly: a shell starts a background job with SIGINT
    # ignored, and Python then leaves it ignored (issue 14: a backgrounded
    # iwip-sil only answered SIGTERM)
    signal.signal(signal.SIGTERM, on_signal)
    signal.signal(signal.SIGINT, on_signal)
    try:
        if use_gw:
            try:
                gw = GatewayProc(a.channel, a.plant_channel, a.gateway, a.gateway_faults,
                                 a.gateway_log, a.gateway_json)
            except RuntimeError as e:
                print(f"iwip-sil: {e}", file=sys.stderr)
                return 3
        if a.log:
            try:
                rec = BusRecorder(a.channel, a.log)
            except Exception as e:  # noqa: BLE001 - ToolError or python-can's own
                print(f"iwip-sil: cannot log {a.channel}: {e}", file=sys.stderr)
                return 3
        fw_cmd = [os.path.join(build, "iwip-fw"), a.scenario, *where, "--iface", a.channel,
                  "--mode", a.mode, "--quiet"]
        if a.fw_json:
            fw_cmd += ["--json", a.fw_json]
        if a.fifo:
            fw_cmd += ["--fifo", str(a.fifo)]
        calib_args = ["--calib", a.calib] if a.calib else []
        fw_cmd += calib_args
        for s in a.set:
            # the firmware's part: its calibration and the scenario's choice of it
            if s.startswith(("calib.", "firmware.calibration=")):
                fw_cmd += ["--set", s]
        sim_cmd = [os.path.join(build, "iwip-sim"), a.scenario, *where,
                   "--iface", a.plant_channel if use_gw else a.channel, "--mode", a.mode]
        if step_timeout:
            sim_cmd += ["--step-timeout", str(step_timeout)]
        if a.sim_timeout:
            sim_cmd += ["--timeout", str(a.sim_timeout)]
        for opt, val in (("--trace", a.trace), ("--json", a.json), ("--seed", a.seed),
                         ("--duration", a.duration)):
            if val:
                sim_cmd += [opt, val]
        sim_cmd += calib_args
        for s in a.set:
            sim_cmd += ["--set", s]
        fw = subprocess.Popen(fw_cmd)
        sim = subprocess.Popen(sim_cmd)
        sim_rc = sim.wait()
        try:
            fw_rc: int | None = fw.wait(5.0)
        except subprocess.TimeoutExpired:
            print("iwip-sil: firmware did not exit 5 s after the simulator; stopping it",
                  file=sys.stderr)
            fw_rc = _stop(fw)
    except KeyboardInterrupt:
        print("iwip-sil: interrupted; stopping firmware and simulator", file=sys.stderr)
        _stop(sim)
        _stop(fw)
        if rec is not None:
            rec.stop()
        if gw is not None:
            gw.stop()
        return 128 + (interrupted[0] if interrupted else signal.SIGINT)
    finally:
        _stop(sim)
        _stop(fw)
    gw_rc = gw.stop() if gw is not None else 0
    if rec is not None and rec.stop() != 0:
        print("iwip-sil: the bus logger failed (see above)", file=sys.stderr)
        return 3
    if gw_rc not in (0, None):
        print(f"iwip-sil: the gateway exited {gw_rc}", file=sys.stderr)
        return 3
    if sim_rc != 0:
        print(f"iwip-sil: simulator exited {sim_rc}", file=sys.stderr)
        return sim_rc
    if fw_rc not in (0, None):
        print(f"iwip-sil: firmware exited {fw_rc}", file=sys.stderr)
        return fw_rc
    return 0


if __name__ == "__main__":
    sys.exit(main())
