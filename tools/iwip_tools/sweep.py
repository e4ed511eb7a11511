"""iwip-sweep: parameter sweeps and Monte Carlo over MIL runs, on dask.distributed.

A sweep file (TOML) names a scenario, a grid over any scenario, plant or
calibration key (the full cross product), random draws per run, a number of
seeds and the metrics to keep::

    name = "robustness"             # results in build/sweep/<name>/ (default: the file's stem)
    scenario = "paper_constant"     # the base scenario (a grid key "scenario" varies it)
    seeds = 50                      # seeds 1..N per grid point, or a list: [1, 2, 7]
    duration_s = 7                  # optional: override [run] duration_s
    set = ["calib.alpha=1300"]      # optional: fixed overrides for every run
    metrics = ["rms_err_pct", ...]  # optional: the summary keys kept per run ("plant.mlg_nm": nested)

    [grid]                          # KEY = [values]: every combination, in file order
    "plant.mlg_scale" = [0.5, 1, 2] # ([[grid]] tables instead: each one's combinations
    "noise.std_rel" = [0, 0.038]    #  in turn, a key absent from a table not set there)

    [draw]                          # KEY = {uniform = [lo, hi]}: drawn per run from its seed
    "plant.theta1_bias_deg" = {uniform = [-0.5, 0.5]}

    [plot]                          # heat maps: fall rate and worst RMS over x and y,
    x = "plant.mlg_scale"           # one figure per combination of the other grid keys
    y = "noise.std_rel"

Every run is one `build/mil SCENARIO --seed N --set KEY=VALUE ... --json -`.
Runs are grouped into batches (one dask task each) so that scheduling costs
little against a 7 s run's few milliseconds. By default a LocalCluster with one
single-threaded worker process per core is started and stopped here;
`--scheduler tcp://HOST:PORT` uses an existing cluster instead (its workers must
see this repository at the same path: they run the same `build/mil`).
`--serial` runs in this process, without dask (the reference the tests compare
the cluster against).

Every finished batch (of --batch runs) is appended to `runs.jsonl` at once
(flushed and synced), so Ctrl-C (exit 130) or a killed sweep keeps every
finished batch, and `--resume` runs only the runs missing. The journal is tied
to the sweep file's content and to the `mil` binary: after an edit or a
rebuild, `--resume` refuses it. At the end: `results.parquet` (one row
per run: its keys, seed, draws and metrics), `summary.json` and `summary.md`
(one row per grid point: its keys, law, seeds, falls, RMS median / p95 / max
over the runs that stayed up, the largest wheel speed) and the heat maps
`map_*.png`.

Exit status: 0 done, 1 a run failed (its error is printed; the finished runs
are kept), 2 a bad sweep file or a key the simulator refuses, 3 an I/O error,
130 interrupted.
"""
from __future__ import annotations

import argparse
import hashlib
import itertools
import json
import math
import os
import random
import re
import signal
import statistics
import subprocess
import sys
import time
from dataclasses import dataclass, field

import tomllib

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
DEFAULT_METRICS = ["fell", "fall_time_s", "rms_err_pct", "max_err_pct", "max_abs_wheel_speed_rad_s",
                   "final_wheel_speed_rad_s", "max_abs_torque_nm", "saturated_s", "u_tv_per_s",
                   "steps"]
TOP_KEYS = {"name", "scenario", "seeds", "duration_s", "set", "metrics", "grid", "draw", "plot"}
KEY_RE = re.compile(r"^(scenario|[a-z][a-z0-9_]*\.[A-Za-z][A-Za-z0-9_]*)$")
SEEDS_MAX = 1_000_000
MAX_RUNS = 1_000_000


class SweepError(Exception):
    """A bad sweep file or argument: one line, exit 2."""


class SchedulerUnreachable(Exception):
    """--scheduler names no running scheduler: one line, exit 3."""


@dataclass
class Sweep:
    name: str
    path: str
    scenario: str
    seeds: list[int]
    duration_s: float | None
    sets: list[str]
    metrics: list[str]
    grid: list[tuple[str, list]]           # [(key, values)] in file order
    draws: list[tuple[str, float, float]]  # [(key, lo, hi)]
    plot: tuple[str, str] | None
    spec_hash: str = ""
    points: list[dict] = field(default_factory=list)


def _fmt(v) -> str:
    """A value as the simulator's --set takes it (and as the tables show it)."""
    if v is None:
        return "-"
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float) and v.is_integer() and abs(v) < 1e15:
        return str(int(v))
    return repr(v) if isinstance(v, float) else str(v)


