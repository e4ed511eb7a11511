"""The ecosystem's live views on our bus: `cantools monitor` with our DBC decodes
a running SIL (a curses screen, run here under a pty), and `cantools plot`
draws signals from the bus log iwip-sil writes (candump -L format, .log)."""
import fcntl
import os
import re
import select
import signal
import struct
import subprocess
import sys
import termios
import threading
import time

import pytest
from conftest import IFACE, ROOT

DBC = os.path.join(ROOT, "firmware", "protocol", "iwip.dbc")
TOOLS_ENV = dict(os.environ, PYTHONPATH=os.path.join(ROOT, "tools"), MPLBACKEND="Agg")
# messages a lockstep run sends every period: the plant's, the firmware's, the telemetry
EVERY_PERIOD = ("SYNC", "SIM_Encoder", "SIM_Truth", "FW_MotorCmd", "FW_TlmRef", "FW_TlmZ01")
ROWS, COLS = 400, 200  # a tall screen: every message of the DBC fits, decoded, one under another
ANSI = re.compile(rb"\x1b(\[[0-9;?]*[ -/]*[@-~]|[()][0-9A-Za-z]|[=>78M])")


def _sil(tmp, *args, timeout=600):
    log = tmp / "run.log"
    r = subprocess.run([sys.executable, "-m", "iwip_tools.sil", "paper_sine", "--channel", IFACE,
                        "--log", str(log), "--trace", str(tmp / "run.csv"), *args], cwd=ROOT,
                       env=TOOLS_ENV, capture_output=True, text=True, timeout=timeout)
    assert r.returncode == 0, f"iwip-sil: exit {r.returncode}\n{r.stdout}\n{r.stderr}"
    return log


class Pty:
    """A command on a pseudo-terminal of ROWS x COLS; a thread keeps reading its
    screen output (a curses program blocks once the pty's buffer is full)."""

    def __init__(self, argv):
        self.master, slave = os.openpty()
        fcntl.ioctl(slave, termios.TIOCSWINSZ, struct.pack("HHHH", ROWS, COLS, 0, 0))
        env = dict(TOOLS_ENV, TERM="xterm", LINES=str(ROWS), COLUMNS=str(COLS))
        self.p = subprocess.Popen(argv, cwd=ROOT, env=env, stdin=slave, stdout=slave, stderr=slave,
                                  start_new_session=True)
        os.close(slave)
        self.buf = bytearray()
        self.copy = os.environ.get("IWIP_LIVE_SCREEN")
        self.lock = threading.Lock()
        self.t = threading.Thread(target=self._read, daemon=True)
        self.t.start()

    def _read(self):
        while True:
            try:
                r, _, _ = select.select([self.master], [], [], 0.2)
                if r:
                    chunk = os.read(self.master, 65536)
                    if not chunk:
                        return
                    with self.lock:
                        self.buf += chunk
                    if self.copy:  # IWIP_LIVE_SCREEN: the raw screen, as it comes, to a file
                        with open(self.copy, "ab") as f:
                            f.write(chunk)
                elif self.p.poll() is not None:
                    return
            except OSError:  # EIO: the child closed the terminal
                return

    def text(self):
        with self.lock:
            return ANSI.sub(b"", bytes(self.buf)).decode("utf-8", "replace")

    def _has(self, what):
        text = self.text()
        return bool(what.search(text)) if isinstance(what, re.Pattern) else what in text

    def wait_for(self, what, timeout):
        t_end = time.monotonic() + timeout
        while time.monotonic() < t_end:
            if self._has(what):
                return True
            if self.p.poll() is not None:
                self.t.join(5)  # the screen it wrote before it exited
                return self._has(what)
            time.sleep(0.2)
        return False

    def close(self):
        if self.p.poll() is None:
            os.killpg(self.p.pid, signal.SIGKILL)
            self.p.wait(10)
        self.t.join(5)
        os.close(self.master)


def _ids(names):
    import cantools

    db = cantools.database.load_file(DBC)
    return [db.get_message_by_name(n).frame_id for n in names]


