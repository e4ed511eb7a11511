"""Dependencies run one way (issue 10): the firmware owns its calibration and
knows nothing of the simulator or the tests."""
import os
import subprocess

from conftest import BUILD, ROOT


def test_firmware_includes_and_builds_nothing_of_host_sim_or_tests():
    r = subprocess.run(["python3", os.path.join(ROOT, "tools", "lint", "lint.py"), "--tools",
                        "none"], capture_output=True, text=True, cwd=ROOT)
    assert r.returncode == 0, r.stdout + r.stderr
    # and the check bites: a planted include is reported
    planted = os.path.join(ROOT, "firmware", "app", "zz_planted.h")
    try:
        with open(planted, "w") as f:
            f.write('#include "../../host_sim/plant.h"\n')
        r = subprocess.run(["python3", os.path.join(ROOT, "tools", "lint", "lint.py"), "--tools",
                            "none"], capture_output=True, text=True, cwd=ROOT)
    finally:
        os.remove(planted)
    assert r.returncode != 0 and "zz_planted.h:1: layering" in r.stdout


def test_iwip_fw_links_no_simulator_code():
    exe = os.path.join(BUILD, "iwip-fw")
    syms = subprocess.run(["nm", "--defined-only", exe], capture_output=True, text=True,
                          check=True).stdout
    names = {line.split()[-1] for line in syms.splitlines() if line.strip()}
    for prefix in ("plant_", "simnode_", "trace_", "metrics_", "scenario_", "pert_"):
        leaked = sorted(n for n in names if n.startswith(prefix))
        assert not leaked, f"iwip-fw links {prefix}*: {leaked[:5]}"
    assert "app_step" in names and "calib_ini_load" in names
