"""Reading CAN logs for every tool: python-can's can.LogReader, with one-line
errors and tolerance of a log cut short mid-write.

    with open_log("run.blf") as log:
        for msg in log:          # can.Message, in file order
            ...
    if log.truncated:
        print(log.truncation)    # where the file stops and why

`open_log` raises ToolError (one line) for a missing file, a suffix python-can
cannot read, a file whose content is not in the format its suffix says, and
damage in the middle of a file. A file that simply stops early (a recording
killed mid-write, a disk that filled up, a copy cut short) is not an error:
every complete message is yielded, then `truncated` is set, `truncation` says
where the file stops, and `warn` (stderr by default) is called once.

How each format ends and how a cut is detected:

  .log .csv .trc  one message per line. python-can parses a cut last line as
                  garbage (.log/.csv raise ValueError, .trc logs a warning, or a
                  shortened line parses into a wrong frame). Here the text
                  readers only ever see complete lines: a last line without its
                  newline is dropped and reported. A cut exactly at a line end
                  cannot be told from a complete file (these formats have no
                  trailer).
  .asc            as above, and python-can's writer ends the file with
                  "End TriggerBlock": a file without it is reported truncated
                  (python-can itself silently skips a cut line).
  .blf            header + zlib containers. python-can reads a cut container
                  silently (deflate yields the intact prefix) and raises
                  struct.error on a cut object header or file header. Here reads
                  are watched for a short read (byte offset reported), and the
                  file size written in the header at a clean close is compared
                  with the real size (a killed writer leaves the 144-byte
                  placeholder). A file cut inside its 144-byte header yields
                  nothing and is reported truncated (a killed python-can BLF
                  writer often leaves an empty file: nothing was flushed).
  .gz of a text   the gzip stream has a trailer: python-can raises EOFError at
  format, .blf.gz a cut; here every complete line/object before it is yielded and
                  the cut reported (detected even at a line boundary).
  .mf4            written in one piece when the recording stops (asammdf):
                  a cut file cannot be read at all. Needs asammdf; without it a
                  one-line error says so. A file that has the MDF signature but
                  that asammdf rejects is reported truncated with no message.
  .db             SQLite (python-can's SqliteWriter). A damaged database that
                  still has the SQLite signature is reported truncated after the
                  rows that could be read.

python-can 4.6 reads compressed logs only as NAME.<fmt>.gz with exactly two
suffixes ("run.v2.log.gz" is refused); it has no reader for .txt.
"""
from __future__ import annotations

import gzip
import os
import pathlib
import re
import sqlite3
import struct
import sys
import zlib
from typing import Any

from .common import ToolError

# suffix -> human name; the formats python-can 4.6 can read back
READ_FORMATS = {
    ".log": "can-utils candump -L log",
    ".asc": "Vector ASC",
    ".blf": "Vector BLF",
    ".csv": "python-can CSV",
    ".trc": "PEAK TRC",
    ".mf4": "ASAM MDF4",
    ".db": "python-can SQLite",
}
TEXT_FORMATS = (".log", ".asc", ".csv", ".trc")
CSV_HEADER = "timestamp,arbitration_id,extended,remote,error,dlc,data"

_LOG_LINE = re.compile(r"^\(\s*\d+(\.\d*)?\)\s+\S+\s+[0-9A-Fa-f]{1,8}#")
_ASC_HEAD = re.compile(r"^(date\b|base\b|//|begin\s+triggerblock|(no\s+)?internal\s+events)",
                       re.IGNORECASE)
_ASC_KEYWORDS = ("date", "base", "//", "begin triggerblock", "internal events",
                 "no internal events")
_ASC_END = re.compile(r"^end\s+triggerblock\b", re.IGNORECASE)


