"""Draw the paper's figures (Zayane-Aissa et al. 2015, Figs. 3-7) from a trace CSV.

Writes seven PNGs into --out:
  states.png        the pendulum's angle theta1 and rate theta1' against the reference (Fig. 3)
  phase.png         phase portrait theta1' vs theta1 with the reference's (Fig. 4)
  control.png       u, the torque C2, and Psi: a zoom on a short window and its histogram (Fig. 5)
  perturbation.png  the perturbation C1, the noisy measurement y against theta1, the
                    tracking error (Figs. 6/7)
  estimates.png     the differentiator's estimates z0, z1, zeta_hat against the truth
  wheel.png         the wheel speed against the motor's speed limit, and the motor current
  torque_speed.png  the motor's torque against the wheel speed: the run's operating
                    points inside the drive's envelope (current limit, supply lines)

Units, one per family and written on every axis: the pendulum's angle in deg, its
rates in deg/s, its accelerations (u, zeta) in deg/s^2; the wheel's speed in rad/s
(the motor's unit: its limit vbus/Kt is in rad/s), torques in mN m, currents in A.
Legends sit outside the axes, right of them, never on the data.

Where the trace records a motor drive ("# drive:" line, trace.record), wheel.png
draws its no-load speed limit vbus/Kt and 80 % of it, and shades the periods the
drive spent at its current or voltage limit (drive_bits bit2, bit3); the tracking
panels draw the reference plus the momentum loop's lean when the firmware leaned.
An older trace without those columns or that line gets the figures without them.
"""
from __future__ import annotations

import argparse
import os
import sys
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from .trace import TraceError, load, record  # noqa: E402

DEG = 180.0 / np.pi
REF_STYLE: dict[str, Any] = dict(color="tab:red", lw=1.2, label="reference")
ACT_STYLE: dict[str, Any] = dict(color="tab:blue", lw=1.0, label="achieved")
LEAN_STYLE: dict[str, Any] = dict(color="black", lw=0.9, ls="--", zorder=3,
                                  label="reference + lean")
LIMIT_BITS = 0x0C  # MotorStatusBits: bit2 current limit, bit3 voltage limit
WHEEL_MARGIN = 0.8  # the fraction of the speed limit the feasibility check uses
PSI_ZOOM_S = 0.5  # the Psi panel's window [s]: 100 periods, each one visible
# the PNGs in the order they are drawn, with what each shows (the --help text)
PNGS = (
    ("states.png", "pendulum angle and rate against the reference"),
    ("phase.png", "phase portrait"),
    ("control.png", "u, the torque, Psi (zoom and histogram)"),
    ("perturbation.png", "perturbation C1, noisy measurement, tracking error"),
    ("estimates.png", "differentiator estimates against the truth"),
    ("wheel.png", "wheel speed against the motor's speed limit, motor current"),
    ("torque_speed.png", "motor torque against wheel speed in the drive's envelope"),
)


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


def _figure(rows: int, height: float, width: float = 10.0):
    fig, ax = plt.subplots(rows, 1, figsize=(width, height), sharex=True, layout="constrained",
                           squeeze=False)
    return fig, list(ax[:, 0])


def _legend(ax, **kw):
    """The axes' legend outside them, to their right: never on the data."""
    if ax.get_legend_handles_labels()[0]:
        ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0,
                  fontsize=8, **kw)


def _save(fig, out: str, name: str) -> str:
    path = os.path.join(out, name)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _tracking(ax, d):
    ax.plot(d["t"], d["theta1_ref"] * DEG, **REF_STYLE)
    if _has(d, "lean") and np.nanmax(np.abs(d["lean"])) > 0.0:
        ax.plot(d["t"], (d["theta1_ref"] + d["lean"]) * DEG, **LEAN_STYLE)
    ax.plot(d["t"], d["theta1"] * DEG, **ACT_STYLE)
    ax.set_ylabel(r"angle $\theta_1$ [deg]")
    _legend(ax)


def _te(d) -> float:
    if len(d) > 1:
        return float(d["t"][1] - d["t"][0])
    from . import common  # the DBC's control period, read only when a trace has one row
    return float(common.TE)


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


def _shade_limited(ax, d, label=True):
    for i, (t0, t1) in enumerate(_limited_spans(d)):
        ax.axvspan(t0, t1, color="tab:red", alpha=0.2, lw=0,
                   label="drive at current/voltage limit" if i == 0 and label else None)


