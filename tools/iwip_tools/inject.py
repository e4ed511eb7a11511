"""iwip-inject: inject a disturbance torque C1(t) and encoder faults into the simulator over CAN.

C1(t) is the sum of one or more profile terms (constant, step, ramp, sine,
chirp, pulse, csv). Each set-point goes out as a TOOL_Disturbance frame
(0x200). The simulator adds it on top of the scenario's own C1. A
sensor-fault term sends TOOL_SimControl (0x201) to switch an encoder fault on
and back off.

Every profile is a plain module-level class (Constant, Step, Ramp, Sine, Chirp,
Pulse, Table, Sum, SensorFault) with no bus behind it, so tests and other
tools can import and sample it. run_sync() and run_free() are the two send
loops: they take an open python-can bus and a threading.Event that stops
them.
"""
from __future__ import annotations

import argparse
import bisect
import logging
import math
import random
import signal
import sys
import threading
import time
from dataclasses import dataclass, field
from typing import Callable, List, Optional, Sequence

import can

from .common import (TE, BusError, ToolError, add_bus_arguments, announce_ready, bus_error,
                     load_dbc, open_bus, run_main)
from .gateway import e2e_protect  # the one Python E2E (CRC-8 SAE J1850, e2e.c's)

PROG = "iwip-inject"
LOG = logging.getLogger("iwip_tools.inject")

SYNC_ID = 0x080
DIST_NAME = "TOOL_Disturbance"
CTL_NAME = "TOOL_SimControl"
APPLY_NOW = 0xFFFF            # DistApplyAt: as soon as received
MODE_SET, MODE_OFF = 0, 1     # DistMode
C1_SCALE = 1e-8               # DistC1 resolution [N.m]
C1_MAX = 21.47483647          # DistC1 range [N.m] (int32 * 1e-8)
FAULT_CODES = {"none": 0, "offset": 1, "stuck": 2, "dropout": 3}  # SensorFault
EPS = 1e-9                    # [s] tolerance on window edges (t = k * TE is inexact)
EXIT_NO_SYNC = 4              # --wait expired without a SYNC (like iwip-sim's peer timeouts)
WAIT_DEFAULT = 30.0           # [s] --wait: iwip-sim waits 10 s for the firmware, then SYNC 0
STARTUP_REPEAT = 0.2          # [s] the start-up frame again, until the first SYNC


def c1_out_of_range(c1: float, t: Optional[float] = None) -> Optional[str]:
    """The message for a C1 that DistC1 cannot carry, else None."""
    if math.isfinite(c1) and abs(c1) <= C1_MAX:
        return None
    where = f" at t = {t:.3f} s" if t is not None else ""
    return f"C1 = {c1:g} N.m{where} is outside DistC1's range +-{C1_MAX} N.m"


class ProfileError(ValueError):
    """A profile's parameters or its CSV file are unusable (one-line message)."""


def _finite(name: str, v) -> float:
    try:
        x = float(v)
    except (TypeError, ValueError):
        raise ProfileError(f"{name} must be a number, got {v!r}") from None
    if not math.isfinite(x):
        raise ProfileError(f"{name} must be finite, got {v!r}")
    return x


# --------------------------------------------------------------------------- profiles

class Term:
    """One term of C1(t) [N.m]: shape(tau) with tau = t - start, active on
    [start, start + duration) and 0 outside (duration None = no end)."""

    kind = "term"

    def __init__(self, start: float = 0.0, duration: Optional[float] = None):
        self.start = _finite("start", start)
        if self.start < 0:
            raise ProfileError(f"start must be >= 0 s, got {start!r}")
        self.duration = None if duration is None else _finite("duration", duration)
        if self.duration is not None and self.duration <= 0:
            raise ProfileError(f"duration must be > 0 s, got {duration!r}")

    @property
    def end(self) -> float:
        """End of the window [s] (math.inf when the term never ends)."""
        return math.inf if self.duration is None else self.start + self.duration

    def active(self, t: float) -> bool:
        return self.start - EPS <= t < self.end - EPS

    def shape(self, tau: float) -> float:
        raise NotImplementedError

    def peak(self) -> float:
        """An upper bound of |C1| over the window (math.inf: unbounded)."""
        raise NotImplementedError

    def __call__(self, t: float) -> float:
        return self.shape(t - self.start) if self.active(t) else 0.0

    def __repr__(self) -> str:
        keys = ", ".join(f"{k}={v!r}" for k, v in vars(self).items() if not k.startswith("_"))
        return f"{type(self).__name__}({keys})"


class Constant(Term):
    """C1 = offset."""

    kind = "constant"

    def __init__(self, offset: float, start: float = 0.0, duration: Optional[float] = None):
        super().__init__(start, duration)
        self.offset = _finite("offset", offset)

    def shape(self, tau: float) -> float:
        return self.offset

    def peak(self) -> float:
        return abs(self.offset)


class Step(Term):
    """C1 = offset, then offset + amplitude from tau = at on."""

    kind = "step"

    def __init__(self, amplitude: float, offset: float = 0.0, at: float = 0.0,
                 start: float = 0.0, duration: Optional[float] = None):
        super().__init__(start, duration)
        self.amplitude = _finite("amplitude", amplitude)
        self.offset = _finite("offset", offset)
        self.at = _finite("at", at)
        if self.at < 0:
            raise ProfileError(f"at must be >= 0 s, got {at!r}")

    def shape(self, tau: float) -> float:
        return self.offset + (self.amplitude if tau >= self.at - EPS else 0.0)

    def peak(self) -> float:
        return max(abs(self.offset), abs(self.offset + self.amplitude))


class Ramp(Term):
    """C1 = offset + slope * tau; with rise, held at offset + slope * rise after tau = rise."""

    kind = "ramp"

    def __init__(self, slope: float, offset: float = 0.0, rise: Optional[float] = None,
                 start: float = 0.0, duration: Optional[float] = None):
        super().__init__(start, duration)
        self.slope = _finite("slope", slope)
        self.offset = _finite("offset", offset)
        self.rise = None if rise is None else _finite("rise", rise)
        if self.rise is not None and self.rise <= 0:
            raise ProfileError(f"rise must be > 0 s, got {rise!r}")

    def shape(self, tau: float) -> float:
        if self.rise is not None:
            tau = min(tau, self.rise)
        return self.offset + self.slope * tau

    def peak(self) -> float:
        span = self.rise if self.rise is not None else self.duration
        if span is None:
            return abs(self.offset) if self.slope == 0 else math.inf
        return max(abs(self.offset), abs(self.offset + self.slope * span))


