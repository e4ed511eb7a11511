#!/usr/bin/env python3
"""lint.py - cppcheck (+ MISRA C:2012 addon) and clang-tidy over firmware/,
gated by a checked-in baseline (make lint; tools/lint/DEVIATIONS.md).

Every finding is reduced to (tool, file, rule); line numbers are ignored, so
the gate survives line churn. Then:
  1. tools/lint/suppressions.txt removes the findings of documented
     deviations (DEVIATIONS.md). Its lines are cppcheck suppressions,
     "rule:file-glob" (also valid for cppcheck --suppressions-list), applied
     here to both tools so that the deviated findings are still counted;
  2. tools/lint/baseline.txt ("tool file rule count" lines) lists the
     accepted remaining findings. More findings of a (tool, file, rule) than
     the baseline allows is NEW and fails the run; fewer lowers that entry of
     the baseline file at once (no slack is kept for a later finding); an
     increase is only ever written by --update-baseline (make lint-baseline).

Exit 0: nothing new; 1: new findings; 2: a tool is missing or failed.
"""
import argparse
import collections
import concurrent.futures
import fnmatch
import json
import os
import re
import shlex
import shutil
import subprocess
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.abspath(os.path.join(HERE, "..", ".."))
# the compiler flags come from the build: $(BUILD)/compile_commands.json, which
# make writes from its own flag variables (make lint makes it first). Only what
# decides how a file parses is kept (language, defines, includes, target);
# warnings and optimisation are the compiler's business. A tool adds its own:
# clang's target triple and newlib's headers for the Cortex-M code.
CDB_NAME = "compile_commands.json"
NEWLIB = "/usr/lib/arm-none-eabi/include"
ARM_TOOL_FLAGS = ["--target=arm-none-eabi", "-isystem", NEWLIB]
# target-only sources (inline asm, MMIO): analysed for the Cortex-M target
ARM_DIRS = ("firmware/port/cortex-m/", "firmware/port/stm32f4/")
HOST_ONLY = ("firmware/port/stm32f4/test_bxcan_timing.c",)
TIDY_RE = re.compile(r"^(?P<file>[^:\s][^:]*):(?P<line>\d+):\d+: (?:warning|error): .*"
                     r"\[(?P<rules>[A-Za-z0-9_.,-]+)\]$")


# findings that mean a file was not analysed (or only in part)
PARSE_ERRORS = frozenset(("clang-diagnostic-error", "preprocessorErrorDirective", "syntaxError",
                          "internalError", "unknownMacro", "internalAstError"))

def parse_flags(argv):
    """The language, preprocessor and target flags of a compiler command."""
    out = []
    it = iter(argv[1:])
    for a in it:
        if a in ("-include", "-isystem", "-I", "-D", "-U"):
            out += [a, next(it, "")]
        elif a.startswith(("-std=", "-D", "-U", "-I", "-m")) and a not in ("-MMD", "-MP"):
            out.append(a)
    return out


class CompileDB:
    """compile_commands.json by file; the first entry of a kind wins (host, or
    Cortex-M: a command with -mcpu), as make writes the plain host build first."""

    def __init__(self, build):
        path = os.path.join(build if os.path.isabs(build) else os.path.join(ROOT, build), CDB_NAME)
        try:
            with open(path) as f:
                entries = json.load(f)
        except (OSError, ValueError) as e:
            why = getattr(e, "strerror", None) or e
            sys.exit(f"lint: {rel(path)}: {why} (make {os.path.relpath(path, ROOT)} writes it)")
        self.by_file = collections.OrderedDict()
        for e in entries:
            argv = shlex.split(e["command"]) if "command" in e else list(e["arguments"])
            flags = parse_flags(argv)
            arm = any(a.startswith("-mcpu=") for a in flags)
            self.by_file.setdefault((rel(e["file"]), arm), flags)
        if not self.by_file:
            sys.exit(f"lint: {rel(path)}: no entries")

    def flags(self, src, arm):
        """src's own entry of that kind; else the first of its directory; else the first."""
        if (src, arm) in self.by_file:
            return self.by_file[(src, arm)]
        same = [(f, a) for (f, a) in self.by_file if a == arm]
        if not same:
            sys.exit(f"lint: no {'Cortex-M' if arm else 'host'} entry in {CDB_NAME} for {src}")
        near = [k for k in same if os.path.dirname(k[0]) == os.path.dirname(src)]
        return self.by_file[(near or same)[0]]

    def host(self):
        """The plain host build's flags (the first entry): cppcheck's view of the tree."""
        return next(fl for (f, a), fl in self.by_file.items() if not a)


