"""iwip-gateway's command line: arguments, the run, the latency benchmark."""
from __future__ import annotations

import argparse
import json
import math
import os
import signal
import sys
import threading
import time
from collections.abc import Sequence

import can

from ..common import Parser, ToolError, load_dbc, open_bus, run_main
from .engine import FaultEngine
from .faultlog import FaultLog
from .forward import Gateway, format_table
from .rules import Rule, RuleError, _dbc_names, load_rules, parse_rule

PROG = "iwip-gateway"
DEFAULT_CHANNELS = {"fw": "vcan0", "plant": "vcan1"}
EXIT_BUS = 3
EXIT_WRITE = 1


# the package docstring is the tool's manual (already set: the package imports this module)
HELP: str = sys.modules[__package__ or "iwip_tools.gateway"].__doc__ or ""
EPILOG = "\n\n".join(HELP.split("\n\n")[1:]) + """

examples:
  iwip-gateway --fw-channel vcan0 --plant-channel vcan1 \\
      --fault 'id=0x110,dir=p2f,kind=drop,rate=0.05,seed=1' \\
      --fault 'id=0x120,kind=delay,ms=4' --log faults.csv --json counts.json
  iwip-gateway --faults my.rules --origin sync --duration 30
  iwip-gateway --fault 'id=SIM_Encoder,kind=silence,at=2.0' --max-frames 100000
  iwip-gateway --bench 5000    # added latency on in-process virtual buses, then exit

exit status: 0 done (also after Ctrl-C / SIGTERM, --duration, --max-frames),
  1 the fault log could not be written, 2 bad arguments or rule (one line on
  stderr), 3 bus I/O error (a bus that cannot be opened or fails: one line
  naming the channel).
"""


def _parser() -> argparse.ArgumentParser:
    p = Parser(prog=PROG, description=HELP.split("\n\n")[0].split(": ", 1)[1],
               formatter_class=argparse.RawDescriptionHelpFormatter, epilog=EPILOG,
               allow_abbrev=False)
    g = p.add_argument_group("faults")
    g.add_argument("--fault", action="append", default=[], metavar="RULE",
                   help="a fault rule KEY=VALUE,... (repeatable; syntax below)")
    g.add_argument("--faults", action="append", default=[], metavar="FILE",
                   help="a file of rules, one per line, '#' comments (repeatable)")
    g.add_argument("--origin", choices=("first", "sync"), default="first",
                   help="time origin of at=/until=: the first frame (default) or the first SYNC")
    g.add_argument("--log", default="iwip-gateway-faults.csv", metavar="FILE",
                   help="fault log, CSV or .jsonl (default iwip-gateway-faults.csv)")
    g.add_argument("--no-log", action="store_true", help="no fault log file")
    g.add_argument("--json", metavar="FILE", help="also write the counts at exit as JSON")
    r = p.add_argument_group("run")
    r.add_argument("--duration", type=float, metavar="S", help="stop after S seconds")
    r.add_argument("--max-frames", type=int, metavar="N",
                   help="stop after N frames received (both directions)")
    r.add_argument("--max-queue", type=int, default=10000, metavar="N",
                   help="at most N delayed frames queued; more are dropped (overflow; "
                        "default 10000)")
    r.add_argument("--drain", type=float, default=1.0, metavar="S",
                   help="at the stop, still send the delayed frames due within S s (default 1)")
    r.add_argument("--forward-error-frames", action="store_true",
                   help="forward error frames received (default: count them only)")
    r.add_argument("--check", action="store_true",
                   help="parse the rules, print them with their seeds and exit")
    r.add_argument("--bench", type=int, metavar="N",
                   help="measure the added latency of N undelayed frames on in-process "
                        "virtual buses (with the --fault rules) and exit")
    r.add_argument("-q", "--quiet", action="store_true", help="only the one-line summary")
    b = p.add_argument_group("buses (python-can; default socketcan, vcan0 and vcan1)")
    b.add_argument("-i", "--interface", dest="both_interface", metavar="INTERFACE",
                   choices=sorted(can.VALID_INTERFACES),
                   help="interface of both sides unless --fw-interface/--plant-interface")
    add_bus_arguments_prefixed(p, "fw", "firmware side (default channel vcan0)")
    add_bus_arguments_prefixed(p, "plant", "plant side (default channel vcan1)")
    return p


