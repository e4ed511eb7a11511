"""The fault log: one record per injected fault, CSV or JSON lines."""
from __future__ import annotations

import csv
import json
import os
import threading
from collections.abc import Sequence

from ..common import ToolError
from .engine import Event

LOG_COLUMNS = ("t", "wall", "dir", "id", "kind", "rule", "details", "before", "after")


def _id_text(can_id: int | None) -> str:
    if can_id is None:
        return ""
    return f"0x{can_id:08X}" if can_id > 0x7FF else f"0x{can_id:03X}"


class FaultLog:
    """The fault log: CSV (default) or JSON lines (.jsonl/.json). Thread-safe;
    flush() makes every record written so far durable (flush + fsync)."""

    def __init__(self, path: str, wall_offset: float = 0.0):
        self.path = path
        self.jsonl = path.lower().endswith((".jsonl", ".json", ".ndjson"))
        self.wall_offset = wall_offset  # wall = now + offset
        self.records = 0
        self._lock = threading.Lock()
        self._dirty = False
        d = os.path.dirname(os.path.abspath(path))
        if not os.path.isdir(d):
            raise ToolError(f"{path}: directory {d} does not exist")
        try:
            self._f = open(path, "w", encoding="utf-8", newline="")
        except OSError as e:
            raise ToolError(f"{path}: cannot create the fault log: {e.strerror or e}") from None
        if not self.jsonl:
            self._csv = csv.writer(self._f, lineterminator="\n")
            self._csv.writerow(LOG_COLUMNS)
            self._f.flush()

    def row(self, ev: Event) -> list:
        return [("" if ev.t is None else f"{ev.t:.6f}"), f"{ev.now + self.wall_offset:.6f}",
                ev.direction, _id_text(ev.can_id), ev.kind, ev.rule, ev.details,
                "" if ev.before is None else ev.before.hex(),
                "" if ev.after is None else ev.after.hex()]

    def write(self, events: Sequence[Event]) -> None:
        if not events:
            return
        with self._lock:
            if self._f.closed:
                return
            for ev in events:
                r = self.row(ev)
                if self.jsonl:
                    rec = dict(zip(LOG_COLUMNS, r))
                    rec["t"] = None if ev.t is None else round(ev.t, 6)
                    rec["wall"] = round(ev.now + self.wall_offset, 6)
                    self._f.write(json.dumps(rec) + "\n")
                else:
                    self._csv.writerow(r)
                self.records += 1
            self._dirty = True

    def flush(self) -> None:
        with self._lock:
            if self._f.closed or not self._dirty:
                return
            self._f.flush()
            os.fsync(self._f.fileno())
            self._dirty = False

    def close(self) -> None:
        with self._lock:
            if self._f.closed:
                return
            try:
                self._f.flush()
                os.fsync(self._f.fileno())
            finally:
                self._f.close()
