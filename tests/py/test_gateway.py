"""iwip-gateway: the fault engine (no bus), the E2E CRC against the C code, and
the gateway on python-can's virtual interface.

Run with PYTHONPATH=tools. No SocketCAN needed: the engine is pure, the
gateway runs in this process on virtual buses, and the SIGTERM test runs a
subprocess that carries its own traffic (the virtual bus is per process)."""
import collections
import csv
import io
import itertools
import json
import math
import os
import signal
import statistics
import subprocess
import sys
import threading
import time

import can
import cantools
import pytest
from crccheck.crc import Crc8SaeJ1850

from conftest import ROOT

from iwip_tools import gateway as gwm
from iwip_tools.common import DBC_PATH, ToolError
from iwip_tools.gateway import FaultEngine, Gateway, parse_rule

DB = cantools.database.load_file(DBC_PATH)
ENV = {**os.environ, "PYTHONPATH": os.path.join(ROOT, "tools")}
E2E = {0x110: "SIM_Encoder", 0x111: "SIM_MotorStatus", 0x120: "FW_MotorCmd"}
E2E_SIGNALS = {"SIM_Encoder": ("EncAlive", "EncCrc"), "SIM_MotorStatus": ("MotAlive", "MotCrc"),
               "FW_MotorCmd": ("CmdAlive", "CmdCrc")}
_chan = itertools.count()


def frame(cid, i, n=8):
    """A frame whose first 4 bytes are its sequence number i."""
    return can.Message(arbitration_id=cid, is_extended_id=False,
                       data=(i.to_bytes(4, "little") + bytes([cid & 0xFF] * 4))[:n])


def seq(m):
    return int.from_bytes(m.data[:4], "little")


def engine(*rules, origin="first"):
    return FaultEngine([parse_rule(r) for r in rules], origin=origin)


def feed(eng, n, cid=0x110, direction="p2f", period=0.005, t0=100.0):
    """n frames 5 ms apart; returns [(input index, release, msg)] of every output."""
    out = []
    for i in range(n):
        now = t0 + i * period
        for rel, m in eng.process(frame(cid, i), direction, now):
            out.append((i, rel, m))
    return out


# --------------------------------------------------------------------------- rules

@pytest.mark.parametrize("text, needle", [
    ("id=0x110,kind=drop,rat=0.05", "unknown key 'rat' for kind=drop"),
    ("id=0x110,kind=drop,rate=1.5", "rate: must be <= 1, got '1.5'"),
    ("id=0x110,kind=drop", "drop needs rate="),
    ("id=0x110,kind=explode", "kind: unknown kind 'explode'"),
    ("id=0x110,rate=0.1", "no kind="),
    ("id=0xZZ,kind=drop,rate=0.1", "id: '0xZZ' is neither a hex CAN id"),
    ("id=0x110,dir=up,kind=drop,rate=0.1", "dir: must be f2p, p2f or both"),
    ("id=0x110,kind=burst,len=5,every=5", "every: must be > len=5"),
    ("id=0x110,kind=burst,every=5", "burst needs len="),
    ("id=0x110,kind=delay,ms=-1", "ms: must be >= 0"),
    ("id=0x110,kind=delay,dist=uniform,min=5", "dist=uniform needs min= and max="),
    ("id=0x110,kind=delay,ms=4,mean=3", "mean: only with dist=uniform or dist=normal"),
    ("id=0x110,kind=corrupt,bits=x", "bits: not an integer"),
    ("id=0x110,kind=stuck,at=2,until=1", "until: must be after at=2"),
    ("kind=errorframe", "errorframe needs rate=, every= or a start"),
    ("id=0x110,kind=drop,rate=0.1,rate=0.2", "key 'rate' given twice"),
    ("id=0x110,kind=drop,0.1", "'0.1' is not KEY=VALUE"),
])
def test_rule_errors_name_the_rule_and_the_key(text, needle):
    with pytest.raises(gwm.RuleError) as e:
        parse_rule(text)
    msg = str(e.value)
    assert needle in msg and f"rule {text!r}" in msg and "\n" not in msg


def test_rules_parse_with_names_dirs_and_default_seeds():
    r = parse_rule("id=SIM_Encoder|0x111,dir=p2f,kind=drop,rate=0.05,seed=1")
    assert r.ids == {0x110, 0x111} and r.dirs == {"p2f"} and r.seed == 1
    assert r.p("rate") == 0.05
    a, b = parse_rule("kind=errorframe,rate=0.01"), parse_rule("kind=errorframe,rate=0.01")
    assert a.ids is None and a.dirs == {"f2p", "p2f"} and a.seed == b.seed  # reproducible
    assert parse_rule("kind=errorframe,rate=0.02").seed != a.seed           # but per rule
    assert parse_rule("id=0x110,kind=stuck,at=2.0").window[0] == 2.0


