"""iwip-inject: inject a disturbance torque C1(t) and encoder faults into the simulator over CAN.

C1(t) is the sum of one or more profile terms (constant, step, ramp, sine,
chirp, pulse, csv). Each set-point goes out as a TOOL_Disturbance frame
(0x200). The simulator adds it on top of the scenario's own C1. A
sensor-fault term sends TOOL_SimControl (0x201) to switch an encoder fault on
and back off.

Every profile is a plain class (Constant, Step, Ramp, Sine, Chirp, Pulse,
Table, Sum, SensorFault; iwip_tools.inject.profiles) with no bus behind it, so
tests and other tools can import and sample it. run_sync() and run_free()
(iwip_tools.inject.senders) are the two send loops: they take an open
python-can bus and a threading.Event that stops them. The command line is
iwip_tools.inject.cli; the ids, scales and choices it sends come from the DBC
(iwip_tools.inject.dbc).
"""
from __future__ import annotations

from ..common import ToolError
from .cli import PROG, _parser, main, parse_profile
from .dbc import APPLY_NOW, C1_MAX, C1_SCALE, FAULT_CODES, SYNC_ID
from .profiles import (
                       Chirp,
                       Constant,
                       ProfileError,
                       Pulse,
                       Ramp,
                       SensorFault,
                       Sine,
                       Step,
                       Sum,
                       Table,
                       Term,
                       check_faults,
                       fault_at,
                       load_csv,
                       sample,
)
from .senders import _CTL_ALIVE, Stats, Tx, run_free, run_sync, sim_control_frame

__all__ = ["APPLY_NOW", "C1_MAX", "C1_SCALE", "FAULT_CODES", "PROG", "SYNC_ID", "Chirp", "Constant",
           "ProfileError", "Pulse", "Ramp", "SensorFault", "Sine", "Stats", "Step", "Sum", "Table",
           "Term", "ToolError", "Tx", "_CTL_ALIVE", "_parser", "check_faults", "fault_at",
           "load_csv", "main", "parse_profile", "run_free", "run_sync", "sample",
           "sim_control_frame"]
