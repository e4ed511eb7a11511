"""Issue 14, the control plane in SIL: a second firmware on the bus, a stalled
firmware, a dead simulator in lockstep, forged control frames. Each case ends in
the documented safe state with its own code (docs/safety.md), and no tool
reports success for a run it did not do."""
import os
import signal
import struct
import time

from conftest import Candump, cansend, load_json, start_fw, start_sim, wait_for

ROW_BYTES = 258  # one trace row, about (scenario_check_size's measure)


def _running(trace, rows=60, timeout=90):
    """Wait until the simulator has written `rows` trace rows: the loop is closed."""
    part = str(trace) + ".part"
    assert wait_for(lambda: os.path.exists(part) and os.path.getsize(part) > rows * ROW_BYTES,
                    timeout), f"{part}: no {rows} rows within {timeout} s"


def test_a_second_firmware_is_detected_by_both_ends(tmp_path):
    """Issue 14: with a second firmware joining mid-run the pendulum fell and the
    run said complete, exit 0.  Now the running firmware sees the other's
    heartbeat and commands (its own ids from another node): ID_CLASH, EMCY
    0x8150, drive off; the newcomer never commands torque; the drive sees two commands
    for one SYNC and latches a fault (status bit 4); iwip-sim exits 7."""
    trace, js, fw1j, fw2j = (tmp_path / n for n in ("t.csv", "t.json", "fw1.json", "fw2.json"))
    fw1 = start_fw("paper_sine", "--json", str(fw1j))
    sim = start_sim("paper_sine", "--trace", str(trace), "--json", str(js), "--duration", "120")
    _running(trace)
    fw2 = start_fw("paper_sine", "--json", str(fw2j))
    _, err = sim.communicate(timeout=300)
    _, e1 = fw1.communicate(timeout=30)
    _, e2 = fw2.communicate(timeout=30)
    j = load_json(js)
    f1, f2 = load_json(fw1j), load_json(fw2j)
    if sim.returncode == 0 and f2["state"] == 0:
        # the newcomer heard the other before its first step and never engaged:
        # both firmwares command "off"; with their counters in step their
        # frames are identical (a duplicate to the drive), the motor off anyway
        assert j["drive_cmd_conflicts"] == 0 and f1["fault_cause"] == 0x200, (j, f1, f2)
        return
    assert sim.returncode == 7, err
    assert "second commander" in err
    assert j["drive_cmd_conflicts"] >= 1 and j["drive_fault_step"] > 0, j
    assert j["complete"] is True  # it ran its duration, on a drive that had stopped
    assert f1["state"] == 3 and f1["fault_cause"] == 0x200, (f1, e1)
    assert f1["id_clash"] >= 1
    # the newcomer: INIT, or FAULT (ID_CLASH) after at most one warm-up step, whose
    # command is zero torque (t <= t0): its first step can come before it has
    # heard the running firmware's command of that period
    assert f2["id_clash"] >= 1, (f2, e2)
    assert f2["state"] == 0 or (f2["state"] == 3 and f2["fault_cause"] == 0x200
                                and 0 <= f2["safe_state_step"] <= 1), (f2, e2)
    # the drive's fault came with or after the newcomer's first command, and the
    # running firmware's safe state within a heartbeat period (20 steps) of it
    assert abs(f1["safe_state_step"] - j["drive_fault_step"]) <= 20, (f1, j)


def test_a_stalled_firmware_does_not_report_success(tmp_path):
    """Issue 14: a firmware SIGSTOPped for 1.5 s exited 0 after the aborted run.
    Now its schedule watchdog sees the stall: SCHEDULE fault, exit 5; the
    simulator, which waited 1 s for the command, exits 4."""
    trace, fwj = tmp_path / "t.csv", tmp_path / "fw.json"
    fw = start_fw("paper_sine", "--json", str(fwj))
    sim = start_sim("paper_sine", "--trace", str(trace), "--duration", "600")
    _running(trace)
    fw.send_signal(signal.SIGSTOP)
    time.sleep(1.5)  # the stall under test, not a wait for something
    fw.send_signal(signal.SIGCONT)
    _, err = sim.communicate(timeout=60)
    _, ferr = fw.communicate(timeout=60)
    assert sim.returncode == 4, err
    assert fw.returncode == 5, ferr
    assert "this process was stalled" in ferr
    j = load_json(fwj)
    assert j["watchdog"] >= 1 and j["faults"] & 0x100, j


def test_a_dead_simulator_in_lockstep_is_a_schedule_fault(tmp_path):
    """Issue 14: in lockstep, when the simulator died the firmware held its last
    command for 2 s with no EMCY and stayed in RUN.  Now, no SYNC for
    --sync-timeout (1 s) is a SCHEDULE fault: EMCY 0x8200 and a zero command at
    once; the idle timeout then ends the process (4)."""
    trace, fwj = tmp_path / "t.csv", tmp_path / "fw.json"
    dump = Candump(tmp_path / "dump.log")
    fw = start_fw("paper_sine", "--json", str(fwj), "--idle-timeout", "3000")
    sim = start_sim("paper_sine", "--trace", str(trace), "--duration", "600")
    _running(trace)
    sim.kill()
    sim.wait()
    _, ferr = fw.communicate(timeout=30)
    frames = dump.stop()
    assert fw.returncode == 4, ferr
    assert "schedule watchdog: no SYNC" in ferr
    j = load_json(fwj)
    assert j["state"] == 3 and j["fault_cause"] == 0x100, j
    emcy = [f for f in frames if f[1] == 0x081]
    assert len(emcy) == 1 and struct.unpack("<H", emcy[0][2][:2])[0] == 0x8200, emcy
    # the watchdog step's command is sent just before its EMCY: drive off; the
    # command of the step before it still had a mode (the loop was running)
    i = frames.index(emcy[0])
    cmds = [f for f in frames[:i] if f[1] == 0x120]
    assert len(cmds) >= 2, frames[max(0, i - 5):i + 1]
    assert cmds[-1][2][4] == 0 and cmds[-1][2][:4] == b"\0\0\0\0", cmds[-1]
    assert cmds[-2][2][4] != 0, cmds[-2]
    after = [f for f in frames[i:] if f[1] == 0x120]
    assert all(c[2][4] == 0 and c[2][:4] == b"\0\0\0\0" for c in after)


def test_forged_control_frames_are_refused(tmp_path):
    """Issue 14: any node could stop the simulator or un-latch the firmware with a
    bare frame.  An unprotected TOOL_SimControl Stop and TOOL_FwControl reset
    (the old formats), and ones with a corrupted CRC, are refused and counted;
    the run goes on to its end."""
    trace, js, fwj = tmp_path / "t.csv", tmp_path / "t.json", tmp_path / "fw.json"
    fw = start_fw("paper_sine", "--json", str(fwj))
    sim = start_sim("paper_sine", "--trace", str(trace), "--json", str(js), "--duration", "30")
    _running(trace)
    for frame in ("201#02", "201#0200000000000000", "201#02000000000000FF",
                  "202#01", "202#0100000000000000"):
        cansend(frame)
    _, err = sim.communicate(timeout=300)
    _, ferr = fw.communicate(timeout=30)
    assert sim.returncode == 0, err
    j, f = load_json(js), load_json(fwj)
    assert j["complete"] is True and j["steps"] == 6000, j
    assert j["sim_control_refused"] == 2, j  # the two 8-byte frames (the 1-byte one: bad DLC)
    assert f["fwctl_refused"] == 1 and f["rx_bad_dlc"] >= 1, f
    assert f["state"] == 2 and f["faults"] == 0, f