def split_format(path: str) -> tuple[str, bool]:
    """(format suffix, compressed) of a log path the way python-can 4.6 sees it:
    the last suffix, or the one before a final .gz (then exactly two suffixes)."""
    p = pathlib.PurePath(path)
    suffixes = [s.lower() for s in p.suffixes]
    if not suffixes:
        raise ToolError(f"{path}: no file suffix: the log format is chosen by it "
                        f"({' '.join(READ_FORMATS)}, or .gz of one)")
    if suffixes[-1] == ".gz":
        if len(suffixes) != 2:
            raise ToolError(f"{path}: python-can reads and writes compressed logs only as "
                            f"NAME.<format>.gz with no other dot in NAME (e.g. run.log.gz)")
        return suffixes[-2], True
    return suffixes[-1], False


def _stderr_warning(text: str) -> None:
    print(f"warning: {text}", file=sys.stderr)


class _TextFeed:
    """Stands in for the text file of python-can's text readers (they iterate
    over it): hands them only complete lines, counts lines and bytes, and turns
    the end of a cut file into the LogFile's truncation."""

    def __init__(self, text_file, log: LogFile):
        self._text = text_file
        self._raw = text_file.buffer  # BufferedReader, or GzipFile for .gz
        self._enc = text_file.encoding or "utf-8"
        self._log = log
        self._pending: list[str] = []
        self._ended = False
        self.lineno = 0  # complete lines read so far
        self.offset = 0  # bytes (decompressed for .gz) of those lines
        self.line = ""  # the last line handed out
        self.last_nonblank = ""
        self._partial = b""  # an incomplete last line

    def _where(self) -> str:
        unit = "decompressed byte" if self._log.compressed else "byte"
        return f"{unit} {self.offset}, after line {self.lineno}"

    def _next_line(self) -> str | None:
        if self._ended:
            return None
        try:
            raw = self._raw.readline()
        except EOFError:
            self._ended = True
            self._log._cut(f"the compressed stream ends early ({self._where()}): "
                           f"the file was not closed or was cut")
            return None
        except (zlib.error, gzip.BadGzipFile, OSError) as e:
            self._ended = True
            if self.lineno == 0 and isinstance(e, gzip.BadGzipFile):
                raise ToolError(f"{self._log.path}: not a gzip file ({e})") from None
            raise ToolError(f"{self._log.path}: corrupt compressed data at {self._where()}: "
                            f"{e}") from None
        if not raw:
            self._ended = True
            return None
        if not raw.endswith(b"\n"):
            self._ended = True
            self._partial = raw
            self._log._cut(f"line {self.lineno + 1} is incomplete ({len(raw)} bytes without "
                           f"a newline at {self._where()}): the file was cut mid-write")
            return None
        try:
            s = raw.decode(self._enc)
        except UnicodeDecodeError as e:
            raise ToolError(f"{self._log.path}: not a text log: undecodable byte at byte "
                            f"{self.offset + e.start} (line {self.lineno + 1})") from None
        self.lineno += 1
        self.offset += len(raw)
        if s.endswith("\r\n"):
            s = s[:-2] + "\n"
        if s.strip():
            self.last_nonblank = s.strip()
        return s

    def first_nonblank(self) -> tuple[str | None, bool]:
        """Peek at the first non-blank line: (line, complete). Pushed back."""
        while True:
            s = self._next_line()
            if s is None:
                try:
                    return self._partial.decode(self._enc).strip(), False
                except UnicodeDecodeError:
                    raise ToolError(f"{self._log.path}: not a text log (undecodable bytes "
                                    f"in its first line)") from None
            self._pending.append(s)
            if s.strip():
                return s.strip(), True

    def __iter__(self):
        return self

    def __next__(self) -> str:
        if self._pending:
            self.line = self._pending.pop(0)
            return self.line
        s = self._next_line()
        if s is None:
            raise StopIteration
        self.line = s
        return s

    def readline(self) -> str:
        try:
            return next(self)
        except StopIteration:
            return ""

    def __bool__(self) -> bool:
        return True

    @property
    def closed(self) -> bool:
        return self._text.closed

    def close(self) -> None:
        self._text.close()


