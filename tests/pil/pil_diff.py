#!/usr/bin/env python3
"""pil_diff.py TARGET HOST - describe how two PIL result files differ:
how many steps, the first one, and the largest difference of the torque
(word 1, C2 in 1e-8 N m), against the largest torque of the host run. The
record's size is the contract's, read from pil_vec.h."""
import pathlib
import re
import struct
import sys

VEC_H = pathlib.Path(__file__).resolve().parents[2] / "firmware/port/cortex-m/pil_vec.h"
WORDS = int(re.search(r"#define PIL_OUT_WORDS (\d+)u", VEC_H.read_text()).group(1))
C2 = 1  # law_out_t: cmd, c2, mode


def records(path):
    with open(path, "rb") as f:
        b = f.read()
    n = len(b) // (4 * WORDS)
    return [struct.unpack_from(f"<{WORDS}I", b, 4 * WORDS * k) for k in range(n)]


def s32(u):
    return u - (1 << 32) if u & 0x80000000 else u


def main():
    t, h = records(sys.argv[1]), records(sys.argv[2])
    if len(t) != len(h):
        return print(f"{len(t)} vs {len(h)} steps")
    diff = [k for k in range(len(t)) if t[k] != h[k]]
    if not diff:
        return print("identical")
    cmd = max(abs(s32(t[k][C2]) - s32(h[k][C2])) for k in diff)
    top = max(abs(s32(r[C2])) for r in h)
    print(f"{len(diff)}/{len(t)} steps differ from step {diff[0]}; "
          f"max |dC2| {cmd * 1e-8:.3g} N m (max |C2| {top * 1e-8:.3g} N m)")


if __name__ == "__main__":
    sys.exit(main())
