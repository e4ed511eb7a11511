"""SIL through the fault gateway (tools/iwip_tools/gateway.py via sil.py --gateway):
firmware on vcan0, simulator on vcan1, lockstep. Needs both interfaces
(tools/vcan run -i vcan0 -i vcan1 -- ...); skipped with the reason otherwise.
Also the simulator's drive watchdog when the firmware dies (vcan0 only)."""
import csv
import os
import socket
import struct
import subprocess
import sys
import time

import pytest

from conftest import BUILD, IFACE, ROOT, load_json, start_fw, start_sim

PLANT = os.environ.get("IWIP_PLANT_IFACE", "vcan1")
TOOLS = os.path.join(ROOT, "tools")
SCN = "paper_sine"


def _can_bind(name):
    try:
        s = socket.socket(socket.AF_CAN, socket.SOCK_RAW, socket.CAN_RAW)
        s.bind((name,))
        s.close()
        return True
    except (OSError, AttributeError):
        return False


need_plant_bus = pytest.mark.skipif(
    not _can_bind(PLANT),
    reason=f"no second SocketCAN interface {PLANT} for the plant side of the gateway: run "
           f"'tools/vcan run -i vcan0 -i vcan1 -- python3 -m pytest tests/sil' (make test-sil "
           f"must pass -i vcan0 -i vcan1)")


def sil(tmp_path, name, *args, duration="1.5", timeout=300):
    """python -m iwip_tools.sil; returns (returncode, output, paths)."""
    base = tmp_path / name
    paths = {k: str(base) + ext for k, ext in (("trace", ".csv"), ("json", ".json"),
                                               ("fw", ".fw.json"), ("log", ".log"),
                                               ("faults", ".faults.csv"),
                                               ("gw", ".faults.json"))}
    env = dict(os.environ, PYTHONPATH=TOOLS, IWIP_BUILD=BUILD)
    cmd = [sys.executable, "-m", "iwip_tools.sil", SCN, "--channel", IFACE, "--plant-channel",
           PLANT, "--duration", duration, "--trace", paths["trace"], "--json", paths["json"],
           "--fw-json", paths["fw"], *args]
    r = subprocess.run(cmd, cwd=ROOT, env=env, capture_output=True, text=True, timeout=timeout)
    return r.returncode, r.stdout + r.stderr, paths


def rows(path):
    """The rows of a CSV (a fault log, or a trace: its '#' record lines skipped)."""
    with open(path) as f:
        return list(csv.DictReader(line for line in f if not line.startswith("#")))


def enc_faults(gw_json, kind, direction="p2f", cid="0x110"):
    return load_json(gw_json)["counts"][direction].get(cid, {"faults": {}})["faults"].get(kind, 0)


@need_plant_bus
def test_gateway_without_rules_gives_the_direct_trace(tmp_path):
    # lockstep is deterministic: the gateway only adds latency, so the trace is
    # byte for byte the direct run's (measured: also for 5 s of paper_sine)
    rc, out, direct = sil(tmp_path, "direct")
    assert rc == 0, out
    rc, out, via = sil(tmp_path, "via", "--gateway", "none")
    assert rc == 0, out
    assert open(via["trace"]).read() == open(direct["trace"]).read()
    gw = load_json(via["gw"])
    assert gw["injected"] == 0 and gw["received"] == gw["forwarded"] > 0
    assert load_json(via["json"])["drive_watchdog_trips"] == 0


@need_plant_bus
def test_every_corrupted_encoder_frame_is_counted_by_the_firmware(tmp_path):
    rc, out, p = sil(tmp_path, "corrupt", "--gateway",
                     "id=0x110,dir=p2f,kind=corrupt,rate=0.05,bits=1,seed=7")
    assert rc == 0, out
    injected = enc_faults(p["gw"], "corrupt")
    fw = load_json(p["fw"])
    assert injected > 5, out
    assert fw["rx_bad_crc"] == injected       # none accepted, none lost on the way
    assert fw["rx_sync"] - fw["rx_encoder"] == injected
    assert len(rows(p["faults"])) == injected
    assert not load_json(p["json"])["fell"]