def fig_states(d, out, name, drive=None):
    fig, ax = _figure(2, 6.0)
    _tracking(ax[0], d)
    ax[0].set_title(_title(name, "pendulum angle and rate against the reference (cf. Fig. 3)"))
    if "theta1_ref_dot" in d.dtype.names:
        ax[1].plot(d["t"], d["theta1_ref_dot"] * DEG, **REF_STYLE)
    ax[1].plot(d["t"], d["theta1_dot"] * DEG, **ACT_STYLE)
    ax[1].set_ylabel(r"rate $\dot\theta_1$ [deg/s]")
    ax[1].set_xlabel("t [s]")
    _legend(ax[1])
    for a in ax:
        a.grid(alpha=0.3)
    return _save(fig, out, "states.png")


def fig_phase(d, out, name, drive=None):
    fig, ax = plt.subplots(figsize=(8.0, 5.5), layout="constrained")
    if "theta1_ref_dot" in d.dtype.names:
        ax.plot(d["theta1_ref"] * DEG, d["theta1_ref_dot"] * DEG, **REF_STYLE)
    ax.plot(d["theta1"] * DEG, d["theta1_dot"] * DEG, **ACT_STYLE)
    ax.plot(d["theta1"][0] * DEG, d["theta1_dot"][0] * DEG, "ko", ms=5, label="start")
    ax.set_xlabel(r"angle $\theta_1$ [deg]")
    ax.set_ylabel(r"rate $\dot\theta_1$ [deg/s]")
    ax.set_title(_title(name, r"phase portrait, $\dot\theta_1$ against $\theta_1$ (cf. Fig. 4)"))
    _legend(ax)
    ax.grid(alpha=0.3)
    return _save(fig, out, "phase.png")


def _zoom_window(d) -> tuple[float, float]:
    """PSI_ZOOM_S of the run around its middle (the whole run if it is shorter)."""
    t = d["t"][np.isfinite(d["t"])]
    t0, t1 = float(t[0]), float(t[-1])
    if t1 - t0 <= PSI_ZOOM_S:
        return t0, t1
    mid = 0.5 * (t0 + t1)
    return mid - 0.5 * PSI_ZOOM_S, mid + 0.5 * PSI_ZOOM_S


def fig_control(d, out, name, drive=None):
    """u and the torque over the run; Psi, a sign-like signal that over a whole
    run fills its panel solid, over a short window (shaded on the panels above)
    period by period, and its distribution over the whole run."""
    psi = _has(d, "psi")
    rows = [["u", "u"], ["tq", "tq"]] + ([["psi", "hist"]] if psi else [])
    fig, ax = plt.subplot_mosaic(rows, figsize=(10.0, 2.5 * len(rows) + 0.6),
                                 layout="constrained", width_ratios=[3, 1])
    ax["tq"].sharex(ax["u"])
    ax["u"].tick_params(labelbottom=False)
    ax["u"].plot(d["t"], d["u"] * DEG, color="tab:purple", lw=0.8, label=r"$u=-C_2/I$")
    ax["u"].set_ylabel(r"control $u$ [deg/s$^2$]")
    ax["u"].set_title(_title(name, r"control $u$, torque $C_2$, $\Psi$ (cf. Fig. 5)"))
    if _has(d, "t_motor"):
        # a trace with the drive's columns: c2 is the mean net torque on the wheel
        ax["tq"].plot(d["t"], d["c2"] * 1e3, color="tab:orange", lw=0.8,
                      label=r"net torque $C_2$ (period mean)")
        ax["tq"].plot(d["t"] + _te(d), d["t_motor"] * 1e3, color="tab:brown", lw=0.6, ls="--",
                      label=r"motor torque $K_t i$")
        lim = _finite((drive or {}).get("torque_limit_nm"))
        if lim is not None:
            for sgn in (1, -1):
                ax["tq"].axhline(sgn * lim * 1e3, color="black", ls="--", lw=0.9,
                                 label=f"limit $\\pm${lim * 1e3:.1f} mN m" if sgn > 0 else None)
        ax["tq"].set_ylabel(r"torque [mN m]")
    else:
        ax["tq"].plot(d["t"], d["c2"] * 1e3, color="tab:orange", lw=0.8,
                      label=r"motor torque $C_2$")
        ax["tq"].set_ylabel(r"torque $C_2$ [mN m]")
    ax["tq"].set_xlabel("t [s]")
    if psi:
        z0, z1 = _zoom_window(d)
        for k in ("u", "tq"):
            ax[k].axvspan(z0, z1, color="tab:gray", alpha=0.25, lw=0,
                          label=r"window of the $\Psi$ zoom" if k == "u" else None)
        sel = (d["t"] >= z0) & (d["t"] <= z1)
        zp = ax["psi"]
        zp.plot(d["t"][sel], d["psi"][sel], color="tab:gray", lw=0.8, marker=".", ms=3,
                drawstyle="steps-post")
        zp.set_xlim(z0, z1)
        zp.set_ylim(-1.1, 1.1)
        zp.set_xlabel("t [s]")
        zp.set_ylabel(r"$\Psi$ [1] ($\dot u=-\alpha\Psi$)")
        zp.set_title(rf"$\Psi$ period by period, t = {z0:.2f} to {z1:.2f} s (shaded above)",
                     fontsize=9)
        hp = ax["hist"]
        p = d["psi"][np.isfinite(d["psi"])]
        hp.hist(p, bins=np.linspace(-1.0, 1.0, 41), orientation="horizontal", color="tab:gray",
                weights=np.full(len(p), 100.0 / max(len(p), 1)))
        hp.sharey(zp)
        hp.tick_params(labelleft=False)
        hp.set_xlabel("share of periods [%]")
        sat = 100.0 * np.mean(np.abs(p) >= 0.999) if len(p) else 0.0
        hp.set_title(rf"$\Psi$ over the run: {sat:.0f} % at $\pm$1", fontsize=9)
        hp.grid(alpha=0.3)
        zp.grid(alpha=0.3)
    for k in ("u", "tq"):
        _legend(ax[k])
        ax[k].grid(alpha=0.3)
    return _save(fig, out, "control.png")