def load(path: str) -> Sweep:
    try:
        import stat

        if not stat.S_ISREG(os.stat(path).st_mode):
            raise SweepError(f"{path}: not a regular file")
        with open(path, "rb") as f:
            raw = f.read(1 << 20)
            if f.read(1):
                raise SweepError(f"{path}: larger than 1 MiB")
    except OSError as e:
        raise SweepError(f"{path}: {e.strerror}") from None
    try:
        doc = tomllib.loads(raw.decode("utf-8"))
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as e:
        raise SweepError(f"{path}: not valid TOML: {e}") from None

    def err(msg):
        return SweepError(f"{path}: {msg}")

    unknown = sorted(set(doc) - TOP_KEYS)
    if unknown:
        raise err(f"unknown key '{unknown[0]}' (known: {', '.join(sorted(TOP_KEYS))})")
    stem = re.sub(r"[^A-Za-z0-9_.-]+", "_", os.path.splitext(os.path.basename(path))[0])[:64]
    name = doc.get("name", stem.lstrip(".") or "sweep")
    if not isinstance(name, str) or not re.fullmatch(r"[A-Za-z0-9_.-]{1,64}", name) or name[0] == ".":
        raise err("name: 1-64 characters of A-Z a-z 0-9 _ . -, not starting with '.'")
    scenario = doc.get("scenario")
    if not isinstance(scenario, str) or not scenario:
        raise err("scenario: a scenario name or path is required")
    if scenario.startswith("-") or not scenario.isprintable():
        raise err("scenario: a name or path, not starting with '-', without control characters")
    seeds = doc.get("seeds", 1)
    if isinstance(seeds, bool):
        raise err("seeds: a count or a list of seeds")
    if isinstance(seeds, int):
        if not 1 <= seeds <= SEEDS_MAX:
            raise err(f"seeds: {seeds} is out of range [1, {SEEDS_MAX}]")
        seeds = list(range(1, seeds + 1))
    elif isinstance(seeds, list) and seeds and all(isinstance(s, int) and not isinstance(s, bool)
                                                   and 0 <= s < 2**64 for s in seeds):
        if len(set(seeds)) != len(seeds):
            raise err("seeds: a seed is listed twice")
    else:
        raise err("seeds: a count or a non-empty list of seeds (integers >= 0)")
    duration = doc.get("duration_s")
    if duration is not None and (isinstance(duration, bool) or not isinstance(duration, (int, float))
                                 or not 0 < duration <= 3600):
        raise err("duration_s: a number of seconds in (0, 3600]")
    sets = doc.get("set", [])
    if not isinstance(sets, list) or not all(isinstance(s, str) and "=" in s for s in sets):
        raise err("set: a list of 'SEC.KEY=VALUE' strings")
    metrics = doc.get("metrics", DEFAULT_METRICS)
    if (not isinstance(metrics, list) or not metrics
            or not all(isinstance(m, str) and re.fullmatch(r"[a-z_0-9]+(\.[A-Za-z_0-9]+)?", m)
                       for m in metrics)):
        raise err("metrics: a non-empty list of summary keys ('rms_err_pct', 'plant.mlg_nm')")
    for need in ("fell", "rms_err_pct", "max_abs_wheel_speed_rad_s", "steps"):
        if need not in metrics:
            metrics = [*metrics, need]  # the summary needs them
    grid_doc = doc.get("grid", {})
    tables = grid_doc if isinstance(grid_doc, list) else [grid_doc]
    if not tables or not all(isinstance(t, dict) for t in tables):
        raise err("[grid]: a table of KEY = [values], or [[grid]] tables (their points in turn)")
    grids = []
    for n, grid_t in enumerate(tables):
        where = "[grid]" if len(tables) == 1 else f"[[grid]] {n + 1}"
        grid = []
        for k, vals in grid_t.items():
            if not KEY_RE.match(k):
                raise err(f"{where} '{k}': a key is 'scenario' or SECTION.KEY (plant.mlg_nm, "
                          "calib.alpha)")
            if (not isinstance(vals, list) or not vals
                    or not all(isinstance(v, (int, float, str, bool)) for v in vals)):
                raise err(f"{where} {k}: a non-empty list of numbers or strings")
            if any(isinstance(v, float) and not math.isfinite(v) for v in vals):
                raise err(f"{where} {k}: not a finite number")
            if len({_fmt(v) for v in vals}) != len(vals):
                raise err(f"{where} {k}: a value is listed twice")
            if k == "scenario" and not all(isinstance(v, str) and v and not v.startswith("-")
                                           for v in vals):
                raise err(f"{where} scenario: a list of scenario names or paths (not starting "
                          "with '-')")
            if any(isinstance(v, str) and not v.isprintable() for v in vals):
                raise err(f"{where} {k}: a value with a control character")
            grid.append((k, vals))
        grids.append(grid)
    # the union of the tables' keys and values, in order of appearance (the axes)
    union: dict[str, list] = {}
    for grid in grids:
        for k, vals in grid:
            seen = union.setdefault(k, [])
            seen += [v for v in vals if _fmt(v) not in {_fmt(x) for x in seen}]
    grid_t = union
    grid = list(union.items())
    draw_t = doc.get("draw", {})
    if not isinstance(draw_t, dict):
        raise err("[draw]: a table of KEY = {uniform = [lo, hi]}")
    draws = []
    for k, spec in draw_t.items():
        if not KEY_RE.match(k) or k == "scenario":
            raise err(f"[draw] '{k}': a key is SECTION.KEY")
        if k in grid_t:
            raise err(f"[draw] {k}: also a grid key")
        u = spec.get("uniform") if isinstance(spec, dict) and set(spec) == {"uniform"} else None
        if (not isinstance(u, list) or len(u) != 2
                or not all(isinstance(x, (int, float)) and not isinstance(x, bool)
                           and math.isfinite(x) for x in u) or not u[0] < u[1]):
            raise err(f"[draw] {k}: {{uniform = [lo, hi]}} with lo < hi")
        draws.append((k, float(u[0]), float(u[1])))
    plot = None
    plot_t = doc.get("plot")
    if plot_t is not None:
        if (not isinstance(plot_t, dict) or set(plot_t) != {"x", "y"}
                or not all(isinstance(v, str) for v in plot_t.values())):
            raise err("[plot]: x = KEY and y = KEY, two grid keys")
        x, y = plot_t["x"], plot_t["y"]
        for a in (x, y):
            if a not in grid_t:
                raise err(f"[plot] '{a}' is not a grid key")
        if x == y:
            raise err("[plot]: x and y are the same key")
        plot = (x, y)
    reserved = {"run", "scenario", "seed", "law", "point"} | set(grid_t) | {k for k, _, _ in draws}
    clash = [m for m in metrics if m in reserved]
    if clash:
        raise err(f"metrics: '{clash[0]}' is a column of its own (a run's id, key or draw)")
    n_points = sum(math.prod(len(v) for _, v in g) for g in grids)
    if n_points * len(seeds) > MAX_RUNS:
        raise err(f"{n_points} grid points x {len(seeds)} seeds = {n_points * len(seeds)} runs, "
                  f"more than {MAX_RUNS}: split the sweep")
    if duration is not None and duration <= 3.0:
        print(f"iwip-sweep: warning: {path}: duration_s = {duration:g} s: no RMS (it is taken "
              "over t >= 3 s)", file=sys.stderr)
    sw = Sweep(name, os.path.abspath(path), scenario, seeds, duration, sets, metrics, grid, draws,
               plot)
    for g in grids:
        keys = [k for k, _ in g]
        sw.points += [dict(zip(keys, combo)) for combo in itertools.product(*[v for _, v in g])]
    seen_points: set[tuple] = set()
    for pt in sw.points:
        kp = tuple(sorted((k, _fmt(v)) for k, v in pt.items()))
        if kp in seen_points:
            raise err(f"[[grid]]: the point {', '.join(f'{k}={v}' for k, v in kp)} is listed twice")
        seen_points.add(kp)
    spec = {"scenario": scenario, "seeds": seeds, "duration_s": duration, "set": sets,
            "metrics": metrics,
            "grid": [[[k, [_fmt(v) for v in vals]] for k, vals in g] for g in grids]
            if len(grids) > 1 else [[k, [_fmt(v) for v in vals]] for k, vals in grid],
            "draw": draws}
    sw.spec_hash = hashlib.sha256(json.dumps(spec, sort_keys=True).encode()).hexdigest()[:16]
    return sw


