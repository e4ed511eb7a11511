"""Run one scenario software-in-the-loop on a SocketCAN bus.

Starts the firmware (build/iwip-fw) and the plant simulator (build/iwip-sim)
as two processes on the bus, records the whole bus with python-can's
can.Logger, waits for the run to end, and stops every process it started,
also on failure, Ctrl-C or SIGTERM. Needs a real vcan (or can) interface:
where the kernel has none, run it through tools/vcan run (make sil does).
"""
from __future__ import annotations

import argparse
import collections
import os
import signal
import subprocess
import sys
import time

BUILD = os.environ.get("IWIP_BUILD", "build")


class BusRecorder:
    """Log every frame of a channel to a file with can.Logger, counting per id."""

    def __init__(self, channel: str, path: str | None):
        import can  # imported here: it takes seconds under emulation

        self.bus = can.Bus(interface="socketcan", channel=channel, receive_own_messages=False)
        _grow_rcvbuf(self.bus)
        self.counts: collections.Counter = collections.Counter()
        self.last_rx = time.monotonic()
        listeners = [self._count]
        self.logger = can.Logger(path) if path else None
        if self.logger is not None:
            listeners.append(self.logger)
        self.notifier = can.Notifier(self.bus, listeners, timeout=0.05)

    def _count(self, msg) -> None:
        self.last_rx = time.monotonic()
        if not msg.is_error_frame:
            self.counts[msg.arbitration_id] += 1

    def drain(self, quiet: float = 0.5, limit: float = 60.0) -> None:
        """Wait until the bus has been quiet for `quiet` s: the kernel queue is empty."""
        t0 = time.monotonic()
        while time.monotonic() - self.last_rx < quiet and time.monotonic() - t0 < limit:
            time.sleep(0.05)

    def stop(self) -> None:
        self.notifier.stop()
        if self.logger is not None:
            self.logger.stop()
        self.bus.shutdown()


def _grow_rcvbuf(bus) -> None:
    """A lockstep run bursts ~20k frames/s while python reads slower under
    emulation: let the kernel queue hold a whole run rather than drop frames."""
    import socket

    sock = getattr(bus, "socket", None)
    if sock is None:
        return
    for opt in (33, socket.SO_RCVBUF):  # 33 = SO_RCVBUFFORCE (root), else capped
        try:
            sock.setsockopt(socket.SOL_SOCKET, opt, 256 << 20)
            return
        except OSError:
            continue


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


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="iwip-sil", description=__doc__.splitlines()[0])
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
                   help="scenario override for the simulator (repeatable)")
    p.add_argument("--fifo", type=int, help="realtime: SCHED_FIFO priority for the firmware")
    a = p.parse_args(argv)

    for exe in ("iwip-fw", "iwip-sim"):
        if not os.access(os.path.join(BUILD, exe), os.X_OK):
            print(f"iwip-sil: {BUILD}/{exe} is not built (make all)", file=sys.stderr)
            return 2
    for path in (a.trace, a.log, a.json, a.fw_json):
        if path:
            os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)

    fw = sim = rec = None
    interrupted = []

    def on_signal(signum, _frame):
        interrupted.append(signum)
        raise KeyboardInterrupt

    signal.signal(signal.SIGTERM, on_signal)
    try:
        try:
            rec = BusRecorder(a.channel, a.log)
        except Exception as e:  # noqa: BLE001 - python-can raises several kinds
            print(f"iwip-sil: cannot open {a.channel}: {e}", file=sys.stderr)
            return 3
        fw_cmd = [os.path.join(BUILD, "iwip-fw"), a.scenario, "--iface", a.channel,
                  "--mode", a.mode, "--quiet"]
        if a.fw_json:
            fw_cmd += ["--json", a.fw_json]
        if a.fifo:
            fw_cmd += ["--fifo", str(a.fifo)]
        sim_cmd = [os.path.join(BUILD, "iwip-sim"), a.scenario, "--iface", a.channel,
                   "--mode", a.mode]
        for opt, val in (("--trace", a.trace), ("--json", a.json), ("--seed", a.seed),
                         ("--duration", a.duration)):
            if val:
                sim_cmd += [opt, val]
        for s in a.set:
            sim_cmd += ["--set", s]
        fw = subprocess.Popen(fw_cmd)
        sim = subprocess.Popen(sim_cmd)
        sim_rc = sim.wait()
        try:
            fw_rc = fw.wait(5.0)
        except subprocess.TimeoutExpired:
            print("iwip-sil: firmware did not exit 5 s after the simulator; stopping it",
                  file=sys.stderr)
            fw_rc = _stop(fw)
        rec.drain()  # let the logger catch up with the kernel queue
    except KeyboardInterrupt:
        print("iwip-sil: interrupted; stopping firmware and simulator", file=sys.stderr)
        _stop(sim)
        _stop(fw)
        if rec is not None:
            rec.stop()
        return 128 + (interrupted[0] if interrupted else signal.SIGINT)
    finally:
        _stop(sim)
        _stop(fw)
    rec.stop()
    total = sum(rec.counts.values())
    print(f"iwip-sil: bus log {a.log or '(none)'}: {total} frames; per id: " +
          ", ".join(f"0x{k:03X} {v}" for k, v in sorted(rec.counts.items())))
    if sim_rc != 0:
        print(f"iwip-sil: simulator exited {sim_rc}", file=sys.stderr)
        return sim_rc
    if fw_rc not in (0, None):
        print(f"iwip-sil: firmware exited {fw_rc}", file=sys.stderr)
        return fw_rc
    return 0


if __name__ == "__main__":
    sys.exit(main())
