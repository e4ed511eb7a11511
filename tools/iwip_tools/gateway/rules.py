"""Fault rules: the text form (KEY=VALUE,...), parsed and checked."""
from __future__ import annotations

import dataclasses
import math
import zlib
from typing import Any

from ..common import ToolError, load_dbc

DIRS = ("f2p", "p2f")


KINDS = ("drop", "burst", "delay", "duplicate", "reorder", "corrupt", "stuck", "silence",
         "errorframe")
ALIASES = {"dup": "duplicate", "error": "errorframe", "errframe": "errorframe"}
WINDOW_KEYS = ("at", "until", "at_frame", "until_frame", "at_sync", "until_sync")
COMMON_KEYS = ("kind", "id", "dir", "seed") + WINDOW_KEYS
KIND_KEYS = {
    "drop": ("rate",),
    "burst": ("len", "every", "count"),
    "delay": ("ms", "dist", "min", "max", "mean", "sd", "rate", "reorder"),
    "duplicate": ("rate", "copies", "gap_ms"),
    "reorder": ("rate", "hold_ms"),
    "corrupt": ("rate", "bits"),
    "stuck": (),
    "silence": (),
    "errorframe": ("rate", "every", "count"),
}


class RuleError(ValueError):
    """A rule that does not parse (one-line message naming the rule and the key)."""


@dataclasses.dataclass(frozen=True)
class Rule:
    """One parsed fault rule (immutable; the engine keeps the state)."""

    text: str
    kind: str
    ids: frozenset | None         # None = every id
    dirs: frozenset
    seed: int
    window: tuple[float | None, ...]  # at, until, at_frame, until_frame, at_sync, until_sync
    params: tuple[tuple[str, object], ...]

    def p(self, key, default=None):
        return dict(self.params).get(key, default)

    def matches(self, direction: str, can_id: int) -> bool:
        return direction in self.dirs and (self.ids is None or can_id in self.ids)

    def active(self, t: float | None, idx: int, sync: int | None) -> bool:
        at, until, at_f, until_f, at_s, until_s = self.window
        if at is not None and (t is None or t < at):
            return False
        if until is not None and t is not None and t >= until:
            return False
        if at_f is not None and idx < at_f:
            return False
        if until_f is not None and idx >= until_f:
            return False
        if at_s is not None and (sync is None or sync < at_s):
            return False
        if until_s is not None and sync is not None and sync >= until_s:
            return False
        return True

    @property
    def has_start(self) -> bool:
        return any(self.window[i] is not None for i in (0, 2, 4))


_NAMES: dict[str, int] = {}


def _dbc_names() -> dict[str, int]:
    """DBC message names (lower case) -> id; loaded once; {} without the DBC."""
    if not _NAMES:
        try:
            _NAMES.update({m.name.lower(): m.frame_id for m in load_dbc().messages})
        except ToolError:
            pass
    return _NAMES


