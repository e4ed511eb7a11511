"""iwip-inject: the profiles' samples, one set-point per SYNC on python-can's
virtual bus, free-running timing, sensor-fault timing, and one-line errors."""
import math
import os
import socket
import subprocess
import sys
import threading
import time
import uuid

import can
import pytest
from crccheck.crc import Crc8SaeJ1850

from iwip_tools import inject
from iwip_tools.common import TE, load_dbc
from iwip_tools.inject import (Chirp, Constant, Pulse, Ramp, SensorFault, Sine, Step, Sum,
                               Table, load_csv)

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
FIXTURES = os.path.join(os.path.dirname(__file__), "fixtures")
DB = load_dbc()
DIST = DB.get_message_by_name("TOOL_Disturbance")
CTL = DB.get_message_by_name("TOOL_SimControl")


# ------------------------------------------------------------------ profiles

def test_constant_and_window():
    c = Constant(0.002, start=1.0, duration=2.0)
    assert c(0.999) == 0.0
    assert c(1.0) == 0.002
    assert c(2.999) == 0.002
    assert c(3.0) == 0.0          # [start, start + duration)
    assert Constant(-0.001)(1e6) == -0.001  # no duration: no end


def test_step():
    s = Step(0.01, offset=0.001, at=0.5, start=1.0)
    assert s(0.5) == 0.0                       # before the window
    assert s(1.0) == pytest.approx(0.001)     # offset inside the window
    assert s(1.499) == pytest.approx(0.001)
    assert s(1.5) == pytest.approx(0.011)     # offset + amplitude from tau = at
    assert s(100.0) == pytest.approx(0.011)
    # at the exact sample t = k * Te (inexact in floating point) the step is there
    assert Step(1.0, start=0.1)(20 * TE) == 1.0


def test_ramp_slope_and_hold():
    r = Ramp(0.002, offset=0.001, start=1.0)
    for t in (1.0, 1.5, 3.0, 11.0):
        assert r(t) == pytest.approx(0.001 + 0.002 * (t - 1.0))
    assert (r(2.0) - r(1.5)) / 0.5 == pytest.approx(0.002)
    h = Ramp(0.004, rise=0.5)
    assert h(0.25) == pytest.approx(0.001)
    assert h(0.5) == pytest.approx(0.002)
    assert h(5.0) == pytest.approx(0.002)     # held after the rise


def test_sine_amplitude_phase_offset():
    A, f = 0.005, 2.0
    s = Sine(A, f)
    assert s(0.0) == pytest.approx(0.0, abs=1e-15)
    assert s(1 / (4 * f)) == pytest.approx(A)       # peak a quarter period in
    assert s(3 / (4 * f)) == pytest.approx(-A)
    assert s(1 / f) == pytest.approx(0.0, abs=1e-15)
    c = Sine(A, f, phase=90.0, offset=0.001)      # cosine on an offset
    assert c(0.0) == pytest.approx(0.001 + A)
    assert c(1 / (2 * f)) == pytest.approx(0.001 - A)
    d = Sine(A, f, start=1.0)                     # tau = t - start: starts at 0 at t = 1
    assert d(1.0) == pytest.approx(0.0, abs=1e-15)
    assert d(1.0 + 1 / (4 * f)) == pytest.approx(A)
    assert d(0.9) == 0.0
    ts = [k * TE for k in range(400)]
    assert max(abs(s(t)) for t in ts) == pytest.approx(A, rel=1e-3)


def test_chirp_instantaneous_frequency():
    f0, f1, T, A = 1.0, 5.0, 4.0, 0.003
    c = Chirp(A, f0, f1, T, start=1.0)
    assert c.instantaneous_frequency(1.0) == pytest.approx(f0)
    assert c.instantaneous_frequency(3.0) == pytest.approx(3.0)
    assert c.instantaneous_frequency(5.0) == pytest.approx(f1)
    # the local period (between zero crossings two apart) is 1 / f_inst there
    dt = 1e-5
    for t_mid in (1.5, 3.0, 4.5):
        zs, t, prev = [], t_mid, c(t_mid)
        while len(zs) < 3:
            t += dt
            cur = c(t)
            if (prev < 0) != (cur < 0):
                zs.append(t - dt * cur / (cur - prev))  # linear interpolation of the crossing
            prev = cur
        period = zs[2] - zs[0]
        assert 1.0 / period == pytest.approx(c.instantaneous_frequency(0.5 * (zs[0] + zs[2])),
                                             rel=2e-3)
    # and the phase is the integral of 2 pi f_inst (trapezoid over [start, t])
    for t_end in (2.0, 3.7):
        n = 20000
        h = (t_end - 1.0) / n
        integ = sum(c.instantaneous_frequency(1.0 + i * h) for i in range(1, n)) * h \
            + 0.5 * h * (f0 + c.instantaneous_frequency(t_end))
        assert c(t_end) == pytest.approx(A * math.sin(2 * math.pi * integ), abs=1e-9)
    assert c(0.99) == 0.0 and c(5.0) == 0.0       # only over the sweep
    # amplitude is preserved through the sweep
    ts = [1.0 + k * 1e-4 for k in range(40000)]
    assert max(abs(c(t)) for t in ts) == pytest.approx(A, rel=1e-4)
    with pytest.raises(inject.ProfileError):
        Chirp(A, f0, f1, None)


