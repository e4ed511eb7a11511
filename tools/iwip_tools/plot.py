"""iwip-plot: redraw the paper's figures from a CAN log alone.

The log is decoded through the DBC (logtrace.py) into the same columns as the
simulator's trace, then drawn by the same code as `make figures` (the same
seven PNGs, units and layout: iwip-figures --help). The drive's record the bus
carries (SIM_PlantInfo: actuator, torque and wheel speed limits) draws the
limits; the bus does not carry the motor's Kt, R, vbus and current limit, so
torque_speed.png has the limits but not the supply lines, and wheel.png the
motor current without its limit, that `make figures` draws from a trace.
"""
from __future__ import annotations

import os
import sys

import numpy as np

from . import figures, logtrace
from .common import Parser, run_main
from .report import read_messages

PROG = "iwip-plot"


def _main(argv) -> int:
    p = Parser(prog=PROG, description=__doc__.split("\n\n")[0],
                                epilog="example: iwip-plot run.log --out figs/. "
                                       "exit status (docs/exit-status.md): 0 drawn, 2 usage "
                                       "error or a log that cannot be read or holds no control "
                                       "step (one line).")
    p.add_argument("log", help="CAN log (.log .asc .blf .csv .mf4, or .gz of them)")
    p.add_argument("--out", required=True, help="directory for the PNGs (created)")
    p.add_argument("--title", help="name in the figure titles (default: the log's name)")
    p.add_argument("--inertia", type=float,
                   help="plant I [kg m^2] for zeta = C1/I in estimates.png (default: the "
                        "plant's, from SIM_PlantInfo in the log; else set A's 4.572e-3)")
    a = p.parse_args(argv)
    record: dict = {}
    d = logtrace.from_messages(read_messages(a.log), record=record)
    warning = logtrace.coverage_warning(a.log, record.get("coverage", {}))
    if warning:
        print(warning, file=sys.stderr)
    d = logtrace.with_gaps(d)
    inertia = a.inertia or (record.get("plant") or {}).get("inertia_kgm2") or 4.572e-3
    drive = {k: record[k] for k in ("actuator", "torque_limit_nm", "wheel_speed_limit_rad_s",
                                    "required_torque_nm", "required_wheel_speed_rad_s")
             if k in record}
    # the figures code takes trace columns; add zeta from C1 and the given inertia
    full = np.zeros(len(d), dtype=d.dtype.descr + [("zeta", "f8")])
    for c in d.dtype.names or ():
        full[c] = d[c]
    full["zeta"] = d["c1"] / inertia
    name = a.title or os.path.splitext(os.path.basename(a.log))[0]
    os.makedirs(a.out, exist_ok=True)
    for fig in figures.FIGURES:
        print(fig(full, a.out, name, drive))
    return 0


def main(argv=None) -> int:
    return run_main(PROG, _main, argv)


if __name__ == "__main__":
    sys.exit(main())
