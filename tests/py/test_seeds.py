"""iwip_tools.seeds (`make table`): the closed-loop table, grouped by plant,
with the actuator's columns."""
import os
import subprocess
import sys

import pytest

from conftest import BUILD, ROOT, run_many

ENV = dict(os.environ, PYTHONPATH=os.path.join(ROOT, "tools"), IWIP_BUILD=BUILD)
LIMIT_COLUMNS = ["T%lim", "w%lim", "sat%", "|w|end"]


def seeds(*args):
    r = subprocess.run([sys.executable, "-m", "iwip_tools.seeds", *args], capture_output=True,
                       text=True, env=ENV, cwd=ROOT, timeout=600)
    assert r.returncode == 0, r.stderr
    return r.stdout.splitlines()


def _columns(header):
    # "RMS% mean" etc. are two words: split the header on the known names
    names = ["scenario", "runs", "falls", "RMS% mean", "RMS% max", "max% max", "wheel max",
             "TV(u)/s", *LIMIT_COLUMNS]
    assert header.split() == " ".join(names).split()
    return names


def test_blocks_by_plant_and_the_limit_columns():
    out = seeds("paper_nominal", "paper_constant_60s", "ideal_nominal", "--seeds", "2",
                "--no-model-error")
    titles = [i for i, ln in enumerate(out) if "plant" in ln and not ln.startswith("scenario")]
    assert [out[i].split(":")[0] for i in titles] == [
        "realistic plant (set B in its first row)", "ideal plant (set A in its first row)"]
    assert "current-mode drive, limits 0.1255 N m and 667 rad/s" in out[titles[0]]
    names = _columns(out[titles[0] + 1])
    rows = {ln.split()[0]: ln.split() for ln in out if ln.split() and ln.split()[0] in
            ("paper_nominal", "paper_constant_60s", "ideal_nominal")}
    # each row in its plant's block
    assert titles[0] < out.index(next(ln for ln in out if ln.startswith("paper_nominal"))) \
        < out.index(next(ln for ln in out if ln.startswith("paper_constant_60s"))) < titles[1] \
        < out.index(next(ln for ln in out if ln.startswith("ideal_nominal")))
    assert all(len(r) == len(names) for r in rows.values())  # one field per column
    lim = slice(-4, None)
    # the figures, against the runs' own summaries (the worst of the seeds)
    for scn in ("paper_nominal", "paper_constant_60s"):
        res = run_many([(scn, "--seed", str(s)) for s in (1, 2)])
        t_pct = max(100 * r["max_abs_torque_nm"] / r["torque_limit_nm"] for r in res)
        w_pct = max(100 * r["max_abs_wheel_speed_rad_s"] / r["wheel_speed_limit_rad_s"]
                    for r in res)
        sat = max(100 * r["saturated_s"] / r["duration_s"] for r in res)
        end = max(abs(r["final_wheel_speed_rad_s"]) for r in res)
        got = [float(x) for x in rows[scn][lim]]
        assert got == pytest.approx([t_pct, w_pct, sat, end], abs=0.051), scn
        assert 0 < got[0] < 100 and 0 < got[1] < 100
    # a 60 s run: the wheel's final speed is the momentum loop's doing, far below its peak
    assert float(rows["paper_constant_60s"][-1]) < float(rows["paper_constant_60s"][6])
    # the ideal drive has no limits: '-'; its final wheel speed is a number
    ideal = rows["ideal_nominal"][lim]
    assert ideal[:3] == ["-", "-", "-"]
    res = run_many([("ideal_nominal", "--seed", str(s)) for s in (1, 2)])
    assert float(ideal[3]) == pytest.approx(max(abs(r["final_wheel_speed_rad_s"]) for r in res),
                                            abs=0.051)


def test_default_scenarios_and_the_model_error_block():
    out = seeds("--seeds", "1")
    first = [ln.split()[0] for ln in out if ln.split() and
             (ln.startswith("paper_") or ln.startswith("ideal_"))]
    assert first == ["paper_nominal", "paper_noise", "paper_constant", "paper_sine",
                     "paper_constant_60s", "paper_tolerance", "ideal_nominal", "ideal_noise",
                     "ideal_constant", "ideal_sine", "ideal_tolerance"]
    me = out.index(next(ln for ln in out if ln.startswith("model error: paper_constant")))
    assert out[me + 1].startswith("realistic plant")
    scaled = [ln for ln in out[me:] if ln.startswith("  mlg/I x")]
    assert [ln.split()[1] for ln in scaled] == ["x0.5", "x0.8", "x1", "x1.25", "x1.5", "x2"]
    # x1 is paper_constant itself
    base = next(ln for ln in out if ln.startswith("paper_constant ")).split()[1:]
    assert next(ln for ln in scaled if ln.split()[1] == "x1").split()[2:] == base


def test_ensemble_keeps_its_columns_last():
    out = seeds("paper_nominal", "--theta0-ensemble", "2")
    assert out[0].split()[-6:] == [*LIMIT_COLUMNS, "RMS%", "min", "RMS%", "sd"][-6:]
    assert out[1].split()[0] == "paper_nominal" and len(out[1].split()) == 14
    assert out[-1].startswith("realistic plant")
