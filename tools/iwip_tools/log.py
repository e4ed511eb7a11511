"""iwip-log: record the CAN bus to a log file with python-can's can.Logger.

The format follows the output file's suffix, as can.Logger decides it:
  .log  can-utils candump -L        .asc  Vector ASC      .blf  Vector BLF
  .csv  python-can CSV              .trc  PEAK TRC        .db   python-can SQLite
  .mf4  ASAM MDF4 (needs asammdf)   .txt  python-can's printer (cannot be read back)
  .log.gz .asc.gz .csv.gz .trc.gz .txt.gz: gzip-compressed (python-can 4.6 cannot
  gzip .blf .mf4 .db, and wants exactly two suffixes: run.log.gz, not run.v2.log.gz).
--max-bytes N rotates with can.SizedRotatingLogger (.log .asc .blf .csv .txt only):
once the file reaches N bytes it is renamed NAME_<date>T<time>_#NNN<suffix> and a
new NAME<suffix> is started, so the base name always holds the newest frames.

--decoded FILE.csv (or .csv.gz) also writes every frame of the DBC decoded to
physical values, one row per frame in a wide layout:
    timestamp,id,message,<every DBC signal, message by message in DBC order>
with only that message's signal columns filled (numbers in DBC units, enums as
numbers). Frames not in the DBC (or that do not decode) are counted, not written.

Frames are read by a tight bus.recv() loop in the main thread (in the vcan
guest 3 270 frames/s to .log and 2 650 to .blf, against 2 690 and 2 490 with
can.Notifier's extra thread); on SocketCAN the socket receive buffer is first
enlarged (SO_RCVBUFFORCE as root, else up to net.core.rmem_max; with the
default 208 KiB a 70 000-90 000 frames/s burst lost 97 % of its frames, with
256 MiB none) so that a lockstep SIL burst waits in the kernel instead of being dropped.
Ctrl-C, SIGTERM, --duration or a failing bus stop the recording: every frame
already queued is still written (a second Ctrl-C drops them), the file(s) are
flushed and closed, the frame count per id is printed. .mf4 is written only at
the stop (python-can/asammdf): a killed recording leaves no MF4 data; the other
formats keep what was flushed. Put OUTFILE before --filter (that option takes
several values). Once on the bus it prints 'iwip-log: ready on CHANNEL' on
stderr (also with --quiet).

exit status (docs/exit-status.md): 0 recorded (stopped by Ctrl-C, SIGTERM or
--duration), 2 usage error or an output name python-can cannot write, 3 the
bus (cannot be opened: no SocketCAN, no such interface, the interface down; or
a receive failed mid-recording, e.g. the interface went down) or the disk
(the log cannot be written or closed); 3: what was recorded is kept and
counted, one line on stderr says why it stopped.
"""
from __future__ import annotations

import argparse
import collections
import gzip
import math
import os
import signal
import sys
import threading
import time
from collections.abc import Callable
from typing import Any

from .common import (
    EXIT_BUS,
    EXIT_IO,
    Parser,
    ToolError,
    add_bus_arguments,
    announce_ready,
    load_dbc,
    open_bus,
    run_main,
)
from .logio import READ_FORMATS

PROG = "iwip-log"

# suffix -> python-can writer, as can.Logger maps them (python-can 4.6): the
# formats it reads back (logio.READ_FORMATS), plus a print-only text format
WRITE_FORMATS = {**READ_FORMATS, ".txt": "python-can printer text"}
NO_GZIP = (".blf", ".mf4", ".db")  # python-can 4.6: "incompatible with gzip"
ROTATING = (".log", ".asc", ".blf", ".csv", ".txt")  # SizedRotatingLogger._supported_formats
RCVBUF_WANTED = 256 << 20
RCVBUF_WARN = 8 << 20
DRAIN_QUIET_S = 0.05  # the queue counts as drained after this long without a frame