def add_bus_arguments_prefixed(p, prefix: str, title: str) -> None:
    import can.cli

    can.cli.add_bus_arguments(p, prefix=prefix, group_title=f"bus arguments, {title}")
    for act in p._actions:  # python-can lists every interface in the usage line
        if act.dest == f"{prefix}_interface":
            act.metavar = "INTERFACE"
            act.help = "python-can interface (default: -i, python-can's config, socketcan)"
        elif act.dest == f"{prefix}_channel":
            act.help = f"channel (default {DEFAULT_CHANNELS[prefix]})"


def _open_side(a: argparse.Namespace, prefix: str) -> can.BusABC:
    sub = argparse.Namespace(**{k[len(prefix) + 1:]: v for k, v in vars(a).items()
                                if k.startswith(prefix + "_")})
    if not hasattr(sub, "interface") and a.both_interface:
        sub.interface = a.both_interface
    if not hasattr(sub, "channel"):
        sub.channel = DEFAULT_CHANNELS[prefix]
    return open_bus(sub)


def _side_label(a, prefix) -> str:
    iface = getattr(a, f"{prefix}_interface", None) or a.both_interface or "default"
    return f"{iface}:{getattr(a, f'{prefix}_channel', DEFAULT_CHANNELS[prefix])}"


def collect_rules(a, names: dict[str, int] | None = None) -> list[Rule]:
    names = _dbc_names() if names is None else names
    rules = []
    try:
        for f in a.faults:
            rules += load_rules(f, names)
        for text in a.fault:
            rules.append(parse_rule(text, names))
    except RuleError as e:
        raise ToolError(str(e)) from None
    return rules


def rule_lines(rules: Sequence[Rule]) -> list[str]:
    out = []
    for i, r in enumerate(rules, 1):
        seeded = "" if "seed=" in r.text else f" (seed={r.seed})"
        out.append(f"rule {i}: {r.text}{seeded}")
    return out


