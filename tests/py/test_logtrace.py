"""trace.record() and logtrace (the trace rebuilt from a CAN log) on MIL traces.

The log here is lockstep-equivalent: built from a MIL run's trace through the
DBC, frame by frame in the protocol's order (the simulator's frames of step k,
reporting the period that just ended, then SYNC(k), then the firmware's
telemetry of step k with FW_TlmState last), each value quantised by the bus.
The rebuilt columns must equal the trace's within that quantisation, and the
record the bus carries must equal the trace's record. (tests/sil/test_tools.py
checks iwip-report on a real SIL log.)"""
import json
import math
import os
import subprocess
import sys

import can
import cantools
import numpy as np
import pytest

from conftest import ROOT, run_mil

from iwip_tools import logtrace, report, trace
from iwip_tools.common import DBC_PATH, TE

DB = cantools.database.load_file(DBC_PATH)
# a run with the momentum loop's lean and the drive at its current limit
LIMITED = ("paper_constant_60s", "--duration", "15", "--set", "motor.current_max_a=2.0")
# the bus's quantum of each rebuilt column (half of it is the rounding error)
QUANTUM = {"theta1": 1e-8, "theta1_dot": 1e-7, "theta2_dot": 1e-4, "c1": 1e-8, "y": 1e-8,
           "theta1_ref": 1e-8, "theta1_ref_dot": 1e-7, "z0": 1e-8, "z1": 1e-7, "z2": 1e-6,
           "u": 1e-6, "sigma": 1e-8, "sigma_dot": 1e-7, "sigma_ddot": 1e-6, "zeta_hat": 1e-6,
           "psi": 2.0 ** -15, "lean": 1e-8, "wheel_err": 1e-4, "c2": 1e-8, "i_motor": 1e-3,
           "v_motor": 1e-3, "t_motor": 1e-4, "drive_bits": 1}


def _mil_trace(tmp_path, *args):
    path = tmp_path / "run.csv"
    _, summary = run_mil(*args, "--trace", str(path))
    return trace.load(str(path)), trace.record(str(path)), summary


def _frame(name, t, **values):
    m = DB.get_message_by_name(name)
    return can.Message(timestamp=t, arbitration_id=m.frame_id, is_extended_id=False,
                       data=m.encode(values, scaling=True, strict=False))


