"""Rebuild the per-step trace of a run from a CAN log alone, through the DBC.

Frames are assigned to control steps by the protocol's own counters: the
simulator's frames of step k precede SYNC(k) (SyncCounter = k mod 2^16), the
firmware's telemetry of step k ends with FW_TlmState(TlmSync = k), and
FW_MotorCmd carries CmdSync = k mod 2^12. Time is t = k * Te (simulated time),
so a lockstep log gives the same t as the simulator's trace whatever the wall
clock did. Columns are those of the trace CSV (host_sim/trace.c) that the bus
carries; `zeta` (needs the plant's I) is not reconstructed, and `c1` of the
last step is NaN (SIM_Truth2 reports C1 one period late).
"""
from __future__ import annotations

import numpy as np

from .common import TE, ToolError, load_dbc

# trace column -> (message, signal)
SIM_SIGNALS = {
    "theta1": ("SIM_Truth", "TruthTheta1"),
    "theta1_dot": ("SIM_Truth", "TruthTheta1Dot"),
    "theta2_dot": ("SIM_Truth2", "TruthWheelSpeed"),
    "c1": ("SIM_Truth2", "TruthC1"),
    "y": ("SIM_Encoder", "Theta1"),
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
}
COLUMNS = ["t", *SIM_SIGNALS, *FW_SIGNALS, "c2"]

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
}


def _record_entry(record: dict, sig: dict) -> None:
    """One SIM_PlantInfo / FW_CalibInfo entry into record (the latest wins)."""
    for name, value in sig.items():
        if name == "CalibCvn":
            record.setdefault("calibration", {})["cvn"] = f"0x{int(value):08x}"
        elif name in RECORD_SIGNALS:
            obj, key, scale = RECORD_SIGNALS[name]
            # the bus carries 1e-12 units: round to 12 significant digits
            record.setdefault(obj, {})[key] = float(f"{float(value) * scale:.12g}")


class _Unwrap:
    """Unwrap a modular counter into a monotonic step index."""

    def __init__(self, modulus: int):
        self.mod = modulus
        self.last = None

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
    CVN and model), each holding the keys it saw."""
    db = load_dbc()
    by_id = {m.frame_id: m for m in db.messages}
    sync_k = _Unwrap(1 << 16)
    pending_sim: dict = {}
    pending_fw: dict = {}
    sim_rows: dict = {}
    fw_rows: dict = {}
    cmd: dict = {}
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
        elif name in ("SIM_Truth", "SIM_Truth2", "SIM_Encoder"):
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
        elif name == "FW_MotorCmd":
            c = int(sig["CmdSync"])
            k = last_k + ((c - last_k) % 4096 + 2048) % 4096 - 2048
            cmd[k] = sig["TorqueCmd"] if int(sig["CmdMode"]) == 1 else 0.0
    if n_frames == 0:
        raise ToolError("the log holds no frame of the IWIP protocol (wrong bus or wrong file?)")
    steps = sorted(k for k in sim_rows if k in fw_rows)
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
        out["c2"][i] = cmd.get(k, np.nan)
        # SIM_Truth2 of step k+1 carries the C1 applied over step k
        nxt = sim_rows.get(k + 1, {})
        out["c1"][i] = nxt["SIM_Truth2"]["TruthC1"] if "SIM_Truth2" in nxt else np.nan
    return out


def metrics(d: np.ndarray, amplitude: float, settle: float = 3.0,
            fall_rad: float = np.radians(30.0), te: float = TE) -> dict:
    """The MIL/SIL run summary (host_sim/metrics.c) computed from a rebuilt trace."""
    e = d["theta1"] - d["theta1_ref"]
    m = d["t"] >= settle - 1e-9
    rms = float(np.sqrt(np.mean(e[m] ** 2))) if m.any() else float("nan")
    mx = float(np.max(np.abs(e[m]))) if m.any() else float("nan")
    fell_idx = np.nonzero(np.abs(d["theta1"]) > fall_rad)[0]
    duration = len(d) * te
    return {
        "steps": int(len(d)),
        "duration_s": duration,
        "rms_err_rad": rms,
        "max_err_rad": mx,
        "rms_err_pct": 100.0 * rms / amplitude if amplitude > 0 else None,
        "max_err_pct": 100.0 * mx / amplitude if amplitude > 0 else None,
        "fell": bool(len(fell_idx)),
        "fall_time_s": float(d["t"][fell_idx[0]]) if len(fell_idx) else None,
        "max_wheel_speed_rad_s": float(np.max(np.abs(d["theta2_dot"]))),
        "u_tv_per_s": float(np.sum(np.abs(np.diff(d["u"])))) / duration,
    }
