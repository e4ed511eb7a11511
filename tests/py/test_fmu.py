"""The FMUs of `make fmu` (docs/fmu.md), through fmpy as an importer sees them:
fmpy's validation, the archive's layout, the parameters against the field
lists, the co-simulation of the two against MIL (byte for byte), fmpy's own
simulate_fmu with its default settings, and every kind of misuse getting
fmi2Error and a message, never a crash."""
import configparser
import json
import os
import re
import subprocess
import sys
import zipfile
import xml.etree.ElementTree as ET

import pytest

from conftest import BUILD, ROOT, run_mil

fmpy = pytest.importorskip("fmpy")
from fmpy import read_model_description, simulate_fmu  # noqa: E402
from fmpy.fmi1 import FMICallException  # noqa: E402
from fmpy.validation import validate_fmu  # noqa: E402

sys.path.insert(0, os.path.join(ROOT, "tools"))
from iwip_tools import fmu as cosim  # noqa: E402

CTL = os.path.join(BUILD, "fmu", "iwip_controller.fmu")
PLANT = os.path.join(BUILD, "fmu", "iwip_plant.fmu")
MIL = os.path.join(BUILD, "mil")
PAPER = sorted(f[:-4] for f in os.listdir(os.path.join(ROOT, "scenarios"))
               if f.startswith("paper_") and f.endswith(".ini"))


@pytest.fixture(scope="module", autouse=True)
def built():
    for f in (CTL, PLANT, MIL):
        if not os.path.exists(f):
            pytest.fail(f"{f} is not built; run 'make fmu' (make test builds it)")


def ini(text):
    cp = configparser.ConfigParser(inline_comment_prefixes=(";",), interpolation=None)
    cp.optionxform = str
    cp.read_string(text)
    return cp


def dump(*args):
    r = subprocess.run([MIL, *args], capture_output=True, text=True, cwd=ROOT, check=True)
    return ini(r.stdout)


# --- the archives ---------------------------------------------------------------

@pytest.mark.parametrize("path", [CTL, PLANT])
def test_fmpy_validation_finds_no_problem(path):
    assert validate_fmu(path) == []


@pytest.mark.parametrize("path,model", [(CTL, "iwip_controller"), (PLANT, "iwip_plant")])
def test_archive_holds_the_description_the_binary_and_every_source_it_names(path, model):
    md = read_model_description(path)
    names = set(zipfile.ZipFile(path).namelist())
    assert "modelDescription.xml" in names
    assert f"binaries/linux64/{model}.so" in names
    assert md.coSimulation.modelIdentifier == model
    xml = ET.fromstring(zipfile.ZipFile(path).read("modelDescription.xml"))
    srcs = [f.get("name") for f in xml.find("CoSimulation").find("SourceFiles")]
    assert len(srcs) > 30
    missing = [s for s in srcs if f"sources/{s}" not in names]
    assert missing == []
    # the headers the sources include are there too
    assert "sources/fmu/fmi2/fmi2Functions.h" in names
    assert "sources/fmu/fmu_guid.h" in names


