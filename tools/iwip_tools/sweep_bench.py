"""Sweep throughput for `make bench`: runs per second and closed-loop steps per
second per core through iwip-sweep on a LocalCluster (one single-threaded worker
per core, the cluster's start and stop included), against a bare loop of
`build/mil` runs in one process in the same invocation. Wall time: compare the
ratio, not the absolute figures, and only within one run of this command."""
from __future__ import annotations

import argparse
import json
import os
import re
import subprocess
import sys
import tempfile
import time

from . import sweep as sw_mod


def bare_loop(mil: str, scenario: str, seeds: int) -> tuple[float, int]:
    """One core: `mil SCENARIO --seed k --json -` for k = 1..seeds; (wall s, steps)."""
    steps = 0
    t0 = time.monotonic()
    for k in range(1, seeds + 1):
        r = subprocess.run([mil, scenario, "--quiet", "--json", "-", "--seed", str(k)],
                           cwd=sw_mod.ROOT, capture_output=True, text=True, check=True)
        steps += json.loads(r.stdout)["steps"]
    return time.monotonic() - t0, steps


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="iwip-sweep-bench", description=__doc__,
                                epilog="exit status (docs/exit-status.md): 0 the figures, 1 "
                                       "iwip-sweep failed or gave no timing line, 2 usage error.")
    p.add_argument("--scenario", default="paper_noise")
    p.add_argument("--bare-runs", type=int, default=150)
    p.add_argument("--sweep-runs", type=int, default=2800)
    p.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    a = p.parse_args(argv)
    mil = os.path.join(sw_mod.ROOT, os.environ.get("IWIP_BUILD", "build"), "mil")
    bare_s, bare_steps = bare_loop(mil, a.scenario, a.bare_runs)
    with tempfile.TemporaryDirectory() as tmp:
        f = os.path.join(tmp, "bench.toml")
        with open(f, "w") as fh:
            fh.write(f'name = "bench"\nscenario = "{a.scenario}"\nseeds = {a.sweep_runs}\n')
        t0 = time.monotonic()
        r = subprocess.run([sys.executable, "-m", "iwip_tools.sweep", f, "--workers",
                            str(a.workers), "--out", os.path.join(tmp, "out")],
                           cwd=sw_mod.ROOT, capture_output=True, text=True)
        wall = time.monotonic() - t0
        if r.returncode != 0:
            print(f"sweep bench: iwip-sweep failed: {r.stderr.strip()}", file=sys.stderr)
            return 1
        m = re.search(r"start ([0-9.]+) s, runs ([0-9.]+) s on (\d+) worker\(s\); (\d+) steps in all",
                      r.stderr)
        if not m:
            print(f"sweep bench: no timing line from iwip-sweep: {r.stderr.strip()}",
                  file=sys.stderr)
            return 1
        start_s, runs_s, workers, steps = (float(m.group(1)), float(m.group(2)),
                                           int(m.group(3)), int(m.group(4)))
    bare_rate = bare_steps / bare_s
    whole_rate = steps / wall / workers
    steady_rate = steps / runs_s / workers
    print(f"sweep throughput ({a.scenario}, 7 s runs; wall time, compare within this run only):")
    print(f"  bare build/mil loop, 1 process:      {a.bare_runs / bare_s:7.1f} runs/s, "
          f"{bare_rate:10,.0f} steps/s per core")
    print(f"  iwip-sweep, LocalCluster x{workers}, runs: {a.sweep_runs / runs_s:7.1f} runs/s, "
          f"{steady_rate:10,.0f} steps/s per core ({a.sweep_runs} runs in {runs_s:.1f} s)")
    print(f"  the same, whole command:             {a.sweep_runs / wall:7.1f} runs/s, "
          f"{whole_rate:10,.0f} steps/s per core (+{wall - runs_s:.1f} s: imports, pre-flight, "
          f"cluster start {start_s:.1f} s, results)")
    print(f"  sweep / bare per core: {steady_rate / bare_rate:.2f} while running, "
          f"{whole_rate / bare_rate:.2f} for the whole command (target >= 0.80)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