def cli(args, capsys):
    rc = gwm.main(args)
    cap = capsys.readouterr()
    return rc, cap.out, cap.err


def test_cli_rule_errors_exit_2_with_one_line(tmp_path, capsys):
    rc, out, err = cli(["--check", "--fault", "id=0x110,kind=drop,rat=0.05"], capsys)
    assert rc == 2 and out == ""
    assert err.count("\n") == 1 and "iwip-gateway: rule 'id=0x110,kind=drop,rat=0.05': " \
        "unknown key 'rat'" in err
    f = tmp_path / "bad.rules"
    f.write_text("# comment\nid=0x110,kind=drop,rate=0.1   # fine\n\nid=0x120,kind=delay,ms=abc\n")
    rc, out, err = cli(["--check", "--faults", str(f)], capsys)
    assert rc == 2 and err.count("\n") == 1
    assert f"{f}:4: rule 'id=0x120,kind=delay,ms=abc': ms: not a number" in err
    rc, out, err = cli(["--check", "--faults", str(tmp_path / "missing")], capsys)
    assert rc == 2 and "cannot read" in err and err.count("\n") == 1
    rc, out, err = cli(["--frobnicate"], capsys)
    assert rc == 2 and err.count("\n") == 1 and "unrecognized arguments" in err


def test_cli_check_lists_rules_from_file_and_options(tmp_path, capsys):
    f = tmp_path / "ok.rules"
    f.write_text("id=0x110,kind=burst,len=5,every=200  # bursts\nkind=errorframe,rate=0.01\n")
    rc, out, err = cli(["--check", "--faults", str(f), "--fault", "id=0x120,kind=delay,ms=4"],
                       capsys)
    assert rc == 0, err
    lines = out.splitlines()
    assert len(lines) == 3
    assert lines[0].startswith("rule 1: id=0x110,kind=burst,len=5,every=200 (seed=")
    assert lines[2].startswith("rule 3: id=0x120,kind=delay,ms=4")


def test_bus_that_cannot_be_opened_exits_3_naming_the_channel(tmp_path, capsys):
    rc, out, err = cli(["-i", "socketcan", "--fw-channel", "iwipnosuch0", "--plant-channel",
                        "iwipnosuch1", "--log", str(tmp_path / "f.csv")], capsys)
    assert rc == 3 and out == ""
    assert err.count("\n") == 1 and "cannot open socketcan channel iwipnosuch0" in err
    assert "Traceback" not in err


def test_same_bus_on_both_sides_is_refused(capsys):
    rc, out, err = cli(["-i", "virtual", "--fw-channel", "x", "--plant-channel", "x"], capsys)
    assert rc == 2 and "same bus" in err


# --------------------------------------------------------------------------- engine

def test_no_rule_forwards_everything_at_once_and_unchanged():
    eng = engine()
    out = feed(eng, 100)
    assert [seq(m) for _, _, m in out] == list(range(100))
    assert all(rel == 100.0 + i * 0.005 for i, rel, _ in out)
    assert eng.events == []


def test_random_drop_rate_is_binomial_and_reproducible():
    n, p = 20000, 0.05
    rule = "id=0x110,dir=p2f,kind=drop,rate=0.05,seed=1"

    def dropped(*rules):
        eng = engine(*rules)
        kept = {i for i, _, m in feed(eng, n) if m.arbitration_id == 0x110}
        return sorted(set(range(n)) - kept), eng

    d1, eng = dropped(rule)
    sd = math.sqrt(n * p * (1 - p))
    assert abs(len(d1) - n * p) < 5 * sd, len(d1)
    assert len(eng.events) == len(d1) and {e.kind for e in eng.events} == {"drop"}
    assert dropped(rule)[0] == d1                                         # same seed
    assert dropped(rule.replace("seed=1", "seed=2"))[0] != d1             # other seed
    # another rule (its own stream) before it does not change its draws
    d3, _ = dropped("id=0x110,kind=corrupt,rate=0.3,seed=9", rule)
    assert d3 == d1
    # the other direction is not touched
    eng = engine(rule)
    assert len(feed(eng, 1000, direction="f2p")) == 1000


def test_burst_drops_exactly_len_consecutive_frames_every_period():
    eng = engine("id=0x110,kind=burst,len=5,every=200")
    out = feed(eng, 1000)
    kept = [i for i, _, _ in out]
    lost = sorted(set(range(1000)) - set(kept))
    assert lost == [k * 200 + j for k in range(5) for j in range(5)]
    assert len(eng.events) == 25