@pytest.mark.parametrize("path,model", [(CTL, "iwip_controller"), (PLANT, "iwip_plant")])
def test_sources_build_a_library_that_runs(tmp_path, path, model):
    """sources/README.txt's command, as another platform's user runs it; the
    library it builds replaces the shipped one and the FMU runs."""
    zipfile.ZipFile(path).extractall(tmp_path)
    src = tmp_path / "sources"
    lines = (src / "README.txt").read_text().splitlines()
    cmd = " ".join(ln.strip().rstrip("\\") for ln in lines if ln.startswith("  "))
    assert "-Wl,-z,defs" in cmd  # a file missing from the list fails the build, not the load
    r = subprocess.run(cmd.replace("-O2", "-O0"), shell=True, cwd=src, capture_output=True,
                       text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    built = src / f"{model}.so"
    syms = subprocess.run(["nm", "-D", "--defined-only", str(built)],
                          capture_output=True, text=True, check=True).stdout
    exported = {ln.split()[-1] for ln in syms.splitlines() if " T " in ln}
    assert {"fmi2Instantiate", "fmi2DoStep", "fmi2GetReal", "fmi2SetString"} <= exported
    os.replace(built, tmp_path / "binaries" / "linux64" / f"{model}.so")
    res = simulate_fmu(str(tmp_path), stop_time=0.05, output_interval=0.005)
    assert len(res) == 11 and res["time"][-1] == pytest.approx(0.05)


def test_the_shipped_library_exports_nothing_but_fmi2():
    so = os.path.join(BUILD, "fmu", "iwip_plant", "binaries", "linux64", "iwip_plant.so")
    syms = subprocess.run(["nm", "-D", "--defined-only", so], capture_output=True, text=True,
                          check=True).stdout
    names = [ln.split()[-1] for ln in syms.splitlines() if ln.split()[1] in "TDB"]
    assert names and all(n.startswith("fmi2") for n in names), names


# --- the parameters are the field lists -------------------------------------------

def test_controller_parameters_are_every_calibration_key_with_its_start_value():
    md = read_model_description(CTL)
    params = {v.name: v for v in md.modelVariables if v.causality == "parameter"}
    cal = dump("paper_sine", "--dump-calib")
    keys = {f"{s}.{k}": val for s in cal.sections() for k, val in cal[s].items()}
    assert set(params) == set(keys)
    types = {t.name: t for t in md.typeDefinitions}
    for name, text in keys.items():
        v = params[name]
        if v.type == "Enumeration":
            items = {i.name: i.value for i in types[v.declaredType.name].items}
            assert str(items[text]) == str(v.start), name
        elif v.type == "Real":
            assert float(v.start) == float(text), name
        elif v.type == "Boolean":
            assert str(v.start).lower() == text, name
        else:
            assert str(v.start) == text, name


def test_plant_parameters_are_every_scenario_key_but_the_duration():
    md = read_model_description(PLANT)
    params = {v.name for v in md.modelVariables if v.causality == "parameter"}
    table = subprocess.run([MIL, "--keys", "x"], capture_output=True, text=True, cwd=ROOT).stdout
    rows = re.findall(r"^\| (\w+) \| (\w+) \|", table, re.M)
    keys = {f"{s}.{k}" for s, k in rows if s != "section"}
    assert len(keys) > 40
    assert params == keys - {"run.duration_s"}
    # the default experiment is the default scenario's
    assert float(md.defaultExperiment.stopTime) == 7.0
    assert float(md.defaultExperiment.stepSize) == 0.005


# --- equivalence with MIL -----------------------------------------------------------

def mil_trace(tmp_path, scenario, *sets):
    out = tmp_path / "mil.csv"
    args = [a for s in sets for a in ("--set", s)]
    subprocess.run([MIL, scenario, "-q", "-o", str(out), *args], cwd=ROOT, check=True)
    return [ln for ln in out.read_text().splitlines() if not ln.startswith("#")]


@pytest.mark.parametrize("arith", ["float", "fixed"])
@pytest.mark.parametrize("scenario", PAPER)
def test_cosimulation_trace_equals_mil_byte_for_byte(tmp_path, scenario, arith):
    sets = [f"calib.arithmetic={arith}"]
    plant, ctl, duration = cosim.scenario_parameters(MIL, scenario, sets)
    rows, summary = cosim.cosim(CTL, PLANT, plant, ctl, duration, float(ctl["law.te_s"]))
    want = mil_trace(tmp_path, scenario, *sets)
    assert want[0] == cosim.TRACE_COLUMNS
    assert len(rows) == len(want) - 1
    bad = next((i for i, (a, b) in enumerate(zip(rows, want[1:])) if a != b), None)
    assert bad is None, f"row {bad}: fmu {rows[bad]}\n       mil {want[1 + bad]}"
    _, s = run_mil(scenario, *[a for x in sets for a in ("--set", x)])
    assert summary["rms_err_rad"] == s["rms_err_rad"]
    assert summary["fell"] == s["fell"]
    assert summary["steps"] == s["steps"]


def test_iwip_fmu_cli_writes_the_trace_and_the_summary(tmp_path):
    tr, js = tmp_path / "t.csv", tmp_path / "s.json"
    r = subprocess.run([sys.executable, "-m", "iwip_tools.fmu", "ideal_sine", "--build", BUILD,
                        "-o", str(tr), "-j", str(js)], capture_output=True, text=True,
                       cwd=ROOT, env={**os.environ, "PYTHONPATH": os.path.join(ROOT, "tools")})
    assert r.returncode == 0, r.stderr
    assert tr.read_text().splitlines()[1:] == mil_trace(tmp_path, "ideal_sine")[1:]
    _, s = run_mil("ideal_sine")
    assert json.loads(js.read_text())["rms_err_rad"] == s["rms_err_rad"]
    bad = subprocess.run([sys.executable, "-m", "iwip_tools.fmu", "no_such", "--build", BUILD],
                         capture_output=True, text=True, cwd=ROOT,
                         env={**os.environ, "PYTHONPATH": os.path.join(ROOT, "tools")})
    assert bad.returncode == 2 and "no_such" in bad.stderr
    # a calibration that is not built in: the plant FMU refuses it, one line, exit 2
    cal = tmp_path / "mine.ini"
    cal.write_text(open(os.path.join(ROOT, "firmware", "config", "cubli.ini")).read())
    sc = tmp_path / "s.ini"
    sc.write_text(f"[firmware]\ncalibration = {cal}\n[run]\nduration_s = 0.1\n[plant]\n"
                  "params = B\nactuator = current\n[perturbation]\nkind = none\n")
    r = subprocess.run([sys.executable, "-m", "iwip_tools.fmu", str(sc), "--build", BUILD],
                       capture_output=True, text=True, cwd=ROOT,
                       env={**os.environ, "PYTHONPATH": os.path.join(ROOT, "tools")})
    assert r.returncode == 2 and "mine: no such calibration" in r.stderr, r.stderr
    assert len(r.stderr.strip().splitlines()) == 1 and "Traceback" not in r.stderr


# --- a third party: fmpy's simulate_fmu with its default settings -----------------

def test_fmpys_container_of_the_two_runs_paper_sine_with_mils_summary(tmp_path):
    loop = tmp_path / "loop.fmu"
    cosim.container(CTL, PLANT, str(loop), str(tmp_path / "work"))
    assert validate_fmu(str(loop)) == []
    r = simulate_fmu(str(loop))  # defaults: the DefaultExperiment, no inputs
    _, s = run_mil("paper_sine")
    assert r["time"][-1] == pytest.approx(7.0)
    assert int(r["steps"][-1]) == s["steps"] == 1400
    assert float(r["rms_err_rad"][-1]) == s["rms_err_rad"]
    assert float(r["max_err_rad"][-1]) == s["max_err_rad"]
    assert bool(r["fell"][-1]) is s["fell"] is False


@pytest.mark.parametrize("path,stop", [(CTL, 5.0), (PLANT, 7.0)])
def test_each_fmu_runs_in_simulate_fmu_with_defaults(path, stop):
    r = simulate_fmu(path)
    assert r["time"][-1] == pytest.approx(stop)
    if path == PLANT:
        # no controller: the pendulum falls from its 2 deg, as it would
        assert bool(r["fell"][-1])
    else:
        # an upright, still pendulum: the firmware engages and runs
        assert int(r["fw_state"][-1]) == 2 and int(r["fw_faults"][-1]) == 0
        # the command's three signals share their bytes: only the mode's is output
        assert set(r["cmd_mode"][1:]) == {2}
        assert not r["torque_cmd"].any() and not r["duty_cmd"].any()
        assert r["current_cmd"][1:].any()


# --- misuse: fmi2Error and a message, never a crash -----------------------------------

def open_slave(path, log, **start):
    return cosim.Slave(path, "x", start, log)


def expect_error(log, fn, *args, match):
    n = len(log)
    with pytest.raises(FMICallException) as e:
        fn(*args)
    assert e.value.status == 3  # fmi2Error
    assert any(re.search(match, m) for m in log[n:]), log[n:]


def test_controller_refuses_a_step_that_is_not_its_control_period():
    log = []
    c = open_slave(CTL, log)
    c.fmu.exitInitializationMode()
    expect_error(log, c.fmu.doStep, 0.0, 0.01, match=r"control period 0\.005 s only")
    c.fmu.freeInstance()


def test_a_step_from_another_time_is_refused():
    log = []
    p = open_slave(PLANT, log)
    p.fmu.exitInitializationMode()
    p.fmu.doStep(0.0, 0.005)
    expect_error(log, p.fmu.doStep, 0.5, 0.005, match=r"not this FMU's time")
    p.fmu.freeInstance()


@pytest.mark.parametrize("path,name,value,match", [
    (CTL, "hosm.alpha", 1e7, r"\[hosm\] alpha: 10000000 is out of range"),
    (CTL, "law.law", 9, r"not an item of the enumeration"),
    (CTL, "hosm.diff_substeps", -1, r"must not be negative"),
    (PLANT, "noise.std_rel", 2.0, r"\[noise\] std_rel: 2 is out of range"),
    (PLANT, "firmware.calibration", "nope", r"no such calibration"),
    # a '%' in a message is text, not a format (the FMU passes it escaped)
    (PLANT, "firmware.calibration", "a%sb%n", r"a%sb%n: no such calibration"),
])
def test_an_out_of_range_parameter_is_refused_with_the_keys_message(path, name, value, match):
    log = []
    s = cosim.Slave(path, "x", {}, log)
    if name == "firmware.calibration":
        s.set({name: value})  # a name is checked when the plant is built
        expect_error(log, s.fmu.exitInitializationMode, match=match)
    else:
        expect_error(log, s.set, {name: value}, match=match)
    s.fmu.freeInstance()


def test_a_calibration_its_cores_reject_fails_initialisation():
    log = []
    c = cosim.Slave(CTL, "x", {"law.law": "lqg", "law.arithmetic": "fixed"}, log)
    expect_error(log, c.fmu.exitInitializationMode, match=r"float core only")
    c.fmu.freeInstance()


@pytest.mark.parametrize("path,name,value,match", [
    (CTL, "theta1_meas", float("nan"), r"must be a finite number"),
    (CTL, "drive_mode", 7, r"drive_mode = 7: out of range"),
    (PLANT, "torque_cmd", float("inf"), r"must be a finite number"),
    (PLANT, "cmd_mode", 9, r"cmd_mode = 9: not a mode"),
])
def test_a_missing_or_impossible_input_is_refused(path, name, value, match):
    log = []
    s = open_slave(path, log)
    s.fmu.exitInitializationMode()
    expect_error(log, s.set, {name: value}, match=match)
    s.fmu.freeInstance()


def test_calls_out_of_order_and_wrong_references_are_refused():
    log = []
    c = open_slave(CTL, log)
    vr = c.vr
    expect_error(log, c.fmu.setReal, [99999], [1.0], match=r"no variable has value reference")
    c.fmu.reset()
    expect_error(log, c.fmu.setReal, [vr["cmd_mode"]], [1.0], match=r"is an Integer")
    c.fmu.reset()
    expect_error(log, c.fmu.setReal, [vr["torque_cmd"]], [1.0], match=r"is an output")
    c.fmu.reset()
    expect_error(log, c.fmu.doStep, 0.0, 0.005, match=r"not allowed in the instantiated state")
    c.fmu.reset()
    c.fmu.setupExperiment(startTime=0.0)
    c.fmu.enterInitializationMode()
    c.fmu.exitInitializationMode()
    expect_error(log, c.fmu.setReal, [vr["hosm.alpha"]], [700.0], match=r"fixed parameter")
    c.fmu.reset()
    c.fmu.setupExperiment(startTime=0.0)
    c.fmu.enterInitializationMode()
    c.fmu.exitInitializationMode()
    # an input set after its step ran (an output was read) cannot take effect
    c.fmu.setReal([vr["theta1_meas"]], [0.01])
    c.fmu.getReal([vr["torque_cmd"]])
    expect_error(log, c.fmu.setReal, [vr["theta1_meas"]], [0.02], match=r"set after the firmware")
    c.fmu.freeInstance()


def test_a_description_from_another_build_is_refused():
    from fmpy import extract
    from fmpy.fmi2 import FMU2Slave

    d = extract(CTL)
    md = read_model_description(CTL)
    s = FMU2Slave(guid="{00000000-0000-0000-0000-000000000000}", unzipDirectory=d,
                  modelIdentifier=md.coSimulation.modelIdentifier, instanceName="x")
    with pytest.raises(Exception, match="instantiate"):
        s.instantiate()
    s.freeLibrary()


def test_the_plant_takes_any_step_size_and_stays_close_to_the_period_run():
    """h = 2 Te and Te / 2 over the same second, open loop with a constant
    command: the same physics (RK4 at the same or a finer sub-step), so
    the states agree closely, though not bit for bit (other sample times)."""
    finals = {}
    for h in (0.0025, 0.005, 0.01):
        log = []
        p = cosim.Slave(PLANT, "p", {"noise.std_rel": 0.0}, log)
        p.fmu.exitInitializationMode()
        p.set({"cmd_mode": 2, "current_cmd": 0.5})
        n = round(0.2 / h)
        for k in range(n):
            p.fmu.doStep(k * h, h)
        finals[h] = p.get(["theta1", "theta2_dot"])
        p.fmu.freeInstance()
    for h in (0.0025, 0.01):
        assert finals[h]["theta1"] == pytest.approx(finals[0.005]["theta1"], rel=1e-6)
        assert finals[h]["theta2_dot"] == pytest.approx(finals[0.005]["theta2_dot"], rel=1e-6)


@pytest.mark.parametrize("block,path", [("fmu-controller", CTL), ("fmu-plant", PLANT)])
def test_docs_signal_tables_are_the_fmus(block, path):
    doc = open(os.path.join(ROOT, "docs", "fmu.md")).read()
    m = re.search(rf"<!-- BEGIN generated: {block} -->\n(.*?)<!-- END generated: {block} -->",
                  doc, re.S)
    assert m, block
    assert m.group(1) == cosim.describe(path), (
        f"docs/fmu.md {block} is stale: iwip-fmu --describe {path}")


def test_fmpys_default_logger_after_our_slaves_were_freed():
    """fmpy's varargs proxy keeps one global logger: a Slave that registered
    its own and was freed would leave it dangling, and the next FMU that logs
    through fmpy's defaults would crash (seen once in make test). Slaves no
    longer register one; many come and go, then an error is logged through
    fmpy's default callbacks, in a child process so that a crash is a failure
    here, not the end of the run."""
    code = (
        "import gc, sys; sys.path.insert(0, %r)\n"
        "from iwip_tools import fmu\n"
        "from fmpy import extract, read_model_description\n"
        "from fmpy.fmi2 import FMU2Slave\n"
        "for i in range(20):\n"
        "    s = fmu.Slave(%r, 'x', {}, []); s.close(); del s; gc.collect()\n"
        "md = read_model_description(%r)\n"
        "s = FMU2Slave(guid='{0}', unzipDirectory=extract(%r),\n"
        "              modelIdentifier=md.coSimulation.modelIdentifier, instanceName='y')\n"
        "try:\n    s.instantiate()\nexcept Exception as e:\n    print('refused', e)\n"
    ) % (os.path.join(ROOT, "tools"), CTL, CTL, CTL)
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr[-2000:]
    assert "refused" in r.stdout and "is not this FMU's" in r.stdout, r.stdout
