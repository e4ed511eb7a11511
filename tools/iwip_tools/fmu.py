"""iwip-fmu: run the two FMUs of `make fmu` against each other with fmpy,
wired as MIL is, and write the run's trace and summary.

    iwip-fmu [--build DIR] [-o TRACE.csv] [-j SUMMARY.json] SCENARIO

SCENARIO is resolved by ``build/mil SCENARIO --dump`` (and ``--dump-calib``):
every key it prints becomes a parameter of the plant FMU, every calibration
key one of the controller FMU, so the FMUs run exactly the scenario MIL runs.
Each control period k (t = k Te) the master

    1. reads the plant's outputs at t (its sensors sampled at t),
    2. sets them as the controller's inputs and reads its command (the
       firmware's step of t runs there: direct feedthrough),
    3. sets the command, and the firmware's reference and u for the plant's
       summary, as the plant's inputs,
    4. steps the controller, then the plant, over Te.

This is the order of MIL (host_sim/mil.c), so the trace is MIL's bit for bit
(tests/py/test_fmu.py). Exit status: 0 ran, 2 bad arguments or an FMU
refused them, 3 I/O error.
"""

from __future__ import annotations

import argparse
import configparser
import json
import math
import os
import subprocess
import sys
from collections.abc import Mapping
from pathlib import Path
from typing import Any

PROG = "iwip-fmu"

# the trace's columns and their formats, as host_sim/trace.c writes them
TRACE_COLUMNS = (
    "t,theta1,theta1_dot,theta2_dot,theta1_ref,theta1_ref_dot,y,z0,z1,z2,"
    "sigma,sigma_dot,sigma_ddot,psi,u,zeta,zeta_hat,c1,c2,i_motor,v_motor,t_motor,drive_bits,"
    "lean,wheel_err"
)
_FMT = (
    "%.6f,%.12g,%.12g,%.12g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,"
    "%.12g,%.9g,%.12g,%.9g,%.9g,%.9g,%.9g,%u,%.9g,%.9g"
)

# the wiring: each signal has the same name on both ends
# controller input <- plant output, at each communication point
SENSORS = ("theta1_meas", "wheel_speed_meas", "motor_current", "drive_status", "drive_mode")
# plant input <- controller output
COMMANDS = ("cmd_mode", "torque_cmd", "current_cmd", "duty_cmd", "ref", "u")


class FmuError(Exception):
    """An FMU refused a value or a call (the message says which)."""


def _ini(text: str) -> configparser.ConfigParser:
    cp = configparser.ConfigParser(inline_comment_prefixes=(";",), interpolation=None)
    cp.optionxform = str  # type: ignore[assignment,method-assign]
    cp.read_string(text)
    return cp


def typed(md: Any, values: Mapping[str, str]) -> dict[str, Any]:
    """INI texts by variable name -> start values of the FMI type each
    variable has (an enumeration's item name -> its value)."""
    by_name = {v.name: v for v in md.modelVariables}
    types = {t.name: t for t in md.typeDefinitions}
    out: dict[str, Any] = {}
    for name, text in values.items():
        v = by_name.get(name)
        if v is None:
            raise FmuError(f"{name}: not a variable of {md.modelName}")
        if v.type == "Real":
            out[name] = float(text)
        elif v.type == "Enumeration":
            items = {i.name: int(i.value) for i in types[v.declaredType.name].items}
            if text not in items:
                raise FmuError(f"{name} = {text}: not one of {', '.join(items)}")
            out[name] = items[text]
        elif v.type == "Integer":
            out[name] = int(text)
        elif v.type == "Boolean":
            out[name] = text.strip().lower() in ("true", "yes", "1")
        else:
            out[name] = text
    return out