def test_single_burst_from_a_frame_index_and_from_a_time():
    out = feed(engine("id=0x110,kind=burst,len=5,at_frame=37"), 200)
    assert sorted(set(range(200)) - {i for i, _, _ in out}) == [37, 38, 39, 40, 41]
    # t = i * 5 ms from the first frame: at = 1.0 s is frame 200
    out = feed(engine("id=0x110,kind=burst,len=5,at=1.0"), 400)
    assert sorted(set(range(400)) - {i for i, _, _ in out}) == [200, 201, 202, 203, 204]
    out = feed(engine("id=0x110,kind=burst,len=3,every=10,count=2,at_frame=5"), 100)
    assert sorted(set(range(100)) - {i for i, _, _ in out}) == [5, 6, 7, 15, 16, 17]


def test_fixed_delay_release_time_is_exact():
    eng = engine("id=0x120,kind=delay,ms=4")
    out = feed(eng, 50, cid=0x120, direction="f2p")
    assert [i for i, _, _ in out] == list(range(50))
    for i, rel, m in out:
        assert rel == pytest.approx(100.0 + i * 0.005 + 0.004, abs=1e-12)
    assert all(e.details.startswith("delay_ms=4.000") for e in eng.events)
    # other ids are not delayed
    assert feed(eng, 3, cid=0x110)[0][1] == 100.0


def test_random_delays_stay_in_bounds_and_keep_order_unless_reorder():
    ev = engine("id=0x110,kind=delay,dist=uniform,min=0,max=20,seed=4")
    out = feed(ev, 2000, period=0.001)
    rels = [rel for _, rel, _ in out]
    assert [seq(m) for _, _, m in out] == list(range(2000))
    assert rels == sorted(rels)                              # order kept (per id)
    for (i, rel, _), e in zip(out, ev.events):
        d = float(e.details.split()[0].split("=")[1])
        assert 0 <= d <= 20 and rel >= 100.0 + i * 0.001 + d / 1000 - 1e-6
    free = engine("id=0x110,kind=delay,dist=uniform,min=0,max=20,seed=4,reorder=1")
    out = feed(free, 2000, period=0.001)
    order = [seq(m) for _, _, m in sorted(out, key=lambda x: x[1])]
    assert order != list(range(2000))                        # overtaking allowed
    for i, rel, _ in out:
        assert 0 <= (rel - (100.0 + i * 0.001)) * 1000 <= 20 + 1e-9
    nrm = engine("id=0x110,kind=delay,dist=normal,mean=4,sd=2,min=1,max=6,seed=5,reorder=1")
    ds = [(rel - (100.0 + i * 0.005)) * 1000 for i, rel, _ in feed(nrm, 5000)]
    assert min(ds) >= 1 - 1e-9 and max(ds) <= 6 + 1e-9
    assert 3.5 < statistics.mean(ds) < 4.5 and min(ds) == pytest.approx(1) and \
        max(ds) == pytest.approx(6)  # clipped at the bounds


def test_duplicates_appear_twice():
    eng = engine("id=0x110,kind=duplicate,rate=0.1,seed=7")
    out = feed(eng, 1000)
    c = collections.Counter(seq(m) for _, _, m in out)
    twice = sorted(k for k, v in c.items() if v == 2)
    assert set(c.values()) <= {1, 2} and len(c) == 1000
    assert len(twice) == len(eng.events) and 50 < len(twice) < 150
    assert [seq(m) for _, _, m in out] == sorted(seq(m) for _, _, m in out)  # copy right after
    out = feed(engine("id=0x110,kind=dup,copies=2,gap_ms=1"), 3)
    assert [(seq(m), round((rel - 100.0) * 1000, 6)) for _, rel, m in out] == \
        [(0, 0), (0, 1), (0, 2), (1, 5), (1, 6), (1, 7), (2, 10), (2, 11), (2, 12)]


def test_reorder_swaps_a_frame_with_the_next_of_its_id():
    eng = engine("id=0x110,kind=reorder,rate=0.2,seed=11")
    out = feed(eng, 2000)
    order = [seq(m) for _, _, m in out]
    held = [int.from_bytes(e.before[:4], "little") for e in eng.events]
    assert 300 < len(held) < 500 and sorted(order) == list(range(len(order)))
    expect = list(range(2000))
    for h in held:
        p = expect.index(h)
        expect[p], expect[p + 1] = expect[p + 1], expect[p]
    # the last frame may still be held (released by expire/flush)
    assert order == [x for x in expect if x in set(order)]
    assert len(order) in (2000, 1999)
    # a held frame without a successor goes out after hold_ms
    eng = engine("id=0x110,kind=reorder,hold_ms=20")
    assert eng.process(frame(0x110, 0), "p2f", 1.0) == []
    assert eng.next_deadline() == pytest.approx(1.02)
    assert eng.expire(1.01) == []
    rel, d, m = eng.expire(1.02)[0]
    assert (rel, d, seq(m)) == (1.02, "p2f", 0) and eng.reorder_expired == 1