class _ByteFeed:
    """Stands in for the binary file of python-can's BLFReader: counts bytes and
    turns a short read (the end of a cut file) into the LogFile's truncation."""

    def __init__(self, f, log: LogFile, offset: int):
        self._f = f
        self._log = log
        self.offset = offset
        self._eof = False

    def read(self, n: int = -1) -> bytes:
        if n is None or n < 0:
            parts = []
            while True:
                chunk = self._read1(1 << 16)
                if not chunk:
                    break
                parts.append(chunk)
            data = b"".join(parts)
            self.offset += len(data)
            return data
        buf = bytearray()
        while len(buf) < n:  # piecewise: a cut .gz then still gives its intact prefix
            chunk = self._read1(n - len(buf))
            if not chunk:
                break
            buf += chunk
        if self._eof:
            self._log._cut(f"the compressed stream ends early, at decompressed byte "
                           f"{self.offset + len(buf)}" + (
                               f" inside the object at byte {self.offset}" if buf else ""))
        elif 0 < len(buf) < n:
            self._log._cut(f"the file stops at byte {self.offset + len(buf)}, inside an "
                           f"object ({len(buf)} of the {n} bytes wanted from byte "
                           f"{self.offset}): it was cut mid-write")
        self.offset += len(buf)
        return bytes(buf)

    def _read1(self, n: int) -> bytes:
        if self._eof:
            return b""
        try:
            read1 = getattr(self._f, "read1", None)
            return read1(n) if read1 else self._f.read(n)
        except EOFError:
            self._eof = True
            return b""
        except (zlib.error, OSError) as e:
            raise ToolError(f"{self._log.path}: corrupt compressed data after decompressed "
                            f"byte {self.offset}: {e}") from None

    def tell(self) -> int:
        return self.offset

    def seekable(self) -> bool:
        return False

    @property
    def closed(self) -> bool:
        return self._f.closed

    def close(self) -> None:
        self._f.close()


class LogFile:
    """An opened log: iterate it once for its can.Message objects.

    Attributes: path, format (".log" ...), compressed, reader (python-can's
    MessageReader), count (messages yielded), truncated (bool), truncation
    (where and why it stops, or None)."""

    def __init__(self, path: str, fmt: str, compressed: bool, warn):
        self.path = path
        self.format = fmt
        self.compressed = compressed
        self.reader: Any = None
        self.count = 0
        self.truncated = False
        self.truncation: str | None = None
        self._warn = warn
        self._feed: Any = None
        self._iterated = False
        self._blf_header_size = None

    # -- truncation bookkeeping ------------------------------------------------
    def _cut(self, why: str) -> None:
        if not self.truncated:
            self.truncated = True
            self.truncation = f"{self.path}: truncated: {why}"

    def _finish(self) -> None:
        if self.truncated and self._warn:
            self._warn(f"{self.truncation}; {self.count} complete messages read")

    # -- iteration ---------------------------------------------------------------
    def __iter__(self):
        if self._iterated:
            raise ToolError(f"{self.path}: a LogFile can be iterated only once; open it again")
        self._iterated = True
        return self._messages()

    def _messages(self):
        try:
            if self.reader is not None:
                yield from self._guarded()
            self._check_end()
        finally:
            self.close()
        self._finish()

    def _guarded(self):
        it = iter(self.reader)
        while True:
            try:
                msg = next(it)
            except StopIteration:
                return
            except ToolError:
                raise
            except sqlite3.DatabaseError as e:
                if self.count and not isinstance(e, sqlite3.OperationalError):
                    self._cut(f"the database is damaged after {self.count} rows ({e})")
                    return
                raise ToolError(f"{self.path}: not a python-can SQLite log ({e})") from None
            except Exception as e:  # noqa: BLE001 - python-can readers raise many kinds
                if self.truncated:  # the error is the cut's consequence
                    return
                raise ToolError(self._parse_error(e)) from None
            self.count += 1
            yield msg

    def _parse_error(self, e: Exception) -> str:
        what = READ_FORMATS.get(self.format, self.format)
        text = " ".join(str(e).split()) or type(e).__name__
        if isinstance(self._feed, _TextFeed):
            line = self._feed.line.strip()
            if len(line) > 60:
                line = line[:57] + "..."
            return (f"{self.path}: line {self._feed.lineno}: not a {what} record ({text}): "
                    f"{line!r}")
        if isinstance(self._feed, _ByteFeed):
            return f"{self.path}: damaged {what} file near byte {self._feed.offset}: {text}"
        return f"{self.path}: damaged {what} file: {text}"

    def _check_end(self) -> None:
        if self.truncated:
            return
        if self.format == ".asc" and isinstance(self._feed, _TextFeed):
            if not _ASC_END.match(self._feed.last_nonblank):
                self._cut(f"no 'End TriggerBlock' line at the end (stops after line "
                          f"{self._feed.lineno}, byte {self._feed.offset}): the recording "
                          f"did not close the file")
        elif self.format == ".blf" and isinstance(self._feed, _ByteFeed):
            declared = getattr(self.reader, "file_size", None)
            if declared is not None and declared != self._feed.offset:
                self._cut(f"the file header says {declared} bytes, the file has "
                          f"{self._feed.offset}: the recording did not close the file "
                          f"(complete objects up to there were read)")

    def close(self) -> None:
        if self.reader is not None:
            try:
                self.reader.stop()
            except Exception:  # noqa: BLE001 - closing twice, or a reader already stopped
                pass

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
        return False


