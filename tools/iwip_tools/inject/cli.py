"""iwip-inject's command line: the profile grammar, the options, the run."""
from __future__ import annotations

import argparse
import logging
import math
import signal
import sys
import threading
from collections.abc import Sequence
from typing import Any

from ..common import (
    TE,
    ToolError,
    add_bus_arguments,
    add_dbc_argument,
    announce_ready,
    load_dbc,
    open_bus,
    run_main,
    use_dbc,
)
from .dbc import C1_SCALE, SYNC_ID
from .profiles import (
    EPS,
    Chirp,
    Constant,
    ProfileError,
    Pulse,
    Ramp,
    SensorFault,
    Sine,
    Step,
    Sum,
    Table,
    check_faults,
    fault_at,
)
from .senders import LOG, run_free, run_sync

PROG = "iwip-inject"
EXIT_NO_SYNC = 4              # --wait expired without a SYNC (like iwip-sim's peer timeouts)
WAIT_DEFAULT = 30.0           # [s] --wait: iwip-sim waits 10 s for the firmware, then SYNC 0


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
            print(f"{PROG}: warning: sensor-fault {a.fault}: --value is only used by 'offset'",
                  file=sys.stderr)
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
    segments: list[list[str]] = []
    cur: list[str] = []
    for tok in tokens:
        if tok == "+":
            segments.append(cur)
            cur = []
        else:
            cur.append(tok)
    segments.append(cur)
    terms: list[Any] = []
    faults: list[SensorFault] = []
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


# the package docstring is the tool's manual (already set: the package imports this module)
HELP: str = sys.modules[__package__ or "iwip_tools.inject"].__doc__ or ""
_DESCRIPTION = HELP.split("\n\n")[0].split(": ", 1)[1]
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
    add_dbc_argument(g)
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
    use_dbc(a.dbc)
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
        for s, handler in old.items():
            signal.signal(s, handler)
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
