"""The MIL runner as a user meets it: help, errors, exit codes, trace file,
and the record of both sides (the plant's truth, the firmware's calibration)."""
import csv
import json
import os
import subprocess

from conftest import ROOT, mil_path, run_mil
from iwip_tools import trace

COLUMNS = ["t", "theta1", "theta1_dot", "theta2_dot", "theta1_ref", "y", "z0", "z1", "z2",
           "u", "c1", "c2"]


def test_help():
    r = subprocess.run([mil_path(), "--help"], capture_output=True, text=True)
    assert r.returncode == 0
    assert "usage: mil" in r.stdout and "--trace" in r.stdout and "exit status" in r.stdout


def test_trace_has_columns_units_and_one_row_per_step(tmp_path):
    out = tmp_path / "t.csv"
    r, s = run_mil("ideal_sine", "--trace", str(out))
    rows = list(csv.DictReader(line for line in open(out) if not line.startswith("#")))
    assert all(c in rows[0] for c in COLUMNS)
    assert len(rows) == s["steps"] == 1400
    assert abs(float(rows[1]["t"]) - 0.005) < 1e-12
    assert not os.path.exists(str(out) + ".part")
    # SI units: theta1(0) = 2 deg in rad
    assert abs(float(rows[0]["theta1"]) - 0.0349066) < 1e-6


def test_summary_text():
    r = subprocess.run([mil_path(), "ideal_nominal"], capture_output=True, text=True, cwd=ROOT)
    assert r.returncode == 0
    for needle in ("rms error t>=3s", "% of amplitude", "fell", "max |wheel speed|", "TV(u)"):
        assert needle in r.stdout


def _err(*args):
    r = subprocess.run([mil_path(), *args], capture_output=True, text=True, cwd=ROOT)
    return r.returncode, r.stderr.strip()


def test_bad_scenario_file_names_file_key_problem(tmp_path):
    bad = tmp_path / "bad.ini"
    bad.write_text(open(os.path.join(ROOT, "scenarios", "ideal_sine.ini")).read()
                   .replace("freq_hz = 0.5", "freq_hz = -3"))
    rc, err = _err(str(bad))
    assert rc == 2
    assert str(bad) in err and "[perturbation] freq_hz" in err and "out of range" in err
    assert len(err.splitlines()) == 1


def test_unknown_scenario_and_bad_options(tmp_path):
    rc, err = _err("no_such_scenario")
    assert rc == 2 and "no such scenario" in err
    rc, err = _err("ideal_sine", "--set", "calib.alpha=lots")
    assert rc == 2 and "[hosm] alpha: expected a number" in err
    rc, err = _err("ideal_sine", "--seed", "-1")
    assert rc == 2 and "seed" in err
    rc, err = _err("ideal_sine", "--bogus")
    assert rc == 2
    rc, err = _err()
    assert rc == 2 and "SCENARIO" in err


def test_unwritable_trace_is_an_io_error(tmp_path):
    rc, err = _err("ideal_sine", "--trace", str(tmp_path / "no" / "dir" / "t.csv"))
    assert rc == 3 and "cannot create trace" in err


def test_asan_ubsan_mil_run_is_clean(tmp_path):
    r, s = run_mil("ideal_sine", "--trace", str(tmp_path / "a.csv"), asan=True)
    assert r.returncode == 0 and r.stderr == ""
    ref = run_mil("ideal_sine")[1]
    assert s["rms_err_rad"] == ref["rms_err_rad"]


def _summary(*args):
    r, s = run_mil(*args)
    return s


def test_record_shows_both_sides(tmp_path):
    """Issue 10: the plant's truth and the firmware's model, under the same keys."""
    s = _summary("ideal_constant", "--set", "plant.mlg_nm=0.5")
    assert s["plant"]["mlg_nm"] == 0.5
    assert s["calibration"]["mlg_nm"] == 0.3549
    assert s["calibration"]["path"] == "firmware/config/paper.ini"
    assert s["plant"]["inertia_kgm2"] == s["calibration"]["inertia_kgm2"] == 0.004572
    assert abs(s["plant"]["mlg_over_inertia_vs_calibration"] - 0.5 / 0.3549) < 1e-12
    assert s["calibration"]["cvn"].startswith("0x") and len(s["calibration"]["cvn"]) == 10
    # the trace header records both as well
    out = tmp_path / "t.csv"
    run_mil("ideal_constant", "--set", "plant.mlg_scale=1.5", "--trace", str(out))
    rec = trace.record(str(out))
    assert rec["plant"]["mlg_nm"] == 1.5 * 0.3549
    assert rec["calibration"]["mlg_nm"] == 0.3549
    assert rec["calibration"]["path"] == "firmware/config/paper.ini"
    assert rec["scenario"] == "scenarios/ideal_constant.ini" and rec["seed"] == 1


