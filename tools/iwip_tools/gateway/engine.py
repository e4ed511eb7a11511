"""The fault engine: the rules applied to each frame, without any bus."""
from __future__ import annotations

import collections
import dataclasses
import math
import random
from collections.abc import Sequence
from typing import Callable

import can

from .. import protocol
from .rules import Rule

# the error frame the gateway sends: CAN_ERR_PROT, data[2] = CAN_ERR_PROT_STUFF (linux/can/error.h)
ERR_FRAME_ID = 0x008
ERR_FRAME_DATA = bytes([0, 0, 0x04, 0, 0, 0, 0, 0])


@dataclasses.dataclass
class Event:
    """One injected fault (a fault-log record)."""

    now: float                  # the engine clock passed to process()
    t: float | None          # seconds since the time origin (None before it)
    direction: str
    can_id: int | None
    kind: str
    rule: int                   # 1-based rule number (0: the gateway itself, e.g. overflow)
    details: str
    before: bytes | None     # data as received (None: no frame)
    after: bytes | None      # data as sent (None: not sent)


def _copy(msg: can.Message, data: bytes | bytearray | None = None) -> can.Message:
    d = bytes(msg.data) if data is None else bytes(data)
    return can.Message(timestamp=msg.timestamp, arbitration_id=msg.arbitration_id,
                       is_extended_id=msg.is_extended_id, is_remote_frame=msg.is_remote_frame,
                       dlc=len(d) if not msg.is_remote_frame else msg.dlc, data=d,
                       is_fd=msg.is_fd, bitrate_switch=msg.bitrate_switch, channel=None,
                       check=False)


def error_frame() -> can.Message:
    return can.Message(arbitration_id=ERR_FRAME_ID, is_extended_id=False, is_error_frame=True,
                       dlc=8, data=ERR_FRAME_DATA, channel=None, check=False)


class _State:
    """The per-rule mutable state: its random stream and per-(dir, id) counters."""

    def __init__(self, rule: Rule, number: int):
        self.rule = rule
        self.number = number
        self.rng = random.Random(rule.seed)
        self.start_idx: dict[tuple, int] = {}     # burst: frame index at the window start
        self.last: dict[tuple, bytes] = {}        # stuck: last data before the window
        self.frozen: dict[tuple, bytes] = {}      # stuck: the repeated data
        self.n_match: dict[tuple, int] = collections.Counter()  # errorframe every=
        self.emitted = 0                          # errorframe count=