def scenario_parameters(mil: str, scenario: str, sets: list[str]) -> tuple[dict, dict, float]:
    """(plant parameters, controller parameters, duration) of a scenario, from
    `mil --dump` and `--dump-calib` (as INI texts by "section.key")."""
    args = [mil, scenario] + [a for s in sets for a in ("--set", s)]
    runs = []
    for flag in ("--dump", "--dump-calib"):
        p = subprocess.run(args + [flag], capture_output=True, text=True)
        if p.returncode != 0:
            raise FmuError(p.stderr.strip() or f"{mil} {flag} failed ({p.returncode})")
        runs.append(_ini(p.stdout))
    sc, cal = runs
    plant: dict[str, str] = {}
    for sec in sc.sections():
        for key, val in sc[sec].items():
            if (sec, key) == ("run", "duration_s"):
                continue
            if (sec, key) == ("firmware", "calibration"):
                val = Path(val).stem  # one of the FMU's built-in calibrations, by name
            plant[f"{sec}.{key}"] = val
    ctl = {f"{sec}.{key}": val for sec in cal.sections() for key, val in cal[sec].items()}
    return plant, ctl, float(sc["run"]["duration_s"])


class Slave:
    """An FMU instance through fmpy, by variable names."""

    def __init__(self, path: str, name: str, start: Mapping[str, Any], log: list[str]):
        from fmpy import extract, read_model_description
        from fmpy.fmi2 import FMU2Slave

        self.md = read_model_description(path)
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.kind = {v.name: v.type for v in self.md.modelVariables}
        self._dir = extract(path)
        self._log = log

        def logger(_env: Any, _inst: Any, status: int, _cat: Any, msg: bytes) -> None:
            # these FMUs pass the message formatted, as a format with no
            # arguments ('%' doubled): no varargs proxy is needed
            self._log.append(f"{name}: {msg.decode(errors='replace').replace('%%', '%')}")

        self.fmu = FMU2Slave(
            guid=self.md.guid,
            unzipDirectory=self._dir,
            modelIdentifier=self.md.coSimulation.modelIdentifier,
            instanceName=name,
        )
        from fmpy.fmi2 import (
            calloc,
            fmi2CallbackAllocateMemoryTYPE,
            fmi2CallbackFreeMemoryTYPE,
            fmi2CallbackFunctions,
            fmi2CallbackLoggerTYPE,
            free,
        )

        # not fmpy.logging.addLoggerProxy: it keeps the last logger in one
        # global, which a freed Slave's callback would leave dangling for every
        # later FMU that logs (a segfault seen once in make test)
        cb = fmi2CallbackFunctions()
        cb.logger = fmi2CallbackLoggerTYPE(logger)
        cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        cb.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        self._cb = cb  # kept alive as long as the instance
        self.fmu.instantiate(callbacks=cb, loggingOn=False)
        try:
            self.fmu.setupExperiment(startTime=0.0)
            self.set(typed(self.md, {k: str(v) for k, v in start.items()}) if start else {})
            self.fmu.enterInitializationMode()
        except BaseException:
            self.close()
            raise

    def set(self, values: Mapping[str, Any]) -> None:
        for name, val in values.items():
            vr = [self.vr[name]]
            kind = self.kind[name]
            if kind == "Real":
                self.fmu.setReal(vr, [float(val)])
            elif kind in ("Integer", "Enumeration"):
                self.fmu.setInteger(vr, [int(val)])
            elif kind == "Boolean":
                self.fmu.setBoolean(vr, [bool(val)])
            else:
                self.fmu.setString(vr, [str(val)])

    def get(self, names: list[str]) -> dict[str, Any]:
        out: dict[str, Any] = {}
        for name in names:
            vr = [self.vr[name]]
            kind = self.kind[name]
            if kind == "Real":
                out[name] = self.fmu.getReal(vr)[0]
            elif kind in ("Integer", "Enumeration"):
                out[name] = self.fmu.getInteger(vr)[0]
            elif kind == "Boolean":
                out[name] = bool(self.fmu.getBoolean(vr)[0])
            else:
                out[name] = self.fmu.getString(vr)[0]
        return out

    def close(self) -> None:
        """Terminate (when it can: an instance in the error state cannot) and free."""
        import shutil

        from fmpy.fmi1 import FMICallException

        try:
            self.fmu.terminate()
        except FMICallException:
            pass  # the error that put it there was reported already
        finally:
            self.fmu.freeInstance()
            shutil.rmtree(self._dir, ignore_errors=True)


