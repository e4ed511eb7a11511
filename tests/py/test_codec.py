"""The C CAN codec against the DBC and cantools.

firmware/protocol/gen/iwip.{c,h} is generated from firmware/protocol/iwip.dbc
by tools/gen-codec.sh (cantools generate_c_source --no-floating-point-numbers).
These tests check that the committed codec is current, and that it packs and
unpacks every message byte for byte like cantools' Python codec, through the
small C program tests/codec/codec_vectors.c (itself generated from the DBC by
tests/codec/gen_vectors_prog.py) which the tests compile into a tmp dir. The
program also exposes the E2E CRC (firmware/protocol/e2e.c), checked here
against a Python reference of CRC-8 SAE J1850.
"""
import math
import os
import random
import re
import subprocess
import sys

import cantools
import pytest
from crccheck.crc import Crc8SaeJ1850

from iwip_tools import e2e as py_e2e

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
DBC = os.path.join(ROOT, "firmware", "protocol", "iwip.dbc")
N_VECTORS = 200
SEED = 1234
DOUBLE_EXACT = 1 << 53  # every integer up to this is a double

# The E2E-protected messages: alive counter and CRC signal names (iwip.dbc).
E2E_MESSAGES = {
    "SIM_Encoder": ("EncAlive", "EncCrc"),
    "SIM_MotorStatus": ("MotAlive", "MotCrc"),
    "FW_MotorCmd": ("CmdAlive", "CmdCrc"),
}


def _env():
    """PATH with this python's bin dir first, so its cantools is the one used."""
    env = dict(os.environ)
    env["PATH"] = os.path.dirname(sys.executable) + os.pathsep + env.get("PATH", "")
    return env


def _run(cmd, stdin=None, timeout=60):
    return subprocess.run(cmd, input=stdin, capture_output=True, text=True, cwd=ROOT,
                          env=_env(), timeout=timeout)


@pytest.fixture(scope="module")
def db():
    return cantools.database.load_file(DBC)


@pytest.fixture(scope="module")
def prog(tmp_path_factory):
    """codec_vectors compiled from the committed sources into a tmp dir."""
    exe = str(tmp_path_factory.mktemp("codec") / "codec_vectors")
    cmd = [os.environ.get("CC", "cc"), "-std=c99", "-Wall", "-Wextra", "-Werror", "-Wshadow",
           "-Wstrict-prototypes", "-Ifirmware/protocol/gen", "-Ifirmware/protocol",
           "tests/codec/codec_vectors.c", "firmware/protocol/gen/iwip.c",
           "firmware/protocol/e2e.c", "-o", exe]
    r = _run(cmd, timeout=120)
    assert r.returncode == 0, f"{' '.join(cmd)} failed:\n{r.stdout}{r.stderr}"
    return exe


def run_prog(prog, args, lines):
    """Feed lines to the program; return its output lines (one per input)."""
    r = _run([prog, *args], stdin="".join(line + "\n" for line in lines))
    assert r.returncode == 0, f"codec_vectors {' '.join(args)} exited {r.returncode}: {r.stderr}"
    out = r.stdout.splitlines()
    assert len(out) == len(lines)
    return out


def bit_range(sig):
    if sig.is_signed:
        return -(1 << (sig.length - 1)), (1 << (sig.length - 1)) - 1
    return 0, (1 << sig.length) - 1


def raw_range(sig):
    """Raw values allowed by the DBC [min|max] (and by the bit field)."""
    lo, hi = bit_range(sig)
    scale, offset = sig.conversion.scale, sig.conversion.offset
    if sig.minimum is not None:
        lo = max(lo, math.ceil(round((sig.minimum - offset) / scale, 6)))
    if sig.maximum is not None:
        hi = min(hi, math.floor(round((sig.maximum - offset) / scale, 6)))
    assert lo <= hi, sig.name
    return lo, hi


def physical(sig, raw):
    """raw * scale + offset: an int for integer scalings, else a float."""
    return sig.conversion.raw_to_scaled(raw, decode_choices=False)


def mux_signal(msg):
    """The multiplexer signal of a multiplexed message (FW_CalibInfo,
    SIM_PlantInfo, FW_MotorCmd), else None."""
    return next((s for s in msg.signals if s.is_multiplexer), None)