class Sine(Term):
    """C1 = offset + amplitude * sin(2 pi freq tau + phase)  (phase in degrees)."""

    kind = "sine"

    def __init__(self, amplitude: float, freq: float, phase: float = 0.0, offset: float = 0.0,
                 start: float = 0.0, duration: Optional[float] = None):
        super().__init__(start, duration)
        self.amplitude = _finite("amplitude", amplitude)
        self.freq = _finite("freq", freq)
        if self.freq <= 0:
            raise ProfileError(f"freq must be > 0 Hz, got {freq!r}")
        self.phase = _finite("phase", phase)
        self.offset = _finite("offset", offset)

    def shape(self, tau: float) -> float:
        return self.offset + self.amplitude * math.sin(
            2.0 * math.pi * self.freq * tau + math.radians(self.phase))

    def peak(self) -> float:
        return abs(self.offset) + abs(self.amplitude)


class Chirp(Term):
    """Linear sweep from freq to freq_end over duration: C1 = offset + amplitude *
    sin(2 pi (freq tau + (freq_end - freq) tau^2 / (2 duration)) + phase)."""

    kind = "chirp"

    def __init__(self, amplitude: float, freq: float, freq_end: float, duration: float,
                 phase: float = 0.0, offset: float = 0.0, start: float = 0.0):
        if duration is None:
            raise ProfileError("a chirp needs a duration (the sweep time)")
        super().__init__(start, duration)
        self.amplitude = _finite("amplitude", amplitude)
        self.freq = _finite("freq", freq)
        self.freq_end = _finite("freq_end", freq_end)
        if self.freq < 0 or self.freq_end < 0:
            raise ProfileError("chirp frequencies must be >= 0 Hz")
        self.phase = _finite("phase", phase)
        self.offset = _finite("offset", offset)

    def instantaneous_frequency(self, t: float) -> float:
        """[Hz] at time t (inside the window)."""
        return self.freq + (self.freq_end - self.freq) * (t - self.start) / self.duration

    def shape(self, tau: float) -> float:
        k = (self.freq_end - self.freq) / self.duration
        return self.offset + self.amplitude * math.sin(
            2.0 * math.pi * (self.freq * tau + 0.5 * k * tau * tau) + math.radians(self.phase))

    def peak(self) -> float:
        return abs(self.offset) + abs(self.amplitude)


class Pulse(Term):
    """Pulse train: offset + amplitude for the first width seconds of every period, else offset."""

    kind = "pulse"

    def __init__(self, amplitude: float, period: float, width: float, offset: float = 0.0,
                 start: float = 0.0, duration: Optional[float] = None):
        super().__init__(start, duration)
        self.amplitude = _finite("amplitude", amplitude)
        self.period = _finite("period", period)
        self.width = _finite("width", width)
        self.offset = _finite("offset", offset)
        if self.period <= 0:
            raise ProfileError(f"period must be > 0 s, got {period!r}")
        if not 0 < self.width <= self.period:
            raise ProfileError(f"width must be in (0, period = {self.period:g}] s, got {width!r}")

    @property
    def duty(self) -> float:
        return self.width / self.period

    def shape(self, tau: float) -> float:
        n = math.floor(tau / self.period + EPS)
        phase = tau - n * self.period
        return self.offset + (self.amplitude if phase < self.width - EPS else 0.0)

    def peak(self) -> float:
        return max(abs(self.offset), abs(self.offset + self.amplitude))


def load_csv(path: str):
    """Read a `t,c1` time series: two comma-separated numeric columns, an optional
    header line (a first row in which no cell is a number), blank lines and
    '#' comments ignored, t strictly increasing, at least one row.
    Returns (times, values); raises ProfileError naming the file and line."""
    try:
        with open(path, encoding="utf-8") as f:
            lines = f.read().splitlines()
    except OSError as e:
        raise ProfileError(f"{path}: cannot read: {e.strerror or e}") from None
    except UnicodeDecodeError:
        raise ProfileError(f"{path}: not a text (UTF-8) file") from None
    times: List[float] = []
    values: List[float] = []
    seen_row = False
    for lineno, line in enumerate(lines, 1):
        s = line.strip()
        if not s or s.startswith("#"):
            continue
        cells = [c.strip() for c in s.split(",")]
        if len(cells) != 2:
            raise ProfileError(f"{path}:{lineno}: expected 2 columns 't,c1', got {len(cells)}")
        nums = []
        for c in cells:
            try:
                nums.append(float(c))
            except ValueError:
                nums.append(None)
        if not seen_row and all(x is None for x in nums):
            seen_row = True  # the header
            continue
        seen_row = True
        for c, x in zip(cells, nums):
            if x is None:
                raise ProfileError(f"{path}:{lineno}: {c!r} is not a number")
            if not math.isfinite(x):
                raise ProfileError(f"{path}:{lineno}: {c!r} is not a finite number")
        t, v = nums
        if times and t <= times[-1]:
            raise ProfileError(f"{path}:{lineno}: time {cells[0]} is not after the previous "
                               f"row's {times[-1]:g} (t must be strictly increasing)")
        times.append(t)
        values.append(v)
    if not times:
        raise ProfileError(f"{path}: no data rows (expected lines 't,c1', t in s, c1 in N.m)")
    return times, values


class Table(Term):
    """A time series (times relative to start, values in N.m): linear interpolation
    between rows, the last value held after the last row, 0 before the first row.
    C1 = offset + scale * series(tau)."""

    kind = "csv"

    def __init__(self, times: Sequence[float], values: Sequence[float], scale: float = 1.0,
                 offset: float = 0.0, start: float = 0.0, duration: Optional[float] = None,
                 name: str = "table"):
        super().__init__(start, duration)
        self.times = [float(x) for x in times]
        self.values = [float(x) for x in values]
        if not self.times or len(self.times) != len(self.values):
            raise ProfileError(f"{name}: needs as many times as values, at least one")
        if any(b <= a for a, b in zip(self.times, self.times[1:])):
            raise ProfileError(f"{name}: times must be strictly increasing")
        self.scale = _finite("scale", scale)
        self.offset = _finite("offset", offset)
        self.name = name

    @classmethod
    def from_csv(cls, path: str, **kw) -> "Table":
        times, values = load_csv(path)
        return cls(times, values, name=path, **kw)

    def series(self, tau: float) -> Optional[float]:
        ts, vs = self.times, self.values
        if tau < ts[0] - EPS:
            return None
        if tau >= ts[-1]:
            return vs[-1]
        i = bisect.bisect_right(ts, tau)
        if i == 0:
            return vs[0]
        t0, t1, v0, v1 = ts[i - 1], ts[i], vs[i - 1], vs[i]
        return v0 + (v1 - v0) * (tau - t0) / (t1 - t0)

    def shape(self, tau: float) -> float:
        v = self.series(tau)
        return 0.0 if v is None else self.offset + self.scale * v

    def peak(self) -> float:
        return max(abs(self.offset + self.scale * v) for v in self.values)


