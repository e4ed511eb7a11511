#!/usr/bin/env bash
# bench.sh - print the benchmark figures quoted in the README (not pass/fail).
#  1. MIL control steps per second (wall clock: noisy machines vary; compare
#     within one run only).
#  2. Instructions per firmware control step on the host, from callgrind
#     (collection toggled on inside the law's step only), repeatable.
set -euo pipefail
BUILD=${1:-build}

dur=600
t0=$(date +%s.%N)
out=$("$BUILD/mil" paper_sine --duration $dur --quiet --json -)
t1=$(date +%s.%N)
steps=$(python3 -c 'import json,sys; print(json.load(sys.stdin)["steps"])' <<<"$out")
python3 - "$steps" "$t0" "$t1" <<'PY'
import sys
steps, t0, t1 = int(sys.argv[1]), float(sys.argv[2]), float(sys.argv[3])
print(f"MIL paper_sine, {steps} steps ({steps*0.005:.0f} s simulated): "
      f"{steps/(t1-t0):,.0f} control steps/s wall ({(t1-t0)*1e6/steps:.2f} us/step incl. plant RK4 x10)")
PY

# callgrind counts only inside the law's step (conversion + core), over the
# paper_sine MIL vector replayed by the host PIL reference
if command -v valgrind >/dev/null; then
  tmp=$(mktemp -d)
  "$BUILD/mil" paper_sine -q --pil-vec "$tmp/v.vec"
  valgrind --tool=callgrind --toggle-collect=f32_step --callgrind-out-file="$tmp/cg.out" \
    "$BUILD/cross/host/pil_f32" "$tmp/v.vec" "$tmp/r.out" 2>"$tmp/log" >/dev/null
  ir=$(callgrind_annotate "$tmp/cg.out" 2>/dev/null | awk '/PROGRAM TOTALS/ && !n {gsub(",","",$1); print $1; n=1}')
  steps=$(sed -n 's/.*pil_host: \([0-9]*\) steps.*/\1/p' "$tmp/log")
  python3 -c "print(f'firmware law step (float) on the host (x86-64, -O2, callgrind Ir, paper_sine, $steps steps): {$ir/$steps:.0f} instructions/step')"
  # each law's core step inside a MIL run (the yardsticks are host-only: no QEMU figure)
  for law in hosm:ctrl_f32_step lqg:lqg_f32_step sta:sta_f32_step; do
    name=${law%%:*} fn=${law##*:}
    valgrind --tool=callgrind --toggle-collect="$fn" --callgrind-out-file="$tmp/cg.$name" \
      "$BUILD/mil" paper_sine -q --set calib.law="$name" 2>/dev/null
    # (awk reads to the end: an early exit would SIGPIPE callgrind_annotate under pipefail)
    ir=$(callgrind_annotate "$tmp/cg.$name" 2>/dev/null | awk '/PROGRAM TOTALS/ && !n {gsub(",","",$1); print $1; n=1}')
    python3 -c "print(f'control core step, law $name ($fn), host x86-64 -O2, callgrind Ir, paper_sine MIL, 1400 steps: {$ir/1400:.0f} instructions/step')"
  done
  rm -rf "$tmp"
else
  echo "callgrind: valgrind not installed (apt-get install valgrind)"
fi
