"""Design figures: why the differentiator is run as an observer, and the
discretisation choice, drawn from MIL runs made on the spot.

  observer_vs_plain.png   ideal_noise with the pure Levant differentiator
                          (best tuning found: L = 300, alpha = 200, 5 sub-steps)
                          against the default observer form
  literal.png             paper_literal: the paper's own values, falling
  discretisation.png      worst RMS over 10 seeds of ideal_noise for plain
                          Euler / Taylor term / sub-steps
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from .trace import load  # noqa: E402

DEG = 180.0 / np.pi


def mil(build, scenario, *sets, seed=None, trace=None):
    cmd = [os.path.join(build, "mil"), scenario, "--quiet", "--json", "-"]
    for s in sets:
        cmd += ["--set", s]
    if seed is not None:
        cmd += ["--seed", str(seed)]
    if trace:
        cmd += ["--trace", trace]
    r = subprocess.run(cmd, capture_output=True, text=True, check=True)
    return json.loads(r.stdout)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="iwip-design", description=__doc__.splitlines()[0],
                                epilog="exit status (docs/exit-status.md): 0 drawn, 1 a MIL run "
                                       "failed (a traceback), 2 usage error.")
    p.add_argument("--out", required=True)
    p.add_argument("--build", default=os.environ.get("IWIP_BUILD", "build"))
    a = p.parse_args(argv)
    os.makedirs(a.out, exist_ok=True)
    tmp = tempfile.mkdtemp()
    plain = ("calib.diff_mode=plain", "calib.L=300", "calib.alpha=200",
             "calib.diff_substeps=5", "calib.taylor=false")

    # 1. observer vs plain on ideal_noise
    t_obs, t_pl = os.path.join(tmp, "obs.csv"), os.path.join(tmp, "plain.csv")
    s_obs = mil(a.build, "ideal_noise", trace=t_obs)
    s_pl = mil(a.build, "ideal_noise", *plain, trace=t_pl)
    d_obs, d_pl = load(t_obs), load(t_pl)
    fig, ax = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
    ax[0].plot(d_obs["t"], d_obs["theta1_ref"] * DEG, color="tab:red", lw=1.2, label="reference")
    ax[0].plot(d_obs["t"], d_obs["theta1"] * DEG, color="tab:blue", lw=1.0,
               label=f"observer form (default): RMS {s_obs['rms_err_pct']:.1f} %")
    ax[0].plot(d_pl["t"], d_pl["theta1"] * DEG, color="tab:orange", lw=1.0,
               label="plain differentiator: " + (f"falls at {s_pl['fall_time_s']:.2f} s"
                                                  if s_pl["fell"] else
                                                  f"RMS {s_pl['rms_err_pct']:.1f} %"))
    ax[0].set_ylim(-35, 35)
    ax[0].set_ylabel(r"$\theta_1$ [deg]")
    ax[0].legend(loc="lower left", fontsize=8)
    ax[0].set_title("ideal_noise (3.8 % noise): the differentiator as an observer")
    ax[1].plot(d_obs["t"], d_obs["z2"], lw=0.6, label=r"observer $\hat{\ddot\theta}_1$ (L = 15)")
    ax[1].plot(d_pl["t"], d_pl["z2"], lw=0.6, alpha=0.7, label=r"plain $z_2$ (L = 300)")
    ax[1].set_ylim(-60, 60)
    ax[1].set_ylabel(r"[rad/s$^2$]")
    ax[1].set_xlabel("t [s]")
    ax[1].legend(loc="lower left", fontsize=8)
    for x in ax:
        x.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(os.path.join(a.out, "observer_vs_plain.png"), dpi=110)
    plt.close(fig)
    print(os.path.join(a.out, "observer_vs_plain.png"))

    # 2. the paper's own values
    t_lit = os.path.join(tmp, "lit.csv")
    s_lit = mil(a.build, "paper_literal", trace=t_lit)
    d = load(t_lit)
    fig, ax = plt.subplots(figsize=(8, 3.5))
    ax.plot(d["t"], d["theta1_ref"] * DEG, color="tab:red", label="reference")
    ax.plot(d["t"], np.clip(d["theta1"] * DEG, -90, 90), color="tab:blue",
            label=f"theta1 (alpha = 2, L = 100): falls at {s_lit['fall_time_s']:.2f} s")
    ax.set_xlim(0, 1.5)
    ax.set_ylabel(r"$\theta_1$ [deg] (clipped at 90)")
    ax.set_xlabel("t [s]")
    ax.set_title("paper_literal: the paper's stated values on parameter set A")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(os.path.join(a.out, "literal.png"), dpi=110)
    plt.close(fig)
    print(os.path.join(a.out, "literal.png"))

    # 3. discretisation variants, worst RMS over 10 seeds of ideal_noise
    variants = [("Euler", ("calib.taylor=false", "calib.diff_substeps=1")),
                ("Euler + Taylor", ("calib.taylor=true", "calib.diff_substeps=1")),
                ("Euler, 4 sub-steps", ("calib.taylor=false", "calib.diff_substeps=4")),
                ("Taylor, 4 sub-steps\n(default)", ("calib.taylor=true",
                                                    "calib.diff_substeps=4"))]
    worst, mean = [], []
    for _, sets in variants:
        r = [mil(a.build, "ideal_noise", *sets, seed=k)["rms_err_pct"] for k in range(1, 11)]
        worst.append(max(r))
        mean.append(float(np.mean(r)))
    fig, ax = plt.subplots(figsize=(8, 3.8))
    x = np.arange(len(variants))
    ax.bar(x - 0.2, mean, 0.4, label="mean of 10 seeds")
    ax.bar(x + 0.2, worst, 0.4, label="worst of 10 seeds")
    ax.axhline(5.0, color="tab:red", lw=1, ls="--", label="target 5 %")
    ax.set_xticks(x, [v[0] for v in variants], fontsize=8)
    ax.set_ylabel("RMS error after 3 s [% of amplitude]")
    ax.set_title("ideal_noise: differentiator discretisation (alpha = 900, L = 15)")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3, axis="y")
    fig.tight_layout()
    fig.savefig(os.path.join(a.out, "discretisation.png"), dpi=110)
    plt.close(fig)
    print(os.path.join(a.out, "discretisation.png"))
    for (name, _), m, w in zip(variants, mean, worst):
        print(f"  {name.splitlines()[0]:22s} mean {m:.2f} %  worst {w:.2f} %")
    return 0


if __name__ == "__main__":
    sys.exit(main())
