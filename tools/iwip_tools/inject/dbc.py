"""What iwip-inject puts on the bus, read from the DBC (the one source): the
SYNC id, the TOOL_Disturbance and TOOL_SimControl signals' scales, ranges and
choices."""
from __future__ import annotations

from .. import protocol

SYNC_ID = protocol.frame_id(protocol.SYNC)
DIST_NAME = protocol.DISTURBANCE
CTL_NAME = protocol.SIM_CONTROL
_DIST = protocol.db().get_message_by_name(DIST_NAME)
_CTL = protocol.db().get_message_by_name(CTL_NAME)
_C1 = _DIST.get_signal_by_name("DistC1")


def _choices(msg, signal: str) -> dict:
    return {str(name).lower(): int(v) for v, name in msg.get_signal_by_name(signal).choices.items()}


APPLY_NOW = int(_DIST.get_signal_by_name("DistApplyAt").maximum)  # DistApplyAt: as soon as received
_MODES = _choices(_DIST, "DistMode")
MODE_SET, MODE_OFF = _MODES["set"], _MODES["off"]                  # DistMode
C1_SCALE = float(_C1.scale)   # DistC1 resolution [N.m]
C1_MAX = float(_C1.maximum)   # DistC1 range [N.m] (int32 * scale)
FAULT_CODES = _choices(_CTL, "SensorFault")                       # none offset stuck dropout
