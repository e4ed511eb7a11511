"""iwip-faults: one scenario through every fault class of the gateway, in SIL.

Runs `python -m iwip_tools.sil SCENARIO --gateway RULE ...` (firmware on
vcan0, simulator on vcan1, the fault gateway between them; lockstep) once per
case: a clean baseline through a gateway without rules, random loss of the
encoder (SIM_Encoder 0x110, plant -> firmware) at 1 %, 5 % and 20 %, bursts of
2, 5 and 50 frames (every 200 frames from SYNC 400 = t 2 s), delays of 1 and
4 ms, 1 % one-bit corruption, a stuck encoder and encoder silence (both from
SYNC 400), the silence repeated --repeat times (noise seeds 1, 2, ...); then the
control plane (issue 14): a SYNC storm (each SYNC from 400 on arrives 5 times), an
encoder flood (80 extra copies of every encoder frame for 10 periods from SYNC 400:
more frames than the firmware takes in a period), a second firmware joining
once the run has 400 rows, the simulator killed then, and forged control
frames (an unprotected TOOL_FwControl reset and TOOL_SimControl Stop, ones with
a bad CRC, an encoder frame with a bad CRC) sent then.

For each run it prints one row: still tracking (no fall) and the RMS error
(t >= 3 s, % of the amplitude), the faults injected (the gateway's JSON), what
the firmware detected (iwip-fw --json: rx_bad_crc, rx_lost, rx_repeated,
rx_wrong_seq, samples not accepted = rx_sync - rx_encoder, and enc_missing,
enc_stale_max, enc_implausible, enc_sync_mismatch, faults, fault_cause,
safe_state_step where the firmware reports them, else n/a), the step of the
safe state (motor torque exactly 0 in the trace from that row to the end; and the
firmware's own safe_state_step) and its latency from the fault onset, in
periods. The onset is the step of the first frame the gateway faulted (its
EncSync, read from the fault log); with at_sync=S that is S + 1, the encoder
frame of step k being sent before SYNC k. Then it checks the targets:
  corruption  every corrupted frame detected: injected == firmware rx_bad_crc
  loss 5 %    no fall and RMS <= 2x the clean RMS
  silence     safe state within N = 3 encoder periods of the onset, every run
  control     syncstorm: SCHEDULE (fault_cause 0x100) at the onset; encflood:
              BUS_FLOOD (0x80) within 2 periods; secondfw: ID_CLASH (0x200) in the
              running firmware and the drive's fault (iwip-sim status 7); simkill:
              SCHEDULE in the firmware (its watchdog, no SYNC); forgery: still
              tracking, no fault, every forged frame refused
Writes the table as JSON and CSV (--out DIR/faults.{json,csv}) and keeps every
run's trace, summaries and fault log in DIR. Exit 0 if every target holds, 1 if
one does not, 2/3 usage or run errors.

Why lockstep: deterministic (a clean run through the gateway gives the very
trace of a direct run), and the onset and the safe state are exact SYNC steps.
Every fault here acts on 0x110 only, so SYNC and FW_MotorCmd always pass and
the lockstep cannot stall; the runner turns iwip-sim's --step-timeout off
(sil.py's default with a gateway is 500 ms, for rules that drop SYNC or
commands) so that a slow step on a loaded host is waited for, not skipped.
Real time through the Python gateway is not usable in the TCG guest (the
gateway forwards a few hundred frames/s there; real time needs ~3 200). In
lockstep a delay is measured against the step, not the wall clock: SYNC is not
delayed, so an encoder frame delayed by 1 or 4 ms misses its own step and is
used one period late (a lockstep step through the gateway takes ~30 ms of wall
time in the guest, so both delays give the same one-sample transport delay).
"""
from __future__ import annotations

import argparse
import concurrent.futures
import csv
import json
import math
import os
import subprocess
import sys
import time

from . import protocol, trace
from .common import TE

ENC = protocol.frame_id("SIM_Encoder")   # 0x110 in the DBC
SYNC_ID = protocol.frame_id(protocol.SYNC)
N_PERIODS = 3          # the silence target: safe state within N encoder periods
FW_KEYS_NEW = ("enc_missing", "enc_stale_max", "enc_implausible", "enc_sync_mismatch",
               "fault_cause", "safe_state_step")