def rel(path):
    p = os.path.relpath(os.path.abspath(os.path.join(ROOT, path)), ROOT)
    return p.replace(os.sep, "/")


def sources(top):
    out = []
    for d, _, files in os.walk(os.path.join(ROOT, top)):
        out += [rel(os.path.join(d, f)) for f in files if f.endswith(".c")]
    return sorted(out)


def run_cppcheck(args, top):
    exe = shutil.which(args.cppcheck)
    if exe is None:
        sys.exit("lint: cppcheck not found (Debian package cppcheck; tools/install-deps.sh)")
    cache = os.path.join(args.build, "lint", "cppcheck")
    os.makedirs(cache, exist_ok=True)
    cmd = [exe, "--enable=warning,style,performance,portability", "--std=c99",
           "--inline-suppr", "--quiet", "-j", str(args.jobs), "--cppcheck-build-dir=" + cache,
           "--suppress=missingIncludeSystem",
           "--template={file}\t{line}\t{id}\t{severity}\t{message}"]
    cmd += [a for a in args.cdb.host() if a.startswith(("-D", "-U", "-I"))] + [top]
    if not args.no_misra:
        cmd.insert(1, "--addon=misra")
    p = subprocess.run(cmd, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                       universal_newlines=True)
    if p.returncode != 0:
        sys.stderr.write(p.stderr)
        sys.exit("lint: cppcheck failed (exit %d)" % p.returncode)
    found = []
    for line in p.stderr.splitlines():
        parts = line.split("\t")
        if len(parts) >= 5 and parts[1].isdigit():
            found.append(("cppcheck", rel(parts[0]), parts[2], int(parts[1]), parts[4]))
        elif line.strip() and not line.startswith(("Checking ", "nofile")):
            # an addon or tool message outside the template: keep it visible
            found.append(("cppcheck", "nofile", "toolMessage", 0, line.strip()))
    return found


def tidy_one(exe, config, cdb, src):
    arm = src.startswith(ARM_DIRS) and src not in HOST_ONLY and os.path.isdir(NEWLIB)
    flags = cdb.flags(src, arm) + (ARM_TOOL_FLAGS if arm else [])
    p = subprocess.run([exe, "--quiet", "--config-file=" + config, src, "--"] + flags,
                       cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                       universal_newlines=True)
    out = []
    for line in p.stdout.splitlines():
        m = TIDY_RE.match(line)
        if m:
            rule = m.group("rules").split(",")[0]
            out.append(("clang-tidy", rel(m.group("file")), rule, int(m.group("line")),
                        line.split(": ", 2)[-1]))
    if p.returncode != 0 and not out:
        out.append(("clang-tidy", src, "toolFailure", 0, p.stderr.strip()[-300:]))
    return out


def run_tidy(args, top):
    exe = shutil.which(args.clang_tidy)
    if exe is None:
        sys.exit("lint: clang-tidy not found (Debian package clang-tidy; tools/install-deps.sh)")
    config = os.path.join(HERE, "clang-tidy.yaml")
    found = []
    with concurrent.futures.ThreadPoolExecutor(max_workers=args.jobs) as pool:
        for res in pool.map(lambda s: tidy_one(exe, config, args.cdb, s), sources(top)):
            found += res
    # a header finding is reported once per including source: count it once
    return sorted(set(found))


