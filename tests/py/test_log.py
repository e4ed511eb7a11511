"""iwip-log, iwip-replay and logio.open_log on python-can's virtual bus.

Run with PYTHONPATH=tools. No SocketCAN needed: the logger and the replayer
run in this process (their run() with a stop event) or as subprocesses that
carry their own traffic generator (the virtual bus is per process)."""
import collections
import csv
import gzip
import importlib.util
import io
import os
import random
import re
import signal
import subprocess
import sys
import threading
import time

import can
import cantools
import pytest

from conftest import ROOT

from iwip_tools import log as iwlog
from iwip_tools import replay as iwreplay
from iwip_tools.common import DBC_PATH, ToolError
from iwip_tools.logio import open_log

DB = cantools.database.load_file(DBC_PATH)
DBC_IDS = [m.frame_id for m in DB.messages]
OTHER_IDS = [0x123, 0x7FF, 0x000]
EXT_ID = 0x18FF1234
HAVE_ASAMMDF = importlib.util.find_spec("asammdf") is not None
ENV = {**os.environ, "PYTHONPATH": os.path.join(ROOT, "tools")}
N = 500

# relative-timestamp precision of each format as python-can writes it
PRECISION = {".log": 2e-6, ".asc": 2e-6, ".blf": 2e-6, ".csv": 1e-8, ".trc": 2e-6,
             ".db": 1e-8, ".mf4": 2e-6}
FORMATS = [".log", ".asc", ".blf", ".csv", ".trc", ".db",
           ".log.gz", ".asc.gz", ".csv.gz", ".trc.gz",
           pytest.param(".mf4", marks=pytest.mark.skipif(
               not HAVE_ASAMMDF, reason="asammdf is not installed (pip install asammdf)"))]

_chan = iter(range(10**6))


def random_frames(n=N, seed=1, ext=True):
    rnd = random.Random(seed)
    t = 1_700_000_000.0
    out = []
    for i in range(n):
        t += rnd.random() * 0.002
        r = rnd.random()
        if ext and r < 0.03:
            fid, is_ext = EXT_ID, True
        elif r < 0.15:
            fid, is_ext = rnd.choice(OTHER_IDS), False
        else:
            fid, is_ext = rnd.choice(DBC_IDS), False
        dlc = rnd.randint(0, 8)
        out.append(can.Message(timestamp=t, arbitration_id=fid, is_extended_id=is_ext, dlc=dlc,
                               data=bytes(rnd.randrange(256) for _ in range(dlc))))
    return out


def record(path, frames, *args):
    """Run iwip-log's run() in a thread on a fresh virtual channel, send `frames`
    (their timestamps kept), stop it; return (exit code, stdout text)."""
    ch = f"test-log-{next(_chan)}"
    stop, ready = threading.Event(), threading.Event()
    out = io.StringIO()
    res = {}

    def target():
        try:
            res["rc"] = iwlog.run(["-i", "virtual", "-c", ch, str(path), *args],
                                  stop=stop, ready=ready, out=out)
        except BaseException as e:  # noqa: BLE001 - reported below
            res["exc"] = e
            ready.set()

    th = threading.Thread(target=target)
    th.start()
    assert ready.wait(10), "the logger did not start"
    tx = can.Bus(interface="virtual", channel=ch, preserve_timestamps=True)
    try:
        for m in frames:
            tx.send(m)
    finally:
        tx.shutdown()
    stop.set()
    th.join(20)
    if "exc" in res:
        raise res["exc"]
    return res["rc"], out.getvalue()


def same_frames(got, sent, tol):
    assert len(got) == len(sent)
    for i, (g, s) in enumerate(zip(got, sent)):
        assert (g.arbitration_id, g.is_extended_id, g.dlc, bytes(g.data)) == \
               (s.arbitration_id, s.is_extended_id, s.dlc, bytes(s.data)), f"frame {i}"
        dt_got = g.timestamp - got[0].timestamp
        dt_sent = s.timestamp - sent[0].timestamp
        assert abs(dt_got - dt_sent) <= tol, f"frame {i}: {dt_got} vs {dt_sent}"