def cases(repeat: int, onset_sync: int):
    """(name, rules, kind, seed override or None)."""
    e = f"id=0x{ENC:03X},dir=p2f"
    at = f"at_sync={onset_sync}"
    out: list[tuple[str, list[str], str | None, int | None]] = [("clean", ["none"], None, None)]
    for p in (1, 5, 20):
        out.append((f"loss{p}", [f"{e},kind=drop,rate={p / 100:g},seed=1"], "drop", None))
    for b in (2, 5, 50):
        out.append((f"burst{b}", [f"{e},kind=burst,len={b},every=200,{at}"], "burst", None))
    for ms in (1, 4):
        out.append((f"delay{ms}ms", [f"{e},kind=delay,ms={ms}"], "delay", None))
    out.append(("corrupt1", [f"{e},kind=corrupt,rate=0.01,bits=1,seed=1"], "corrupt", None))
    out.append(("stuck", [f"{e},kind=stuck,{at}"], "stuck", None))
    for i in range(repeat):
        out.append((f"silence{i + 1}", [f"{e},kind=silence,{at}"], "silence", i + 1))
    out.append(("syncstorm", [f"id=0x{SYNC_ID:03X},dir=p2f,kind=duplicate,copies=4,{at}"], "syncstorm",
                None))
    out.append(("encflood", [f"{e},kind=duplicate,copies=80,{at},until_sync={onset_sync + 10}"],
                "encflood", None))
    for name in ("secondfw", "simkill", "forgery"):
        out.append((name, ["none"], name, None))
    return out


# the frames of the forgery case: (bus side, cansend frame, what it is)
FORGED = (("fw", "202#01", "TOOL_FwControl reset, the old 1-byte frame"),
          ("fw", "202#0100000000000000", "TOOL_FwControl reset, 8 bytes, bad CRC"),
          ("fw", "110#0000000000001000", "SIM_Encoder, bad CRC"),
          ("plant", "201#02", "TOOL_SimControl Stop, the old frame"),
          ("plant", "201#0200000000000000", "TOOL_SimControl Stop, bad CRC"))
ACTION_ROWS = 400      # the action cases act once the trace has this many rows
ACTIONS = {"secondfw": f"a second iwip-fw on the firmware bus at row {ACTION_ROWS}",
           "simkill": f"iwip-sim killed (SIGKILL) at row {ACTION_ROWS}",
           "forgery": f"forged control frames at row {ACTION_ROWS}"}
ROW_BYTES = 258        # one trace row, about


def _act(kind, a, pair, base, sim_pid_of):
    """The action of a control-plane case, once the run has ACTION_ROWS rows;
    returns the second firmware's process (secondfw) or None."""
    part = base + ".csv.part"
    t_end = time.monotonic() + 600
    while time.monotonic() < t_end:
        try:
            if os.path.getsize(part) > ACTION_ROWS * ROW_BYTES:
                break
        except OSError:
            pass
        time.sleep(0.05)
    else:
        return None
    build = os.environ.get("IWIP_BUILD", "build")
    if kind == "secondfw":
        return subprocess.Popen([os.path.join(build, "iwip-fw"), a.scenario, "--iface", pair[0],
                                 "--quiet", "--json", base + ".fw2.json"])
    if kind == "simkill":
        pid = sim_pid_of(base + ".csv")
        if pid is not None:
            os.kill(pid, 9)
    if kind == "forgery":
        for side, frame, _ in FORGED:
            subprocess.call(["cansend", pair[0] if side == "fw" else pair[1], frame])
    return None


def _sim_pid(trace):
    """The pid of the iwip-sim writing this trace (from /proc)."""
    for d in os.listdir("/proc"):
        if not d.isdigit():
            continue
        try:
            with open(f"/proc/{d}/cmdline", "rb") as f:
                argv = f.read().split(b"\0")
        except OSError:
            continue
        if argv and argv[0].endswith(b"iwip-sim") and trace.encode() in argv:
            return int(d)
    return None


def _load(path):
    try:
        with open(path) as f:
            return json.load(f)
    except (OSError, ValueError):
        return None


