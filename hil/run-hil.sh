#!/usr/bin/env bash
# run-hil.sh - one HIL run: the board on IFACE, iwip-sim playing the plant, the
# whole bus logged, then the run summary from the log. See hil/README.md.
set -euo pipefail
cd "$(dirname "$0")/.."

usage() {
  cat <<'USAGE'
usage: hil/run-hil.sh [options] [SCENARIO] [-- IWIP-SIM-OPTIONS...]

With the board flashed (hil/flash.sh) and IFACE up (hil/can0-up.sh):
  1. records the bus:  PYTHONPATH=tools python3 -m iwip_tools.log -i socketcan -c IFACE OUT.log
  2. plays the plant:  build/iwip-sim SCENARIO --iface IFACE --mode MODE --trace OUT.csv --json OUT.json
  3. stops the logger (SIGTERM: it writes what is queued) and prints
     PYTHONPATH=tools python3 -m iwip_tools.report OUT.log
SCENARIO (default paper_sine) should name the calibration the image was built
with (hil/flash.sh --calib): the board's calibration is compiled in, and the
simulator records the one the scenario names.

options:
  -i, --iface IF       CAN interface (default can0)
  -m, --mode MODE      realtime (default; image iwip-fw) or lockstep (image
                       iwip-fw-lockstep, flashed with hil/flash.sh --lockstep)
  -o, --out DIR        output directory (default build/hil/SCENARIO-DATE)
  -d, --duration S     override the scenario's duration
  -n, --dry-run        print the commands, run nothing
  -h, --help
Anything after -- goes to iwip-sim (e.g. -- --seed 3 --set plant.theta1_0_deg=1).

exit status: iwip-sim's (0 ran; 3 CAN error; 4 firmware silent: board not
flashed, not powered, wrong bit rate or wiring), 1 missing build or interface,
2 bad arguments.
USAGE
}

iface=can0 mode=realtime out="" duration="" dry=0 scenario=paper_sine
sim_extra=()
while [ $# -gt 0 ]; do
  case "$1" in
    -i|--iface) iface=${2:?--iface needs a value}; shift 2 ;;
    -m|--mode) mode=${2:?--mode needs a value}; shift 2 ;;
    -o|--out) out=${2:?--out needs a value}; shift 2 ;;
    -d|--duration) duration=${2:?--duration needs a value}; shift 2 ;;
    -n|--dry-run) dry=1; shift ;;
    -h|--help) usage; exit 0 ;;
    --) shift; sim_extra=("$@"); break ;;
    -*) echo "run-hil: unknown option '$1' (try --help)" >&2; exit 2 ;;
    *) scenario=$1; shift ;;
  esac
done
case "$mode" in
  realtime|lockstep) ;;
  *) echo "run-hil: --mode must be realtime or lockstep" >&2; exit 2 ;;
esac
PYTHON=${PYTHON:-python3}
SIM=${IWIP_SIM:-build/iwip-sim}
name=$(basename "${scenario%.ini}")
[ -n "$out" ] || out="build/hil/$name-$(date +%Y%m%d-%H%M%S)"

if [ "$dry" -eq 0 ]; then
  [ -x "$SIM" ] || { echo "run-hil: $SIM is not built: make build/iwip-sim" >&2; exit 1; }
  [ -e "/sys/class/net/$iface" ] || {
    echo "run-hil: no interface '$iface': plug in the adapter and run hil/can0-up.sh $iface" >&2
    exit 1; }
  grep -q up "/sys/class/net/$iface/operstate" 2>/dev/null || {
    echo "run-hil: '$iface' is not up: hil/can0-up.sh $iface" >&2; exit 1; }
  mkdir -p "$out"
fi

log_cmd=(env PYTHONPATH=tools "$PYTHON" -m iwip_tools.log -i socketcan -c "$iface" "$out/$name.log")
sim_cmd=("$SIM" "$scenario" --iface "$iface" --mode "$mode" --trace "$out/$name.csv"
         --json "$out/$name.json")
[ -z "$duration" ] || sim_cmd+=(--duration "$duration")
sim_cmd+=("${sim_extra[@]}")
rep_cmd=(env PYTHONPATH=tools "$PYTHON" -m iwip_tools.report "$out/$name.log")

if [ "$dry" -eq 1 ]; then
  echo "+ ${log_cmd[*]} &"
  echo "+ ${sim_cmd[*]}"
  echo "+ kill -TERM <logger>"
  echo "+ ${rep_cmd[*]}"
  exit 0
fi

logger_pid=""
stop_logger() {
  if [ -n "$logger_pid" ] && kill -0 "$logger_pid" 2>/dev/null; then
    kill -TERM "$logger_pid" 2>/dev/null || true
    wait "$logger_pid" 2>/dev/null || true
  fi
  logger_pid=""
}
trap stop_logger EXIT
trap 'stop_logger; exit 130' INT
trap 'stop_logger; exit 143' TERM

echo "+ ${log_cmd[*]} &"
"${log_cmd[@]}" &
logger_pid=$!
sleep 1 # the logger's socket is open before the first frame of the run
kill -0 "$logger_pid" 2>/dev/null || { echo "run-hil: the logger did not start" >&2; exit 1; }

echo "+ ${sim_cmd[*]}"
rc=0
"${sim_cmd[@]}" || rc=$?
stop_logger
if [ "$rc" -eq 4 ]; then
  echo "run-hil: the board did not answer (heartbeat 0x701 / commands 0x120): flashed with the" >&2
  echo "  image for --mode $mode? powered? 'candump $iface' should show 0x701 every 100 ms" >&2
fi
if [ -s "$out/$name.log" ]; then
  echo "+ ${rep_cmd[*]}"
  "${rep_cmd[@]}" || true
fi
echo "run-hil: trace $out/$name.csv, summary $out/$name.json, bus log $out/$name.log"
exit "$rc"
