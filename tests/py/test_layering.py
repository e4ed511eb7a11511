"""Dependencies run one way (issue 10): the firmware owns its calibration and
knows nothing of the simulator or the tests."""
import os
import subprocess

from conftest import BUILD, ROOT


def _layering(top):
    return subprocess.run(["python3", os.path.join(ROOT, "tools", "lint", "lint.py"), "--tools",
                           "none", "--top", top], capture_output=True, text=True, cwd=ROOT)


def test_firmware_includes_and_builds_nothing_of_host_sim_or_tests(tmp_path):
    r = _layering("firmware")
    assert r.returncode == 0, r.stdout + r.stderr
    # and the check bites, on a copy with a planted include and a planted rule
    (tmp_path / "app").mkdir()
    (tmp_path / "app" / "x.h").write_text('#include "../../host_sim/plant.h"\n')
    (tmp_path / "app" / "y.c").write_text('#include <stdio.h>\n/* tests/ in a comment is fine */\n')
    (tmp_path / "z.mk").write_text("# tests/ in a comment\nX := tests/pil/pil_host.c\n")
    r = _layering(str(tmp_path))
    assert r.returncode != 0
    assert "app/x.h:1: layering" in r.stdout and "z.mk:2: layering" in r.stdout
    assert "y.c" not in r.stdout and "z.mk:1" not in r.stdout


def test_iwip_fw_links_no_simulator_code():
    exe = os.path.join(BUILD, "iwip-fw")
    syms = subprocess.run(["nm", "--defined-only", exe], capture_output=True, text=True,
                          check=True).stdout
    names = {line.split()[-1] for line in syms.splitlines() if line.strip()}
    for prefix in ("plant_", "simnode_", "trace_", "metrics_", "scenario_", "pert_"):
        leaked = sorted(n for n in names if n.startswith(prefix))
        assert not leaked, f"iwip-fw links {prefix}*: {leaked[:5]}"
    assert "app_step" in names and "calib_ini_load" in names
