"""Draw the paper's figures (Zayane-Aissa et al. 2015, Figs. 3-7) from a trace CSV.

Writes six PNGs into --out:
  states.png        theta1 and theta1' against the reference, and the wheel speed (Fig. 3)
  phase.png         phase portrait theta1' vs theta1 with the reference's (Fig. 4)
  control.png       u (and the torque C2), Psi (Fig. 5)
  perturbation.png  C1 with the noisy measurement, tracking, wheel speed (Figs. 6/7)
  estimates.png     differentiator estimates against the truth, zeta_hat against zeta
  torque_speed.png  the motor's torque against the wheel speed: the run's operating
                    points inside the drive's envelope (current limit, supply lines)

Where the trace records a motor drive ("# drive:" line, trace.record), the
wheel panels draw its no-load speed limit vbus/Kt and 80 % of it, and shade
the periods the drive spent at its current or voltage limit (drive_bits bit2,
bit3); the tracking panels draw the reference plus the momentum loop's lean
when the firmware leaned. An older trace without those columns or that line
gets the figures without them.
"""
from __future__ import annotations

import argparse
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from .trace import TraceError, load, record  # noqa: E402

DEG = 180.0 / np.pi
REF_STYLE = dict(color="tab:red", lw=1.2, label="reference")
ACT_STYLE = dict(color="tab:blue", lw=1.0, label="achieved")
LEAN_STYLE = dict(color="black", lw=0.9, ls="--", zorder=3, label="reference + lean")
LIMIT_BITS = 0x0C  # MotorStatusBits: bit2 current limit, bit3 voltage limit
WHEEL_MARGIN = 0.8  # the fraction of the speed limit the feasibility check uses


def _finite(v) -> float | None:
    try:
        v = float(v)
    except (TypeError, ValueError):
        return None
    return v if np.isfinite(v) and v > 0 else None


def _has(d, col) -> bool:
    return col in d.dtype.names and bool(np.any(np.isfinite(d[col])))


def _title(scn_name: str, what: str) -> str:
    return f"{scn_name}: {what}"


def _save(fig, out: str, name: str) -> str:
    path = os.path.join(out, name)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _tracking(ax, d):
    ax.plot(d["t"], d["theta1_ref"] * DEG, **REF_STYLE)
    if _has(d, "lean") and np.nanmax(np.abs(d["lean"])) > 0.0:
        ax.plot(d["t"], (d["theta1_ref"] + d["lean"]) * DEG, **LEAN_STYLE)
    ax.plot(d["t"], d["theta1"] * DEG, **ACT_STYLE)
    ax.set_ylabel(r"$\theta_1$ [deg]")
    ax.legend(loc="upper right")


def _te(d) -> float:
    return float(d["t"][1] - d["t"][0]) if len(d) > 1 else 0.005


def _limited_spans(d):
    """(start, end) times of the runs of periods at a current or voltage limit."""
    if not _has(d, "drive_bits"):
        return []
    bits = np.nan_to_num(d["drive_bits"]).astype(int)
    on = (bits & LIMIT_BITS) != 0
    te = _te(d)
    spans = []
    k = 0
    while k < len(on):
        if on[k]:
            j = k
            while j + 1 < len(on) and on[j + 1]:
                j += 1
            spans.append((float(d["t"][k]), float(d["t"][j]) + te))  # row k: [t, t + Te)
            k = j + 1
        else:
            k += 1
    return spans


def _wheel(ax, d, drive=None):
    ax.plot(d["t"], d["theta2_dot"], color="tab:green", lw=1.0, label=r"$\dot\theta_2$")
    lim = _finite((drive or {}).get("wheel_speed_limit_rad_s"))
    if lim is not None:
        for sgn in (1, -1):
            ax.axhline(sgn * lim, color="black", ls="--", lw=0.9,
                       label=f"no-load limit $\\pm${lim:.0f} rad/s" if sgn > 0 else None)
            ax.axhline(sgn * WHEEL_MARGIN * lim, color="tab:gray", ls="--", lw=0.9,
                       label=f"{WHEEL_MARGIN:.0%} of it" if sgn > 0 else None)
    for i, (t0, t1) in enumerate(_limited_spans(d)):
        ax.axvspan(t0, t1, color="tab:red", alpha=0.2, lw=0,
                   label="drive at current/voltage limit" if i == 0 else None)
    ax.set_ylabel(r"wheel $\dot\theta_2$ [rad/s]")
    ax.set_xlabel("t [s]")
    if ax.get_legend_handles_labels()[0] and (lim is not None or _limited_spans(d)):
        ax.legend(loc="upper left", fontsize=8)