def test_tolerances_are_drawn_per_seed():
    a = _summary("ideal_constant", "--set", "plant.mlg_tol_rel=0.2", "--seed", "1")
    b = _summary("ideal_constant", "--set", "plant.mlg_tol_rel=0.2", "--seed", "2")
    a2 = _summary("ideal_constant", "--set", "plant.mlg_tol_rel=0.2", "--seed", "1")
    assert a["plant"]["mlg_nm"] != b["plant"]["mlg_nm"]
    assert a == a2
    for s in (a, b):
        assert abs(s["plant"]["mlg_nm"] / 0.3549 - 1.0) <= 0.2
        assert s["plant"]["params"] == "drawn"
        assert s["calibration"]["mlg_nm"] == 0.3549


def test_calibration_override_and_cli():
    s = _summary("ideal_sine", "--set", "calib.alpha=700")
    assert s["calibration"]["alpha"] == 700
    base = _summary("ideal_sine")
    assert s["calibration"]["cvn"] != base["calibration"]["cvn"]
    assert s["rms_err_pct"] != base["rms_err_pct"]
    lit = _summary("ideal_sine", "--calib", "paper_literal")
    assert lit["calibration"]["path"] == "firmware/config/paper_literal.ini" and lit["fell"]
    p = _summary("ideal_sine", "--calib", os.path.join(ROOT, "firmware", "config", "paper.ini"))
    assert p["rms_err_pct"] == base["rms_err_pct"] and p["calibration"]["cvn"] == base["calibration"]["cvn"]


def test_bad_calibration_input_is_one_line_exit_2(tmp_path):
    cal = tmp_path / "c.ini"
    cal.write_text(open(os.path.join(ROOT, "firmware", "config", "paper.ini")).read()
                   .replace("alpha = 900", "alpha = 9e9"))
    for args, needle in (
            (("--calib", str(cal)), f"{cal}:20: [hosm] alpha: 9e9 is out of range"),
            (("--calib", "nosuch"), "--calib: nosuch: no such calibration"),
            (("--calib", str(tmp_path / "none.ini")), "none.ini: cannot open"),
            (("--set", "calib.nosuch=1"), "calib.nosuch: not a calibration key"),
            (("--set", "controller.alpha=1"), "is the firmware's calibration now")):
        rc, err = _err("ideal_sine", *args)
        assert rc == 2, (args, err)
        assert needle in err and len(err.splitlines()) == 1, (args, err)


def test_many_overrides_are_all_kept():
    """The 64th and later --set used to overwrite the last slot (-s 5 ran seed 1)."""
    sets = []
    for k in range(70):
        sets += ["--set", f"noise.seed={k}"]
    s = _summary("ideal_noise", "-d", "0.5", *sets, "-s", "5")
    assert s["seed"] == 5
    s = _summary("ideal_noise", "-d", "0.5", "-s", "5", *sets)
    assert s["seed"] == 69


def test_dump_reads_back_as_the_same_run(tmp_path):
    r = subprocess.run([mil_path(), "ideal_sine", "--set", "plant.mlg_tol_rel=0.1",
                        "--set", "noise.seed=4", "--dump"], capture_output=True, text=True, cwd=ROOT)
    assert r.returncode == 0 and r.stderr == "", r.stderr
    # the calibration is named by absolute path: the dump reads back from anywhere
    assert f"calibration = {ROOT}/firmware/config/paper.ini\n" in r.stdout
    scn = tmp_path / "dumped.ini"
    scn.write_text(r.stdout)
    a = _summary("ideal_sine", "--set", "plant.mlg_tol_rel=0.1", "--set", "noise.seed=4")
    b = subprocess.run([mil_path(), str(scn), "-q", "-j", "-", "-D", os.path.join(ROOT, "scenarios")],
                       capture_output=True, text=True, cwd=str(tmp_path))
    assert b.returncode == 0, b.stderr
    b = json.loads(b.stdout)
    for k in ("plant", "rms_err_rad", "max_abs_wheel_speed_rad_s", "seed"):
        assert a[k] == b[k], k
    # --calib is what the dump names; calibration overrides are said to be lost
    r = subprocess.run([mil_path(), "ideal_sine", "--calib", "paper_literal", "--dump"],
                       capture_output=True, text=True, cwd=ROOT)
    assert r.returncode == 0 and "/firmware/config/paper_literal.ini\n" in r.stdout
    r = subprocess.run([mil_path(), "ideal_sine", "--set", "calib.alpha=700", "--dump"],
                       capture_output=True, text=True, cwd=ROOT)
    assert r.returncode == 0 and "--dump-calib" in r.stderr
    rc = subprocess.run([mil_path(), "ideal_sine", "--set", "calib.alpha=700", "--dump-calib"],
                        capture_output=True, text=True, cwd=ROOT)
    assert rc.returncode == 0 and "[hosm]\nalpha = 700\n" in rc.stdout


