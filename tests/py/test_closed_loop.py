"""Closed-loop targets, asserted on measured MIL behaviour.

The realistic plant (issue 11): set B with its motor on a current-mode drive,
encoders, bearing friction; calibration cubli. Over 1000 seeds each (200 for
the 60 s one), exactly the issue's acceptance:

| scenario            | falls | RMS after 3 s, worst | wheel       | torque   | at a limit |
| paper_nominal       | 0     | <= 0.5 %             | <= 80 % lim | <= limit | <= 5 %     |
| paper_noise         | 0     | <= 4.7 %             | same        | same     | same       |
| paper_constant      | 0     | <= 4.7 %             | same        | same     | same       |
| paper_sine          | 0     | <= 11 %              | same        | same     | same       |
| paper_constant_60s  | 0     | (leans: no target)   | same, and |final| <= 10 % of the limit |

and the ideal plant of the paper (set A, ideal torque source, calibration
paper: the ideal_* scenarios) keeps the targets of issue 2 on 20 seeds.
"""
import pytest

from conftest import run_many, run_mil

REALISTIC = {"paper_nominal": 0.5, "paper_noise": 4.7, "paper_constant": 4.7, "paper_sine": 11.0}
IDEAL = {"ideal_noise": 5.0, "ideal_constant": 5.0, "ideal_sine": 10.0}


def _seeds(scenario):
    return [1] if scenario.endswith("nominal") else range(1, 1001)


def _limits_hold(res):
    """The actuator's limits: the wheel within 80 % of its no-load speed, the
    torque within the drive's, at most 5 % of the run at a current or voltage
    limit. Returns the offending runs."""
    bad = []
    for s in res:
        if (s["max_abs_wheel_speed_rad_s"] > 0.8 * s["wheel_speed_limit_rad_s"]
                or s["max_abs_torque_nm"] > s["torque_limit_nm"]
                or s["saturated_s"] > 0.05 * s["duration_s"]):
            bad.append((s["seed"], s["max_abs_wheel_speed_rad_s"], s["max_abs_torque_nm"],
                        s["saturated_s"]))
    return bad


@pytest.mark.parametrize("scenario", list(REALISTIC))
def test_realistic_acceptance_1000_seeds(scenario):
    res = run_many([(scenario, "--seed", str(k)) for k in _seeds(scenario)])
    assert all(s["actuator"] == "current" and s["plant"]["params"] == "B" for s in res)
    falls = [s["seed"] for s in res if s["fell"]]
    assert falls == [], f"{scenario}: fell with seeds {falls}"
    worst = max(res, key=lambda s: s["rms_err_pct"])
    assert worst["rms_err_pct"] <= REALISTIC[scenario], (
        f"{scenario}: seed {worst['seed']} RMS {worst['rms_err_pct']:.3f} % > "
        f"{REALISTIC[scenario]} %")
    assert _limits_hold(res) == []


def test_constant_60s_leans_the_wheel_back():
    """Only leaning keeps the wheel bounded: the physics alone asks more than 80 % of
    the wheel's limit (required_wheel_speed_rad_s), the firmware stays within it and
    ends within 10 % of it, on 200 seeds."""
    res = run_many([("paper_constant_60s", "--seed", str(k)) for k in range(1, 201)])
    assert all(s["steps"] == 12000 for s in res)
    assert [s["seed"] for s in res if s["fell"]] == []
    assert all(s["required_wheel_speed_rad_s"] > 0.8 * s["wheel_speed_limit_rad_s"]
               for s in res)
    assert _limits_hold(res) == []
    worst = max(abs(s["final_wheel_speed_rad_s"]) / s["wheel_speed_limit_rad_s"] for s in res)
    assert worst <= 0.10, f"|final wheel speed| {100 * worst:.1f} % of the limit"


def test_without_the_momentum_loop_the_wheel_runs_away():
    """The same run with the loop off: the wheel reaches the firmware's speed trip
    (600 rad/s) and the pendulum falls; with it, a fraction of that."""
    _, off = run_mil("paper_constant_60s", "--set", "calib.omega_n_rad_s=0")
    _, on = run_mil("paper_constant_60s")
    assert off["fell"] and off["max_abs_wheel_speed_rad_s"] >= 600.0
    assert not on["fell"] and on["max_abs_wheel_speed_rad_s"] < 0.5 * 600.0


def test_the_loop_does_not_lean_without_a_sustained_perturbation():
    """paper_nominal never engages the loop (lean 0 throughout); engaged from the
    start it would cost tracking (docs/design.md "When")."""
    _, s = run_mil("paper_nominal")
    _, eager = run_mil("paper_nominal", "--set", "calib.engage_rad_s=0")
    assert s["rms_err_pct"] <= 0.5 and eager["rms_err_pct"] > 4 * s["rms_err_pct"]


def test_model_wrong_by_20_percent_mostly_stays_up():
    """paper_tolerance: mlg, I, i2 within +-20 %, Kt within 10 %, R within 20 % of the
    model, 200 seeds. The docs claim falls in under 3 % of seeds (16 of 1000 measured),
    each one at the drive's current limit with the true mlg well above the model
    (docs/design.md "What is still weak"); and the draws really differ."""
    res = run_many([("paper_tolerance", "--seed", str(k)) for k in range(1, 201)])
    falls = [s for s in res if s["fell"]]
    assert len(falls) < 0.03 * len(res), [s["seed"] for s in falls]
    for s in falls:  # only where the motor is short of what that plant needs
        assert s["plant"]["mlg_nm"] > 1.1 * 0.478 and s["saturated_s"] > 0.0, s["plant"]
    ratios = [s["plant"]["mlg_over_inertia_vs_calibration"] for s in res]
    assert min(ratios) < 0.85 and max(ratios) > 1.15, ratios
    kts = [s["plant"]["kt_nm_per_a"] for s in res]
    assert min(kts) < 0.036 * 0.95 and max(kts) > 0.036 * 1.05
    assert all(s["calibration"]["mlg_nm"] == 0.478 for s in res)