def load_suppressions(path):
    rules = []
    with open(path) as f:
        for raw in f:
            line = raw.split("#", 1)[0].strip()
            if not line:
                continue
            rule, _, glob = line.partition(":")
            rules.append((rule.strip(), glob.strip() or "*"))
    return rules


def suppressed(rules, finding):
    _, path, rule = finding[:3]
    return any(fnmatch.fnmatchcase(rule, r) and fnmatch.fnmatchcase(path, g) for r, g in rules)


def load_baseline(path):
    base = collections.Counter()
    if os.path.exists(path):
        with open(path) as f:
            for raw in f:
                line = raw.split("#", 1)[0].split()
                if len(line) == 4:
                    base[(line[0], line[1], line[2])] = int(line[3])
    return base


def write_baseline(path, counts):
    with open(path, "w") as f:
        f.write("# tools/lint/baseline.txt - accepted findings of make lint, one line per\n"
                "# (tool, file, rule): the count allowed. Written by make lint-baseline;\n"
                "# review every increase. Deviated rules are in suppressions.txt instead.\n")
        for key in sorted(counts):
            f.write("%s %s %s %d\n" % (key + (counts[key],)))


LAYER_INCLUDE = re.compile(r'^\s*#\s*include\s*[<"]([^">]*)[">]')
LAYER_OUTSIDE = ("host_sim/", "tests/", "fmu/")