def test_pulse_duty_and_edges():
    p = Pulse(0.01, period=0.2, width=0.05, offset=0.001, start=0.5)
    assert p.duty == pytest.approx(0.25)
    assert p(0.4) == 0.0
    assert p(0.5) == pytest.approx(0.011)
    assert p(0.549) == pytest.approx(0.011)
    assert p(0.551) == pytest.approx(0.001)
    assert p(0.7) == pytest.approx(0.011)       # next period
    # duty cycle over many samples at Te
    ts = [0.5 + k * TE for k in range(4000)]    # 20 s = 100 periods, 40 samples each
    high = sum(1 for t in ts if p(t) > 0.005)
    assert high / len(ts) == pytest.approx(0.25, abs=1e-9)
    for bad in (dict(period=0.0, width=0.1), dict(period=0.1, width=0.2),
                dict(period=0.1, width=0.0)):
        with pytest.raises(inject.ProfileError):
            Pulse(0.01, **bad)


def test_sum_is_sum_of_parts():
    parts = [Sine(0.005, 1.0), Constant(0.002), Step(0.001, start=0.3),
             Pulse(0.004, 0.1, 0.03, start=0.2, duration=0.5)]
    s = Sum(parts)
    for k in range(300):
        t = k * TE
        assert s(t) == pytest.approx(sum(p(t) for p in parts), abs=1e-15)
    assert s.end == math.inf
    assert Sum([Constant(1.0, duration=2.0), Step(1.0, start=1.0, duration=4.0)]).end == 5.0


def test_table_interpolation_and_hold():
    tab = Table([1.0, 2.0, 4.0], [0.0, 0.01, -0.01])
    assert tab(0.5) == 0.0                          # before the first row: nothing
    assert tab(1.0) == pytest.approx(0.0)
    assert tab(1.5) == pytest.approx(0.005)         # linear
    assert tab(2.0) == pytest.approx(0.01)
    assert tab(3.0) == pytest.approx(0.0)
    assert tab(3.5) == pytest.approx(-0.005)
    assert tab(4.0) == pytest.approx(-0.01)
    assert tab(100.0) == pytest.approx(-0.01)       # last value held
    scaled = Table([0.0, 1.0], [0.0, 1.0], scale=0.01, offset=0.001, start=2.0)
    assert scaled(2.5) == pytest.approx(0.001 + 0.005)
    assert Table([0.0], [0.003])(7.0) == 0.003      # one row: held from its time on


def test_csv_fixture_and_header(tmp_path):
    times, values = load_csv(os.path.join(FIXTURES, "inject_c1.csv"))
    assert times == [0.0, 1.0, 2.0, 2.5, 4.0]
    assert values[1] == 0.004
    tab = Table.from_csv(os.path.join(FIXTURES, "inject_c1.csv"))
    assert tab(0.5) == pytest.approx(0.002)
    assert tab(2.25) == pytest.approx(0.001)
    assert tab(9.0) == 0.0
    f = tmp_path / "nohdr.csv"
    f.write_text("0, 1e-3\n\n0.5,2e-3\n")           # no header, spaces, blank line
    assert load_csv(str(f)) == ([0.0, 0.5], [1e-3, 2e-3])


@pytest.mark.parametrize("text,where", [
    ("t,c1\n0,0.001\n1,abc\n", ":3: 'abc' is not a number"),
    ("t,c1\n0,0.001\n2,0.002\n1,0.003\n", ":4: time 1 is not after"),
    ("t,c1\n0,0.001\n0,0.002\n", ":3: time 0 is not after"),
    ("", ": no data rows"),
    ("t,c1\n", ": no data rows"),
    ("0,0.001,7\n", ":1: expected 2 columns"),
    ("0,inf\n", ":1: 'inf' is not a finite number"),
    ("0,nan\n", ":1: 'nan' is not a finite number"),
])
def test_csv_validation(tmp_path, text, where):
    f = tmp_path / "bad.csv"
    f.write_text(text)
    with pytest.raises(inject.ProfileError) as e:
        load_csv(str(f))
    assert str(e.value).startswith(str(f))
    assert where in str(e.value)
    assert "\n" not in str(e.value)


def test_parse_profile_sum_and_faults():
    prof, faults = inject.parse_profile(
        "sine --amplitude 0.005 --freq 1 + constant --offset -0.002 "
        "+ sensor-fault stuck --start 3 --duration 0.5".split())
    assert [type(t) for t in prof.terms] == [Sine, Constant]
    assert prof(0.25) == pytest.approx(0.005 - 0.002)
    assert len(faults) == 1 and faults[0].mode == "stuck" and faults[0].end == 3.5
    prof, faults = inject.parse_profile(["sensor-fault", "offset", "--value", "0.01"])
    assert prof is None and faults[0].value == 0.01
    with pytest.raises(inject.ToolError):
        inject.parse_profile("sensor-fault stuck --duration 2 + sensor-fault dropout "
                             "--start 1".split())   # overlapping faults


