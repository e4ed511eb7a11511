"""Rebuild the per-step trace of a run from a CAN log alone, through the DBC.

Frames are assigned to control steps by the protocol's own counters: the
simulator's frames of step k precede SYNC(k) (SyncCounter = k mod 2^16), the
firmware's telemetry of step k ends with FW_TlmState(TlmSync = k), and
FW_MotorCmd carries CmdSync = k mod 2^12. Time is t = k * Te (simulated time),
so a lockstep log gives the same t as the simulator's trace whatever the wall
clock did. Columns are those of the trace CSV (host_sim/trace.c) that the bus
carries; `zeta` (needs the plant's I) is not reconstructed.

Row k of the trace is the state at t = k Te and what was applied over
[t, t + Te); the simulator reports that period in the frames of step k + 1
(before SYNC(k + 1)): c1 (SIM_Truth2.TruthC1), c2 (SIM_Truth3.TruthC2, the
mean net torque on the wheel), t_motor and v_motor (SIM_Truth3, at t + Te),
i_motor and drive_bits (SIM_MotorStatus.MotorCurrent, MotorStatusBits). These
columns are NaN in the last step (its period is never reported) and in a log
without those frames. lean and wheel_err are the firmware's FW_TlmWheel of
step k; fw_state and fw_sat (FW_TlmState's TlmFwState and TlmSat: bit0/bit1
its torque command at the actuator's upper/lower bound, bit2 the lean at its
limit) are not trace columns. The bus quantises them: c2 1e-8 N m, t_motor 1e-4 N m, v_motor
1e-3 V, i_motor 1e-3 A, lean 1e-8 rad, wheel_err 1e-4 rad/s.
"""
from __future__ import annotations

import numpy as np

from .common import TE, ToolError, load_dbc

# trace column -> (message, signal)
SIM_SIGNALS = {
    "theta1": ("SIM_Truth", "TruthTheta1"),
    "theta1_dot": ("SIM_Truth", "TruthTheta1Dot"),
    "theta2_dot": ("SIM_Truth2", "TruthWheelSpeed"),
    "y": ("SIM_Encoder", "Theta1"),
}
# trace column -> (message, signal) of the simulator's frames of step k + 1:
# they report the period [t(k), t(k+1)) that row k applied
SIM_NEXT_SIGNALS = {
    "c1": ("SIM_Truth2", "TruthC1"),
    "c2": ("SIM_Truth3", "TruthC2"),
    "i_motor": ("SIM_MotorStatus", "MotorCurrent"),
    "v_motor": ("SIM_Truth3", "TruthMotorVoltage"),
    "t_motor": ("SIM_Truth3", "TruthMotorTorque"),
    "drive_bits": ("SIM_MotorStatus", "MotorStatusBits"),
}
FW_SIGNALS = {
    "theta1_ref": ("FW_TlmRef", "TlmRef"),
    "theta1_ref_dot": ("FW_TlmRef", "TlmRefDot"),
    "z0": ("FW_TlmZ01", "TlmZ0"),
    "z1": ("FW_TlmZ01", "TlmZ1"),
    "z2": ("FW_TlmZ2U", "TlmZ2"),
    "u": ("FW_TlmZ2U", "TlmU"),
    "sigma": ("FW_TlmSigma", "TlmSigma"),
    "sigma_dot": ("FW_TlmSigma", "TlmSigmaDot"),
    "sigma_ddot": ("FW_TlmSigma2", "TlmSigmaDdot"),
    "zeta_hat": ("FW_TlmSigma2", "TlmZetaHat"),
    "psi": ("FW_TlmState", "TlmPsi"),
    "fw_state": ("FW_TlmState", "TlmFwState"),
    "fw_sat": ("FW_TlmState", "TlmSat"),
    "lean": ("FW_TlmWheel", "TlmLean"),
    "wheel_err": ("FW_TlmWheel", "TlmWheelErr"),
}
SIM_STEP_MESSAGES = ("SIM_Truth", "SIM_Truth2", "SIM_Truth3", "SIM_Encoder", "SIM_MotorStatus")
# fw_state and fw_sat (TlmFwState, TlmSat) are not trace columns
COLUMNS = ["t", *SIM_SIGNALS, *FW_SIGNALS, *SIM_NEXT_SIGNALS]

