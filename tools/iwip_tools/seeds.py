"""Run MIL scenarios over many noise seeds and print the closed-loop table.

This is the table the README quotes: falls, mean and worst RMS tracking error
after 3 s as % of the amplitude (over the runs that did not fall), worst max
error, max wheel speed and control total variation, and the actuator's
figures: the worst peak |motor torque| as % of the drive's torque limit, the
worst peak |wheel speed| as % of its no-load speed limit (vbus/Kt), the worst
time at the drive's current or voltage limit as % of the run, and the worst
|wheel speed| at the end of the run (rad/s; a wheel that keeps speeding up
runs into the limit in a longer run). The limit columns are "-" for the ideal
drive, which has none.

The scenarios are grouped by plant, each group headed by its plant (the
parameter set and the drive, with the limits of its first run): by default
the realistic plant (set B, current-mode drive: paper_nominal, paper_noise,
paper_constant, paper_sine, paper_constant_60s (60 s: the momentum loop at
work), paper_tolerance), then the paper's ideal one (set A, a torque source:
the ideal_* scenarios). Then the model-error block:
paper_constant with the plant's mlg/I at x0.5 .. x2 of the calibration's
(`--set plant.mlg_scale=X`: the firmware's model stays the calibration's), so
that every figure says which plant it is on. Any scenario can be named
instead.

With --theta0-ensemble the table is one header and one row per scenario
(the ensemble's RMS min and sd as its last two columns), then one line per
plant naming it.
"""
from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor

REALISTIC = ["paper_nominal", "paper_noise", "paper_constant", "paper_sine", "paper_constant_60s",
             "paper_tolerance"]
IDEAL = ["ideal_nominal", "ideal_noise", "ideal_constant", "ideal_sine", "ideal_tolerance"]
PAPER = REALISTIC  # the default first block (name kept for importers)
MODEL_ERROR_SCENARIO = "paper_constant"
MODEL_ERROR_SCALES = (0.5, 0.8, 1.0, 1.25, 1.5, 2.0)


def run(mil: str, scenario: str, seed: int, extra: list[str]) -> dict:
    r = subprocess.run([mil, scenario, "--quiet", "--json", "-", "--seed", str(seed), *extra],
                       capture_output=True, text=True)
    if r.returncode != 0:
        raise SystemExit(f"iwip-seeds: {scenario}: {r.stderr.strip()}")
    return json.loads(r.stdout)


def _pct_of(r: dict, value_key: str, limit_key: str) -> float | None:
    """100 |value| / limit, None where the drive has no limit (ideal) or the
    figure is missing."""
    lim, v = r.get(limit_key), r.get(value_key)
    if lim is None or v is None or not lim > 0:
        return None
    return 100.0 * abs(v) / lim


def _sat_pct(r: dict) -> float | None:
    sat, dur = r.get("saturated_s"), r.get("duration_s")
    return 100.0 * sat / dur if sat is not None and dur else None


def drive_figures(res: list[dict]) -> dict:
    """The worst of the runs: torque % of limit, wheel % of limit, % of the run
    at a limit, |final wheel speed| (None where no run has the figure)."""
    def worst(vals):
        vals = [v for v in vals if v is not None]
        return max(vals) if vals else None
    return {
        "torque_pct": worst(_pct_of(r, "max_abs_torque_nm", "torque_limit_nm") for r in res),
        "wheel_pct": worst(_pct_of(r, "max_abs_wheel_speed_rad_s", "wheel_speed_limit_rad_s")
                           for r in res),
        "sat_pct": worst(_sat_pct(r) if r.get("torque_limit_nm") is not None else None
                         for r in res),
        "final_wheel": worst(abs(r["final_wheel_speed_rad_s"]) if
                             r.get("final_wheel_speed_rad_s") is not None else None for r in res),
    }


def header(ens: bool) -> str:
    return (f"{'scenario':22} {'runs':>4} {'falls':>5} {'RMS% mean':>9} {'RMS% max':>8} "
            f"{'max% max':>8} {'wheel max':>9} {'TV(u)/s':>8} "
            f"{'T%lim':>6} {'w%lim':>6} {'sat%':>6} {'|w|end':>7}"
            + (f" {'RMS% min':>8} {'RMS% sd':>7}" if ens else ""))


