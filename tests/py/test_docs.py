"""The docs' key tables are the programs' own (tools/docs_tables.py): a key
added to CALIB_FIELDS or SCENARIO_FIELDS without `make docs-tables` fails here."""
import os
import subprocess
import sys

from conftest import BUILD, ROOT


def test_key_tables_are_current():
    r = subprocess.run([sys.executable, os.path.join(ROOT, "tools", "docs_tables.py"), "--build",
                        BUILD, "--check"], capture_output=True, text=True, cwd=ROOT)
    assert r.returncode == 0, r.stderr


def test_every_calibration_key_is_documented_once():
    table = subprocess.run([os.path.join(BUILD, "gen_calib"), "--doc"], capture_output=True,
                           text=True, check=True).stdout
    keys = [line.split("|")[2].strip() for line in table.splitlines()[2:]]
    assert len(keys) == len(set(keys)) > 30
    for k in ("alpha", "mlg_nm", "inertia_kgm2", "wheel_inertia_kgm2", "te_s", "arithmetic",
              "enc_timeout_periods"):
        assert k in keys
    doc = open(os.path.join(ROOT, "docs", "calibration.md")).read()
    assert all(f"| {k} |" in doc for k in keys)