def test_cantools_monitor_decodes_a_running_sil(tmp_path):
    # the monitor drains its queue before it redraws: under the guest's emulation
    # it cannot keep up with the whole bus (about 3 300 frames/s in real time), so
    # the kernel filters the bus down to the messages asserted on (the README's
    # command has no filter: a real machine decodes the whole bus)
    flt = [f"{i:03X}:7FF" for i in _ids(EVERY_PERIOD)]
    sil = None
    mon = Pty([sys.executable, "-m", "cantools", "monitor", "-i", "socketcan", "-c", IFACE,
               "--filter", *flt, "--", DBC])
    try:
        # its status line is drawn once the DBC is loaded and the bus is open
        # (python and cantools import in 5-13 s under the guest's emulation)
        assert mon.wait_for("Received:", 300), \
            f"no monitor screen (exit {mon.p.poll()}): {mon.text()[-2000:]!r}"
        assert "SIM_Encoder" not in mon.text()  # nothing decoded before the run
        # live traffic, in real time; the run's own result is not this test's: it is
        # stopped once the monitor has shown what it should
        sil = subprocess.Popen([sys.executable, "-m", "iwip_tools.sil", "paper_sine", "--channel",
                                IFACE, "--mode", "realtime"], cwd=ROOT, env=TOOLS_ENV,
                               stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        for name in EVERY_PERIOD:  # drawn once decoded; the screen refreshes every 50 ms
            # 'NAME(sig: value unit,...)', a multiplexed one 'NAME :: Mux=Value(...)'
            assert mon.wait_for(re.compile(rf"\b{name}( :: \w+=\w+)?\("), 300), \
                (name, mon.text()[-3000:])
        screen = mon.text()
        # decoded with the DBC's signal names and units, not raw bytes
        assert re.search(r"\bTheta1: -?\d+(\.\d+)?(e-?\d+)? rad\b", screen), screen[-3000:]
        assert "TlmRef:" in screen and "EncSync:" in screen, screen[-3000:]
        os.write(mon.master, b"q")  # its own key to quit
        assert mon.p.wait(60) == 0
    finally:
        mon.close()
        if sil is not None and sil.poll() is None:
            sil.send_signal(signal.SIGINT)  # iwip-sil stops firmware and simulator
            try:
                sil.wait(60)
            except subprocess.TimeoutExpired:
                sil.kill()
                sil.wait()


def test_cantools_plot_draws_signals_from_a_sil_bus_log(tmp_path):
    log = _sil(tmp_path, "--duration", "1")  # 200 periods: cantools plot is slow under emulation
    lines = log.read_text().splitlines()
    assert len(lines) > 2000 and re.match(r"\(\d+\.\d+\) \S+ [0-9A-F]{3}#[0-9A-F]*", lines[0])
    png = tmp_path / "theta.png"
    with open(log) as f:
        r = subprocess.run([sys.executable, "-m", "cantools", "plot", DBC,
                            "SIM_Truth.TruthTheta1", "FW_TlmRef.TlmRef", "-",
                            "FW_TlmZ2U.TlmU", "-o", str(png)],
                           stdin=f, cwd=ROOT, env=TOOLS_ENV, capture_output=True, text=True,
                           timeout=600)
    assert r.returncode == 0, r.stderr
    # every line parsed and every frame in the DBC: no error reported
    assert "Failed to parse" not in r.stderr and "Unknown frame" not in r.stderr, r.stderr[:2000]
    mpimg = pytest.importorskip("matplotlib.image")
    import numpy as np

    img = mpimg.imread(png)
    assert img.shape[0] >= 400 and img.shape[1] >= 600
    # two subplots of curves, not an empty canvas: many distinct colours, and
    # dark (drawn) pixels in both halves
    px = img[..., :3].reshape(-1, 3)
    assert len(np.unique(px[::7], axis=0)) > 50
    h = img.shape[0] // 2
    for half in (img[:h], img[h:]):
        assert np.mean(half[..., :3].sum(axis=-1) < 2.5) > 0.01