class Sum:
    """C1(t) = the sum of its terms."""

    def __init__(self, terms: Sequence[Term]):
        self.terms = list(terms)

    def __call__(self, t: float) -> float:
        return math.fsum(term(t) for term in self.terms)

    @property
    def end(self) -> float:
        return max((term.end for term in self.terms), default=0.0)

    def check_range(self, rate: float = TE, max_samples: int = 2_000_000) -> None:
        """Refuse, before any frame is sent, a profile that leaves DistC1's range
        +-C1_MAX anywhere: sampled at every tick it will be sent at when it ends
        (up to max_samples ticks), else by the sum of its terms' bounds.  A
        profile failing at t = 0.13 s after frames went out is worse than one
        refused at once (issue 14)."""
        end = self.end
        if math.isfinite(end) and end / rate <= max_samples:
            n = int(math.ceil(end / rate - EPS))
            for k in range(n + 1):
                t = k * rate
                bad = c1_out_of_range(self(t), t)
                if bad:
                    raise ProfileError(f"{bad} (nothing was sent)")
            return
        bound = math.fsum(term.peak() for term in self.terms)
        if not bound <= C1_MAX:
            raise ProfileError(f"the profile has no end and can reach |C1| = {bound:g} N.m, "
                               f"outside DistC1's range +-{C1_MAX} N.m (nothing was sent; give "
                               f"--duration to check it sample by sample)")

    def constant_window(self):
        """(value, start, duration) when every term is a Constant on the same window
        (what the free mode hands to the broadcast manager), else None."""
        if not self.terms or not all(type(term) is Constant for term in self.terms):
            return None
        w = {(term.start, term.duration) for term in self.terms}
        if len(w) != 1:
            return None
        start, duration = w.pop()
        return math.fsum(term.offset for term in self.terms), start, duration

    def __repr__(self) -> str:
        return f"Sum({self.terms!r})"


class SensorFault:
    """An encoder fault (offset / stuck / dropout) on [start, start + duration)."""

    kind = "sensor-fault"

    def __init__(self, mode: str, value: float = 0.0, start: float = 0.0,
                 duration: Optional[float] = None):
        if mode not in ("offset", "stuck", "dropout"):
            raise ProfileError(f"sensor fault must be offset, stuck or dropout, got {mode!r}")
        self.mode = mode
        self.value = _finite("value", value)
        if abs(self.value) > C1_MAX:
            raise ProfileError(f"value must be within +-{C1_MAX} rad, got {value!r}")
        self.window = Term(start, duration)

    start = property(lambda self: self.window.start)
    duration = property(lambda self: self.window.duration)
    end = property(lambda self: self.window.end)

    @property
    def code(self) -> int:
        return FAULT_CODES[self.mode]

    def active(self, t: float) -> bool:
        return self.window.active(t)

    def __repr__(self) -> str:
        return f"SensorFault({self.mode!r}, value={self.value!r}, start={self.start!r}, " \
               f"duration={self.duration!r})"


def check_faults(faults: Sequence[SensorFault]) -> List[SensorFault]:
    """Sort the faults by start and refuse overlaps (the simulator has one fault state)."""
    fs = sorted(faults, key=lambda f: f.start)
    for a, b in zip(fs, fs[1:]):
        if b.start < a.end - EPS:
            raise ProfileError(f"sensor faults overlap: {a.mode} from {a.start:g} s and "
                               f"{b.mode} from {b.start:g} s (one fault at a time)")
    return fs


def fault_at(faults: Sequence[SensorFault], t: float) -> Optional[SensorFault]:
    for f in faults:
        if f.active(t):
            return f
    return None


def sample(profile: Callable[[float], float], times) -> List[float]:
    """profile(t) for every t of times."""
    return [profile(float(t)) for t in times]


# --------------------------------------------------------------------------- frames

class _Alive:
    """A 4-bit alive counter: next() gives the current value and advances."""

    def __init__(self, start: int):
        self.value = start & 0x0F

    def next(self) -> int:
        v = self.value
        self.value = (v + 1) & 0x0F
        return v


# the process's SimCtlAlive: a random start, then one more per frame, whichever
# Tx sends it
_CTL_ALIVE = _Alive(random.SystemRandom().randrange(16))


def sim_control_frame(ctl, alive: int, command: int = 0, fault: int = 0,
                      value: float = 0.0) -> can.Message:
    """A TOOL_SimControl frame with its E2E protection (alive counter `alive`,
    CRC over data id 0x201); ctl is the DBC message (tests and other tools use
    this for a Stop: command=2)."""
    data = ctl.encode({"SimCommand": command, "SensorFault": fault, "SensorFaultValue": value,
                       "SimCtlAlive": alive & 0x0F, "SimCtlCrc": 0})
    data = e2e_protect(bytes(data), ctl.frame_id, alive)
    return can.Message(arbitration_id=ctl.frame_id, data=data, is_extended_id=False)


@dataclass
class Stats:
    mode: str = "sync"
    setpoints: int = 0           # TOOL_Disturbance DistMode Set frames sent
    off_frames: int = 0          # DistMode Off frames sent
    control_frames: int = 0      # TOOL_SimControl frames sent
    first_k: Optional[int] = None
    last_k: Optional[int] = None
    syncs: int = 0
    overruns: int = 0            # free mode: ticks skipped because the loop was late
    bcm: bool = False            # free mode: the constant went out through send_periodic
    presend: int = 0             # sync mode: the start-up set-point for step 0 (not counted)
    reason: str = ""
    events: List[str] = field(default_factory=list)

    def summary(self) -> str:
        if self.bcm:
            s = f"{self.mode}: ~{self.setpoints} set-points sent by the broadcast manager"
        else:
            s = f"{self.mode}: {self.setpoints} set-points sent"
        if self.first_k is not None:
            s += f" ({'k' if self.mode == 'sync' else 'tick'} {self.first_k}..{self.last_k})"
        if self.presend:
            s += " + 1 at start-up for step 0"
        if self.overruns:
            s += f", {self.overruns} late ticks skipped"
        if self.control_frames:
            s += f", {self.control_frames} sensor-fault frames"
        if self.off_frames:
            s += ", final Off sent"
        return s + (f"; stopped: {self.reason}" if self.reason else "")


