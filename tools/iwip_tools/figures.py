"""Draw the paper's figures (Zayane-Aissa et al. 2015, Figs. 3-7) from a trace CSV.

Writes five PNGs into --out:
  states.png        theta1 and theta1' against the reference, and the wheel speed (Fig. 3)
  phase.png         phase portrait theta1' vs theta1 with the reference's (Fig. 4)
  control.png       u (and the torque C2), Psi (Fig. 5)
  perturbation.png  C1 with the noisy measurement, tracking, wheel speed (Figs. 6/7)
  estimates.png     differentiator estimates against the truth, zeta_hat against zeta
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
    ax.plot(d["t"], d["theta1"] * DEG, **ACT_STYLE)
    ax.set_ylabel(r"$\theta_1$ [deg]")
    ax.legend(loc="upper right")


def _wheel(ax, d):
    ax.plot(d["t"], d["theta2_dot"], color="tab:green", lw=1.0)
    ax.set_ylabel(r"wheel $\dot\theta_2$ [rad/s]")
    ax.set_xlabel("t [s]")


def fig_states(d, out, name):
    fig, ax = plt.subplots(3, 1, figsize=(8, 7.5), sharex=True)
    _tracking(ax[0], d)
    ax[0].set_title(_title(name, "states against the reference (cf. Fig. 3)"))
    if "theta1_ref_dot" in d.dtype.names:
        ax[1].plot(d["t"], d["theta1_ref_dot"], **REF_STYLE)
    ax[1].plot(d["t"], d["theta1_dot"], **ACT_STYLE)
    ax[1].set_ylabel(r"$\dot\theta_1$ [rad/s]")
    _wheel(ax[2], d)
    for a in ax:
        a.grid(alpha=0.3)
    return _save(fig, out, "states.png")


def fig_phase(d, out, name):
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


def fig_control(d, out, name):
    n = 3 if "psi" in d.dtype.names else 2
    fig, ax = plt.subplots(n, 1, figsize=(8, 2.4 * n + 0.6), sharex=True)
    ax[0].plot(d["t"], d["u"], color="tab:purple", lw=0.8)
    ax[0].set_ylabel(r"$u=-C_2/I$ [rad/s$^2$]")
    ax[0].set_title(_title(name, "control (cf. Fig. 5)"))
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


def fig_perturbation(d, out, name):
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
    _wheel(ax[2], d)
    for a in ax:
        a.grid(alpha=0.3)
    return _save(fig, out, "perturbation.png")


def fig_estimates(d, out, name):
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


FIGURES = (fig_states, fig_phase, fig_control, fig_perturbation, fig_estimates)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(
        prog="iwip-figures",
        description="Draw the paper's figures (states, phase portrait, control, perturbation "
                    "with the noisy measurement, wheel speed, estimates) from a MIL/SIL trace CSV.")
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
    recorded = record(a.trace).get("scenario")
    name = os.path.splitext(os.path.basename(a.scenario or recorded or a.trace))[0]
    os.makedirs(a.out, exist_ok=True)
    for f in FIGURES:
        print(f(d, a.out, name))
    return 0


if __name__ == "__main__":
    sys.exit(main())