# ------------------------------------------------------------------ bus loops

def _sync(c):
    return can.Message(arbitration_id=0x080, data=[c & 0xFF, c >> 8], is_extended_id=False)


def _dec(m):
    return DIST.decode(m.data, decode_choices=False)


class Injector:
    """run_sync / run_free in a thread on a fresh virtual channel, plus a peer bus."""

    def __init__(self, fn, *args, **kw):
        self.chan = f"inject-{uuid.uuid4().hex}"
        self.bus = can.Bus(interface="virtual", channel=self.chan)
        self.peer = can.Bus(interface="virtual", channel=self.chan)
        self.stop = threading.Event()
        self.result = {}

        def body():
            try:
                self.result["stats"] = fn(self.bus, *args, stop=self.stop, db=DB, **kw)
            except Exception as e:  # noqa: BLE001 - reported by the test
                self.result["error"] = e

        self.th = threading.Thread(target=body, daemon=True)
        self.th.start()

    def recv(self, timeout=2.0):
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            m = self.peer.recv(timeout=max(0.0, end - time.monotonic()))
            if m is not None and m.arbitration_id in (DIST.frame_id, CTL.frame_id):
                return m
        return None

    def finish(self, timeout=5.0):
        self.stop.set()
        self.th.join(timeout)
        assert not self.th.is_alive()
        rest = []
        while True:
            m = self.peer.recv(timeout=0.05)
            if m is None:
                break
            rest.append(m)
        self.bus.shutdown()
        self.peer.shutdown()
        if "error" in self.result:
            raise self.result["error"]
        return self.result["stats"], rest


PROFILE = Sum([Sine(0.005, 3.0), Constant(0.002), Pulse(0.001, 0.02, 0.005, start=0.01)])


def _unwrap(counters):
    k, out = counters[0], []
    for i, c in enumerate(counters):
        if i:
            k += (c - counters[i - 1]) & 0xFFFF
        out.append(k)
    return out


@pytest.mark.parametrize("counters", [list(range(0, 60)),
                                      list(range(65520, 65536)) + list(range(0, 40))],
                         ids=["0..59", "wrap-65535-0"])
def test_sync_one_setpoint_per_sync_lockstep(counters):
    """Like iwip-sim --sync-inject: SYNC k, wait for the set-point of k, next."""
    inj = Injector(inject.run_sync, PROFILE, idle=10.0)
    got = []
    for c in counters:
        inj.peer.send(_sync(c))
        m = inj.recv()
        assert m is not None, f"no set-point for SYNC {c}"
        got.append(m)
    st, rest = inj.finish()
    assert len(got) == len(counters)
    for c, k, m in zip(counters, _unwrap(counters), got):
        d = _dec(m)
        assert m.arbitration_id == 0x200 and m.dlc == 8
        assert d["DistApplyAt"] == c and d["DistMode"] == 0
        assert d["DistC1"] == round(PROFILE(k * TE) / 1e-8) * 1e-8
    # nothing else during the run; one final Off on stop
    assert [_dec(m)["DistMode"] for m in rest] == [1]
    assert _dec(rest[0])["DistApplyAt"] == 0xFFFF
    assert st.setpoints == len(counters) and st.off_frames == 1
    assert (st.first_k, st.last_k) == (_unwrap(counters)[0], _unwrap(counters)[-1])
    assert st.reason == "stop requested"


def test_sync_burst_and_duplicates():
    """All SYNCs at once (queued): still exactly one per distinct counter, in order;
    a repeated SYNC gets no second set-point; the run ends after --idle."""
    counters = list(range(65500, 65536)) + list(range(0, 100))
    inj = Injector(inject.run_sync, PROFILE, idle=0.3)
    for i, c in enumerate(counters):
        inj.peer.send(_sync(c))
        if i == 10:
            inj.peer.send(_sync(c))  # duplicate
    inj.th.join(10)
    st, rest = inj.finish()
    sets = [m for m in rest if _dec(m)["DistMode"] == 0]
    offs = [m for m in rest if _dec(m)["DistMode"] == 1]
    assert len(sets) == len(counters) and len(offs) == 1 and rest[-1] is offs[0]
    assert [_dec(m)["DistApplyAt"] for m in sets] == counters
    for k, m in zip(_unwrap(counters), sets):
        assert _dec(m)["DistC1"] == round(PROFILE(k * TE) / 1e-8) * 1e-8
    assert st.reason.startswith("run ended")