def _trace_safe_step(path, onset):
    """First step >= onset from which the motor's torque stays exactly 0: the
    trace's t_motor (Kt i: an open drive has i = 0), or c2 in a trace without
    it (before the motor model, c2 was the torque command; now it is the net
    torque on the wheel, bearing friction included, which a coasting wheel
    does not bring to 0)."""
    try:
        d = trace.load(path)
    except trace.TraceError:
        return None
    col = "t_motor" if "t_motor" in d.dtype.names else "c2"
    safe = None
    for t, tq in zip(d["t"], d[col]):
        k = int(round(float(t) / TE))
        if onset is not None and k < onset:
            continue
        if float(tq) == 0.0:
            if safe is None:
                safe = k
        else:
            safe = None
    return safe


def _onset(fault_log):
    """EncSync of the first encoder frame the gateway faulted (None: no fault)."""
    try:
        with open(fault_log) as f:
            for r in csv.DictReader(f):
                if int(r["id"], 16) == ENC and r["before"]:
                    d = bytes.fromhex(r["before"])
                    return d[4] | (d[5] << 8)
    except (OSError, ValueError, KeyError):
        pass
    return None


def run_case(case, a, pair, outdir):
    name, rules, kind, seed = case
    base = os.path.join(outdir, name)
    cmd = [sys.executable, "-m", "iwip_tools.sil", a.scenario, "--mode", "lockstep",
           "--channel", pair[0], "--plant-channel", pair[1], "--duration", str(a.duration),
           "--trace", base + ".csv", "--json", base + ".json", "--fw-json", base + ".fw.json",
           # only 0x110 is faulted: every step gets its command, so no step may be
           # skipped (a loaded host stalls a step for > 200 ms now and then)
           "--step-timeout", "0", "--sim-timeout", "10000"]
    if seed is not None:
        cmd += ["--seed", str(seed)]
    for r in rules:
        cmd += ["--gateway", r]
    # a former run's files would be taken for this one's (the action cases
    # wait for the trace to grow)
    for ext in (".csv", ".csv.part", ".json", ".fw.json", ".fw2.json", ".faults.json",
                ".faults.csv"):
        try:
            os.unlink(base + ext)
        except FileNotFoundError:
            pass
    t0 = time.monotonic()
    fw2 = None
    with open(base + ".out", "w") as out:
        p = subprocess.Popen(cmd, stdout=out, stderr=subprocess.STDOUT)
        if kind in ACTIONS:
            fw2 = _act(kind, a, pair, base, _sim_pid)
        rc = p.wait()
        if fw2 is not None:
            try:
                fw2.wait(30)
            except subprocess.TimeoutExpired:
                fw2.kill()
                fw2.wait()
    wall = time.monotonic() - t0
    sim, fw, gw = _load(base + ".json"), _load(base + ".fw.json"), _load(base + ".faults.json")
    row = {"case": name, "rule": "; ".join(rules), "rc": rc, "wall_s": round(wall, 1)}
    if kind in ACTIONS:
        row["rule"] = ACTIONS[kind]
    if kind == "simkill" and sim is None and fw is not None and gw is not None:
        sim = {"fell": False, "rms_err_pct": None, "seed": None}  # killed: no summary
        row["sim_killed"] = True
    if sim is None or fw is None or gw is None:
        row["error"] = f"run failed (status {rc}), see {base}.out"
        return row
    if fw2 is not None:
        row["fw2"] = _load(base + ".fw2.json")
    row["sim_drive_fault_step"] = sim.get("drive_fault_step")
    row["sim_control_refused"] = sim.get("sim_control_refused")
    row["fwctl_refused"] = fw.get("fwctl_refused")
    row["sync_bad"] = fw.get("sync_bad")
    row["id_clash"] = fw.get("id_clash")
    row["rx_flood"] = fw.get("rx_flood")
    enc = gw["counts"].get("p2f", {}).get(f"0x{ENC:03X}", {"faults": {}, "rx": 0,
                                                             "forwarded": 0})
    injected = sum(enc["faults"].values())
    onset = _onset(base + ".faults.csv") if kind in ("burst", "stuck", "silence") else None
    if kind in ("syncstorm", "encflood"):
        onset = a.onset_sync  # the first faulted step: the SYNC (or its encoder frame) 400
    if kind == "secondfw":
        onset = sim.get("drive_fault_step")
    safe_trace = _trace_safe_step(base + ".csv", onset if onset is not None else 0)
    if fw.get("state") != 3:
        safe_trace = None  # torque 0 without a fault: not a safe state
    row.update({
        "seed": sim.get("seed"), "fell": sim["fell"], "fall_time_s": sim.get("fall_time_s"),
        "tracked": (not sim["fell"]) and not row.get("sim_killed"),
        "rms_pct": sim["rms_err_pct"],
        "injected": injected, "injected_kind": enc["faults"],
        "gw_rx": enc["rx"], "gw_forwarded": enc["forwarded"],
        "fw_state": fw.get("state"), "fw_not_accepted": fw["rx_sync"] - fw["rx_encoder"],
        "rx_bad_crc": fw["rx_bad_crc"], "rx_lost": fw["rx_lost"],
        "rx_repeated": fw["rx_repeated"], "rx_wrong_seq": fw["rx_wrong_seq"],
        "faults": fw.get("faults"),
        "onset_step": onset, "safe_step_trace": safe_trace,
        "sim_watchdog_trips": sim.get("drive_watchdog_trips"),
        "sim_step_timeouts": sim.get("lockstep_step_timeouts"),
    })
    for k in FW_KEYS_NEW:
        row[k] = fw.get(k, "n/a")
    safe = row["safe_state_step"]
    if not isinstance(safe, int) or safe < 0:
        safe = safe_trace
    row["safe_latency_periods"] = (safe - onset) if (safe is not None and onset is not None) \
        else None
    return row


