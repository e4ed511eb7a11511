"""The figures script draws every promised PNG from a trace, and refuses bad traces."""
import os
import subprocess
import sys

import numpy as np
import pytest

from conftest import ROOT, run_mil

matplotlib = pytest.importorskip("matplotlib")
PNGS = ["states.png", "phase.png", "control.png", "perturbation.png", "estimates.png"]


def _figures(*args):
    env = dict(os.environ, PYTHONPATH=os.path.join(ROOT, "tools"))
    return subprocess.run([sys.executable, "-m", "iwip_tools.figures", *args],
                          capture_output=True, text=True, env=env, cwd=ROOT)


def test_all_figures_drawn(tmp_path):
    trace = tmp_path / "paper_sine.csv"
    run_mil("paper_sine", "--trace", str(trace))
    r = _figures(str(trace), "--out", str(tmp_path / "fig"))
    assert r.returncode == 0, r.stderr
    import matplotlib.image as mpimg
    for name in PNGS:
        p = tmp_path / "fig" / name
        img = mpimg.imread(p)
        assert img.shape[0] > 300 and img.shape[1] > 300
        # not a blank canvas: many distinct colours were drawn
        assert len(np.unique(img.reshape(-1, img.shape[-1])[::97], axis=0)) > 20


def test_bad_traces_exit_2(tmp_path):
    missing = _figures(str(tmp_path / "nope.csv"), "--out", str(tmp_path))
    assert missing.returncode == 2 and "cannot read" in missing.stderr
    wrong = tmp_path / "wrong.csv"
    wrong.write_text("a,b\n1,2\n")
    r = _figures(str(wrong), "--out", str(tmp_path))
    assert r.returncode == 2 and "missing columns" in r.stderr
    empty = tmp_path / "empty.csv"
    empty.write_text("")
    r = _figures(str(empty), "--out", str(tmp_path))
    assert r.returncode == 2
