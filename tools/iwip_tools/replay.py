"""iwip-replay: play a CAN log back onto a bus, with its original timing.

The log is read with python-can's can.LogReader (through logio.open_log: any
format python-can reads, .gz too; a truncated log is replayed up to its last
complete frame, with a warning) and paced by can.MessageSync, as can.player
does. --fast sends as fast as the bus takes frames (MessageSync without
timestamps, --gap between frames). --ids keeps only some frames, e.g.
`--ids 0x110` to drive the firmware with recorded encoder samples; --skip
starts S seconds into the log (can.player's --skip, shortening long silences,
is --max-gap here). Error frames are not sent unless --error-frames.
Ctrl-C or SIGTERM stops the replay; the frames sent so far are counted.
Once on the bus it prints 'iwip-replay: ready on CHANNEL' on stderr (also with
--quiet).

exit status (docs/exit-status.md): 0 done (also stopped by Ctrl-C / SIGTERM),
2 usage error or a log that cannot be read (also one damaged mid-way, after
the count of what was sent), 3 the bus: cannot be opened (no SocketCAN, no such
interface, the interface down) or a send failed (one line on stderr with the
count sent, no summary).
"""
from __future__ import annotations

import argparse
import collections
import errno
import signal
import sys
import threading
import time
from typing import Any

from .common import (
    EXIT_BUS,
    Parser,
    ToolError,
    add_bus_arguments,
    announce_ready,
    load_dbc,
    open_bus,
    run_main,
)

PROG = "iwip-replay"


class _Stop(Exception):
    """Raised from the signal handler to leave MessageSync's sleep."""


def parse_ids(values, dbc=None) -> set[int]:
    """--ids: hex ids (0x110 or 110, as can-utils) or DBC message names,
    separated by commas or given several times."""
    names = {m.name.lower(): m.frame_id for m in dbc.messages} if dbc is not None else {}
    out = set()
    for v in values:
        for tok in v.replace(",", " ").split():
            if tok.lower() in names:
                out.add(names[tok.lower()])
                continue
            try:
                out.add(int(tok, 16))
            except ValueError:
                raise ToolError(f"--ids: {tok!r} is neither a hex CAN id nor a DBC "
                                f"message name") from None
    return out


def select(messages, *, ids: set[int] | None = None, skip: float = 0.0,
           error_frames: bool = False):
    """The frames of a log to replay: drop error frames (unless asked), frames
    in the first `skip` seconds, and frames whose id is not in `ids`."""
    t_start = None
    for msg in messages:
        if t_start is None:
            t_start = msg.timestamp
        if msg.is_error_frame and not error_frames:
            continue
        if skip and msg.timestamp - t_start < skip:
            continue
        if ids is not None and (msg.is_error_frame or msg.arbitration_id not in ids):
            continue
        yield msg


def _send(bus, msg, retry_s: float = 1.0) -> None:
    """bus.send, retrying while the interface's queue is full (ENOBUFS)."""
    import can

    t_give_up = None
    while True:
        try:
            bus.send(msg, timeout=retry_s)
            return
        except can.CanOperationError as e:
            code = getattr(e, "error_code", None)
            if code not in (errno.ENOBUFS, errno.EAGAIN) and "buffer" not in str(e).lower():
                raise
            now = time.monotonic()
            t_give_up = t_give_up or now + retry_s
            if now > t_give_up:
                raise
            time.sleep(0.001)


def _parser() -> argparse.ArgumentParser:
    p = Parser(prog=PROG, description=__doc__.split("\n\n")[0],
                                formatter_class=argparse.RawDescriptionHelpFormatter,
                                epilog="\n\n".join(__doc__.split("\n\n")[1:]).rstrip() +
                                "\n\nexample: iwip-replay "
                                "run.blf -i socketcan -c vcan0 --ids 0x110 --loop 3")
    p.add_argument("logfile", help="CAN log (.log .asc .blf .csv .trc .db .mf4, or .gz)")
    p.add_argument("--fast", action="store_true",
                   help="ignore the timestamps: send as fast as possible")
    p.add_argument("--gap", type=float, default=0.0, metavar="S",
                   help="with --fast: at least S seconds between frames (default 0)")
    p.add_argument("--loop", type=int, default=1, metavar="N",
                   help="play the log N times (0 = until stopped; default 1)")
    p.add_argument("--ids", action="append", default=[], metavar="ID[,ID...]",
                   help="replay only these ids (hex, e.g. 0x110,0x111, or DBC message names)")
    p.add_argument("--skip", type=float, default=0.0, metavar="S",
                   help="start S seconds after the log's first frame")
    p.add_argument("--max-gap", type=float, default=None, metavar="S",
                   help="shorten silences longer than S seconds to S (can.MessageSync's skip;"
                        " default: keep them)")
    p.add_argument("--error-frames", action="store_true", help="also send error frames")
    p.add_argument("--quiet", action="store_true", help="only the one-line total at exit")
    add_bus_arguments(p)
    return p


