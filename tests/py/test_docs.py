"""The docs hold together: the key tables are the programs' own (tools/docs_tables.py: a key
added to CALIB_FIELDS or SCENARIO_FIELDS without `make docs-tables` fails here), every relative
link and every `make` target named in a Markdown file exists, the README stays short, and the
deterministic tables of docs/results.md are what their commands give now (tools/results.py:
a change that moves a figure without `make results` fails here)."""
import importlib.util
import os
import re
import shutil
import subprocess
import sys

import pytest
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


# --- links, make targets, the stale-results check --------------------------------------------------

def doc_files():
    """Every Markdown file in the repository (tracked, or on disk outside build/)."""
    try:
        out = subprocess.run(["git", "ls-files", "-co", "--exclude-standard", "*.md"], cwd=ROOT,
                             capture_output=True, text=True, check=True).stdout.split()
    except (OSError, subprocess.CalledProcessError):
        out = [os.path.relpath(os.path.join(d, f), ROOT) for d, _, fs in os.walk(ROOT)
               for f in fs if f.endswith(".md")]
    return sorted(f for f in out
                  if not f.startswith(("build/", ".")) and os.path.exists(os.path.join(ROOT, f)))


def slug(heading):
    """GitHub's anchor for a heading."""
    h = heading.strip().lower().replace("`", "")
    h = re.sub(r"[^\w\- ]", "", h)
    return h.replace(" ", "-")


def anchors(path):
    text = open(path, encoding="utf-8").read()
    text = re.sub(r"^```.*?^```", "", text, flags=re.M | re.S)
    seen, out = {}, set()
    for m in re.finditer(r"^#+ (.+)$", text, re.M):
        s = slug(m.group(1))
        n = seen.get(s, 0)
        seen[s] = n + 1
        out.add(s if n == 0 else f"{s}-{n}")
    return out


LINK = re.compile(r"\[[^\]]*\]\(([^)\s]+)\)")


def test_every_relative_link_resolves():
    files = doc_files()
    assert "README.md" in files and "docs/results.md" in files
    bad = []
    for rel in files:
        text = open(os.path.join(ROOT, rel), encoding="utf-8").read()
        for m in LINK.finditer(text):
            target = m.group(1)
            if re.match(r"[a-z]+:", target):
                continue  # http:, https:, mailto:
            path, _, frag = target.partition("#")
            full = os.path.normpath(os.path.join(ROOT, os.path.dirname(rel), path)) if path \
                else os.path.join(ROOT, rel)
            if not os.path.exists(full):
                bad.append(f"{rel}: {target}: no such file")
            elif frag and full.endswith(".md") and frag not in anchors(full):
                bad.append(f"{rel}: {target}: no heading '#{frag}' in {os.path.relpath(full, ROOT)}")
    assert not bad, "\n".join(bad)


def make_targets():
    r = subprocess.run(["make", "-pRrq", "-f", "Makefile", ":"], cwd=ROOT, capture_output=True, text=True)
    return {m.group(1) for m in re.finditer(r"^([A-Za-z0-9][^\s:=#%]*):(?!=)", r.stdout, re.M)}


def test_every_make_target_named_in_the_docs_exists():
    targets = make_targets()
    assert {"demo", "test", "results", "mil", "sil", "pil", "cross"} <= targets
    bad = []
    for rel in doc_files():
        text = open(os.path.join(ROOT, rel), encoding="utf-8").read()
        code = re.findall(r"`([^`\n]+)`", text) + re.findall(r"^(?: {4}|\t)(.*)$", text, re.M)
        for span in code:
            for t in re.findall(r"(?:^|[\s(;&|])make ([a-z][\w-]*)", span):
                if t not in targets:
                    bad.append(f"{rel}: make {t}")
    assert not bad, "not a make target:\n" + "\n".join(sorted(set(bad)))


def test_the_readme_is_short_and_keeps_the_two_commands():
    text = open(os.path.join(ROOT, "README.md"), encoding="utf-8").read()
    assert len(text.splitlines()) <= 200
    assert "    make demo " in text and "    make test " in text


def test_no_file_refers_outside_the_repository():
    pattern = "\\.\\./" + "shared"
    r = subprocess.run(["git", "grep", "-n", pattern], cwd=ROOT, capture_output=True, text=True)
    if r.returncode not in (0, 1):
        pytest.skip("not a git checkout")
    assert r.returncode == 1, r.stdout


def results_check(*blocks):
    return subprocess.run([sys.executable, os.path.join(ROOT, "tools", "results.py"), "--build", BUILD,
                           "--check", *blocks], capture_output=True, text=True, cwd=ROOT, timeout=600)


def test_the_committed_mil_results_are_current():
    """docs/results.md's MIL tables are what build/mil gives now (make results rewrites them)."""
    r = results_check("mil-float", "mil-fixed")
    assert r.returncode == 0, r.stderr


CROSS_NEEDS = ["m4f/pil_f32.elf", "m4f/pil_f32_powf.elf", "m0/pil_q31.elf", "m3/pil_q31.elf",
               "host/pil_f32", "host/pil_f32_powf", "host/pil_q31", "m0/fw_q31.elf", "m4f/fw_f32.elf",
               "stm32f4/iwip-fw.elf"]


def test_the_committed_cross_results_are_current():
    """The PIL instruction counts and the footprint in docs/results.md are the images' own
    (they need make cross and make pil's host references: skipped, and said why, without them)."""
    missing = [p for p in CROSS_NEEDS if not os.path.exists(os.path.join(BUILD, "cross", p))]
    if missing:
        pytest.skip(f"needs make cross pil (missing: {', '.join(missing)})")
    r = results_check("pil-icount", "footprint")
    assert r.returncode == 0, r.stderr


def test_the_committed_host_instruction_counts_are_current():
    """callgrind's counts of the law steps in docs/results.md are the build's own."""
    if shutil.which("valgrind") is None:
        pytest.skip("needs valgrind (tools/install-deps.sh installs it)")
    if not os.path.exists(os.path.join(BUILD, "cross", "host", "pil_f32")):
        pytest.skip("needs make pil's host reference build/cross/host/pil_f32")
    r = results_check("host-icount")
    assert r.returncode == 0, r.stderr


def test_a_stale_result_is_caught(tmp_path):
    """--check compares for real: a figure changed in a copy of results.md is reported stale."""
    spec = importlib.util.spec_from_file_location("results", os.path.join(ROOT, "tools", "results.py"))
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    text = open(os.path.join(ROOT, "docs", "results.md"), encoding="utf-8").read()
    block = mod.committed("mil-float", text)
    row = next(line for line in block.splitlines() if line.startswith("| paper_nominal |"))
    assert row in mod.mil_table(BUILD, "float")
    doc = tmp_path / "docs" / "results.md"
    doc.parent.mkdir()
    doc.write_text(text.replace(row, row.replace("| paper_nominal |", "| paper_nominal |  ", 1)))
    r = subprocess.run([sys.executable, os.path.join(ROOT, "tools", "results.py"), "--build", BUILD,
                        "--doc", str(doc), "--check", "mil-float"], capture_output=True, text=True)
    assert r.returncode == 1 and "stale" in r.stderr and "mil-float" in r.stderr, r.stderr
