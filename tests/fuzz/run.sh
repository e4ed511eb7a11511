#!/usr/bin/env bash
# run.sh - bounded libFuzzer runs of the tests/fuzz targets, one summary line each.
#
#   tests/fuzz/run.sh [-n RUNS] [-j JOBS] SECONDS WORKDIR TARGET...
#
# For each TARGET: WORKDIR/bin/fuzz_TARGET runs for SECONDS with the seeds of
# tests/fuzz/corpus/TARGET (read only) and the dictionary WORKDIR/TARGET.dict (the
# scenario one is generated from the key tables) or tests/fuzz/TARGET.dict
# if there is one, and the flags of tests/fuzz/TARGET.options; new inputs go to WORKDIR/corpus/TARGET (kept between runs),
# crashes to WORKDIR/artifacts/TARGET/, the log to WORKDIR/logs/TARGET.log.
#   -n RUNS  run until RUNS executions instead (libFuzzer -runs=RUNS, which
#            counts the corpus loading too and stops at exactly RUNS); SECONDS
#            is then only a cap (0 = none), and a target that stops short of
#            RUNS (the cap, or libFuzzer giving up) fails.
#   -j JOBS  run up to JOBS targets at once (default 1), each one libFuzzer
#            process on one core, so each target's figures are its own.
# FUZZ_UPDATE_CORPUS=1 then merges into the repository's seeds only the
# inputs that add coverage (libFuzzer -merge=1). Prints per target the wall
# time, execs, exec/s, cov and ft of libFuzzer's last status line, the corpus
# (files in WORKDIR/corpus/TARGET, and how many this run added) and crashes;
# exits 1 if any target crashed (or libFuzzer failed, or did fewer than RUNS
# executions), 2 on a usage error.
# FUZZ_KNOWN_OPEN (see tests/fuzz/README.md) is passed through the environment.
set -uo pipefail
cd "$(dirname "$0")/../.."

usage() {
  echo "usage: $0 [-n RUNS] [-j JOBS] SECONDS WORKDIR TARGET..." >&2
  exit 2
}
runs=0 jobs=1
while getopts 'n:j:' o; do
  case $o in
    n) runs=$OPTARG ;;
    j) jobs=$OPTARG ;;
    *) usage ;;
  esac
done
shift $((OPTIND - 1))
[ $# -lt 3 ] && usage
case $runs$jobs in *[!0-9]*) usage ;; esac
[ "$jobs" -ge 1 ] || usage
secs=$1 work=$2
shift 2
case $secs in '' | *[!0-9]*) usage ;; esac
# -max_total_time=0 is "no limit": only with -n, never an unbounded time run
[ "$secs" -eq 0 ] && [ "$runs" -eq 0 ] && usage
for t in "$@"; do
  if [ ! -x "$work/bin/fuzz_$t" ]; then
    echo "run.sh: $work/bin/fuzz_$t is missing (make fuzz-build)" >&2
    exit 2
  fi
done
mkdir -p "$work/logs"

