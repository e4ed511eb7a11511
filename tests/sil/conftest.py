"""SIL tests: they need a real SocketCAN vcan0 (make test-sil runs them in the
vcan guest of tools/vcan; natively where the kernel has vcan)."""
import json
import signal
import os
import socket
import subprocess
import time

import pytest

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
BUILD = os.path.join(ROOT, os.environ.get("IWIP_BUILD", "build"))
IFACE = os.environ.get("IWIP_IFACE", "vcan0")


def _have_vcan():
    try:
        s = socket.socket(socket.AF_CAN, socket.SOCK_RAW, socket.CAN_RAW)
        s.bind((IFACE,))
        s.close()
        return True
    except (OSError, AttributeError):
        return False


def pytest_collection_modifyitems(config, items):
    if _have_vcan():
        return
    msg = (f"no SocketCAN interface {IFACE}: run 'make test-sil' (it boots the vcan guest) or "
           f"'tools/vcan run -- python3 -m pytest tests/sil'")
    if os.environ.get("IWIP_REQUIRE_VCAN") == "1":
        raise pytest.UsageError(msg)
    for it in items:
        it.add_marker(pytest.mark.skip(reason=msg))


def exe(name):
    p = os.path.join(BUILD, name)
    assert os.access(p, os.X_OK), f"{p} not built (make all)"
    return p


def start_fw(scenario, *args, mode="lockstep"):
    return subprocess.Popen([exe("iwip-fw"), scenario, "--iface", IFACE, "--mode", mode, *args],
                            cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def start_sim(scenario, *args, mode="lockstep"):
    return subprocess.Popen([exe("iwip-sim"), scenario, "--iface", IFACE, "--mode", mode,
                             "--quiet", *args],
                            cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def run_pair(scenario, sim_args=(), fw_args=(), mode="lockstep", timeout=120):
    """Run firmware and simulator to the end; return (sim proc, fw proc, stderr texts)."""
    fw = start_fw(scenario, *fw_args, mode=mode)
    sim = start_sim(scenario, *sim_args, mode=mode)
    try:
        _, sim_err = sim.communicate(timeout=timeout)
        _, fw_err = fw.communicate(timeout=10)
    finally:
        for p in (sim, fw):
            if p.poll() is None:
                p.kill()
                p.wait()
    return sim, fw, sim_err, fw_err


def mil(scenario, *args):
    r = subprocess.run([exe("mil"), scenario, "--quiet", *args], cwd=ROOT, capture_output=True,
                       text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    return r


def trace_load(path):
    """A trace CSV as a numpy structured array (its record lines skipped)."""
    from iwip_tools import trace

    return trace.load(str(path))


def load_json(path):
    with open(path) as f:
        return json.load(f)


def cansend(frame):
    subprocess.run(["cansend", IFACE, frame], check=True, timeout=10)


def wait_for(pred, timeout, step=0.02):
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout:
        if pred():
            return True
        time.sleep(step)
    return False


class Candump:
    """candump -L into a file (a pipe would fill up and make candump drop frames)."""

    def __init__(self, path, count=None):
        self.path = path
        self.count = count
        self.f = open(path, "w")
        # a big socket buffer: writing over the 9p share can stall candump;
        # with count, candump itself exits after that many frames (-n)
        extra = ["-n", str(count)] if count else []
        self.p = subprocess.Popen(["candump", "-r", str(64 << 20), "-L", *extra, IFACE],
                                  stdout=self.f)
        time.sleep(0.5)  # bound before the run starts

    def stop(self):
        if self.count:
            try:
                self.p.wait(60)  # it ends by itself once it has seen `count` frames
            except subprocess.TimeoutExpired:
                self.p.send_signal(signal.SIGINT)
                self.p.wait(10)
        else:
            time.sleep(0.5)  # let it drain its socket
            self.p.send_signal(signal.SIGINT)
            self.p.wait(10)
        self.f.close()
        return _parse_candump(open(self.path).read())


def _parse_candump(text):
    """candump -L lines: (1234.567890) vcan0 110#0102..."""
    out = []
    for line in text.splitlines():
        ts, _, frame = line.split()
        cid, data = frame.split("#")
        out.append((float(ts.strip("()")), int(cid, 16), bytes.fromhex(data)))
    return out


def wait_ready(proc, timeout=90.0):
    """Wait for a Python tool's '<prog>: ready on <channel>' line on its stderr
    (a pipe); return the stderr lines read up to it.  Under the guest's emulation
    python-can and cantools take 5-13 s to import: a fixed sleep was a flake."""
    import select

    t_end = time.monotonic() + timeout
    lines = []
    while time.monotonic() < t_end:
        r, _, _ = select.select([proc.stderr], [], [], max(0.0, t_end - time.monotonic()))
        if not r:
            break
        line = proc.stderr.readline()
        if not line:
            break
        lines.append(line)
        if ": ready on " in line:
            return lines
    raise AssertionError(f"no ready line within {timeout:g} s: {''.join(lines)!r}")