def mux_ids(msg):
    """The multiplexer values the DBC defines: those that select a signal, and
    those its value table names (FW_MotorCmd's CmdMode 0 "Off" selects none:
    the frame carries the common signals only)."""
    mux = mux_signal(msg)
    named = set(mux.choices or {}) if mux is not None else set()
    return sorted({i for s in msg.signals for i in (s.multiplexer_ids or [])} | named)


def common(msg):
    """The signals of a multiplexed message that every frame carries (not the
    multiplexer): FW_MotorCmd's CmdSync, CmdAlive, CmdCrc."""
    return [s for s in msg.signals if s.multiplexer_ids is None and not s.is_multiplexer]


def raw_from_bits(sig, frame):
    """A little-endian signal's raw value read from the frame's bits (an
    oracle independent of both codecs)."""
    assert sig.byte_order == "little_endian", sig.name
    v = (int.from_bytes(frame, "little") >> sig.start) & ((1 << sig.length) - 1)
    if sig.is_signed and v >> (sig.length - 1):
        v -= 1 << sig.length
    return v


def active(msg, row):
    """The signals a row of raw values (in signal order) carries: all of them,
    or for a multiplexed message the multiplexer and the signals of its value."""
    mux = mux_signal(msg)
    if mux is None:
        return list(msg.signals)
    sel = row[msg.signals.index(mux)]
    return [s for s in msg.signals if s.multiplexer_ids is None or sel in s.multiplexer_ids]


@pytest.fixture(scope="module")
def vectors(db):
    """{message: [raw values in signal order]}: the extremes, then N_VECTORS
    random in-range draws of random.Random(SEED), messages in DBC order. In a
    multiplexed message each row picks a multiplexer value (each in turn for
    the extremes), the signals it does not select are 0 and the common ones
    (not multiplexed) take the extremes and random draws too."""
    rng = random.Random(SEED)
    out = {}
    for msg in db.messages:
        ranges = [raw_range(s) for s in msg.signals]
        mux = mux_signal(msg)
        if mux is None:
            rows = [[lo for lo, _ in ranges], [hi for _, hi in ranges],
                    [min(max(0, lo), hi) for lo, hi in ranges]]
            rows += [[rng.randint(lo, hi) for lo, hi in ranges] for _ in range(N_VECTORS)]
        else:
            def row_for(sel, pick):
                r = [0] * len(msg.signals)
                r[msg.signals.index(mux)] = sel
                for k, s in enumerate(msg.signals):
                    if (s.multiplexer_ids is not None and sel in s.multiplexer_ids) or \
                            (s.multiplexer_ids is None and not s.is_multiplexer):
                        r[k] = pick(*ranges[k])
                return r
            rows = [row_for(sel, pick) for sel in mux_ids(msg)
                    for pick in (lambda lo, hi: lo, lambda lo, hi: hi)]
            rows += [row_for(rng.choice(mux_ids(msg)), rng.randint) for _ in range(N_VECTORS)]
        out[msg.name] = rows
    return out


def pack_lines(vectors):
    return [f"{name} " + " ".join(str(v) for v in row)
            for name, rows in vectors.items() for row in rows]


def assert_frames_equal(vectors, c_out, expected, what):
    bad = []
    i = 0
    for name, rows in vectors.items():
        for row in rows:
            if c_out[i] != expected[i]:
                bad.append(f"{name} {row}: C {c_out[i]} != cantools {expected[i]}")
            i += 1
    assert not bad, f"{what}: {len(bad)} mismatches, first:\n" + "\n".join(bad[:10])


# --- the generated sources are current ------------------------------------

def test_gen_codec_is_current():
    r = _run(["tools/gen-codec.sh", "--check"], timeout=120)
    assert r.returncode == 0, f"tools/gen-codec.sh --check exited {r.returncode}:\n{r.stdout}{r.stderr}"


def test_codec_vectors_prog_is_current():
    r = _run([sys.executable, "tests/codec/gen_vectors_prog.py", "--check"])
    assert r.returncode == 0, r.stdout + r.stderr


def test_program_covers_every_message(db, prog):
    r = _run([prog, "--list"])
    assert r.returncode == 0, r.stderr
    listed = [line.split() for line in r.stdout.splitlines()]
    want = [[m.name, f"0x{m.frame_id:03x}", str(m.length), *(s.name for s in m.signals)]
            for m in db.messages]
    assert listed == want
    assert len(listed) == 22


# --- pack ------------------------------------------------------------------