class Tx:
    """Encodes TOOL_Disturbance / TOOL_SimControl through the DBC and sends them.

    TOOL_SimControl is E2E protected like SIM_Encoder (data id 0x201): SimCtlAlive
    (byte 6, bits 4..7) advances by one per frame, from a random start per
    process (a second injector's first frame then repeats the counter the
    simulator accepted last from the one before only by a 1 in 16 chance; alive
    given: this Tx's own counter from there), and SimCtlCrc
    (byte 7) is CRC-8 SAE J1850 over the data id (LE) and bytes 0..6. The
    simulator refuses a wrong CRC or a repeated counter."""

    def __init__(self, bus: can.BusABC, stats: Stats, db=None, alive: Optional[int] = None):
        db = db if db is not None else load_dbc()
        self.bus = bus
        self.stats = stats
        self.dist = db.get_message_by_name(DIST_NAME)
        self.ctl = db.get_message_by_name(CTL_NAME)
        self.ctl_alive = _CTL_ALIVE if alive is None else _Alive(alive)

    def disturbance(self, c1: float, apply_at: int = APPLY_NOW, off: bool = False,
                    t: Optional[float] = None) -> can.Message:
        bad = c1_out_of_range(c1, t)
        if bad:
            raise ToolError(bad)
        data = self.dist.encode({"DistC1": 0.0 if off else c1, "DistApplyAt": apply_at,
                                 "DistMode": MODE_OFF if off else MODE_SET})
        return can.Message(arbitration_id=self.dist.frame_id, data=data, is_extended_id=False)

    def control(self, fault: Optional[SensorFault], command: int = 0) -> can.Message:
        """The next TOOL_SimControl frame (its alive counter advances)."""
        alive = self.ctl_alive.next()
        return sim_control_frame(self.ctl, alive, command=command,
                                 fault=fault.code if fault else 0,
                                 value=fault.value if fault else 0.0)

    def send(self, msg: can.Message) -> None:
        try:
            self.bus.send(msg, timeout=0.5)
        except (can.CanError, OSError) as e:
            raise bus_error(f"cannot send 0x{msg.arbitration_id:03X} on the bus", e) from None

    def send_setpoint(self, c1: float, apply_at: int, k: int, t: float) -> None:
        self.send(self.disturbance(c1, apply_at, t=t))
        st = self.stats
        st.setpoints += 1
        if st.first_k is None:
            st.first_k = k
        st.last_k = k
        LOG.debug("set-point k=%d t=%.4f s DistApplyAt=%d C1=%.8f N.m", k, t, apply_at, c1)

    def send_off(self) -> None:
        self.send(self.disturbance(0.0, APPLY_NOW, off=True))
        self.stats.off_frames += 1
        LOG.debug("DistMode Off")

    def send_fault(self, fault: Optional[SensorFault], t: float) -> None:
        self.send(self.control(fault))
        self.stats.control_frames += 1
        what = f"{fault.mode} value={fault.value:g} rad" if fault else "None"
        self.stats.events.append(f"t={t:.3f} SensorFault {what}")
        LOG.debug("t=%.4f s SensorFault %s", t, what)


# --------------------------------------------------------------------------- send loops

def run_sync(bus: can.BusABC, profile: Optional[Callable[[float], float]],
             faults: Sequence[SensorFault] = (), stop: Optional[threading.Event] = None,
             idle: float = 2.0, wait: Optional[float] = None, stop_after: Optional[float] = None,
             origin: str = "sync", presend: bool = False, announce: bool = False,
             db=None) -> Stats:
    """Synchronised injection: for every SYNC (counter c, unwrapped to k) send one
    TOOL_Disturbance with DistApplyAt = c and DistC1 = profile(k * TE) (origin
    "sync"; origin "first": t = 0 at the first SYNC seen). A sensor-fault change
    is sent one SYNC early, before that step's set-point, so that it acts on the
    encoder sample of the first step inside (last step outside) its window.
    profile None: sensor faults only, no TOOL_Disturbance frames.
    presend (origin "sync"; the command line's default): one extra set-point for
    step 0 (DistApplyAt 0, C1(0)) goes out at once, before any SYNC, so that a
    simulator that published SYNC 0 before this bus was open (iwip-sim
    --sync-inject waits for it) still gets it; SYNC 0, if seen, is answered as
    usual (the same set-point again). Joining a run later, the simulator
    replaces that early frame with the next set-point.
    announce (the command line's default): where no such set-point goes out
    (--no-presend, --time-origin first), a DistMode Off (apply now: C1 = 0)
    instead, so that 'iwip-sim --sync-inject', which waits for the injector's
    first frame before SYNC 0, knows it is on the bus. Either start-up frame is
    sent again every STARTUP_REPEAT s until the first SYNC: a simulator
    started after the injector sees it too.
    Returns when stop is set, after `idle` s without SYNC once SYNCs were seen,
    once t >= stop_after, or (reason "no-sync") when no SYNC came within `wait`
    s (None or 0: wait for ever). Sends DistMode Off (and SensorFault None if a
    fault is on) before returning. A send or receive that fails raises BusError
    (the clean-up frames are then tried, and their failure not reported again);
    a clean-up frame that fails after a run that went well raises it too."""
    stop = stop if stop is not None else threading.Event()
    faults = check_faults(faults)
    st = Stats(mode="sync")
    tx = Tx(bus, st, db)
    t_begin = time.monotonic()
    last_rx = None
    last_c = None
    k = k0 = 0
    t_last = 0.0
    cur_fault = None
    try:
        # a fault that holds from t = 0 must be on before the first sample
        if origin == "sync" and fault_at(faults, 0.0) is not None:
            cur_fault = fault_at(faults, 0.0)
            tx.send_fault(cur_fault, 0.0)
        startup = None  # not an answer to a SYNC: counted apart
        if origin == "sync" and presend and profile is not None:
            startup = tx.disturbance(profile(0.0), 0, t=0.0)
            st.presend = 1
            LOG.debug("start-up set-point DistApplyAt=0 C1=%.8f N.m", profile(0.0))
        elif announce and profile is not None:
            startup = tx.disturbance(0.0, APPLY_NOW, off=True)  # "on the bus": C1 = 0
            LOG.debug("start-up DistMode Off (announce)")
        if startup is not None:
            tx.send(startup)
        t_startup = time.monotonic()
        while True:
            if stop.is_set():
                st.reason = st.reason or "stop requested"
                break
            try:
                msg = bus.recv(timeout=0.05)
            except (can.CanError, OSError) as e:  # the interface went down ...
                raise bus_error("cannot receive SYNC from the bus", e) from None
            now = time.monotonic()
            if msg is None or msg.arbitration_id != SYNC_ID or msg.is_extended_id \
                    or msg.is_error_frame or msg.is_remote_frame or msg.dlc < 2:
                if last_rx is None:
                    if wait and now - t_begin > wait:
                        st.reason = "no-sync"
                        break
                    if startup is not None and now - t_startup >= STARTUP_REPEAT:
                        tx.send(startup)
                        t_startup = now
                elif now - last_rx > idle:
                    st.reason = f"run ended (no SYNC for {idle:g} s)"
                    break
                continue
            c = msg.data[0] | (msg.data[1] << 8)
            if last_c is None:
                k = k0 = c
            else:
                d = (c - last_c) & 0xFFFF
                if d == 0:
                    LOG.debug("repeated SYNC %d ignored", c)
                    last_rx = now
                    continue
                if d >= 0x8000:
                    LOG.warning("SYNC counter went back from %d to %d: a new run, k restarts",
                                last_c, c)
                    k = k0 = c
                else:
                    k += d
            last_c = c
            last_rx = now
            st.syncs += 1
            t = (k - k0 if origin == "first" else k) * TE
            t_last = t
            if stop_after is not None and t >= stop_after - EPS:
                st.reason = f"--stop-after {stop_after:g} s reached"
                break
            want = fault_at(faults, t + TE)
            if want is not cur_fault:
                tx.send_fault(want, t + TE)
                cur_fault = want
            if profile is not None:
                tx.send_setpoint(profile(t), c, k, t)
    except BaseException:
        _finish(tx, profile is not None, cur_fault, t_last, quiet=True)
        raise
    _finish(tx, profile is not None, cur_fault, t_last)
    return st