def row(label: str, res: list[dict], ens: bool) -> str:
    up = [r for r in res if not r["fell"]]
    rms = [r["rms_err_pct"] for r in up]

    def f(vals, fmt, agg):
        width = int(fmt.split(".")[0])
        return format(agg(vals), fmt) if vals else "-".rjust(width)

    def opt(v, fmt):
        width = int(fmt.split(".")[0])
        return "-".rjust(width) if v is None else format(v, fmt)

    dr = drive_figures(res)
    return (f"{label:22} {len(res):4d} {sum(r['fell'] for r in res):5d} "
            f"{f(rms, '9.3f', lambda v: sum(v) / len(v))} {f(rms, '8.3f', max)} "
            f"{f([r['max_err_pct'] for r in up], '8.2f', max)} "
            f"{max(r['max_abs_wheel_speed_rad_s'] for r in res):9.0f} "
            f"{sum(r['u_tv_per_s'] for r in res) / len(res):8.0f} "
            f"{opt(dr['torque_pct'], '6.1f')} {opt(dr['wheel_pct'], '6.1f')} "
            f"{opt(dr['sat_pct'], '6.2f')} {opt(dr['final_wheel'], '7.1f')}"
            + (f" {f(rms, '8.3f', min)} {f(rms, '7.3f', statistics.stdev) if len(rms) > 1 else '-':>7}"
               if ens else ""))


def plant_key(r: dict):
    """Rows are grouped by the drive (the parameter set may be drawn per seed)."""
    return r.get("actuator")


def plant_title(r: dict) -> str:
    """'realistic plant: set B, current drive, limits 0.1255 N m and 667 rad/s ...'."""
    params, act = (r.get("plant") or {}).get("params"), plant_key(r)
    if act == "ideal" or r.get("torque_limit_nm") is None:
        return (f"ideal plant (set {params} in its first row): the paper's torque source, no "
                f"friction, no limits (the limit columns are '-')")
    return (f"realistic plant (set {params} in its first row): {act}-mode drive, limits "
            f"{r['torque_limit_nm']:.4g} N m and {r['wheel_speed_limit_rad_s']:.0f} rad/s "
            f"(T%lim, w%lim: of each run's own limits)")


def _print_table(pending, scaled, head, ens) -> int:
    """Print the blocks in order, waiting for each row's runs."""
    plants: list[tuple] = []  # (key, title) in order of appearance
    if ens:
        print(head)
    for scn, futs in pending:
        res = [f.result() for f in futs]
        key = plant_key(res[0])
        if key not in [k for k, _ in plants] or (not ens and key != plants[-1][0]):
            plants.append((key, plant_title(res[0])))
            if not ens:
                print(("\n" if len(plants) > 1 else "") + plants[-1][1])
                print(head)
        print(row(scn, res, bool(ens)))
    if ens:
        for _, title in plants:
            print(title)
        return 0
    if not scaled:
        return 0
    print()
    print(f"model error: {MODEL_ERROR_SCENARIO} (noise 3.8 %, constant C1), the plant's mlg/I "
          f"at x of the calibration's; RMS over the runs that stayed up")
    first = True
    for x, futs in scaled:
        res = [f.result() for f in futs]
        if first:
            print(plant_title(res[0]))
            print(head)
            first = False
        print(row(f"  mlg/I x{x:g}", res, False))
    return 0



def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="iwip-seeds", description=__doc__.splitlines()[0],
                                epilog="exit status (docs/exit-status.md): 0 the table, 1 a MIL "
                                       "run failed (its message), 2 usage error. "
                                       "columns: T%lim worst max|motor torque| in %% of the "
                                       "drive's torque limit, w%%lim worst max|wheel speed| in "
                                       "%% of its no-load speed, sat%% worst time at the current "
                                       "or voltage limit in %% of the run, |w|end worst |wheel "
                                       "speed| at the end [rad/s]; '-' where the drive has no "
                                       "limit (ideal)")
    p.add_argument("scenarios", nargs="*", default=REALISTIC + IDEAL,
                   help="scenario names or paths (default: the realistic paper_* then the ideal "
                        "ideal_* ones; e.g. paper_constant_60s for 60 s runs)")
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
    head = header(bool(ens))
    jobs = ([(1, ["--set", f"plant.theta1_0_deg={a.theta0_deg + k * 1e-6:.7f}"]) for k in range(ens)]
            if ens else [(s, []) for s in range(1, a.seeds + 1)])
    model_error = not (ens or a.no_model_error)
    with ThreadPoolExecutor(max_workers=os.cpu_count() or 2) as ex:
        # every run submitted at once, the rows printed in order as they complete
        def submit(scn, more):
            return [ex.submit(run, a.mil, scn, j[0], extra + more + j[1]) for j in jobs]
        pending = [(scn, submit(scn, [])) for scn in a.scenarios]
        scaled = ([(x, submit(MODEL_ERROR_SCENARIO, ["--set", f"plant.mlg_scale={x:g}"]))
                   for x in MODEL_ERROR_SCALES] if model_error else [])
        try:
            return _print_table(pending, scaled, head, ens)
        except BaseException:
            ex.shutdown(wait=False, cancel_futures=True)  # a run failed: do not wait for the rest
            raise


if __name__ == "__main__":
    sys.exit(main())