def test_pack_raw_matches_cantools(db, prog, vectors):
    c_out = run_prog(prog, [], pack_lines(vectors))
    expected = []
    for name, rows in vectors.items():
        msg = db.get_message_by_name(name)
        for row in rows:
            values = {s.name: row[msg.signals.index(s)] for s in active(msg, row)}
            expected.append(db.encode_message(name, values, scaling=False).hex())
    assert_frames_equal(vectors, c_out, expected, "raw encode")


def test_pack_physical_matches_cantools(db, prog, vectors):
    """Physical values raw*scale, encoded by cantools with scaling, give the
    same frames as the C codec fed the raw integers."""
    c_out = run_prog(prog, [], pack_lines(vectors))
    expected = []
    coarse = []  # (row's index, message, signals whose raw a double cannot hold)
    for name, rows in vectors.items():
        msg = db.get_message_by_name(name)
        for row in rows:
            sigs = active(msg, row)
            values = {s.name: physical(s, row[msg.signals.index(s)]) for s in sigs}
            frame = db.encode_message(name, values, scaling=True)
            big = [s for s in sigs if abs(row[msg.signals.index(s)]) > DOUBLE_EXACT
                   and not isinstance(values[s.name], int)]
            if big:
                # the physical value is a double: its resolution is coarser than
                # the signal's above 2^53 raw (SIM_PlantInfo's 1e-12 rad/s up to
                # 30000 rad/s): the frame is right to the double's resolution,
                # and every other signal exactly
                coarse.append(len(expected))
                got = db.decode_message(name, frame, scaling=False, decode_choices=False)
                for s in sigs:
                    raw = row[msg.signals.index(s)]
                    tol = math.ulp(values[s.name]) / s.conversion.scale + 1 if s in big else 0
                    assert abs(got[s.name] - raw) <= tol, (name, s.name, raw, got[s.name])
                expected.append(c_out[len(expected)])
            else:
                expected.append(frame.hex())
    assert len(coarse) < len(expected) // 10, "most vectors must be compared exactly"
    assert_frames_equal(vectors, c_out, expected, "physical encode")


def test_pack_rejects_values_outside_the_bit_field(db, prog):
    for msg in db.messages:
        mux = mux_signal(msg)
        for k, sig in enumerate(msg.signals):
            lo, hi = bit_range(sig)
            for bad in (lo - 1, hi + 1):
                row = [0] * len(msg.signals)
                if mux is not None and sig.multiplexer_ids:
                    row[msg.signals.index(mux)] = sig.multiplexer_ids[0]
                row[k] = bad
                r = _run([prog], stdin=f"{msg.name} " + " ".join(map(str, row)) + "\n")
                assert r.returncode != 0 and "out of range" in r.stderr, (msg.name, sig.name, bad)


# --- unpack ----------------------------------------------------------------

def test_unpack_round_trip(db, prog, vectors):
    frames = run_prog(prog, [], pack_lines(vectors))
    names = [name for name, rows in vectors.items() for _ in rows]
    back = run_prog(prog, ["--unpack"], [f"{n} {hx}" for n, hx in zip(names, frames)])
    i = 0
    for name, rows in vectors.items():
        for row in rows:
            assert [int(x) for x in back[i].split()] == row, f"{name} {frames[i]}"
            msg = db.get_message_by_name(name)
            assert db.decode_message(name, bytes.fromhex(frames[i]), scaling=False,
                                     decode_choices=False) == \
                {s.name: row[msg.signals.index(s)] for s in active(msg, row)}
            i += 1


def test_unpack_single_frame_mode(db, prog):
    msg = db.get_message_by_name("SIM_MotorStatus")
    data = db.encode_message(msg.name, {"WheelSpeed": -8388608, "MotorCurrent": -1,
                                        "MotorStatusBits": 12, "DriveMode": 2, "MotAlive": 15,
                                        "MotCrc": 255},
                             scaling=False)
    r = _run([prog, "--unpack", msg.name, data.hex()])
    assert r.returncode == 0, r.stderr
    assert r.stdout.split() == ["-8388608", "-1", "12", "2", "15", "255"]