def test_corrupt_flips_exactly_bits_and_is_logged():
    for bits in (1, 2, 5):
        eng = engine(f"id=0x110,kind=corrupt,bits={bits},seed=3")
        for i, _, m in feed(eng, 500):
            x = int.from_bytes(bytes(m.data), "little") ^ int.from_bytes(frame(0x110, i).data,
                                                                          "little")
            assert bin(x).count("1") == bits
        for e in eng.events:
            pos = [int(b) for b in e.details.split("=")[1].split()]
            x = int.from_bytes(e.before, "little") ^ int.from_bytes(e.after, "little")
            assert len(pos) == bits and x == sum(1 << p for p in pos)
    eng = engine("id=0x110,kind=corrupt,rate=0.01,seed=3")
    n = len(feed(eng, 20000)) and len(eng.events)
    assert abs(n - 200) < 5 * math.sqrt(200)


def test_stuck_repeats_the_data_before_at():
    eng = engine("id=0x110,kind=stuck,at=1.0")   # frame 200 is at t = 1.0 s
    out = feed(eng, 400)
    assert len(out) == 400
    assert [seq(m) for _, _, m in out[:200]] == list(range(200))
    assert all(seq(m) == 199 for _, _, m in out[200:])
    assert len(eng.events) == 200 and all(e.after == bytes(frame(0x110, 199).data)
                                          for e in eng.events)
    out = feed(engine("id=0x110,kind=stuck,at_frame=10,until_frame=20"), 30)
    assert [seq(m) for _, _, m in out] == list(range(10)) + [9] * 10 + list(range(20, 30))


def test_silence_forwards_none_after_at():
    eng = engine("id=0x110,kind=silence,at=2.0")
    out = feed(eng, 1000) + feed(eng, 10, cid=0x111)
    assert [i for i, _, m in out if m.arbitration_id == 0x110] == list(range(400))
    assert len([m for _, _, m in out if m.arbitration_id == 0x111]) == 10
    assert len(eng.events) == 600


def test_time_origin_sync_and_at_sync():
    eng = engine("id=0x110,kind=silence,at=0.5", origin="sync")
    out = []
    for i in range(300):
        now = 10.0 + i * 0.005
        if i == 100:  # the first SYNC comes late: t = 0 there
            eng.process(can.Message(arbitration_id=0x080, is_extended_id=False,
                                    data=(65500).to_bytes(2, "little")), "p2f", now)
        out += eng.process(frame(0x110, i), "p2f", now)
    assert len(out) == 200  # silent from frame 200 (t = 0.5 s after the SYNC) on
    eng = engine("id=0x110,kind=silence,at_sync=65540")  # the counter wraps: unwrapped
    kept = 0
    for k in range(100):
        eng.process(can.Message(arbitration_id=0x080, is_extended_id=False,
                                data=((65500 + k) & 0xFFFF).to_bytes(2, "little")), "p2f", k)
        kept += len(eng.process(frame(0x110, k), "p2f", k))
    assert kept == 40


def test_error_frames_at_a_rate_and_once_at_a_time():
    eng = engine("kind=errorframe,rate=0.01,seed=5")
    out = feed(eng, 20000)
    errs = [m for _, _, m in out if m.is_error_frame]
    assert len([m for _, _, m in out if not m.is_error_frame]) == 20000
    assert abs(len(errs) - 200) < 5 * math.sqrt(200) and len(errs) == len(eng.events)
    eng = engine("kind=errorframe,dir=f2p,at=1.0")
    out = feed(eng, 400, cid=0x120, direction="f2p")
    idx = [i for i, _, m in out if m.is_error_frame]
    assert idx == [200] and len(eng.events) == 1
    out = feed(engine("kind=errorframe,every=100,count=3"), 1000)
    assert [i for i, _, m in out if m.is_error_frame] == [0, 100, 200]


def test_rules_chain_in_order():
    eng = engine("id=0x110,kind=drop,rate=0.5,seed=1", "id=0x110,kind=corrupt,bits=1,seed=2")
    out = feed(eng, 1000)
    kinds = collections.Counter(e.kind for e in eng.events)
    assert kinds["drop"] + kinds["corrupt"] == 1000 and kinds["corrupt"] == len(out)


# --------------------------------------------------------------------------- E2E CRC