def run(argv=None, *, stop: threading.Event | None = None, out=None) -> int:
    """The tool without run_main (raises ToolError); `stop` ends it like SIGTERM."""
    import can

    from .log import format_counts
    from .logio import open_log

    a = _parser().parse_args(argv)
    out = out or sys.stdout
    if a.loop < 0:
        raise ToolError("--loop must be >= 0")
    if a.skip < 0 or a.gap < 0 or (a.max_gap is not None and a.max_gap <= 0):
        raise ToolError("--skip and --gap must be >= 0, --max-gap > 0")
    dbc = load_dbc()
    ids = parse_ids(a.ids, dbc) if a.ids else None
    warnings: list[str] = []
    first = open_log(a.logfile, warn=warnings.append)  # errors before the bus is opened
    stop = stop or threading.Event()
    state = {"in_send": False}
    old = {}
    if threading.current_thread() is threading.main_thread():
        def on_signal(signum, _frame):
            stop.set()
            if not state["in_send"]:
                raise _Stop

        for s in (signal.SIGINT, signal.SIGTERM):
            old[s] = signal.signal(s, on_signal)
    counts: collections.Counter = collections.Counter()
    loops = 0
    reason = "done"
    t0 = time.monotonic()
    try:
        try:
            bus = open_bus(a)
        except BaseException:
            first.close()
            raise
        try:
            if not a.quiet:
                print(f"{PROG}: replaying {a.logfile} onto {bus.channel_info}"
                      f"{' as fast as possible' if a.fast else ''}; Ctrl-C to stop",
                      file=sys.stderr, flush=True)
            announce_ready(PROG, bus)
            log: Any = first
            while not stop.is_set() and (a.loop == 0 or loops < a.loop):
                if log is None:
                    log = open_log(a.logfile, warn=None)
                sync = can.MessageSync(
                    select(log, ids=ids, skip=a.skip, error_frames=a.error_frames),
                    timestamps=not a.fast, gap=a.gap,
                    skip=a.max_gap if a.max_gap is not None else float("inf"))
                sent_this_loop = 0
                for msg in sync:
                    if stop.is_set():
                        break
                    msg.channel = None  # the bus's own channel, not the recorded one
                    state["in_send"] = True
                    _send(bus, msg)
                    counts[(msg.arbitration_id, msg.is_extended_id)] += 1
                    state["in_send"] = False
                    sent_this_loop += 1
                    if stop.is_set():
                        break
                log.close()
                log = None
                loops += 1
                if sent_this_loop == 0 and a.loop == 0:
                    break  # nothing to send: do not spin forever
        except _Stop:
            pass
        except (can.CanError, OSError) as e:
            reason = f"bus error: {' '.join(str(e).split()) or type(e).__name__}"
        except ToolError as e:  # the log turned out damaged mid-way: still report the count
            reason = f"error: {e}"
        finally:
            state["in_send"] = True  # no _Stop from here on
            if log is not None:
                log.close()
            bus.shutdown()
    except _Stop:
        pass
    finally:
        for s, h in old.items():
            signal.signal(s, h)
    elapsed = time.monotonic() - t0
    if stop.is_set() and reason == "done":
        reason = "stopped"
    total = sum(counts.values())
    for w in warnings[:1]:
        print(f"{PROG}: warning: {w}", file=sys.stderr)
    if reason.startswith("bus error"):
        # not a summary: what was sent, and why it stopped, in one line
        print(f"{PROG}: {reason} (after {total} frames, in loop {loops + 1} of {a.logfile})",
              file=sys.stderr)
        return EXIT_BUS
    if reason == "stopped":
        how = f"stopped in loop {loops + 1} of {a.logfile}"
    else:
        how = f"{loops} loop{'s' if loops != 1 else ''} of {a.logfile}"
    print(f"{PROG}: sent {total} frames in {elapsed:.2f} s ({how})", file=out)
    if not a.quiet and counts:
        for line in format_counts(counts, dbc):
            print(line, file=out)
    out.flush()
    if reason.startswith("error: "):
        raise ToolError(reason[len("error: "):])
    return 0


def main(argv=None) -> int:
    return run_main(PROG, run, argv)


if __name__ == "__main__":
    sys.exit(main())