def _finish(tx: Tx, send_off: bool, cur_fault, t: float, quiet: bool = False) -> None:
    """Leave the simulator clean: fault None, disturbance Off. After a run that
    went well a failing frame raises BusError (the simulator may hold our last
    set-point or fault: not a success). quiet: an error is already on its way
    (the bus failed, Ctrl-C before the handlers): try, and report nothing more
    (one line per failure)."""
    try:
        if cur_fault is not None:
            tx.send_fault(None, t)
        if send_off:
            tx.send_off()
    except ToolError:
        if not quiet:
            raise


def run_free(bus: can.BusABC, profile: Optional[Sum], faults: Sequence[SensorFault] = (),
             stop: Optional[threading.Event] = None, rate: float = TE,
             stop_after: Optional[float] = None, db=None,
             clock: Callable[[], float] = time.monotonic) -> Stats:
    """Free-running injection, t = 0 when called. A profile whose terms are all
    Constant on one window goes out through bus.send_periodic(msg, rate) (the
    SocketCAN broadcast manager on socketcan) while the window is open, and an
    Off frame when it closes. Any other profile is sampled every `rate` s on a
    monotonic-clock schedule (deadline t0 + n * rate: no drift; ticks missed by
    a late loop are skipped) and sent with DistApplyAt = 65535; outside its
    windows it sends 0. Faults switch on the same schedule. Returns at the end
    of the last window, once t >= stop_after, or when stop is set, after
    DistMode Off (and SensorFault None if a fault is on). A failed send raises
    BusError (as run_sync)."""
    stop = stop if stop is not None else threading.Event()
    faults = check_faults(faults)
    if not rate > 0:
        raise ProfileError(f"the rate must be > 0 s, got {rate!r}")
    st = Stats(mode="free")
    tx = Tx(bus, st, db)
    end = max([f.end for f in faults] + ([profile.end] if profile is not None else []),
              default=0.0)
    if stop_after is not None and stop_after < end:
        end, st.reason = stop_after, f"--stop-after {stop_after:g} s reached"
    else:
        st.reason = "profile ended"
    const = profile.constant_window() if isinstance(profile, Sum) else None
    task = None
    task_t0 = 0.0
    off_due = False      # the simulator may hold a non-zero set-point of ours
    cur_fault = None
    last_t = 0.0

    def stop_task():
        nonlocal task
        t, task = task, None
        # the first frame by bus.send, then what the BCM was asked to send
        st.setpoints += 1 + int((clock() - task_t0) / rate) + 1
        try:
            t.stop()
        except (can.CanError, OSError) as e:  # the BCM socket: ENETDOWN once the link went
            raise bus_error("cannot stop the broadcast manager's task", e) from None

    n = 0
    t0 = clock()
    try:
        while True:
            tick = n * rate
            if tick >= end - EPS:
                break
            delay = t0 + tick - clock()
            if stop.is_set() or (delay > 0 and stop.wait(delay)):
                st.reason = "stop requested"
                break
            last_t = tick
            want = fault_at(faults, tick)
            if want is not cur_fault:
                tx.send_fault(want, tick)
                cur_fault = want
            if const is not None:
                value, start, duration = const
                w_end = math.inf if duration is None else start + duration
                on = start - EPS <= tick < w_end - EPS
                if on and task is None:
                    msg = tx.disturbance(value, APPLY_NOW, t=tick)
                    # the broadcast manager reports no failed send (on a downed
                    # interface its frames vanish): the first frame goes out by
                    # bus.send, which does, and the final Off too
                    off_due = True
                    tx.send(msg)
                    try:
                        task = bus.send_periodic(msg, rate)
                    except (can.CanError, OSError) as e:
                        raise bus_error("send_periodic failed", e) from None
                    task_t0 = clock()
                    st.bcm = True
                    LOG.debug("t=%.4f s: send_periodic C1=%.8f N.m every %g s", tick, value, rate)
                elif not on and task is not None:
                    stop_task()
                    tx.send_off()
                    off_due = False
            elif profile is not None:
                off_due = True
                tx.send_setpoint(profile(tick), APPLY_NOW, n, tick)
            n += 1
            late = (clock() - t0) - n * rate
            if late > rate:  # asleep or overloaded: skip the missed ticks, keep the grid
                skip = int(late / rate)
                st.overruns += skip
                n += skip
    except BaseException:
        if task is not None:
            try:
                stop_task()
            except BusError:
                pass  # the error on its way is the one to report
        _finish(tx, off_due, cur_fault, last_t, quiet=True)
        raise
    if task is not None:
        try:
            stop_task()
        except BusError:
            _finish(tx, off_due, cur_fault, last_t, quiet=True)
            raise
    _finish(tx, off_due, cur_fault, last_t)
    return st