def test_sync_presend_step0():
    """presend (the command line's default): an extra set-point for step 0 before
    any SYNC, in case SYNC 0 was missed; every SYNC is still answered once."""
    inj = Injector(inject.run_sync, PROFILE, idle=10.0, presend=True)
    first = inj.recv()
    assert first is not None
    d = _dec(first)
    assert (d["DistApplyAt"], d["DistMode"]) == (0, 0)
    assert d["DistC1"] == round(PROFILE(0.0) / 1e-8) * 1e-8
    for c in range(5):
        inj.peer.send(_sync(c))
    time.sleep(0.3)
    st, rest = inj.finish()
    assert [_dec(m)["DistApplyAt"] for m in rest] == [0, 1, 2, 3, 4, 0xFFFF]
    assert st.setpoints == 5 and st.presend == 1 and (st.first_k, st.last_k) == (0, 4)
    assert "1 at start-up" in st.summary()
    # joining a run later: the same, the early frame is the only extra one
    inj = Injector(inject.run_sync, PROFILE, idle=10.0, presend=True)
    assert _dec(inj.recv())["DistApplyAt"] == 0
    for c in range(700, 705):
        inj.peer.send(_sync(c))
    time.sleep(0.3)
    st, rest = inj.finish()
    assert [_dec(m)["DistApplyAt"] for m in rest] == [700, 701, 702, 703, 704, 0xFFFF]
    assert (st.first_k, st.last_k) == (700, 704)


@pytest.mark.parametrize("kw", [dict(presend=False), dict(presend=True, origin="first")],
                         ids=["no-presend", "origin-first"])
def test_sync_announces_itself_without_a_presend(kw):
    """'iwip-sim --sync-inject' waits for the injector's first frame before SYNC 0
    (issue 14: it gave up after 1 s while the injector was still starting).
    Without the start-up set-point, the command line's injector sends one
    DistMode Off (apply now, C1 = 0) at once instead; then SYNCs as usual."""
    inj = Injector(inject.run_sync, PROFILE, idle=10.0, announce=True, **kw)
    first = inj.recv()
    assert first is not None
    d = _dec(first)
    assert (d["DistApplyAt"], d["DistMode"], d["DistC1"]) == (0xFFFF, 1, 0.0)
    for c in range(3):
        inj.peer.send(_sync(c))
    time.sleep(0.3)
    st, rest = inj.finish()
    assert [_dec(m)["DistApplyAt"] for m in rest] == [0, 1, 2, 0xFFFF]
    assert st.setpoints == 3 and st.presend == 0


def test_sync_startup_frame_repeats_until_the_first_sync():
    """A simulator started after the injector must see its start-up frame too
    ('iwip-sim --sync-inject' waits for it before SYNC 0): it goes out every
    0.2 s until the first SYNC, then never again."""
    inj = Injector(inject.run_sync, PROFILE, idle=10.0, presend=True, announce=True)
    time.sleep(0.75)
    early = []
    while (m := inj.peer.recv(timeout=0.05)) is not None:
        early.append(m)
    assert 3 <= len(early) <= 6, len(early)
    assert all((_dec(m)["DistApplyAt"], _dec(m)["DistMode"]) == (0, 0) for m in early)
    for c in range(3):
        inj.peer.send(_sync(c))
    time.sleep(0.6)
    st, rest = inj.finish()
    at = [_dec(m)["DistApplyAt"] for m in rest]
    # (a repeat may cross the first SYNC on a loaded machine: more zeros first)
    assert at[-4:] == [0, 1, 2, 0xFFFF] and set(at[:-4]) <= {0}, at


def test_sync_stop_after_and_time_origin_first():
    inj = Injector(inject.run_sync, Sum([Ramp(1.0)]), idle=10.0, stop_after=0.05,
                   origin="first")
    for c in range(1000, 1020):
        inj.peer.send(_sync(c))
    inj.th.join(5)
    st, rest = inj.finish()
    sets = [m for m in rest if _dec(m)["DistMode"] == 0]
    assert [_dec(m)["DistApplyAt"] for m in sets] == list(range(1000, 1010))
    assert [_dec(m)["DistC1"] for m in sets] == [round(i * TE / 1e-8) * 1e-8 for i in range(10)]
    assert "stop-after" in st.reason


def test_sync_sensor_fault_timing():
    """A fault on [0.05, 0.10) s acts on encoder samples k = 10..19: its SimControl
    goes out on SYNC 9, before step 9's set-point; None on SYNC 19."""
    faults = [SensorFault("offset", 0.01, start=0.05, duration=0.05)]
    inj = Injector(inject.run_sync, Sum([Constant(0.0)]), faults, idle=10.0)
    frames = []
    for c in range(30):
        inj.peer.send(_sync(c))
        while True:  # up to this step's set-point
            m = inj.recv()
            assert m is not None
            frames.append((c, m))
            if m.arbitration_id == 0x200:
                break
    inj.finish()
    ctl = [(c, CTL.decode(m.data, decode_choices=False)) for c, m in frames
           if m.arbitration_id == 0x201]
    assert [(c, d["SensorFault"]) for c, d in ctl] == [(9, 1), (19, 0)]
    assert ctl[0][1]["SensorFaultValue"] == pytest.approx(0.01)
    assert ctl[0][1]["SimCommand"] == 0
    ids9 = [m.arbitration_id for c, m in frames if c == 9]
    assert ids9 == [0x201, 0x200]