def fig_states(d, out, name, drive=None):
    fig, ax = plt.subplots(3, 1, figsize=(8, 7.5), sharex=True)
    _tracking(ax[0], d)
    ax[0].set_title(_title(name, "states against the reference (cf. Fig. 3)"))
    if "theta1_ref_dot" in d.dtype.names:
        ax[1].plot(d["t"], d["theta1_ref_dot"], **REF_STYLE)
    ax[1].plot(d["t"], d["theta1_dot"], **ACT_STYLE)
    ax[1].set_ylabel(r"$\dot\theta_1$ [rad/s]")
    _wheel(ax[2], d, drive)
    for a in ax:
        a.grid(alpha=0.3)
    return _save(fig, out, "states.png")


def fig_phase(d, out, name, drive=None):
    fig, ax = plt.subplots(figsize=(6.5, 5.5))
    if "theta1_ref_dot" in d.dtype.names:
        ax.plot(d["theta1_ref"] * DEG, d["theta1_ref_dot"], **REF_STYLE)
    ax.plot(d["theta1"] * DEG, d["theta1_dot"], **ACT_STYLE)
    ax.plot(d["theta1"][0] * DEG, d["theta1_dot"][0], "ko", ms=5, label="start")
    ax.set_xlabel(r"$\theta_1$ [deg]")
    ax.set_ylabel(r"$\dot\theta_1$ [rad/s]")
    ax.set_title(_title(name, "phase portrait (cf. Fig. 4)"))
    ax.legend(loc="upper right")
    ax.grid(alpha=0.3)
    return _save(fig, out, "phase.png")


def fig_control(d, out, name, drive=None):
    n = 3 if "psi" in d.dtype.names else 2
    fig, ax = plt.subplots(n, 1, figsize=(8, 2.4 * n + 0.6), sharex=True)
    ax[0].plot(d["t"], d["u"], color="tab:purple", lw=0.8)
    ax[0].set_ylabel(r"$u=-C_2/I$ [rad/s$^2$]")
    ax[0].set_title(_title(name, "control (cf. Fig. 5)"))
    if _has(d, "t_motor"):
        # a trace with the drive's columns: c2 is the mean net torque on the wheel
        ax[1].plot(d["t"], d["c2"] * 1e3, color="tab:orange", lw=0.8,
                   label=r"net torque $C_2$ (period mean)")
        ax[1].plot(d["t"] + _te(d), d["t_motor"] * 1e3, color="tab:brown", lw=0.6, ls="--",
                   label=r"motor torque $K_t i$")
        lim = _finite((drive or {}).get("torque_limit_nm"))
        if lim is not None:
            for sgn in (1, -1):
                ax[1].axhline(sgn * lim * 1e3, color="black", ls="--", lw=0.9,
                              label=f"limit $\\pm${lim * 1e3:.1f} mN m" if sgn > 0 else None)
        ax[1].legend(loc="upper right", fontsize=8)
        ax[1].set_ylabel(r"torque [mN m]")
    else:
        ax[1].plot(d["t"], d["c2"] * 1e3, color="tab:orange", lw=0.8)
        ax[1].set_ylabel(r"motor torque $C_2$ [mN m]")
    if n == 3:
        ax[2].plot(d["t"], d["psi"], color="tab:gray", lw=0.6)
        ax[2].set_ylabel(r"$\Psi$ ($\dot u=-\alpha\Psi$)")
        ax[2].set_ylim(-1.1, 1.1)
    ax[-1].set_xlabel("t [s]")
    for a in ax:
        a.grid(alpha=0.3)
    return _save(fig, out, "control.png")


def fig_perturbation(d, out, name, drive=None):
    fig, ax = plt.subplots(3, 1, figsize=(8, 7.5), sharex=True)
    ax[0].plot(d["t"], d["y"] * DEG, color="tab:gray", lw=0.6, label=r"measurement $y$ [deg]")
    ax[0].set_ylabel(r"$y$ [deg]")
    a2 = ax[0].twinx()
    a2.plot(d["t"], d["c1"] * 1e3, color="tab:brown", lw=1.4, label=r"$C_1$ [mN m]")
    a2.set_ylabel(r"perturbation $C_1$ [mN m]", color="tab:brown")
    h1, l1 = ax[0].get_legend_handles_labels()
    h2, l2 = a2.get_legend_handles_labels()
    ax[0].legend(h1 + h2, l1 + l2, loc="upper right")
    ax[0].set_title(_title(name, "perturbation and noisy measurement (cf. Figs. 6-7)"))
    _tracking(ax[1], d)
    _wheel(ax[2], d, drive)
    for a in ax:
        a.grid(alpha=0.3)
    return _save(fig, out, "perturbation.png")


