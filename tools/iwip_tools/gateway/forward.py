"""The gateway proper: two python-can buses, forwarding through the engine."""
from __future__ import annotations

import collections
import heapq
import itertools
import threading
import time

import can

from .engine import Event, FaultEngine
from .faultlog import FaultLog, _id_text
from .rules import DIRS, KINDS

FLUSH_S = 0.5
POLL_S = 0.1


class _BusError(Exception):
    pass


class Gateway:
    """Two buses, one receive thread per direction, a scheduler thread for the
    delayed frames (a heap of (release, seq, ...), capped at max_queue: beyond
    it a frame is dropped and counted as overflow). Frames due now go out from
    the receive thread unless an earlier frame of the same id is still queued."""

    def __init__(self, fw_bus, plant_bus, engine: FaultEngine, *,
                 fault_log: FaultLog | None = None,
                 max_queue: int = 10000, max_frames: int | None = None,
                 forward_error_frames: bool = False, clock=time.monotonic):
        self.buses = {"fw": fw_bus, "plant": plant_bus}
        self.out_bus = {"f2p": plant_bus, "p2f": fw_bus}
        self.in_bus = {"f2p": fw_bus, "p2f": plant_bus}
        self.send_lock = {"f2p": threading.Lock(), "p2f": threading.Lock()}
        self.engine = engine
        self.fault_log = fault_log
        self.max_queue = max_queue
        self.max_frames = max_frames
        self.forward_error_frames = forward_error_frames
        self.clock = clock
        self.elock = threading.Lock()           # the engine
        self.cv = threading.Condition()         # the heap
        self.heap: list = []
        self.seq = itertools.count()
        self.pending: dict[tuple, int] = collections.Counter()
        self.sent: dict[tuple, int] = collections.Counter()      # (dir, id) -> forwarded
        self.err_sent: dict[str, int] = collections.Counter()    # dir -> error frames sent
        self.err_rx: dict[str, int] = collections.Counter()
        self.overflow = 0
        self.unsent_at_stop = 0
        self.send_errors = 0
        self.stop = threading.Event()
        self.abort = threading.Event()
        self.error: str | None = None
        self._sched_stop = False
        self._threads: list[threading.Thread] = []
        self.latency_hook = None  # bench: called with (dir, msg) after each send

    # -- sending
    def _send(self, direction: str, msg: can.Message) -> None:
        bus = self.out_bus[direction]
        with self.send_lock[direction]:  # two senders per bus: receive thread, scheduler
            try:
                bus.send(msg, timeout=0.5)
            except (can.CanError, OSError, ValueError) as e:
                self.send_errors += 1
                if msg.is_error_frame:
                    return  # some interfaces refuse error frames: counted, not fatal
                self._fail(f"send to {self._side(direction, out=True)}: {e}")
                return
            if msg.is_error_frame:
                self.err_sent[direction] += 1
            else:
                self.sent[(direction, msg.arbitration_id)] += 1
        if self.latency_hook is not None:
            self.latency_hook(direction, msg)

    def _side(self, direction, out=False) -> str:
        bus = (self.out_bus if out else self.in_bus)[direction]
        return str(getattr(bus, "channel_info", bus))

    def _fail(self, text: str) -> None:
        if self.error is None:
            self.error = " ".join(text.split())
        self.stop.set()
        self.abort.set()

    def _dispatch(self, direction: str, out, now: float) -> None:
        for rel, m in out:
            key = (direction, "err" if m.is_error_frame else m.arbitration_id)
            if rel <= now:
                with self.cv:
                    direct = self.pending[key] == 0
                if direct:
                    self._send(direction, m)
                    continue
            self._push(rel, direction, key, m, now)

    def _push(self, rel, direction, key, m, now) -> None:
        with self.cv:
            if len(self.heap) >= self.max_queue:
                self.overflow += 1
                ev = Event(now, self.engine.time_of(now), direction, m.arbitration_id,
                           "overflow", 0, f"delay queue full ({self.max_queue} frames): dropped",
                           bytes(m.data), None)
                with self.elock:
                    self.engine.injected[(direction, m.arbitration_id, "overflow")] += 1
                if self.fault_log is not None:
                    self.fault_log.write([ev])
                return
            heapq.heappush(self.heap, (rel, next(self.seq), direction, key, m))
            self.pending[key] += 1
            self.cv.notify()

    # -- threads
    def _rx_loop(self, direction: str) -> None:
        bus = self.in_bus[direction]
        engine = self.engine
        try:
            while not self.stop.is_set():
                try:
                    msg = bus.recv(POLL_S)
                except (can.CanError, OSError, ValueError) as e:
                    raise _BusError(f"receive from {self._side(direction)}: {e}") from None
                if msg is None:
                    continue
                now = self.clock()
                msg.channel = None  # else socketcan sends it back to the channel it came from
                if msg.is_error_frame:
                    self.err_rx[direction] += 1
                    if self.forward_error_frames:
                        self._send(direction, msg)
                    continue
                with self.elock:
                    if self.max_frames is not None and engine.rx_total >= self.max_frames:
                        self.stop.set()
                        break
                    events_before = len(engine.events)
                    out = engine.process(msg, direction, now)
                    evs = engine.events[events_before:]
                    if evs:
                        del engine.events[events_before:]
                    if self.max_frames is not None and engine.rx_total >= self.max_frames:
                        self.stop.set()
                if evs and self.fault_log is not None:
                    self.fault_log.write(evs)
                self._dispatch(direction, out, now)
                if self.engine._held:
                    with self.cv:
                        self.cv.notify()
        except _BusError as e:
            self._fail(str(e))
        except Exception as e:  # noqa: BLE001 - a bug must still stop the gateway cleanly
            self._fail(f"{direction} thread: {type(e).__name__}: {e}")

    def _sched_loop(self) -> None:
        try:
            while True:
                due = []
                with self.cv:
                    while True:
                        now = self.clock()
                        with self.elock:
                            hold_dl = self.engine.next_deadline()
                        if hold_dl is not None and hold_dl <= now:
                            break
                        if self.heap and self.heap[0][0] <= now:
                            break
                        if self._sched_stop and (not self.heap or self.abort.is_set()):
                            return
                        deadlines = [d for d in (hold_dl, self.heap[0][0] if self.heap else None)
                                     if d is not None]
                        timeout = max(0.0, min(deadlines) - now) if deadlines else None
                        if self._sched_stop or self.stop.is_set():
                            timeout = min(timeout, POLL_S) if timeout is not None else POLL_S
                        self.cv.wait(timeout)
                    while self.heap and self.heap[0][0] <= now:
                        due.append(heapq.heappop(self.heap))
                if hold_dl is not None and hold_dl <= now:
                    with self.elock:
                        exp = self.engine.expire(now)
                    for rel, d, m in exp:
                        key = (d, "err" if m.is_error_frame else m.arbitration_id)
                        self._push(rel, d, key, m, now)
                for _rel, _, direction, key, m in due:
                    if self.abort.is_set():
                        with self.cv:
                            self.pending[key] -= 1
                        self.unsent_at_stop += 1
                        continue
                    self._send(direction, m)
                    with self.cv:
                        self.pending[key] -= 1
        except Exception as e:  # noqa: BLE001
            self._fail(f"scheduler: {type(e).__name__}: {e}")

    def start(self) -> None:
        for d in DIRS:
            th = threading.Thread(target=self._rx_loop, args=(d,), name=f"gw-{d}", daemon=True)
            self._threads.append(th)
        self._sched = threading.Thread(target=self._sched_loop, name="gw-sched", daemon=True)
        for th in self._threads:
            th.start()
        self._sched.start()

    def finish(self, drain: float = 1.0) -> None:
        """After stop: join the receive threads, release held frames, send the
        delayed frames due within `drain` s, drop (and count) the rest."""
        self.stop.set()
        for th in self._threads:
            th.join()
        now = self.clock()
        with self.elock:
            rest = self.engine.flush(now)
        for rel, d, m in rest:
            key = (d, "err" if m.is_error_frame else m.arbitration_id)
            self._push(rel, d, key, m, now)
        limit = now + drain
        with self.cv:
            keep = [e for e in self.heap if e[0] <= limit]
            dropped = len(self.heap) - len(keep)
            for e in self.heap:
                if e[0] > limit:
                    self.pending[e[3]] -= 1
            self.heap = keep
            heapq.heapify(self.heap)
            self.unsent_at_stop += dropped
            self._sched_stop = True
            self.cv.notify()
        while self._sched.is_alive():
            self._sched.join(0.1)
            if self.abort.is_set():
                with self.cv:
                    self.cv.notify()
        with self.cv:
            self.unsent_at_stop += len(self.heap)
            self.heap = []
        if self.fault_log is not None:
            with self.elock:
                evs = list(self.engine.events)
                self.engine.events.clear()
            self.fault_log.write(evs)

    def run(self, duration: float | None = None, on_tick=None) -> str:
        """Start, wait for stop / duration / max_frames / a failure, finish
        except the drain. Returns the reason."""
        self.start()
        t0 = self.clock()
        reason = "stopped"
        while not self.stop.is_set():
            left = None if duration is None else t0 + duration - self.clock()
            if left is not None and left <= 0:
                reason = "duration"
                break
            self.stop.wait(FLUSH_S if left is None else min(FLUSH_S, left))
            if on_tick is not None:
                on_tick()
        if self.error:
            reason = f"bus error: {self.error}"
        elif self.max_frames is not None and self.engine.rx_total >= self.max_frames:
            reason = "max-frames"
        self.stop.set()
        return reason

    # -- statistics
    def counts(self) -> dict:
        """{'f2p': {'0x120': {'rx': n, 'forwarded': n, 'faults': {kind: n}}}, ...}"""
        out: dict = {d: {} for d in DIRS}
        with self.elock:
            rx = dict(self.engine.index)
            inj = dict(self.engine.injected)
        keys = set(rx) | set(self.sent) | {(d, i) for d, i, _ in inj}
        for d, cid in sorted(keys, key=lambda k: (k[0], k[1] > 0x7FF, k[1])):
            e = out[d].setdefault(_id_text(cid), {"rx": 0, "forwarded": 0, "faults": {}})
            e["rx"] = rx.get((d, cid), 0)
            e["forwarded"] = self.sent.get((d, cid), 0)
        for (d, cid, kind), n in sorted(inj.items(), key=lambda kv: (kv[0][0], kv[0][1], kv[0][2])):
            out[d][_id_text(cid)]["faults"][kind] = n
        return out


def format_table(counts: dict, dbc=None) -> list[str]:
    names = {m.frame_id: m.name for m in dbc.messages} if dbc is not None else {}
    kinds = sorted({k for d in counts.values() for e in d.values() for k in e["faults"]},
                   key=lambda k: (KINDS + ("overflow",)).index(k) if k in KINDS + ("overflow",)
                   else 99)
    w = max([len(n) for n in names.values()] + [7])
    head = f"{'dir':<4} {'id':<10} {'message':<{w}} {'rx':>8} {'fwd':>8}" + "".join(
        f" {k:>{max(len(k), 6)}}" for k in kinds)
    lines = [head]
    for d in DIRS:
        for idt, e in counts[d].items():
            cid = int(idt, 16)
            lines.append(f"{d:<4} {idt:<10} {names.get(cid, '-'):<{w}} {e['rx']:>8} "
                         f"{e['forwarded']:>8}" + "".join(
                             f" {e['faults'].get(k, 0):>{max(len(k), 6)}}" for k in kinds))
    return lines