PLANT_STATE = ["theta1", "theta1_dot", "theta2_dot"]
PLANT_PERIOD = ["c1", "zeta", "c2", "motor_current", "motor_voltage", "motor_torque", "drive_status"]
CTL_TLM = ["ref", "ref_dot", "z0", "z1", "z2", "sigma", "sigma_dot", "sigma_ddot", "psi", "u",
           "zeta_hat", "lean", "wheel_err"]
SUMMARY = ["rms_err_rad", "max_err_rad", "rms_err_pct", "fell", "fall_time_s",
           "max_abs_wheel_speed_rad_s", "max_abs_torque_nm", "max_abs_current_a", "steps"]


def cosim(controller: str, plant: str, plant_params: Mapping[str, str],
          ctl_params: Mapping[str, str], duration: float, te: float) -> tuple[list[str], dict]:
    """Run the loop; (trace rows as MIL writes them, summary)."""
    log: list[str] = []
    from fmpy.fmi1 import FMICallException

    c = p = None
    try:
        c = Slave(controller, "controller", ctl_params, log)
        p = Slave(plant, "plant", plant_params, log)
        c.fmu.exitInitializationMode()
        p.fmu.exitInitializationMode()
        rows: list[str] = []
        n = round(duration / te)
        for k in range(n):
            t = k * te
            sens = p.get(list(SENSORS) + PLANT_STATE)
            c.set({n: sens[n] for n in SENSORS})
            out = c.get(list(COMMANDS) + CTL_TLM)
            p.set({n: out[n] for n in COMMANDS})
            c.fmu.doStep(currentCommunicationPoint=t, communicationStepSize=te)
            p.fmu.doStep(currentCommunicationPoint=t, communicationStepSize=te)
            per = p.get(PLANT_PERIOD)
            rows.append(_FMT % (
                t, sens["theta1"], sens["theta1_dot"], sens["theta2_dot"], out["ref"],
                out["ref_dot"], sens["theta1_meas"], out["z0"], out["z1"], out["z2"],
                out["sigma"], out["sigma_dot"], out["sigma_ddot"], out["psi"], out["u"],
                per["zeta"], out["zeta_hat"], per["c1"], per["c2"], per["motor_current"],
                per["motor_voltage"], per["motor_torque"], per["drive_status"], out["lean"],
                out["wheel_err"]))
        summary = p.get(SUMMARY)
        return rows, summary
    except FMICallException as e:
        raise FmuError("; ".join(log) or str(e)) from None
    finally:
        for s in (c, p):
            if s is not None:
                s.close()


# what the container exposes: (its name, component, the component's variable)
CONTAINER_OUTPUTS = [
    ("theta1", "plant", "theta1"), ("theta1_ref", "controller", "ref"),
    ("u", "controller", "u"), ("torque_cmd", "controller", "torque_cmd"),
    ("current_cmd", "controller", "current_cmd"), ("cmd_mode", "controller", "cmd_mode"),
    ("fw_state", "controller", "fw_state"),
] + [(n, "plant", n) for n in SUMMARY]