def fmt_of(suffix):
    return suffix[:-3] if suffix.endswith(".gz") else suffix


# --------------------------------------------------------------------------- round trips
@pytest.mark.parametrize("suffix", FORMATS)
def test_every_format_round_trips(tmp_path, suffix):
    frames = random_frames()
    path = tmp_path / f"run{suffix}"
    rc, out = record(path, frames)
    assert rc == 0, out
    with can.LogReader(str(path)) as reader:
        got = list(reader)
    same_frames(got, frames, PRECISION[fmt_of(suffix)])
    lf = open_log(str(path), warn=None)
    assert len(list(lf)) == N and not lf.truncated, lf.truncation


@pytest.mark.parametrize("suffix,max_bytes", [(".log", 3000), (".blf", 6000), (".asc", 5000)])
def test_rotation_splits_into_files_that_hold_every_frame(tmp_path, suffix, max_bytes):
    frames = random_frames(seed=3)
    path = tmp_path / f"rot{suffix}"
    rc, out = record(path, frames, "--max-bytes", str(max_bytes))
    assert rc == 0
    files = sorted(str(p) for p in tmp_path.iterdir() if p.name != path.name) + [str(path)]
    assert len(files) >= 3, files
    assert f"{len(files)} files" in out.splitlines()[0]
    got = 0
    for f in files:  # rotated files first (names sort by #NNN), the base file last
        lf = open_log(f, warn=None)
        part = list(lf)
        assert part and not lf.truncated, lf.truncation
        # timing compared within each file: an .asc file's times start at 0
        same_frames(part, frames[got:got + len(part)], PRECISION[suffix])
        got += len(part)
    assert got == len(frames)


# --------------------------------------------------------------------------- counts, decoding
def parse_counts(out):
    rows = {}
    total = None
    for line in out.splitlines():
        m = re.match(r"^(0x[0-9A-F]+)\s+(\S+)\s+(\d+)$", line)
        if m:
            rows[int(m.group(1), 16)] = (m.group(2), int(m.group(3)))
        m = re.match(r"^total\s+(\d+)$", line)
        if m:
            total = int(m.group(1))
    return rows, total


def test_counts_per_id_at_exit_equal_what_was_sent(tmp_path):
    frames = random_frames(seed=4)
    rc, out = record(tmp_path / "c.log", frames)
    assert rc == 0
    rows, total = parse_counts(out)
    sent = collections.Counter(m.arbitration_id for m in frames)
    assert {k: v[1] for k, v in rows.items()} == dict(sent)
    assert total == N and f"iwip-log: {N} frames" in out
    names = {m.frame_id: m.name for m in DB.messages}
    for fid, (name, _) in rows.items():
        assert name == names.get(fid, "-")
    ids = [int(line.split()[0], 16) for line in out.splitlines() if line.startswith("0x")]
    std = [i for i in ids if i <= 0x7FF]
    assert std == sorted(std)  # sorted, extended ids after the standard ones


def test_bus_filter_argument(tmp_path):
    frames = random_frames(seed=5, ext=False)
    rc, out = record(tmp_path / "f.log", frames, "--filter", "110:7FF", "080:7FF")
    assert rc == 0
    got = list(open_log(str(tmp_path / "f.log"), warn=None))
    want = [m for m in frames if m.arbitration_id in (0x110, 0x080)]
    same_frames(got, want, 2e-6)