# --------------------------------------------------------------------------- command line

EPILOG = """\
profile syntax:
  iwip-inject [OPTIONS] PROFILE [PROFILE-OPTIONS] [+ PROFILE [PROFILE-OPTIONS] ...]
  C1(t) is the SUM of the '+'-separated terms. Global and bus options go BEFORE
  the first profile ('--bus-kwargs A=1 B=2' takes several values: end it with
  '--'). 'iwip-inject PROFILE --help' lists a profile's options.
  Every term has --start S (default 0) and --duration S (default: no end) and
  is evaluated at tau = t - start; outside [start, start+duration) it
  contributes 0. Units: N.m, s, Hz, degrees (phase), rad (sensor fault).

  constant --offset C                        C
  step     --amplitude A [--at T]            offset, then offset+A from tau = T
  ramp     --slope S | --amplitude A --rise T   offset + S*tau (held after --rise)
  sine     --amplitude A --freq F [--phase DEG]  offset + A sin(2 pi F tau + phase)
  chirp    --amplitude A --freq F0 --freq-end F1 --duration T
                                             linear sweep F0 -> F1 over T
  pulse    --amplitude A --period P --width W   offset + A for W s of every P s
  csv FILE [--scale K]                       time series 't,c1' (optional header,
                                             '#' comments), linear interpolation,
                                             last value held, 0 before the first row
  sensor-fault {offset,stuck,dropout} [--value RAD]
                                             TOOL_SimControl SensorFault on at
                                             start, None at start+duration; adds
                                             nothing to C1. Alone, it sends no
                                             TOOL_Disturbance at all.
  All C1 terms also take --offset C (default 0).

time and modes:
  --sync (default)  for each SYNC (0x080) with counter c: one TOOL_Disturbance,
                    DistApplyAt = c, DistC1 = C1(k*Te), k = c unwrapped over
                    65535 -> 0, Te = 5 ms (--time-origin first: t = 0 at the first
                    SYNC seen). One extra set-point for step 0 goes out at
                    start-up (--no-presend: not), in case SYNC 0 came before
                    the bus was open. Run 'iwip-sim --sync-inject' (lockstep) for
                    deterministic injection: it waits every step for this
                    set-point; without it a set-point that arrives after the
                    step it names is ignored by the simulator. A sensor-fault
                    change goes out one SYNC early, before that step's set-point,
                    so it acts on the first encoder sample at t >= start. After
                    the profile ends it keeps sending C1 = 0 until the run ends:
                    no SYNC for --idle s, --stop-after, Ctrl-C or SIGTERM.
  --free            no SYNC needed, t = 0 at start-up, DistApplyAt = 65535 (apply
                    on receipt). A constant profile is handed to python-can's
                    bus.send_periodic(msg, --rate-ms), which on socketcan is the
                    kernel's broadcast manager (BCM): exact period, no Python in
                    the loop; other profiles are sampled every --rate-ms on a
                    monotonic-clock schedule (no drift). Stops at the end of the
                    last window, at --stop-after, on Ctrl-C or SIGTERM.
  At the end it sends DistMode Off (and SensorFault None if a fault is on) and
  prints a one-line summary. -v logs every set-point (debug).

examples:
  iwip-inject constant --offset 0.002                 # 2 mN.m, lockstep with the sim
  iwip-inject sine --amplitude 0.005 --freq 1 + constant --offset 0.002
  iwip-inject step --amplitude 0.01 --start 2 --duration 3
  iwip-inject chirp --amplitude 0.003 --freq 0.1 --freq-end 5 --duration 20 --start 1
  iwip-inject pulse --amplitude 0.01 --period 2 --width 0.2 --start 1
  iwip-inject csv tests/py/fixtures/inject_c1.csv --scale 0.5
  iwip-inject constant --offset 0 + sensor-fault stuck --start 3 --duration 0.5
  iwip-inject --free -i socketcan -c vcan0 constant --offset 0.002   # via BCM
  iwip-inject --dry-run --stop-after 1 sine --amplitude 0.005 --freq 2   # print C1(t)
  tools/vcan run -- sh -c 'build/iwip-fw paper_sine --idle-timeout 60000 & \\
      build/iwip-sim paper_sine --sync-inject -o run.csv & \\
      iwip-inject sine --amplitude 0.005 --freq 1; wait'   # no sleep: see start-up

start-up: once on the bus it prints 'iwip-inject: ready on CHANNEL' on stderr
  (also with --quiet) and, --sync, sends its first frame at once, and again
  every 0.2 s until the first SYNC: the set-point for step 0 (or, with
  --no-presend or --time-origin first, a DistMode Off). 'iwip-sim
  --sync-inject' waits --wait-inject (default 30 s) for that frame before its
  SYNC 0, so either may start first; iwip-inject waits --wait s (default 30,
  0 = for ever) for the first SYNC. A firmware started first waits its own
  --idle-timeout (default 2 s) for SYNC: raise it, as in the example.

exit status (docs/exit-status.md): 0 done (also after Ctrl-C / SIGTERM, with
  the summary line), 2 usage error, bad value or malformed CSV, 3 the bus:
  cannot be opened, or a send or receive failed (also the final Off: the
  simulator may hold the last set-point), 4 no SYNC within --wait; 2 to 4: one
  line on stderr and no summary.
"""


class _Parser(argparse.ArgumentParser):
    """argparse with one-line errors: raise ToolError instead of printing usage."""

    def error(self, message):
        term = self.prog[len(PROG):].strip()  # 'sine' for the parser of 'iwip-inject sine'
        raise ToolError(f"{term + ': ' if term else ''}{' '.join(message.split())} "
                        f"(see '{self.prog} --help')")


def _num(s: str) -> float:
    try:
        x = float(s)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {s!r}") from None
    if not math.isfinite(x):
        raise argparse.ArgumentTypeError(f"not a finite number: {s!r}")
    return x