def test_sync_fault_only_sends_no_disturbance_and_cleans_up():
    inj = Injector(inject.run_sync, None, [SensorFault("dropout", start=0.02)], idle=10.0)
    for c in range(10):
        inj.peer.send(_sync(c))
    assert inj.recv() is not None
    time.sleep(0.2)
    st, rest = inj.finish()
    assert all(m.arbitration_id == 0x201 for m in rest)
    # the fault is still on when stopped: SensorFault None is sent on the way out
    assert CTL.decode(rest[-1].data, decode_choices=False)["SensorFault"] == 0
    assert st.setpoints == 0 and st.off_frames == 0 and st.control_frames == 2


def _crc8_j1850(data):
    """CRC-8 SAE J1850 from crccheck, so that the test does not take the
    sender's own function (iwip_tools.e2e) on trust."""
    return Crc8SaeJ1850.calc(bytes(data))


def _simctl_crc(data):
    """SimCtlCrc: over the data id 0x201 (LE: 01 02) then bytes 0..6."""
    return _crc8_j1850(bytes([0x01, 0x02]) + bytes(data[:7]))


def test_sim_control_frames_carry_crc_and_a_fresh_alive_counter():
    """TOOL_SimControl is E2E protected (data id 0x201): the simulator refuses a
    wrong SimCtlCrc or a SimCtlAlive that repeats the last one it accepted."""
    assert _crc8_j1850(b"123456789") == 0x4B  # the catalogue's check value
    faults = [SensorFault("stuck", start=0.01, duration=0.01),
              SensorFault("offset", 0.02, start=0.03, duration=0.01),
              SensorFault("dropout", start=0.05, duration=0.01)]
    inj = Injector(inject.run_sync, None, faults, idle=10.0)
    for c in range(14):
        inj.peer.send(_sync(c))
    time.sleep(0.3)
    st, rest = inj.finish()
    ctl = [m for m in rest if m.arbitration_id == 0x201]
    assert len(ctl) == st.control_frames == 6  # three faults on and off
    alive = []
    for m in ctl:
        d = CTL.decode(m.data, decode_choices=False)
        assert m.dlc == 8 and m.data[7] == _simctl_crc(m.data) == d["SimCtlCrc"], m
        assert d["SimCtlAlive"] == m.data[6] >> 4
        alive.append(d["SimCtlAlive"])
    # one more per frame (mod 16): no two consecutive frames share a counter
    assert all(b == (a + 1) % 16 for a, b in zip(alive, alive[1:])), alive
    assert [CTL.decode(m.data, decode_choices=False)["SensorFault"] for m in ctl] == \
        [2, 0, 1, 0, 3, 0]
    # a corrupted frame no longer matches (one flipped bit in the value)
    bad = bytearray(ctl[2].data)
    bad[2] ^= 0x01
    assert bad[7] != _simctl_crc(bad)
    # the process's counter runs on across senders: the next Tx goes on from there
    tx = inject.Tx(None, inject.Stats(), DB)
    assert tx.control(None).data[6] >> 4 == (alive[-1] + 1) % 16


def test_sim_control_stop_frame():
    """sim_control_frame: what a test or another tool sends for a Stop."""
    m = inject.sim_control_frame(CTL, 9, command=2)
    assert m.arbitration_id == 0x201 and len(m.data) == 8
    assert m.data[0] == 2 and m.data[6] >> 4 == 9 and m.data[7] == _simctl_crc(m.data)


def test_sim_control_alive_starts_at_random_per_process():
    """The first SimCtlAlive of a process is random (a fixed start would make a
    second injector's first frame repeat the first one's counter, and be
    refused): 4 fresh interpreters (24 if those 4 agree, a 1 in 4 096 chance) do
    not all start at the same value."""
    code = ("import sys; sys.path.insert(0, 'tools'); from iwip_tools import inject; "
            "print(inject._CTL_ALIVE.value)")
    starts = {subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                             cwd=ROOT, check=True).stdout.strip() for _ in range(4)}
    assert len(starts) > 1 or _more_starts(code, starts)


def _more_starts(code, starts):
    # 4 equal starts by chance: 1 in 16^3; then 20 more (1 in 16^23 all equal)
    for _ in range(20):
        starts.add(subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                                  cwd=ROOT, check=True).stdout.strip())
    return len(starts) > 1


def test_sync_wait_gives_up():
    inj = Injector(inject.run_sync, PROFILE, wait=0.2)
    inj.th.join(5)
    st, rest = inj.finish()
    assert st.reason == "no-sync" and st.setpoints == 0
    assert [(_dec(m)["DistApplyAt"], _dec(m)["DistMode"]) for m in rest] == [(0xFFFF, 1)]


