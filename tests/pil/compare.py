#!/usr/bin/env python3
"""compare.py TARGET HOST - compare two files of C2 lines (8 hex digits of
IEEE-754 float bits). Exit 0 if bit-exact, else report the first differing
step, how many steps differ, and the max difference in ULPs and in N m."""
import struct
import sys


def load(path):
    with open(path) as f:
        return [int(l, 16) for l in f.read().split()]


def f32(b):
    return struct.unpack("<f", struct.pack("<I", b))[0]


def ordered(b):
    # map float bits to a monotonic integer line, so |a-b| counts ULPs
    return (0x80000000 - (b & 0x7FFFFFFF)) if b & 0x80000000 else 0x80000000 + b


def main():
    t, h = load(sys.argv[1]), load(sys.argv[2])
    if len(t) != len(h):
        print(f"PIL: length mismatch target {len(t)} host {len(h)} steps")
    n = min(len(t), len(h))
    diff = [k for k in range(n) if t[k] != h[k]]
    if not diff and len(t) == len(h) and n > 0:
        print(f"PIL: bit-exact, {n} steps")
        return 0
    if diff:
        k0 = diff[0]
        ulps = [abs(ordered(t[k]) - ordered(h[k])) for k in diff]
        absd = [abs(f32(t[k]) - f32(h[k])) for k in diff]
        kmax = diff[max(range(len(diff)), key=lambda i: absd[i])]
        print(f"PIL: NOT bit-exact: {len(diff)} of {n} steps differ")
        print(f"  first differing step k={k0} (t={k0 * 0.005:.3f} s): "
              f"target {t[k0]:08x} ({f32(t[k0]):.9g}) host {h[k0]:08x} ({f32(h[k0]):.9g}), "
              f"{abs(ordered(t[k0]) - ordered(h[k0]))} ULP")
        print(f"  max difference: {max(ulps)} ULP; {max(absd):.6g} N m at step {kmax} "
              f"(target {f32(t[kmax]):.9g}, host {f32(h[kmax]):.9g})")
        print(f"  max |C2| host {max(abs(f32(x)) for x in h):.6g} N m")
    return 1


if __name__ == "__main__":
    sys.exit(main())