def output_format(path: str, rotating: bool = False) -> tuple[str, bool]:
    """Check that python-can can write `path` (and rotate it); (suffix, gz)."""
    from .logio import split_format

    fmt, gz = split_format(path)
    if fmt not in WRITE_FORMATS:
        raise ToolError(f"{path}: python-can cannot write {fmt} logs; use one of "
                        f"{' '.join(WRITE_FORMATS)} (or .gz of a text format)")
    if gz and fmt in NO_GZIP:
        raise ToolError(f"{path}: python-can cannot gzip {fmt} logs (only "
                        f"{' '.join(f for f in WRITE_FORMATS if f not in NO_GZIP)})")
    if fmt == ".mf4":
        try:
            import asammdf  # noqa: F401
        except ImportError:
            raise ToolError(f"{path}: writing .mf4 needs the asammdf package, which is not "
                            f"installed (pip install asammdf)") from None
    if rotating and (gz or fmt not in ROTATING):
        raise ToolError(f"{path}: --max-bytes (can.SizedRotatingLogger) supports only "
                        f"{' '.join(ROTATING)} without .gz")
    return fmt, gz


def grow_rcvbuf(bus, size: int = RCVBUF_WANTED) -> int | None:
    """Enlarge a SocketCAN bus's socket receive buffer (the idea of sil.py's
    _grow_rcvbuf): SO_RCVBUFFORCE (root, CAP_NET_ADMIN) or else SO_RCVBUF, which
    the kernel caps at net.core.rmem_max. Returns the size the kernel reports
    (it doubles the request for its bookkeeping), None for other interfaces."""
    import socket

    sock = getattr(bus, "socket", None)
    if sock is None or not hasattr(sock, "setsockopt"):
        return None
    for opt in (getattr(socket, "SO_RCVBUFFORCE", 33), socket.SO_RCVBUF):
        try:
            sock.setsockopt(socket.SOL_SOCKET, opt, size)
            break
        except OSError:
            continue
    try:
        return sock.getsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF)
    except OSError:
        return None


class _BusFailed(Exception):
    """bus.recv raised: the interface went down or reported an error."""


class DecodedCsv:
    """The --decoded CSV: one row per DBC frame, wide layout (see module doc)."""

    def __init__(self, path: str, dbc):
        self.path = path
        names = [s.name for m in dbc.messages for s in m.signals]
        dup = {n for n in names if names.count(n) > 1}
        self.columns = ["timestamp", "id", "message"]
        self._by_id = {}
        for m in dbc.messages:
            start = len(self.columns) - 3
            sigs = []
            for s in m.signals:
                self.columns.append(f"{m.name}.{s.name}" if s.name in dup else s.name)
                sigs.append((s.name, _decimals(s)))
            self._by_id[m.frame_id] = (m, sigs, start)
        n = len(self.columns) - 3
        self._pads = {fid: ("," * start, "," * (n - start - len(sigs)))
                      for fid, (m, sigs, start) in self._by_id.items()}
        self.rows = 0
        self.unknown: collections.Counter = collections.Counter()  # not in the DBC
        self.bad: collections.Counter = collections.Counter()  # in the DBC, does not decode
        try:
            if path.lower().endswith(".gz"):
                self._f = gzip.open(path, "wt", encoding="utf-8", newline="\n")
            else:
                self._f = open(path, "w", encoding="utf-8", newline="\n")
        except OSError as e:
            raise ToolError(f"{path}: cannot create: {e.strerror or e}") from None
        self._f.write(",".join(self.columns) + "\n")

    def add(self, msg) -> None:
        if msg.is_error_frame or msg.is_remote_frame:
            return
        entry = None if msg.is_extended_id else self._by_id.get(msg.arbitration_id)
        if entry is None:
            self.unknown[(msg.arbitration_id, msg.is_extended_id)] += 1
            return
        m, sigs, _ = entry
        try:
            values = m.decode(bytes(msg.data), decode_choices=False)
        except Exception:  # noqa: BLE001 - wrong length or bad bits: counted
            self.bad[msg.arbitration_id] += 1
            return
        lead, trail = self._pads[msg.arbitration_id]
        cells = []
        for name, dec in sigs:
            v = values.get(name, "")
            if isinstance(v, float):
                v = repr(round(v, dec)) if dec is not None else repr(v)
            cells.append(str(v))
        self._f.write(f"{msg.timestamp:.6f},0x{msg.arbitration_id:03X},{m.name},"
                      f"{lead}{','.join(cells)}{trail}\n")
        self.rows += 1

    def close(self) -> None:
        if not self._f.closed:
            self._f.close()