def fig_estimates(d, out, name, drive=None):
    fig, ax = plt.subplots(3, 1, figsize=(8, 7.5), sharex=True)
    ax[0].plot(d["t"], (d["z0"] - d["theta1"]) * DEG, lw=0.7, label=r"$z_0-\theta_1$")
    ax[0].plot(d["t"], (d["y"] - d["theta1"]) * DEG, lw=0.4, alpha=0.5, label=r"$y-\theta_1$ (noise)")
    ax[0].set_ylabel("[deg]")
    ax[0].legend(loc="upper right")
    ax[0].set_title(_title(name, "estimation errors"))
    ax[1].plot(d["t"], d["theta1_dot"], lw=1.2, label=r"$\dot\theta_1$")
    ax[1].plot(d["t"], d["z1"], lw=0.7, label=r"$z_1$")
    ax[1].set_ylabel("[rad/s]")
    ax[1].legend(loc="upper right")
    if "zeta_hat" in d.dtype.names:
        ax[2].plot(d["t"], d["zeta"], lw=1.4, label=r"$\zeta=C_1/I$")
        ax[2].plot(d["t"], d["zeta_hat"], lw=0.7, label=r"$\hat\zeta$")
        ax[2].set_ylabel(r"[rad/s$^2$]")
        ax[2].legend(loc="upper right")
    ax[2].set_xlabel("t [s]")
    for a in ax:
        a.grid(alpha=0.3)
    return _save(fig, out, "estimates.png")


def _envelope(drive):
    """The motor's torque-speed envelope from the trace's drive record:
    (w, upper, lower, kt, i_max, vbus, r) or None without the motor's figures."""
    try:
        kt, r = float(drive["kt_nm_per_a"]), float(drive["resistance_ohm"])
        vbus, i_max = float(drive["vbus_v"]), float(drive["current_max_a"])
    except (KeyError, TypeError, ValueError):
        return None
    if not all(np.isfinite(x) and x > 0 for x in (kt, r, vbus, i_max)):
        return None
    w0 = vbus / kt
    w = np.linspace(-1.1 * w0, 1.1 * w0, 801)
    up = np.minimum(kt * i_max, kt * (vbus - kt * w) / r)
    lo = np.maximum(-kt * i_max, -kt * (vbus + kt * w) / r)
    return w, up, lo, kt, i_max, vbus, r


