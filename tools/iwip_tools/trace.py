"""Read the trace CSV written by MIL/SIL (host_sim/trace.c): the record lines
("# scenario: ...", "# plant: k=v ...", "# calibration: PATH cvn=... k=v ..."),
then the header row and one row per control period."""
from __future__ import annotations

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
    "seed": int, "plant": {key: value}, "calibration": {"path": ..., key: value}}.
    Values are floats where they parse as numbers, else strings; {} if the
    trace has no record (an older trace)."""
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
        elif kind in ("plant", "calibration"):
            out[kind] = fields
    return out


def load(path: str) -> np.ndarray:
    """Return the trace as a numpy structured array; raise TraceError with a clear message."""
    skip = len(_record_lines(path))
    try:
        data = np.genfromtxt(path, delimiter=",", names=True, dtype=float, invalid_raise=True,
                             skip_header=skip, comments=None)
    except OSError as e:
        raise TraceError(f"{path}: cannot read: {e.strerror or e}") from None
    except (ValueError, IndexError) as e:
        raise TraceError(f"{path}: malformed or empty trace: {e}") from None
    if data.dtype.names is None or data.size == 0:
        raise TraceError(f"{path}: empty trace (no header or no rows)")
    missing = [c for c in REQUIRED if c not in data.dtype.names]
    if missing:
        raise TraceError(f"{path}: not a trace, missing columns: {', '.join(missing)}")
    return np.atleast_1d(data)