@need_plant_bus
def test_encoder_silence_enters_the_safe_state_within_n_plus_1_periods(tmp_path):
    n = 3  # enc_timeout: the firmware tolerates 3 missing samples by prediction
    rc, out, p = sil(tmp_path, "silence", "--log", str(tmp_path / "silence.log"),
                     "--gateway", "id=0x110,dir=p2f,kind=silence,at_sync=100")
    assert rc == 0, out
    p["log"] = str(tmp_path / "silence.log")
    fault_log = rows(p["faults"])
    first = bytes.fromhex(fault_log[0]["before"])
    onset = struct.unpack("<H", first[4:6])[0]   # EncSync of the first silenced sample
    assert onset == 101                          # encoder k goes out before SYNC k
    tr = rows(p["trace"])
    # the motor's torque (c2 is the net torque on the wheel: the bearing's friction
    # goes on acting on a spinning wheel after the drive is off)
    tm = [float(r["t_motor"]) for r in tr]
    assert all(v != 0.0 for v in tm[50:onset])  # running before the onset
    safe = next(k for k in range(onset, len(tm)) if all(v == 0.0 for v in tm[k:]))
    assert safe - onset <= n + 1, (onset, safe)
    fw = load_json(p["fw"])
    assert fw["state"] == 3 and fw["faults"] & 1
    # EMCY on the firmware's bus, once, code 0x8100
    emcy = []
    for line in open(p["log"]):
        parts = line.split()
        if len(parts) >= 3 and parts[2].upper().startswith("081#"):  # (t) vcan0 ID#DATA [T|R]
            emcy.append(bytes.fromhex(parts[2].split("#")[1]))
    assert len(emcy) == 1, emcy
    assert struct.unpack("<H", emcy[0][:2])[0] == 0x8100


@need_plant_bus
def test_dropped_syncs_do_not_stall_the_lockstep(tmp_path):
    # each dropped SYNC: no firmware step, no command; iwip-sim (--step-timeout,
    # 500 ms by default with a gateway) advances that step without it
    rc, out, p = sil(tmp_path, "sync", "--gateway",
                     "id=0x080,dir=p2f,kind=drop,rate=0.02,seed=5", duration="1.0")
    assert rc == 0, out
    dropped = enc_faults(p["gw"], "drop", cid="0x080")
    sim = load_json(p["json"])
    assert dropped > 0
    assert sim["complete"] and sim["steps"] == 200
    assert sim["lockstep_step_timeouts"] == dropped
    assert sim["drive_watchdog_trips"] == 0     # one missing command is within 20 ms


@need_plant_bus
def test_the_drive_rejects_corrupted_commands_by_e2e(tmp_path):
    # until_sync: not the firmware's last zero command, sent after the simulator stopped
    rule = "id=0x120,dir=f2p,kind=corrupt,rate=0.03,bits=1,seed=2,until_sync=190"
    rc, out, p = sil(tmp_path, "cmdcrc", "--gateway", rule, duration="1.0")
    assert rc == 0, out
    injected = enc_faults(p["gw"], "corrupt", direction="f2p", cid="0x120")
    sim = load_json(p["json"])
    assert injected > 0
    assert sim["drive_cmd_bad_crc"] == sim["drive_cmd_bad_e2e"] == injected
    # a rejected command is this step's missing command: the step times out
    assert sim["lockstep_step_timeouts"] == injected


def test_drive_watchdog_trips_when_the_firmware_is_killed(tmp_path):
    trace, js = tmp_path / "t.csv", tmp_path / "t.json"
    fw = start_fw(SCN)
    sim = start_sim(SCN, "--trace", str(trace), "--json", str(js), "--duration", "600",
                    "--timeout", "1000", "--step-timeout", "20")
    time.sleep(1.5)
    fw.kill()
    _, err = sim.communicate(timeout=30)
    fw.communicate(timeout=10)
    assert sim.returncode == 4, err
    j = load_json(js)
    assert j["complete"] is False
    assert j["drive_watchdog_trips"] == 1, err
    first = j["drive_watchdog_first_step"]
    tm = [float(r["t_motor"]) for r in rows(str(trace) + ".part")]
    # the last valid command was for step first - 5 (watchdog: > 4 periods without one);
    # from the trip on the motor's torque is 0 until the simulator gives up
    assert first > 100 and all(v == 0.0 for v in tm[first:])
    assert tm[first - 5] != 0.0
    assert j["drive_watchdog_steps"] == len(tm) - first
    assert j["lockstep_step_timeouts"] >= j["drive_watchdog_steps"]
