"""Closed-loop targets of issue 2, asserted on measured MIL behaviour.

| scenario       | falls   | RMS error after 3 s, % of amplitude |
| paper_nominal  | 0       | <= 0.5 |
| paper_noise    | 0 of 20 | <= 5   |
| paper_constant | 0 of 20 | <= 5   |
| paper_sine     | 0 of 20 | <= 10  |
and the same scenarios run for 60 s do not fall.
"""
import pytest

from conftest import run_many, run_mil

SEEDS = range(1, 21)
TARGETS = {"paper_noise": 5.0, "paper_constant": 5.0, "paper_sine": 10.0}


def test_nominal_tracks_within_half_percent():
    _, s = run_mil("paper_nominal")
    assert not s["fell"]
    assert s["rms_err_pct"] <= 0.5, s


@pytest.mark.parametrize("scenario", sorted(TARGETS))
def test_noisy_scenarios_20_seeds(scenario):
    res = run_many([(scenario, "--seed", str(k)) for k in SEEDS])
    falls = [s["seed"] for s in res if s["fell"]]
    worst = max(res, key=lambda s: s["rms_err_pct"])
    assert falls == [], f"{scenario}: fell with seeds {falls}"
    assert worst["rms_err_pct"] <= TARGETS[scenario], (
        f"{scenario}: seed {worst['seed']} RMS {worst['rms_err_pct']:.3f} % > {TARGETS[scenario]} %")


@pytest.mark.parametrize("scenario", ["paper_nominal"] + sorted(TARGETS))
def test_60_seconds_never_falls(scenario):
    seeds = [1] if scenario == "paper_nominal" else SEEDS
    res = run_many([(scenario, "--duration", "60", "--seed", str(k)) for k in seeds])
    assert [s["seed"] for s in res if s["fell"]] == []
    assert all(s["steps"] == 12000 for s in res)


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
    assert with_c1["max_wheel_speed_rad_s"] > without["max_wheel_speed_rad_s"] * 1.2


def test_model_wrong_by_20_percent_stays_up():
    """paper_tolerance: the plant's mlg, I, i2 drawn within +-20 % of the model per seed
    (README "Results"): no fall over 20 seeds, and the draws really differ."""
    res = run_many([("paper_tolerance", "--seed", str(k)) for k in SEEDS])
    assert [s["seed"] for s in res if s["fell"]] == []
    ratios = [s["plant"]["mlg_over_inertia_vs_calibration"] for s in res]
    assert min(ratios) < 0.85 and max(ratios) > 1.15, ratios
    assert all(s["calibration"]["mlg_nm"] == 0.3549 for s in res)


@pytest.mark.parametrize("scale", [0.8, 1.25])
def test_model_error_block_stays_up_where_it_does_today(scale):
    """The model-error block of make table: with the true mlg/I at x0.8 and x1.25 of the
    calibration's the loop holds on 20 seeds (at x1.5 and x2 it falls: README, no target)."""
    res = run_many([("paper_constant", "--set", f"plant.mlg_scale={scale}", "--seed", str(k))
                    for k in SEEDS])
    assert [s["seed"] for s in res if s["fell"]] == []
    assert all(abs(s["plant"]["mlg_over_inertia_vs_calibration"] - scale) < 1e-12 for s in res)