def _decimals(sig) -> int | None:
    """Decimals that keep a signal's resolution (1e-8 -> 8, 0.002 -> 4, 2^-15 -> 6)."""
    scale = abs(float(sig.scale or 1.0))
    if scale >= 1 and float(scale).is_integer() and float(sig.offset or 0).is_integer():
        return None
    d = math.ceil(-math.log10(scale))
    if not math.isclose(10.0 ** -d, scale, rel_tol=1e-9):
        d += 1
    return max(d, 0)


class Recorder:
    """The bus log (can.Logger or can.SizedRotatingLogger), optional decoded
    CSV, and per-id counts."""

    def __init__(self, path: str, *, max_bytes: int = 0, decoded: str | None = None,
                 dbc=None):
        import can

        self.path = path
        self.format, self.compressed = output_format(path, rotating=max_bytes > 0)
        self.counts: collections.Counter = collections.Counter()  # (id, extended) -> n
        self.error_frames = 0
        self.rotated: list[str] = []
        self.decoder = None
        self.close_error: str | None = None
        self.on_drain_note: Callable[[], None] | None = None  # called once if draining takes more than 1 s
        d = os.path.dirname(os.path.abspath(path))
        if not os.path.isdir(d):
            raise ToolError(f"{path}: directory {d} does not exist")
        try:
            if max_bytes > 0:
                self.writer: Any = can.SizedRotatingLogger(path, max_bytes=max_bytes)
                self.writer.rotator = self._rotate
            else:
                self.writer = can.Logger(path)
        except (OSError, ValueError, NotImplementedError, TypeError) as e:
            text = e.strerror if isinstance(e, OSError) and e.strerror else str(e)
            raise ToolError(f"{path}: cannot create the log: {text}") from None
        if decoded:
            try:
                self.decoder = DecodedCsv(decoded, dbc if dbc is not None else load_dbc())
            except BaseException:
                self.writer.stop()
                raise
        self._closed = False

    def _rotate(self, source: str | os.PathLike[str], dest: str | os.PathLike[str]) -> None:
        if os.path.exists(source):
            os.rename(source, dest)
            self.rotated.append(os.fspath(dest))

    @property
    def files(self) -> list[str]:
        """Every file written, oldest frames first (the base name is the newest)."""
        return [*self.rotated, self.path]

    @property
    def total(self) -> int:
        return sum(self.counts.values())

    def on_message(self, msg) -> None:
        self.writer.on_message_received(msg)
        if msg.is_error_frame:
            self.error_frames += 1
        else:
            self.counts[(msg.arbitration_id, msg.is_extended_id)] += 1
        if self.decoder is not None:
            self.decoder.add(msg)

    def run(self, bus, *, duration: float | None = None, stop: threading.Event | None = None,
            abort: threading.Event | None = None, poll: float = 0.1) -> str:
        """Record until `stop` is set, `duration` s have passed or the bus fails,
        then drain what the bus has queued (unless `abort` gets set). Returns
        why it stopped: "stopped", "duration", "bus error: ..." or "write
        error: ..." (the files stay open: call close())."""
        import can

        stop = stop or threading.Event()
        on_message = self.on_message
        deadline = None if duration is None else time.monotonic() + duration

        def recv(timeout):
            try:
                return bus.recv(timeout)
            except (can.CanError, OSError, ValueError) as e:
                raise _BusFailed(" ".join(str(e).split()) or type(e).__name__) from None

        reason = "stopped"
        try:
            while not stop.is_set():
                if deadline is not None:
                    left = deadline - time.monotonic()
                    if left <= 0:
                        reason = "duration"
                        break
                    msg = recv(min(poll, left))
                else:
                    msg = recv(poll)
                if msg is not None:
                    on_message(msg)
            self._drain(recv, abort)
        except _BusFailed as e:
            reason = f"bus error: {e}"
            # SocketCAN reports an error once per event (ENETDOWN, then ENODEV when
            # the interface goes away): the frames queued before it are still there
            errors = 0
            while errors < 3:
                before = self.total + self.error_frames
                try:
                    self._drain(recv, abort, after_stop=False)
                    break
                except _BusFailed:
                    errors = 0 if self.total + self.error_frames > before else errors + 1
                except OSError:
                    break
        except OSError as e:  # the writer: disk full, file system gone ...
            reason = f"write error: {e.strerror or e}"
        return reason

    def _drain(self, recv, abort, after_stop: bool = True) -> None:
        """Log what the bus still has queued: every frame received before the
        stop, however long that takes (a second Ctrl-C/SIGTERM sets `abort`).
        Not recv(0): with software filters (e.g. the virtual bus) python-can's
        recv(0) returns None at the first frame the filters reject."""
        stop_wall = time.time()
        t_note = time.monotonic() + 1.0
        while abort is None or not abort.is_set():
            msg = recv(DRAIN_QUIET_S)
            if msg is None:
                return
            self.on_message(msg)
            if after_stop and msg.timestamp > stop_wall + 0.05:
                return  # traffic that came after the stop: enough
            if self.on_drain_note is not None and time.monotonic() > t_note:
                self.on_drain_note()
                t_note = float("inf")

    def close(self) -> None:
        """Flush and close every file; a failure is kept in close_error."""
        if self._closed:
            return
        self._closed = True
        for f in (self.writer.stop, self.decoder.close if self.decoder else None):
            if f is None:
                continue
            try:
                f()
            except (OSError, ValueError) as e:
                text = e.strerror if isinstance(e, OSError) and e.strerror else str(e)
                self.close_error = self.close_error or f"cannot close the log: {text}"