def test_decoded_csv_has_the_physical_values(tmp_path):
    rnd = random.Random(6)
    t = 1_700_000_100.0
    frames, expect = [], []
    picks = ["SIM_Encoder", "FW_MotorCmd", "FW_TlmState", "SYNC", "FW_TlmZ2U",
             "SIM_MotorStatus", "FW_Heartbeat", "TOOL_SimControl"]
    for i in range(200):
        t += 0.001
        m = DB.get_message_by_name(picks[i % len(picks)])
        values = {}
        for s in m.signals:
            if s.is_multiplexer:  # FW_MotorCmd's CmdMode: each mode the DBC names
                values[s.name] = rnd.choice(sorted(s.choices))
                continue
            lo, hi = s.minimum, s.maximum
            raw = rnd.randint(0, 2 ** s.length - 1)
            v = raw * s.scale + s.offset if not s.is_signed else \
                (raw - 2 ** (s.length - 1)) * s.scale + s.offset
            values[s.name] = min(max(v, lo), hi) if lo is not None else v
        data = m.encode(values, scaling=True, strict=False)
        frames.append(can.Message(timestamp=t, arbitration_id=m.frame_id, is_extended_id=False,
                                  data=data))
        expect.append((m, m.decode(data, decode_choices=False)))
    for i in range(7):  # not in the DBC: counted, not decoded
        frames.append(can.Message(timestamp=t + i * 1e-3, arbitration_id=0x123,
                                  is_extended_id=False, data=b"\x01"))
    # in the DBC but too short: does not decode
    frames.append(can.Message(timestamp=t + 0.01, arbitration_id=0x110, is_extended_id=False,
                              data=b"\x01\x02"))
    dec = tmp_path / "dec.csv"
    rc, out = record(tmp_path / "d.blf", frames, "--decoded", str(dec))
    assert rc == 0
    assert "decoded 200 frames" in out and "7 frames not in the DBC (0x123)" in out
    assert "1 frames that do not decode (0x110)" in out
    with open(dec, newline="") as f:
        rows = list(csv.DictReader(f))
    header = open(dec).readline().strip().split(",")
    assert header[:3] == ["timestamp", "id", "message"]
    assert header[3:] == [s.name for m in DB.messages for s in m.signals]
    assert len(rows) == 200
    modes = collections.Counter()
    for row, (m, vals) in zip(rows, expect):
        assert row["message"] == m.name and int(row["id"], 16) == m.frame_id
        # a multiplexed frame (FW_MotorCmd) carries the signals of its mode only
        carried = [s for s in m.signals if s.name in vals]
        assert len(carried) == len(vals)
        if not m.is_multiplexed():
            assert len(carried) == len(m.signals)
        else:
            modes[int(vals["CmdMode"])] += 1
        for s in carried:
            assert abs(float(row[s.name]) - vals[s.name]) <= abs(s.scale) / 2 + 1e-12, \
                (m.name, s.name, row[s.name], vals[s.name])
        others = [c for c in header[3:] if c not in {s.name for s in carried}]
        assert all(row[c] == "" for c in others), (m.name, [c for c in others if row[c]])
    assert sorted(modes) == [0, 1, 2, 3]  # FW_MotorCmd in each of its modes
    # a known value exactly: encoder theta1 = 0.12345678 rad
    enc = DB.get_message_by_name("SIM_Encoder")
    one = [can.Message(timestamp=1.0, arbitration_id=0x110, is_extended_id=False, data=enc.encode(
        {"Theta1": 0.12345678, "EncSync": 42, "EncStatus": 1, "EncAlive": 3, "EncCrc": 0}))]
    rc, _ = record(tmp_path / "e.log", one, "--decoded", str(tmp_path / "e.csv.gz"))
    with gzip.open(tmp_path / "e.csv.gz", "rt") as f:
        row = list(csv.DictReader(f))[0]
    assert row["Theta1"] == "0.12345678" and row["EncSync"] == "42"


class _FailingBus:
    """Delivers some frames, then fails like an interface that went down."""
    channel_info = "failing test bus"

    def __init__(self, frames):
        self.frames = list(frames)
        self.shut = False

    def recv(self, timeout=None):
        if self.frames:
            return self.frames.pop(0)
        raise can.CanOperationError("Error receiving: Network is down", 100)

    def shutdown(self):
        self.shut = True


def test_bus_failure_closes_the_files_and_exits_3(tmp_path, monkeypatch, capsys):
    """A receive error mid-recording (the interface went down): the files are
    closed with what was recorded, one line says why, exit 3 (a bus failure, as
    in every tool: it was 1, issue 14)."""
    frames = random_frames(n=120, seed=10)
    bus = _FailingBus(frames)
    monkeypatch.setattr(iwlog, "open_bus", lambda ns: bus)
    path = tmp_path / "fail.blf"
    rc = iwlog.run([str(path), "--decoded", str(tmp_path / "fail.csv")])
    cap = capsys.readouterr()
    assert rc == 3 and bus.shut
    assert "bus error: Error receiving: Network is down" in cap.err
    assert "120 frames" in cap.out
    lf = open_log(str(path), warn=None)
    same_frames(list(lf), frames, 2e-6)
    assert not lf.truncated  # BLF header written: the file was closed cleanly
    assert len(open(tmp_path / "fail.csv").readlines()) > 1