class FaultEngine:
    """The fault logic, without any bus: process(msg, direction, now) returns the
    frames to send for this one, as (release_time, message) in send order
    (release_time on the `now` clock; == now means at once). Error frames to
    inject come back as messages with is_error_frame set. Every fault injected
    is appended to `events` (or passed to `sink`). expire(now) releases frames
    that a reorder rule held when no next frame came (next_deadline() says
    when); flush() releases them all (at the stop).

    Not thread-safe: the gateway serialises calls with a lock."""

    def __init__(self, rules: Sequence[Rule], origin: str = "first",
                 sink: Callable[[Event], None] | None = None):
        if origin not in ("first", "sync"):
            raise ValueError(f"origin must be 'first' or 'sync', got {origin!r}")
        self.rules = list(rules)
        self.origin_mode = origin
        self.origin: float | None = None
        self.events: list[Event] = []
        self.sink = sink or self.events.append
        self._states = [_State(r, i + 1) for i, r in enumerate(self.rules)]
        self._by_key: dict[tuple, list[_State]] = {}
        self.index: dict[tuple, int] = collections.Counter()      # frames received per key
        self.injected: dict[tuple, int] = collections.Counter()   # (dir, id, kind) -> n
        self.reorder_expired = 0
        self.sync: int | None = None          # unwrapped SyncCounter
        self._sync_raw: int | None = None
        self._last_release: dict[tuple, float] = {}
        self._held: dict[tuple, tuple[float, list[tuple[float, can.Message]], Event]] = {}
        self.rx_total = 0
        self.sync_id = protocol.frame_id(protocol.SYNC)   # 0x080 in the DBC

    # -- helpers
    def _rules_for(self, key) -> list[_State]:
        lst = self._by_key.get(key)
        if lst is None:
            lst = [s for s in self._states if s.rule.matches(key[0], key[1])]
            self._by_key[key] = lst
        return lst

    def _event(self, now, t, key, kind, rule, details, before, after) -> None:
        self.injected[(key[0], key[1], kind)] += 1
        self.sink(Event(now, t, key[0], key[1], kind, rule, details,
                        None if before is None else bytes(before),
                        None if after is None else bytes(after)))

    def time_of(self, now: float) -> float | None:
        return None if self.origin is None else now - self.origin

    # -- the per-frame path
    def process(self, msg: can.Message, direction: str,
                now: float) -> list[tuple[float, can.Message]]:
        cid = msg.arbitration_id
        key = (direction, cid)
        idx = self.index[key]
        self.index[key] = idx + 1
        self.rx_total += 1
        if cid == self.sync_id and not msg.is_extended_id and len(msg.data) >= 2:
            raw = msg.data[0] | (msg.data[1] << 8)
            if self._sync_raw is None or self.sync is None:
                self.sync = raw
            else:
                self.sync += (raw - self._sync_raw) & 0xFFFF
            self._sync_raw = raw
            if self.origin is None and self.origin_mode == "sync":
                self.origin = now
        if self.origin is None and self.origin_mode == "first":
            self.origin = now
        states = self._rules_for(key)
        if not states and key not in self._held:
            last = self._last_release.get(key)
            if last is None or last <= now:
                return [(now, msg)]
            self._last_release[key] = last
            return [(last, msg)]
        t = self.time_of(now)
        items: list[list] = [[msg, 0.0]]        # [message, delay s]
        extra: list[list] = []                  # error frames
        free_order = False
        hold: _State | None = None
        orig = bytes(msg.data)
        for st in states:
            r = st.rule
            active = r.active(t, idx, self.sync)
            kind = r.kind
            if kind == "stuck":
                if not active:
                    st.last[key] = orig
                    continue
                frozen = st.frozen.get(key)
                if frozen is None:
                    frozen = st.frozen[key] = st.last.get(key, orig)
                for it in items:
                    if bytes(it[0].data) != frozen:
                        before = bytes(it[0].data)
                        it[0] = _copy(it[0], frozen)
                        self._event(now, t, key, kind, st.number, "repeats the data before "
                                    "the window", before, frozen)
                continue
            if not active:
                continue
            if kind == "burst":
                start = st.start_idx.setdefault(key, idx)
                k = idx - start
                every, blen, count = r.p("every"), r.p("len"), r.p("count")
                n_burst, pos = (divmod(k, every) if every else (0, k))
                hit = pos < blen and (count is None or n_burst < count)
                if hit and items:
                    for it in items:
                        self._event(now, t, key, kind, st.number,
                                    f"burst {n_burst + 1} frame {pos + 1}/{blen}",
                                    it[0].data, None)
                    items = []
                continue
            if kind == "silence":
                for it in items:
                    self._event(now, t, key, kind, st.number, "silenced", it[0].data, None)
                items = []
                continue
            rate = r.p("rate")
            if kind == "errorframe":
                every = r.p("every")
                if rate is not None:
                    hit = rate >= 1.0 or st.rng.random() < rate
                elif every is not None:
                    st.n_match[key] += 1
                    hit = (st.n_match[key] - 1) % every == 0
                else:
                    hit = True
                count = r.p("count")
                if hit and (count is None or st.emitted < count):
                    st.emitted += 1
                    ef = error_frame()
                    extra.append([ef, items[-1][1] if items else 0.0])
                    self._event(now, t, key, kind, st.number,
                                f"error frame 0x{ERR_FRAME_ID:03X} after this frame "
                                f"({st.emitted}{'/' + str(count) if count else ''})",
                                None, ef.data)
                continue
            hit = rate is None or rate >= 1.0 or st.rng.random() < rate
            if not hit:
                continue
            if kind == "drop":
                for it in items:
                    self._event(now, t, key, kind, st.number, f"random drop (rate {rate:g})",
                                it[0].data, None)
                items = []
            elif kind == "delay":
                dist = r.p("dist")
                if dist == "fixed":
                    ms = r.p("ms")
                elif dist == "uniform":
                    ms = st.rng.uniform(r.p("min"), r.p("max"))
                else:
                    ms = min(max(st.rng.gauss(r.p("mean"), r.p("sd")), r.p("min")), r.p("max"))
                if r.p("reorder"):
                    free_order = True
                for it in items:
                    it[1] += ms / 1000.0
                    self._event(now, t, key, kind, st.number,
                                f"delay_ms={ms:.3f} total_ms={it[1] * 1000:.3f}",
                                it[0].data, it[0].data)
            elif kind == "duplicate":
                copies, gap = r.p("copies"), r.p("gap_ms") / 1000.0
                new = []
                for it in items:
                    new.append(it)
                    for c in range(copies):
                        new.append([_copy(it[0]), it[1] + gap * (c + 1)])
                    self._event(now, t, key, kind, st.number,
                                f"copies={copies} gap_ms={gap * 1000:g}", it[0].data, it[0].data)
                items = new
            elif kind == "corrupt":
                nbits = len(items[0][0].data) * 8 if items else len(orig) * 8
                k = r.p("bits")
                if nbits == 0:
                    continue
                bits = sorted(st.rng.sample(range(nbits), min(k, nbits)))
                for it in items:
                    data = bytearray(it[0].data)
                    if len(data) * 8 < nbits:
                        continue
                    for b in bits:
                        data[b >> 3] ^= 1 << (b & 7)
                    before = bytes(it[0].data)
                    it[0] = _copy(it[0], data)
                    self._event(now, t, key, kind, st.number,
                                "bits=" + " ".join(str(b) for b in bits), before, data)
            elif kind == "reorder":
                if items and key not in self._held and hold is None:
                    hold = st
        # release times: order per (dir, id) kept unless a rule allows reordering
        out: list[tuple[float, can.Message]] = []
        last = self._last_release.get(key, -math.inf)
        for m, d in items:
            rel = now + d
            if not free_order and rel < last:
                rel = last
            last = max(last, rel)
            out.append((rel, m))
        if hold is not None and out:
            held_ms = hold.rule.p("hold_ms")
            ev = Event(now, t, direction, cid, "reorder", hold.number,
                       "held until the next frame of this id", orig, bytes(out[0][1].data))
            self._held[key] = (now + held_ms / 1000.0, out, ev)
            self.injected[(direction, cid, "reorder")] += 1
            self.sink(ev)
            out = []
        elif key in self._held and out:  # this frame goes first, then the held one(s)
            _, held, _ = self._held.pop(key)
            for rel, m in held:
                rel = max(rel, last)
                last = rel
                out.append((rel, m))
        if last > -math.inf:
            self._last_release[key] = last
        for m, d in extra:
            out.append((now + d, m))
        return out

    def next_deadline(self) -> float | None:
        """When the oldest frame held by a reorder rule must go out (None: none held)."""
        return min((h[0] for h in self._held.values()), default=None)

    def expire(self, now: float) -> list[tuple[float, str, can.Message]]:
        """Frames held by reorder rules whose hold time is over: (release, dir, msg)."""
        out = []
        for key in [k for k, h in self._held.items() if h[0] <= now]:
            _, held, ev = self._held.pop(key)
            ev.details += "; no next frame within hold_ms: released alone"
            self.reorder_expired += 1
            last = self._last_release.get(key, -math.inf)
            for rel, m in held:
                rel = max(rel, last, now)
                last = rel
                out.append((rel, key[0], m))
            self._last_release[key] = last
        return out

    def flush(self, now: float) -> list[tuple[float, str, can.Message]]:
        """Release every held frame (at the stop)."""
        for key in self._held:
            self._held[key] = (now, *self._held[key][1:])
        return self.expire(now)