C_E2E = r"""
#include <stdio.h>
#include <stdint.h>
#include "e2e.h"
static int hex8(const char *s, uint8_t f[8]) {
    for (int i = 0; i < 8; i++) {
        unsigned v;
        if (sscanf(s + 2 * i, "%2x", &v) != 1) {
            return -1;
        }
        f[i] = (uint8_t)v;
    }
    return 0;
}
int main(void) {
    char line[128], cmd[16], hex[17]; unsigned id, cnt; uint8_t f[8];
    while (fgets(line, sizeof line, stdin)) {
        if (sscanf(line, "%15s %x %16s %u", cmd, &id, hex, &cnt) < 3 || hex8(hex, f)) return 2;
        if (cmd[0] == 'p') {
            uint8_t c = (uint8_t)cnt;
            e2e_protect(f, (uint16_t)id, &c);
            for (int i = 0; i < 8; i++) {
                printf("%02x", f[i]);
            }
            printf("\n");
        } else {
            e2e_rx_t rx;
            e2e_rx_init(&rx, 1);
            printf("%d\n", (int)e2e_check(&rx, f, (uint16_t)id));
        }
    }
    return 0;
}
"""


@pytest.fixture(scope="module")
def c_e2e(tmp_path_factory):
    d = tmp_path_factory.mktemp("e2e")
    src, exe = d / "e2e_drv.c", str(d / "e2e_drv")
    src.write_text(C_E2E)
    cmd = [os.environ.get("CC", "cc"), "-std=c99", "-Wall", "-Werror", "-Ifirmware/protocol",
           str(src), "firmware/protocol/e2e.c", "-o", exe]
    r = subprocess.run(cmd, capture_output=True, text=True, cwd=ROOT, timeout=120)
    assert r.returncode == 0, r.stderr

    def run(lines):
        r = subprocess.run([exe], input="".join(x + "\n" for x in lines), capture_output=True,
                           text=True, timeout=60)
        assert r.returncode == 0, r.stderr
        out = r.stdout.splitlines()
        assert len(out) == len(lines)
        return out
    return run


def e2e_frames(n=100):
    """cantools-built frames of the three E2E messages, protected by the Python CRC
    (FW_MotorCmd in each of its modes, chosen at random)."""
    import random

    rng = random.Random(42)
    out = []
    for cid, name in E2E.items():
        m = DB.get_message_by_name(name)
        alive, crc = E2E_SIGNALS[name]
        mux = next((s for s in m.signals if s.is_multiplexer), None)
        modes = sorted({i for s in m.signals for i in (s.multiplexer_ids or [])}
                       | set(mux.choices or {})) if mux is not None else []
        for k in range(n):
            vals = {}
            sel = rng.choice(modes) if mux is not None else None  # FW_MotorCmd's CmdMode
            for s in m.signals:
                if s.is_multiplexer:
                    vals[s.name] = sel
                    continue
                if s.multiplexer_ids is not None and sel not in s.multiplexer_ids:
                    continue  # not carried in this mode
                lo = -(1 << (s.length - 1)) if s.is_signed else 0
                hi = (1 << (s.length - 1)) - 1 if s.is_signed else (1 << s.length) - 1
                sc, off = s.conversion.scale, s.conversion.offset
                if s.minimum is not None:
                    lo = max(lo, math.ceil(round((s.minimum - off) / sc, 6)))
                if s.maximum is not None:
                    hi = min(hi, math.floor(round((s.maximum - off) / sc, 6)))
                vals[s.name] = rng.randint(lo, hi)
            vals[alive], vals[crc] = 0, 0
            raw = DB.encode_message(name, vals, scaling=False)
            out.append((cid, name, raw, k % 16))
    return out


def test_python_crc_matches_the_c_e2e_code(c_e2e):
    frames = e2e_frames()
    c_out = c_e2e([f"p {cid:x} {raw.hex()} {cnt}" for cid, _, raw, cnt in frames])
    for (cid, name, raw, cnt), c_hex in zip(frames, c_out):
        py = gwm.e2e_protect(raw, cid, cnt)
        assert py.hex() == c_hex, name
        alive, crc = E2E_SIGNALS[name]
        dec = DB.decode_message(name, py, scaling=False)
        assert dec[alive] == cnt and dec[crc] == gwm.e2e_crc(py, cid) and gwm.e2e_valid(py, cid)
    assert gwm.crc8_j1850(b"123456789") == 0x4B
    # both against crccheck's Crc8SaeJ1850 (independent of e2e.c and iwip_tools.e2e):
    # byte 7 of the C-protected frame is the CRC of the data id (LE) and bytes 0..6
    for (cid, _, raw, cnt), c_hex in zip(frames, c_out):
        c_frame = bytes.fromhex(c_hex)
        assert c_frame[7] == Crc8SaeJ1850.calc(bytes([cid & 0xFF, cid >> 8]) + c_frame[:7])
        assert c_frame[6] >> 4 == cnt
    # C accepts them (E2E_INITIAL = 1); a frame copied to another id fails (E2E_WRONG_CRC = 5)
    assert set(c_e2e([f"c {cid:x} {gwm.e2e_protect(raw, cid, c).hex()} 0"
                      for cid, _, raw, c in frames])) == {"1"}
    assert set(c_e2e([f"c {cid ^ 1:x} {gwm.e2e_protect(raw, cid, c).hex()} 0"
                      for cid, _, raw, c in frames])) == {"5"}


