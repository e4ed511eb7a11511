"""The plant's named parameter sets (docs/plant.md), read from the one place
they are written: host_sim/plant_sets.h, the X-macro header the simulator
compiles (its top comment says why a header and gives the grammar parsed here).

    >>> sets = load()
    >>> sets["A"]["mlg_nm"], sets["B"]["current_max_a"]
    (0.3549, 3.4861111111111116)

Each set is a dict keyed by the names of the scenario files and the run record
(`mil --json`: "plant" and its motor keys), with "params" its id; the values
are what the C compiler makes of the same literals (float() of a decimal is
the correctly rounded double; "a / b" is one IEEE division). The parser is
strict: a line of a set it cannot read is a PlantSetsError, never skipped.
"""
from __future__ import annotations

import os
import re
from importlib import resources

HEADER = "plant_sets.h"
_REPO_HEADER = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "host_sim", HEADER)

_DEC = r"[+-]?(?:\d+\.\d*(?:[eE][+-]?\d+)?|\.\d+(?:[eE][+-]?\d+)?|\d+[eE][+-]?\d+)"
_VALUE = rf'"[^"\\]*"|\d+u|{_DEC}\s*/\s*{_DEC}|{_DEC}'
_ENTRY = re.compile(
    rf"^\s*X\(\s*(?P<member>[a-z_][a-z0-9_]*(?:\.[a-z_][a-z0-9_]*)?)\s*,\s*(?P<key>[a-z_][a-z0-9_]*)"
    rf"\s*,\s*(?P<value>{_VALUE})\s*\)\s*(?:/\*(?:[^*]|\*(?!/))*\*/)?\s*(?P<more>\\)?$")
_SETS = re.compile(r"^#define PLANT_SETS\(S\)(?P<ids>(?:\s+S\([A-Za-z0-9_]+\))+)\s*$")
_BLOCK = re.compile(r"^#define PLANT_SET_(?P<id>[A-Za-z0-9_]+)\(X\)\s*\\$")
_ANY = re.compile(r"^\s*#\s*define\s+PLANT_SET(?:S|_\w+)\(")  # one of the two above, else an error


class PlantSetsError(ValueError):
    """plant_sets.h is not in the format its top comment gives."""


def default_path() -> str:
    """The header shipped with the package (iwip_tools/data/), else the repository's."""
    try:
        packaged = resources.files("iwip_tools").joinpath("data", HEADER)
        if packaged.is_file():
            return str(packaged)
    except (ModuleNotFoundError, AttributeError, TypeError):
        pass
    return os.path.normpath(_REPO_HEADER)


def _value(text: str) -> float | int | str:
    if text.startswith('"'):
        return text[1:-1]
    if text.endswith("u"):
        return int(text[:-1])
    if "/" in text:
        num, den = (float(t) for t in text.split("/"))
        return num / den
    return float(text)


def parse(text: str, where: str = HEADER) -> dict[str, dict[str, float | int | str]]:
    """The sets of a plant_sets.h text, in PLANT_SETS order."""
    ids: list[str] | None = None
    sets: dict[str, dict[str, float | int | str]] = {}
    members: dict[str, str] = {}  # key -> member: the same in every set
    lines = text.splitlines()
    i = 0
    while i < len(lines):
        line, n = lines[i], i + 1
        i += 1
        if not _ANY.match(line):
            continue
        m = _SETS.match(line)
        if m:
            if ids is not None:
                raise PlantSetsError(f"{where}:{n}: PLANT_SETS defined twice")
            ids = re.findall(r"S\(([A-Za-z0-9_]+)\)", m.group("ids"))
            continue
        m = _BLOCK.match(line)
        if not m:
            raise PlantSetsError(f"{where}:{n}: expected '#define PLANT_SETS(S) S(ID) ...' or "
                                 f"'#define PLANT_SET_ID(X) \\'")
        sid = m.group("id")
        if sid in sets:
            raise PlantSetsError(f"{where}:{n}: set {sid} defined twice")
        values: dict[str, float | int | str] = {"params": sid}
        more = True
        while more:
            if i >= len(lines):
                raise PlantSetsError(f"{where}: set {sid}: the file ends inside its macro")
            line, n = lines[i], i + 1
            i += 1
            e = _ENTRY.match(line)
            if not e:
                raise PlantSetsError(f"{where}:{n}: set {sid}: expected 'X(member, key, value)' "
                                     f"(value: \"text\", 10u, a decimal real or a / b): {line.strip()}")
            key, member = e.group("key"), e.group("member")
            if key in values:
                raise PlantSetsError(f"{where}:{n}: set {sid}: {key} given twice")
            if members.setdefault(key, member) != member:
                raise PlantSetsError(f"{where}:{n}: set {sid}: {key} is {member} here, "
                                     f"{members[key]} in another set")
            values[key] = _value(e.group("value"))
            more = e.group("more") is not None
        sets[sid] = values
    if ids is None:
        raise PlantSetsError(f"{where}: no '#define PLANT_SETS(S) ...'")
    if sorted(ids) != sorted(sets) or len(set(ids)) != len(ids):
        raise PlantSetsError(f"{where}: PLANT_SETS lists {' '.join(ids)}, the macros define "
                             f"{' '.join(sets)}")
    keys = set(members)
    for sid, values in sets.items():
        missing = keys - set(values)
        if missing:
            raise PlantSetsError(f"{where}: set {sid}: missing {', '.join(sorted(missing))}")
    return {sid: sets[sid] for sid in ids}


def load(path: str | None = None) -> dict[str, dict[str, float | int | str]]:
    """The sets of plant_sets.h (default_path() if path is None)."""
    path = path or default_path()
    try:
        with open(path, encoding="utf-8") as f:
            text = f.read()
    except OSError as e:
        raise PlantSetsError(f"{path}: cannot read the plant sets: {e.strerror}") from e
    return parse(text, path)


def members(path: str | None = None) -> dict[str, str]:
    """key -> the plant_params_t member it sets ("kt_nm_per_a" -> "motor.kt")."""
    path = path or default_path()
    with open(path, encoding="utf-8") as f:
        text = f.read()
    parse(text, path)
    return {m.group("key"): m.group("member")
            for m in (_ENTRY.match(line) for line in text.splitlines()) if m}
