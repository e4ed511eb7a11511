#!/usr/bin/env bash
# bench.sh - print the benchmark figures quoted in the README (not pass/fail).
#  1. MIL control steps per second (wall clock: noisy machines vary; compare
#     within one run only).
#  2. Instructions per firmware control step on the host, from callgrind:
#     (Ir(N2) - Ir(N1)) / (N2 - N1), repeatable for the same binary.
set -euo pipefail
BUILD=${1:-build}
N1=2000 N2=12000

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

ir() {
  local tmp; tmp=$(mktemp -d)
  valgrind --tool=callgrind --callgrind-out-file="$tmp/cg.out" "$BUILD/bench_step" "$1" >/dev/null 2>&1
  callgrind_annotate "$tmp/cg.out" 2>/dev/null | awk '/PROGRAM TOTALS/ {gsub(",","",$1); print $1; exit}'
  rm -rf "$tmp"
}
if command -v valgrind >/dev/null; then
  a=$(ir $N1); b=$(ir $N2)
  python3 -c "print(f'firmware ctrl_f32_step on the host (x86-64, -O2, callgrind Ir): {($b-$a)/($N2-$N1):.0f} instructions/step')"
else
  echo "callgrind: valgrind not installed (apt-get install valgrind)"
fi