class _FramesBus:
    """Delivers some frames, then nothing (until the recording is stopped)."""
    channel_info = "frames test bus"

    def __init__(self, frames):
        self.frames = list(frames)

    def recv(self, timeout=None):
        if self.frames:
            return self.frames.pop(0)
        time.sleep(min(timeout or 0.0, 0.01))
        return None

    def shutdown(self):
        pass


def test_a_full_disk_is_exit_3_with_the_count(tmp_path, monkeypatch, capsys):
    """The disk refuses the log (here /dev/full: ENOSPC at the flush on close):
    one line naming it, exit 3 (an I/O failure, like iwip-sim's and mil's); it
    was 1, and a bus failure 1 too."""
    if not os.path.exists("/dev/full"):
        pytest.skip("no /dev/full")
    path = tmp_path / "full.log"
    os.symlink("/dev/full", path)
    monkeypatch.setattr(iwlog, "open_bus", lambda ns: _FramesBus(random_frames(n=50, seed=3)))
    rc = iwlog.run([str(path), "--duration", "0.3", "--quiet"])
    cap = capsys.readouterr()
    assert rc == 3, cap
    line = [ln for ln in cap.err.splitlines() if "ready on" not in ln]
    assert len(line) == 1 and "write error" in line[0] and "No space left" in line[0], cap.err


def test_link_down_reads_the_interface_flags(tmp_path):
    """open_bus refuses a SocketCAN interface that is down (binding works, a
    send fails, nothing is received: a logger recorded nothing, exit 0)."""
    from iwip_tools.common import link_down

    SocketcanBus = type("SocketcanBus", (), {})
    for name, flags in (("down0", "0x80"), ("up0", "0xc1")):
        (tmp_path / name).mkdir()
        (tmp_path / name / "flags").write_text(flags + "\n")
    bus = SocketcanBus()
    bus.channel = "down0"
    assert link_down(bus, sysfs=str(tmp_path))
    bus.channel = "up0"
    assert not link_down(bus, sysfs=str(tmp_path))
    bus.channel = "nosuch0"  # unknown: let the send or receive say so
    assert not link_down(bus, sysfs=str(tmp_path))
    other = type("VirtualBus", (), {"channel": "down0"})()
    assert not link_down(other, sysfs=str(tmp_path))


def test_duration_ends_the_recording(tmp_path):
    t0 = time.monotonic()
    out = io.StringIO()
    rc = iwlog.run(["-i", "virtual", "-c", "dur", str(tmp_path / "d.asc"), "--duration", "0.3",
                    "--quiet"], out=out)
    assert rc == 0 and 0.3 <= time.monotonic() - t0 < 3
    assert out.getvalue().startswith("iwip-log: 0 frames") and len(out.getvalue().splitlines()) == 1
    lf = open_log(str(tmp_path / "d.asc"), warn=None)
    assert list(lf) == [] and not lf.truncated


# --------------------------------------------------------------------------- signals, CLI
def _wait_line(stream, needle, timeout=15.0):
    t_end = time.monotonic() + timeout
    buf = []
    while time.monotonic() < t_end:
        line = stream.readline()
        if not line:
            break
        buf.append(line)
        if needle in line:
            return "".join(buf)
    raise AssertionError(f"no {needle!r} in {''.join(buf)!r}")