# --- one run ---------------------------------------------------------------------------------
def draw_values(sw: Sweep, point_index: int, seed: int) -> dict:
    """The run's random draws: a stream of its own per (sweep file content, point,
    seed, key): the same sweep file draws the same values on any cluster and in any
    order; an edited one draws new ones."""
    out = {}
    for k, lo, hi in sw.draws:
        h = hashlib.sha256(f"{sw.spec_hash}|{point_index}|{seed}|{k}".encode()).digest()
        out[k] = lo + (hi - lo) * random.Random(int.from_bytes(h[:8], "little")).random()
    return out


def make_jobs(sw: Sweep) -> list[dict]:
    jobs = []
    for pi, point in enumerate(sw.points):
        for seed in sw.seeds:
            d = draw_values(sw, pi, seed)
            jobs.append({"run": f"{pi}:{seed}", "point": pi, "seed": seed, "draws": d,
                         **make_jobs_for(sw, pi, point, seed, d)})
    return jobs


_ABSENT = object()


def _metric(summary: dict, name: str, absent=None):
    v = summary
    for part in name.split("."):
        if not isinstance(v, dict) or part not in v:
            return absent
        v = v[part]
    return v


def run_batch(mil: str, cwd: str, metrics: list[str], jobs: list[dict]) -> list[dict]:
    """Run a batch of MIL runs; one result row per run. Raises RuntimeError with the
    simulator's message when a run fails (a worker-side error reaches the client)."""
    rows = []
    for j in jobs:
        r = subprocess.run([mil, j["scenario"], "--quiet", "--json", "-", *j["args"]], cwd=cwd,
                           capture_output=True, text=True)
        if r.returncode != 0:
            msg = (r.stderr.strip().splitlines() or [f"exit {r.returncode}"])[-1]
            raise RuntimeError(f"run {j['run']} ({j['scenario']} {' '.join(j['args'])}): {msg}")
        s = json.loads(r.stdout)
        for m in metrics:
            if _metric(s, m, _ABSENT) is _ABSENT:
                raise RuntimeError(f"metric '{m}' is not in the run's summary (its keys: "
                                   f"{', '.join(sorted(s))})")
        rows.append({"run": j["run"], "point": j["point"], "seed": j["seed"],
                     "draws": j["draws"], "law": _metric(s, "calibration.law"),
                     "metrics": {m: _metric(s, m) for m in metrics}})
    return rows


# --- the journal -----------------------------------------------------------------------------
def _valid_record(rec) -> bool:
    return (isinstance(rec, dict) and isinstance(rec.get("run"), str)
            and isinstance(rec.get("metrics"), dict) and isinstance(rec.get("draws"), dict)
            and "spec" in rec)


def _journal_lines(data: bytes) -> tuple[list[bytes], int]:
    """The journal's lines, and the byte offset where a bad last line (torn by a
    killed sweep: cut short, or not a record) starts (len(data) if none)."""
    lines = data.split(b"\n")
    if lines and lines[-1] == b"":
        lines.pop()
    if not lines:
        return [], len(data)
    last = lines[-1]
    try:
        ok = _valid_record(json.loads(last)) and data.endswith(b"\n")
    except (json.JSONDecodeError, UnicodeDecodeError):
        ok = False
    if ok:
        return lines, len(data)
    return lines[:-1], len(data) - len(last) - (1 if data.endswith(b"\n") else 0)


def read_journal(path: str, spec_hash: str, warn: bool = True) -> dict[str, dict]:
    """Rows of an earlier run of the same sweep, by run id. A bad last line (a sweep
    killed while writing) is skipped with a warning (and cut off by Journal); a bad
    line before it, or another sweep's journal, is refused."""
    done: dict[str, dict] = {}
    if not os.path.exists(path):
        return done
    with open(path, "rb") as f:
        data = f.read()
    lines, cut = _journal_lines(data)
    if cut < len(data) and warn:
        print(f"iwip-sweep: warning: {path}: its last line is incomplete (a killed sweep); "
              "that run is done again", file=sys.stderr)
    for i, line in enumerate(lines):
        try:
            rec = json.loads(line)
        except (json.JSONDecodeError, UnicodeDecodeError):
            rec = None
        if not _valid_record(rec):
            raise SweepError(f"{path}:{i + 1}: not a journal line; run without --resume to "
                             "start again")
        if rec["spec"] != spec_hash:
            raise SweepError(f"{path}: the results of another sweep file, an edited one or "
                             "another build of mil; run without --resume to start again")
        done[rec["run"]] = rec
    return done