# one target: its log, then its summary row in WORKDIR/logs/TARGET.row; 0 = pass
run_one() {
  local t=$1 bin=$work/bin/fuzz_$1 seeds=tests/fuzz/corpus/$1 corpus=$work/corpus/$1
  local art=$work/artifacts/$1 log=$work/logs/$1.log fail=0
  mkdir -p "$corpus" "$art"
  rm -f "$art"/crash-* "$art"/leak-* "$art"/timeout-* "$art"/oom-* "$art"/slow-unit-*
  local dict=()
  if [ -f "$work/$t.dict" ]; then dict=(-dict="$work/$t.dict")
  elif [ -f "tests/fuzz/$t.dict" ]; then dict=(-dict="tests/fuzz/$t.dict"); fi
  local opts=() limit=()
  # per-target libFuzzer flags (one or more a line; later flags win)
  [ -f "tests/fuzz/$t.options" ] && read -r -a opts < <(grep -v '^#' "tests/fuzz/$t.options" | tr '\n' ' ')
  [ "$runs" -gt 0 ] && limit=(-runs="$runs")
  local before t0 t1 rc after execs eps cov ft crashes
  before=$(find "$corpus" -type f | wc -l)
  t0=$(date +%s)
  "$bin" -max_total_time="$secs" "${limit[@]}" -print_final_stats=1 -max_len=4096 -timeout=10 \
    -rss_limit_mb=2048 -artifact_prefix="$art/" "${dict[@]}" "${opts[@]}" "$corpus" "$seeds" >"$log" 2>&1
  rc=$?
  t1=$(date +%s)
  after=$(find "$corpus" -type f | wc -l)
  execs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$log" | tail -1)
  eps=$(sed -n 's/^stat::average_exec_per_sec: *//p' "$log" | tail -1)
  # the last status line ("#N  NEW/REDUCE/pulse/DONE  cov: .. ft: .."), not the dictionary
  local status
  status=$(grep -E '^#[0-9]+[[:space:]].* cov: [0-9]+ ft: [0-9]+' "$log" | tail -1)
  cov=$(grep -Eo 'cov: [0-9]+' <<<"$status" | cut -d' ' -f2)
  ft=$(grep -Eo 'ft: [0-9]+' <<<"$status" | cut -d' ' -f2)
  crashes=$(find "$art" -type f \( -name 'crash-*' -o -name 'leak-*' -o -name 'timeout-*' -o -name 'oom-*' \) | wc -l)
  if [ "$rc" -ne 0 ] && [ "$crashes" -eq 0 ]; then
    crashes="? (libFuzzer exit $rc)"
  fi
  if [ "$rc" -ne 0 ] || [ "$crashes" != 0 ]; then
    fail=1
    {
      echo "fuzz $t: FAILED, see $log; reproducer(s):"
      find "$art" -type f
      grep -m5 -E 'invariant violated|ERROR: |runtime error' "$log"
    } >&2
  elif [ "$runs" -gt 0 ] && [ "${execs:-0}" -lt "$runs" ]; then
    fail=1
    crashes="0, SHORT: ${execs:-0} < $runs runs"
    echo "fuzz $t: FAILED, ${execs:-0} of the required $runs executions (cap ${secs}s), see $log" >&2
  fi
  if [ "${FUZZ_UPDATE_CORPUS:-0}" = 1 ] && [ "$rc" -eq 0 ]; then
    local n0 n1
    n0=$(find "$seeds" -type f | wc -l)
    "$bin" -merge=1 -max_len=4096 "$seeds" "$corpus" >"$work/logs/$t.merge.log" 2>&1 ||
      { echo "fuzz $t: merge into $seeds failed, see $work/logs/$t.merge.log" >&2; fail=1; }
    n1=$(find "$seeds" -type f | wc -l)
    echo "fuzz $t: merged $((n1 - n0)) new input(s) into $seeds"
  fi
  printf '%-10s %7ss %12s %9s %7s %7s %7s %6s  %s\n' "$t" "$((t1 - t0))" "${execs:-?}" \
    "${eps:-?}" "${cov:-?}" "${ft:-?}" "$after" "+$((after - before))" "$crashes" >"$work/logs/$t.row"
  return $fail
}

fail=0
running=0
for t in "$@"; do
  rm -f "$work/logs/$t.row" "$work/logs/$t.rc"
  if [ "$jobs" -le 1 ]; then
    run_one "$t"; echo $? >"$work/logs/$t.rc"
  else
    # at most JOBS at once; each writes its own verdict (TARGET.rc)
    if [ "$running" -ge "$jobs" ]; then wait -n; running=$((running - 1)); fi
    { run_one "$t"; echo $? >"$work/logs/$t.rc"; } &
    running=$((running + 1))
  fi
done
wait
printf '%-10s %8s %12s %9s %7s %7s %7s %6s  %s\n' target wall execs exec/s cov ft corpus new crashes
for t in "$@"; do
  if [ -f "$work/logs/$t.row" ]; then cat "$work/logs/$t.row"
  else printf '%-10s  (no summary: see %s)\n' "$t" "$work/logs/$t.log"; fi
  [ "$(cat "$work/logs/$t.rc" 2>/dev/null)" = 0 ] || fail=1
done
[ "$runs" -gt 0 ] && echo "(required: $runs executions per target)"
exit $fail