def id_label(arbitration_id: int, extended: bool) -> str:
    return f"0x{arbitration_id:08X}" if extended else f"0x{arbitration_id:03X}"


def format_counts(counts, dbc=None, total_label: str = "total") -> list[str]:
    """Lines 'ID  NAME  COUNT' sorted by id (extended after standard), then the total.
    counts: {(id, extended): n} or {id: n}; NAME from the DBC, '-' if not in it."""
    names = {m.frame_id: m.name for m in dbc.messages} if dbc is not None else {}
    rows = []
    for key, n in counts.items():
        fid, ext = key if isinstance(key, tuple) else (key, key > 0x7FF)
        rows.append((ext, fid, id_label(fid, ext), "-" if ext else names.get(fid, "-"), n))
    rows.sort()
    w = max([len(r[3]) for r in rows] + [7])
    out = [f"{'id':<10} {'message':<{w}} {'frames':>8}"]
    out += [f"{label:<10} {name:<{w}} {n:>8}" for _, _, label, name, n in rows]
    out.append(f"{total_label:<{w + 11}} {sum(counts.values()):>8}")
    return out


def _parser() -> argparse.ArgumentParser:
    p = Parser(
        prog=PROG, description=__doc__.split("\n\n")[0],
        formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog="\n\n".join(__doc__.split("\n\n")[1:]) + "\n\nexample: iwip-log -i socketcan "
               "-c vcan0 run.blf --duration 60 --decoded run.csv")
    p.add_argument("outfile", help="log file; its suffix chooses the format")
    p.add_argument("--max-bytes", type=int, default=0, metavar="N",
                   help="rotate the log when it reaches N bytes (can.SizedRotatingLogger)")
    p.add_argument("--duration", type=float, metavar="S", help="stop after S seconds")
    p.add_argument("--decoded", metavar="FILE.csv",
                   help="also write the DBC frames decoded to physical values (wide CSV)")
    p.add_argument("--quiet", action="store_true",
                   help="no start banner and no per-id table: only the one-line total")
    add_bus_arguments(p, filter_arg=True)
    return p


