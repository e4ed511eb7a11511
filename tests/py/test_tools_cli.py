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


DBC_TOOLS = {"iwip-gateway", "iwip-inject", "iwip-log", "iwip-plot", "iwip-replay", "iwip-report"}


@pytest.mark.parametrize("name", sorted(DBC_TOOLS))
def test_every_tool_that_reads_the_dbc_takes_dbc(name, tmp_path):
    """--dbc FILE replaces the DBC: a file that is not one is one line, exit 2,
    naming it (iwip-inject's --dry-run needs no DBC, so its bus run is asked for)."""
    bad = tmp_path / "not.dbc"
    bad.write_text("BO_ nonsense\n")
    module = SCRIPTS[name].split(":")[0]
    r = _run(module, "--help")
    assert "--dbc FILE" in r.stdout, name
    log = tmp_path / "run.log"
    log.write_text("(1.0) vcan0 080#0000\n")
    args = {"iwip-gateway": ["--fw-interface", "virtual", "--fw-channel", "a", "--plant-interface",
                             "virtual", "--plant-channel", "b", "--fault", "id=SYNC,kind=drop"],
            "iwip-inject": ["-i", "virtual", "-c", "x", "constant", "--offset", "0"],
            "iwip-log": ["-i", "virtual", "-c", "x", str(tmp_path / "out.log")],
            "iwip-plot": [str(log), "--out", str(tmp_path / "f")],
            "iwip-replay": ["-i", "virtual", "-c", "x", str(log)],
            "iwip-report": [str(log)]}[name]
    r = _run(module, "--dbc", str(bad), *args)
    assert r.returncode == 2, (name, r.returncode, r.stderr)
    assert r.stderr.startswith(f"{name}: {bad}: cannot load the DBC"), (name, r.stderr)
    assert r.stderr.count("\n") == 1, r.stderr


def test_sil_finds_the_repository_from_another_directory(tmp_path):
    """iwip-sil's binaries, scenarios and calibrations default to the repository's
    (not ./build, ./scenarios of the working directory); --build overrides."""
    env = {k: v for k, v in os.environ.items()
           if k not in ("IWIP_BUILD", "IWIP_SCENARIO_DIR", "IWIP_CALIB_DIR")}
    env["PYTHONPATH"] = os.path.join(ROOT, "tools")
    code = ("import argparse, json; from iwip_tools import sil; "
            "print(json.dumps([sil.default_build(), "
            "sil._where_args(argparse.Namespace(scenario_dir=None, calib_dir=None))]))")
    import json
    for cwd, want in ((ROOT, []), (str(tmp_path), ["--scenario-dir", os.path.join(ROOT, "scenarios"),
                                                   "--calib-dir",
                                                   os.path.join(ROOT, "firmware", "config")])):
        r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env,
                           cwd=cwd, timeout=60)
        assert r.returncode == 0, r.stderr
        build, where = json.loads(r.stdout)
        assert build == os.path.join(ROOT, "build") and where == want, (cwd, build, where)
    r = subprocess.run([sys.executable, "-m", "iwip_tools.sil", "paper_constant", "--build",
                        str(tmp_path)], capture_output=True, text=True, env=env,
                       cwd=str(tmp_path), timeout=60)
    assert r.returncode == 2 and r.stderr == \
        f"iwip-sil: {tmp_path}/iwip-fw is not built (make all, or --build DIR)\n", r.stderr