def fig_perturbation(d, out, name, drive=None):
    fig, ax = _figure(3, 7.5)
    ax[0].plot(d["t"], d["c1"] * 1e3, color="tab:brown", lw=1.4, label=r"$C_1$")
    ax[0].set_ylabel(r"perturbation $C_1$ [mN m]")
    ax[0].set_title(_title(name, "perturbation, noisy measurement, tracking error (cf. Figs. 6-7)"))
    ax[1].plot(d["t"], d["y"] * DEG, color="tab:gray", lw=0.6, label=r"measurement $y$")
    ax[1].plot(d["t"], d["theta1"] * DEG, color="tab:blue", lw=1.0, label=r"true $\theta_1$")
    ax[1].set_ylabel(r"angle [deg]")
    ax[2].plot(d["t"], (d["theta1"] - d["theta1_ref"]) * DEG, color="tab:red", lw=0.9,
               label=r"$\theta_1-\theta_{1,ref}$")
    ax[2].axhline(0.0, color="black", lw=0.5)
    ax[2].set_ylabel("tracking error [deg]")
    ax[2].set_xlabel("t [s]")
    for a in ax:
        _legend(a)
        a.grid(alpha=0.3)
    return _save(fig, out, "perturbation.png")


def fig_estimates(d, out, name, drive=None):
    fig, ax = _figure(3, 7.5)
    ax[0].plot(d["t"], (d["y"] - d["theta1"]) * DEG, lw=0.4, color="tab:orange", alpha=0.6,
               label=r"$y-\theta_1$ (noise)")
    ax[0].plot(d["t"], (d["z0"] - d["theta1"]) * DEG, lw=0.8, color="tab:blue",
               label=r"$z_0-\theta_1$")
    ax[0].set_ylabel("angle error [deg]")
    ax[0].set_title(_title(name, r"differentiator estimates against the truth: "
                                 r"$z_0$ (as its error), $z_1$, $\hat\zeta$"))
    ax[1].plot(d["t"], d["theta1_dot"] * DEG, lw=1.2, color="tab:blue", label=r"$\dot\theta_1$")
    ax[1].plot(d["t"], d["z1"] * DEG, lw=0.7, color="tab:orange", label=r"$z_1$")
    ax[1].set_ylabel("rate [deg/s]")
    if "zeta_hat" in d.dtype.names and "zeta" in d.dtype.names:
        ax[2].plot(d["t"], d["zeta"] * DEG, lw=1.4, color="tab:blue", label=r"$\zeta=C_1/I$")
        ax[2].plot(d["t"], d["zeta_hat"] * DEG, lw=0.7, color="tab:orange", label=r"$\hat\zeta$")
    ax[2].set_ylabel(r"acceleration [deg/s$^2$]")
    ax[2].set_xlabel("t [s]")
    for a in ax:
        _legend(a)
        a.grid(alpha=0.3)
    return _save(fig, out, "estimates.png")


