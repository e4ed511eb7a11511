"""The plant's parameter sets have one source, host_sim/plant_sets.h: the
simulator compiles it, iwip_tools.plant_sets parses it. These tests fail when
the two read different numbers (the run record of every set against the
parsed header, bit for bit), when the parser would skip what it cannot read,
and when a calibration that says it models a set's nominal values does not."""
import configparser
import glob
import re

import pytest
from conftest import ROOT, run_mil

from iwip_tools import plant_sets

# what the run record ("plant" of mil --json) carries of a set under a
# voltage-mode drive: all but the strings and the Coulomb smoothing speed
RECORDED = ("inertia_kgm2", "wheel_inertia_kgm2", "mlg_nm", "kt_nm_per_a", "resistance_ohm",
            "inductance_h", "vbus_v", "current_max_a", "duty_bits", "friction_coulomb_nm",
            "friction_viscous_nms", "friction_drag_nms2")


@pytest.mark.parametrize("sid", ["A", "B"])
def test_the_simulator_runs_the_parsed_values(sid):
    want = plant_sets.load()[sid]
    _, s = run_mil("ideal_nominal", "--set", f"plant.params={sid}", "--set",
                   "plant.actuator=voltage", "--duration", "0.1")
    got = s["plant"]
    assert got["params"] == sid
    for key in RECORDED:
        assert got[key] == want[key], (sid, key, got[key], want[key])  # exact, not approx


def test_every_set_has_every_key():
    sets = plant_sets.load()
    assert list(sets) == ["A", "B"]
    assert set(sets["A"]) == set(sets["B"]) == {"params", "source", "motor_source",
                                                "friction_coulomb_speed_rad_s", *RECORDED}
    assert all(isinstance(s["duty_bits"], int) for s in sets.values())
    assert plant_sets.members()["kt_nm_per_a"] == "motor.kt"


GOOD = """\
#define PLANT_SETS(S) S(A)
#define PLANT_SET_A(X) \\
    X(mlg, mlg_nm, 0.3549) /* a comment */ \\
    X(motor.r, resistance_ohm, 12.0 / 12.1)
"""


def test_the_grammar():
    assert plant_sets.parse(GOOD) == {"A": {"params": "A", "mlg_nm": 0.3549,
                                            "resistance_ohm": 12.0 / 12.1}}


@pytest.mark.parametrize("bad, why", [
    (GOOD.replace("0.3549", "3549"), "expected 'X(member, key, value)'"),  # an int: C would divide ints
    (GOOD.replace("0.3549", "0.3549f"), "expected 'X(member, key, value)'"),
    (GOOD.replace("0.3549", "MLG"), "expected 'X(member, key, value)'"),
    (GOOD.replace("/* a comment */ \\\n", "\\\n    /* a line the parser does not know */ \\\n"),
     "expected 'X(member, key, value)'"),
    (GOOD.replace("resistance_ohm", "mlg_nm"), "mlg_nm given twice"),
    (GOOD.replace("S(A)", "S(A) S(B)"), "PLANT_SETS lists A B"),
    (GOOD.replace("#define PLANT_SETS(S) S(A)\n", ""), "no '#define PLANT_SETS"),
    (GOOD.replace("#define PLANT_SET_A(X) \\", "#define PLANT_SET_A(X)"), "expected '#define PLANT_SETS"),
    (GOOD.rstrip("\n").rsplit("\n", 1)[0], "ends inside its macro"),
    (GOOD + "#define PLANT_SET_B(X) \\\n    X(mlg, mlg_nm, 0.1)\n", "PLANT_SETS lists A"),
    (GOOD.replace("S(A)", "S(A) S(B)") + "#define PLANT_SET_B(X) \\\n    X(mlg, mlg_nm, 0.1)\n",
     "set B: missing resistance_ohm"),
    (GOOD.replace("S(A)", "S(A) S(B)") + "#define PLANT_SET_B(X) \\\n    X(inertia, mlg_nm, 0.1) \\\n"
     "    X(motor.r, resistance_ohm, 1.0)\n", "mlg_nm is inertia here"),
])
def test_the_parser_rejects_what_it_cannot_read(bad, why):
    with pytest.raises(plant_sets.PlantSetsError, match=".*" + why.replace("(", r"\(").replace(")", r"\)")):
        plant_sets.parse(bad, "t.h")


