#!/usr/bin/env bash
# run.sh - bounded libFuzzer runs of the tests/fuzz targets, one summary line each.
#
#   tests/fuzz/run.sh SECONDS WORKDIR TARGET...
#
# For each TARGET: WORKDIR/bin/fuzz_TARGET runs for SECONDS with the seeds of
# tests/fuzz/corpus/TARGET (read only) and the dictionary WORKDIR/TARGET.dict (the
# scenario one is generated from the key tables) or tests/fuzz/TARGET.dict
# if there is one, and the flags of tests/fuzz/TARGET.options; new inputs go to WORKDIR/corpus/TARGET (kept between runs),
# crashes to WORKDIR/artifacts/TARGET/, the log to WORKDIR/logs/TARGET.log.
# FUZZ_UPDATE_CORPUS=1 then merges into the repository's seeds only the
# inputs that add coverage (libFuzzer -merge=1). Prints execs, exec/s, cov and
# ft of libFuzzer's last status line, and crashes; exits 1 if any target
# crashed (or libFuzzer failed), 2 on a usage error.
# FUZZ_KNOWN_OPEN (see tests/fuzz/README.md) is passed through the environment.
set -uo pipefail
cd "$(dirname "$0")/../.."

if [ $# -lt 3 ]; then
  echo "usage: $0 SECONDS WORKDIR TARGET..." >&2
  exit 2
fi
secs=$1 work=$2
shift 2
fail=0
rows=()
for t in "$@"; do
  bin=$work/bin/fuzz_$t
  seeds=tests/fuzz/corpus/$t
  corpus=$work/corpus/$t
  art=$work/artifacts/$t
  log=$work/logs/$t.log
  if [ ! -x "$bin" ]; then
    echo "run.sh: $bin is missing (make fuzz-build)" >&2
    exit 2
  fi
  mkdir -p "$corpus" "$art" "$work/logs"
  rm -f "$art"/crash-* "$art"/leak-* "$art"/timeout-* "$art"/oom-* "$art"/slow-unit-*
  dict=()
  if [ -f "$work/$t.dict" ]; then dict=(-dict="$work/$t.dict")
  elif [ -f "tests/fuzz/$t.dict" ]; then dict=(-dict="tests/fuzz/$t.dict"); fi
  opts=()
  # per-target libFuzzer flags (one or more a line; later flags win)
  [ -f "tests/fuzz/$t.options" ] && read -r -a opts < <(grep -v '^#' "tests/fuzz/$t.options" | tr '\n' ' ')
  before=$(find "$corpus" -type f | wc -l)
  "$bin" -max_total_time="$secs" -print_final_stats=1 -max_len=4096 -timeout=10 \
    -rss_limit_mb=2048 -artifact_prefix="$art/" "${dict[@]}" "${opts[@]}" "$corpus" "$seeds" >"$log" 2>&1
  rc=$?
  after=$(find "$corpus" -type f | wc -l)
  execs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$log" | tail -1)
  eps=$(sed -n 's/^stat::average_exec_per_sec: *//p' "$log" | tail -1)
  cov=$(grep -Eo 'cov: [0-9]+' "$log" | tail -1 | cut -d' ' -f2)
  ft=$(grep -Eo 'ft: [0-9]+' "$log" | tail -1 | cut -d' ' -f2)
  crashes=$(find "$art" -type f \( -name 'crash-*' -o -name 'leak-*' -o -name 'timeout-*' -o -name 'oom-*' \) | wc -l)
  if [ "$rc" -ne 0 ] && [ "$crashes" -eq 0 ]; then
    crashes="? (libFuzzer exit $rc)"
  fi
  if [ "$rc" -ne 0 ] || [ "$crashes" != 0 ]; then
    fail=1
    echo "fuzz $t: FAILED, see $log; reproducer(s):" >&2
    find "$art" -type f >&2
    grep -m5 -E 'invariant violated|ERROR: |runtime error' "$log" >&2
  fi
  if [ "${FUZZ_UPDATE_CORPUS:-0}" = 1 ] && [ "$rc" -eq 0 ]; then
    n0=$(find "$seeds" -type f | wc -l)
    "$bin" -merge=1 -max_len=4096 "$seeds" "$corpus" >"$work/logs/$t.merge.log" 2>&1 ||
      { echo "fuzz $t: merge into $seeds failed, see $work/logs/$t.merge.log" >&2; fail=1; }
    n1=$(find "$seeds" -type f | wc -l)
    echo "fuzz $t: merged $((n1 - n0)) new input(s) into $seeds"
  fi
  rows+=("$(printf '%-10s %6ss %12s %9s %7s %7s %8s  %s' "$t" "$secs" "${execs:-?}" \
    "${eps:-?}" "${cov:-?}" "${ft:-?}" "+$((after - before))" "$crashes")")
done
printf '%-10s %7s %12s %9s %7s %7s %8s  %s\n' target time execs exec/s cov ft corpus crashes
printf '%s\n' "${rows[@]}"
exit $fail
