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