@pytest.mark.parametrize("bits", [1, 2])
def test_corrupted_e2e_frames_are_all_rejected(c_e2e, bits):
    eng = engine(f"id=0x110|0x111|0x120,kind=corrupt,bits={bits},seed=8")
    frames = e2e_frames()
    outs = []
    for k, (cid, _, raw, cnt) in enumerate(frames):
        good = gwm.e2e_protect(raw, cid, cnt)
        (rel, m), = eng.process(can.Message(arbitration_id=cid, is_extended_id=False, data=good),
                                "p2f", k * 0.005)
        x = int.from_bytes(good, "little") ^ int.from_bytes(bytes(m.data), "little")
        assert bin(x).count("1") == bits
        assert not gwm.e2e_valid(bytes(m.data), cid)
        outs.append(f"c {cid:x} {bytes(m.data).hex()} 0")
    assert set(c_e2e(outs)) == {"5"}  # E2E_WRONG_CRC for every one


def test_crc8_detection_claim_of_the_docstring_exhaustively(c_e2e):
    """Every 1- and 2-bit error of an 8-byte E2E frame is detected; 198 of the 41 664
    3-bit errors are not (the module docstring's numbers). Some of those checked in C."""
    cid, _, raw, cnt = e2e_frames(1)[0]
    good = gwm.e2e_protect(raw, cid, cnt)
    base = int.from_bytes(good, "little")
    undetected = {}
    missed = []
    for k in (1, 2, 3):
        n = 0
        for bits in itertools.combinations(range(64), k):
            f = (base ^ sum(1 << b for b in bits)).to_bytes(8, "little")
            if gwm.e2e_valid(f, cid):
                n += 1
                missed.append(f)
        undetected[k] = n
    assert undetected == {1: 0, 2: 0, 3: 198}
    assert "198 of the 41 664 3-bit errors" in gwm.__doc__
    assert set(c_e2e([f"c {cid:x} {f.hex()} 0" for f in missed[:50]])) == {"1"}  # C agrees


# --------------------------------------------------------------------------- on virtual buses

class VirtualRig:
    """A Gateway between two fresh virtual channels, with a firmware-side and a
    plant-side endpoint bus."""

    def __init__(self, rules=(), **kw):
        n = next(_chan)
        self.fw_ch, self.pl_ch = f"gw-test-fw-{n}", f"gw-test-pl-{n}"
        self.gw_fw = can.Bus(interface="virtual", channel=self.fw_ch)
        self.gw_pl = can.Bus(interface="virtual", channel=self.pl_ch)
        self.fw = can.Bus(interface="virtual", channel=self.fw_ch)
        self.pl = can.Bus(interface="virtual", channel=self.pl_ch)
        self.engine = FaultEngine([parse_rule(r) for r in rules])
        self.gw = Gateway(self.gw_fw, self.gw_pl, self.engine, **kw)
        self.gw.start()

    def close(self, drain=1.0):
        self.gw.stop.set()
        self.gw.finish(drain=drain)
        for b in (self.gw_fw, self.gw_pl, self.fw, self.pl):
            b.shutdown()


def recv_all(bus, quiet=0.3):
    out = []
    while True:
        m = bus.recv(quiet)
        if m is None:
            return out
        out.append((time.monotonic(), m))


def test_virtual_forwarding_both_directions_with_drop_and_dup():
    rig = VirtualRig(["id=0x110,dir=p2f,kind=drop,rate=0.1,seed=1",
                      "id=0x120,dir=f2p,kind=duplicate,rate=1"])
    try:
        for i in range(300):
            rig.pl.send(frame(0x110, i))
            rig.fw.send(frame(0x120, i))
        got_fw = recv_all(rig.fw)
        got_pl = recv_all(rig.pl)
    finally:
        rig.close()
    ref = engine("id=0x110,dir=p2f,kind=drop,rate=0.1,seed=1")
    want = [seq(m) for _, _, m in feed(ref, 300)]
    assert [seq(m) for _, m in got_fw] == want          # same draws as the pure engine
    assert [seq(m) for _, m in got_pl] == [i for i in range(300) for _ in (0, 1)]
    c = rig.gw.counts()
    assert c["p2f"]["0x110"]["rx"] == 300 and c["p2f"]["0x110"]["forwarded"] == len(want)
    assert c["p2f"]["0x110"]["faults"]["drop"] == 300 - len(want)
    assert c["f2p"]["0x120"]["forwarded"] == 600 and c["f2p"]["0x120"]["faults"]["duplicate"] == 300