def container(controller: str, plant: str, out: str, work: str) -> None:
    """The loop as one FMU, by fmpy's own container (fmpy.container_fmu):
    the plant's sensors connected to the controller's inputs first, then
    the command back (so that each fixed step is MIL's order), a fixed step
    of the control period, the default experiment the plant's."""
    import shutil

    from attrs import evolve
    from fmpy import read_model_description
    from fmpy.container_fmu.cli import create_container_fmu
    from fmpy.container_fmu.config import Component, Configuration, Connection
    from fmpy.model_description import (
        CoSimulation,
        DefaultExperiment,
        ModelDescription,
        ModelVariable,
        Unknown,
    )

    mds = {"controller": read_model_description(controller), "plant": read_model_description(plant)}
    comps = {n: Component(name=n, filename=Path(f), modelDescription=mds[n])
             for n, f in (("controller", controller), ("plant", plant))}
    var = {n: {v.name: v for v in md.modelVariables} for n, md in mds.items()}
    # fmpy 0.3.32 writes an FMI 2 variable's type ("Real") into container.json,
    # whose reader takes FMI 3 names only
    fmi3 = {"Real": "Float64", "Integer": "Int32", "Boolean": "Boolean"}

    def conn(src: str, sv: str, dst: str, dv: str) -> Connection:
        a, b = var[src][sv], var[dst][dv]
        return Connection(comps[src], [evolve(a, type=fmi3[a.type])], comps[dst],
                          [evolve(b, type=fmi3[b.type])])

    connections = ([conn("plant", n, "controller", n) for n in SENSORS] +
                   [conn("controller", n, "plant", n) for n in COMMANDS])
    te = float(mds["plant"].defaultExperiment.stepSize)
    # the container numbers its variables by position, and 0 is no variable
    variables = [ModelVariable(name="time", type="Real", causality="independent",
                               variability="continuous", valueReference=0)]
    mappings = {}
    for name, comp, cv in CONTAINER_OUTPUTS:
        t = var[comp][cv].type
        v = ModelVariable(name=name, type=t, causality="output",
                          variability="continuous" if t == "Real" else "discrete",
                          initial="calculated", valueReference=0,
                          description=f"{comp}.{cv}")
        variables.append(v)
        mappings[v] = [(comps[comp], var[comp][cv])]
    de = mds["plant"].defaultExperiment
    md = ModelDescription(
        fmiVersion="2.0", modelName="iwip_loop", generationTool="iwip-fmu (fmpy.container_fmu)",
        instantiationToken="{" + mds["controller"].guid.strip("{}")[:8] + "-0000-4000-8000-" +
        mds["plant"].guid.strip("{}")[-12:] + "}",
        defaultExperiment=DefaultExperiment(startTime="0", stopTime=de.stopTime, stepSize=de.stepSize),
        coSimulation=CoSimulation(modelIdentifier="container_fmu", fixedInternalStepSize=te),
        modelVariables=variables)
    md.outputs = [Unknown(variable=v) for v in variables[1:]]
    md.initialUnknowns = [Unknown(variable=v) for v in variables[1:]]
    config = Configuration(parallelDoStep=False, modelDescription=md,
                           components=[comps["controller"], comps["plant"]],
                           connections=connections, variableMappings=mappings)
    w = Path(work)  # create_container_fmu removes it first
    w.mkdir(parents=True, exist_ok=True)
    tmp = Path(work + ".fmu")
    create_container_fmu(config, w, tmp)
    shutil.move(str(tmp), out)


def describe(path: str) -> str:
    """An FMU's inputs and outputs as a Markdown table (docs/fmu.md), and
    the count of its parameters, from its modelDescription.xml."""
    from fmpy import read_model_description

    md = read_model_description(path)
    params = [v for v in md.modelVariables if v.causality == "parameter"]
    lines = [f"`{md.modelName}`: {len(params)} parameters, fmiVersion {md.fmiVersion}, "
             f"default experiment 0 .. {md.defaultExperiment.stopTime} s, step "
             f"{md.defaultExperiment.stepSize} s.", "",
             "| signal | causality | type | unit | start | meaning |", "|---|---|---|---|---|---|"]
    for v in md.modelVariables:
        if v.causality in ("input", "output"):
            start = "" if v.start is None else str(v.start)
            lines.append(f"| `{v.name}` | {v.causality} | {v.type} | {v.unit or ''} | {start} | "
                         f"{v.description} |")
    return "\n".join(lines) + "\n"


