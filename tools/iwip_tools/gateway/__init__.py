"""iwip-gateway: a fault-injection man-in-the-middle between the firmware's CAN bus and the plant's.

The gateway opens two python-can buses, the firmware side (--fw-channel,
default vcan0) and the plant side (--plant-channel, default vcan1), forwards
every frame from one to the other (f2p: firmware -> plant, p2f: plant ->
firmware) and injects the faults of its rules, chosen per CAN id and
direction. The firmware and the simulator must then sit on different buses
(build/iwip-fw on vcan0, build/iwip-sim on vcan1); error frames received
are counted, not forwarded (unless --forward-error-frames).

rules: --fault 'KEY=VALUE,KEY=VALUE,...' (repeatable) and/or --faults FILE
(one rule per line, '#' starts a comment). Common keys:
  kind=   drop | burst | delay | duplicate (dup) | reorder | corrupt | stuck |
          silence | errorframe                                   (required)
  id=     hex CAN ids or DBC message names, '|'-separated; * = every id (default)
  dir=    f2p | p2f | both (default both)
  seed=   integer seed of this rule's own random stream (default: CRC-32 of
          the rule text, so adding a rule never changes another rule's draws)
  at= until=              window in seconds since the time origin (--origin)
  at_frame= until_frame=  window in frames of that id and direction (0 = first)
  at_sync= until_sync=    window in SYNC counts (SyncCounter of 0x080, unwrapped)
Kinds:
  drop       rate=P                  drop each frame with probability P
  burst      len=B [every=P] [count=N]  drop B consecutive frames, every P
                                     frames (from the window start), N bursts
  delay      ms=D | dist=uniform,min=A,max=B | dist=normal,mean=M,sd=S[,min=,max=]
             [rate=P] [reorder=1]    delay (ms); order per id is kept unless reorder=1
  duplicate  [rate=P] [copies=N] [gap_ms=G]  send N extra copies, G ms apart
  reorder    [rate=P] [hold_ms=H]    swap a frame with the next one of the same
                                     id (released after H ms, default 50, if none comes)
  corrupt    [rate=P] [bits=K]       flip K distinct random bits of the data (default 1)
  stuck                              from the window start, repeat the data of the
                                     last frame before it (a stuck sensor)
  silence                            forward no frame of the id inside the window
  errorframe rate=P | every=N | at=T [count=N]  send an error frame after a matching
                                     frame (rate/every per frame; at alone: once)
Rules apply in the order given; each sees every frame of its ids (its counters
and random draws do not depend on the other rules), a frame dropped by an
earlier rule is not touched by later ones. Everything is decided when a frame
arrives (no timer of its own): at=T acts from the first frame of the id at or
after T.

E2E: SIM_Encoder, SIM_MotorStatus and FW_MotorCmd carry a CRC-8 SAE J1850
(poly 0x1D, init and xorout 0xFF) over their data id and bytes 0..6 in byte 7
(firmware/protocol/e2e.c; iwip_tools.e2e reimplements it). The gateway
flips bits before the CAN controller computes the frame's own CRC-15, so
only this CRC-8 can notice. Exhaustively, over all error patterns in the 64
bits of an 8-byte frame (bytes 0..7, data id fixed; the result does not
depend on the frame's contents or id, the CRC being affine): every 1-bit
(64) and 2-bit (2 016) error is detected, but 198 of the 41 664 3-bit errors
(0.48 %) and 2 453 of the 635 376 4-bit errors (0.39 %) give a frame whose
CRC still matches. The often-quoted "any 3-bit error is detected" holds only
for 1 data byte (J1850's polynomial has 5 terms, so it does not even catch
every odd-weight error); with 2 data bytes 3 of the 3-bit patterns already
slip through. Hence bits=1 by default: bits=1 and bits=2 are always caught,
bits>=3 occasionally not (the fault log's before/after lets you check). A
corrupted alive counter nibble is detected the same way. stuck and
duplicate keep the old alive counter: the receiver sees E2E_REPEATED.

time origin (--origin): first = the first frame the gateway receives (default),
sync = the first SYNC (0x080); before it, time windows (at/until) are closed.

fault log (--log, default iwip-gateway-faults.csv; .jsonl for JSON lines):
one record per injected fault: t (s since the origin), wall (epoch s), dir,
id, kind, rule (1-based), details (bits, delay ...), before and after (data
hex; empty = no frame). Flushed every 0.5 s and on exit; Ctrl-C and SIGTERM
stop the gateway cleanly (delayed frames still due within --drain s are sent,
the log is flushed and closed, counts per id and kind are printed; --json
FILE also writes them as JSON).
"""

from __future__ import annotations

# the package: rules (parse_rule, load_rules), engine (FaultEngine: the fault
# logic, no bus), faultlog (FaultLog), forward (Gateway: the two buses), cli
# (the command line: run, main, bench_latency)
from ..e2e import crc8_j1850, e2e_crc, e2e_protect, e2e_valid
from .cli import PROG, bench_latency, main, run
from .engine import Event, FaultEngine, error_frame
from .faultlog import LOG_COLUMNS, FaultLog
from .forward import Gateway, format_table
from .rules import DIRS, KINDS, Rule, RuleError, load_rules, parse_rule

__all__ = ["DIRS", "KINDS", "LOG_COLUMNS", "PROG", "Event", "FaultEngine", "FaultLog", "Gateway",
           "Rule", "RuleError", "bench_latency", "crc8_j1850", "e2e_crc", "e2e_protect",
           "e2e_valid", "error_frame", "format_table", "load_rules", "main", "parse_rule", "run"]