def _term_parser(kind: str) -> argparse.ArgumentParser:
    p = _Parser(prog=f"{PROG} {kind}", allow_abbrev=False,
                description=TERM_HELP[kind], formatter_class=argparse.RawDescriptionHelpFormatter)
    if kind == "sensor-fault":
        p.add_argument("fault", choices=("offset", "stuck", "dropout"),
                       help="offset: reading + VALUE; stuck: reading frozen; dropout: no frames")
        p.add_argument("--value", type=_num, default=None, metavar="RAD",
                       help="offset added to the encoder reading [rad] (offset only)")
    if kind == "csv":
        p.add_argument("file", help="two columns t [s], c1 [N.m]; optional header line")
        p.add_argument("--scale", type=_num, default=1.0, help="multiply the values (default 1)")
    if kind == "constant":
        p.add_argument("--offset", "--value", type=_num, required=True, metavar="C",
                       help="C1 [N.m]")
    elif kind != "sensor-fault":
        p.add_argument("--offset", type=_num, default=0.0, metavar="C",
                       help="added to the term inside its window [N.m] (default 0)")
    if kind in ("step", "sine", "chirp", "pulse", "ramp"):
        p.add_argument("--amplitude", type=_num, required=kind != "ramp", metavar="A",
                       help="[N.m]" + (" (with --rise: the rise, slope = A/rise)"
                                       if kind == "ramp" else ""))
    if kind == "step":
        p.add_argument("--at", type=_num, default=0.0, metavar="T",
                       help="step time after --start [s] (default 0)")
    if kind == "ramp":
        p.add_argument("--slope", type=_num, metavar="S", help="[N.m/s]")
        p.add_argument("--rise", type=_num, metavar="T",
                       help="ramp for T s, then hold offset + slope*T [s]")
    if kind in ("sine", "chirp"):
        p.add_argument("--freq", "--frequency", type=_num, required=True, metavar="HZ",
                       help="frequency [Hz]" + (" at the sweep's start" if kind == "chirp"
                                                else ""))
        p.add_argument("--phase", type=_num, default=0.0, metavar="DEG",
                       help="phase at tau = 0 [degrees] (default 0)")
    if kind == "chirp":
        p.add_argument("--freq-end", type=_num, required=True, metavar="HZ",
                       help="frequency at the sweep's end [Hz]")
    if kind == "pulse":
        p.add_argument("--period", type=_num, required=True, metavar="P", help="[s]")
        p.add_argument("--width", type=_num, required=True, metavar="W",
                       help="pulse length [s], 0 < W <= P (duty = W/P)")
    p.add_argument("--start", type=_num, default=0.0, metavar="S",
                   help="window start, the term's time origin [s] (default 0)")
    p.add_argument("--duration", type=_num, default=None, metavar="S",
                   required=kind == "chirp",
                   help="window length [s]" + (" = the sweep time" if kind == "chirp"
                                               else " (default: no end)"))
    return p


TERM_HELP = {
    "constant": "C1 = C inside the window.",
    "step": "C1 = offset, then offset + A from tau = --at on.",
    "ramp": "C1 = offset + slope * tau (held at its value at tau = --rise when given).",
    "sine": "C1 = offset + A sin(2 pi F tau + phase).",
    "chirp": "Linear frequency sweep F -> F_END over --duration: C1 = offset + A sin(phi(tau)),\n"
             "phi = 2 pi (F tau + (F_END - F) tau^2 / (2 duration)) + phase.",
    "pulse": "Pulse train: C1 = offset + A for the first W s of every P s, offset otherwise.",
    "csv": "C1 from a time series file 't,c1' (s, N.m), times relative to --start: linear\n"
           "interpolation, last value held, 0 before the first row. C1 = offset + scale * c1.",
    "sensor-fault": "Encoder fault via TOOL_SimControl: SensorFault on at --start, None at\n"
                    "--start + --duration. Contributes nothing to C1.",
}
KINDS = tuple(TERM_HELP)


def _build_term(kind: str, a: argparse.Namespace):
    w = dict(start=a.start, duration=a.duration)
    if kind == "constant":
        return Constant(a.offset, **w)
    if kind == "step":
        return Step(a.amplitude, a.offset, a.at, **w)
    if kind == "ramp":
        if a.slope is not None and a.amplitude is not None:
            raise ProfileError("give --slope or --amplitude with --rise, not both")
        if a.slope is None:
            if a.amplitude is None or a.rise is None:
                raise ProfileError("needs --slope S, or --amplitude A with --rise T")
            if a.rise <= 0:
                raise ProfileError(f"rise must be > 0 s, got {a.rise!r}")
            return Ramp(a.amplitude / a.rise, a.offset, a.rise, **w)
        return Ramp(a.slope, a.offset, a.rise, **w)
    if kind == "sine":
        return Sine(a.amplitude, a.freq, a.phase, a.offset, **w)
    if kind == "chirp":
        return Chirp(a.amplitude, a.freq, a.freq_end, a.duration, a.phase, a.offset, a.start)
    if kind == "pulse":
        return Pulse(a.amplitude, a.period, a.width, a.offset, **w)
    if kind == "csv":
        return Table.from_csv(a.file, scale=a.scale, offset=a.offset, **w)
    if kind == "sensor-fault":
        if a.value is not None and a.fault != "offset":
            LOG.warning("sensor-fault %s: --value is only used by 'offset'", a.fault)
        if a.fault == "offset" and a.value is None:
            raise ProfileError("an offset fault needs --value RAD")
        return SensorFault(a.fault, a.value or 0.0, **w)
    raise AssertionError(kind)


def parse_profile(tokens: Sequence[str]):
    """['sine', '--amplitude', '1', ..., '+', 'constant', ...] -> (Sum or None, [SensorFault])."""
    tokens = list(tokens)
    if tokens and tokens[0] == "--":
        tokens = tokens[1:]
    if not tokens:
        raise ToolError(f"no profile given (one of {', '.join(KINDS)}; see '{PROG} --help')")
    segments, cur = [], []
    for tok in tokens:
        if tok == "+":
            segments.append(cur)
            cur = []
        else:
            cur.append(tok)
    segments.append(cur)
    terms, faults = [], []
    for i, seg in enumerate(segments):
        if not seg:
            raise ToolError(f"empty term {'before' if i == 0 else 'after'} '+' "
                            f"(syntax: PROFILE [OPTIONS] + PROFILE [OPTIONS])")
        kind = seg[0]
        if kind not in KINDS:
            hint = " (global options go before the first profile)" if kind.startswith("-") else ""
            raise ToolError(f"unknown profile {kind!r}: choose from {', '.join(KINDS)}{hint}")
        tp = _term_parser(kind)
        for tok in seg[1:]:
            name = tok.split("=", 1)[0]
            if name in _global_options() and name not in tp._option_string_actions:
                raise ToolError(f"{name} is a global option: put it before the first profile")
        a = tp.parse_args(seg[1:])
        try:
            t = _build_term(kind, a)
        except ProfileError as e:
            msg = str(e)
            own = kind == "csv" and msg.startswith(a.file)  # already names the file
            raise ToolError(msg if own else f"{kind}: {msg}") from None
        (faults if isinstance(t, SensorFault) else terms).append(t)
    try:
        faults = check_faults(faults)
    except ProfileError as e:
        raise ToolError(str(e)) from None
    return (Sum(terms) if terms else None), faults