def test_unpack_arbitrary_bytes_matches_cantools(db, prog):
    """Random frames, unused bits included: sign extension and masking agree."""
    rng = random.Random(SEED)
    names, frames = [], []
    for msg in db.messages:
        for _ in range(N_VECTORS):
            names.append(msg.name)
            frames.append(bytes(rng.randrange(256) for _ in range(msg.length)))
        names.append(msg.name)
        frames.append(b"\xff" * msg.length)
    back = run_prog(prog, ["--unpack"], [f"{n} {f.hex()}" for n, f in zip(names, frames)])
    for name, frame, line in zip(names, frames, back):
        msg = db.get_message_by_name(name)
        got = [int(x) for x in line.split()]
        try:
            want = db.decode_message(name, frame, scaling=False, decode_choices=False)
        except cantools.database.DecodeError:
            # a multiplexer value the DBC does not define: cantools refuses the
            # frame; the C codec decodes the multiplexer and the common signals
            mux = mux_signal(msg)
            assert mux is not None, f"{name} {frame.hex()}"
            want = {s.name: raw_from_bits(s, frame) for s in [mux, *common(msg)]}
            assert want[mux.name] not in mux_ids(msg)
        # the signals a multiplexed frame does not carry are 0 in the C struct
        assert got == [want.get(s.name, 0) for s in msg.signals], f"{name} {frame.hex()}"


# --- E2E CRC ---------------------------------------------------------------

def crc8_j1850(data):
    """CRC-8 SAE J1850 (poly 0x1D, init 0xFF, no reflection, xorout 0xFF) from
    crccheck: an implementation independent of ours (e2e.c, iwip_tools/e2e.py)."""
    return Crc8SaeJ1850.calc(bytes(data))


def test_crc_reference_check_value():
    assert crc8_j1850(b"123456789") == 0x4B
    assert crc8_j1850(b"") == 0x00
    assert py_e2e.crc8_j1850(b"123456789") == 0x4B and py_e2e.crc8_j1850(b"") == 0x00


def test_crc_python_matches_reference():
    """iwip_tools.e2e (the tools' one CRC) against crccheck, whole and chained."""
    rng = random.Random(SEED)
    for _ in range(2000):
        d = bytes(rng.randrange(256) for _ in range(rng.randint(0, 64)))
        assert py_e2e.crc8_j1850(d) == crc8_j1850(d), d.hex()
        cut = rng.randint(0, len(d))
        assert py_e2e.crc8_j1850(d[cut:], py_e2e.crc8_j1850(d[:cut])) == crc8_j1850(d)


def test_crc_c_matches_reference(prog):
    rng = random.Random(SEED)
    data = [b"123456789", b""] + [bytes(rng.randrange(256) for _ in range(rng.randint(1, 64)))
                                  for _ in range(500)]
    out = run_prog(prog, ["--crc"], [d.hex() for d in data])
    bad = [(d.hex(), o) for d, o in zip(data, out) if int(o, 16) != crc8_j1850(d)]
    assert not bad, f"{len(bad)} CRC mismatches, first: {bad[:5]}"
    assert out[0] == "4b"
    r = _run([prog, "--crc", b"123456789".hex()])
    assert r.returncode == 0 and r.stdout.strip() == "4b"


def test_e2e_layout_matches_dbc(db):
    """e2e.h's byte positions and data ids agree with the DBC's E2E signals."""
    hdr = open(os.path.join(ROOT, "firmware", "protocol", "e2e.h"), encoding="utf-8").read()
    alive_byte = int(re.search(r"#define E2E_ALIVE_BYTE (\d+)u", hdr).group(1))
    crc_byte = int(re.search(r"#define E2E_CRC_BYTE (\d+)u", hdr).group(1))
    for name, (alive, crc) in E2E_MESSAGES.items():
        msg = db.get_message_by_name(name)
        assert msg.length == 8
        a, c = msg.get_signal_by_name(alive), msg.get_signal_by_name(crc)
        assert (a.start, a.length, a.byte_order, a.is_signed) == \
            (8 * alive_byte + 4, 4, "little_endian", False), name
        assert (c.start, c.length, c.byte_order, c.is_signed) == \
            (8 * crc_byte, 8, "little_endian", False), name
        # the data id named in the DBC comment is the frame id
        ids = re.findall(r"data id (0x[0-9a-fA-F]+)", msg.comment or "")
        assert [int(x, 16) for x in ids] == [msg.frame_id], name
        # no other signal overlaps the protection fields
        for s in msg.signals:
            if s.name not in (alive, crc):
                assert s.start + s.length <= a.start, (name, s.name)