def _json_num(x: Any) -> Any:
    return None if isinstance(x, float) and math.isnan(x) else x


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(
        prog=PROG, description=__doc__.split("\n\n")[0],
        formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog="example: iwip-fmu paper_sine -o fmu.csv (docs/fmu.md)\n\n"
               "exit status (docs/exit-status.md): 0 ran, 2 bad arguments, a scenario build/mil\n"
               "refuses, an FMU missing or refusing a value (its message), 3 I/O error (the\n"
               "trace, the JSON or the container not written).")
    ap.add_argument("scenario", nargs="?",
                    help="a scenario name or path (as build/mil takes it)")
    ap.add_argument("--container", metavar="OUT.fmu",
                    help="instead, write the loop as one FMU (fmpy's container of the two, "
                    "paper_sine by default: fmpy.simulate_fmu(OUT.fmu) runs it)")
    ap.add_argument("--describe", metavar="FMU",
                    help="instead, print an FMU's signals as a Markdown table (docs/fmu.md)")
    ap.add_argument("--build", default=os.environ.get("IWIP_BUILD", "build"),
                    help="the build directory: its mil and fmu/*.fmu (default: $IWIP_BUILD or build)")
    ap.add_argument("-S", "--set", action="append", default=[], metavar="SEC.KEY=VAL",
                    help="a scenario or calib.KEY override, as build/mil --set")
    ap.add_argument("-o", "--trace", help="write the trace CSV (MIL's columns) to FILE")
    ap.add_argument("-j", "--json", help="write the summary as JSON to FILE")
    a = ap.parse_args(argv)
    if a.describe is not None:
        try:
            sys.stdout.write(describe(a.describe))
        except Exception as e:  # fmpy: not a zip, no modelDescription.xml, bad XML
            print(f"{PROG}: {a.describe}: not an FMU ({e})", file=sys.stderr)
            return 2
        return 0
    b = Path(a.build)
    fmus = [b / "fmu" / "iwip_controller.fmu", b / "fmu" / "iwip_plant.fmu"]
    for f in fmus + [b / "mil"]:
        if not f.exists():
            print(f"{PROG}: {f}: missing (run make fmu)", file=sys.stderr)
            return 2
    if (a.container is None) == (a.scenario is None):
        print(f"{PROG}: give a SCENARIO or --container OUT.fmu (try --help)", file=sys.stderr)
        return 2
    if a.container is not None:
        import tempfile

        try:
            with tempfile.TemporaryDirectory() as work:
                container(str(fmus[0]), str(fmus[1]), a.container, str(Path(work) / "c"))
        except OSError as e:
            print(f"{PROG}: {a.container}: {e.strerror or e}", file=sys.stderr)
            return 3
        except Exception as e:  # fmpy's container builder: a bad FMU
            print(f"{PROG}: {fmus[0]}, {fmus[1]}: the container failed: {e}", file=sys.stderr)
            return 2
        print(f"{PROG}: {a.container}")
        return 0
    try:
        plant, ctl, duration = scenario_parameters(str(b / "mil"), a.scenario, a.set)
        te = float(ctl["law.te_s"])
        rows, summary = cosim(str(fmus[0]), str(fmus[1]), plant, ctl, duration, te)
    except FmuError as e:
        print(f"{PROG}: {e}", file=sys.stderr)
        return 2
    try:
        if a.trace:
            Path(a.trace).write_text(TRACE_COLUMNS + "\n" + "\n".join(rows) + "\n")
        if a.json:
            Path(a.json).write_text(json.dumps({k: _json_num(v) for k, v in summary.items()},
                                               indent=2) + "\n")
    except OSError as e:
        print(f"{PROG}: {e.filename}: {e.strerror}", file=sys.stderr)
        return 3
    fell = f"yes at {summary['fall_time_s']:.3f} s" if summary["fell"] else "no"
    print(f"rms error t>=3s  {summary['rms_err_rad']:.9g} rad  ({summary['rms_err_pct']:.3f} %)")
    print(f"max error t>=3s  {summary['max_err_rad']:.9g} rad")
    print(f"fell              {fell}")
    print(f"steps             {summary['steps']}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