def run(argv=None, *, stop: threading.Event | None = None,
        ready: threading.Event | None = None, out=None) -> int:
    """The tool without run_main: raises ToolError. `stop` (an Event) ends the
    recording like SIGTERM does; `ready` is set once the bus and files are open."""
    stop = stop or threading.Event()
    abort = threading.Event()
    old = {}
    if threading.current_thread() is threading.main_thread():
        def on_signal(signum, _frame):  # first thing: a SIGTERM now still closes cleanly
            if stop.is_set():
                abort.set()  # a second one: drop what is still queued
            stop.set()

        for s in (signal.SIGINT, signal.SIGTERM):
            old[s] = signal.signal(s, on_signal)
    try:
        return _record(argv, stop, abort, ready, out or sys.stdout)
    finally:
        for s, h in old.items():
            signal.signal(s, h)


def _record(argv, stop: threading.Event, abort: threading.Event, ready, out) -> int:
    a = _parser().parse_args(argv)
    if a.max_bytes < 0:
        raise ToolError("--max-bytes must be >= 0")
    if a.duration is not None and not a.duration > 0:
        raise ToolError("--duration must be > 0")
    output_format(a.outfile, rotating=a.max_bytes > 0)  # before the bus: fail fast
    if a.decoded and os.path.abspath(a.decoded) == os.path.abspath(a.outfile):
        raise ToolError("--decoded must name another file than the log")
    dbc = load_dbc()
    bus = open_bus(a)
    try:
        rcvbuf = grow_rcvbuf(bus)
        rec = Recorder(a.outfile, max_bytes=a.max_bytes, decoded=a.decoded, dbc=dbc)
        try:
            if not a.quiet:
                extra = f"; socket receive buffer {rcvbuf >> 10} KiB" if rcvbuf else ""
                print(f"{PROG}: recording {bus.channel_info} to {a.outfile} "
                      f"({WRITE_FORMATS[rec.format]}{', gzip' if rec.compressed else ''})"
                      f"{extra}; Ctrl-C to stop", file=sys.stderr, flush=True)
            if rcvbuf is not None and rcvbuf < RCVBUF_WARN:
                print(f"{PROG}: warning: the socket receive buffer is only {rcvbuf >> 10} "
                      f"KiB (not root, and net.core.rmem_max is low): a burst can drop "
                      f"frames", file=sys.stderr)
            announce_ready(PROG, bus)
            if not a.quiet:
                rec.on_drain_note = lambda: print(
                    f"{PROG}: writing the frames still queued in the socket (Ctrl-C again "
                    f"to drop them)", file=sys.stderr, flush=True)
            t0 = time.monotonic()
            if ready is not None:
                ready.set()
            reason = rec.run(bus, duration=a.duration, stop=stop, abort=abort)
            elapsed = time.monotonic() - t0
        finally:
            rec.close()
    finally:
        bus.shutdown()
    _summary(a, rec, dbc, elapsed, out)
    if rec.close_error and not reason.startswith("write error"):
        reason = f"write error: {rec.close_error}"
    if reason.startswith(("bus error", "write error")):
        print(f"{PROG}: {reason}; stopped after {rec.total} frames, the log is closed",
              file=sys.stderr)
        return EXIT_BUS if reason.startswith("bus error") else EXIT_IO
    return 0


def _summary(a, rec: Recorder, dbc, elapsed: float, out) -> None:
    files = rec.files
    where = files[0] if len(files) == 1 else f"{len(files)} files ({', '.join(files)})"
    print(f"{PROG}: {rec.total} frames in {elapsed:.2f} s to {where}"
          + (f"; {rec.error_frames} error frames" if rec.error_frames else ""), file=out)
    if not a.quiet:
        for line in format_counts(rec.counts, dbc):
            print(line, file=out)
    d = rec.decoder
    if d is not None:
        text = f"{PROG}: decoded {d.rows} frames to {d.path}"
        if d.unknown:
            ids = " ".join(id_label(i, e) for i, e in sorted(d.unknown))
            text += f"; {sum(d.unknown.values())} frames not in the DBC ({ids})"
        if d.bad:
            ids = " ".join(f"0x{i:03X}" for i in sorted(d.bad))
            text += f"; {sum(d.bad.values())} frames that do not decode ({ids})"
        print(text, file=out)
    out.flush()


def main(argv=None) -> int:
    return run_main(PROG, run, argv)


if __name__ == "__main__":
    sys.exit(main())