class Journal:
    def __init__(self, path: str, spec_hash: str, fresh: bool):
        self.path, self.spec = path, spec_hash
        if fresh and os.path.exists(path):
            os.remove(path)
        if os.path.exists(path):
            # a bad last line from a killed sweep (read_journal warned): cut it off
            with open(path, "rb+") as r:
                data = r.read()
                _, cut = _journal_lines(data)
                if cut < len(data):
                    r.truncate(cut)
        self.f = open(path, "a", encoding="utf-8")

    def add(self, rows: list[dict]) -> None:
        self.f.write("".join(json.dumps({**r, "spec": self.spec}, separators=(",", ":")) + "\n"
                             for r in rows))
        self.f.flush()
        os.fsync(self.f.fileno())

    def close(self) -> None:
        self.f.close()


# --- execution -------------------------------------------------------------------------------
class Progress:
    def __init__(self, total: int, done: int, quiet: bool):
        self.total, self.done, self.quiet = total, done, quiet
        self.t0, self.last = time.monotonic(), 0.0
        self.tty = sys.stderr.isatty()

    def add(self, n: int) -> None:
        self.done += n
        now = time.monotonic()
        if self.quiet or (not self.tty and now - self.last < 5.0 and self.done < self.total):
            return
        self.last = now
        frac = self.done / self.total if self.total else 1.0
        bar = "#" * int(30 * frac)
        line = (f"iwip-sweep: [{bar:30}] {self.done}/{self.total} runs, "
                f"{now - self.t0:.0f} s")
        print(("\r" + line) if self.tty else line, end="" if self.tty else "\n",
              file=sys.stderr, flush=True)

    def end(self) -> None:
        if self.tty and not self.quiet:
            print(file=sys.stderr)


def batches(jobs: list[dict], size: int) -> list[list[dict]]:
    return [jobs[i:i + size] for i in range(0, len(jobs), size)]


class Interrupted(Exception):
    """SIGTERM, or a SIGINT that arrived while the workers started."""


def _block_sigint():
    """Block SIGINT in this thread while the worker processes start: they (and the
    runs they start) inherit the blocked mask across exec, so a Ctrl-C at the
    terminal, which reaches the whole process group, stops only this process;
    here it stays pending until _unblock_sigint."""
    signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})


def _unblock_sigint():
    signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT})  # a pending one fires now


def _client_of(address: str, connect_s: float):
    """A client of an existing scheduler, or SchedulerUnreachable within about
    connect_s (the connection, the handshake, something else listening there).
    The connection is made in a daemon thread: one that hangs in a handshake
    with something that is not a scheduler does not keep the process alive."""
    import threading

    from dask.distributed import Client

    box: dict = {}

    def attempt():
        try:
            box["client"] = Client(address, timeout=f"{connect_s:g}s")
        except BaseException as e:  # noqa: BLE001 - reported by the caller
            box["error"] = e

    t = threading.Thread(target=attempt, name="iwip-sweep-connect", daemon=True)
    t.start()
    t.join(connect_s + 5.0)
    if t.is_alive():
        raise SchedulerUnreachable(f"cannot reach the dask scheduler {address}: no answer in "
                                   f"{connect_s + 5.0:g} s (is it a dask scheduler?)")
    if "error" in box:
        e = box["error"]
        msg = str(e).splitlines()[0] if str(e) else type(e).__name__
        raise SchedulerUnreachable(f"cannot reach the dask scheduler {address}: {msg[:200]}")
    return box["client"]


def connect(a, quiet: bool):
    """(client, cluster or None) before anything is written: a LocalCluster of
    single-threaded workers, or the scheduler of --scheduler with at least one
    worker (waited for up to --worker-timeout s)."""
    import logging

    from dask.distributed import Client, LocalCluster

    if a.scheduler:
        client = _client_of(a.scheduler, 10.0)
        if not client.nthreads():
            if not quiet:
                print(f"iwip-sweep: {a.scheduler} has no workers yet; waiting up to "
                      f"{a.worker_timeout:g} s", file=sys.stderr)
            try:
                client.wait_for_workers(1, timeout=a.worker_timeout)
            except Exception:  # distributed raises TimeoutError (asyncio's or its own)
                client.close()
                raise SchedulerUnreachable(f"the dask scheduler {a.scheduler} has no workers "
                                           f"after {a.worker_timeout:g} s") from None
        return client, None
    _block_sigint()
    cluster = client = None
    try:
        cluster = LocalCluster(n_workers=a.workers, threads_per_worker=1, processes=True,
                               dashboard_address=None, scheduler_kwargs={"dashboard": False},
                               silence_logs=logging.CRITICAL)
        client = Client(cluster)
    finally:
        try:
            _unblock_sigint()  # a Ctrl-C during the start raises here
        except BaseException:
            for name in ("distributed", "tornado", "asyncio"):
                logging.getLogger(name).setLevel(logging.CRITICAL)
            if client is not None:
                client.close()
            if cluster is not None:
                cluster.close()
            raise
    return client, cluster


