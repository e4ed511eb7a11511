"""The MIL runner as a user meets it: help, errors, exit codes, trace file."""
import csv
import os
import subprocess

from conftest import ROOT, mil_path, run_mil

COLUMNS = ["t", "theta1", "theta1_dot", "theta2_dot", "theta1_ref", "y", "z0", "z1", "z2",
           "u", "c1", "c2"]


def test_help():
    r = subprocess.run([mil_path(), "--help"], capture_output=True, text=True)
    assert r.returncode == 0
    assert "usage: mil" in r.stdout and "--trace" in r.stdout and "exit status" in r.stdout


def test_trace_has_columns_units_and_one_row_per_step(tmp_path):
    out = tmp_path / "t.csv"
    r, s = run_mil("paper_sine", "--trace", str(out))
    rows = list(csv.DictReader(open(out)))
    assert all(c in rows[0] for c in COLUMNS)
    assert len(rows) == s["steps"] == 1400
    assert abs(float(rows[1]["t"]) - 0.005) < 1e-12
    assert not os.path.exists(str(out) + ".part")
    # SI units: theta1(0) = 2 deg in rad
    assert abs(float(rows[0]["theta1"]) - 0.0349066) < 1e-6


def test_summary_text():
    r = subprocess.run([mil_path(), "paper_nominal"], capture_output=True, text=True, cwd=ROOT)
    assert r.returncode == 0
    for needle in ("rms error t>=3s", "% of amplitude", "fell", "max |wheel speed|", "TV(u)"):
        assert needle in r.stdout


def _err(*args):
    r = subprocess.run([mil_path(), *args], capture_output=True, text=True, cwd=ROOT)
    return r.returncode, r.stderr.strip()


def test_bad_scenario_file_names_file_key_problem(tmp_path):
    bad = tmp_path / "bad.ini"
    bad.write_text(open(os.path.join(ROOT, "scenarios", "paper_sine.ini")).read()
                   .replace("period_s = 3", "period_s = -3"))
    rc, err = _err(str(bad))
    assert rc == 2
    assert str(bad) in err and "[reference] period_s" in err and "out of range" in err
    assert len(err.splitlines()) == 1


def test_unknown_scenario_and_bad_options(tmp_path):
    rc, err = _err("no_such_scenario")
    assert rc == 2 and "no such scenario" in err
    rc, err = _err("paper_sine", "--set", "controller.alpha=lots")
    assert rc == 2 and "[controller] alpha: expected a number" in err
    rc, err = _err("paper_sine", "--seed", "-1")
    assert rc == 2 and "seed" in err
    rc, err = _err("paper_sine", "--bogus")
    assert rc == 2
    rc, err = _err()
    assert rc == 2 and "SCENARIO" in err


def test_unwritable_trace_is_an_io_error(tmp_path):
    rc, err = _err("paper_sine", "--trace", str(tmp_path / "no" / "dir" / "t.csv"))
    assert rc == 3 and "cannot create trace" in err


def test_asan_ubsan_mil_run_is_clean(tmp_path):
    r, s = run_mil("paper_sine", "--trace", str(tmp_path / "a.csv"), asan=True)
    assert r.returncode == 0 and r.stderr == ""
    ref = run_mil("paper_sine")[1]
    assert s["rms_err_rad"] == ref["rms_err_rad"]