def test_every_shorthand_is_checked():
    """--seed abc --seed 5 used to run: both entries shared one buffer."""
    for args in (("--seed", "abc", "--seed", "5"), ("--duration", "-1", "--duration", "2")):
        rc, err = _err("ideal_constant", "-q", *args)
        assert rc == 2 and ("abc" in err or "-1" in err), (args, err)


def test_json_to_stdout_is_json_alone():
    r = subprocess.run([mil_path(), "ideal_constant", "--set", "plant.mlg_nm=0.5", "-j", "-"],
                       capture_output=True, text=True, cwd=ROOT)
    assert r.returncode == 0, r.stderr
    assert json.loads(r.stdout)["plant"]["mlg_nm"] == 0.5
    rc, err = _err("ideal_constant", "-j", "-", "-o", "-")
    assert rc == 2 and "cannot both" in err


def test_a_tolerance_leaves_the_noise_alone(tmp_path):
    """docs/plant.md: the tolerance draws use a stream of their own, so the
    measurement noise (y - theta1, quantised to 1e-8 rad) is the same sequence."""
    a, b = tmp_path / "a.csv", tmp_path / "b.csv"
    run_mil("ideal_noise", "--trace", str(a))
    run_mil("ideal_noise", "--trace", str(b), "--set", "plant.mlg_tol_rel=0.2",
            "--set", "plant.inertia_tol_rel=0.1")
    da, db = trace.load(str(a)), trace.load(str(b))
    assert trace.record(str(a))["plant"]["mlg_nm"] != trace.record(str(b))["plant"]["mlg_nm"]
    assert abs(da["theta1"] - db["theta1"]).max() > 1e-4  # another plant, another motion
    assert abs((da["y"] - da["theta1"]) - (db["y"] - db["theta1"])).max() < 2e-8


def test_json_to_stdout_reports_write_errors():
    if not os.path.exists("/dev/full"):
        return
    r = subprocess.run([mil_path(), "ideal_nominal", "-q", "-d", "0.5", "-j", "-"],
                       stdout=open("/dev/full", "w"), stderr=subprocess.PIPE, text=True, cwd=ROOT)
    assert r.returncode == 3 and "write failed" in r.stderr


def test_odd_paths_keep_json_valid_and_the_trace_readable(tmp_path):
    """A scenario path with a quote, a backslash, a blank and a newline: the JSON
    is valid and names it exactly; the trace's record line stays one line."""
    d = tmp_path / 'we"ird\\ dir'
    d.mkdir()
    scn = d / "a\nb.ini"
    scn.write_text(open(os.path.join(ROOT, "scenarios", "ideal_nominal.ini")).read())
    out = tmp_path / "t.csv"
    r = subprocess.run([mil_path(), str(scn), "-q", "-d", "0.5", "--trace", str(out), "-j", "-"],
                       capture_output=True, text=True, cwd=ROOT)
    assert r.returncode == 0, r.stderr
    assert json.loads(r.stdout)["scenario"] == str(scn)
    assert len(trace.load(str(out))) == 100
    assert trace.record(str(out))["plant"]["mlg_nm"] == 0.3549


def test_run_size_guard(tmp_path):
    """A mistyped period or duration is refused before it runs for hours or
    writes gigabytes (issue 14: te_s 1e-4 s x 3600 s x 1000 sub-steps ran ~75
    minutes and wrote ~8 GB): one line, exit 2, nothing written, fast; and
    iwip-sim refuses it before it opens the bus."""
    import time
    huge = ["--set", "calib.te_s=1e-4", "-d", "3600", "--set", "run.plant_substeps=1000",
            "--set", "calib.diff_substeps=1000"]
    t = time.time()
    r, _ = run_mil("paper_nominal", *huge, check=False)
    assert r.returncode == 2 and time.time() - t < 5
    assert len(r.stderr.strip().splitlines()) == 1
    assert "run too large" in r.stderr and "7.2e+10 evaluations" in r.stderr
    assert "--allow-long" in r.stderr
    out = tmp_path / "big.csv"
    r, _ = run_mil("paper_nominal", "-d", "3600", "--set", "calib.te_s=1e-3", "-o", str(out),
                   check=False)
    assert r.returncode == 2 and "trace too large: 3600000 rows" in r.stderr, r.stderr
    assert not out.exists() and not (tmp_path / "big.csv.part").exists()
    # the same duration without a trace is within the work bound; the flag is accepted
    r, s = run_mil("paper_nominal", "-d", "20", "--allow-long")
    assert s["steps"] == 4000
    sim = os.path.join(os.path.dirname(mil_path()), "iwip-sim")
    if os.path.exists(sim):
        r = subprocess.run([sim, "paper_nominal", *huge, "-i", "nosuchcan0"], cwd=ROOT,
                           capture_output=True, text=True, timeout=30)
        assert r.returncode == 2 and "run too large" in r.stderr, r.stderr