def run(argv=None, *, stop: threading.Event | None = None,
        ready: threading.Event | None = None, out=None, gateway_hook=None) -> int:
    """The tool without run_main (raises ToolError). `stop` ends it like SIGTERM;
    `ready` is set once the buses and the log are open; gateway_hook(gw) is
    called with the Gateway before it starts (tests)."""
    a = _parser().parse_args(argv)
    out = out or sys.stdout
    if a.duration is not None and not a.duration > 0:
        raise ToolError(f"--duration must be > 0, got {a.duration:g}")
    if not a.drain >= 0:
        raise ToolError(f"--drain must be >= 0, got {a.drain:g}")
    if a.max_frames is not None and a.max_frames < 1:
        raise ToolError(f"--max-frames must be >= 1, got {a.max_frames}")
    if a.max_queue < 1:
        raise ToolError(f"--max-queue must be >= 1, got {a.max_queue}")
    # the DBC is needed (message names in rules, SYNC's id): one that cannot be loaded is exit 2
    names_dbc = load_dbc()
    rules = collect_rules(a, {m.name.lower(): m.frame_id for m in names_dbc.messages})
    if a.check:
        for line in rule_lines(rules) or ["no rules: plain forwarding"]:
            print(line, file=out)
        return 0
    if a.bench is not None:
        if a.bench < 10:
            raise ToolError(f"--bench needs N >= 10, got {a.bench}")
        for line in bench_latency(a.bench, rules):
            print(line, file=out)
        return 0
    fw_l, pl_l = _side_label(a, "fw"), _side_label(a, "plant")
    if fw_l == pl_l:
        raise ToolError(f"the firmware and plant sides are the same bus ({fw_l}): the gateway "
                        f"would forward its own frames; give --plant-channel")
    if not a.no_log and not os.path.isdir(os.path.dirname(os.path.abspath(a.log))):
        raise ToolError(f"{a.log}: directory {os.path.dirname(os.path.abspath(a.log))} "
                        f"does not exist")

    stop = stop or threading.Event()
    holder: dict[str, Gateway] = {}
    old = {}
    if threading.current_thread() is threading.main_thread():
        def on_signal(signum, _frame):
            gw = holder.get("gw")
            if stop.is_set() and gw is not None:
                gw.abort.set()  # a second one: do not wait for the delayed frames
            stop.set()
            if gw is not None:
                gw.stop.set()

        for s in (signal.SIGINT, signal.SIGTERM):
            old[s] = signal.signal(s, on_signal)
    buses = []
    flog = None
    try:
        try:
            for side in ("fw", "plant"):
                buses.append(_open_side(a, side))
        except ToolError as e:
            print(f"{PROG}: {e}", file=sys.stderr)
            return EXIT_BUS
        if not a.no_log:
            flog = FaultLog(a.log, wall_offset=time.time() - time.monotonic())
        engine = FaultEngine(rules, origin=a.origin)
        gw = Gateway(buses[0], buses[1], engine, fault_log=flog, max_queue=a.max_queue,
                     max_frames=a.max_frames, forward_error_frames=a.forward_error_frames)
        holder["gw"] = gw
        if gateway_hook is not None:
            gateway_hook(gw)
        if not a.quiet:
            print(f"{PROG}: forwarding {buses[0].channel_info} <-> {buses[1].channel_info}, "
                  f"{len(rules)} rule{'s' if len(rules) != 1 else ''}"
                  f"{'; fault log ' + a.log if flog else ''}; Ctrl-C to stop",
                  file=sys.stderr, flush=True)
            for line in rule_lines(rules):
                print(f"{PROG}: {line}", file=sys.stderr)
        if stop.is_set():
            gw.stop.set()
        def relay_stop() -> None:
            stop.wait()
            gw.stop.set()

        relay = threading.Thread(target=relay_stop, daemon=True)
        relay.start()
        t0 = time.monotonic()
        if ready is not None:
            ready.set()
        write_error = []

        def tick():
            if flog is not None:
                try:
                    flog.flush()
                except OSError as e:
                    write_error.append(e.strerror or str(e))
                    gw._fail(f"fault log: {e.strerror or e}")

        reason = gw.run(duration=a.duration, on_tick=tick)
        gw.finish(drain=a.drain)
        elapsed = time.monotonic() - t0
        stop.set()
        if gw.error and not reason.startswith("bus error") and not write_error:
            reason = f"bus error: {gw.error}"
    finally:
        for b in buses:
            try:
                b.shutdown()
            except Exception:  # noqa: BLE001
                pass
        close_err = None
        if flog is not None:
            try:
                flog.close()
            except OSError as e:
                close_err = e.strerror or str(e)
        for s, h in old.items():
            signal.signal(s, h)
    counts = gw.counts()
    n_rx = sum(e["rx"] for d in counts.values() for e in d.values())
    n_fwd = sum(e["forwarded"] for d in counts.values() for e in d.values())
    n_inj = sum(n for d in counts.values() for e in d.values() for n in e["faults"].values())
    extra = []
    if gw.overflow:
        extra.append(f"{gw.overflow} overflow drops")
    if gw.unsent_at_stop:
        extra.append(f"{gw.unsent_at_stop} delayed frames unsent at the stop")
    if sum(gw.err_rx.values()):
        extra.append(f"{sum(gw.err_rx.values())} error frames received")
    print(f"{PROG}: {n_rx} frames received, {n_fwd} forwarded, {n_inj} faults injected in "
          f"{elapsed:.2f} s ({reason})"
          + (f"; {flog.records} records in {a.log}" if flog else "")
          + (f"; {', '.join(extra)}" if extra else ""), file=out)
    if not a.quiet:
        for line in format_table(counts, names_dbc):
            print(line, file=out)
    out.flush()
    if a.json:
        doc = {"reason": reason, "elapsed_s": round(elapsed, 6), "received": n_rx,
               "forwarded": n_fwd, "injected": n_inj, "overflow": gw.overflow,
               "unsent_at_stop": gw.unsent_at_stop, "reorder_expired": engine.reorder_expired,
               "error_frames_sent": dict(gw.err_sent), "error_frames_received": dict(gw.err_rx),
               "fault_log": a.log if flog else None,
               "fault_log_records": flog.records if flog else 0,
               "rules": [{"rule": r.text, "seed": r.seed} for r in rules],
               "counts": counts}
        try:
            with open(a.json, "w", encoding="utf-8") as f:
                json.dump(doc, f, indent=1)
                f.write("\n")
        except OSError as e:
            print(f"{PROG}: {a.json}: cannot write: {e.strerror or e}", file=sys.stderr)
            return EXIT_WRITE
    if reason.startswith("bus error"):
        print(f"{PROG}: {reason}", file=sys.stderr)
        return EXIT_BUS
    if write_error or close_err:
        print(f"{PROG}: {a.log}: write error: {(write_error or [close_err])[0]}", file=sys.stderr)
        return EXIT_WRITE
    return 0


