"""Read the trace CSV written by MIL/SIL (host_sim/trace.c): the record lines
("# scenario: ...", "# plant: k=v ...", "# calibration: PATH cvn=... k=v ...",
"# drive: actuator=NAME torque_limit_nm=... k=v ..."), then the header row and
one row per control period.

Row k is the state at t = k Te and what was applied over [t, t + Te): c2 the
mean net torque on the wheel over the period, i_motor / v_motor / t_motor the
motor at t + Te, drive_bits the drive's MotorStatusBits of the period, lean and
wheel_err the firmware's momentum loop of step k. Older traces lack those
columns (REQUIRED lists the ones every trace has)."""
from __future__ import annotations

import io
import sys

import numpy as np

REQUIRED = ("t", "theta1", "theta1_dot", "theta2_dot", "theta1_ref", "y", "z0", "z1", "z2",
            "u", "c1", "c2")


class TraceError(ValueError):
    """The file is not a usable trace."""


def _record_lines(path: str) -> list[str]:
    lines = []
    try:
        with open(path, encoding="utf-8", errors="replace") as f:
            for line in f:
                if not line.startswith("#"):
                    break
                lines.append(line[1:].strip())
    except OSError as e:
        raise TraceError(f"{path}: cannot read: {e.strerror or e}") from None
    return lines


def record(path: str) -> dict:
    """The run's record from the trace's comment lines: {"scenario": path,
    "seed": int, "plant": {key: value}, "calibration": {"path": ..., key: value},
    "drive": {"actuator": "ideal"|"current"|"voltage", "torque_limit_nm": ...,
    "wheel_speed_limit_rad_s": ..., "required_torque_nm": ...,
    "required_wheel_speed_rad_s": ..., and for a motor drive kt_nm_per_a,
    resistance_ohm, vbus_v, current_max_a}}. Values are floats where they parse
    as numbers ("inf": the ideal drive's limits are float('inf')), else strings;
    a key is absent where the trace has no such line, {} if it has no record
    (an older trace)."""
    out: dict = {}
    for line in _record_lines(path):
        kind, _, rest = line.partition(": ")
        words = rest.split()
        fields: dict = {}
        if kind in ("scenario", "calibration") and words:
            fields["path"] = words.pop(0)  # the first word, whatever it holds ('=' too)
        for w in words:
            k, eq, v = w.partition("=")
            if not eq:
                continue
            try:
                fields[k] = float(v)
            except ValueError:
                fields[k] = v
        if kind == "scenario":
            out["scenario"] = fields.get("path")
            if "seed" in fields:
                out["seed"] = int(fields["seed"])
        elif kind in ("plant", "calibration", "drive"):
            out[kind] = fields
    return out


def load(path: str) -> np.ndarray:
    """Return the trace as a numpy structured array; raise TraceError with a clear
    message.  A last row without its newline is a row the writer did not finish
    (a killed run's PATH.part): it is dropped with a warning on stderr, and the
    complete rows are returned; a malformed row anywhere else is an error."""
    skip = len(_record_lines(path))
    try:
        with open(path, encoding="utf-8", errors="replace") as f:
            text = f.read()
    except OSError as e:
        raise TraceError(f"{path}: cannot read: {e.strerror or e}") from None
    if text and not text.endswith("\n"):
        cut = text.rfind("\n") + 1
        if text[cut:].strip():
            print(f"warning: {path}: dropped a torn last row (the run stopped mid-row)",
                  file=sys.stderr)
        text = text[:cut]
    try:
        data = np.genfromtxt(io.StringIO(text), delimiter=",", names=True, dtype=float,
                             invalid_raise=True, skip_header=skip,
                             comments=None)  # type: ignore[call-overload]  # numpy's stubs
    except (ValueError, IndexError) as e:
        raise TraceError(f"{path}: malformed or empty trace: {e}") from None
    if data.dtype.names is None or data.size == 0:
        raise TraceError(f"{path}: empty trace (no header or no rows)")
    missing = [c for c in REQUIRED if c not in data.dtype.names]
    if missing:
        raise TraceError(f"{path}: not a trace, missing columns: {', '.join(missing)}")
    return np.atleast_1d(data)
