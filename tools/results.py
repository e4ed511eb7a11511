#!/usr/bin/env python3
"""results.py - write docs/results.md's deterministic tables from the commands that produce them.

Between the lines
    <!-- BEGIN generated: NAME -->
    <!-- END generated: NAME -->
of docs/results.md, the table that NAME's command produces is written; the
rest of the file (the recorded, non-deterministic figures) is left alone.

    tools/results.py [--build DIR] --write [BLOCK ...]   regenerate the blocks in place (make results)
    tools/results.py [--build DIR] --check [BLOCK ...]   exit 1 (and say which) if a block is stale
    tools/results.py [--build DIR] --print BLOCK         print one block to stdout

Blocks: mil-float, mil-fixed (one build/mil run per scenario file, with its seed: cheap),
pil-icount (tests/pil/run_pil.sh: QEMU instruction counts, needs make cross
and make pil's host references; a few seconds), footprint (arm-none-eabi-size,
tools/stack_usage.py on the make cross images), host-icount (callgrind's
instruction counts of the law steps on the host: a few seconds).

Exit status: 0 current / written, 1 stale, 2 a command or file failed.
"""
from __future__ import annotations

import argparse
import json
import os
import re
import subprocess
import sys
import tempfile
from collections.abc import Callable

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), ".."))
DOC = "docs/results.md"
# the scenario files in this order (the paper ones first); any other file of scenarios/ follows
ORDER = ["paper_nominal", "paper_noise", "paper_constant", "paper_sine", "paper_constant_60s",
             "paper_tolerance", "ideal_nominal", "ideal_noise", "ideal_constant", "ideal_sine",
             "ideal_tolerance", "paper_literal"]


def scenarios() -> list[str]:
    files = {f[:-4] for f in os.listdir(os.path.join(ROOT, "scenarios")) if f.endswith(".ini")}
    return [s for s in ORDER if s in files] + sorted(files - set(ORDER))


class Failed(Exception):
    """A command or a file failed: exit 2."""


def run(cmd: list[str], **kw) -> str:
    try:
        r = subprocess.run(cmd, capture_output=True, text=True, cwd=ROOT, **kw)
    except OSError as e:
        raise Failed(f"{cmd[0]}: {e.strerror}") from None
    if r.returncode != 0:
        err = (r.stderr.strip() or r.stdout.strip()).splitlines()
        raise Failed(f"{' '.join(cmd)} failed ({r.returncode}): {err[-1] if err else ''}")
    return r.stdout


def mil_summary(build: str, scenario: str, extra: list[str]) -> dict:
    exe = os.path.join(build, "mil")
    if not os.path.exists(exe):
        raise Failed(f"{exe} missing (make {exe})")
    return json.loads(run([exe, scenario, "-q", "-j", "-", *extra]))


def fmt(v, spec: str) -> str:
    return "-" if v is None else format(v, spec)


