"""iwip-report: the run summary of the MIL runner (tracking error after 3 s,
fall, wheel speed, the drive's torque, current and time at a limit, control
activity), computed from a CAN log alone, with the run's record the bus
carries: "plant" (the simulated plant's truth, SIM_PlantInfo 0..3),
"calibration" (the firmware's CVN, model and reference amplitude,
FW_CalibInfo), and as in the simulator's summary the drive (SIM_PlantInfo
4..8): actuator, torque_limit_nm and wheel_speed_limit_rad_s (null for the
ideal drive), required_torque_nm, required_wheel_speed_rad_s, and
firmware_cvn. A key the log does not carry is null; drive_on_bus lists the
drive keys the log did carry (a null limit is then the ideal drive's "none",
not a log too short to hold the record).

The log is decoded through the project's DBC and its frames assigned to
control steps by the protocol's counters (see logtrace.py); time is simulated
time t = k * Te. For a lockstep SIL run the figures agree with the
simulator's own summary (iwip-sim --json) to about 1e-9 relative: the bus
carries the true state quantised to 1e-8 rad. The drive's figures are per
period where the simulator's are per sub-step (see logtrace.metrics): the
bus's max |torque| and |current| are at the periods' ends (a lower bound, and
quantised to 1e-4 N m and 1e-3 A), its time at a limit counts whole periods
(an upper bound), its wheel speeds stop one period before the simulator's
final state.
"""
from __future__ import annotations

import json
import math
import sys

from . import logtrace
from .common import TE, Parser, run_main
from .logio import open_log

PROG = "iwip-report"


def read_messages(path: str):
    """The log's messages through logio (truncation-tolerant, one-line errors)."""
    return open_log(path)


def amplitude_of(args) -> float:
    if args.amplitude_deg is not None:
        return math.radians(args.amplitude_deg)
    return float("nan")


def summarise(path: str, amplitude: float, te: float = TE) -> dict:
    """The summary; the amplitude for the % figures is the one given, else the
    firmware's own (FW_CalibInfo), else the reference's swing in the log."""
    record: dict = {}
    d = logtrace.from_messages(read_messages(path), te=te, record=record)
    source = "given"
    if math.isnan(amplitude) and "amplitude_deg" in record.get("calibration", {}):
        amplitude = math.radians(record["calibration"]["amplitude_deg"])
        source = "firmware"
    if math.isnan(amplitude):
        amplitude = float((d["theta1_ref"].max() - d["theta1_ref"].min()) / 2.0)
        source = "reference swing"
    m = logtrace.metrics(d, amplitude, te=te)
    m["log"] = path
    m["amplitude_rad"] = amplitude
    m["amplitude_source"] = source
    m["plant"] = record.get("plant")
    m["calibration"] = record.get("calibration")
    m["firmware_cvn"] = (record.get("calibration") or {}).get("cvn")
    for k in DRIVE_KEYS:
        m[k] = record.get(k)
    m["drive_on_bus"] = [k for k in DRIVE_KEYS if k in record]
    m["coverage"] = record.get("coverage")
    warning = logtrace.coverage_warning(path, record.get("coverage", {}))
    if warning:
        print(warning, file=sys.stderr)
    return m


# the drive's record, top-level keys as in the simulator's summary (SIM_PlantInfo 4..8)
DRIVE_KEYS = ("actuator", "torque_limit_nm", "wheel_speed_limit_rad_s", "required_torque_nm",
              "required_wheel_speed_rad_s")


def _kv(d) -> str:
    return "not on the bus" if not d else " ".join(f"{k}={v}" for k, v in d.items())


def _num(v, unit, fmt=".6g") -> str:
    return "not on the bus" if v is None else f"{v:{fmt}} {unit}"


def _drive(m: dict) -> str:
    seen = m.get("drive_on_bus", [])
    if "actuator" not in seen:
        return "not on the bus"

    def lim(k, unit):
        if k not in seen:
            return "not on the bus"
        return "none" if m[k] is None else f"{m[k]:.4g} {unit}"

    def need(k, unit):
        return f"{m[k]:.4g} {unit}" if k in seen else "not on the bus"
    return (f"{m['actuator']}; limits {lim('torque_limit_nm', 'N m')}, "
            f"{lim('wheel_speed_limit_rad_s', 'rad/s')}; needs "
            f"{need('required_torque_nm', 'N m')}, {need('required_wheel_speed_rad_s', 'rad/s')}")


def print_table(m: dict, f=sys.stdout) -> None:
    def pct(v):
        return "n/a" if v is None else f"{v:.3f} %"

    sat = m["saturated_s"]
    sat_txt = ("not on the bus" if sat is None else
               f"{sat:.3f} s ({100.0 * sat / m['duration_s']:.2f} %) (whole periods)")

    rows = [
        ("log", m["log"]),
        ("steps", f"{m['steps']} ({m['duration_s']:.3f} s)"),
        ("rms error t>=3s", f"{m['rms_err_rad']:.6g} rad ({pct(m['rms_err_pct'])} of amplitude)"),
        ("max error t>=3s", f"{m['max_err_rad']:.6g} rad ({pct(m['max_err_pct'])} of amplitude)"),
        ("fell", "YES at t = {:.3f} s".format(m["fall_time_s"]) if m["fell"] else "no"),
        ("max |wheel speed|", f"{m['max_abs_wheel_speed_rad_s']:.6g} rad/s "
                              f"(last step {m['final_wheel_speed_rad_s']:.6g})"),
        ("max |torque|", _num(m["max_abs_torque_nm"], "N m") + " (at the periods' ends)"),
        ("max |current|", _num(m["max_abs_current_a"], "A") + " (at the periods' ends)"),
        ("at a limit", sat_txt),
        ("TV(u) per second", f"{m['u_tv_per_s']:.6g} rad/s^2/s"),
        ("drive (bus)", _drive(m)),
        ("plant (bus)", _kv(m.get("plant"))),
        ("calibration (bus)", _kv(m.get("calibration"))),
    ]
    w = max(len(k) for k, _ in rows)
    for k, v in rows:
        print(f"{k:<{w}}  {v}", file=f)


def _main(argv) -> int:
    p = Parser(
        prog=PROG, description=__doc__.split("\n\n")[0],
        epilog="example: iwip-report build/traces/paper_sine.log --json r.json\n\n"
               "exit status (docs/exit-status.md): 0 the summary, 2 usage error or a log that "
               "cannot be read or holds no control step (one line).")
    p.add_argument("log", help="CAN log (.log .asc .blf .csv .mf4, or .gz of them)")
    p.add_argument("--amplitude-deg", type=float,
                   help="reference amplitude for the %% figures (default: the firmware's, from "
                        "FW_CalibInfo in the log; else the reference's swing)")
    p.add_argument("--te", type=float, default=TE,
                   help=f"control period [s] (default: SYNC's cycle time in the DBC, {TE:g})")
    p.add_argument("--json", help="also write the summary as JSON ('-' = stdout only JSON)")
    a = p.parse_args(argv)
    m = summarise(a.log, amplitude_of(a), a.te)
    if a.json == "-":
        json.dump(m, sys.stdout, indent=2)
        print()
        return 0
    print_table(m)
    if a.json:
        with open(a.json, "w") as f:
            json.dump(m, f, indent=2)
    return 0


def main(argv=None) -> int:
    return run_main(PROG, _main, argv)


if __name__ == "__main__":
    sys.exit(main())