def layering(top):
    """Dependencies run one way: nothing under firmware/ includes a header of the
    simulator or the tests, and no build rule under firmware/ names their files.
    Returns (file, line, text) of each violation; these are never baselined."""
    bad = []
    for d, _, files in os.walk(os.path.join(ROOT, top)):
        for name in files:
            path = os.path.join(d, name)
            if not name.endswith((".c", ".h", ".mk")):
                continue
            with open(path, encoding="utf-8", errors="replace") as f:
                for n, line in enumerate(f, 1):
                    if name.endswith(".mk"):
                        code = line.split("#", 1)[0]
                        hit = any(o in code for o in LAYER_OUTSIDE)
                    else:
                        m = LAYER_INCLUDE.match(line)
                        hit = m is not None and any(o in m.group(1) for o in LAYER_OUTSIDE)
                    if hit:
                        bad.append((rel(path), n, line.strip()))
    return bad


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--build", default=os.environ.get("BUILD", "build"))
    ap.add_argument("--top", default="firmware")
    ap.add_argument("--jobs", type=int, default=os.cpu_count() or 2)
    ap.add_argument("--cppcheck", default="cppcheck")
    ap.add_argument("--clang-tidy", default="clang-tidy")
    ap.add_argument("--tools", default="cppcheck,clang-tidy")
    ap.add_argument("--no-misra", action="store_true")
    ap.add_argument("--suppressions", default=os.path.join(HERE, "suppressions.txt"))
    ap.add_argument("--baseline", default=os.path.join(HERE, "baseline.txt"))
    ap.add_argument("--update-baseline", action="store_true")
    ap.add_argument("--top-rules", type=int, default=0, help="rows of the rule table (0: all)")
    ap.add_argument("--list", action="store_true", help="print every remaining finding")
    args = ap.parse_args()
    os.chdir(ROOT)
    t0 = time.time()
    layer_bad = layering(args.top)
    for f, n, text in layer_bad:
        print("%s:%d: layering: the firmware depends on the simulator or the tests: %s" % (f, n, text))
    if layer_bad:
        sys.exit("lint: FAILED: %d layering violation(s): firmware/ must not include or build "
                 "anything from host_sim/ or tests/" % len(layer_bad))
    tools = args.tools.split(",")
    if "cppcheck" in tools or "clang-tidy" in tools:
        args.cdb = CompileDB(args.build)
    found = []
    timing = {}
    for tool, fn in (("cppcheck", run_cppcheck), ("clang-tidy", run_tidy)):
        if tool in tools:
            t = time.time()
            found += fn(args, args.top)
            timing[tool] = time.time() - t

    sup = load_suppressions(args.suppressions)
    kept = [f for f in found if not suppressed(sup, f)]
    counts = collections.Counter(f[:3] for f in kept)
    base = load_baseline(args.baseline)

    raw_rule = collections.Counter((f[0], f[2]) for f in found)
    kept_rule = collections.Counter((f[0], f[2]) for f in kept)
    new = {k: counts[k] - base.get(k, 0) for k in counts if counts[k] > base.get(k, 0)}
    gone = {k: base[k] - counts.get(k, 0) for k in base
            if k[0] in tools and base[k] > counts.get(k, 0)}
    new_rule = collections.Counter()
    for k, n in new.items():
        new_rule[(k[0], k[2])] += n

    rows = sorted(raw_rule, key=lambda k: (-raw_rule[k], k))
    if args.top_rules:
        rows = rows[:args.top_rules]
    print("%-11s %-44s %6s %9s %9s %5s" % ("tool", "rule", "found", "deviated", "baseline",
                                          "new"))
    for k in rows:
        print("%-11s %-44s %6d %9d %9d %5d" % (k[0], k[1], raw_rule[k], raw_rule[k] - kept_rule[k],
                                               kept_rule[k] - new_rule[k], new_rule[k]))
    for tool in tools:
        n_raw = sum(v for k, v in raw_rule.items() if k[0] == tool)
        n_kept = sum(v for k, v in kept_rule.items() if k[0] == tool)
        n_new = sum(v for k, v in new_rule.items() if k[0] == tool)
        print("%-11s %-44s %6d %9d %9d %5d   (%.1f s)" % (tool, "TOTAL", n_raw, n_raw - n_kept,
                                                         n_kept - n_new, n_new,
                                                         timing.get(tool, 0.0)))
    if args.list:
        for f in sorted(kept):
            print("%s:%d: %s [%s] %s" % (f[1], f[3], f[0], f[2], f[4]))

    if args.update_baseline:
        write_baseline(args.baseline, counts)
        print("lint: wrote %s (%d findings in %d entries), %.1f s" % (
            rel(args.baseline), sum(counts.values()), len(counts), time.time() - t0))
        return 0
    # a tool that could not parse a file reports fewer findings, not better code
    broken = any(f[2] in PARSE_ERRORS for f in found)
    if gone and (new or broken):
        print("lint: %d baseline entries would be lowered, but not from a run with new "
              "findings or a file a tool could not parse" % len(gone))
    elif gone:
        # a fixed finding must not leave slack for a new one: the baseline follows
        # every improvement at once (only the lowered entries change)
        tight = collections.Counter(base)
        for k in sorted(gone):
            print("lint: improved: %s %s %s: %d fewer; the baseline is lowered to %d"
                  % (k + (gone[k], counts.get(k, 0))))
            tight[k] = counts.get(k, 0)
        write_baseline(args.baseline, +tight)
    if new:
        print("lint: NEW findings (not in %s):" % rel(args.baseline))
        for f in sorted(kept):
            if f[:3] in new:
                print("  %s:%d: %s [%s] %s" % (f[1], f[3], f[0], f[2], f[4]))
        print("lint: FAILED: %d new finding(s); fix them, or deviate (DEVIATIONS.md and "
              "suppressions.txt), or accept (make lint-baseline) - %.1f s"
              % (sum(new.values()), time.time() - t0))
        return 1
    print("lint: OK, no new findings (%d baselined, %d deviated) - %.1f s" % (
        sum(counts.values()), len(found) - len(kept), time.time() - t0))
    return 0


if __name__ == "__main__":
    sys.exit(main())