def fig_wheel(d, out, name, drive=None):
    """The wheel speed with the motor's no-load limit vbus/Kt and the feasibility
    check's 80 % of it, the periods at a drive limit shaded; below it the motor
    current and its limit where the trace has a motor drive."""
    drive = drive or {}
    current = _has(d, "i_motor") and drive.get("actuator") != "ideal" \
        and bool(np.nanmax(np.abs(d["i_motor"])) > 0.0)
    fig, ax = _figure(2 if current else 1, 6.5 if current else 4.0)
    w = ax[0]
    peak = float(np.nanmax(np.abs(d["theta2_dot"])))
    lim = _finite(drive.get("wheel_speed_limit_rad_s"))
    of = f", {peak / lim:.0%} of the limit" if lim is not None else ""
    w.plot(d["t"], d["theta2_dot"], color="tab:green", lw=1.0,
           label=rf"$\dot\theta_2$ (peak |$\dot\theta_2$| {peak:.0f} rad/s{of})")
    if lim is not None:
        for sgn in (1, -1):
            w.axhline(sgn * lim, color="black", ls="--", lw=0.9,
                      label=f"no-load limit $\\pm${lim:.0f} rad/s ($v_{{bus}}/K_t$)"
                      if sgn > 0 else None)
            w.axhline(sgn * WHEEL_MARGIN * lim, color="tab:gray", ls="--", lw=0.9,
                      label=f"{WHEEL_MARGIN:.0%} of it" if sgn > 0 else None)
    _shade_limited(w, d)
    w.set_ylabel(r"wheel speed $\dot\theta_2$ [rad/s]")
    w.set_title(_title(name, "wheel speed against the motor's speed limit"
                       + (", motor current" if current else "")))
    if current:
        c = ax[1]
        c.plot(d["t"] + _te(d), d["i_motor"], color="tab:brown", lw=0.7, label=r"$i$")
        imax = _finite(drive.get("current_max_a"))
        if imax is not None:
            for sgn in (1, -1):
                c.axhline(sgn * imax, color="black", ls="--", lw=0.9,
                          label=f"$\\pm i_{{max}}$ = {imax:.2f} A" if sgn > 0 else None)
        _shade_limited(c, d, label=False)
        c.set_ylabel("motor current $i$ [A]")
    ax[-1].set_xlabel("t [s]")
    for a in ax:
        _legend(a)
        a.grid(alpha=0.3)
    return _save(fig, out, "wheel.png")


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
    fig, ax = plt.subplots(figsize=(10.0, 5.5), layout="constrained")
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
        note = (f"{actuator} drive: Kt {kt:g} N m/A,\nR {r:g} Ohm, vbus {vbus:g} V, "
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
        note = (f"{actuator} drive: limits only\n(Kt, R, vbus not recorded: no supply lines)"
                if tl is not None or wl is not None else "no drive record: no envelope")
    ax.scatter(w[ok & ~at_lim], tq[ok & ~at_lim] * 1e3, s=4, color="tab:blue", alpha=0.5,
               label="operating points")
    if np.any(ok & at_lim):
        ax.scatter(w[ok & at_lim], tq[ok & at_lim] * 1e3, s=6, color="tab:red",
                   label="at current/voltage limit")
    ax.axhline(0.0, color="tab:gray", lw=0.5)
    ax.axvline(0.0, color="tab:gray", lw=0.5)
    ax.set_xlabel(r"wheel speed $\dot\theta_2$ [rad/s]")
    ax.set_ylabel(f"{what} [mN m]")
    ax.set_title(_title(name, "motor torque against wheel speed"))
    _legend(ax, title=note, title_fontsize=8, alignment="left")
    ax.grid(alpha=0.3)
    return _save(fig, out, "torque_speed.png")


FIGURES = (fig_states, fig_phase, fig_control, fig_perturbation, fig_estimates, fig_wheel,
           fig_torque_speed)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(
        prog="iwip-figures",
        epilog="exit status (docs/exit-status.md): 0 drawn, 2 usage error or a trace that "
               "cannot be read (one line).",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        description="Draw the paper's figures and the motor's torque-speed plane from a "
                    "MIL/SIL trace CSV.\nWrites into --out:\n"
                    + "".join(f"  {png:<17} {what}\n" for png, what in PNGS)
                    + "Units: the pendulum in deg, deg/s, deg/s^2; the wheel in rad/s; "
                      "torques in mN m.")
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
