"""The build scales (issue 15, docs/build.md): per-object compilation with header
dependencies, so touching one header rebuilds only the objects that include it
(and relinks what they are in), and a new source in a layer's directory is built
without editing a makefile. Checked on a copy of the tree and of its host objects
(modification times kept), with make -q / make -n: nothing is compiled."""
import json
import os
import re
import shutil
import subprocess
import time

import pytest
from conftest import BUILD, ROOT

# what make needs to read the Makefile and build the host programs
TREE = ("Makefile", "firmware", "host_sim", "tests/c", "tests/pil/pil.mk", "tests/fuzz/fuzz.mk",
        "tools/faults.mk", "tools/lint/lint.mk", "tools/results.mk", "fmu")
HEADER = "firmware/core/red_q31.h"
# every host object of firmware/ and host_sim/ is in one of them
PROGRAMS = ("build/mil", "build/iwip-fw", "build/iwip-sim")


def make(cwd, *args):
    return subprocess.run(["make", "--no-print-directory", *args], cwd=cwd, capture_output=True,
                          text=True, timeout=600)


@pytest.fixture(scope="module")
def tree(tmp_path_factory):
    """A copy of the sources and of build/obj/host + build/mil, up to date."""
    for exe in PROGRAMS:
        if not os.path.exists(os.path.join(BUILD, os.path.basename(exe))):
            pytest.fail(f"{BUILD}/{os.path.basename(exe)} is not built (make test-py builds it)")
    top = tmp_path_factory.mktemp("tree")
    for p in TREE:
        src, dst = os.path.join(ROOT, p), top / p
        dst.parent.mkdir(parents=True, exist_ok=True)
        if os.path.isdir(src):
            shutil.copytree(src, dst, ignore=shutil.ignore_patterns("__pycache__"))
        else:
            shutil.copy2(src, dst)
    (top / "build").mkdir()
    shutil.copytree(os.path.join(BUILD, "obj", "host"), top / "build" / "obj" / "host")
    for exe in PROGRAMS:
        shutil.copy2(os.path.join(ROOT, BUILD, os.path.basename(exe)), top / exe)
    # whatever is stale in the real tree is brought up to date here, once
    r = make(top, "-s", *PROGRAMS)
    assert r.returncode == 0, r.stdout + r.stderr
    return top


def compiled(dry_run_output):
    """Objects a make -n would compile."""
    return sorted(m.group(1) for m in re.finditer(r" -c \S+ -o (\S+\.o)\b", dry_run_output))


def includers(top, header):
    """Independent of make: the host sources whose preprocessing reads the header."""
    out = []
    for d in ("firmware", "host_sim"):
        for base, _, files in os.walk(top / d):
            for f in files:
                src = os.path.relpath(os.path.join(base, f), top)
                obj = top / "build" / "obj" / "host" / (src[:-2] + ".o")
                if not f.endswith(".c") or not obj.exists():
                    continue
                r = subprocess.run(["cc", "-std=c99", "-D_DEFAULT_SOURCE", "-Ifirmware/core",
                                    "-Ifirmware/config", "-MM", src], cwd=top, capture_output=True,
                                   text=True, check=True)
                deps = {os.path.normpath(w) for w in r.stdout.replace("\\\n", " ").split()}
                if header in deps:
                    out.append(os.path.relpath(obj, top))
    return sorted(out)


def test_noop_make_is_up_to_date(tree):
    assert make(tree, "-q", *PROGRAMS).returncode == 0


def test_touching_one_header_rebuilds_only_its_dependants(tree):
    later = time.time() + 5
    os.utime(tree / HEADER, (later, later))
    try:
        r = make(tree, "-n", *PROGRAMS)
        assert r.returncode == 0, r.stderr
        rebuilt = compiled(r.stdout)
        expect = includers(tree, HEADER)
        assert "build/obj/host/firmware/core/red_q31.o" in expect  # the oracle sees it
        assert rebuilt == expect, (rebuilt, expect)
        # the plant does not include it: its object stays up to date, and mil relinks
        assert make(tree, "-q", "build/obj/host/host_sim/plant.o").returncode == 0
        assert make(tree, "-q", "build/obj/host/firmware/core/red_q31.o").returncode == 1
        for exe in PROGRAMS:  # each includes an object that includes it
            assert re.search(rf"\s-o {exe}$", r.stdout, re.M), r.stdout[-2000:]
        # and far from everything: most of mil's objects are untouched
        every = sum(1 for _ in (tree / "build" / "obj" / "host").rglob("*.o"))
        assert 0 < len(rebuilt) < every / 2
    finally:
        st = os.stat(tree / "Makefile")
        os.utime(tree / HEADER, (st.st_atime, st.st_mtime))


def test_a_new_source_in_a_layer_directory_is_built(tree):
    new = tree / "firmware" / "app" / "app_probe.c"
    new.write_text("int app_probe(void);\nint app_probe(void) { return 1; }\n")
    try:
        r = make(tree, "-n", "build/mil")
        assert r.returncode == 0, r.stderr
        assert "build/obj/host/firmware/app/app_probe.o" in compiled(r.stdout)
        assert re.search(r"rcs build/obj/host/libapp\.a .*app_probe\.o", r.stdout)
    finally:
        new.unlink()


def test_a_changed_flag_rebuilds_its_variant(tree):
    r = make(tree, "-n", "build/mil", "OPT=-O1 -g")
    assert r.returncode == 0, r.stderr
    assert len(compiled(r.stdout)) > 20 and "-O1 -g" in r.stdout


def test_compile_commands_are_the_commands_make_runs():
    with open(os.path.join(BUILD, "compile_commands.json")) as f:
        db = json.load(f)
    build = os.path.relpath(BUILD, ROOT)
    obj = f"{build}/obj/host/firmware/core/red_q31.o"
    e = next(x for x in db if x["output"] == obj)
    assert e["file"] == "firmware/core/red_q31.c" and e["directory"] == ROOT
    # the command make would run for that object, word for word
    r = subprocess.run(["make", "-n", "-B", "--no-print-directory", f"BUILD={build}", obj], cwd=ROOT,
                       capture_output=True, text=True, timeout=120)
    assert e["command"] in r.stdout.splitlines(), r.stdout[-1500:]
    # a file's first entry is the plain host build's; the Cortex-M objects are
    # there too, with their own flags (what tools/lint/lint.py analyses them with)
    first = next(x for x in db if x["file"] == "firmware/core/ctrl_f32.c")
    assert "/obj/host/" in first["output"] and "-fsanitize" not in first["command"]
    m0 = [x for x in db if "/obj/m0/" in x["output"]]
    assert m0 and all("-mcpu=cortex-m0" in x["command"] for x in m0)