# the drive's MotorStatusBits at a limit: bit2 current limit, bit3 voltage limit
LIMIT_BITS = 0x0C
# SIM_PlantInfo.PlantActuator
ACTUATORS = {0: "ideal", 1: "current", 2: "voltage"}

# the run's record on the bus: signal -> (record object, key, scale to the key's unit)
RECORD_SIGNALS = {
    "PlantMlg": ("plant", "mlg_nm", 1.0),
    "PlantInertia": ("plant", "inertia_kgm2", 1.0),
    "PlantWheelInertia": ("plant", "wheel_inertia_kgm2", 1.0),
    "PlantTheta1Bias": ("plant", "theta1_bias_deg", 180.0 / np.pi),
    "CalibMlg": ("calibration", "mlg_nm", 1.0),
    "CalibInertia": ("calibration", "inertia_kgm2", 1.0),
    "CalibWheelInertia": ("calibration", "wheel_inertia_kgm2", 1.0),
    "CalibRefAmplitude": ("calibration", "amplitude_deg", 180.0 / np.pi),
    # top-level keys, as in the MIL/SIL summary (a limit of 0 on the bus: none)
    "PlantTorqueLimit": (None, "torque_limit_nm", 1.0),
    "PlantWheelSpeedLimit": (None, "wheel_speed_limit_rad_s", 1.0),
    "PlantRequiredTorque": (None, "required_torque_nm", 1.0),
    "PlantRequiredWheelSpeed": (None, "required_wheel_speed_rad_s", 1.0),
}
ZERO_IS_NONE = ("torque_limit_nm", "wheel_speed_limit_rad_s")


def _record_entry(record: dict, sig: dict) -> None:
    """One SIM_PlantInfo / FW_CalibInfo entry into record (the latest wins)."""
    for name, value in sig.items():
        if name == "CalibCvn":
            record.setdefault("calibration", {})["cvn"] = f"0x{int(value):08x}"
        elif name == "PlantActuator":
            record["actuator"] = ACTUATORS.get(int(value), f"unknown ({int(value)})")
        elif name in RECORD_SIGNALS:
            obj, key, scale = RECORD_SIGNALS[name]
            # the bus carries 1e-12 units: round to 12 significant digits
            v: float | None = float(f"{float(value) * scale:.12g}")
            if key in ZERO_IS_NONE and v == 0.0:
                v = None  # the ideal drive: no limit
            (record if obj is None else record.setdefault(obj, {}))[key] = v


class _Unwrap:
    """Unwrap a modular counter into a monotonic step index."""

    def __init__(self, modulus: int):
        self.mod = modulus
        self.last: int | None = None

    def __call__(self, c: int) -> int:
        if self.last is None:
            self.last = c
            return c
        delta = (c - self.last) % self.mod
        if delta > self.mod // 2:  # went back a little: a late frame
            delta -= self.mod
        self.last += delta
        return self.last