COLS = [("case", 10), ("tracked", 7), ("rms%", 8), ("xclean", 6), ("inject", 6),
        ("notacc", 6), ("badcrc", 6), ("lost", 5), ("rep", 5), ("wseq", 5),
        ("encmis", 6), ("stale", 5), ("impl", 5), ("syncmm", 6), ("flt", 4), ("cause", 5),
        ("onset", 5), ("safe", 5), ("fwsafe", 6), ("lat", 4), ("simwd", 5)]


def _fmt(v):
    if v is None:
        return "-"
    if isinstance(v, bool):
        return "yes" if v else "NO"
    if isinstance(v, float):
        return f"{v:.3f}" if math.isfinite(v) else "-"
    return str(v)


def table(rows, clean_rms):
    head = "| " + " | ".join(f"{c:<{w}}" for c, w in COLS) + " |"
    lines = [head, "|" + "|".join("-" * (w + 2) for _, w in COLS) + "|"]
    for r in rows:
        if "error" in r:
            lines.append(f"| {r['case']:<10} | {r['error']}")
            continue
        x = (r["rms_pct"] / clean_rms) if clean_rms and not r["fell"] and r["rms_pct"] else None
        vals = [r["case"], r["tracked"], r["rms_pct"] if not r["fell"] else None,
                None if x is None else f"{x:.2f}", r["injected"], r["fw_not_accepted"],
                r["rx_bad_crc"], r["rx_lost"], r["rx_repeated"], r["rx_wrong_seq"],
                r["enc_missing"], r["enc_stale_max"], r["enc_implausible"],
                r["enc_sync_mismatch"], r["faults"], r["fault_cause"], r["onset_step"],
                r["safe_step_trace"], r["safe_state_step"], r["safe_latency_periods"],
                r["sim_watchdog_trips"]]
        lines.append("| " + " | ".join(f"{_fmt(v):<{w}}" for v, (_, w) in zip(vals, COLS)) + " |")
    return lines


def targets(rows, n_periods):
    by = {r["case"]: r for r in rows}
    out = []
    clean = by.get("clean")
    c = by.get("corrupt1")
    if c and "error" not in c:
        inj = c["injected_kind"].get("corrupt", 0)
        ok = inj == c["rx_bad_crc"] and inj > 0
        gap = "" if ok else (f" (gap {inj - c['rx_bad_crc']}: see {c['case']}.faults.csv)")
        out.append((ok, f"corruption: {inj} encoder frames corrupted (1 bit), {c['rx_bad_crc']} "
                        f"rejected by the firmware's CRC: 0 undetected accepted{gap}"
                    if ok else f"corruption: {inj} corrupted, {c['rx_bad_crc']} detected{gap}"))
    l5 = by.get("loss5")
    if l5 and clean and "error" not in l5 and "error" not in clean:
        ok = (not l5["fell"]) and l5["rms_pct"] <= 2 * clean["rms_pct"]
        out.append((ok, f"5 % loss: fell={l5['fell']}, RMS {l5['rms_pct']:.3f} % vs clean "
                        f"{clean['rms_pct']:.3f} % ({l5['rms_pct'] / clean['rms_pct']:.2f}x, "
                        f"target <= 2x)"))
    sil = [r for r in rows if r["case"].startswith("silence")]
    if sil:
        lats = [r.get("safe_latency_periods") for r in sil]
        ok = all(v is not None and v <= n_periods for v in lats)
        out.append((ok, f"silence: safe state {lats} periods after the first missing sample "
                        f"in {len(sil)} runs (target <= N = {n_periods}; the firmware enters it "
                        f"when the sample is stale for more than enc_timeout = 3 periods)"))
    out.extend(control_targets(by))
    return out