def _plant_info(k, rec, summary):
    """SIM_PlantInfo entry (k / 20) mod 9, as the simulator sends it with its heartbeat."""
    i = (k // 20) % 9
    lim = {"torque": summary["torque_limit_nm"], "speed": summary["wheel_speed_limit_rad_s"]}
    value = {0: ("PlantMlg", rec["plant"]["mlg_nm"]),
             1: ("PlantInertia", rec["plant"]["inertia_kgm2"]),
             2: ("PlantWheelInertia", rec["plant"]["wheel_inertia_kgm2"]),
             3: ("PlantTheta1Bias", math.radians(rec["plant"]["theta1_bias_deg"])),
             4: ("PlantActuator", ["ideal", "current", "voltage"].index(summary["actuator"])),
             5: ("PlantTorqueLimit", lim["torque"] or 0.0),
             6: ("PlantWheelSpeedLimit", lim["speed"] or 0.0),
             7: ("PlantRequiredTorque", summary["required_torque_nm"]),
             8: ("PlantRequiredWheelSpeed", summary["required_wheel_speed_rad_s"])}[i]
    return {"PlantIndex": i, value[0]: value[1]}


def lockstep_log(d, rec, summary):
    """The frames a lockstep SIL run of the trace's scenario puts on the bus."""
    mode = {"ideal": 1, "current": 2, "voltage": 3}[summary["actuator"]]
    out = []
    t = 1000.0
    prev = None  # the period that just ended: row k - 1
    for k in range(len(d)):
        r = d[k]
        t += TE
        # the simulator: step k's state, the drive over [t(k-1), t(k)), then SYNC(k)
        p = {"c1": 0.0, "c2": 0.0, "i_motor": 0.0, "v_motor": 0.0, "t_motor": 0.0,
             "drive_bits": 1} if prev is None else prev
        out.append(_frame("SIM_Encoder", t, Theta1=r["y"], EncSync=k & 0xFFFF, EncStatus=1,
                          EncAlive=k % 16, EncCrc=0))
        out.append(_frame("SIM_MotorStatus", t, WheelSpeed=r["theta2_dot"],
                          MotorCurrent=p["i_motor"], MotorStatusBits=int(p["drive_bits"]),
                          DriveMode=mode, MotAlive=k % 16, MotCrc=0))
        out.append(_frame("SIM_Truth", t, TruthTheta1=r["theta1"],
                          TruthTheta1Dot=r["theta1_dot"]))
        out.append(_frame("SIM_Truth2", t, TruthWheelSpeed=r["theta2_dot"], TruthC1=p["c1"]))
        out.append(_frame("SIM_Truth3", t, TruthC2=p["c2"], TruthMotorTorque=p["t_motor"],
                          TruthMotorVoltage=p["v_motor"]))
        if k % 20 == 0:
            out.append(_frame("SIM_PlantInfo", t, **_plant_info(k, rec, summary)))
        out.append(_frame("SYNC", t, SyncCounter=k & 0xFFFF))
        # the firmware's answer: the command, then its telemetry, FW_TlmState last
        out.append(_frame("FW_MotorCmd", t, CmdMode=mode, CurrentCmd=r["i_motor"],
                          TorqueCmd=r["c2"], DutyCmd=0.0, CmdSync=k % 4096,
                          CmdAlive=k % 16, CmdCrc=0))
        out.append(_frame("FW_TlmRef", t, TlmRef=r["theta1_ref"], TlmRefDot=r["theta1_ref_dot"]))
        out.append(_frame("FW_TlmZ01", t, TlmZ0=r["z0"], TlmZ1=r["z1"]))
        out.append(_frame("FW_TlmZ2U", t, TlmZ2=r["z2"], TlmU=r["u"]))
        out.append(_frame("FW_TlmSigma", t, TlmSigma=r["sigma"], TlmSigmaDot=r["sigma_dot"]))
        out.append(_frame("FW_TlmSigma2", t, TlmSigmaDdot=r["sigma_ddot"],
                          TlmZetaHat=r["zeta_hat"]))
        out.append(_frame("FW_TlmWheel", t, TlmLean=r["lean"], TlmWheelErr=r["wheel_err"]))
        out.append(_frame("FW_TlmState", t, TlmPsi=min(r["psi"], 1 - 2.0 ** -15),
                          TlmFwState=2, TlmSync=k & 0xFFFF, TlmFaults=0, TlmSat=0))
        prev = {c: float(r[c]) for c in ("c1", "c2", "i_motor", "v_motor", "t_motor",
                                         "drive_bits")}
    return out


# --- trace.record ----------------------------------------------------------

def test_record_parses_the_drive_line(tmp_path):
    _, rec, summary = _mil_trace(tmp_path, *LIMITED)
    drv = rec["drive"]
    assert drv["actuator"] == "current" == summary["actuator"]
    for k in ("torque_limit_nm", "wheel_speed_limit_rad_s", "required_torque_nm",
              "required_wheel_speed_rad_s"):
        assert isinstance(drv[k], float) and drv[k] == pytest.approx(summary[k], rel=1e-12), k
    # the motor's figures, and the override of the run (current_max_a=2.0)
    assert drv["current_max_a"] == 2.0 == summary["plant"]["current_max_a"]
    for k in ("kt_nm_per_a", "resistance_ohm", "vbus_v"):
        assert drv[k] == pytest.approx(summary["plant"][k], rel=1e-12), k
    assert drv["torque_limit_nm"] == pytest.approx(drv["kt_nm_per_a"] * 2.0, rel=1e-12)
    # the other lines are still read
    assert rec["scenario"].endswith("paper_constant_60s.ini") and rec["seed"] == 1
    assert rec["plant"]["params"] == "B" and rec["calibration"]["cvn"] == summary["firmware_cvn"]


def test_record_of_the_ideal_drive_has_infinite_limits(tmp_path):
    _, rec, summary = _mil_trace(tmp_path, "ideal_sine")
    drv = rec["drive"]
    assert drv["actuator"] == "ideal"
    assert drv["torque_limit_nm"] == math.inf and drv["wheel_speed_limit_rad_s"] == math.inf
    assert summary["torque_limit_nm"] is None and summary["wheel_speed_limit_rad_s"] is None
    assert drv["required_torque_nm"] == pytest.approx(summary["required_torque_nm"], rel=1e-12)
    assert "kt_nm_per_a" not in drv and "current_max_a" not in drv  # no motor figures


def test_record_of_an_older_trace(tmp_path):
    p = tmp_path / "old.csv"
    p.write_text("# scenario: scenarios/x.ini seed=3\n# plant: params=A mlg_nm=0.3549\n"
                 "t,theta1,theta1_dot,theta2_dot,theta1_ref,y,z0,z1,z2,u,c1,c2\n"
                 "0,0,0,0,0,0,0,0,0,0,0,0\n")
    rec = trace.record(str(p))
    assert "drive" not in rec and rec["seed"] == 3 and rec["plant"]["mlg_nm"] == 0.3549
    assert len(trace.load(str(p))) == 1  # the new columns are not required


# --- logtrace ----------------------------------------------------------------

@pytest.fixture(scope="module")
def limited(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("limited")
    d, rec, summary = _mil_trace(tmp, *LIMITED)
    record: dict = {}
    lt = logtrace.from_messages(lockstep_log(d, rec, summary), record=record)
    return d, rec, summary, lt, record


def test_the_premise_lean_and_limits_happen(limited):
    d, _, summary, _, _ = limited
    assert np.count_nonzero(d["lean"]) > 100
    assert np.count_nonzero(d["drive_bits"].astype(int) & 0x0C) > 10
    assert summary["saturated_s"] > 0 and not summary["fell"]


def test_rebuilt_columns_equal_the_trace_within_the_bus_quantum(limited):
    d, _, _, lt, _ = limited
    assert len(lt) == len(d)
    assert np.allclose(lt["t"], d["t"], atol=1e-9)
    for col, q in QUANTUM.items():
        a, b = lt[col], d[col]
        if col in logtrace.SIM_NEXT_SIGNALS:
            # reported by the next step's frames: the last step's period never is
            assert np.isnan(a[-1]), col
            a, b = a[:-1], b[:-1]
        assert np.all(np.isfinite(a)), col
        err = np.max(np.abs(a - b))
        assert err <= q / 2 * (1 + 1e-6) + 1e-12, (col, err, q)
    # the columns do carry the run: the lean, the limit bits, the drive's torque
    assert np.array_equal(lt["drive_bits"][:-1], d["drive_bits"][:-1])
    assert np.count_nonzero(lt["lean"]) == np.count_nonzero(d["lean"])
    # c2 is the wheel's mean net torque, not the firmware's command: friction shows
    assert np.max(np.abs(lt["c2"][:-1] - lt["t_motor"][:-1])) > 1e-3


def test_bus_record_equals_the_trace_record(limited):
    _, rec, summary, _, record = limited
    assert record["actuator"] == "current"
    for k in ("torque_limit_nm", "wheel_speed_limit_rad_s", "required_torque_nm",
              "required_wheel_speed_rad_s"):
        assert record[k] == pytest.approx(rec["drive"][k], rel=1e-11), k
    assert record["plant"]["mlg_nm"] == rec["plant"]["mlg_nm"]


def test_metrics_agree_with_the_simulator_summary(limited):
    d, rec, summary, lt, _ = limited
    m = logtrace.metrics(lt, math.radians(rec["calibration"]["amplitude_deg"]))
    for k in ("rms_err_rad", "max_err_rad", "rms_err_pct", "u_tv_per_s"):
        assert m[k] == pytest.approx(summary[k], rel=1e-5), k
    assert m["fell"] == summary["fell"] and m["steps"] == summary["steps"]
    # per period, where the simulator counts its sub-steps: bounds, each way
    w = m["max_abs_wheel_speed_rad_s"]
    assert w <= summary["max_abs_wheel_speed_rad_s"] + 1e-4
    assert w == pytest.approx(np.max(np.abs(d["theta2_dot"])), abs=1e-4)
    assert m["final_wheel_speed_rad_s"] == pytest.approx(d["theta2_dot"][-1], abs=1e-4)
    assert m["max_abs_torque_nm"] <= summary["max_abs_torque_nm"] + 5e-5
    assert m["max_abs_torque_nm"] == pytest.approx(np.max(np.abs(d["t_motor"][:-1])), abs=5e-5)
    assert m["max_abs_current_a"] <= summary["max_abs_current_a"] + 5e-4
    assert m["max_abs_current_a"] == pytest.approx(2.0, abs=5e-4)  # it ran into its limit
    n_lim = np.count_nonzero(d["drive_bits"][:-1].astype(int) & 0x0C)
    assert m["saturated_s"] == pytest.approx(TE * n_lim)
    assert summary["saturated_s"] <= m["saturated_s"] + 1e-9 and summary["saturated_s"] > 0
    assert "max_wheel_speed_rad_s" not in m  # renamed, as in the simulator's summary


def test_ideal_drive_record_and_metrics(tmp_path):
    d, rec, summary = _mil_trace(tmp_path, "ideal_sine")
    record: dict = {}
    lt = logtrace.from_messages(lockstep_log(d, rec, summary), record=record)
    assert record["actuator"] == "ideal"
    assert record["torque_limit_nm"] is None and record["wheel_speed_limit_rad_s"] is None
    # the ideal drive: c2 is the command, the motor torque the same
    assert np.max(np.abs(lt["c2"][:-1] - d["c2"][:-1])) <= 5e-9
    m = logtrace.metrics(lt, math.radians(5.0))
    assert m["saturated_s"] == 0.0
    assert m["max_abs_torque_nm"] == pytest.approx(summary["max_abs_torque_nm"], abs=5e-5)


def test_a_log_without_the_drive_frames_gives_nan_columns_and_null_figures(limited):
    d, rec, summary, _, _ = limited
    old = [f for f in lockstep_log(d[:300], rec, summary)
           if f.arbitration_id not in (0x383, 0x111, 0x307)]
    lt = logtrace.from_messages(old)
    for col in ("c2", "t_motor", "v_motor", "i_motor", "drive_bits", "lean", "wheel_err"):
        assert np.all(np.isnan(lt[col])), col
    m = logtrace.metrics(lt, 0.1)
    assert m["max_abs_torque_nm"] is None and m["max_abs_current_a"] is None
    assert m["saturated_s"] is None
    assert np.isfinite(m["rms_err_rad"]) or m["rms_err_rad"] != m["rms_err_rad"]


def test_report_json_has_the_simulator_keys(limited, tmp_path):
    d, rec, summary, _, _ = limited
    log = tmp_path / "run.log"
    with can.Logger(str(log)) as w:
        for f in lockstep_log(d, rec, summary):
            w.on_message_received(f)
    env = dict(os.environ, PYTHONPATH=os.path.join(ROOT, "tools"))
    r = subprocess.run([sys.executable, "-m", "iwip_tools.report", str(log), "--json", "-"],
                       capture_output=True, text=True, env=env, cwd=ROOT, timeout=300)
    assert r.returncode == 0, r.stderr
    rep = json.loads(r.stdout)
    # the simulator's keys the bus carries (the drive's counters and the scenario do not)
    for k in ("actuator", "torque_limit_nm", "wheel_speed_limit_rad_s", "required_torque_nm",
              "required_wheel_speed_rad_s", "steps", "fell", "duration_s", "rms_err_rad",
              "rms_err_pct", "max_err_rad", "max_err_pct", "fall_time_s",
              "max_abs_wheel_speed_rad_s", "final_wheel_speed_rad_s", "max_abs_torque_nm",
              "max_abs_current_a", "saturated_s", "u_tv_per_s", "plant", "calibration",
              "firmware_cvn"):
        assert k in rep and k in summary, k
    assert rep["actuator"] == summary["actuator"]
    assert rep["torque_limit_nm"] == pytest.approx(summary["torque_limit_nm"], rel=1e-11)
    assert rep["saturated_s"] > 0 and rep["drive_on_bus"] == list(report.DRIVE_KEYS)
    # and its table says them
    r = subprocess.run([sys.executable, "-m", "iwip_tools.report", str(log)],
                       capture_output=True, text=True, env=env, cwd=ROOT, timeout=300)
    assert "drive (bus)        current; limits 0.072 N m" in r.stdout, r.stdout
    assert "at a limit" in r.stdout and "max |current|      2 A" in r.stdout, r.stdout


def test_a_log_that_lost_frames_is_reported_and_drawn_with_gaps(limited, tmp_path):
    """Issue 14: iwip-report and iwip-plot took a log that lost 45 % of its frames
    (candump with its default buffer) without a word.  The protocol's counters
    say which steps are missing: one warning line on stderr, the coverage in the
    report's JSON, and NaN rows at the gaps for the figures; a complete log gets
    no warning."""
    import random
    d, rec, summary, _, full_rec = limited
    assert full_rec["coverage"]["steps_missing"] == 0
    assert logtrace.coverage_warning("x", full_rec["coverage"]) is None
    rnd = random.Random(3)
    frames = [f for f in lockstep_log(d[:600], rec, summary) if rnd.random() > 0.45]
    log = tmp_path / "lossy.log"
    with can.Logger(str(log)) as w:
        for f in frames:
            w.on_message_received(f)
    record: dict = {}
    lt = logtrace.from_messages(frames, record=record)
    cov = record["coverage"]
    assert cov["steps_span"] >= 590 and cov["steps_missing"] > 0.3 * cov["steps_span"], cov
    assert cov["steps_complete"] == len(lt)
    g = logtrace.with_gaps(lt)
    assert len(g) > len(lt) and np.isnan(g["theta1"]).sum() >= len(g) - len(lt)
    k = np.rint(g["t"] / TE)
    assert np.all(np.diff(k) >= 1)  # still in time order, one NaN row per gap
    env = dict(os.environ, PYTHONPATH=os.path.join(ROOT, "tools"))
    r = subprocess.run([sys.executable, "-m", "iwip_tools.report", str(log), "--json", "-"],
                       capture_output=True, text=True, env=env, cwd=ROOT, timeout=300)
    assert r.returncode == 0, r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("warning: ") and "lost frames" in lines[0]
    assert json.loads(r.stdout)["coverage"]["steps_missing"] == cov["steps_missing"]
    r = subprocess.run([sys.executable, "-m", "iwip_tools.plot", str(log), "--out",
                        str(tmp_path / "fig")], capture_output=True, text=True, env=env,
                       cwd=ROOT, timeout=300)
    assert r.returncode == 0 and "lost frames" in r.stderr, r.stderr