def _read_head(path: str, n: int, compressed: bool) -> bytes:
    try:
        if compressed:
            with gzip.open(path, "rb") as f:
                return f.read(n)
        with open(path, "rb") as f:
            return f.read(n)
    except (EOFError, OSError, zlib.error):
        return b""


def _check_text_start(log: LogFile, feed: _TextFeed) -> None:
    line, complete = feed.first_nonblank()
    fmt, path = log.format, log.path
    what = READ_FORMATS[fmt]
    if not line:
        # .asc and .csv writers write their header when they open the file; a
        # .trc writer only with its first frame, a .log has none
        if fmt in (".asc", ".csv") or (fmt == ".trc" and feed.offset):
            log._cut("the file has no header: the recording wrote nothing before it stopped")
        return
    shown = line if len(line) <= 60 else line[:57] + "..."
    if fmt == ".log":
        ok = bool(_LOG_LINE.match(line)) if complete else line.startswith("(")
    elif fmt == ".asc":
        low = line.lower()
        ok = bool(_ASC_HEAD.match(line)) if complete else any(
            k.startswith(low) or low.startswith(k) for k in _ASC_KEYWORDS)
    elif fmt == ".csv":
        ok = line == CSV_HEADER if complete else CSV_HEADER.startswith(line)
    else:  # .trc: PEAK's header lines are comments
        ok = line.startswith(";")
    if not ok:
        raise ToolError(f"{path}: not a {what} file: it starts with {shown!r}")