def mil_table(build: str, arithmetic: str) -> str:
    extra = ["--set", f"calib.arithmetic={arithmetic}"]
    cmd = "build/mil SCENARIO -q -j -" + ("" if arithmetic == "float" else f" {' '.join(extra)}")
    lines = [
        f"Command: `{cmd}` for each scenario, with its own seed, the {arithmetic} core.",
        "Plant: each row's own (`set` = parameter set, `drive`: `current` = the maxon EC 45 flat on a",
        "current-mode drive with encoders, `ideal` = the paper's torque source); calibration: the",
        "scenario's. RMS and max error for t >= 3 s in % of the 5 deg amplitude; `fell` = the time of",
        "the fall, `-` none (a fallen run's errors are `-`: they measure the fall); wheel in rad/s,",
        "torque in N m, TV(u) in rad/s² per second.",
        "",
        "| scenario | set | drive | calibration | seed | steps | fell (s) | RMS % | max % | max wheel "
        "| final wheel | max torque | TV(u)/s |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for s in scenarios():
        d = mil_summary(build, s, extra)
        cal = os.path.splitext(os.path.basename(d["calibration"]["path"]))[0]
        fell = d["fall_time_s"] if d["fell"] else None
        rms, mx = (None, None) if d["fell"] else (d["rms_err_pct"], d["max_err_pct"])
        lines.append(
            f"| {s} | {d['plant']['params']} | {d['actuator']} | {cal} | {d['seed']} | {d['steps']} "
            f"| {fmt(fell, '.3f')} | {fmt(rms, '.3f')} | {fmt(mx, '.2f')} "
            f"| {fmt(d['max_abs_wheel_speed_rad_s'], '.1f')} | {fmt(d['final_wheel_speed_rad_s'], '.1f')} "
            f"| {fmt(d['max_abs_torque_nm'], '.4f')} | {fmt(d['u_tv_per_s'], '.0f')} |")
    return "\n".join(lines) + "\n"


def pil_icount(build: str) -> str:
    # run_pil.sh wants BUILD relative to the repository (it runs QEMU from a subdirectory)
    out = run(["tests/pil/run_pil.sh", "--quiet"], env={**os.environ, "BUILD": os.path.relpath(build, ROOT)})
    rows: dict[tuple[str, str], list[tuple[int, float, int, str]]] = {}
    for line in out.splitlines():
        f = line.split()
        if len(f) >= 8 and f[1].startswith("pil_") and f[4].isdigit():
            rows.setdefault((f[1], f[2]), []).append((int(f[4]), float(f[5]), int(f[6]), " ".join(f[7:])))
    label = {("pil_f32_powf", "m4f"): "float naive (powf, sinf), M4F",
             ("pil_f32", "m4f"): "float fast (own maths), M4F",
             ("pil_q31", "m0"): "fixed point, M0",
             ("pil_q31", "m3"): "fixed point, M3"}
    lines = [
        "Command: `tests/pil/run_pil.sh --quiet` (what `make pil` and `tools/bench-cross.sh` run): the",
        "MIL vectors of the four realistic paper scenarios (set B, current drive, encoders, calibration",
        "`cubli`), 1400 steps each, replayed under `qemu-system-arm -icount shift=0`. Instructions per",
        "5 ms control step (the law step: conversion from the bus unit + core): QEMU instruction",
        "counts, not cycles of real silicon.",
        "",
        "| variant | steps | mean | worst | PIL vs host |",
        "|---|---|---|---|---|",
    ]
    agg = {}
    for key, name in label.items():
        r = rows.get(key)
        if not r:
            raise Failed(f"run_pil.sh printed no rows for {key[0]} on {key[1]}")
        steps = sum(s for s, _, _, _ in r)
        mean = sum(s * m for s, m, _, _ in r) / steps
        agg[key] = mean
        exact = all(v == "bit-exact" for *_, v in r)
        lines.append(f"| {name} | {steps} | {mean:.1f} | {max(x for _, _, x, _ in r)} "
                     f"| {'bit-exact' if exact else 'differs (libm)'} |")
    m0 = agg[("pil_q31", "m0")]
    ratio = agg[("pil_f32_powf", "m4f")] / agg[("pil_f32", "m4f")]
    lines += ["", f"naive / fast: {ratio:.2f}x; the fixed M0 step at 48 MHz (1 instruction per cycle): "
                  f"{m0 / 48e6 * 1e6:.1f} us = {m0 / 48e6 / 5e-3 * 100:.2f} % of 5 ms."]
    return "\n".join(lines) + "\n"


def stack(elf: str, root: str, prefix: str) -> int:
    out = run([sys.executable, "tools/stack_usage.py", elf, root, "--indirect",
               f"{prefix}_step,{prefix}_reset,{prefix}_telemetry,lb_send,lb_recv"])
    m = re.search(rf"^{re.escape(root)}: (\d+) bytes", out, re.M)
    if m is None:
        raise Failed(f"stack_usage.py {elf} {root}: no figure")
    return int(m.group(1))


def footprint(build: str) -> str:
    x = os.path.relpath(os.path.join(build, "cross"), ROOT)
    images = [("m0/fw_q31.elf", "core + app + codec, fixed point, no stdio", "q31"),
              ("m4f/fw_f32.elf", "the same, float core", "f32"),
              ("stm32f4/iwip-fw.elf", "the HIL firmware (hil/README.md)", None)]
    lines = [
        "Command: `arm-none-eabi-size` of each image of `make cross` (static RAM = data + bss), and the",
        "worst stack from `-fstack-usage` of the LTO link and the call graph (`tools/stack_usage.py`,",
        "indirect calls bounded by all ops functions; an ISR adds its exception frame: 32 B on the M0,",
        "104 B on the M4F with the FP context). Calibration compiled in: `cubli` (FW_CALIB's default).",
        "",
        "| image | what | text | data | bss | worst stack: step / SysTick ISR (B) |",
        "|---|---|---|---|---|---|",
    ]
    for rel, what, prefix in images:
        elf = os.path.join(x, rel)
        f = run(["arm-none-eabi-size", elf]).splitlines()[1].split()
        st = "" if prefix is None else \
            f"{stack(elf, prefix + '_step', prefix)} / {stack(elf, 'SysTick_Handler', prefix)}"
        lines.append(f"| `{rel}` | {what} | {f[0]} | {f[1]} | {f[2]} | {st} |")
    syms = {}
    for line in run(["arm-none-eabi-nm", os.path.join(x, "m0/fw_q31.elf")]).splitlines():
        q = line.split()
        if len(q) == 3:
            syms[q[2]] = int(q[0], 16)
    flash = syms["_sidata"] + (syms["_edata"] - syms["_sdata"])
    ram = syms["_estack"] - 0x20000000
    lines += ["", f"M0 budget (the linker script fails the build beyond it): flash {flash} of 16384 B "
                  f"({16384 - flash} B left), RAM {ram} of 4096 B (data + bss "
                  f"{syms['_ebss'] - 0x20000000} B + a 1024 B stack reserve)."]
    return "\n".join(lines) + "\n"


def callgrind_ir(cmd: list[str], fn: str, tmp: str) -> tuple[int, str]:
    """Instructions executed inside FN (callgrind, collection toggled on in FN only), and CMD's stdout."""
    out = os.path.join(tmp, "cg.out")
    stdout = run(["valgrind", "--tool=callgrind", f"--toggle-collect={fn}", f"--callgrind-out-file={out}",
                  *cmd])
    m = re.search(r"^\s*([\d,]+) .*PROGRAM TOTALS", run(["callgrind_annotate", out]), re.M)
    if m is None:
        raise Failed(f"callgrind_annotate {out}: no PROGRAM TOTALS")
    return int(m.group(1).replace(",", "")), stdout


def host_icount(build: str) -> str:
    mil = os.path.join(build, "mil")
    host = os.path.join(build, "cross", "host", "pil_f32")
    lines = [
        "Command: `valgrind --tool=callgrind --toggle-collect=FN` (the count inside FN only), host",
        "x86-64, `-O2`: the firmware's float law step (`f32_step`: the conversion from the bus unit",
        "+ the core) over paper_sine's PIL vector replayed by `build/cross/host/pil_f32`, and each",
        "law's core step inside a MIL run of paper_sine (`build/mil paper_sine -q --set",
        "calib.law=LAW`; the yardsticks run on the host only, so they have no QEMU figure). Realistic",
        "plant (set B, current drive, encoders), calibration `cubli`. (`make bench` prints the same.)",
        "",
        "| what | function | steps | instructions per step |",
        "|---|---|---|---|",
    ]
    with tempfile.TemporaryDirectory() as tmp:
        vec = os.path.join(tmp, "v.vec")
        steps = json.loads(run([mil, "paper_sine", "-j", "-", "--pil-vec", vec]))["steps"]
        ir, _ = callgrind_ir([host, vec, os.path.join(tmp, "r.out")], "f32_step", tmp)
        lines.append(f"| firmware law step, float | `f32_step` | {steps} | {ir / steps:.0f} |")
        for law, fn in (("hosm", "ctrl_f32_step"), ("lqg", "lqg_f32_step"), ("sta", "sta_f32_step")):
            ir, js = callgrind_ir([mil, "paper_sine", "-j", "-", "--set", f"calib.law={law}"], fn, tmp)
            n = json.loads(js)["steps"]
            lines.append(f"| control core step, law {law} | `{fn}` | {n} | {ir / n:.0f} |")
    return "\n".join(lines) + "\n"


BLOCKS: dict[str, Callable[[str], str]] = {
    "mil-float": lambda b: mil_table(b, "float"),
    "mil-fixed": lambda b: mil_table(b, "fixed"),
    "pil-icount": pil_icount,
    "footprint": footprint,
    "host-icount": host_icount,
}


def block_re(name: str) -> re.Pattern[str]:
    n = re.escape(name)
    return re.compile(rf"(<!-- BEGIN generated: {n} -->\n)(.*?)(<!-- END generated: {n} -->)", re.S)


def committed(name: str, text: str | None = None) -> str:
    """The block as committed in docs/results.md."""
    if text is None:
        text = read_doc()
    m = block_re(name).search(text)
    if m is None:
        raise Failed(f"{DOC}: no block '{name}'")
    return m.group(2)


def read_doc(doc: str = DOC) -> str:
    try:
        with open(os.path.join(ROOT, doc), encoding="utf-8") as f:
            return f.read()
    except OSError as e:
        raise Failed(f"{doc}: {e.strerror}") from None


def main(argv: list[str] | None = None) -> int:
    try:
        return _main(argv)
    except Failed as e:
        print(f"results: {e}", file=sys.stderr)
        return 2


def _main(argv: list[str] | None) -> int:
    doc = __doc__ or ""
    p = argparse.ArgumentParser(description=doc.splitlines()[0],
                                epilog="exit status (docs/exit-status.md): 0 written or current, "
                                       "1 --check: a block is stale, 2 usage error, a command or a "
                                       "file that failed.")
    p.add_argument("--build", default=os.environ.get("IWIP_BUILD", "build"))
    p.add_argument("--doc", default=DOC, help=f"the Markdown file (default: {DOC})")
    g = p.add_mutually_exclusive_group(required=True)
    g.add_argument("--write", action="store_true")
    g.add_argument("--check", action="store_true")
    g.add_argument("--print", action="store_true", dest="print_")
    p.add_argument("blocks", nargs="*", metavar="BLOCK", help=f"default: all ({', '.join(BLOCKS)})")
    a = p.parse_args(argv)
    names = a.blocks or list(BLOCKS)
    for n in names:
        if n not in BLOCKS:
            p.error(f"unknown block '{n}' (blocks: {', '.join(BLOCKS)})")
    build = os.path.abspath(a.build)
    if a.print_:
        for n in names:
            sys.stdout.write(BLOCKS[n](build))
        return 0
    doc_path = a.doc
    text = read_doc(doc_path)
    stale = []
    for n in names:
        m = block_re(n).search(text)
        if m is None:
            raise Failed(f"{doc_path}: no block '{n}'")
        want = BLOCKS[n](build)
        if m.group(2) != want:
            stale.append(n)
            text = text[:m.start(2)] + want + text[m.end(2):]
    if a.check:
        if stale:
            print(f"results: stale in {doc_path}: {', '.join(stale)} (make results)", file=sys.stderr)
            return 1
        return 0
    if stale:
        try:
            with open(os.path.join(ROOT, doc_path), "w", encoding="utf-8") as f:
                f.write(text)
        except OSError as e:
            raise Failed(f"{doc_path}: {e.strerror}") from None
    print("results: " + (f"rewrote {', '.join(stale)} in {doc_path}" if stale else f"{doc_path} current"))
    return 0


if __name__ == "__main__":
    sys.exit(main())