def execute(sw: Sweep, todo: list[dict], mil: str, journal: Journal, a, prog: Progress,
            timing: dict, client) -> None:
    """Run the jobs; every finished batch goes to the journal at once. timing gets
    'runs_s' (the runs, from the first submission to the last result)."""
    t1 = time.monotonic()
    if client is None:  # --serial
        for b in batches(todo, 1):
            journal.add(run_batch(mil, ROOT, sw.metrics, b))
            prog.add(len(b))
        timing["runs_s"] = time.monotonic() - t1
        return
    import logging

    from dask.distributed import as_completed

    workers = max(1, sum(client.nthreads().values()))
    size = a.batch or max(1, min(100, math.ceil(len(todo) / (8 * workers))))
    futs = [client.submit(run_batch, mil, ROOT, sw.metrics, b, pure=False)
            for b in batches(todo, size)]
    try:
        for fut in as_completed(futs):
            rows = fut.result()
            journal.add(rows)
            prog.add(len(rows))
        timing["runs_s"] = time.monotonic() - t1
        timing["workers"] = workers
    except BaseException:
        # stopping mid-sweep: the cluster's own shutdown chatter is not news
        for name in ("distributed", "tornado", "asyncio"):
            logging.getLogger(name).setLevel(logging.CRITICAL)
        client.cancel(futs)
        raise


# --- results ---------------------------------------------------------------------------------
def table_rows(sw: Sweep, done: dict[str, dict]) -> list[dict]:
    """One flat row per run, in grid order."""
    out = []
    for j in make_jobs(sw):
        rec = done.get(j["run"])
        if rec is None:
            continue
        row = {"run": j["run"], "scenario": j["scenario"]}
        point = sw.points[j["point"]]
        row.update({k: point.get(k) for k, _ in sw.grid if k != "scenario"})
        row["seed"] = j["seed"]
        row["law"] = rec["law"]
        row.update(rec["draws"])
        row.update(rec["metrics"])
        out.append(row)
    return out


def _pct(vals: list[float], q: float) -> float:
    """The q-quantile by linear interpolation (numpy's default)."""
    s = sorted(vals)
    pos = (len(s) - 1) * q
    lo = math.floor(pos)
    hi = min(lo + 1, len(s) - 1)
    return s[lo] + (s[hi] - s[lo]) * (pos - lo)


def summarise(sw: Sweep, rows: list[dict]) -> list[dict]:
    by_point: dict[int, list[dict]] = {}
    for r in rows:
        by_point.setdefault(int(r["run"].split(":")[0]), []).append(r)
    out = []
    for pi, point in enumerate(sw.points):
        rs = by_point.get(pi, [])
        if not rs:
            continue
        stayed = [r for r in rs if not r["fell"] and r["rms_err_pct"] is not None]
        up = [r["rms_err_pct"] for r in stayed]
        row = {**{k: point.get(k) for k, _ in sw.grid}, "scenario": point.get("scenario", sw.scenario),
               "law": rs[0]["law"], "seeds": len(rs), "falls": sum(bool(r["fell"]) for r in rs),
               "rms_pct_median": statistics.median(up) if up else None,
               "rms_pct_p95": _pct(up, 0.95) if up else None,
               "rms_pct_max": max(up) if up else None,
               "max_abs_wheel_speed_rad_s": _worst(rs, "max_abs_wheel_speed_rad_s")}
        # the other kept metrics that make compare reports, where the sweep keeps them
        # (metric, column, over which runs, mean (else the worst))
        for name, key, pool, mean in (("max_err_pct", "max_err_pct", stayed, False),
                                      ("u_tv_per_s", "tv_u_per_s", rs, True),
                                      ("max_abs_torque_nm", "max_abs_torque_nm", rs, False),
                                      ("saturated_s", "saturated_s", rs, False)):
            if name in sw.metrics:
                row[key] = statistics.fmean(r[name] for r in pool) if mean else _worst(pool, name)
        out.append(row)
    return out


def _worst(rows: list[dict], name: str):
    vals = [r[name] for r in rows if r.get(name) is not None]
    return max(vals) if vals else None


def write_results(sw: Sweep, outdir: str, rows: list[dict], summary: list[dict], total: int) -> list[str]:
    import pyarrow as pa
    import pyarrow.parquet as pq

    tmp = os.path.join(outdir, ".results.parquet.part")
    try:
        pq.write_table(pa.Table.from_pylist(rows) if rows else pa.table({}), tmp)
        os.replace(tmp, os.path.join(outdir, "results.parquet"))
    except OSError:
        if os.path.exists(tmp):
            os.remove(tmp)
        raise
    meta = {"sweep": sw.path, "name": sw.name, "spec": sw.spec_hash, "runs": len(rows),
            "runs_planned": total, "complete": len(rows) == total, "points": summary}
    _atomic(os.path.join(outdir, "summary.json"), json.dumps(meta, indent=1) + "\n")
    _atomic(os.path.join(outdir, "summary.md"), summary_md(sw, summary, len(rows), total))
    return heat_maps(sw, outdir, summary) if sw.plot else []


def _atomic(path: str, text: str) -> None:
    tmp = os.path.join(os.path.dirname(path), "." + os.path.basename(path) + ".part")
    try:
        with open(tmp, "w", encoding="utf-8") as f:
            f.write(text)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except OSError:
        if os.path.exists(tmp):
            os.remove(tmp)
        raise


def _num(v, fmt: str) -> str:
    return "-" if v is None else format(v, fmt)