def open_log(path: str, *, warn=_stderr_warning, **reader_kwargs) -> LogFile:
    """Open a CAN log through can.LogReader (format from the suffix).

    Returns a LogFile to iterate once. Raises ToolError with one line for a
    missing/unreadable file, an unsupported suffix or a file in the wrong
    format; a truncated file yields its complete messages, then sets
    `truncated`/`truncation` and calls warn(text) (None: stay silent).
    reader_kwargs go to python-can's reader (not for .gz: python-can drops them)."""
    import can  # noqa: F401 - imported here: it takes a while

    fmt, compressed = split_format(path)
    if fmt not in READ_FORMATS:
        extra = " (.txt is its Printer's output, write-only)" if fmt == ".txt" else ""
        raise ToolError(f"{path}: python-can cannot read {fmt} logs{extra}; readable: "
                        f"{' '.join(READ_FORMATS)} and .gz of them")
    if not os.path.exists(path):
        raise ToolError(f"{path}: no such file")
    if os.path.isdir(path):
        raise ToolError(f"{path}: is a directory, not a log file")
    if not os.access(path, os.R_OK):
        raise ToolError(f"{path}: permission denied")
    log = LogFile(path, fmt, compressed, warn)

    if fmt == ".mf4":
        return _open_mf4(log, reader_kwargs)
    if fmt == ".db":
        return _open_db(log, reader_kwargs)
    if compressed:
        head = _read_head(path, 2, False)
        if head and head != b"\x1f\x8b"[:len(head)]:
            raise ToolError(f"{path}: not a gzip file (it does not start with the gzip "
                            f"signature)")
    try:
        reader: Any = can.LogReader(path, **reader_kwargs)
    except struct.error:
        # BLFReader reads its file header in __init__: the file is shorter than it
        head = _read_head(path, 4, compressed)
        if head == b"LOGG"[:len(head)]:
            log._cut(f"the file ends inside the BLF file header "
                     f"({os.path.getsize(path)} bytes on disk)")
            return log
        raise ToolError(f"{path}: not a {READ_FORMATS[fmt]} file") from None
    except EOFError:
        log._cut("the compressed stream ends inside the BLF file header")
        return log
    except (OSError, ValueError, zlib.error) as e:
        text = e.strerror if isinstance(e, OSError) and e.strerror else str(e)
        raise ToolError(f"{path}: cannot read: {' '.join(text.split())}") from None
    except Exception as e:  # noqa: BLE001 - e.g. BLFParseError
        name = type(e).__name__
        raise ToolError(f"{path}: not a {READ_FORMATS[fmt]} file ({name}: {e})") from None
    log.reader = reader

    if fmt in TEXT_FORMATS:
        feed = _TextFeed(reader.file, log)
        reader.file = feed
        log._feed = feed
        try:
            _check_text_start(log, feed)
        except ToolError:
            log.close()
            raise
    elif fmt == ".blf":
        try:
            start = reader.file.tell()
        except (OSError, ValueError):
            start = 144
        log._feed = reader.file = _ByteFeed(reader.file, log, start)
    return log


def _open_mf4(log: LogFile, kwargs) -> LogFile:
    import can

    if log.compressed:
        raise ToolError(f"{log.path}: python-can cannot read gzip-compressed MF4 "
                        f"(it cannot write it either); gunzip it first")
    try:
        import asammdf  # noqa: F401
    except ImportError:
        raise ToolError(f"{log.path}: reading .mf4 needs the asammdf package, which is not "
                        f"installed (pip install asammdf)") from None
    head = _read_head(log.path, 8, False)
    hook = sys.unraisablehook
    sys.unraisablehook = lambda *_: None  # asammdf's __del__ complains about its own failure
    try:
        log.reader = can.LogReader(log.path, **kwargs)
    except Exception as e:  # noqa: BLE001 - asammdf raises many kinds
        text = " ".join(str(e).split())[:160] or type(e).__name__
        if head.startswith(b"MDF ") or head == b"MDF "[:len(head)]:
            log._cut(f"asammdf cannot read it ({text}); MF4 is written in one piece when "
                     f"the recording stops, so a cut file holds no readable message")
            log.reader = None
            return log
        raise ToolError(f"{log.path}: not an MF4 file ({text})") from None
    finally:
        import gc

        gc.collect()
        sys.unraisablehook = hook
    return log


def _open_db(log: LogFile, kwargs) -> LogFile:
    import can

    if log.compressed:
        raise ToolError(f"{log.path}: python-can cannot read gzip-compressed SQLite logs")
    head = _read_head(log.path, 16, False)
    if head and head != b"SQLite format 3\x00"[:len(head)]:
        raise ToolError(f"{log.path}: not a SQLite database")
    if len(head) < 16:
        log._cut("the file ends inside the SQLite header")
        return log
    try:
        log.reader = can.LogReader(log.path, **kwargs)
    except sqlite3.Error as e:
        raise ToolError(f"{log.path}: cannot open the SQLite log ({e})") from None
    return log
