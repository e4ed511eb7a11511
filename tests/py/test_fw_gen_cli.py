"""iwip-fw and gen_calib as a user meets them, without a CAN bus: every error
before the bus is opened is one line and exit 2; a good calibration gets as
far as the bus (exit 3 here: no such interface)."""
import os
import subprocess

import pytest

from conftest import BUILD, ROOT

NO_IF = "nosuchif0"


def _run(prog, *args, cwd=ROOT):
    r = subprocess.run([os.path.join(BUILD, prog), *args], capture_output=True, text=True, cwd=cwd,
                       timeout=30)
    return r.returncode, r.stdout, r.stderr.strip()


def test_fw_help():
    rc, out, _ = _run("iwip-fw", "--help")
    assert rc == 0 and "usage: iwip-fw" in out and "--calib" in out


@pytest.mark.parametrize("args, needle", [
    (("paper_sine", "--set", "plant.mlg_nm=1"), "takes only calib.KEY=VALUE"),
    (("paper_sine", "--set", "calib.alpha=abc"), "--set: [hosm] alpha: expected a number"),
    (("paper_sine", "--set", "calib.nosuch=1"), "calib.nosuch: not a calibration key"),
    (("--calib", "nosuch"), "--calib: nosuch: no such calibration"),
    (("--calib", "paper", "/nonexistent/x.ini"), "/nonexistent/x.ini: cannot open"),
    (("nosuch_scenario",), "nosuch_scenario: no such scenario"),
    (("paper_sine", "--set", "firmware.calibration=nosuch"),
     "--set: [firmware] calibration: nosuch: no such calibration"),
    ((), "expected a SCENARIO or --calib"),
    (("paper_sine", "--mode", "fast"), "--mode: 'fast' is not lockstep or realtime"),
])
def test_fw_errors_before_the_bus(args, needle):
    rc, _, err = _run("iwip-fw", *args, "-i", NO_IF)
    assert rc == 2, (args, err)
    assert needle in err and len(err.splitlines()) == 1, (args, err)


def test_fw_reaches_the_bus_with_a_good_calibration():
    for args in (("paper_sine",), ("--calib", "paper"), ("paper_sine", "--calib", "paper_literal"),
                 ("paper_sine", "--set", "firmware.calibration=paper_literal")):
        rc, _, err = _run("iwip-fw", *args, "-i", NO_IF)
        assert rc == 3 and NO_IF in err, (args, err)


def test_fw_scenario_calibration_is_relative_to_the_scenario(tmp_path):
    (tmp_path / "cal").mkdir()
    (tmp_path / "cal" / "mine.ini").write_text(
        open(os.path.join(ROOT, "firmware", "config", "paper.ini")).read())
    scn = tmp_path / "s.ini"
    scn.write_text("[firmware]\ncalibration = cal/mine.ini\n[run]\nduration_s = 1\n")
    rc, _, err = _run("iwip-fw", str(scn), "-i", NO_IF, cwd=ROOT)
    assert rc == 3, err
    scn.write_text("[firmware]\ncalibration = cal/none.ini\n")
    rc, _, err = _run("iwip-fw", str(scn), "-i", NO_IF, cwd=ROOT)
    assert rc == 2 and f"{scn}:2: [firmware] calibration:" in err and "none.ini" in err, err


def test_gen_calib_errors_are_one_line():
    for args, needle in ((("paper", "alpha"), "expected calib.KEY=VALUE"),
                         (("paper", "nosuch=1"), "calib.nosuch: not a calibration key"),
                         (("paper", "calib.alpha=2e6"), "[hosm] alpha: 2e6 is out of range"),
                         (("paper", "te_s=0.0012345"), "not a whole number of microseconds"),
                         (("nosuch",), "nosuch: no such calibration"),
                         (("--cvn", "--canonical", "paper"), "usage: gen_calib"),
                         (("paper", "--cvn"), "usage: gen_calib")):
        rc, _, err = _run("gen_calib", *args)
        assert rc == 2, (args, err)
        assert needle in err, (args, err)


def test_gen_calib_overrides_take_both_forms():
    a = _run("gen_calib", "--cvn", "paper", "alpha=700")
    b = _run("gen_calib", "--cvn", "paper", "calib.alpha=700")
    c = _run("gen_calib", "--cvn", "paper")
    assert a[0] == b[0] == c[0] == 0
    assert a[1] == b[1] != c[1]
