"""The fixed-point core in closed loop (issue 5): `mil --set calib.arithmetic=fixed`.

Target: on the four paper scenarios the fixed core never falls and its RMS
tracking error stays within 10 % (relative) of the float core's.

The RMS of these runs is chaotic at the 10 % level: changing the initial angle
by 1e-6 deg moves paper_nominal's float RMS between 0.37 % and 0.49 % of the
amplitude (see README, "Fixed point"). One run of each core therefore
compares two draws, not two controllers. The test compares the mean over an
ensemble of 12 initial angles 2 deg + k 1e-6 deg (the same for both cores),
and requires every run of both cores to stay up.
"""
import statistics

import pytest

from conftest import run_many

SCENARIOS = ["paper_nominal", "paper_noise", "paper_constant", "paper_sine"]
ENSEMBLE = [f"{2 + k * 1e-6:.7f}" for k in range(12)]


def ensemble(scenario, arithmetic):
    return run_many([(scenario, "--set", f"plant.theta1_0_deg={th}",
                      "--set", f"calib.arithmetic={arithmetic}") for th in ENSEMBLE])


@pytest.mark.parametrize("scenario", SCENARIOS)
def test_fixed_tracks_like_float(scenario):
    fl, fx = ensemble(scenario, "float"), ensemble(scenario, "fixed")
    assert [s for s in fl + fx if s["fell"]] == []
    mf = statistics.mean(s["rms_err_pct"] for s in fl)
    mx = statistics.mean(s["rms_err_pct"] for s in fx)
    assert abs(mx - mf) <= 0.10 * mf, f"{scenario}: fixed {mx:.4f} % vs float {mf:.4f} %"


def test_fixed_is_really_another_core():
    """The option switches the arithmetic: same scenario, different bits."""
    a = run_many([("paper_sine",), ("paper_sine", "--set", "calib.arithmetic=fixed")])
    assert a[0]["rms_err_rad"] != a[1]["rms_err_rad"]


def test_bad_arithmetic_value_is_a_clear_error():
    from conftest import run_mil
    r, _ = run_mil("paper_sine", "--set", "calib.arithmetic=double", check=False)
    assert r.returncode == 2
    assert "arithmetic" in r.stderr and "float" in r.stderr, r.stderr


def test_theta0_ensemble_table():
    """`iwip_tools.seeds --theta0-ensemble N`: the README's chaos figures."""
    import os
    import subprocess
    import sys
    from conftest import BUILD, ROOT
    env = dict(os.environ, PYTHONPATH=os.path.join(ROOT, "tools"), IWIP_BUILD=BUILD)
    r = subprocess.run([sys.executable, "-m", "iwip_tools.seeds", "paper_nominal",
                        "--theta0-ensemble", "4"], capture_output=True, text=True, env=env,
                       cwd=ROOT, timeout=300)
    assert r.returncode == 0, r.stderr
    head, row = r.stdout.splitlines()[:2]
    assert head.split()[-2:] == ["RMS%", "sd"]
    f = row.split()
    assert f[0] == "paper_nominal" and f[1] == "4" and f[2] == "0"
    assert float(f[-2]) <= float(f[3]) <= float(f[4])  # min <= mean <= max
    assert float(f[-1]) > 0.0                          # the runs differ: chaos, measured
    r = subprocess.run([sys.executable, "-m", "iwip_tools.seeds", "--theta0-ensemble", "1"],
                       capture_output=True, text=True, env=env, cwd=ROOT)
    assert r.returncode == 2 and "theta0-ensemble" in r.stderr
