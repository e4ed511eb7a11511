"""Run MIL scenarios over many noise seeds and print the closed-loop table.

This is the table the README quotes: falls, mean and worst RMS tracking error
after 3 s as % of the amplitude (over the runs that did not fall), worst max
error, max wheel speed and control total variation, per scenario; then the
model-error block: paper_constant with the plant's mlg/I at x0.5 .. x2 of the
calibration's (`--set plant.mlg_scale=X`: the firmware's model stays the
calibration's), so that every figure says which plant it is on.
"""
from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor

PAPER = ["paper_nominal", "paper_noise", "paper_constant", "paper_sine"]
MODEL_ERROR_SCENARIO = "paper_constant"
MODEL_ERROR_SCALES = (0.5, 0.8, 1.0, 1.25, 1.5, 2.0)


def run(mil: str, scenario: str, seed: int, extra: list[str]) -> dict:
    r = subprocess.run([mil, scenario, "--quiet", "--json", "-", "--seed", str(seed), *extra],
                       capture_output=True, text=True)
    if r.returncode != 0:
        raise SystemExit(f"iwip-seeds: {scenario}: {r.stderr.strip()}")
    return json.loads(r.stdout)


def row(label: str, res: list[dict], ens: bool) -> str:
    up = [r for r in res if not r["fell"]]
    rms = [r["rms_err_pct"] for r in up]

    def f(vals, fmt, agg):
        width = int(fmt.split(".")[0])
        return format(agg(vals), fmt) if vals else "-".rjust(width)

    return (f"{label:22} {len(res):4d} {sum(r['fell'] for r in res):5d} "
            f"{f(rms, '9.3f', lambda v: sum(v) / len(v))} {f(rms, '8.3f', max)} "
            f"{f([r['max_err_pct'] for r in up], '8.2f', max)} "
            f"{max(r['max_wheel_speed_rad_s'] for r in res):9.0f} "
            f"{sum(r['u_tv_per_s'] for r in res) / len(res):8.0f}"
            + (f" {f(rms, '8.3f', min)} {f(rms, '7.3f', statistics.stdev) if len(rms) > 1 else '-':>7}"
               if ens else ""))


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="iwip-seeds", description=__doc__.splitlines()[0])
    p.add_argument("scenarios", nargs="*", default=PAPER + ["paper_tolerance"])
    p.add_argument("--seeds", type=int, default=20, help="seeds 1..N (default 20)")
    p.add_argument("--duration", help="override duration_s (e.g. 60)")
    p.add_argument("--theta0-ensemble", type=int, metavar="N",
                   help="instead of seeds, N runs with theta1(0) = THETA0 + k * 1e-6 deg "
                        "(k = 0..N-1, seed 1): the spread of one scenario's RMS under a "
                        "perturbation far below any measurement (also prints its sd)")
    p.add_argument("--theta0-deg", type=float, default=2.0, help="THETA0 (default 2, the paper's)")
    p.add_argument("--set", action="append", default=[], metavar="SEC.KEY=VAL",
                   help="override for every run, e.g. calib.arithmetic=fixed")
    p.add_argument("--calib", help="the firmware's calibration for every run (default: each "
                                   "scenario's)")
    p.add_argument("--no-model-error", action="store_true",
                   help="skip the model-error block (plant mlg/I x0.5 .. x2 of the calibration)")
    p.add_argument("--mil", default=os.path.join(os.environ.get("IWIP_BUILD", "build"), "mil"))
    a = p.parse_args(argv)
    if a.seeds < 1:
        p.error("--seeds must be >= 1")
    extra = ["--duration", a.duration] if a.duration else []
    if a.calib:
        extra += ["--calib", a.calib]
    for s in a.set:
        extra += ["--set", s]
    if a.theta0_ensemble is not None and a.theta0_ensemble < 2:
        p.error("--theta0-ensemble must be >= 2")
    ens = a.theta0_ensemble
    head = (f"{'scenario':22} {'runs':>4} {'falls':>5} {'RMS% mean':>9} {'RMS% max':>8} "
            f"{'max% max':>8} {'wheel max':>9} {'TV(u)/s':>8}"
            + (f" {'RMS% min':>8} {'RMS% sd':>7}" if ens else ""))
    print(head)
    jobs = ([(1, ["--set", f"plant.theta1_0_deg={a.theta0_deg + k * 1e-6:.7f}"]) for k in range(ens)]
            if ens else [(s, []) for s in range(1, a.seeds + 1)])
    with ThreadPoolExecutor(max_workers=os.cpu_count() or 2) as ex:
        for scn in a.scenarios:
            res = list(ex.map(lambda j: run(a.mil, scn, j[0], extra + j[1]), jobs))
            print(row(scn, res, ens))
        if ens or a.no_model_error:
            return 0
        print()
        print(f"model error: {MODEL_ERROR_SCENARIO} (noise 3.8 %, constant C1), the plant's mlg/I "
              f"at x of the calibration's; RMS over the runs that stayed up")
        print(head)
        for x in MODEL_ERROR_SCALES:
            more = ["--set", f"plant.mlg_scale={x:g}"]
            res = list(ex.map(lambda j: run(a.mil, MODEL_ERROR_SCENARIO, j[0], extra + more), jobs))
            print(row(f"  mlg/I x{x:g}", res, False))
    return 0


if __name__ == "__main__":
    sys.exit(main())
