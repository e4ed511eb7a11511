"""The yardsticks. The LQG (law = lqg, firmware/core/lqg_f32.h): its gains are
the design of its calibration's model (tools/iwip_tools/lqg_design.py), it stays
up and tracks on the realistic plant, under model error too, and it refuses what
it cannot do (the fixed-point core, a PIL vector, a target image). The
super-twisting law (law = sta, sta_f32.h) likewise; and make compare's outputs."""
import json
import os
import subprocess
import sys

import pytest

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
MIL = os.path.join(ROOT, "build", "mil")
ENV = {**os.environ, "PYTHONPATH": os.path.join(ROOT, "tools")}


def design(*args):
    return subprocess.run([sys.executable, "-m", "iwip_tools.lqg_design", *args], cwd=ROOT,
                          env=ENV, capture_output=True, text=True, timeout=120)


def run(scenario, *args, law="lqg"):
    r = subprocess.run([MIL, scenario, "-q", "-j", "-", "--set", f"calib.law={law}", *args],
                       cwd=ROOT, capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stderr
    return json.loads(r.stdout)


@pytest.mark.parametrize("calib", ["cubli", "paper"])
def test_the_shipped_gains_are_the_design_of_the_model(calib):
    r = design(os.path.join("firmware", "config", f"{calib}.ini"), "--check")
    assert r.returncode == 0, r.stderr


def test_a_changed_model_makes_the_gains_stale(tmp_path):
    text = open(os.path.join(ROOT, "firmware", "config", "cubli.ini")).read()
    stale = tmp_path / "stale.ini"
    stale.write_text(text.replace("mlg_nm = 0.478", "mlg_nm = 0.5"))
    assert "mlg_nm = 0.5" in stale.read_text()
    r = design(str(stale), "--check")
    assert r.returncode == 1 and "stale [lqg] gains" in r.stderr
    assert design(str(stale), "--write").returncode == 0
    assert design(str(stale), "--check").returncode == 0


# measured (5 seeds, realistic plant; README "The LQG yardstick"): bounds with margin
BOUNDS = {"paper_nominal": 2.0, "paper_noise": 3.5, "paper_constant": 7.0, "paper_sine": 4.0}


@pytest.mark.parametrize("scenario", sorted(BOUNDS))
def test_lqg_tracks_on_the_realistic_plant(scenario):
    res = [run(scenario, "--seed", str(k)) for k in range(1, 6)]
    assert all(s["calibration"]["law"] == "lqg" and s["actuator"] == "current" for s in res)
    assert [s["seed"] for s in res if s["fell"]] == []
    worst = max(s["rms_err_pct"] for s in res)
    assert worst <= BOUNDS[scenario], (scenario, worst)
    assert all(s["max_abs_torque_nm"] <= s["torque_limit_nm"] * 1.0001 for s in res)


@pytest.mark.parametrize("scale", [0.5, 1.25, 1.5, 2.0])
def test_lqg_stays_up_under_model_error(scale):
    res = [run("paper_constant", "--seed", str(k), "--set", f"plant.mlg_scale={scale}")
           for k in range(1, 4)]
    assert [s["seed"] for s in res if s["fell"]] == [], scale


def test_lqg_keeps_the_wheel_bounded_over_60_s():
    s = run("paper_constant_60s")
    assert not s["fell"]
    assert abs(s["final_wheel_speed_rad_s"]) <= 0.25 * s["wheel_speed_limit_rad_s"], s


def test_what_the_lqg_cannot_do_is_refused(tmp_path):
    r = subprocess.run([MIL, "paper_nominal", "-q", "--set", "calib.law=lqg", "--set",
                        "calib.arithmetic=fixed"], cwd=ROOT, capture_output=True, text=True)
    assert r.returncode == 2 and "float core only" in r.stderr
    r = subprocess.run([MIL, "paper_nominal", "-q", "--set", "calib.law=lqg", "--pil-vec",
                        str(tmp_path / "v.vec")], cwd=ROOT, capture_output=True, text=True)
    assert r.returncode == 2 and "HOSM cores only" in r.stderr
    assert not os.path.exists(tmp_path / "v.vec")
    gen = os.path.join(ROOT, "build", "gen_calib")
    if os.access(gen, os.X_OK):
        r = subprocess.run([gen, "-C", "firmware/config", "cubli", "calib.law=lqg"], cwd=ROOT,
                           capture_output=True, text=True)
        assert r.returncode == 2 and "host only" in r.stderr
    # zero gains: a calibration that names the law without its design
    r = subprocess.run([MIL, "ideal_nominal", "-q", "--calib", "paper_literal", "--set",
                        "calib.law=lqg"], cwd=ROOT, capture_output=True, text=True)
    assert r.returncode == 2 and "needs the [lqg] gains" in r.stderr


# measured (5 seeds, realistic plant; README "The yardsticks"): bounds with margin
# paper_nominal has no noise: its figure is the chattering's, and a change of the
# reference's last bits (issue 14's phase in turns) moved it from 0.76 to 1.01 %
STA_BOUNDS = {"paper_nominal": 1.2, "paper_noise": 7.0, "paper_constant": 7.0, "paper_sine": 7.5}


@pytest.mark.parametrize("scenario", sorted(STA_BOUNDS))
def test_sta_tracks_on_the_realistic_plant(scenario):
    res = [run(scenario, "--seed", str(k), law="sta") for k in range(1, 6)]
    assert all(s["calibration"]["law"] == "sta" for s in res)
    assert [s["seed"] for s in res if s["fell"]] == []
    worst = max(s["rms_err_pct"] for s in res)
    assert worst <= STA_BOUNDS[scenario], (scenario, worst)


@pytest.mark.parametrize("scale", [0.5, 1.25, 1.5])
def test_sta_stays_up_under_model_error(scale):
    res = [run("paper_constant", "--seed", str(k), "--set", f"plant.mlg_scale={scale}", law="sta")
           for k in range(1, 4)]
    assert [s["seed"] for s in res if s["fell"]] == [], scale


def test_sta_refuses_the_fixed_core():
    r = subprocess.run([MIL, "paper_nominal", "-q", "--set", "calib.law=sta", "--set",
                        "calib.arithmetic=fixed"], cwd=ROOT, capture_output=True, text=True)
    assert r.returncode == 2 and "float core only" in r.stderr
    r = subprocess.run([MIL, "paper_nominal", "-q", "--set", "calib.law=sta", "--set",
                        "calib.sta_k1=0"], cwd=ROOT, capture_output=True, text=True)
    assert r.returncode == 2 and "sta_k1" in r.stderr


def test_compare_writes_every_row_of_a_small_sweep(tmp_path):
    """make compare's outputs from a 2-seed version of sweeps/compare.toml."""
    text = open(os.path.join(ROOT, "sweeps", "compare.toml")).read()
    small = tmp_path / "compare.toml"
    small.write_text(text.replace("seeds = 100", "seeds = 2"))
    out = tmp_path / "out"
    r = subprocess.run([sys.executable, "-m", "iwip_tools.compare", "--sweep", str(small),
                        "--out", str(out), "--", "--serial"], cwd=ROOT, env=ENV,
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    rows = json.load(open(out / "compare.json"))
    keys = {"law", "scenario", "model_scale", "seeds", "falls", "rms_pct_median", "rms_pct_p95",
            "rms_pct_max", "tv_u_per_s", "max_abs_torque_nm", "max_abs_wheel_speed_rad_s"}
    assert all(keys <= set(row) for row in rows)
    # 4 scenarios + 5 model errors, per law
    assert sorted((row["law"], row["scenario"], row["model_scale"]) for row in rows) == sorted(
        [(law, s, 1.0) for law in ("hosm", "lqg", "sta")
         for s in ("paper_nominal", "paper_noise", "paper_constant", "paper_sine")]
        + [(law, "paper_constant", x) for law in ("hosm", "lqg", "sta")
           for x in (0.5, 0.8, 1.25, 1.5, 2.0)])
    assert all(row["seeds"] == 2 for row in rows)
    # the rows are the sweep's runs: one by hand
    lqg_sine = next(row for row in rows if row["law"] == "lqg" and row["scenario"] == "paper_sine")
    runs = [json.loads(subprocess.run([MIL, "paper_sine", "-q", "-j", "-", "--seed", str(k),
                                       "--set", "calib.law=lqg"], cwd=ROOT, capture_output=True,
                                      text=True, check=True).stdout) for k in (1, 2)]
    assert lqg_sine["rms_pct_max"] == max(s["rms_err_pct"] for s in runs)
    assert os.path.getsize(out / "compare.png") > 10_000
    assert (out / "compare.md").read_text().count("| paper_constant |") == 18