def from_messages(messages, te: float = TE, record: dict | None = None) -> np.ndarray:
    """messages: iterable of can.Message. Returns a structured array, one row per
    step that has both the simulator's and the firmware's frames. If `record` is
    a dict, the run's record the bus carries is put in it: "plant" (SIM_PlantInfo:
    the simulated plant's truth) and "calibration" (FW_CalibInfo: the firmware's
    CVN and model), each holding the keys it saw, and as top-level keys (as in
    the simulator's summary) those of SIM_PlantInfo 4..8 it saw: actuator
    ("ideal", "current", "voltage"), torque_limit_nm and wheel_speed_limit_rad_s
    (None: the ideal drive has none), required_torque_nm,
    required_wheel_speed_rad_s."""
    db = load_dbc()
    by_id = {m.frame_id: m for m in db.messages}
    sync_k = _Unwrap(1 << 16)
    pending_sim: dict = {}
    pending_fw: dict = {}
    sim_rows: dict = {}
    fw_rows: dict = {}
    last_k = 0
    n_frames = 0
    for msg in messages:
        if msg.is_error_frame or msg.is_remote_frame:
            continue
        m = by_id.get(msg.arbitration_id)
        if m is None or len(msg.data) != m.length:
            continue
        try:
            sig = m.decode(bytes(msg.data), decode_choices=False)
        except Exception:  # noqa: BLE001 - a frame that does not decode is skipped
            continue
        n_frames += 1
        name = m.name
        if name == "SYNC":
            k = sync_k(int(sig["SyncCounter"]))
            sim_rows[k] = dict(pending_sim)
            pending_sim.clear()
            last_k = k
        elif name in SIM_STEP_MESSAGES:
            pending_sim[name] = sig
        elif name.startswith("FW_Tlm"):
            pending_fw[name] = sig
            if name == "FW_TlmState":
                # TlmSync is the full 16-bit counter: place it near the last SYNC
                c = int(sig["TlmSync"])
                k = last_k + ((c - last_k) % (1 << 16) + (1 << 15)) % (1 << 16) - (1 << 15)
                fw_rows[k] = dict(pending_fw)
                pending_fw.clear()
        elif name in ("SIM_PlantInfo", "FW_CalibInfo"):
            if record is not None:
                _record_entry(record, sig)
    if n_frames == 0:
        raise ToolError("the log holds no frame of the IWIP protocol (wrong bus or wrong file?)")
    steps = sorted(k for k in sim_rows if k in fw_rows)
    if record is not None:
        record["coverage"] = coverage(sim_rows, fw_rows)
    if not steps:
        raise ToolError("the log has no complete control step (SYNC with the firmware's "
                        "telemetry): was the firmware running?")
    out = np.zeros(len(steps), dtype=[(c, "f8") for c in COLUMNS])
    for i, k in enumerate(steps):
        srow, frow = sim_rows[k], fw_rows[k]
        out["t"][i] = k * te
        for col, (msg, s) in SIM_SIGNALS.items():
            out[col][i] = srow[msg][s] if msg in srow else np.nan
        for col, (msg, s) in FW_SIGNALS.items():
            out[col][i] = frow[msg][s] if msg in frow else np.nan
        # the frames of step k+1 report the period of step k
        nxt = sim_rows.get(k + 1, {})
        for col, (msg, s) in SIM_NEXT_SIGNALS.items():
            out[col][i] = nxt[msg][s] if msg in nxt else np.nan
    return out


def coverage(sim_rows: dict, fw_rows: dict) -> dict:
    """How complete the log is, from the protocol's step counters: the steps
    from the first to the last one seen (SYNC or the firmware's TlmSync), how
    many have a SYNC, how many have the firmware's telemetry, how many both (the
    rows of the trace), and the missing ones."""
    seen = set(sim_rows) | set(fw_rows)
    if not seen:
        return {"steps_span": 0, "steps_sync": 0, "steps_fw": 0, "steps_complete": 0,
                "steps_missing": 0}
    span = max(seen) - min(seen) + 1
    complete = len(set(sim_rows) & set(fw_rows))
    return {"steps_span": span, "steps_sync": len(sim_rows), "steps_fw": len(fw_rows),
            "steps_complete": complete, "steps_missing": span - complete}


def coverage_warning(path: str, cov: dict) -> str | None:
    """One warning line when steps are missing from the log, else None."""
    missing = cov.get("steps_missing", 0)
    if not missing:
        return None
    span = cov["steps_span"]
    return (f"warning: {path}: {missing} of {span} control steps ({100.0 * missing / span:.1f} %) "
            f"lack frames (SYNC in {cov['steps_sync']}, the firmware's telemetry in "
            f"{cov['steps_fw']}): the log lost frames (candump's default receive buffer drops "
            f"them at this rate; iwip-log does not); the figures leave the gaps open and the "
            f"metrics use the complete steps only")