def test_free_timer_ramp_no_drift():
    rate = 0.005
    inj = Injector(inject.run_free, Sum([Ramp(1.0)]), rate=rate, stop_after=0.2)
    t0 = time.monotonic()
    inj.th.join(5)
    elapsed = time.monotonic() - t0
    st, rest = inj.finish()
    sets = [m for m in rest if _dec(m)["DistMode"] == 0]
    assert all(_dec(m)["DistApplyAt"] == 0xFFFF for m in sets)
    ticks = [round(_dec(m)["DistC1"] / rate) for m in sets]  # C1 = tick time
    assert ticks == sorted(set(ticks)) and ticks[0] == 0 and ticks[-1] <= 39
    assert len(sets) + st.overruns == 40 == st.setpoints + st.overruns
    assert 0.19 <= elapsed < 1.0
    # the frames' timestamps sit on the 5 ms grid (no accumulated drift)
    ts = [m.timestamp for m in sets]
    for tick, t in zip(ticks, ts):
        assert abs((t - ts[0]) - (tick - ticks[0]) * rate) < 0.05
    assert _dec(rest[-1])["DistMode"] == 1


def test_free_constant_uses_send_periodic():
    calls = []

    def run(bus, profile, **kw):
        orig = bus.send_periodic

        def spy(msg, period, *a, **k):
            calls.append((msg, period))
            return orig(msg, period, *a, **k)
        bus.send_periodic = spy
        return inject.run_free(bus, profile, **kw)

    inj = Injector(run, Sum([Constant(0.002, start=0.05, duration=0.15)]), rate=0.005)
    inj.th.join(5)
    st, rest = inj.finish()
    assert len(calls) == 1 and calls[0][1] == 0.005
    d = _dec(calls[0][0])
    assert (d["DistC1"], d["DistApplyAt"], d["DistMode"]) == (0.002, 0xFFFF, 0)
    sets = [m for m in rest if _dec(m)["DistMode"] == 0]
    assert len(sets) >= 10 and all(_dec(m)["DistC1"] == 0.002 for m in sets)
    assert _dec(rest[-1])["DistMode"] == 1 and st.bcm
    first, last = sets[0].timestamp, sets[-1].timestamp
    assert 0.1 <= last - first <= 0.3


def test_free_sensor_fault_wall_clock():
    inj = Injector(inject.run_free, None, [SensorFault("stuck", start=0.05, duration=0.1)],
                   rate=0.005)
    t0 = time.monotonic()
    on = inj.recv()
    t_on = time.monotonic() - t0
    off = inj.recv()
    t_off = time.monotonic() - t0
    st, rest = inj.finish()
    assert CTL.decode(on.data, decode_choices=False)["SensorFault"] == 2
    assert CTL.decode(off.data, decode_choices=False)["SensorFault"] == 0
    # the injector's clock starts a little before ours: check the window it
    # keeps (0.1 s, on a 5 ms schedule), not absolute wall-clock instants
    assert t_on < 0.5 and t_off < 0.8
    assert t_off - t_on >= 0.1 - 0.015
    assert rest == [] and st.control_frames == 2


# ------------------------------------------------------------------ command line

ENV = dict(os.environ, PYTHONPATH=os.path.join(ROOT, "tools"))
for _k in ("CAN_INTERFACE", "CAN_CHANNEL", "CAN_BITRATE", "CAN_CONFIG"):
    ENV.pop(_k, None)


def cli(*args, timeout=30):
    return subprocess.run([sys.executable, "-m", "iwip_tools.inject", *args], cwd=ROOT,
                          env=ENV, capture_output=True, text=True, timeout=timeout)


def one_error(r, status=2):
    assert r.returncode == status, (r.returncode, r.stderr)
    lines = r.stderr.splitlines()
    assert len(lines) == 1, r.stderr
    assert lines[0].startswith("iwip-inject: ") and "Traceback" not in r.stderr
    return lines[0]


def _kernel_has_socketcan():
    try:
        socket.socket(socket.AF_CAN, socket.SOCK_RAW, socket.CAN_RAW).close()
        return True
    except (OSError, AttributeError):
        return False


def test_cli_help():
    r = cli("--help")
    assert r.returncode == 0 and r.stderr == ""
    for s in ("--interface", "--channel", "--bitrate", "--bus-kwargs", "--free", "--sync",
              "examples:", "chirp", "sensor-fault", "send_periodic", "--sync-inject"):
        assert s in r.stdout
    r = cli("chirp", "--help")
    assert r.returncode == 0 and "--freq-end" in r.stdout


def test_cli_unknown_interface():
    line = one_error(cli("-i", "nosuchiface", "constant", "--offset", "0.001"))
    assert "nosuchiface" in line


def test_cli_missing_channel():
    """A bus that cannot be opened is exit 3 (bus unavailable), as for every
    tool (docs/exit-status.md); 2 is for usage errors (an unknown -i)."""
    line = one_error(cli("-i", "socketcan", "-c", "vcan9", "constant", "--offset", "0.001"), 3)
    assert "vcan9" in line
    if not _kernel_has_socketcan():
        assert "SocketCAN" in line


