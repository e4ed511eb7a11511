"""make lint's baseline is a ratchet: a fixed finding lowers its entry at once,
so the slack it leaves cannot absorb a new finding later (issue 14)."""
import os
import shutil
import subprocess
import sys

import pytest

TOP = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
LINT = os.path.join(TOP, "tools", "lint", "lint.py")
BASELINE = os.path.join(TOP, "tools", "lint", "baseline.txt")


def entries(path):
    out = {}
    with open(path) as f:
        for raw in f:
            line = raw.split("#", 1)[0].split()
            if len(line) == 4:
                out[tuple(line[:3])] = int(line[3])
    return out


@pytest.mark.skipif(shutil.which("cppcheck") is None, reason="cppcheck not installed")
def test_improvement_lowers_the_baseline(tmp_path):
    base = entries(BASELINE)
    key = next(k for k in sorted(base) if k[0] == "cppcheck")
    loose = tmp_path / "baseline.txt"
    with open(loose, "w") as f:
        for k, n in sorted(base.items()):
            f.write("%s %s %s %d\n" % (k + ((n + 5) if k == key else n,)))
    build = os.environ.get("IWIP_BUILD", "build")
    r = subprocess.run([sys.executable, LINT, "--build", build, "--tools", "cppcheck",
                        "--baseline", str(loose)], cwd=TOP, capture_output=True, text=True,
                       timeout=600)
    assert r.returncode == 0, r.stdout[-2000:] + r.stderr[-2000:]
    assert "the baseline is lowered to %d" % base[key] in r.stdout, r.stdout[-1500:]
    after = entries(loose)
    assert after[key] == base[key]
    assert {k: v for k, v in after.items() if k != key} == \
        {k: v for k, v in base.items() if k != key}