def test_virtual_delay_of_4_ms():
    rig = VirtualRig(["id=0x120,kind=delay,ms=4"])
    sent, got = {}, {}

    def rx():
        while len(got) < 200:
            m = rig.pl.recv(2.0)
            if m is None:
                return
            got[seq(m)] = time.monotonic()

    th = threading.Thread(target=rx)
    th.start()
    try:
        for i in range(200):
            sent[i] = time.monotonic()
            rig.fw.send(frame(0x120, i))
            time.sleep(0.005)
        th.join(10)
    finally:
        rig.close()
    assert sorted(got) == list(range(200))
    d = sorted((got[i] - sent[i]) * 1000 for i in range(200))
    assert d[0] >= 4.0 - 0.01                   # never early
    assert statistics.median(d) < 4.0 + 2.0     # within tolerance on a loaded host


def test_virtual_delay_queue_overflow_is_counted_and_logged(tmp_path):
    flog = gwm.FaultLog(str(tmp_path / "f.csv"))
    rig = VirtualRig(["id=0x120,kind=delay,ms=500"], max_queue=10, fault_log=flog)
    try:
        for i in range(30):
            rig.fw.send(frame(0x120, i))
        time.sleep(0.2)
    finally:
        rig.close(drain=2.0)
        flog.close()
    assert rig.gw.overflow == 20
    assert rig.gw.sent[("f2p", 0x120)] == 10
    rows = list(csv.DictReader(open(tmp_path / "f.csv")))
    assert collections.Counter(r["kind"] for r in rows) == {"delay": 30, "overflow": 20}


def _run_cli(args, traffic, timeout=20):
    """iwip-gateway's run() in a thread on fresh virtual channels; traffic(fw, pl)
    drives the endpoints; returns (rc, stdout, fw endpoint frames, plant frames)."""
    n = next(_chan)
    fw_ch, pl_ch = f"gw-cli-fw-{n}", f"gw-cli-pl-{n}"
    fw = can.Bus(interface="virtual", channel=fw_ch)
    pl = can.Bus(interface="virtual", channel=pl_ch)
    stop, ready = threading.Event(), threading.Event()
    out = io.StringIO()
    res = {}

    def target():
        try:
            res["rc"] = gwm.run(["-i", "virtual", "--fw-channel", fw_ch, "--plant-channel", pl_ch,
                                 "-q", *args], stop=stop, ready=ready, out=out)
        except ToolError as e:
            res["rc"] = ("error", str(e))

    th = threading.Thread(target=target)
    th.start()
    assert ready.wait(10)
    try:
        traffic(fw, pl, stop)
        th.join(timeout)
        got_fw, got_pl = recv_all(fw, 0.1), recv_all(pl, 0.1)
    finally:
        stop.set()
        th.join(10)
        fw.shutdown()
        pl.shutdown()
    return res.get("rc"), out.getvalue(), got_fw, got_pl


def test_cli_max_frames_json_and_fault_log(tmp_path):
    log, js = tmp_path / "faults.jsonl", tmp_path / "counts.json"

    def traffic(fw, pl, stop):
        for i in range(1000):
            pl.send(frame(0x110, i))
        time.sleep(0.5)  # all 0x110 first: then --max-frames ends in the middle of the 0x120
        for i in range(1000):
            fw.send(frame(0x120, i))

    rc, out, got_fw, got_pl = _run_cli(
        ["--max-frames", "1500", "--log", str(log), "--json", str(js),
         "--fault", "id=0x110,kind=corrupt,rate=0.2,seed=3",
         "--fault", "id=0x120,kind=silence,at_frame=400"], traffic)
    assert rc == 0, out
    doc = json.loads(js.read_text())
    assert doc["received"] == 1500 and doc["reason"] == "max-frames"
    recs = [json.loads(x) for x in log.read_text().splitlines()]
    assert len(recs) == doc["injected"] == doc["fault_log_records"]
    kinds = collections.Counter(r["kind"] for r in recs)
    c = doc["counts"]
    assert kinds["corrupt"] == c["p2f"]["0x110"]["faults"]["corrupt"]
    assert kinds["silence"] == c["f2p"]["0x120"]["faults"]["silence"] == 100
    assert c["p2f"]["0x110"]["rx"] == 1000 and c["f2p"]["0x120"]["rx"] == 500
    assert len(got_pl) == 400 and len(got_fw) == 1000
    for r in recs:
        if r["kind"] == "corrupt":
            x = int(r["before"], 16) ^ int(r["after"], 16)
            assert bin(x).count("1") == 1
    assert f"1500 frames received, {1400} forwarded, {doc['injected']} faults injected" in out


