#!/usr/bin/env bash
# bench-sil.sh BUILD - SIL figures, measured in one place (run it where vcan0
# exists: 'tools/vcan run -- tools/bench-sil.sh build'; make bench does).
# In the QEMU guest these are emulated (TCG) timings: compare them with each
# other, not with native numbers.
set -euo pipefail
B=${1:-build}
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"; kill $(jobs -p) 2>/dev/null || true' EXIT

# 1. raw vcan ping-pong between two processes, one 8-byte frame each way
"$B/vcan_pingpong" pong vcan0 & sleep 0.5
rtt=$("$B/vcan_pingpong" ping vcan0 3000)
wait

# 2. SIL lockstep steps per second (paper_sine, 60 s simulated = 12000 steps, no logger)
"$B/iwip-fw" paper_sine --quiet & fw=$!
t0=$(date +%s.%N)
"$B/iwip-sim" paper_sine --duration 60 --quiet 2>/dev/null
t1=$(date +%s.%N)
wait $fw

# 3. real-time period jitter of the firmware's 5 ms timerfd (paper_nominal, 7 s),
#    and the real-time / lockstep tracking ratio (issue 3's target: <= 2)
"$B/iwip-fw" paper_nominal --mode realtime --quiet --json "$tmp/fw.json" 2>/dev/null & fw=$!
"$B/iwip-sim" paper_nominal --mode realtime --quiet --json "$tmp/sim.json" 2>/dev/null
wait $fw
"$B/iwip-fw" paper_nominal --quiet & fw=$!
"$B/iwip-sim" paper_nominal --quiet --json "$tmp/lock.json" 2>/dev/null
wait $fw

python3 - "$rtt" "$t0" "$t1" "$tmp/fw.json" "$tmp/sim.json" "$tmp/lock.json" <<'PY'
import json, sys
rtt, t0, t1 = float(sys.argv[1]), float(sys.argv[2]), float(sys.argv[3])
fw, sim = json.load(open(sys.argv[4])), json.load(open(sys.argv[5]))
lock = json.load(open(sys.argv[6]))
steps = 12000
step_us = (t1 - t0) / steps * 1e6
print(f"vcan ping-pong (C, raw sockets, 2 processes): {rtt:.1f} us per round trip")
print(f"SIL lockstep paper_sine: {steps/(t1-t0):,.0f} steps/s ({step_us:.1f} us per step)")
print(f"ratio SIL step / ping-pong round trip: {step_us/rtt:.2f} (goal <= 3)")
print(f"real-time firmware period jitter |T - 5 ms|: p50 {fw['jitter_p50_us']:.0f} us, "
      f"p99 {fw['jitter_p99_us']:.0f} us, max {fw['jitter_max_us']:.0f} us, "
      f"deadline misses {fw['deadline_misses']} of {fw['periods']}; "
      f"paper_nominal RMS {sim['rms_err_pct']:.2f} %")
print(f"real-time / lockstep RMS, paper_nominal: {sim['rms_err_pct']:.2f} / "
      f"{lock['rms_err_pct']:.2f} % = {sim['rms_err_pct']/lock['rms_err_pct']:.2f} (target <= 2)")
PY