def control_targets(by):
    """Issue 14's rows: each ends in its documented safe state with its code, or,
    for forged frames, keeps tracking with every forgery refused."""
    out = []

    def ok_row(name):
        r = by.get(name)
        return r if r and "error" not in r else None

    for name, cause, code, latency in (("syncstorm", 0x100, "SCHEDULE 0x8200", 1),
                                       ("encflood", 0x80, "BUS_FLOOD 0x8110", 2)):
        r = ok_row(name)
        if r:
            lat = r.get("safe_latency_periods")
            ok = r["fault_cause"] == cause and r["fw_state"] == 3 and lat is not None \
                and 0 <= lat <= latency
            out.append((ok, f"{name}: fault_cause 0x{r['fault_cause'] or 0:x} (want {code}), "
                            f"safe state {lat} periods after the onset (target <= {latency})"))
    r = ok_row("secondfw")
    if r:
        fw2 = r.get("fw2") or {}
        # the newcomer hears the running firmware from its second step at the
        # latest: INIT, or FAULT after at most one warm-up step (t <= t0: C2 = 0).
        # The drive latches its fault (status 7) when the two firmwares' frames
        # differ; when both are off with their counters in step their frames
        # are identical, a duplicate to the drive, and the motor is off anyway
        newcomer_ok = fw2.get("state") == 0 or (
            fw2.get("state") == 3 and fw2.get("fault_cause") == 0x200
            and 0 <= fw2.get("safe_state_step", -1) <= 1)
        drive_ok = (r["rc"] == 7 and (r["sim_drive_fault_step"] or -1) >= 0) or (
            r["rc"] == 0 and fw2.get("state") == 0)
        ok = r["fault_cause"] == 0x200 and newcomer_ok and drive_ok
        out.append((ok, f"secondfw: running firmware fault_cause 0x{r['fault_cause'] or 0:x} "
                        f"(want ID_CLASH 0x200, EMCY 0x8150), drive fault at step "
                        f"{r['sim_drive_fault_step']}, iwip-sil status {r['rc']} (want 7; or 0 when both "
                        f"command off with identical frames), the "
                        f"second firmware in state {fw2.get('state')} (INIT, or FAULT after at "
                        f"most one warm-up step at zero torque: safe_state_step "
                        f"{fw2.get('safe_state_step')})"))
    r = ok_row("simkill")
    if r:
        ok = r["fault_cause"] == 0x100 and r["fw_state"] == 3
        out.append((ok, f"simkill: firmware fault_cause 0x{r['fault_cause'] or 0:x} (want "
                        f"SCHEDULE 0x100: its watchdog, no SYNC), state {r['fw_state']}"))
    r = ok_row("forgery")
    if r:
        ok = (r["tracked"] and not r["faults"] and (r["fwctl_refused"] or 0) >= 1
              and (r["sim_control_refused"] or 0) >= 1 and r["rx_bad_crc"] >= 1 and r["rc"] == 0)
        out.append((ok, f"forgery: tracked {r['tracked']}, faults {r['faults']}, refused: "
                        f"TOOL_FwControl {r['fwctl_refused']} (+ the 1-byte one as a bad DLC), "
                        f"TOOL_SimControl {r['sim_control_refused']}, encoder bad CRC "
                        f"{r['rx_bad_crc']}; iwip-sil status {r['rc']}"))
    return out


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="iwip-faults", description=__doc__.splitlines()[0],
                                epilog="\n\n".join(__doc__.split("\n\n")[1:]),
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--scenario", default="paper_sine")
    p.add_argument("--duration", type=float, default=4.0,
                   help="simulated seconds per run (default 4; RMS is taken for t >= 3 s)")
    p.add_argument("--repeat", type=int, default=3, help="silence runs (default 3)")
    p.add_argument("--onset-sync", type=int, default=400,
                   help="SYNC of the windowed faults (default 400 = t 2 s)")
    p.add_argument("--channels", default="vcan0,vcan1",
                   help="firmware,plant interface pairs, ';'-separated; one run per pair at "
                        "a time (default vcan0,vcan1; e.g. 'vcan0,vcan1;vcan2,vcan3')")
    p.add_argument("--only", help="comma-separated case names (default all)")
    p.add_argument("--out", default=os.path.join(os.environ.get("IWIP_BUILD", "build"),
                                                 "faults"), help="output directory")
    a = p.parse_args(argv)
    if a.duration <= 3.0:
        p.error("--duration must be > 3 s (the RMS is measured for t >= 3 s)")
    pairs = [tuple(x.split(",")) for x in a.channels.split(";") if x.strip()]
    if not pairs or any(len(x) != 2 for x in pairs):
        p.error("--channels: expected FW,PLANT[;FW,PLANT...]")
    os.makedirs(a.out, exist_ok=True)
    todo = cases(a.repeat, a.onset_sync)
    if a.only:
        want = set(a.only.split(","))
        todo = [c for c in todo if c[0] in want]
    free = list(pairs)
    t0 = time.monotonic()
    results = {}

    def job(case):
        pair = free.pop()
        try:
            r = run_case(case, a, pair, a.out)
        finally:
            free.append(pair)
        print(f"iwip-faults: {case[0]}: done in {r['wall_s']} s"
              + (f" ({r['error']})" if "error" in r else ""), file=sys.stderr, flush=True)
        return r

    with concurrent.futures.ThreadPoolExecutor(max_workers=len(pairs)) as ex:
        for case, r in zip(todo, ex.map(job, todo)):
            results[case[0]] = r
    rows = [results[c[0]] for c in todo]
    clean = results.get("clean")
    clean_rms = clean.get("rms_pct") if clean and "error" not in clean else None
    print(f"iwip-faults: {a.scenario}, lockstep through iwip-gateway, {a.duration:g} s per run, "
          f"faults on SIM_Encoder 0x110 (plant -> firmware); {len(rows)} runs in "
          f"{time.monotonic() - t0:.0f} s")
    print("columns: rms% t>=3 s (of the amplitude; '-' fell), xclean = RMS / clean RMS, inject = "
          "faults injected on 0x110, notacc = samples not accepted (rx_sync - rx_encoder), "
          "badcrc/lost/rep/wseq = firmware E2E counters, encmis..cause = firmware encoder "
          "monitor (n/a: not reported), onset = first faulted step, safe = first step of "
          "torque 0 to the end (trace), fwsafe = firmware safe_state_step, lat = safe - onset "
          "[periods], simwd = drive watchdog trips")
    for line in table(rows, clean_rms):
        print(line)
    verdicts = targets(rows, N_PERIODS)
    print("targets:")
    for ok, text in verdicts:
        print(f"  {'PASS' if ok else 'FAIL'}  {text}")
    doc = {"scenario": a.scenario, "duration_s": a.duration, "mode": "lockstep",
           "rows": rows, "targets": [{"ok": ok, "text": t} for ok, t in verdicts]}
    with open(os.path.join(a.out, "faults.json"), "w") as f:
        json.dump(doc, f, indent=1)
        f.write("\n")
    keys = ["case", "rule", "rc", "seed", "tracked", "fell", "fall_time_s", "rms_pct",
            "injected", "gw_rx", "gw_forwarded", "fw_state", "fw_not_accepted", "rx_bad_crc",
            "rx_lost", "rx_repeated", "rx_wrong_seq", *FW_KEYS_NEW, "faults", "onset_step",
            "safe_step_trace", "safe_latency_periods", "sim_watchdog_trips", "sim_step_timeouts",
            "wall_s", "error"]
    with open(os.path.join(a.out, "faults.csv"), "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=keys, extrasaction="ignore")
        w.writeheader()
        for r in rows:
            w.writerow(r)
    print(f"iwip-faults: table in {a.out}/faults.json and faults.csv; runs in {a.out}/")
    if any("error" in r for r in rows):
        return 3
    return 0 if all(ok for ok, _ in verdicts) else 1


if __name__ == "__main__":
    sys.exit(main())