def test_bus_failure_mid_run_exits_3_with_one_line(tmp_path, capsys):
    n = next(_chan)

    def hook(gw):
        def broken(timeout=None):
            raise can.CanOperationError("Network is down [Error Code 100]")
        gw.in_bus["p2f"].recv = broken

    rc = gwm.run(["-i", "virtual", "--fw-channel", f"gw-fail-fw-{n}", "--plant-channel",
                  f"gw-fail-pl-{n}", "-q", "--log", str(tmp_path / "f.csv")],
                 out=io.StringIO(), gateway_hook=hook)
    err = capsys.readouterr().err
    assert rc == 3 and err.count("\n") == 1
    assert "bus error: receive from" in err and "Network is down" in err


def test_cli_duration_stops_by_itself(tmp_path):
    t0 = time.monotonic()
    rc, out, _, _ = _run_cli(["--duration", "0.5", "--log", str(tmp_path / "f.csv")],
                             lambda fw, pl, stop: None)
    assert rc == 0 and "(duration)" in out and time.monotonic() - t0 < 5
    assert (tmp_path / "f.csv").read_text().splitlines() == [",".join(gwm.LOG_COLUMNS)]


# a subprocess that carries its own traffic: the virtual bus is per process
_DRIVER = r"""
import sys, threading, time, can
from can.interfaces import virtual
from iwip_tools import gateway
n = int(sys.argv[1])
got = []
def traffic():
    while len(virtual.channels.get("pl", [])) < 1 or len(virtual.channels.get("fw", [])) < 1:
        time.sleep(0.01)
    time.sleep(0.1)
    fw = can.Bus(interface="virtual", channel="fw")
    pl = can.Bus(interface="virtual", channel="pl")
    def rx():
        while True:
            m = fw.recv(0.5)
            if m is not None:
                got.append(m)
    threading.Thread(target=rx, daemon=True).start()
    for i in range(n):
        pl.send(can.Message(arbitration_id=0x110, is_extended_id=False,
                            data=i.to_bytes(4, "little") + bytes(4)))
        if i % 100 == 0:
            time.sleep(0.001)
    print("SENT", flush=True, file=sys.stderr)
threading.Thread(target=traffic, daemon=True).start()
rc = gateway.main(["-i", "virtual", "--fw-channel", "fw", "--plant-channel", "pl", *sys.argv[2:]])
print(f"RECEIVED {len(got)}", file=sys.stderr, flush=True)
sys.exit(rc)
"""


def _wait_line(stream, needle, timeout=20):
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


@pytest.mark.parametrize("suffix", [".csv", ".jsonl"])
def test_sigterm_leaves_a_complete_fault_log(tmp_path, suffix):
    log, js = tmp_path / f"faults{suffix}", tmp_path / "counts.json"
    n = 4000
    p = subprocess.Popen([sys.executable, "-c", _DRIVER, str(n), "--log", str(log),
                          "--json", str(js),
                          "--fault", "id=0x110,kind=drop,rate=0.05,seed=1",
                          "--fault", "id=0x110,kind=delay,ms=2,rate=0.1,seed=2",
                          "--fault", "id=0x110,kind=corrupt,rate=0.05,seed=3"],
                         env=ENV, cwd=tmp_path, text=True, stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE)
    try:
        _wait_line(p.stderr, "SENT")
        time.sleep(0.5)
        p.send_signal(signal.SIGTERM)
        out, err = p.communicate(timeout=20)
    finally:
        p.kill()
    assert p.returncode == 0, err
    doc = json.loads(js.read_text())
    assert doc["reason"] == "stopped" and doc["received"] == n
    if suffix == ".csv":
        recs = list(csv.DictReader(open(log, newline="")))
    else:
        recs = [json.loads(x) for x in log.read_text().splitlines()]
    kinds = collections.Counter(r["kind"] for r in recs)
    assert len(recs) == doc["injected"] == doc["fault_log_records"]
    assert dict(kinds) == doc["counts"]["p2f"]["0x110"]["faults"]
    # the same draws as the pure engine
    ref = engine("id=0x110,kind=drop,rate=0.05,seed=1", "id=0x110,kind=delay,ms=2,rate=0.1,seed=2",
                 "id=0x110,kind=corrupt,rate=0.05,seed=3")
    outs = feed(ref, n, period=0.0)
    assert dict(collections.Counter(e.kind for e in ref.events)) == dict(kinds)
    received = int(err.split("RECEIVED ")[1].split()[0])
    assert received == len(outs) == doc["forwarded"]
