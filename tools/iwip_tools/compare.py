"""make compare: every control law on the same plant, scenarios and seeds.

Runs `sweeps/compare.toml` through iwip-sweep (so it runs in parallel, or on a
Dask cluster with --scheduler), then writes from its results:
- build/compare/compare.json: one row per law x scenario x model_scale with
  law, scenario, model_scale, seeds, falls, rms_pct_median, rms_pct_p95,
  rms_pct_max, max_err_pct (worst), tv_u_per_s (mean), max_abs_torque_nm,
  max_abs_wheel_speed_rad_s, saturated_s (worst);
- build/compare/compare.md: the same as a table;
- build/compare/compare.png: RMS (median and worst) against the model error,
  per law, falls marked.
RMS figures are over the runs that stayed up.
"""
from __future__ import annotations

import argparse
import json
import math
import os
import subprocess
import sys

from . import sweep as sw_mod

KEYS = ["law", "scenario", "model_scale", "seeds", "falls", "rms_pct_median", "rms_pct_p95",
        "rms_pct_max", "max_err_pct", "tv_u_per_s", "max_abs_torque_nm",
        "max_abs_wheel_speed_rad_s", "saturated_s"]


def rows_from(points: list[dict]) -> list[dict]:
    """The sweep's per-point summary (summary.json) as compare's rows: a point
    without a plant.mlg_scale key is the model right (x1)."""
    out = []
    for p in points:
        scale = p.get("plant.mlg_scale")
        out.append({**{k: p.get(k) for k in KEYS if k not in ("model_scale",)},
                    "model_scale": 1.0 if scale is None else float(scale)})
    out.sort(key=lambda r: (r["model_scale"] != 1.0, r["scenario"], r["model_scale"], r["law"]))
    return out


def _n(v, fmt):
    return "-" if v is None else format(v, fmt)


def markdown(rows: list[dict], source: str) -> str:
    lines = ["# make compare", "",
             f"`{source}`: every law on the realistic plant, the same seeds; RMS and max error "
             "in % of the amplitude over the runs that stayed up; TV(u) the mean total variation "
             "of u per second.", "",
             "| scenario | mlg/I x | law | seeds | falls | RMS % median | p95 | max | max err % "
             "| TV(u)/s | max torque N m | max wheel rad/s | sat s |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r['scenario']} | {r['model_scale']:g} | {r['law']} | {r['seeds']} | "
                     f"{r['falls']} | {_n(r['rms_pct_median'], '.3f')} | "
                     f"{_n(r['rms_pct_p95'], '.3f')} | {_n(r['rms_pct_max'], '.3f')} | "
                     f"{_n(r['max_err_pct'], '.2f')} | {r['tv_u_per_s']:.0f} | "
                     f"{_n(r['max_abs_torque_nm'], '.4f')} | "
                     f"{_n(r['max_abs_wheel_speed_rad_s'], '.0f')} | "
                     f"{_n(r['saturated_s'], '.3f')} |")
    return "\n".join(lines) + "\n"


def figure(rows: list[dict], path: str, scenario: str = "paper_constant") -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(8, 4.8))
    laws = sorted({r["law"] for r in rows})
    for i, law in enumerate(laws):
        pts = sorted((r for r in rows if r["law"] == law and r["scenario"] == scenario),
                     key=lambda r: r["model_scale"])
        xs = [r["model_scale"] for r in pts]
        col = f"C{i}"
        ax.plot(xs, [r["rms_pct_median"] if r["rms_pct_median"] is not None else math.nan
                     for r in pts], "o-", color=col, label=f"{law}: median")
        ax.plot(xs, [r["rms_pct_max"] if r["rms_pct_max"] is not None else math.nan
                     for r in pts], "s--", color=col, alpha=0.7, label=f"{law}: worst")
        for r in pts:
            if r["falls"]:
                ax.annotate(f"{r['falls']}/{r['seeds']} fall", (r["model_scale"], 0.0),
                            xytext=(0, 8 + 12 * i), textcoords="offset points", color=col,
                            ha="center", fontsize=8, arrowprops={"arrowstyle": "-", "color": col})
    ax.set_xscale("log", base=2)
    ax.set_xticks(sorted({r["model_scale"] for r in rows if r["scenario"] == scenario}))
    ax.get_xaxis().set_major_formatter(matplotlib.ticker.FormatStrFormatter("x%g"))
    ax.set_xlabel("the plant's mlg/I against the calibration's model")
    ax.set_ylabel("RMS tracking error [% of amplitude], runs that stayed up")
    ax.set_ylim(bottom=0.0)
    ax.set_title(f"{scenario} (noise 3.8 %, constant C1), realistic plant: every law",
                 fontsize=10)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="iwip-compare", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter,
                                epilog="exit status (docs/exit-status.md): 0 done, 1 2 3 130 the "
                                       "sweep's (iwip-sweep --help), 2 usage error, 3 its "
                                       "summary.json unreadable or the outputs not written.")
    p.add_argument("--sweep", default=os.path.join(sw_mod.ROOT, "sweeps", "compare.toml"))
    p.add_argument("--out", default=None, help="default: BUILD/compare")
    p.add_argument("--from-results", action="store_true",
                   help="only rewrite the outputs from an existing sweep's summary.json")
    p.add_argument("sweep_args", nargs="*", help="passed to iwip-sweep (after --), e.g. "
                   "-- --scheduler tcp://HOST:PORT")
    a = p.parse_args(argv)
    out = a.out or os.path.join(sw_mod.ROOT, os.environ.get("IWIP_BUILD", "build"), "compare")
    if not a.from_results:
        r = subprocess.run([sys.executable, "-m", "iwip_tools.sweep", a.sweep, "--out", out, "-q",
                            *a.sweep_args], cwd=sw_mod.ROOT, stdout=subprocess.DEVNULL)
        if r.returncode != 0:
            return r.returncode
    try:
        with open(os.path.join(out, "summary.json"), encoding="utf-8") as f:
            points = json.load(f)["points"]
    except (OSError, ValueError, KeyError) as e:
        print(f"iwip-compare: {out}/summary.json: {e}", file=sys.stderr)
        return 3
    rows = rows_from(points)
    try:
        with open(os.path.join(out, "compare.json"), "w", encoding="utf-8") as f:
            json.dump(rows, f, indent=1)
            f.write("\n")
        md = markdown(rows, os.path.relpath(a.sweep, sw_mod.ROOT))
        with open(os.path.join(out, "compare.md"), "w", encoding="utf-8") as f:
            f.write(md)
        figure(rows, os.path.join(out, "compare.png"))
    except OSError as e:
        print(f"iwip-compare: {out}: {e}", file=sys.stderr)
        return 3
    sys.stdout.write(md)
    return 0


if __name__ == "__main__":
    sys.exit(main())
