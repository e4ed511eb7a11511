"""The python-can tools against a running SIL on vcan0."""
import json
import os
import subprocess
import sys

import pytest

from conftest import trace_load  # noqa: E402,F401
from conftest import IFACE, ROOT, Candump, load_json

TOOLS_ENV = dict(os.environ, PYTHONPATH=os.path.join(ROOT, "tools"))


def tool(mod, *args, timeout=300, check=True):
    r = subprocess.run([sys.executable, "-m", f"iwip_tools.{mod}", *args], cwd=ROOT,
                       env=TOOLS_ENV, capture_output=True, text=True, timeout=timeout)
    if check:
        assert r.returncode == 0, f"{mod} {args}: exit {r.returncode}\n{r.stdout}\n{r.stderr}"
    return r


@pytest.fixture(scope="module")
def sine_run(tmp_path_factory):
    """One lockstep SIL run of paper_sine with its bus log, shared by the tests."""
    d = tmp_path_factory.mktemp("sine")
    log, trace, js = d / "run.log", d / "run.csv", d / "sim.json"
    tool("sil", "paper_sine", "--channel", IFACE, "--trace", str(trace), "--log", str(log),
         "--json", str(js))
    return log, trace, js


def test_report_from_the_log_agrees_with_the_simulator(sine_run):
    log, _, js = sine_run
    r = tool("report", str(log), "--json", "-")
    rep, sim = json.loads(r.stdout), load_json(js)
    assert rep["steps"] == sim["steps"] == 1400
    assert rep["fell"] == sim["fell"]
    for k in ("rms_err_rad", "rms_err_pct", "max_err_rad", "max_err_pct",
              "max_abs_wheel_speed_rad_s", "u_tv_per_s"):
        assert abs(rep[k] - sim[k]) <= 1e-6 * abs(sim[k]), (k, rep[k], sim[k])
    # the record from the bus alone: the plant's truth and the firmware's calibration
    assert rep["amplitude_source"] == "firmware"
    for side in ("plant", "calibration"):
        for k in ("mlg_nm", "inertia_kgm2", "wheel_inertia_kgm2"):
            assert rep[side][k] == sim[side][k], (side, k, rep[side][k], sim[side][k])
    assert rep["calibration"]["cvn"] == sim["calibration"]["cvn"] == sim["firmware_cvn"]
    assert sim["firmware_calibration_matches"] is True
    # the drive, its limits and the feasibility figures, from the bus
    assert rep["actuator"] == sim["actuator"] == "current"
    for k in ("torque_limit_nm", "wheel_speed_limit_rad_s", "required_torque_nm",
              "required_wheel_speed_rad_s"):
        assert abs(rep[k] - sim[k]) <= 1e-9 * abs(sim[k]), (k, rep[k], sim[k])
    # the bus's peak motor torque is sampled at the period's end: at most the
    # simulator's sub-step peak, plus the signal's half step
    assert rep["max_abs_torque_nm"] <= sim["max_abs_torque_nm"] + 5e-5


def test_log_replays_with_canplayer_and_decodes_with_cantools(sine_run, tmp_path):
    log, _, _ = sine_run
    lines = [ln for ln in open(log).read().splitlines() if ln.strip()]
    # cantools decode reads candump -L lines and decodes them with the DBC
    r = subprocess.run([sys.executable, "-m", "cantools", "decode",
                        os.path.join(ROOT, "firmware/protocol/iwip.dbc")],
                       input="\n".join(lines[:400]) + "\n", capture_output=True, text=True,
                       timeout=120)
    assert r.returncode == 0, r.stderr
    assert "SIM_Encoder(" in r.stdout and "Theta1:" in r.stdout and "FW_MotorCmd(" in r.stdout
    assert r.stdout.count("SYNC(") == sum(1 for ln in lines[:400] if " 080#" in ln)
    # can-utils' canplayer replays the file (its first 1500 frames, 1 ms apart, so
    # that candump under emulation keeps up); candump on the same bus sees them all
    part = tmp_path / "part.log"
    part.write_text("\n".join(lines[:1500]) + "\n")
    dump = Candump(tmp_path / "dump.log", count=1500)
    subprocess.run(["canplayer", "-t", "-g", "1", "-I", str(part)], check=True, timeout=120)
    got = ["%03X#%s" % (cid, data.hex().upper()) for _, cid, data in dump.stop()]
    want = [ln.split()[2] for ln in lines[:1500]]
    assert got == want