def parse_rule(text: str, names: dict[str, int] | None = None) -> Rule:
    """'id=0x110,dir=p2f,kind=drop,rate=0.05,seed=1' -> Rule; RuleError on a bad key/value."""
    rule = " ".join(text.split())
    where = f"rule {rule!r}"
    items: dict[str, str] = {}
    for part in rule.split(","):
        part = part.strip()
        if not part:
            continue
        if "=" not in part:
            raise RuleError(f"{where}: {part!r} is not KEY=VALUE")
        k, v = (s.strip() for s in part.split("=", 1))
        k = k.lower()
        if k in items:
            raise RuleError(f"{where}: key {k!r} given twice")
        items[k] = v
    if "kind" not in items:
        raise RuleError(f"{where}: no kind= (one of {', '.join(KINDS)})")
    kind = ALIASES.get(items["kind"].lower(), items["kind"].lower())
    if kind not in KINDS:
        raise RuleError(f"{where}: kind: unknown kind {items['kind']!r} "
                        f"(one of {', '.join(KINDS)})")
    allowed = COMMON_KEYS + KIND_KEYS[kind]
    for k in items:
        if k not in allowed:
            raise RuleError(f"{where}: unknown key {k!r} for kind={kind} "
                            f"(keys: {', '.join(allowed)})")

    def bad(key, why):
        return RuleError(f"{where}: {key}: {why}, got {items[key]!r}")

    def num(key, lo=None, hi=None, lo_open=False, integer=False, default=None) -> Any:
        if key not in items:
            return default
        s = items[key]
        try:
            x = int(s, 0) if integer else float(s)
        except ValueError:
            raise bad(key, "not an integer" if integer else "not a number") from None
        if not integer and not math.isfinite(x):
            raise bad(key, "not a finite number")
        if lo is not None and (x <= lo if lo_open else x < lo):
            raise bad(key, f"must be {'>' if lo_open else '>='} {lo:g}")
        if hi is not None and x > hi:
            raise bad(key, f"must be <= {hi:g}")
        return x

    # ids
    ids = None
    if items.get("id", "*") not in ("*", "any", "all"):
        names = _dbc_names() if names is None else names
        got: set[int] = set()
        for raw in items["id"].split("|"):
            tok = raw.strip()
            if tok.lower() in names:
                got.add(names[tok.lower()])
                continue
            try:
                cid = int(tok, 16)
            except ValueError:
                raise RuleError(f"{where}: id: {tok!r} is neither a hex CAN id nor a DBC "
                                f"message name") from None
            if not 0 <= cid <= 0x1FFFFFFF:
                raise RuleError(f"{where}: id: {tok!r} is out of the 29-bit range")
            got.add(cid)
        ids = frozenset(got)
    d = items.get("dir", "both").lower()
    if d not in ("f2p", "p2f", "both"):
        raise bad("dir", "must be f2p, p2f or both")
    dirs = frozenset(DIRS if d == "both" else (d,))
    seed = num("seed", integer=True)
    if seed is None:
        seed = zlib.crc32(rule.encode())
    window = (num("at", 0), num("until", 0, lo_open=True),
              num("at_frame", 0, integer=True), num("until_frame", 1, integer=True),
              num("at_sync", 0, integer=True), num("until_sync", 1, integer=True))
    for a, b, name in ((0, 1, "until"), (2, 3, "until_frame"), (4, 5, "until_sync")):
        if window[a] is not None and window[b] is not None and window[b] <= window[a]:
            raise bad(name, f"must be after {WINDOW_KEYS[a]}={items[WINDOW_KEYS[a]]}")
    params: dict[str, Any] = {}
    rate_default = None if kind in ("drop", "errorframe") else 1.0
    if "rate" in KIND_KEYS[kind]:
        params["rate"] = num("rate", 0, 1, lo_open=True, default=rate_default)
    if kind == "drop" and params["rate"] is None:
        raise RuleError(f"{where}: drop needs rate= (a probability in (0, 1])")
    if kind == "burst":
        if "len" not in items:
            raise RuleError(f"{where}: burst needs len= (frames per burst)")
        params["len"] = num("len", 1, integer=True)
        params["every"] = num("every", 1, integer=True)
        params["count"] = num("count", 1, integer=True)
        if params["every"] is not None and params["every"] <= params["len"]:
            raise bad("every", f"must be > len={params['len']} (else every frame is dropped)")
    elif kind == "delay":
        dist = items.get("dist", "fixed").lower()
        if dist not in ("fixed", "uniform", "normal"):
            raise bad("dist", "must be fixed, uniform or normal")
        params["dist"] = dist
        if dist == "fixed":
            if "ms" not in items:
                raise RuleError(f"{where}: delay needs ms= (or dist=uniform/normal)")
            for k in ("min", "max", "mean", "sd"):
                if k in items:
                    raise bad(k, "only with dist=uniform or dist=normal")
            params["ms"] = num("ms", 0)
        else:
            if "ms" in items:
                raise bad("ms", f"a fixed delay: not with dist={dist}")
            if dist == "uniform":
                for k in ("min", "max"):
                    if k not in items:
                        raise RuleError(f"{where}: dist=uniform needs min= and max= (ms)")
                for k in ("mean", "sd"):
                    if k in items:
                        raise bad(k, "only with dist=normal")
                lo, hi = num("min", 0), num("max", 0)
            else:
                if "mean" not in items or "sd" not in items:
                    raise RuleError(f"{where}: dist=normal needs mean= and sd= (ms)")
                mean, sd = num("mean", 0), num("sd", 0)
                params["mean"], params["sd"] = mean, sd
                lo = num("min", 0, default=max(0.0, mean - 5 * sd))
                hi = num("max", 0, default=mean + 5 * sd)
            if hi < lo:
                raise bad("max", f"must be >= min={lo:g}")
            params["min"], params["max"] = lo, hi
        r = items.get("reorder", "0").lower()
        if r not in ("0", "1", "no", "yes", "false", "true"):
            raise bad("reorder", "must be 0 or 1")
        params["reorder"] = r in ("1", "yes", "true")
    elif kind == "duplicate":
        params["copies"] = num("copies", 1, integer=True, default=1)
        params["gap_ms"] = num("gap_ms", 0, default=0.0)
    elif kind == "reorder":
        params["hold_ms"] = num("hold_ms", 0, lo_open=True, default=50.0)
    elif kind == "corrupt":
        params["bits"] = num("bits", 1, 64, integer=True, default=1)
    elif kind == "errorframe":
        params["every"] = num("every", 1, integer=True)
        params["count"] = num("count", 1, integer=True)
        if params["rate"] is not None and params["every"] is not None:
            raise bad("every", "give rate= or every=, not both")
        if params["rate"] is None and params["every"] is None:
            if not any(window[i] is not None for i in (0, 2, 4)):
                raise RuleError(f"{where}: errorframe needs rate=, every= or a start "
                                f"(at=, at_frame=, at_sync=)")
            if params["count"] is None:
                params["count"] = 1
    return Rule(text=rule, kind=kind, ids=ids, dirs=dirs, seed=int(seed), window=window,
                params=tuple(sorted(params.items())))


def load_rules(path: str, names: dict[str, int] | None = None) -> list[Rule]:
    """--faults FILE: one rule per line, '#' comments and blank lines ignored."""
    try:
        with open(path, encoding="utf-8") as f:
            lines = f.read().splitlines()
    except OSError as e:
        raise RuleError(f"{path}: cannot read: {e.strerror or e}") from None
    except UnicodeDecodeError:
        raise RuleError(f"{path}: not a text (UTF-8) file") from None
    out = []
    for n, line in enumerate(lines, 1):
        s = line.split("#", 1)[0].strip()
        if not s:
            continue
        try:
            out.append(parse_rule(s, names))
        except RuleError as e:
            raise RuleError(f"{path}:{n}: {e}") from None
    return out