def with_gaps(d: np.ndarray, te: float = TE) -> np.ndarray:
    """The rows with a NaN row inserted wherever steps are missing, so that a
    line plot breaks there instead of drawing across the gap."""
    if len(d) < 2:
        return d
    k = np.rint(d["t"] / te).astype(np.int64)
    breaks = np.nonzero(np.diff(k) > 1)[0]
    if breaks.size == 0:
        return d
    gap = np.full(1, np.nan, dtype=d.dtype)
    parts = []
    start = 0
    for b in breaks:
        parts.append(d[start:b + 1])
        g = gap.copy()
        g["t"] = (k[b] + 1) * te
        parts.append(g)
        start = int(b) + 1
    parts.append(d[start:])
    return np.concatenate(parts)


def _nanmax_abs(x: np.ndarray):
    """max |x| over the finite values; None if there is none."""
    x = np.abs(x[np.isfinite(x)])
    return float(np.max(x)) if len(x) else None


def metrics(d: np.ndarray, amplitude: float, settle: float = 3.0,
            fall_rad: float = np.radians(30.0), te: float = TE) -> dict:
    """The MIL/SIL run summary (host_sim/metrics.c) computed from a rebuilt trace.

    The drive figures come from what the bus reports once per period, where
    the simulator's own come from its sub-steps:
      max_abs_wheel_speed_rad_s, final_wheel_speed_rad_s  the wheel speed at
          the steps' starts t = k Te (SIM_Truth2): the simulator also counts the
          state after the last period, one step later than the last row;
      max_abs_torque_nm, max_abs_current_a  |t_motor| and |i_motor| at the
          periods' ends (SIM_Truth3, SIM_MotorStatus): a lower bound of the
          simulator's peak over the sub-steps (the same for the ideal drive,
          whose torque is constant over the period);
      saturated_s  Te x the periods whose MotorStatusBits have the current or
          the voltage limit (0x0C): an upper bound of the simulator's time at
          a limit, which counts the sub-steps.
    A figure the log does not carry (no SIM_Truth3 / SIM_MotorStatus) is None."""
    e = d["theta1"] - d["theta1_ref"]
    m = d["t"] >= settle - 1e-9
    rms = float(np.sqrt(np.mean(e[m] ** 2))) if m.any() else float("nan")
    mx = float(np.max(np.abs(e[m]))) if m.any() else float("nan")
    fell_idx = np.nonzero(np.abs(d["theta1"]) > fall_rad)[0]
    duration = len(d) * te
    bits = d["drive_bits"][np.isfinite(d["drive_bits"])].astype(int)
    return {
        "steps": int(len(d)),
        "duration_s": duration,
        "rms_err_rad": rms,
        "max_err_rad": mx,
        "rms_err_pct": 100.0 * rms / amplitude if amplitude > 0 else None,
        "max_err_pct": 100.0 * mx / amplitude if amplitude > 0 else None,
        "fell": bool(len(fell_idx)),
        "fall_time_s": float(d["t"][fell_idx[0]]) if len(fell_idx) else None,
        "max_abs_wheel_speed_rad_s": float(np.max(np.abs(d["theta2_dot"]))),
        "final_wheel_speed_rad_s": float(d["theta2_dot"][-1]),
        "max_abs_torque_nm": _nanmax_abs(d["t_motor"]),
        "max_abs_current_a": _nanmax_abs(d["i_motor"]),
        "saturated_s": te * int(np.count_nonzero(bits & LIMIT_BITS)) if len(bits) else None,
        "u_tv_per_s": float(np.sum(np.abs(np.diff(d["u"])))) / duration,
    }
