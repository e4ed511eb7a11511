"""Protocol facts for the Python tools, read from the DBC through cantools
(the DBC is the one source: firmware/protocol/iwip.dbc, found as common.py
says): message ids by name and periods from GenMsgCycleTime."""
from __future__ import annotations

import functools
from typing import Any

from .common import ToolError, load_dbc

SYNC = "SYNC"                    # the plant's step clock: SyncCounter, one per control period
DISTURBANCE = "TOOL_Disturbance"
SIM_CONTROL = "TOOL_SimControl"


@functools.cache
def _db(path: str) -> Any:
    return load_dbc(path)


def db() -> Any:
    """The DBC in use (cached per path)."""
    from . import common

    return _db(common.DBC_PATH)


def frame_id(name: str) -> int:
    """The CAN id of message NAME."""
    try:
        return int(db().get_message_by_name(name).frame_id)
    except KeyError:
        raise ToolError(f"the DBC has no message {name}") from None


def period_s(name: str) -> float:
    """Message NAME's cycle time (GenMsgCycleTime) in seconds."""
    try:
        ms = db().get_message_by_name(name).cycle_time
    except KeyError:
        raise ToolError(f"the DBC has no message {name}") from None
    if not ms:
        raise ToolError(f"the DBC gives {name} no cycle time (GenMsgCycleTime)")
    return ms / 1000.0
