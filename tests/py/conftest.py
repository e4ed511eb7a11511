"""Shared fixtures: where the built programs and scenarios are."""
import json
import os
import subprocess
from concurrent.futures import ThreadPoolExecutor

import pytest

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
BUILD = os.path.join(ROOT, os.environ.get("IWIP_BUILD", "build"))
SCENARIOS = os.path.join(ROOT, "scenarios")


def mil_path(asan=False):
    p = os.path.join(BUILD, "asan", "mil") if asan else os.path.join(BUILD, "mil")
    if not os.path.exists(p):
        pytest.fail(f"{p} is not built; run 'make test' (it builds it)")
    return p


def run_mil(scenario, *args, asan=False, check=True):
    """Run the MIL runner; return (CompletedProcess, summary dict or None)."""
    cmd = [mil_path(asan), scenario, "--quiet", "--json", "-", *args]
    r = subprocess.run(cmd, capture_output=True, text=True, cwd=ROOT, timeout=600)
    if check and r.returncode != 0:
        raise AssertionError(f"{' '.join(cmd)} exited {r.returncode}: {r.stderr}")
    summary = json.loads(r.stdout) if r.returncode == 0 and r.stdout.strip() else None
    return r, summary


def run_many(jobs):
    """jobs: list of (scenario, args...) tuples; returns summaries in order."""
    with ThreadPoolExecutor(max_workers=os.cpu_count() or 2) as ex:
        return list(ex.map(lambda j: run_mil(j[0], *j[1:])[1], jobs))
