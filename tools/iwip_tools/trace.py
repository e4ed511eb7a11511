"""Read the trace CSV written by MIL/SIL (host_sim/trace.c)."""
from __future__ import annotations

import numpy as np

REQUIRED = ("t", "theta1", "theta1_dot", "theta2_dot", "theta1_ref", "y", "z0", "z1", "z2",
            "u", "c1", "c2")


class TraceError(ValueError):
    """The file is not a usable trace."""


def load(path: str) -> np.ndarray:
    """Return the trace as a numpy structured array; raise TraceError with a clear message."""
    try:
        data = np.genfromtxt(path, delimiter=",", names=True, dtype=float, invalid_raise=True)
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
