"""The disturbance profiles (Constant ... Table, Sum) and sensor faults: plain
classes with no bus behind them, to sample and check."""
from __future__ import annotations

import bisect
import math
from collections.abc import Sequence
from typing import Callable

from ..common import TE
from .dbc import C1_MAX, FAULT_CODES

EPS = 1e-9                    # [s] tolerance on window edges (t = k * TE is inexact)


def c1_out_of_range(c1: float, t: float | None = None) -> str | None:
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

    def __init__(self, start: float = 0.0, duration: float | None = None):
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

    def __init__(self, offset: float, start: float = 0.0, duration: float | None = None):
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
                 start: float = 0.0, duration: float | None = None):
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

    def __init__(self, slope: float, offset: float = 0.0, rise: float | None = None,
                 start: float = 0.0, duration: float | None = None):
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
                 start: float = 0.0, duration: float | None = None):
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
        assert self.duration is not None  # a chirp always has one (checked in __init__)
        return self.freq + (self.freq_end - self.freq) * (t - self.start) / self.duration

    def shape(self, tau: float) -> float:
        assert self.duration is not None
        k = (self.freq_end - self.freq) / self.duration
        return self.offset + self.amplitude * math.sin(
            2.0 * math.pi * (self.freq * tau + 0.5 * k * tau * tau) + math.radians(self.phase))

    def peak(self) -> float:
        return abs(self.offset) + abs(self.amplitude)


class Pulse(Term):
    """Pulse train: offset + amplitude for the first width seconds of every period, else offset."""

    kind = "pulse"

    def __init__(self, amplitude: float, period: float, width: float, offset: float = 0.0,
                 start: float = 0.0, duration: float | None = None):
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
    times: list[float] = []
    values: list[float] = []
    seen_row = False
    for lineno, line in enumerate(lines, 1):
        s = line.strip()
        if not s or s.startswith("#"):
            continue
        cells = [c.strip() for c in s.split(",")]
        if len(cells) != 2:
            raise ProfileError(f"{path}:{lineno}: expected 2 columns 't,c1', got {len(cells)}")
        nums: list[float | None] = []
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
        t, v = float(nums[0] or 0.0), float(nums[1] or 0.0)  # checked above: numbers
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
                 offset: float = 0.0, start: float = 0.0, duration: float | None = None,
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
    def from_csv(cls, path: str, **kw) -> Table:
        times, values = load_csv(path)
        return cls(times, values, name=path, **kw)

    def series(self, tau: float) -> float | None:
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
                 duration: float | None = None):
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


def check_faults(faults: Sequence[SensorFault]) -> list[SensorFault]:
    """Sort the faults by start and refuse overlaps (the simulator has one fault state)."""
    fs = sorted(faults, key=lambda f: f.start)
    for a, b in zip(fs, fs[1:]):
        if b.start < a.end - EPS:
            raise ProfileError(f"sensor faults overlap: {a.mode} from {a.start:g} s and "
                               f"{b.mode} from {b.start:g} s (one fault at a time)")
    return fs


def fault_at(faults: Sequence[SensorFault], t: float) -> SensorFault | None:
    for f in faults:
        if f.active(t):
            return f
    return None


def sample(profile: Callable[[float], float], times) -> list[float]:
    """profile(t) for every t of times."""
    return [profile(float(t)) for t in times]