def fig_torque_speed(d, out, name, drive=None):
    """The motor's torque against the wheel speed. Row k's t_motor is Kt i at
    t + Te, so it is paired with the wheel speed of row k + 1 (the same
    instant); a trace without t_motor (older, or the ideal drive's torque
    command) draws c2 against the wheel speed of its row."""
    drive = drive or {}
    fig, ax = plt.subplots(figsize=(7.5, 5.5))
    if _has(d, "t_motor"):
        w, tq = d["theta2_dot"][1:], d["t_motor"][:-1]
        at_lim = (np.nan_to_num(d["drive_bits"][:-1]).astype(int) & LIMIT_BITS) != 0 \
            if _has(d, "drive_bits") else np.zeros(len(w), bool)
        what = r"motor torque $K_t i$"
    else:
        w, tq, at_lim = d["theta2_dot"], d["c2"], np.zeros(len(d), bool)
        what = r"torque $C_2$"
    ok = np.isfinite(w) & np.isfinite(tq)
    actuator = str(drive.get("actuator", "unknown"))
    env = _envelope(drive) if actuator != "ideal" else None
    if env is not None:
        ew, up, lo, kt, i_max, vbus, r = env
        ax.fill_between(ew, lo * 1e3, up * 1e3, where=up >= lo, color="tab:green", alpha=0.12,
                        lw=0, label="the drive can give")
        for sgn in (1, -1):
            ax.axhline(sgn * kt * i_max * 1e3, color="black", ls="--", lw=1.0,
                       label=f"current limit $K_t i_{{max}}$ = {kt * i_max * 1e3:.1f} mN m"
                       if sgn > 0 else None)
        ax.plot(ew, kt * (vbus - kt * ew) / r * 1e3, color="tab:purple", lw=1.0,
                label=r"supply $K_t(v_{bus} - K_t\omega)/R$")
        ax.plot(ew, -kt * (vbus + kt * ew) / r * 1e3, color="tab:purple", lw=1.0, ls="-.",
                label=r"supply $-K_t(v_{bus} + K_t\omega)/R$")
        span = 1.6 * kt * i_max * 1e3
        ax.set_ylim(-span, span)
        ax.set_xlim(ew[0], ew[-1])
        note = (f"{actuator} drive: Kt {kt:g} N m/A, R {r:g} Ohm, vbus {vbus:g} V, "
                f"i_max {i_max:.4g} A")
        if actuator == "voltage":
            note += "\n(duty mode: i_max is the rating, flagged, not a clamp)"
    elif actuator == "ideal":
        note = "ideal drive: no envelope"
    else:
        # a record without the motor's figures (a bus log): the limits alone
        tl = _finite(drive.get("torque_limit_nm"))
        wl = _finite(drive.get("wheel_speed_limit_rad_s"))
        for sgn in (1, -1):
            if tl is not None:
                ax.axhline(sgn * tl * 1e3, color="black", ls="--", lw=1.0,
                           label=f"torque limit {tl * 1e3:.1f} mN m" if sgn > 0 else None)
            if wl is not None:
                ax.axvline(sgn * wl, color="tab:purple", ls="--", lw=1.0,
                           label=f"no-load speed {wl:.0f} rad/s" if sgn > 0 else None)
        if tl is not None:
            ax.set_ylim(-1.4 * tl * 1e3, 1.4 * tl * 1e3)
        if wl is not None:
            ax.set_xlim(-1.1 * wl, 1.1 * wl)
        note = (f"{actuator} drive: limits only (Kt, R, vbus not recorded: no supply lines)"
                if tl is not None or wl is not None else "no drive record: no envelope")
    ax.scatter(w[ok & ~at_lim], tq[ok & ~at_lim] * 1e3, s=4, color="tab:blue", alpha=0.5,
               label="operating points")
    if np.any(ok & at_lim):
        ax.scatter(w[ok & at_lim], tq[ok & at_lim] * 1e3, s=6, color="tab:red",
                   label="at current/voltage limit")
    ax.text(0.02, 0.02, note, transform=ax.transAxes, fontsize=8, va="bottom",
            bbox=dict(facecolor="white", alpha=0.8, lw=0))
    ax.axhline(0.0, color="tab:gray", lw=0.5)
    ax.axvline(0.0, color="tab:gray", lw=0.5)
    ax.set_xlabel(r"wheel speed $\dot\theta_2$ [rad/s]")
    ax.set_ylabel(f"{what} [mN m]")
    ax.set_title(_title(name, "motor torque against wheel speed"))
    ax.legend(loc="upper left", fontsize=8)
    ax.grid(alpha=0.3)
    return _save(fig, out, "torque_speed.png")


FIGURES = (fig_states, fig_phase, fig_control, fig_perturbation, fig_estimates,
           fig_torque_speed)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(
        prog="iwip-figures",
        epilog="exit status (docs/exit-status.md): 0 drawn, 2 usage error or a trace that "
               "cannot be read (one line).",
        description="Draw the paper's figures (states, phase portrait, control, perturbation "
                    "with the noisy measurement, wheel speed, estimates) and the motor's "
                    "torque-speed plane from a MIL/SIL trace CSV.")
    p.add_argument("trace", help="trace CSV written by 'make mil' or 'make sil'")
    p.add_argument("--out", required=True, help="directory for the PNGs (created)")
    p.add_argument("--scenario", help="scenario file; its name titles the figures (default: "
                                      "the scenario the trace records, else the trace's name)")
    a = p.parse_args(argv)
    try:
        d = load(a.trace)
    except TraceError as e:
        print(f"iwip-figures: {e}", file=sys.stderr)
        return 2
    rec = record(a.trace)
    recorded = rec.get("scenario")
    name = os.path.splitext(os.path.basename(a.scenario or recorded or a.trace))[0]
    os.makedirs(a.out, exist_ok=True)
    for f in FIGURES:
        print(f(d, a.out, name, rec.get("drive")))
    return 0


if __name__ == "__main__":
    sys.exit(main())
