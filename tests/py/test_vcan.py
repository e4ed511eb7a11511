"""tools/vcan's guest: a write the host refuses is not a success.

The guest sees the host's / over 9p with cache=loose: CMD's writes sit in the
guest's page cache and a full host disk shows only at writeback, after CMD's
close() succeeded (issue 14: the host trace had 24 576 of 314 830 bytes, the
JSON 0 bytes, exit 0).  The guest's init now writes everything back after CMD
and checks syncfs's status; a failure makes `tools/vcan run` exit 125 (when CMD
itself exited 0) with one line saying so.

The full disk is a 64 KiB tmpfs mounted on the host (needs root); one guest
boot, about 6 s here."""
import os
import shutil
import subprocess

import pytest

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
VCAN = os.path.join(ROOT, "tools", "vcan")


@pytest.fixture
def full_dir(tmp_path):
    if os.geteuid() != 0:
        pytest.skip("mounting a tiny tmpfs on the host needs root")
    if shutil.which(os.environ.get("VCAN_QEMU", "qemu-system-x86_64")) is None:
        pytest.skip("no QEMU: the vcan guest cannot run here")
    d = tmp_path / "full"
    d.mkdir()
    r = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=64k", "tmpfs", str(d)],
                       capture_output=True, text=True)
    if r.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs: {r.stderr.strip()}")
    try:
        yield d
    finally:
        subprocess.run(["umount", str(d)], check=False)


def _guest(cmd, timeout=300):
    env = dict(os.environ, VCAN_MODE="guest", VCAN_NO_INSTALL="1")
    r = subprocess.run([VCAN, "run", "--timeout", str(timeout), "--", "sh", "-c", cmd],
                       capture_output=True, text=True, env=env, cwd=ROOT, timeout=timeout + 60)
    if r.returncode == 3 and r.stderr.startswith("vcan:"):
        pytest.skip(f"no vcan guest here: {r.stderr.strip()}")
    return r


def test_a_write_the_host_refuses_fails_the_run(full_dir):
    f = full_dir / "trace.csv"
    # CMD writes 300 000 bytes into 64 KiB and exits 0: its write and close succeed
    r = _guest(f"head -c 300000 /dev/zero > {f} && wc -c < {f}")
    assert r.stdout.split() == ["300000"], (r.stdout, r.stderr)  # what the guest believes
    assert os.path.getsize(f) < 300000                             # what the host has
    assert r.returncode == 125, (r.returncode, r.stderr)
    lines = [ln for ln in r.stderr.splitlines() if ln.startswith("vcan (guest):")]
    assert len(lines) == 1 and "refused" in lines[0] and "No space left" in lines[0], r.stderr