@pytest.mark.parametrize("scale", [0.5, 0.8])
def test_model_error_block_stays_up(scale):
    """The model-error block of make table (paper_constant, the true mlg/I at x of
    the calibration's): no fall on 20 seeds with gravity weaker than modelled."""
    res = run_many([("paper_constant", "--set", f"plant.mlg_scale={scale}", "--seed", str(k))
                    for k in range(1, 21)])
    assert [s["seed"] for s in res if s["fell"]] == []
    assert all(abs(s["plant"]["mlg_over_inertia_vs_calibration"] - scale) < 1e-12 for s in res)


@pytest.mark.parametrize("scale,rms_max", [(1.25, 5.0), (1.5, 6.0), (2.0, 8.0)])
def test_stronger_gravity_stays_up(scale, rms_max):
    """Gravity stronger than modelled (the true mlg/I at x1.25 .. x2 of the
    calibration's), on the realistic plant with its torque limit: the implicit QC
    step of cubli.ini stays up on 20 seeds with a worst RMS within the bound
    (make compare, 100 seeds: 4.16, 4.81, 7.02 %; the explicit law fell in 16 %,
    100 % and 100 % of the runs).  The ideal block (set A, paper.ini: the paper's
    explicit law, not retuned) stays up at x1.25 only."""
    res = run_many([("paper_constant", "--set", f"plant.mlg_scale={scale}", "--seed", str(k))
                    for k in range(1, 21)])
    assert [s["seed"] for s in res if s["fell"]] == []
    worst = max(s["rms_err_pct"] for s in res)
    assert worst < rms_max, worst
    if scale == 1.25:
        ideal = run_many([("ideal_constant", "--set", f"plant.mlg_scale={scale}", "--seed",
                           str(k)) for k in range(1, 21)])
        assert [s["seed"] for s in ideal if s["fell"]] == []


def test_ideal_nominal_tracks_within_half_percent():
    _, s = run_mil("ideal_nominal")
    assert not s["fell"] and s["actuator"] == "ideal"
    assert s["rms_err_pct"] <= 0.5, s


@pytest.mark.parametrize("scenario", sorted(IDEAL))
def test_ideal_scenarios_20_seeds(scenario):
    res = run_many([(scenario, "--seed", str(k)) for k in range(1, 21)])
    assert [s["seed"] for s in res if s["fell"]] == []
    worst = max(res, key=lambda s: s["rms_err_pct"])
    assert worst["rms_err_pct"] <= IDEAL[scenario], (scenario, worst["seed"],
                                                     worst["rms_err_pct"])
    # the ideal drive: no limits, and the wheel far past any real motor's
    assert all(s["torque_limit_nm"] is None and s["wheel_speed_limit_rad_s"] is None
               for s in res)
    assert max(s["max_abs_wheel_speed_rad_s"] for s in res) > 1000.0


def test_noise_is_seeded_and_matters():
    a = run_mil("paper_noise", "--seed", "3")[1]
    b = run_mil("paper_noise", "--seed", "3")[1]
    c = run_mil("paper_noise", "--seed", "4")[1]
    assert a == b
    assert a["rms_err_rad"] != c["rms_err_rad"]


def test_paper_literal_falls():
    """The paper's own gain |alpha| = 2 cannot hold set A's pendulum (README)."""
    _, s = run_mil("paper_literal")
    assert s["fell"] and s["fall_time_s"] < 1.0, s


def test_perturbation_is_applied_and_rejected():
    """The constant C1 really acts: rejecting it spins the wheel up far more than the
    same run without it, and the pendulum still tracks."""
    with_c1 = run_mil("paper_constant", "--set", "noise.std_rel=0")[1]
    without = run_mil("paper_constant", "--set", "noise.std_rel=0",
                      "--set", "perturbation.value_nm=0")[1]
    assert not with_c1["fell"] and with_c1["rms_err_pct"] <= 1.0
    assert with_c1["max_abs_wheel_speed_rad_s"] > without["max_abs_wheel_speed_rad_s"] * 1.2


@pytest.mark.parametrize("arith", ["float", "fixed"])
def test_reference_does_not_freeze_in_long_runs(arith):
    """Issue 14: the float reference froze once |w t| > 8192 rad (fm_sincosf's
    range): with a 0.5 s period, at 652 s, and the error grew to 124 % of the
    amplitude by 700 s.  Both cores keep the phase in turns now: the last 100 s
    track as the first."""
    args = ["--set", "calib.period_s=0.5", "--set", f"calib.arithmetic={arith}"]
    _, short = run_mil("paper_nominal", *args, "-d", "100")
    _, long = run_mil("paper_nominal", *args, "-d", "700")
    assert not long["fell"]
    assert long["max_err_pct"] < 1.5 * short["max_err_pct"] + 0.5, (short, long)
    assert long["rms_err_pct"] < 1.2 * short["rms_err_pct"] + 0.1
