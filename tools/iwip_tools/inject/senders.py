"""The frames iwip-inject sends and its two send loops, run_sync and run_free."""
from __future__ import annotations

import logging
import math
import random
import sys
import threading
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Callable

import can

from ..common import TE, BusError, ToolError, bus_error, load_dbc
from ..e2e import e2e_protect  # the one Python E2E (CRC-8 SAE J1850, e2e.c's)
from .dbc import APPLY_NOW, CTL_NAME, DIST_NAME, MODE_OFF, MODE_SET, SYNC_ID
from .profiles import (
    EPS,
    ProfileError,
    SensorFault,
    Sum,
    c1_out_of_range,
    check_faults,
    fault_at,
)

LOG = logging.getLogger("iwip_tools.inject")
STARTUP_REPEAT = 0.2          # [s] the start-up frame again, until the first SYNC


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
    first_k: int | None = None
    last_k: int | None = None
    syncs: int = 0
    overruns: int = 0            # free mode: ticks skipped because the loop was late
    bcm: bool = False            # free mode: the constant went out through send_periodic
    presend: int = 0             # sync mode: the start-up set-point for step 0 (not counted)
    reason: str = ""
    events: list[str] = field(default_factory=list)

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

    def __init__(self, bus: can.BusABC, stats: Stats, db=None, alive: int | None = None):
        db = db if db is not None else load_dbc()
        self.bus = bus
        self.stats = stats
        self.dist = db.get_message_by_name(DIST_NAME)
        self.ctl = db.get_message_by_name(CTL_NAME)
        self.ctl_alive = _CTL_ALIVE if alive is None else _Alive(alive)

    def disturbance(self, c1: float, apply_at: int = APPLY_NOW, off: bool = False,
                    t: float | None = None) -> can.Message:
        bad = c1_out_of_range(c1, t)
        if bad:
            raise ToolError(bad)
        data = self.dist.encode({"DistC1": 0.0 if off else c1, "DistApplyAt": apply_at,
                                 "DistMode": MODE_OFF if off else MODE_SET})
        return can.Message(arbitration_id=self.dist.frame_id, data=data, is_extended_id=False)

    def control(self, fault: SensorFault | None, command: int = 0) -> can.Message:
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

    def send_fault(self, fault: SensorFault | None, t: float) -> None:
        self.send(self.control(fault))
        self.stats.control_frames += 1
        what = f"{fault.mode} value={fault.value:g} rad" if fault else "None"
        self.stats.events.append(f"t={t:.3f} SensorFault {what}")
        LOG.debug("t=%.4f s SensorFault %s", t, what)


# --------------------------------------------------------------------------- send loops

def run_sync(bus: can.BusABC, profile: Callable[[float], float] | None,
             faults: Sequence[SensorFault] = (), stop: threading.Event | None = None,
             idle: float = 2.0, wait: float | None = None, stop_after: float | None = None,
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
                    print(f"iwip-inject: warning: SYNC counter went back from {last_c} to {c}: "
                          "a new run, k restarts", file=sys.stderr, flush=True)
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


def run_free(bus: can.BusABC, profile: Sum | None, faults: Sequence[SensorFault] = (),
             stop: threading.Event | None = None, rate: float = TE,
             stop_after: float | None = None, db=None,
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