@pytest.mark.parametrize("text,what", [
    ("t,c1\n0,0.001\n0.5,x1\n", ":3: 'x1' is not a number"),
    ("t,c1\n0,0.001\n0.5,0.002\n0.2,0.003\n", ":4: time 0.2 is not after"),
    ("", "no data rows"),
], ids=["non-numeric", "decreasing-time", "empty"])
def test_cli_malformed_csv(tmp_path, text, what):
    f = tmp_path / "c1.csv"
    f.write_text(text)
    line = one_error(cli("csv", str(f)))
    assert str(f) in line and what in line


@pytest.mark.parametrize("args,what", [
    (["sine", "--amplitude", "0.005", "--freq", "abc"], "not a number"),
    (["sine", "--amplitude", "0.005"], "--freq"),
    (["pulse", "--amplitude", "1", "--period", "1", "--width", "2"], "width"),
    (["chirp", "--amplitude", "1", "--freq", "1", "--freq-end", "2"], "--duration"),
    (["step", "--amplitude", "1", "--duration", "-1"], "duration must be > 0"),
    (["nosuchprofile"], "unknown profile"),
    (["sine", "--amplitude", "1", "--freq", "1", "+"], "empty term"),
    (["constant", "--offset", "1", "--free"], "global option"),
    ([], "no profile"),
    (["--rate-ms", "0", "--free", "constant", "--offset", "1"], "--rate-ms"),
    (["csv", "/nonexistent/c1.csv"], "cannot read"),
], ids=lambda x: x if isinstance(x, str) else None)
def test_cli_bad_values(args, what):
    assert what in one_error(cli(*args))


def test_cli_dry_run():
    r = cli("--dry-run", "--stop-after", "0.05", "sine", "--amplitude", "0.005", "--freq", "5",
            "+", "sensor-fault", "stuck", "--start", "0.02", "--duration", "0.01")
    assert r.returncode == 0, r.stderr
    rows = [l.split(",") for l in r.stdout.splitlines()]
    assert rows[0] == ["k", "t", "c1", "sensor_fault"] and len(rows) == 11
    assert [row[3] for row in rows[1:]] == ["none"] * 4 + ["stuck"] * 2 + ["none"] * 4
    assert float(rows[6][2]) == pytest.approx(0.005 * math.sin(2 * math.pi * 5 * 0.025), abs=1e-8)