# --------------------------------------------------------------------------- benchmark

def _quantile(xs: Sequence[float], q: float) -> float:
    s = sorted(xs)
    return s[min(len(s) - 1, max(0, int(math.ceil(q * len(s))) - 1))]


def bench_latency(n: int, rules: Sequence[Rule] = (), period: float = 0.0005) -> list[str]:
    """Send n frames (id 0x110, one every `period` s) through a gateway on
    in-process virtual buses, and the same n frames over a direct virtual bus;
    return report lines with median and p99 one-way latency of both and the
    difference (the gateway's added latency). perf_counter clock."""
    tag = f"gwbench-{os.getpid()}-{time.monotonic_ns()}"

    def one_way(through_gateway: bool):
        ch_in, ch_out = f"{tag}-a{int(through_gateway)}", f"{tag}-b{int(through_gateway)}"
        tx = can.Bus(interface="virtual", channel=ch_in)
        rx = can.Bus(interface="virtual", channel=ch_out if through_gateway else ch_in)
        gw = None
        if through_gateway:
            gfw = can.Bus(interface="virtual", channel=ch_in)
            gpl = can.Bus(interface="virtual", channel=ch_out)
            gw = Gateway(gfw, gpl, FaultEngine(rules), clock=time.perf_counter)
            gw.start()
        t_sent = [0.0] * n
        t_recv: list[float | None] = [None] * n

        def receiver():
            got = 0
            deadline = None
            while got < n:
                m = rx.recv(0.2)
                now = time.perf_counter()
                if m is None:
                    if deadline is not None and now > deadline:
                        return
                    continue
                i = int.from_bytes(m.data[:4], "little")
                if 0 <= i < n and t_recv[i] is None:
                    t_recv[i] = now
                    got += 1
                deadline = now + 1.0

        th = threading.Thread(target=receiver, daemon=True)
        th.start()
        time.sleep(0.05)
        t_next = time.perf_counter()
        for i in range(n):
            msg = can.Message(arbitration_id=0x110, is_extended_id=False,
                              data=i.to_bytes(4, "little") + bytes(4))
            t_next += period
            while True:
                d = t_next - time.perf_counter()
                if d <= 0:
                    break
                time.sleep(d)
            t_sent[i] = time.perf_counter()
            tx.send(msg)
        th.join(timeout=10)
        if gw is not None:
            gw.stop.set()
            gw.finish(drain=0.0)
            gfw.shutdown()
            gpl.shutdown()
        tx.shutdown()
        rx.shutdown()
        lat = [(r - s) * 1e6 for s, r in zip(t_sent, t_recv) if r is not None]  # noqa: B023
        return lat

    direct = one_way(False)
    via = one_way(True)
    if not via or not direct:
        return ["bench: no frame came through"]
    via_label = f"via the gateway ({len(rules)} rule{'s' if len(rules) != 1 else ''})"
    rows = [("direct (sender -> receiver)", direct), (via_label, via)]
    lines = [f"{PROG} --bench: {n} frames 0x110, one per {period * 1e3:g} ms, python-can "
             f"virtual buses in one process (python {sys.version.split()[0]}, python-can "
             f"{can.__version__}); one-way latency [us]"]
    for label, xs in rows:
        lines.append(f"  {label:<30} median {_quantile(xs, .5):8.1f}  p99 {_quantile(xs, .99):8.1f}"
                     f"  max {max(xs):8.1f}  ({len(xs)} frames)")
    d50 = _quantile(via, .5) - _quantile(direct, .5)
    d99 = _quantile(via, .99) - _quantile(direct, .99)
    lines.append(f"  {'added by the gateway':<30} median {d50:8.1f}  p99 {d99:8.1f}  (differences)")
    return lines


def main(argv=None) -> int:
    return run_main(PROG, run, argv)


if __name__ == "__main__":
    sys.exit(main())