def summary_md(sw: Sweep, summary: list[dict], runs: int, total: int) -> str:
    keys = ["scenario", *[k for k, _ in sw.grid if k != "scenario"]]
    head = [*keys, "law", "seeds", "falls", "RMS % median", "RMS % p95", "RMS % max",
            "max wheel rad/s"]
    lines = [f"# Sweep {sw.name}", "",
             f"`{os.path.relpath(sw.path, ROOT)}`: {runs} of {total} runs"
             + ("" if runs == total else " (incomplete: `--resume` completes it)")
             + "; RMS over the runs that stayed up.", "",
             "| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for p in summary:
        cells = [_fmt(p[k]) for k in keys] + [
            str(p["law"]), str(p["seeds"]), str(p["falls"]), _num(p["rms_pct_median"], ".3f"),
            _num(p["rms_pct_p95"], ".3f"), _num(p["rms_pct_max"], ".3f"),
            _num(p["max_abs_wheel_speed_rad_s"], ".0f")]
        lines.append("| " + " | ".join(cells) + " |")
    if sw.plot:
        lines += matrices_md(sw, summary)
    return "\n".join(lines) + "\n"


def matrices_md(sw: Sweep, summary: list[dict]) -> list[str]:
    """The heat maps as text: per combination of the other grid keys, y down and x
    across, each cell 'falls/seeds worst-RMS %' ('-' where every run fell)."""
    assert sw.plot is not None  # the callers check it
    x, y = sw.plot
    xs = next(v for k, v in sw.grid if k == x)
    ys = next(v for k, v in sw.grid if k == y)
    others = [k for k, _ in sw.grid if k not in (x, y)]
    facets: dict[tuple, dict] = {}
    for p in summary:
        if p[x] is None or p[y] is None:
            continue  # a point of another [[grid]] table, without these axes
        facets.setdefault(tuple(_fmt(p[k]) for k in others), {})[(_fmt(p[y]), _fmt(p[x]))] = p
    out = []
    for facet, cells in facets.items():
        title = ", ".join(f"{k} = {v}" for k, v in zip(others, facet)) or sw.scenario
        out += ["", f"{title}: falls of seeds, worst RMS % ({y} down, {x} across)", "",
                "| " + " | ".join([f"{y} \\ {x}", *[_fmt(v) for v in xs]]) + " |",
                "|" + "---|" * (len(xs) + 1)]
        for yv in ys:
            row = [_fmt(yv)]
            for xv in xs:
                cell = cells.get((_fmt(yv), _fmt(xv)))
                row.append("" if cell is None else
                           f"{cell['falls']}/{cell['seeds']} {_num(cell['rms_pct_max'], '.1f')}")
            out.append("| " + " | ".join(row) + " |")
    return out


def heat_maps(sw: Sweep, outdir: str, summary: list[dict]) -> list[str]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    assert sw.plot is not None  # the callers check it
    x, y = sw.plot
    xs = next(v for k, v in sw.grid if k == x)
    ys = next(v for k, v in sw.grid if k == y)
    others = [k for k, _ in sw.grid if k not in (x, y)]
    facets: dict[tuple, list[dict]] = {}
    for p in summary:
        if p[x] is None or p[y] is None:
            continue
        facets.setdefault(tuple(_fmt(p[k]) for k in others), []).append(p)
    paths: list[str] = []
    for old in os.listdir(outdir):  # the maps of an earlier run of another grid
        if old.startswith("map_") and old.endswith(".png"):
            os.remove(os.path.join(outdir, old))
    for facet, pts in facets.items():
        fall = np.full((len(ys), len(xs)), np.nan)
        worst = np.full((len(ys), len(xs)), np.nan)
        for p in pts:
            i = [_fmt(v) for v in ys].index(_fmt(p[y]))
            j = [_fmt(v) for v in xs].index(_fmt(p[x]))
            fall[i, j] = 100.0 * p["falls"] / p["seeds"]
            worst[i, j] = np.nan if p["rms_pct_max"] is None else p["rms_pct_max"]
        fig, axes = plt.subplots(1, 2, figsize=(11, 0.6 * len(ys) + 2.6))
        title = ", ".join(f"{k} = {v}" for k, v in zip(others, facet))
        for ax, data, what, cmap, fmt in (
                (axes[0], fall, "falls [% of seeds]", "Reds", "{:.0f}"),
                (axes[1], worst, "worst RMS [% of amplitude], runs that stayed up", "viridis",
                 "{:.1f}")):
            falls_panel = what.startswith("falls")
            masked = np.ma.masked_invalid(data)
            finite = data[np.isfinite(data)]
            vmin, vmax = ((0.0, 100.0) if falls_panel else
                          ((float(finite.min()), float(finite.max())) if finite.size else (0, 1)))
            im = ax.imshow(masked, cmap=cmap, aspect="auto", origin="lower", vmin=vmin,
                           vmax=vmax if vmax > vmin else vmin + 1.0)
            ax.set_xticks(range(len(xs)), [_fmt(v) for v in xs])
            ax.set_yticks(range(len(ys)), [_fmt(v) for v in ys])
            ax.set_xlabel(x)
            ax.set_ylabel(y)
            ax.set_title(what, fontsize=10)
            ax.set_facecolor("0.85")  # a cell without a value: grey
            for i in range(len(ys)):
                for j in range(len(xs)):
                    v = data[i, j]
                    if np.isnan(fall[i, j]):
                        txt, col = "not run", "black"
                    elif np.isnan(v):
                        txt, col = ("all fell" if fall[i, j] == 100.0 else ""), "black"
                    else:
                        txt = fmt.format(v)
                        level = (v - vmin) / (vmax - vmin) if vmax > vmin else 0.0
                        # Reds is light at the bottom, viridis dark
                        dark = (level > 0.55) if falls_panel else (level < 0.6)
                        col = "white" if dark else "black"
                    ax.text(j, i, txt, ha="center", va="center", fontsize=8, color=col)
            fig.colorbar(im, ax=ax, shrink=0.85)
        partial = (len(pts) < len(xs) * len(ys) or any(p["seeds"] < len(sw.seeds) for p in pts))
        least = min(p["seeds"] for p in pts)
        title = (f"{title or sw.scenario} ({len(sw.seeds)} seeds per cell"
                 + (f"; INCOMPLETE: some cells not run or with {least} only" if partial else "")
                 + ")")
        fig.suptitle(f"sweep {sw.name}: {title}", fontsize=11)
        fig.tight_layout()
        slug = re.sub(r"[^A-Za-z0-9_.-]+", "_", "_".join(f"{k}-{v}" for k, v in zip(others, facet)))
        path = os.path.join(outdir, f"map_{len(paths) + 1:02d}_{slug or 'all'}"[:120] + ".png")
        fig.savefig(path, dpi=90)
        plt.close(fig)
        paths.append(path)
    return paths


# --- the command -----------------------------------------------------------------------------
def preflight(sw: Sweep, mil: str) -> None:
    """Every grid point (with the draws at both ends of their ranges) through
    `mil --dump`: a key or value the simulator refuses stops the sweep before a
    cluster starts, with the simulator's own one-line message."""
    for pi, point in enumerate(sw.points):
        for end in (0, 1) if sw.draws else (0,):
            job = make_jobs_for(sw, pi, point, sw.seeds[0],
                                {k: (lo, hi)[end] for k, lo, hi in sw.draws})
            r = subprocess.run([mil, job["scenario"], "--dump", *job["args"]], cwd=ROOT,
                               capture_output=True, text=True)
            if r.returncode != 0:
                msg = (r.stderr.strip().splitlines() or [f"exit {r.returncode}"])[-1]
                raise SweepError(f"{os.path.relpath(sw.path)}: grid point {pi + 1} "
                                 f"({', '.join(f'{k}={_fmt(v)}' for k, v in point.items())}): {msg}")


def make_jobs_for(sw: Sweep, pi: int, point: dict, seed: int, draws: dict) -> dict:
    args = ["--seed", str(seed)]
    if sw.duration_s is not None:
        args += ["--duration", _fmt(sw.duration_s)]
    for s in sw.sets:
        args += ["--set", s]
    for k, v in point.items():
        if k != "scenario":
            args += ["--set", f"{k}={_fmt(v)}"]
    for k, v in draws.items():
        args += ["--set", f"{k}={v!r}"]
    return {"scenario": point.get("scenario", sw.scenario), "args": args}


def _sigterm(signum, frame):
    raise KeyboardInterrupt


def _sha256_file(path: str) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for chunk in iter(lambda: f.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()[:16]


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(
        prog="iwip-sweep",
        description="Parameter sweeps and Monte Carlo over MIL runs on dask.distributed "
                    "(sweep file format: python -m iwip_tools.sweep --help-format).",
        epilog="exit status (docs/exit-status.md): 0 done, 1 a run failed (its error is "
               "printed; the finished runs are kept), 2 a bad sweep file or a key the simulator "
               "refuses, 3 an I/O error or a --scheduler that cannot be reached, 130 "
               "interrupted (SIGINT or SIGTERM; every finished batch kept, --resume goes on).")
    p.add_argument("sweep", nargs="?", help="the sweep file (TOML), e.g. sweeps/smoke.toml")
    p.add_argument("--scheduler", metavar="tcp://HOST:PORT",
                   help="run on this existing dask cluster (default: a LocalCluster of one "
                        "single-threaded worker per core, started and stopped here)")
    p.add_argument("--worker-timeout", type=float, default=60.0, metavar="S",
                   help="with --scheduler: how long to wait for a first worker (default 60)")
    p.add_argument("--workers", type=int, metavar="N",
                   help="LocalCluster workers (default: cores, at most one per run)")
    p.add_argument("--serial", action="store_true", help="run in this process, without dask")
    p.add_argument("--batch", type=int, metavar="N",
                   help="runs per task (default: about 8 tasks per worker, at most 100 runs)")
    p.add_argument("--resume", action="store_true",
                   help="keep the finished runs of an earlier (interrupted) run of the same "
                        "sweep and do only the others")
    p.add_argument("--out", metavar="DIR", help="results directory (default: BUILD/sweep/NAME)")
    p.add_argument("--mil", metavar="PATH",
                   help="the MIL binary (default: $IWIP_BUILD/mil, IWIP_BUILD default 'build')")
    p.add_argument("--quiet", "-q", action="store_true", help="no progress bar")
    p.add_argument("--help-format", action="store_true", help="print the sweep file format")
    a = p.parse_args(argv)
    if a.help_format:
        print(__doc__.split("\n\n", 1)[1].split("Every run is one")[0].rstrip())
        return 0
    if not a.sweep:
        p.error("a sweep file is required")
    for opt in ("workers", "batch"):
        v = getattr(a, opt)
        if v is not None and not 1 <= v <= 10_000:
            p.error(f"--{opt}: {v} is out of range [1, 10000]")
    if a.serial and (a.scheduler or a.workers or a.batch):
        p.error("--serial runs in this process: --scheduler, --workers and --batch do not apply")
    if a.scheduler and a.workers:
        p.error("--workers is for the LocalCluster; an existing cluster has its own")
    if not 0 < a.worker_timeout <= 86400:
        p.error("--worker-timeout: a number of seconds in (0, 86400]")
    if a.out is not None and not a.out.strip():
        p.error("--out: an empty directory name")
    if a.scheduler:
        m = re.fullmatch(r"(tcp|tls|inproc|ws|wss)://(\[[0-9A-Fa-f:.]+\]|[^\s:/\[\]]+)(:(\d+))?",
                         a.scheduler)
        if not m or (m.group(4) is not None and not 0 < int(m.group(4)) < 65536):
            p.error(f"--scheduler: '{a.scheduler}' is not an address like tcp://HOST:PORT")
    build = os.environ.get("IWIP_BUILD", "build")
    mil = os.path.abspath(a.mil or os.path.join(ROOT, build, "mil"))
    if not os.access(mil, os.X_OK):
        print(f"iwip-sweep: {mil}: no MIL binary (make {os.path.relpath(mil, ROOT)})",
              file=sys.stderr)
        return 2
    # SIGTERM as Ctrl-C: the same clean stop, from here on
    signal.signal(signal.SIGTERM, _sigterm)
    try:
        return _run(a, mil, build)
    except KeyboardInterrupt:
        print("iwip-sweep: interrupted before any run; nothing written", file=sys.stderr)
        return 130
    finally:
        signal.signal(signal.SIGTERM, signal.SIG_DFL)


def _run(a, mil: str, build: str) -> int:
    try:
        sw = load(a.sweep)
        preflight(sw, mil)
    except SweepError as e:
        print(f"iwip-sweep: {e}", file=sys.stderr)
        return 2
    # the journal's identity: the sweep file's spec and the mil build that ran it
    journal_spec = hashlib.sha256(f"{sw.spec_hash}|{_sha256_file(mil)}".encode()).hexdigest()[:16]
    outdir = os.path.abspath(a.out or os.path.join(ROOT, build, "sweep", sw.name))
    jobs = make_jobs(sw)
    jpath = os.path.join(outdir, "runs.jsonl")
    try:
        done = read_journal(jpath, journal_spec) if a.resume else {}
    except SweepError as e:
        print(f"iwip-sweep: {e}", file=sys.stderr)
        return 2
    except OSError as e:
        print(f"iwip-sweep: {jpath}: {e.strerror}", file=sys.stderr)
        return 3
    todo = [j for j in jobs if j["run"] not in done]
    # the cluster first: a scheduler that is not there leaves the results as they were
    t0, timing = time.monotonic(), {}
    client = cluster = None
    if todo and not a.serial:
        if not a.scheduler:
            a.workers = min(a.workers or os.cpu_count() or 1, len(todo))
        try:
            client, cluster = connect(a, a.quiet)
        except SchedulerUnreachable as e:
            print(f"iwip-sweep: {e}", file=sys.stderr)
            return 3
    timing["start_s"] = time.monotonic() - t0
    status = 0
    try:
        try:
            os.makedirs(outdir, exist_ok=True)
            if not a.resume and os.path.exists(jpath) and not a.quiet:
                print(f"iwip-sweep: {os.path.relpath(outdir)}: replacing an earlier run's results "
                      "(--resume would have kept them)", file=sys.stderr)
            journal = Journal(jpath, journal_spec, fresh=not a.resume)
        except OSError as e:
            print(f"iwip-sweep: {outdir}: {e.strerror}", file=sys.stderr)
            return 3
        if a.resume and not a.quiet:
            print(f"iwip-sweep: resuming: {len(jobs) - len(todo)} of {len(jobs)} runs already "
                  "done", file=sys.stderr)
        prog = Progress(len(jobs), len(jobs) - len(todo), a.quiet)
        try:
            if todo:
                execute(sw, todo, mil, journal, a, prog, timing, client)
        except KeyboardInterrupt:
            status = 130
        except RuntimeError as e:
            print(f"iwip-sweep: {e}", file=sys.stderr)
            status = 1
        except OSError as e:
            print(f"iwip-sweep: {jpath}: {e.strerror or e}", file=sys.stderr)
            status = 3
        except Exception as e:  # a worker lost (distributed.KilledWorker), a cluster that failed
            print(f"iwip-sweep: {type(e).__name__}: {str(e).splitlines()[0] if str(e) else ''}",
                  file=sys.stderr)
            status = 1
        finally:
            prog.end()
            try:
                journal.close()
            except OSError as e:
                print(f"iwip-sweep: {jpath}: {e.strerror}", file=sys.stderr)
                status = 3
    finally:
        if client is not None:
            client.close()
        if cluster is not None:
            cluster.close()
    try:
        done = read_journal(jpath, journal_spec, warn=False)
        rows = table_rows(sw, done)
        summary = summarise(sw, rows)
        maps = write_results(sw, outdir, rows, summary, len(jobs))
    except SweepError as e:
        print(f"iwip-sweep: {e}", file=sys.stderr)
        return 3
    except OSError as e:
        print(f"iwip-sweep: {outdir}: {e.strerror or e}", file=sys.stderr)
        return 3
    wall = time.monotonic() - t0
    rel = os.path.relpath(outdir)
    if status == 130:
        again = f"python3 -m iwip_tools.sweep {a.sweep} --resume" + (f" --out {a.out}" if a.out
                                                                      else "")
        print(f"iwip-sweep: interrupted: {len(rows)} of {len(jobs)} runs kept in {rel} (every "
              f"finished batch); {again} completes it", file=sys.stderr)
    elif status == 0 and not a.quiet:
        steps = sum(r.get("steps") or 0 for r in rows)
        print(f"iwip-sweep: {len(rows)} runs ({len(todo)} run now, {wall:.1f} s: "
              f"start {timing.get('start_s', 0.0):.2f} s, runs {timing.get('runs_s', 0.0):.2f} s "
              f"on {timing.get('workers', 1)} worker(s); {steps} steps in all) -> "
              f"{rel}/results.parquet, summary.json, summary.md"
              + (f", {len(maps)} heat map(s)" if maps else ""), file=sys.stderr)
    if status == 0:
        sys.stdout.write(summary_md(sw, summary, len(rows), len(jobs)))
    return status


if __name__ == "__main__":
    sys.exit(main())