@pytest.mark.parametrize("calib, sid", [("paper", "A"), ("paper_literal", "A"), ("cubli", "B")])
def test_a_calibration_made_for_a_set_models_its_nominal_values(calib, sid):
    """The firmware's model is its own (a calibration may be wrong on purpose:
    --set plant.mlg_scale), but these three say they were made for a set's
    nominal values: the pair is checked instead of trusted."""
    ini = configparser.ConfigParser(inline_comment_prefixes=(";",))
    ini.read(f"{ROOT}/firmware/config/{calib}.ini")
    want = plant_sets.load()[sid]
    for key in ("inertia_kgm2", "wheel_inertia_kgm2", "mlg_nm"):
        assert float(ini["model"][key]) == want[key], (calib, key)


def _num(cell: str) -> float | None:
    """The leading number of a docs table cell ('0.992 (the stall current)' -> 0.992),
    None where the cell gives none ('not given')."""
    m = re.match(r"\s*([-+]?\d+(?:\.\d*)?(?:e[-+]?\d+)?)", cell)
    return float(m.group(1)) if m else None


def _tables(head: str):
    """Rows (set id -> cells) of every Markdown table in docs/ whose header starts with head."""
    for path in sorted(glob.glob(f"{ROOT}/docs/*.md")):
        lines = open(path, encoding="utf-8").read().splitlines()
        for i, line in enumerate(lines):
            if line.startswith(head):
                rows = {}
                for row in lines[i + 2:]:
                    if not row.startswith("|"):
                        break
                    cells = [c.strip() for c in row.strip("|").split("|")]
                    rows[cells[0].split()[0]] = cells
                yield path, rows


def test_the_docs_tables_give_the_header_values():
    """docs/ shows the sets as tables written by hand: their numbers must be the
    header's (a value changed in plant_sets.h and not in the docs fails here)."""
    sets = plant_sets.load()
    found = 0
    for path, rows in _tables("| set | source | I [kg m²] | i2 [kg m²] | mlg [N m] |"):
        found += 1
        for sid, cells in rows.items():
            for col, key in ((2, "inertia_kgm2"), (3, "wheel_inertia_kgm2"), (4, "mlg_nm")):
                assert _num(cells[col]) == sets[sid][key], (path, sid, key, cells[col])
    for path, rows in _tables("| set | motor | Kt [N m/A] | R [Ohm] | L [mH] | vbus [V] |"):
        found += 1
        for sid, cells in rows.items():
            want = sets[sid]
            assert _num(cells[2]) == want["kt_nm_per_a"], (path, sid, cells[2])
            assert _num(cells[3]) == want["resistance_ohm"], (path, sid, cells[3])
            assert (_num(cells[4]) or 0.0) * 1e-3 == pytest.approx(want["inductance_h"], rel=1e-12)
            assert _num(cells[5]) == want["vbus_v"], (path, sid, cells[5])
            assert _num(cells[6]) == pytest.approx(want["current_max_a"], abs=5e-4), (path, sid)
            assert _num(cells[7]) == want["duty_bits"], (path, sid, cells[7])
            bare = re.sub(r"\([^)]*\)", "", cells[8])  # the numbers, not the notes on them
            fr = [_num(c) for c in bare.split(",")] if _num(bare) is not None else [0.0] * 3
            assert fr == [want["friction_coulomb_nm"], want["friction_viscous_nms"],
                          want["friction_drag_nms2"]], (path, sid, cells[8])
    assert found >= 2, "the parameter-set tables left docs/: point this test at their new place"
