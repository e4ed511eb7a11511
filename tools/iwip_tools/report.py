"""iwip-report: the run summary of the MIL runner (tracking error after 3 s,
fall, wheel speed, control activity), computed from a CAN log alone.

The log is decoded through the project's DBC and its frames assigned to
control steps by the protocol's counters (see logtrace.py); time is simulated
time t = k * Te. For a lockstep SIL run the figures agree with the
simulator's own summary (iwip-sim --json) to about 1e-9 relative: the bus
carries the true state quantised to 1e-8 rad.
"""
from __future__ import annotations

import configparser
import json
import math
import os
import sys

from . import logtrace
from .common import ROOT, TE, Parser, ToolError, run_main
from .logio import open_log

PROG = "iwip-report"


def read_messages(path: str):
    """The log's messages through logio (truncation-tolerant, one-line errors)."""
    return open_log(path)


def amplitude_of(args) -> float:
    if args.amplitude_deg is not None:
        return math.radians(args.amplitude_deg)
    if args.scenario:
        path = args.scenario
        if not os.path.exists(path):
            path = os.path.join(ROOT, "scenarios", f"{args.scenario}.ini")
        cp = configparser.ConfigParser(inline_comment_prefixes=(";",))
        if not cp.read(path):
            raise ToolError(f"{args.scenario}: no such scenario file")
        try:
            return math.radians(cp.getfloat("reference", "amplitude_deg"))
        except (configparser.Error, ValueError) as e:
            raise ToolError(f"{path}: [reference] amplitude_deg: {e}") from None
    return float("nan")


def summarise(path: str, amplitude: float, te: float = TE) -> dict:
    d = logtrace.from_messages(read_messages(path), te=te)
    if math.isnan(amplitude):  # no scenario given: the reference's own swing
        amplitude = float((d["theta1_ref"].max() - d["theta1_ref"].min()) / 2.0)
    m = logtrace.metrics(d, amplitude, te=te)
    m["log"] = path
    m["amplitude_rad"] = amplitude
    return m


def print_table(m: dict, f=sys.stdout) -> None:
    def pct(v):
        return "n/a" if v is None else f"{v:.3f} %"

    rows = [
        ("log", m["log"]),
        ("steps", f"{m['steps']} ({m['duration_s']:.3f} s)"),
        ("rms error t>=3s", f"{m['rms_err_rad']:.6g} rad ({pct(m['rms_err_pct'])} of amplitude)"),
        ("max error t>=3s", f"{m['max_err_rad']:.6g} rad ({pct(m['max_err_pct'])} of amplitude)"),
        ("fell", "YES at t = %.3f s" % m["fall_time_s"] if m["fell"] else "no"),
        ("max |wheel speed|", f"{m['max_wheel_speed_rad_s']:.6g} rad/s"),
        ("TV(u) per second", f"{m['u_tv_per_s']:.6g} rad/s^2/s"),
    ]
    w = max(len(k) for k, _ in rows)
    for k, v in rows:
        print(f"{k:<{w}}  {v}", file=f)


def _main(argv) -> int:
    p = Parser(
        prog=PROG, description=__doc__.split("\n\n")[0],
        epilog="example: iwip-report build/traces/paper_sine.log --scenario paper_sine --json r.json")
    p.add_argument("log", help="CAN log (.log .asc .blf .csv .mf4, or .gz of them)")
    p.add_argument("--scenario", help="scenario name or path, for the reference amplitude")
    p.add_argument("--amplitude-deg", type=float, help="reference amplitude instead of --scenario")
    p.add_argument("--te", type=float, default=TE, help="control period [s] (default 0.005)")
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