_DESCRIPTION = __doc__.split("\n\n")[0].split(": ", 1)[1]
_DESCRIPTION = _DESCRIPTION[0].upper() + _DESCRIPTION[1:]


def _global_options():
    return _parser()._option_string_actions


def _parser() -> argparse.ArgumentParser:
    p = _Parser(prog=PROG, allow_abbrev=False, epilog=EPILOG,
                description=_DESCRIPTION,
                formatter_class=argparse.RawDescriptionHelpFormatter)
    g = p.add_argument_group("injection")
    m = g.add_mutually_exclusive_group()
    m.add_argument("--sync", dest="free", action="store_false",
                   help="one set-point per SYNC, DistApplyAt = its counter (default)")
    m.add_argument("--free", dest="free", action="store_true",
                   help="free-running, no SYNC needed, DistApplyAt = 65535")
    p.set_defaults(free=False)
    g.add_argument("--rate-ms", type=_num, default=5.0, metavar="MS",
                   help="--free: send period [ms] (default 5)")
    g.add_argument("--idle", type=_num, default=2.0, metavar="S",
                   help="--sync: the run has ended after S s without SYNC (default 2)")
    g.add_argument("--wait", type=_num, default=WAIT_DEFAULT, metavar="S",
                   help=f"--sync: give up (status 4) if no SYNC within S s of being on the "
                        f"bus (default {WAIT_DEFAULT:g}; 0 = wait for ever)")
    g.add_argument("--no-presend", action="store_true",
                   help="--sync: no extra set-point for step 0 at start-up")
    g.add_argument("--stop-after", type=_num, default=None, metavar="S",
                   help="stop once the profile time t reaches S s")
    g.add_argument("--time-origin", choices=("sync", "first"), default="sync",
                   help="--sync: t = k*Te of the simulator (sync, default) or t = 0 at the "
                        "first SYNC received (first)")
    g.add_argument("--dry-run", action="store_true",
                   help="print t,c1,sensor_fault at every Te up to the end (or --stop-after) "
                        "as CSV and exit; no bus")
    g.add_argument("-v", "--verbose", action="store_true", help="log every frame sent (debug)")
    g.add_argument("-q", "--quiet", action="store_true", help="no summary line")
    add_bus_arguments(p)
    p.add_argument("profile", nargs=argparse.REMAINDER, metavar="PROFILE ...",
                   help="profile terms joined by '+' (see below)")
    return p


def _dry_run(profile, faults, stop_after) -> int:
    end = max([f.end for f in faults] + ([profile.end] if profile is not None else []))
    if stop_after is not None:
        end = min(end, stop_after) if math.isfinite(end) else stop_after
    if not math.isfinite(end):
        raise ToolError("--dry-run needs an end: give --stop-after or a --duration to every term")
    n = int(math.ceil(end / TE - EPS))
    out = sys.stdout
    out.write("k,t,c1,sensor_fault\n")
    for k in range(n):
        t = k * TE
        c1 = profile(t) if profile is not None else 0.0
        f = fault_at(faults, t)
        out.write(f"{k},{t:.3f},{round(c1 / C1_SCALE) * C1_SCALE:.8f},{f.mode if f else 'none'}\n")
    return 0


def _main(argv) -> int:
    a = _parser().parse_args(argv)
    if not LOG.handlers:  # our logger only: python-can's own debug stays quiet
        h = logging.StreamHandler(sys.stderr)
        h.setFormatter(logging.Formatter(f"{PROG}: %(message)s"))
        LOG.addHandler(h)
        LOG.propagate = False
    LOG.setLevel(logging.DEBUG if a.verbose else logging.WARNING)
    for name, v, lo in (("--rate-ms", a.rate_ms, 0.1), ("--idle", a.idle, 0.01)):
        if v < lo:
            raise ToolError(f"{name} must be >= {lo:g}, got {v:g}")
    if a.wait < 0:
        raise ToolError(f"--wait must be >= 0, got {a.wait:g}")
    if a.stop_after is not None and a.stop_after <= 0:
        raise ToolError(f"--stop-after must be > 0, got {a.stop_after:g}")
    profile, faults = parse_profile(a.profile)
    if profile is not None:
        try:
            profile.check_range(a.rate_ms / 1000.0 if a.free else TE)
        except ProfileError as e:
            raise ToolError(str(e)) from None
    if a.dry_run:
        return _dry_run(profile, faults, a.stop_after)
    db = load_dbc()

    stop = threading.Event()
    why = []

    def on_signal(signum, _frame):
        why.append(signal.Signals(signum).name)
        stop.set()

    old = {}
    for s in (signal.SIGINT, signal.SIGTERM):
        try:
            old[s] = signal.signal(s, on_signal)
        except ValueError:  # not the main thread
            pass
    bus = None
    try:
        filters = [{"can_id": SYNC_ID, "can_mask": 0x7FF, "extended": False}]
        bus = open_bus(a, can_filters=filters)
        where = bus.channel_info
        announce_ready(PROG, bus)
        if a.free:
            st = run_free(bus, profile, faults, stop, rate=a.rate_ms / 1000.0,
                          stop_after=a.stop_after, db=db)
        else:
            st = run_sync(bus, profile, faults, stop, idle=a.idle, wait=a.wait,
                          stop_after=a.stop_after, origin=a.time_origin,
                          presend=not a.no_presend, announce=True, db=db)
    except ProfileError as e:
        raise ToolError(str(e)) from None
    finally:
        if bus is not None:
            bus.shutdown()
        for s, h in old.items():
            signal.signal(s, h)
    if why:
        st.reason = f"{why[0]} received"
    if st.reason == "no-sync":
        print(f"{PROG}: no SYNC (0x080) on {where} within --wait {a.wait:g} s: is "
              f"iwip-sim running? (status {EXIT_NO_SYNC})", file=sys.stderr)
        return EXIT_NO_SYNC
    if not a.quiet:
        print(f"{PROG}: {st.summary()}")
    return 0


def main(argv=None) -> int:
    return run_main(PROG, _main, argv)


if __name__ == "__main__":
    sys.exit(main())
