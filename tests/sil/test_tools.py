"""The python-can tools against a running SIL on vcan0."""
import json
import os
import subprocess
import sys

import pytest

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
    r = tool("report", str(log), "--scenario", "paper_sine", "--json", "-")
    rep, sim = json.loads(r.stdout), load_json(js)
    assert rep["steps"] == sim["steps"] == 1400
    assert rep["fell"] == sim["fell"]
    for k in ("rms_err_rad", "rms_err_pct", "max_err_rad", "max_err_pct",
              "max_wheel_speed_rad_s", "u_tv_per_s"):
        assert abs(rep[k] - sim[k]) <= 1e-6 * abs(sim[k]), (k, rep[k], sim[k])


def test_log_replays_with_canplayer_and_decodes_with_cantools(sine_run, tmp_path):
    log, _, _ = sine_run
    lines = [ln for ln in open(log).read().splitlines() if ln.strip()]
    # cantools decode reads candump -L lines and decodes them with the DBC
    r = subprocess.run(["cantools", "decode", os.path.join(ROOT, "firmware/protocol/iwip.dbc")],
                       input="\n".join(lines[:400]) + "\n", capture_output=True, text=True,
                       timeout=120)
    assert r.returncode == 0, r.stderr
    assert "SIM_Encoder(" in r.stdout and "Theta1:" in r.stdout and "FW_MotorCmd(" in r.stdout
    assert r.stdout.count("SYNC(") == sum(1 for ln in lines[:400] if " 080#" in ln)
    # can-utils' canplayer replays the file (its first 1500 frames, 1 ms apart, so
    # that candump under emulation keeps up); candump on the same bus sees them all
    part = tmp_path / "part.log"
    part.write_text("\n".join(lines[:1500]) + "\n")
    dump = Candump(tmp_path / "dump.log")
    subprocess.run(["canplayer", "-t", "-g", "1", "-I", str(part)], check=True, timeout=120)
    got = ["%03X#%s" % (cid, data.hex().upper()) for _, cid, data in dump.stop()]
    want = [ln.split()[2] for ln in lines[:1500]]
    assert got == want