def test_60s_realtime_run_at_full_rate_loses_no_frame(tmp_path):
    """iwip-log and candump on the same bus during a 60 s real-time run: the
    logger's count equals candump's, id by id."""
    import signal
    from collections import Counter

    from conftest import run_pair

    # Both recorders write to a tmpfs: over the vcan guest's 9p share of the
    # host's disk, writing 3 200 lines/s for a minute stalls candump.
    fast = tmp_path / "tmpfs"
    fast.mkdir()
    mounted = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=512m", "tmpfs", str(fast)],
                             capture_output=True).returncode == 0
    logf = fast / "run.log"
    dump = Candump(fast / "dump.log")
    logger = subprocess.Popen([sys.executable, "-m", "iwip_tools.log", "-i", "socketcan",
                               "-c", IFACE, str(logf)], cwd=ROOT, env=TOOLS_ENV,
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    # python and can take 5-13 s to import under emulation: start the run only once
    # the logger says it is recording (a fixed sleep let a slow start miss the
    # firmware's first frames, which candump, already up, did see)
    first = logger.stderr.readline()
    assert "recording" in first, first
    sim, fw, err, _ = run_pair("paper_nominal", sim_args=["--duration", "60"], mode="realtime",
                               timeout=300)
    assert sim.returncode == 0, err
    frames = dump.stop()
    logger.send_signal(signal.SIGTERM)
    out, lerr = logger.communicate(timeout=300)
    assert logger.returncode == 0, lerr
    logged = Counter(int(ln.split()[2].split("#")[0], 16)
                     for ln in open(logf).read().splitlines() if ln.strip())
    dumped = Counter(cid for _, cid, _ in frames)
    n_sync = sum(1 for _, cid, _ in frames if cid == 0x080)
    assert n_sync == 12000, f"candump saw {n_sync} of 12000 SYNCs: it dropped frames"
    if mounted:
        subprocess.run(["umount", str(fast)], check=False)
    # the simulator's 6 cyclic ids every 5 ms (SYNC, encoder, motor status, three
    # truth frames: asserted by the SYNC count), the firmware's 8 on every period it
    # did not miss under emulation
    assert sum(dumped.values()) > 60 * 200 * 9, err
    assert logged == dumped
    assert f"{sum(dumped.values())} frames" in out


def _run_injected(tmp, name, profile, log=False):
    """Lockstep ideal_nominal (the paper's plant: the injection's effect has a closed
    form there) with 'iwip-sim --sync-inject' and iwip-inject in synchronised mode
    (and optionally iwip-log). Returns (trace, log path)."""
    from conftest import start_fw, start_sim, wait_ready

    trace, logf = tmp / f"{name}.csv", tmp / f"{name}.log"
    procs = []
    if log:
        procs.append(subprocess.Popen([sys.executable, "-m", "iwip_tools.log", "-i", "socketcan",
                                       "-c", IFACE, "--quiet", str(logf)], cwd=ROOT,
                                      env=TOOLS_ENV, stdout=subprocess.PIPE,
                                      stderr=subprocess.PIPE, text=True))
    inj = subprocess.Popen([sys.executable, "-m", "iwip_tools.inject", "-i", "socketcan",
                            "-c", IFACE, "--idle", "3", *profile], cwd=ROOT, env=TOOLS_ENV,
                           stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    # both on the bus before the run starts (their 'ready' line, not a fixed sleep:
    # python, can and cantools import in 5-13 s under emulation)
    for p in procs + [inj]:
        wait_ready(p)
    sim = start_sim("ideal_nominal", "--sync-inject", "--trace", str(trace), "--timeout", "5000")
    fw = start_fw("ideal_nominal")
    _, err = sim.communicate(timeout=300)
    fw.communicate(timeout=30)
    _, ierr = inj.communicate(timeout=60)
    for p in procs:
        p.send_signal(__import__("signal").SIGTERM)
        p.communicate(timeout=300)
    assert sim.returncode == 0, err
    assert inj.returncode == 0, ierr
    return trace, logf


def test_inject_constant_shows_in_response_and_log(tmp_path):
    import numpy as np

    from iwip_tools import logtrace
    from iwip_tools.logio import open_log

    trace, logf = _run_injected(tmp_path, "const", ["constant", "--offset", "0.004",
                                                    "--start", "3"], log=True)
    d = trace_load(trace)
    before, after = d["t"] < 3.0 - 1e-9, d["t"] >= 3.0 - 1e-9
    assert np.all(d["c1"][before] == 0.0) and np.allclose(d["c1"][after], 0.004, atol=1e-8)
    # against the same run without injection (the MIL trace: SIL lockstep equals
    # it), the wheel accelerates at (I/i2) C1/I = C1/i2 = 160 rad/s^2 to reject it
    from conftest import mil

    mil("ideal_nominal", "--trace", str(tmp_path / "base.csv"))
    b = trace_load(tmp_path / "base.csv")
    assert np.array_equal(b["theta1"][before], d["theta1"][before])
    w = d["t"] >= 3.5
    slope = np.polyfit(d["t"][w], d["theta2_dot"][w] - b["theta2_dot"][w], 1)[0]
    assert abs(slope - 0.004 / 2.495e-5) < 0.25 * 0.004 / 2.495e-5, slope
    # the decoded log carries the same C1, and the firmware's estimate finds it
    lt = logtrace.from_messages(open_log(str(logf)))[:-1]  # last step: C1 not yet on the bus
    la = lt["t"] >= 3.0 - 1e-9
    assert np.allclose(lt["c1"][la], 0.004, atol=1e-8) and np.all(lt["c1"][~la] == 0.0)
    zeta = 0.004 / 4.572e-3
    assert abs(np.mean(lt["zeta_hat"][lt["t"] > 4.0]) - zeta) < 0.15 * zeta


def test_inject_sine_magnitude_and_determinism(tmp_path):
    """A 1 Hz, 4 mN m sine: the trace's C1 is the profile; the wheel answers with
    the expected 1 Hz amplitude; two lockstep runs give the same trace."""
    import numpy as np

    prof = ["sine", "--amplitude", "0.004", "--freq", "1", "--start", "3"]
    t1, _ = _run_injected(tmp_path, "sine1", prof)
    t2, _ = _run_injected(tmp_path, "sine2", prof)
    assert open(t1).read() == open(t2).read()
    d = trace_load(t1)
    m = d["t"] >= 3.0
    want = 0.004 * np.sin(2 * np.pi * (d["t"][m] - 3.0))
    assert np.max(np.abs(d["c1"][m] - want)) < 2e-8
    # least-squares: wheel speed = trend + 1/3 Hz (reference) + 1 Hz (injection)
    w = (d["t"] >= 4.0)
    t = d["t"][w]
    cols = [np.ones_like(t), t]
    for f in (1.0 / 3.0, 1.0):
        cols += [np.sin(2 * np.pi * f * t), np.cos(2 * np.pi * f * t)]
    coef = np.linalg.lstsq(np.column_stack(cols), d["theta2_dot"][w], rcond=None)[0]
    amp = np.hypot(coef[4], coef[5])
    want_amp = (4.572e-3 / 2.495e-5) * (0.004 / 4.572e-3) / (2 * np.pi)  # (I/i2) zeta / w
    assert abs(amp - want_amp) < 0.3 * want_amp, (amp, want_amp)


def test_a_backgrounded_sil_answers_sigint(tmp_path):
    """Issue 14: started as a shell's background job (SIGINT ignored), iwip-sil
    answered only SIGTERM.  It handles SIGINT itself: 130, both children
    stopped, the rows written kept in TRACE.part."""
    import signal

    from conftest import wait_for

    trace = tmp_path / "t.csv"
    p = subprocess.Popen([sys.executable, "-m", "iwip_tools.sil", "paper_sine", "--channel",
                          IFACE, "--duration", "600", "--trace", str(trace)], cwd=ROOT,
                         env=TOOLS_ENV, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                         text=True,
                         preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_IGN))
    # the run is under way (its trace being written) only after iwip-sil set its
    # handlers: no fixed sleep (python imports in 5-13 s under emulation)
    part = str(trace) + ".part"
    assert wait_for(lambda: os.path.exists(part) and os.path.getsize(part) > 0, 120)
    p.send_signal(signal.SIGINT)
    _, err = p.communicate(timeout=60)
    assert p.returncode == 130, err
    assert "interrupted" in err
    assert not trace.exists() and os.path.exists(str(trace) + ".part")
    # no child left running (read /proc: procps is not a dependency)
    left = []
    for pid in filter(str.isdigit, os.listdir("/proc")):
        try:
            with open(f"/proc/{pid}/cmdline", "rb") as f:
                argv = f.read().split(b"\0")
        except OSError:
            continue
        if argv and os.path.basename(argv[0]) in (b"iwip-fw", b"iwip-sim"):
            left.append(pid)
    assert left == [], left


def test_a_late_injector_is_waited_for(tmp_path):
    """Issue 14: 'iwip-sim --sync-inject' gave up after its 1 s --timeout while
    iwip-inject was still importing python-can (5-13 s in the guest), and the
    injector then waited for SYNC for ever.  Simulator and firmware start first
    here; before SYNC 0 the simulator waits --wait-inject (default 30 s) for the
    injector's first frame (its start-up set-point for step 0), and the
    injection is the profile from step 0 on.  The firmware has its own
    pre-start wait, --idle-timeout (default 2 s, from its start): raised here,
    as it must be for a firmware started long before the run."""
    import numpy as np

    from conftest import start_fw, start_sim

    trace = tmp_path / "late.csv"
    sim = start_sim("ideal_nominal", "--sync-inject", "--trace", str(trace), "--duration", "2")
    fw = start_fw("ideal_nominal", "--idle-timeout", "60000")
    inj = subprocess.Popen([sys.executable, "-m", "iwip_tools.inject", "-i", "socketcan",
                            "-c", IFACE, "constant", "--offset", "0.003"], cwd=ROOT,
                           env=TOOLS_ENV, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                           text=True)
    _, err = sim.communicate(timeout=300)
    fw.communicate(timeout=30)
    out, ierr = inj.communicate(timeout=120)
    assert sim.returncode == 0, err
    assert inj.returncode == 0, ierr
    assert "set-points sent" in out
    d = trace_load(trace)
    assert len(d) == 400 and np.allclose(d["c1"], 0.003, atol=1e-8), d["c1"][:5]


def test_the_simulator_gives_up_on_a_missing_injector(tmp_path):
    """No injector at all: --wait-inject, then status 4 with one line naming it."""
    import time

    from conftest import start_fw, start_sim

    sim = start_sim("ideal_nominal", "--sync-inject", "--wait-inject", "2000",
                    "--trace", str(tmp_path / "t.csv"))
    fw = start_fw("ideal_nominal")
    t0 = time.monotonic()
    _, err = sim.communicate(timeout=120)
    waited = time.monotonic() - t0
    fw.communicate(timeout=30)
    assert sim.returncode == 4, err
    assert "no frame from the injector (TOOL_Disturbance 0x200) on" in err \
        and "within 2000 ms (--wait-inject)" in err, err
    assert waited >= 2.0, waited


class _LinkDown:
    """`ip link set IFACE down` for a test, and up again whatever happens."""

    def __init__(self, iface):
        self.iface = iface

    def down(self):
        subprocess.run(["ip", "link", "set", self.iface, "down"], check=True, timeout=30)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        subprocess.run(["ip", "link", "set", self.iface, "up"], check=True, timeout=30)


DOWN_IFACE = "vcan1"  # the gateway tests' plant side: not used by the tests around


def _tool_proc(mod, *args):
    return subprocess.Popen([sys.executable, "-m", f"iwip_tools.{mod}", "-i", "socketcan",
                             "-c", DOWN_IFACE, *args], cwd=ROOT, env=TOOLS_ENV,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def test_tools_on_a_downed_interface_fail_with_3(tmp_path):
    """Issue 14: 'iwip-inject --free' on a downed interface printed the send
    error, then '~38 set-points sent', and exited 0.  On an interface that is
    down every tool now says so in one line and exits 3, before anything is
    sent or recorded."""
    log = tmp_path / "r.log"
    log.write_text("(1.000000) vcan1 110#0011223344556677\n")
    with _LinkDown(DOWN_IFACE) as link:
        link.down()
        procs = {"inject": _tool_proc("inject", "--free", "--stop-after", "1", "constant",
                                      "--offset", "0.002"),
                 "log": _tool_proc("log", str(tmp_path / "x.log"), "--duration", "1"),
                 "replay": _tool_proc("replay", str(log))}
        for name, p in procs.items():
            out, err = p.communicate(timeout=120)
            assert p.returncode == 3, (name, p.returncode, out, err)
            assert out == "" and err.splitlines() == [
                f"iwip-{name}: cannot use socketcan channel {DOWN_IFACE}: the interface is down "
                f"(ip link set {DOWN_IFACE} up)"], (name, err)


def test_inject_and_log_when_the_link_goes_down_mid_run(tmp_path):
    """The link goes down under a running iwip-inject --free (its constant in the
    kernel's broadcast manager, whose frames then vanish without an error) and a
    running iwip-log: the injector's final Off fails, the logger's receive
    fails; each one line, exit 3, and no success summary from the injector."""
    from conftest import wait_ready

    with _LinkDown(DOWN_IFACE) as link:
        inj = _tool_proc("inject", "--free", "--stop-after", "8", "constant", "--offset", "0.002")
        logger = _tool_proc("log", str(tmp_path / "x.log"), "--quiet")
        wait_ready(inj)
        wait_ready(logger)
        link.down()
        out, err = inj.communicate(timeout=120)
        lout, lerr = logger.communicate(timeout=120)
    assert inj.returncode == 3, (out, err)
    assert out == "" and "set-points" not in err, (out, err)
    lines = err.splitlines()
    assert len(lines) == 1 and lines[0].startswith("iwip-inject: cannot ") \
        and "Network is down" in lines[0], err
    assert logger.returncode == 3, (lout, lerr)
    assert "bus error" in lerr and "Network is down" in lerr, lerr