@pytest.mark.parametrize("suffix", [".blf", ".asc", ".log"])
def test_sigterm_leaves_a_complete_file_and_exit_0(tmp_path, suffix):
    path = tmp_path / f"out{suffix}"
    p = subprocess.Popen([sys.executable, "-m", "iwip_tools.log", "-i", "virtual", "-c", "x",
                          str(path)], env=ENV, cwd=tmp_path, text=True,
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    try:
        _wait_line(p.stderr, "recording")
        p.send_signal(signal.SIGTERM)
        out, err = p.communicate(timeout=15)
    finally:
        p.kill()
    assert p.returncode == 0, err
    assert "iwip-log: 0 frames" in out
    lf = open_log(str(path), warn=None)
    assert list(lf) == [] and not lf.truncated, lf.truncation


# a subprocess that carries its own traffic: the virtual bus is per process
_TRAFFIC = r"""
import sys, threading, time, can
from can.interfaces import virtual
from iwip_tools import log
n, ch = int(sys.argv[1]), "x"
def sender():
    while len(virtual.channels.get(ch, [])) < 1:   # wait for the logger's bus
        time.sleep(0.01)
    tx = can.Bus(interface="virtual", channel=ch)
    for i in range(n):
        tx.send(can.Message(arbitration_id=0x110 if i % 2 else 0x080, is_extended_id=False,
                            data=i.to_bytes(4, "little") + bytes(4)))
        if n > 10000 and i % 200 == 0:
            time.sleep(0.001)
    print("SENT", flush=True, file=sys.stderr)
    tx.shutdown()
threading.Thread(target=sender, daemon=True).start()
sys.exit(log.main(["-i", "virtual", "-c", ch, *sys.argv[2:]]))
"""


@pytest.mark.parametrize("suffix", [".blf", ".asc.gz"])
def test_sigterm_with_traffic_keeps_every_frame(tmp_path, suffix):
    path = tmp_path / f"out{suffix}"
    n = 3000
    p = subprocess.Popen([sys.executable, "-c", _TRAFFIC, str(n), str(path)], env=ENV,
                         cwd=tmp_path, text=True, stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE)
    try:
        _wait_line(p.stderr, "SENT")
        time.sleep(0.3)
        p.send_signal(signal.SIGTERM)
        out, err = p.communicate(timeout=15)
    finally:
        p.kill()
    assert p.returncode == 0, err
    rows, total = parse_counts(out)
    assert total == n and rows[0x110] == ("SIM_Encoder", n // 2)
    lf = open_log(str(path), warn=None)
    got = list(lf)
    assert not lf.truncated, lf.truncation
    assert [int.from_bytes(m.data[:4], "little") for m in got] == list(range(n))


@pytest.mark.parametrize("suffix", [".blf", ".asc"])
def test_killed_logger_leaves_a_file_that_opens_as_truncated(tmp_path, suffix):
    """SIGKILL mid-recording: no clean close. The file still opens, yields a
    prefix of the frames, and says it is truncated."""
    path = tmp_path / f"k{suffix}"
    p = subprocess.Popen([sys.executable, "-c", _TRAFFIC, "40000", str(path)], env=ENV,
                         cwd=tmp_path, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                         text=True)
    try:
        _wait_line(p.stderr, "recording")
        t_end = time.monotonic() + 10
        while time.monotonic() < t_end and os.path.getsize(path) < 60000:
            time.sleep(0.02)
        p.send_signal(signal.SIGKILL)
        p.wait(10)
    finally:
        p.kill()
    lf = open_log(str(path), warn=None)
    got = list(lf)
    assert lf.truncated and "truncated" in lf.truncation
    assert len(got) > 100
    assert [int.from_bytes(m.data[:4], "little") for m in got] == list(range(len(got)))


# --------------------------------------------------------------------------- truncation
def _write(path, frames):
    w = can.Logger(str(path))
    for m in frames:
        w.on_message_received(m)
    w.stop()


def _complete_count(data, suffix, tmp_path):
    """How many messages python-can reads from the file cut back to its last newline."""
    p = tmp_path / f"ref{suffix}"
    p.write_bytes(data[:data.rfind(b"\n") + 1] if b"\n" in data else b"")
    try:
        return sum(1 for _ in can.LogReader(str(p)))
    except Exception:  # noqa: BLE001 - a cut inside the header
        return 0


@pytest.mark.parametrize("suffix", [".log", ".asc", ".csv", ".trc"])
def test_truncated_text_log_yields_complete_lines_and_says_where(tmp_path, suffix):
    frames = random_frames(seed=7)
    full = tmp_path / f"full{suffix}"
    _write(full, frames)
    data = full.read_bytes()
    cut_path = tmp_path / f"cut{suffix}"
    for frac in (0.004, 0.013, 0.25, 0.5, 0.731, 0.999):
        cut = int(len(data) * frac)
        if data[cut - 1:cut] == b"\n":
            cut += 1  # always mid-line
        cut_path.write_bytes(data[:cut])
        warned = []
        lf = open_log(str(cut_path), warn=warned.append)
        got = list(lf)
        assert lf.truncated, (suffix, cut)
        assert re.search(r"line \d+ is incomplete .*byte \d+", lf.truncation), lf.truncation
        assert warned and "truncated" in warned[0]
        assert len(got) == _complete_count(data[:cut], suffix, tmp_path), (suffix, cut)
        same_frames(got, frames[:len(got)], PRECISION[suffix])
    # cut exactly at a line end: .asc still knows (no End TriggerBlock), others cannot
    cut = data.rfind(b"\n", 0, len(data) // 2) + 1
    cut_path.write_bytes(data[:cut])
    lf = open_log(str(cut_path), warn=None)
    got = list(lf)
    assert lf.truncated == (suffix == ".asc")
    same_frames(got, frames[:len(got)], PRECISION[suffix])


@pytest.mark.parametrize("suffix", [".log.gz", ".csv.gz", ".asc.gz", ".blf.gz"])
def test_truncated_gzip_log(tmp_path, suffix):
    frames = random_frames(seed=8)
    full = tmp_path / f"full{suffix}"
    if suffix == ".blf.gz":  # python-can cannot write it; it can read it
        _write(tmp_path / "full.blf", frames)
        full.write_bytes(gzip.compress((tmp_path / "full.blf").read_bytes()))
    else:
        _write(full, frames)
    data = full.read_bytes()
    cut_path = tmp_path / f"cut{suffix}"
    counts = []
    for frac in (0.002, 0.3, 0.6, 0.9, 0.9995):
        cut_path.write_bytes(data[:int(len(data) * frac)])
        lf = open_log(str(cut_path), warn=None)
        got = list(lf)
        assert lf.truncated and "compressed stream ends" in lf.truncation, lf.truncation
        same_frames(got, frames[:len(got)], PRECISION[fmt_of(suffix)])
        counts.append(len(got))
    assert counts == sorted(counts) and counts[-1] >= N - 20 and counts[2] > 0


def test_truncated_blf_mid_object_and_between_containers(tmp_path):
    frames = random_frames(n=6000, seed=9, ext=False)  # > 128 kB: several containers
    full = tmp_path / "full.blf"
    _write(full, frames)
    data = full.read_bytes()
    import struct
    pos, starts = 144, []
    while pos < len(data):
        starts.append(pos)
        size = struct.unpack_from("<4sHHLL", data, pos)[3]
        pos += size + size % 4
    assert len(starts) >= 2
    cuts = {"in the file header": 100, "in an object header": starts[0] + 7,
            "in a container": starts[0] + 5000, "between containers": starts[1],
            "in the 2nd container's header": starts[1] + 9, "1 byte short": len(data) - 1}
    cut_path = tmp_path / "cut.blf"
    prev = -1
    for what, cut in cuts.items():
        cut_path.write_bytes(data[:cut])
        lf = open_log(str(cut_path), warn=None)
        got = list(lf)
        assert lf.truncated, what
        assert "byte" in lf.truncation, lf.truncation
        same_frames(got, frames[:len(got)], 2e-6)
        assert len(got) >= prev, what
        prev = len(got)
    assert prev == len(frames)  # only the padding was missing


@pytest.mark.parametrize("name,content,needle", [
    ("garbage.asc", b"hello\nthis is not a log\n", "not a Vector ASC file"),
    ("garbage.log", b"hello\n", "not a can-utils candump -L log file"),
    ("garbage.blf", b"NOPE" + bytes(200), "not a Vector BLF file"),
    ("garbage.csv", b"a,b,c\n1,2,3\n", "not a python-can CSV file"),
    ("binary.log", bytes(range(128, 256)) + b"\n", "not a text log"),
    ("zeros.log", bytes(range(256)), "not a can-utils candump -L log file"),
    ("garbage.log.gz", b"not gzip at all\n", "not a gzip file"),
    ("mid.log", b"(1.0) vcan0 110#01 R\n(1.1) vcan0 zz#01 R\n", "line 2: not a can-utils"),
])
def test_wrong_format_gives_one_line_error(tmp_path, name, content, needle):
    p = tmp_path / name
    p.write_bytes(content)
    with pytest.raises(ToolError, match=re.escape(needle)):
        list(open_log(str(p), warn=None))


def _cli(mod, *args):
    r = subprocess.run([sys.executable, "-m", f"iwip_tools.{mod}", *args], env=ENV,
                       capture_output=True, text=True, timeout=60)
    return r.returncode, r.stdout, r.stderr.strip()


def test_cli_errors_are_one_line_exit_2(tmp_path):
    bad = tmp_path / "bad.asc"
    bad.write_text("this is garbage\nand more\n")
    for args, needle in [
        ((str(bad),), "not a Vector ASC file"),
        ((str(tmp_path / "missing.log"),), "no such file"),
        ((str(tmp_path / "x.xyz"),), "cannot read .xyz"),
    ]:
        rc, out, err = _cli("replay", *args, "-i", "virtual", "-c", "q")
        assert rc == 2 and needle in err and len(err.splitlines()) == 1, (args, err)
    rc, out, err = _cli("log", str(tmp_path / "x.blf.gz"), "-i", "virtual", "-c", "q")
    assert rc == 2 and "cannot gzip .blf" in err and len(err.splitlines()) == 1
    assert not (tmp_path / "x.blf.gz").exists()
    if not HAVE_ASAMMDF:
        rc, out, err = _cli("log", str(tmp_path / "x.mf4"), "-i", "virtual", "-c", "q")
        assert rc == 2 and "asammdf" in err and len(err.splitlines()) == 1
        assert not (tmp_path / "x.mf4").exists()


def test_open_log_errors_in_process(tmp_path):
    with pytest.raises(ToolError, match="no such file"):
        open_log(str(tmp_path / "nope.blf"))
    with pytest.raises(ToolError, match="cannot read .txt"):
        (tmp_path / "a.txt").write_text("x\n")
        open_log(str(tmp_path / "a.txt"))
    with pytest.raises(ToolError, match="exactly|no other dot"):
        open_log(str(tmp_path / "run.v2.log.gz"))
    with pytest.raises(ToolError, match="suffix"):
        open_log(str(tmp_path / "nosuffix"))


# --------------------------------------------------------------------------- replay
GAPS = [0.0, 0.02, 0.05, 0.0, 0.03, 0.1, 0.01, 0.04, 0.0, 0.06, 0.02, 0.08, 0.03, 0.05]


def _known_log(path):
    t = 1_700_000_200.0
    frames = []
    for i, g in enumerate(GAPS):
        t += g
        fid = [0x110, 0x080, 0x300, 0x123][i % 4]
        frames.append(can.Message(timestamp=t, arbitration_id=fid, is_extended_id=False,
                                  data=bytes([i, 0xA5, i * 3 % 256])))
    _write(path, frames)
    return frames


def replay_and_receive(*args):
    ch = f"test-replay-{next(_chan)}"
    rx = can.Bus(interface="virtual", channel=ch)
    out = io.StringIO()
    try:
        t0 = time.monotonic()
        rc = iwreplay.run([*args, "-i", "virtual", "-c", ch], out=out)
        elapsed = time.monotonic() - t0
        got = []
        while (m := rx.recv(0)) is not None:
            got.append(m)
    finally:
        rx.shutdown()
    return rc, got, out.getvalue(), elapsed


def test_replay_with_original_timing(tmp_path):
    path = tmp_path / "known.log"
    frames = _known_log(path)
    rc, got, out, elapsed = replay_and_receive(str(path))
    assert rc == 0 and f"sent {len(frames)} frames" in out
    assert [(m.arbitration_id, bytes(m.data)) for m in got] == \
           [(m.arbitration_id, bytes(m.data)) for m in frames]
    # original timing: every frame goes out at its offset from the first, never
    # early, and late only by scheduling noise (generous bound: noisy machines)
    want = [sum(GAPS[1:i + 1]) for i in range(len(got))]
    have = [m.timestamp - got[0].timestamp for m in got]
    for w, h in zip(want, have):
        assert w - 0.005 <= h <= w + 0.25, (want, have)
    span = sum(GAPS[1:])
    assert elapsed >= span - 0.01


def test_replay_fast_ids_skip_loop(tmp_path):
    path = tmp_path / "known.log"
    frames = _known_log(path)
    span = sum(GAPS[1:])
    rc, got, out, elapsed = replay_and_receive(str(path), "--fast")
    assert rc == 0 and len(got) == len(frames)
    assert [(m.arbitration_id, bytes(m.data)) for m in got] == \
           [(m.arbitration_id, bytes(m.data)) for m in frames]
    assert got[-1].timestamp - got[0].timestamp < span / 5
    # only the encoder, twice
    rc, got, out, _ = replay_and_receive(str(path), "--fast", "--ids", "0x110", "--loop", "2")
    enc = [bytes(m.data) for m in frames if m.arbitration_id == 0x110]
    assert [m.arbitration_id for m in got] == [0x110] * (2 * len(enc))
    assert [bytes(m.data) for m in got] == enc * 2
    assert f"sent {2 * len(enc)} frames" in out and "2 loops" in out
    rc, got, out, _ = replay_and_receive(str(path), "--fast", "--ids", "SYNC,FW_TlmRef")
    assert {m.arbitration_id for m in got} == {0x080, 0x300}
    # --skip: from 0.15 s into the log, with the original timing of what is left
    t_rel = [m.timestamp - frames[0].timestamp for m in frames]
    rc, got, out, elapsed = replay_and_receive(str(path), "--skip", "0.15")
    want = [m for m, t in zip(frames, t_rel) if t >= 0.15]
    assert [bytes(m.data) for m in got] == [bytes(m.data) for m in want]
    kept = want[-1].timestamp - want[0].timestamp
    assert kept - 0.005 <= got[-1].timestamp - got[0].timestamp <= kept + 0.25


def test_replay_of_a_truncated_log_sends_its_complete_frames(tmp_path, capsys):
    path = tmp_path / "known.log"
    frames = _known_log(path)
    data = path.read_bytes()
    path.write_bytes(data[:-5])
    rc, got, out, _ = replay_and_receive(str(path), "--fast")
    assert rc == 0 and len(got) == len(frames) - 1
    assert "truncated" in capsys.readouterr().err


def test_replay_send_failure_is_exit_3_without_a_summary(tmp_path, monkeypatch, capsys):
    """A send that fails (the interface went down: ENETDOWN) ends the replay with
    one line giving the count sent, exit 3 (a bus failure, as in every tool; it
    was 1), and no 'sent N frames' summary on stdout."""
    path = tmp_path / "known.log"
    _known_log(path)

    class DownAfter:
        channel_info = "downed test bus"

        def __init__(self):
            self.n = 0

        def send(self, msg, timeout=None):
            if self.n >= 3:
                raise can.CanOperationError("Failed to transmit: [Errno 100] Network is down",
                                            100)
            self.n += 1

        def shutdown(self):
            pass

    monkeypatch.setattr(iwreplay, "open_bus", lambda ns: DownAfter())
    out = io.StringIO()
    rc = iwreplay.run([str(path), "--fast", "--quiet"], out=out)
    err = capsys.readouterr().err.splitlines()
    assert rc == 3 and out.getvalue() == "", (out.getvalue(), err)
    assert err[0] == "iwip-replay: ready on downed test bus"
    assert len(err) == 2 and err[1].startswith("iwip-replay: bus error: Failed to transmit") \
        and err[1].endswith(f"(after 3 frames, in loop 1 of {path})"), err
