"""The tools as a Python package: `pip install ./tools` (not editable) into a
fresh virtual environment gives console scripts that work from an unrelated
directory, the DBC found inside the installed package (importlib.resources),
not in the repository.

Offline: the venv sees this interpreter's site-packages (--system-site-packages)
for the dependencies, and pip installs with --no-deps --no-build-isolation
--no-index. The build runs on a copy of tools/ and the DBC laid out as in the
repository (tools/ next to firmware/protocol/iwip.dbc), so the tree is not
written to and nothing but the DBC is reachable from the build."""
from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import tomllib

import can
import pytest
from conftest import ROOT
from test_logtrace import _mil_trace, lockstep_log

TOOLS = os.path.join(ROOT, "tools")
with open(os.path.join(TOOLS, "pyproject.toml"), "rb") as _f:
    SCRIPTS = sorted(tomllib.load(_f)["project"]["scripts"])


@pytest.fixture(scope="module")
def installed(tmp_path_factory):
    """(venv bin dir, an unrelated working directory, env without the tree)."""
    base = tmp_path_factory.mktemp("pkg")
    src = base / "src"
    shutil.copytree(TOOLS, src / "tools", ignore=shutil.ignore_patterns(
        "build", "*.egg-info", "__pycache__", "lint"))
    # the two data files the wheel copies from the repository (tools/setup.py)
    for rel in (("firmware", "protocol", "iwip.dbc"), ("host_sim", "plant_sets.h")):
        os.makedirs(src.joinpath(*rel[:-1]), exist_ok=True)
        shutil.copy(os.path.join(ROOT, *rel), src.joinpath(*rel))
    venv = base / "venv"
    r = subprocess.run([sys.executable, "-m", "venv", "--system-site-packages", str(venv)],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    bindir = venv / "bin"
    env = {k: v for k, v in os.environ.items()
           if k not in ("PYTHONPATH", "IWIP_DBC", "IWIP_BUILD", "IWIP_SCENARIO_DIR",
                        "IWIP_CALIB_DIR", "VIRTUAL_ENV")}
    env["PATH"] = f"{bindir}{os.pathsep}{env.get('PATH', '')}"
    env["MPLBACKEND"] = "Agg"
    r = subprocess.run([str(bindir / "python"), "-m", "pip", "install", "-q", "--no-deps",
                        "--no-build-isolation", "--no-index", "--disable-pip-version-check",
                        str(src / "tools")], capture_output=True, text=True, env=env,
                       cwd=str(base), timeout=600)
    assert r.returncode == 0, r.stdout + r.stderr
    # the build tree must not be what the tools read afterwards
    shutil.rmtree(src)
    work = base / "elsewhere"
    work.mkdir()
    return bindir, work, env


def _run(installed, *cmd, timeout=300):
    bindir, work, env = installed
    return subprocess.run([str(bindir / cmd[0]), *cmd[1:]], capture_output=True, text=True,
                          env=env, cwd=str(work), timeout=timeout)


def test_the_installed_package_is_the_venvs_and_carries_the_dbc(installed):
    bindir, _, _ = installed
    r = _run(installed, "python", "-c",
             "import json, iwip_tools, iwip_tools.common as c; from iwip_tools import protocol; "
             "print(json.dumps([iwip_tools.__file__, c.DBC_PATH, c.TE, protocol.frame_id('SYNC')]))")
    assert r.returncode == 0, r.stderr
    pkg, dbc, te, sync = json.loads(r.stdout)
    venv = os.path.dirname(str(bindir))
    assert pkg.startswith(venv + os.sep), pkg            # not the repository's tools/
    assert dbc.startswith(venv + os.sep) and dbc.endswith(os.path.join("data", "iwip.dbc")), dbc
    with open(dbc, "rb") as a, open(os.path.join(ROOT, "firmware", "protocol", "iwip.dbc"),
                                     "rb") as b:
        assert a.read() == b.read()
    assert te == 0.005 and sync == 0x080


@pytest.mark.parametrize("script", SCRIPTS)
def test_every_console_script_answers_help_from_anywhere(installed, script):
    bindir, _, _ = installed
    assert (bindir / script).exists(), f"{script} not installed"
    r = _run(installed, script, "--help")
    assert r.returncode == 0, r.stderr
    assert r.stdout.startswith(f"usage: {script}"), r.stdout[:200]
    assert "Traceback" not in r.stderr


def test_dbc_option_names_the_file_it_could_not_load(installed, tmp_path):
    bad = tmp_path / "bad.dbc"
    bad.write_text("this is not a DBC\n")
    r = _run(installed, "iwip-replay", "--dbc", str(bad), str(tmp_path / "none.log"))
    assert r.returncode == 2 and r.stderr.count("\n") == 1, r.stderr
    r = _run(installed, "iwip-log", "--dbc", str(bad), "-i", "virtual", "-c", "x",
             "--duration", "0.1", str(tmp_path / "out.log"))
    assert r.returncode == 2 and f"{bad}: cannot load the DBC" in r.stderr, r.stderr


@pytest.fixture(scope="module")
def small_log(tmp_path_factory):
    """A 2 s lockstep bus log of paper_constant, made from a MIL trace (test_logtrace)."""
    d = tmp_path_factory.mktemp("log")
    tr, rec, summary = _mil_trace(d, "paper_constant", "--duration", "2")
    log = d / "run.log"
    with can.Logger(str(log)) as w:
        for f in lockstep_log(tr, rec, summary):
            w.on_message_received(f)
    return log, summary


def test_report_and_plot_on_a_log_from_anywhere(installed, small_log, tmp_path):
    log, summary = small_log
    r = _run(installed, "iwip-report", str(log), "--json", "-")
    assert r.returncode == 0, r.stderr
    rep = json.loads(r.stdout)
    assert rep["steps"] == summary["steps"] and rep["fell"] is False
    r = _run(installed, "iwip-report", str(log))
    assert r.returncode == 0 and "rms" in r.stdout, r.stdout + r.stderr
    out = tmp_path / "figs"
    r = _run(installed, "iwip-plot", str(log), "--out", str(out), timeout=600)
    assert r.returncode == 0, r.stderr
    pngs = sorted(p for p in os.listdir(out) if p.endswith(".png"))
    assert pngs and all(os.path.getsize(out / p) > 10_000 for p in pngs), pngs
    assert all(str(out / p) in r.stdout for p in pngs), r.stdout


def test_the_installed_package_carries_the_plant_sets_and_the_vcan_init(installed):
    bindir, _, _ = installed
    r = _run(installed, "python", "-c",
             "import json; from importlib import resources; from iwip_tools import plant_sets; "
             "print(json.dumps([plant_sets.default_path(), plant_sets.load()['A']['inertia_kgm2'], "
             "resources.files('iwip_tools.vcan').joinpath('guest-init.sh').is_file()]))")
    assert r.returncode == 0, r.stderr
    path, inertia, init = json.loads(r.stdout)
    venv = os.path.dirname(str(bindir))
    assert path.startswith(venv + os.sep) and path.endswith(os.path.join("data", "plant_sets.h")), path
    with open(path, "rb") as a, open(os.path.join(ROOT, "host_sim", "plant_sets.h"), "rb") as b:
        assert a.read() == b.read()
    assert inertia > 0 and init
