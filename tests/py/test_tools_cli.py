"""Every console script of tools/pyproject.toml exists and explains itself."""
import importlib
import os
import subprocess
import sys

import pytest

try:
    import tomllib
except ImportError:  # Python < 3.11
    tomllib = pytest.importorskip("tomli")

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
SCRIPTS = tomllib.load(open(os.path.join(ROOT, "tools", "pyproject.toml"), "rb"))["project"]["scripts"]
CAN_TOOLS = {"iwip-inject", "iwip-log", "iwip-replay"}


@pytest.mark.parametrize("name", sorted(SCRIPTS))
def test_entry_point_and_help(name):
    module, func = SCRIPTS[name].split(":")
    sys.path.insert(0, os.path.join(ROOT, "tools"))
    try:
        assert callable(getattr(importlib.import_module(module), func))
    finally:
        sys.path.pop(0)
    env = dict(os.environ, PYTHONPATH=os.path.join(ROOT, "tools"))
    r = subprocess.run([sys.executable, "-m", module, "--help"], capture_output=True, text=True,
                       env=env, timeout=60)
    assert r.returncode == 0, r.stderr
    assert "usage:" in r.stdout and len(r.stdout.splitlines()) > 5
    if name in CAN_TOOLS:
        for opt in ("--interface", "--channel", "--bitrate", "--bus-kwargs"):
            assert opt in r.stdout, (name, opt)


def _run(module, *args):
    env = dict(os.environ, PYTHONPATH=os.path.join(ROOT, "tools"))
    return subprocess.run([sys.executable, "-m", module, *args], capture_output=True, text=True,
                          env=env, timeout=60, cwd=ROOT)


@pytest.mark.parametrize("module,extra", [("iwip_tools.log", ["out.log"]),
                                          ("iwip_tools.replay", []),
                                          ("iwip_tools.inject", ["constant", "--offset", "0"])])
def test_bad_bus_arguments_one_line(module, extra, tmp_path):
    """An interface python-can does not know is a usage error (2); a bus that
    cannot be opened is exit 3, as in every tool (docs/exit-status.md): before,
    these three said 2 and iwip-gateway/-fw/-sim 3 (issue 14)."""
    if module == "iwip_tools.replay":
        log = tmp_path / "r.log"
        log.write_text("(1.000000) vcan0 110#0011223344556677\n")
        extra = [str(log)]
    if module == "iwip_tools.log":
        extra = [str(tmp_path / "out.log")]
    for bus, status in ((["-i", "nosuchiface"], 2), (["-i", "socketcan", "-c", "vcan9"], 3)):
        r = _run(module, *bus, *extra)
        assert r.returncode == status, (module, bus, r.stdout, r.stderr)
        lines = r.stderr.strip().splitlines()
        if module == "iwip_tools.inject" and status == 3:
            lines = [ln for ln in lines if ": ready on " not in ln]
        assert len(lines) == 1, (module, bus, r.stderr)
        assert ("nosuchiface" in lines[0]) if bus[1] == "nosuchiface" else ("vcan9" in lines[0])


def test_report_and_plot_refuse_bad_logs(tmp_path):
    garbage = tmp_path / "g.log"
    garbage.write_text("this is not a candump log\n")
    empty = tmp_path / "e.log"
    empty.write_text("(1.000000) vcan0 123#11\n")  # valid CAN, not our protocol
    for mod, extra in (("iwip_tools.report", []), ("iwip_tools.plot", ["--out", str(tmp_path)])):
        for f in (garbage, empty, tmp_path / "missing.log"):
            r = _run(mod, str(f), *extra)
            assert r.returncode == 2, (mod, f, r.stderr)
            assert len(r.stderr.strip().splitlines()) == 1, (mod, f, r.stderr)


def test_a_failure_is_one_line_not_python_cans_and_ours():
    """Issue 14: a failed send printed python-can's own log record and then our
    error: two lines.  run_main keeps python-can's records off stderr; the
    failure is ours, once."""
    code = ("import logging, sys\n"
            "from iwip_tools.common import ToolError, run_main\n"
            "def fn(argv):\n"
            "    logging.getLogger('can.interfaces.socketcan').error('Failed to transmit: x')\n"
            "    raise ToolError('cannot send 0x120 on the bus: x')\n"
            "sys.exit(run_main('iwip-x', fn, []))\n")
    env = dict(os.environ, PYTHONPATH=os.path.join(ROOT, "tools"))
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env,
                       cwd=ROOT, timeout=60)
    assert r.returncode != 0
    assert r.stderr.strip().splitlines() == ["iwip-x: cannot send 0x120 on the bus: x"], r.stderr
