#!/usr/bin/env python3
"""stack_usage.py - worst-case stack depth of a function in a Cortex-M image,
from GCC's -fstack-usage (.su files, also those of the LTO link) and the call
graph read from the disassembly (arm-none-eabi-objdump -d).

    tools/stack_usage.py ELF ROOT [ROOT...] [--su DIR] [--indirect F,G,...]

Each direct call (bl/b to a symbol) is an edge. An indirect call (blx rN) can
reach any function named with --indirect (e.g. the control law's ops and the
CAN port's ops): the worst of them is taken, which is an upper bound. A
function without a .su entry (libgcc, newlib) counts with the stack its
disassembly reserves (push/sub sp), also an upper bound for leaf helpers.
Recursion is reported as an error. Prints, per root, the depth in bytes and
the deepest path; exit 1 if a root is missing or the graph has a cycle."""
import argparse
import glob
import re
import subprocess
import sys

FUNC = re.compile(r"^([0-9a-f]+) <([^>]+)>:$")
CALL = re.compile(r"\s(bl|b|b\.w)\s+[0-9a-f]+ <([^>+]+)>")
BLX = re.compile(r"\sblx\s+r\d+")
PUSH = re.compile(r"\s(push|stmdb\s+sp!),?\s*\{([^}]*)\}")
VPUSH = re.compile(r"\svpush\s*\{([^}]*)\}")
SUBSP = re.compile(r"\ssub(?:\.w|w)?\s+sp,\s*(?:sp,\s*)?#(\d+)")


def base(name):
    return name.split(".")[0]


def parse_su(paths):
    su = {}
    for p in paths:
        with open(p) as f:
            for line in f:
                parts = line.rstrip("\n").split("\t")
                if len(parts) < 2:
                    continue
                name = parts[0].rsplit(":", 1)[-1]
                su[name] = max(su.get(name, 0), int(parts[1]))
    return su


def regcount(s):
    n = 0
    for r in s.split(","):
        r = r.strip()
        if "-" in r:
            a, b = r.split("-")
            n += int(b[1:]) - int(a[1:]) + 1
        elif r:
            n += 1
    return n


def parse_objdump(elf, objdump):
    out = subprocess.run([objdump, "-d", "--no-show-raw-insn", elf], check=True,
                         capture_output=True, text=True).stdout
    calls, indirect, frame = {}, set(), {}
    cur = None
    for line in out.splitlines():
        m = FUNC.match(line)
        if m:
            cur = m.group(2)
            calls.setdefault(cur, set())
            frame[cur] = 0
            continue
        if cur is None:
            continue
        c = CALL.search(line)
        # bl = call; b/b.w to another function's symbol = tail call
        if c and c.group(2) != cur:
            calls[cur].add(c.group(2))
        if BLX.search(line):
            indirect.add(cur)
        p = PUSH.search(line)
        if p:
            frame[cur] += 4 * regcount(p.group(2))
        v = VPUSH.search(line)
        if v:
            frame[cur] += 4 * regcount(v.group(1))
        s = SUBSP.search(line)
        if s:
            frame[cur] += int(s.group(1))
    return calls, indirect, frame


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("elf")
    ap.add_argument("roots", nargs="+")
    ap.add_argument("--su", action="append",
                    help="a .su file or glob (repeatable; default: ELF.*.su, which is what "
                         "an -flto -fstack-usage link writes)")
    ap.add_argument("--indirect", default="", help="comma-separated possible targets of blx")
    ap.add_argument("--objdump", default="arm-none-eabi-objdump")
    a = ap.parse_args()
    pats = a.su or [a.elf + ".*.su"]
    files = sorted({f for p in pats for f in glob.glob(p, recursive=True)})
    if not files:
        print(f"stack_usage: no .su files for {a.elf} (build with -fstack-usage)", file=sys.stderr)
        return 1
    su = parse_su(files)
    calls, indirect, frame = parse_objdump(a.elf, a.objdump)
    ind = [f for f in a.indirect.split(",") if f]
    names = set(calls)

    def resolve(n):
        if n in names:
            return n
        cand = [m for m in names if base(m) == n]
        return cand[0] if cand else None

    ind = [resolve(f) for f in ind]
    if None in ind:
        print(f"stack_usage: an --indirect function is not in {a.elf}", file=sys.stderr)
        return 1
    memo, onpath = {}, set()

    def own(f):
        if f in su:
            return su[f], "su"
        if base(f) in su and f.startswith(base(f) + "."):
            return su[base(f)], "su"
        return frame.get(f, 0), "asm"

    def depth(f):
        if f in memo:
            return memo[f]
        if f in onpath:
            raise RecursionError(f)
        onpath.add(f)
        succ = set(calls.get(f, ()))
        if f in indirect:
            succ |= set(ind)
        best, path = 0, []
        for g in sorted(succ):
            if g == f:
                continue
            d, p = depth(g)
            if d > best:
                best, path = d, p
        onpath.discard(f)
        memo[f] = (own(f)[0] + best, [f] + path)
        return memo[f]

    rc = 0
    starred = False
    for r in a.roots:
        f = resolve(r)
        if f is None:
            print(f"stack_usage: {r}: not in {a.elf}", file=sys.stderr)
            rc = 1
            continue
        try:
            d, path = depth(f)
        except RecursionError as e:
            print(f"stack_usage: recursion through {e}", file=sys.stderr)
            return 1
        starred |= any(own(p)[1] == "asm" for p in path)
        detail = " > ".join(f"{p}({own(p)[0]}{'' if own(p)[1] == 'su' else '*'})" for p in path)
        print(f"{r}: {d} bytes worst case: {detail}")
    if starred:
        print("  (*: no .su entry; frame read from the disassembly's push/sub sp)")
    return rc


if __name__ == "__main__":
    sys.exit(main())