def test_cli_sigterm_sends_off_and_exits_0():
    """The real entry point on a virtual bus: SIGTERM -> Off frame, summary, exit 0.
    (python-can's virtual bus is per process: only the exit path is checked here.)"""
    p = subprocess.Popen([sys.executable, "-m", "iwip_tools.inject", "-i", "virtual", "-c", "x",
                          "sine", "--amplitude", "0.001", "--freq", "1"], cwd=ROOT, env=ENV,
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    ready = p.stderr.readline()  # on the bus: the one line before any frame
    assert ready.startswith("iwip-inject: ready on ") and "channel x" in ready, ready
    p.terminate()
    out, err = p.communicate(timeout=10)
    assert p.returncode == 0, err
    assert err == ""
    assert out.count("\n") == 1 and "final Off sent" in out and "SIGTERM" in out
    assert out.startswith("iwip-inject: sync: ")  # --sync is the default


def test_a_profile_out_of_range_is_refused_before_any_frame():
    """Issue 14: 'sine --amplitude 30' failed at t = 0.130 s after frames were
    sent.  The whole range is checked first: one line, exit 2, nothing sent
    (the virtual bus is never opened, so no 'ready' line either)."""
    for args, needle in ((("sine", "--amplitude", "30", "--freq", "1", "--duration", "1"),
                          "at t = 0.130 s"),
                         (("sine", "--amplitude", "30", "--freq", "1"), "has no end"),
                         (("ramp", "--slope", "1"), "has no end"),
                         (("constant", "--offset", "20", "--duration", "1", "+", "step", "--amplitude", "2",
                           "--at", "0.5", "--duration", "1"), "at t = 0.500 s")):
        r = cli("-i", "virtual", "-c", "x", *args)
        line = one_error(r)
        assert needle in line and "nothing was sent" in line, line
        assert "ready on" not in r.stderr
    # within the range: accepted (a ramp that ends, a sine that stays inside)
    assert Sum([Ramp(slope=1.0, duration=20.0)]).check_range() is None
    assert Sum([Sine(amplitude=21.0, freq=1.0)]).check_range() is None


# ------------------------------------------------------------------ a bus that fails

class _DownBus:
    """Like a SocketCAN bus on a downed interface: bus.send raises ENETDOWN
    (after `ok` frames), the broadcast manager takes its task without a word
    (its frames vanish in the kernel), recv (after `rx_ok` calls) raises once."""

    channel_info = "downed test bus"

    def __init__(self, ok=0, rx_ok=None):
        self.ok, self.rx_ok = ok, rx_ok
        self.sent, self.periodic = [], []

    def send(self, msg, timeout=None):
        if self.ok <= 0:
            raise can.CanOperationError("Failed to transmit: [Errno 100] Network is down", 100)
        self.ok -= 1
        self.sent.append(msg)

    def send_periodic(self, msg, period):
        bus = self

        class Task:
            def stop(self):
                bus.periodic.append("stopped")

        self.periodic.append(msg)
        return Task()

    def recv(self, timeout=None):
        if self.rx_ok is not None:
            if self.rx_ok <= 0:
                self.rx_ok = None
                raise can.CanOperationError("Error receiving: [Errno 100] Network is down", 100)
            self.rx_ok -= 1
        time.sleep(min(timeout or 0.0, 0.01))
        return None

    def shutdown(self):
        pass


def _main_on(bus, monkeypatch, capsys, *args):
    monkeypatch.setattr(inject.cli, "open_bus", lambda ns, **kw: bus)
    rc = inject.main(list(args))
    out, err = capsys.readouterr()
    return rc, out, err


def test_free_constant_on_a_downed_interface_is_exit_3_not_a_summary(monkeypatch, capsys):
    """Issue 14: 'iwip-inject --free' on a downed interface printed the send
    error, then '~38 set-points sent' and exited 0 (the constant went to the
    broadcast manager, which reports nothing; the final Off failed and was only
    logged). Now the first frame goes out by bus.send, which fails: one line,
    exit 3, no summary, no BCM task."""
    bus = _DownBus()
    rc, out, err = _main_on(bus, monkeypatch, capsys, "--free", "--stop-after", "0.2",
                            "constant", "--offset", "0.002")
    assert rc == 3, (out, err)
    assert out == "" and "set-points" not in err
    lines = err.splitlines()
    assert lines[0] == "iwip-inject: ready on downed test bus"
    assert len(lines) == 2 and lines[1].startswith(
        "iwip-inject: cannot send 0x200 on the bus: Failed to transmit: [Errno 100] Network "
        "is down"), err
    assert bus.periodic == []


def test_free_final_off_that_fails_is_exit_3(monkeypatch, capsys):
    """The interface goes down while the broadcast manager sends (its frames
    lost without an error): the final Off fails, and that is the run's result,
    not a warning before a success summary."""
    bus = _DownBus(ok=1)  # the first frame passes, the Off does not
    rc, out, err = _main_on(bus, monkeypatch, capsys, "--free", "--stop-after", "0.05",
                            "constant", "--offset", "0.002")
    assert rc == 3 and out == "", (out, err)
    lines = err.splitlines()
    assert len(lines) == 2 and lines[1].startswith(
        "iwip-inject: cannot send 0x200 on the bus: Failed to transmit: [Errno 100]"), err
    assert len(bus.sent) == 1 and bus.periodic[-1] == "stopped"


@pytest.mark.parametrize("mode", ["--free", "--sync"])
def test_a_failed_send_mid_run_is_one_line_exit_3(mode, monkeypatch, capsys):
    """A sampled profile: the 4th frame fails. One line (the clean-up frames
    fail too and are not reported again), exit 3, no summary."""
    bus = _DownBus(ok=3)
    if mode == "--sync":
        syncs = iter([_sync(c) for c in range(10)])
        bus.recv = lambda timeout=None: next(syncs, None)
    rc, out, err = _main_on(bus, monkeypatch, capsys, mode, "--stop-after", "1",
                            "sine", "--amplitude", "0.001", "--freq", "1")
    assert rc == 3 and out == "", (out, err)
    lines = err.splitlines()
    assert len(lines) == 2 and lines[1].startswith("iwip-inject: cannot send 0x200 on the bus"), err


def test_sync_a_receive_error_is_exit_3(monkeypatch, capsys):
    """bus.recv raising (the interface went down under us) was a traceback."""
    bus = _DownBus(ok=100, rx_ok=3)
    rc, out, err = _main_on(bus, monkeypatch, capsys, "constant", "--offset", "0.001")
    assert rc == 3 and out == "", (out, err)
    lines = err.splitlines()
    assert len(lines) == 2 and lines[1].startswith(
        "iwip-inject: cannot receive SYNC from the bus: Error receiving: [Errno 100]"), err


def test_sync_waits_30_s_for_the_first_sync_by_default():
    """Issue 14: with iwip-sim gone, iwip-inject waited for SYNC for ever. The
    default --wait is 30 s (documented), then exit 4 with one line."""
    a = inject._parser().parse_args(["constant", "--offset", "0"])
    assert a.wait == 30.0
    assert "default 30; 0 = wait for ever" in " ".join(cli("--help").stdout.split())
    t0 = time.monotonic()
    r = cli("-i", "virtual", "-c", "x", "--wait", "0.5", "constant", "--offset", "0")
    assert r.returncode == 4 and time.monotonic() - t0 < 20, r.stderr
    lines = r.stderr.splitlines()
    assert lines[0].startswith("iwip-inject: ready on ")
    assert lines[1:] == ["iwip-inject: no SYNC (0x080) on Virtual bus channel x within --wait "
                         "0.5 s: is iwip-sim running? (status 4)"], r.stderr
    assert r.stdout == ""
