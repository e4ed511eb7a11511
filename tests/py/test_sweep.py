"""iwip-sweep: the cluster gives the serial result value for value, an existing
scheduler works, Ctrl-C keeps the finished runs and --resume completes them,
and bad sweep files are one-line errors with exit 2."""
import json
import os
import signal
import socket
import subprocess
import sys
import time

import pyarrow.parquet as pq
import pytest

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
SMOKE = os.path.join(ROOT, "sweeps", "smoke.toml")
ENV = {**os.environ, "PYTHONPATH": os.path.join(ROOT, "tools")}


def sweep(*args, timeout=300, **kw):
    return subprocess.run([sys.executable, "-m", "iwip_tools.sweep", *args], cwd=ROOT, env=ENV,
                          capture_output=True, text=True, timeout=timeout, **kw)


def table(out):
    """results.parquet as {run id: row}."""
    rows = pq.read_table(os.path.join(out, "results.parquet")).to_pylist()
    return {r["run"]: r for r in rows}


@pytest.fixture(scope="module")
def serial(tmp_path_factory):
    out = str(tmp_path_factory.mktemp("serial"))
    r = sweep(SMOKE, "--serial", "--out", out, "-q")
    assert r.returncode == 0, r.stderr
    return out


def test_smoke_serial_is_complete_and_summarised(serial):
    t = table(serial)
    assert len(t) == 3 * 2 * 3  # mlg x noise x seeds
    s = json.load(open(os.path.join(serial, "summary.json")))
    assert s["complete"] and s["runs"] == s["runs_planned"] == 18
    pts = s["points"]
    assert len(pts) == 6
    need = {"scenario", "plant.mlg_scale", "noise.std_rel", "calib.law", "law", "seeds", "falls",
            "rms_pct_median", "rms_pct_p95", "rms_pct_max", "max_abs_wheel_speed_rad_s"}
    assert all(need <= set(p) for p in pts)
    # each point's figures are its own runs' figures
    for p in pts:
        rs = [r for r in t.values() if r["plant.mlg_scale"] == p["plant.mlg_scale"]
              and r["noise.std_rel"] == p["noise.std_rel"]]
        assert len(rs) == p["seeds"] == 3
        up = sorted(r["rms_err_pct"] for r in rs if not r["fell"])
        assert p["falls"] == 3 - len(up)
        if up:
            assert p["rms_pct_max"] == up[-1] and p["rms_pct_median"] == up[len(up) // 2]
        assert p["max_abs_wheel_speed_rad_s"] == max(r["max_abs_wheel_speed_rad_s"] for r in rs)
    # the runs are the MIL runs: one of them by hand
    r = t["0:2"]
    bias = r["plant.theta1_bias_deg"]
    assert -0.2 <= bias <= 0.2
    j = subprocess.run([os.path.join(ROOT, "build", "mil"), "paper_constant", "-q", "-j", "-",
                        "--seed", "2", "--duration", "4", "--set", "plant.mlg_scale=0.8",
                        "--set", "noise.std_rel=0", "--set", "calib.law=hosm",
                        "--set", f"plant.theta1_bias_deg={bias!r}"],
                       cwd=ROOT, capture_output=True, text=True, check=True)
    m = json.loads(j.stdout)
    assert m["rms_err_pct"] == r["rms_err_pct"] and m["steps"] == r["steps"] == 800
    assert m["plant"]["theta1_bias_deg"] == pytest.approx(bias, abs=1e-12)
    # the draws differ between seeds
    assert len({row["plant.theta1_bias_deg"] for row in t.values()}) == 18
    md = open(os.path.join(serial, "summary.md")).read()
    assert md.count("\n| paper_constant |") == 6
    png = os.path.join(serial, "map_01_calib.law-hosm.png")
    assert os.path.getsize(png) > 10_000


def test_local_cluster_equals_serial_value_for_value(serial, tmp_path):
    out = str(tmp_path / "dask")
    r = sweep(SMOKE, "--workers", "2", "--batch", "4", "--out", out, "-q")
    assert r.returncode == 0, r.stderr
    assert table(out) == table(serial)
    a = json.load(open(os.path.join(out, "summary.json")))["points"]
    b = json.load(open(os.path.join(serial, "summary.json")))["points"]
    assert a == b


def _free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def start_scheduler(port):
    """`dask scheduler` on localhost, as a user starts one by hand; returns once it listens."""
    sched = subprocess.Popen([sys.executable, "-m", "dask", "scheduler", "--host", "127.0.0.1",
                              "--port", str(port), "--no-dashboard"],
                             stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + 30
    while time.monotonic() < deadline:
        try:
            socket.create_connection(("127.0.0.1", port), timeout=1).close()
            break
        except OSError:
            time.sleep(0.2)
    return sched


def test_an_existing_scheduler_with_separate_workers(serial, tmp_path):
    port = _free_port()
    addr = f"tcp://127.0.0.1:{port}"
    # the dask CLIs, as a user starts a cluster by hand ("dask scheduler", "dask worker")
    dask = [sys.executable, "-m", "dask"]
    sched = start_scheduler(port)
    workers = []
    try:
        workers = [subprocess.Popen([*dask, "worker", addr, "--nthreads", "1", "--no-dashboard"],
                                    stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
                   for _ in range(2)]
        out = str(tmp_path / "sched")
        r = sweep(SMOKE, "--scheduler", addr, "--out", out, "-q")
        assert r.returncode == 0, r.stderr
        assert table(out) == table(serial)
    finally:
        for p in [*workers, sched]:
            p.terminate()
        for p in [*workers, sched]:
            try:
                p.wait(timeout=20)
            except subprocess.TimeoutExpired:
                p.kill()


def test_an_absent_scheduler_is_a_clear_error(tmp_path):
    r = sweep(SMOKE, "--scheduler", f"tcp://127.0.0.1:{_free_port()}", "--out",
              str(tmp_path / "x"), "-q", timeout=120)
    assert r.returncode == 3, r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "cannot reach the dask scheduler" in lines[0], r.stderr


@pytest.mark.parametrize("mode, runs, first", [(["--serial"], 40, 3),
                                               (["--workers", "2", "--batch", "10"], 1000, 20)])
def test_ctrl_c_keeps_finished_runs_and_resume_completes(tmp_path, mode, runs, first):
    # long enough that the interrupt lands mid-sweep (7 s runs)
    f = tmp_path / "long.toml"
    f.write_text(f'name = "long"\nscenario = "paper_noise"\nseeds = {runs}\n')
    out = str(tmp_path / "long")
    p = subprocess.Popen([sys.executable, "-m", "iwip_tools.sweep", str(f), *mode, "--out",
                          out, "-q"], cwd=ROOT, env=ENV, stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE, text=True)
    journal = os.path.join(out, "runs.jsonl")
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline:
        if os.path.exists(journal) and open(journal).read().count("\n") >= first:
            break
        time.sleep(0.05)
    p.send_signal(signal.SIGINT)
    _, err = p.communicate(timeout=60)
    assert p.returncode == 130, err
    assert err.strip().count("\n") == 0, err  # one line: no worker or scheduler chatter
    kept = table(out)
    assert first <= len(kept) < runs, len(kept)
    assert f"{len(kept)} of {runs} runs kept" in err and "--resume" in err
    s = json.load(open(os.path.join(out, "summary.json")))
    assert not s["complete"] and s["runs"] == len(kept)
    r = sweep(str(f), *mode, "--out", out, "--resume")
    assert r.returncode == 0, r.stderr
    assert f"{len(kept)} of {runs} runs already done" in r.stderr
    full = table(out)
    assert len(full) == runs and all(full[k] == v for k, v in kept.items())
    assert json.load(open(os.path.join(out, "summary.json")))["complete"]
    if mode[0] != "--serial":
        return
    # a torn last journal line (a killed sweep) is redone, with a warning
    lines = open(journal).read().splitlines()
    with open(journal, "w") as fh:
        fh.write("\n".join(lines[:-1]) + "\n" + lines[-1][:20])
    r = sweep(str(f), "--serial", "--out", out, "--resume", "-q")
    assert r.returncode == 0 and "incomplete" in r.stderr, r.stderr
    assert table(out) == full


@pytest.mark.parametrize("text, msg", [
    ("scenario = ", "not valid TOML"),
    ('scenario = "paper_noise"\nbogus = 1\n', "unknown key 'bogus'"),
    ('seeds = 3\n', "scenario: a scenario name or path is required"),
    ('scenario = "paper_noise"\nseeds = 0\n', "seeds: 0 is out of range"),
    ('scenario = "paper_noise"\n[grid]\n"plant.mlg_scale" = []\n', "non-empty list"),
    ('scenario = "paper_noise"\n[grid]\n"plant.mlg_scale" = [1, 1.0]\n', "listed twice"),
    ('scenario = "paper_noise"\n[grid]\n"plant.mlg_scale" = [1]\n[plot]\nx = "plant.mlg_scale"\n'
     'y = "noise.std_rel"\n', "'noise.std_rel' is not a grid key"),
    ('scenario = "paper_noise"\n[draw]\n"plant.mlg_nm" = {uniform = [2, 1]}\n', "lo < hi"),
    # a key or value the simulator refuses: its own message, before any run
    ('scenario = "paper_noise"\n[grid]\n"plant.bogus_key" = [1]\n', "bogus_key"),
    ('scenario = "paper_noise"\n[grid]\n"plant.mlg_scale" = [1, -3]\n',
     "grid point 2 (plant.mlg_scale=-3)"),
    ('scenario = "no_such_scenario"\n', "no_such_scenario"),
])
def test_bad_sweep_files_are_one_line_errors(tmp_path, text, msg):
    f = tmp_path / "bad.toml"
    f.write_text(text)
    r = sweep(str(f), "--out", str(tmp_path / "o"))
    assert r.returncode == 2, r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and msg in lines[0], r.stderr
    assert not os.path.exists(tmp_path / "o" / "results.parquet")


def test_missing_file_and_bad_options(tmp_path):
    r = sweep(str(tmp_path / "none.toml"))
    assert r.returncode == 2 and "No such file" in r.stderr
    r = sweep(SMOKE, "--serial", "--scheduler", "tcp://h:1")
    assert r.returncode == 2 and "--serial runs in this process" in r.stderr
    r = sweep(SMOKE, "--serial", "--workers", "2")
    assert r.returncode == 2 and "do not apply" in r.stderr
    r = sweep(SMOKE, "--scheduler", "tcp://[::1")
    assert r.returncode == 2 and "tcp://HOST:PORT" in r.stderr
    r = sweep(SMOKE, "--out", "")
    assert r.returncode == 2 and "empty" in r.stderr
    r = sweep(SMOKE, "--scheduler", "h:1")
    assert r.returncode == 2 and "tcp://HOST:PORT" in r.stderr
    r = sweep(SMOKE, "--workers", "0")
    assert r.returncode == 2
    r = sweep("--help")
    assert r.returncode == 0 and "--resume" in r.stdout and "--scheduler" in r.stdout


def test_resume_refuses_another_sweeps_results(serial, tmp_path):
    f = tmp_path / "other.toml"
    f.write_text(open(SMOKE).read().replace("seeds = 3", "seeds = 2"))
    r = sweep(str(f), "--out", serial, "--resume", "--serial", "-q")
    assert r.returncode == 2 and "another sweep file" in r.stderr


def test_a_wrong_scheduler_leaves_the_earlier_results(serial, tmp_path):
    out = str(tmp_path / "keep")
    assert sweep(SMOKE, "--serial", "--out", out, "-q").returncode == 0
    before = open(os.path.join(out, "runs.jsonl")).read()
    r = sweep(SMOKE, "--scheduler", f"tcp://127.0.0.1:{_free_port()}", "--out", out, "-q",
              timeout=120)
    assert r.returncode == 3 and "cannot reach the dask scheduler" in r.stderr
    assert open(os.path.join(out, "runs.jsonl")).read() == before
    assert table(out) == table(serial)


def test_something_else_listening_is_not_a_hang(tmp_path):
    """A port that accepts and never answers (not a dask scheduler): exit 3 in bounded time."""
    srv = socket.socket()
    srv.bind(("127.0.0.1", 0))
    srv.listen(8)
    try:
        t0 = time.monotonic()
        r = sweep(SMOKE, "--scheduler", f"tcp://127.0.0.1:{srv.getsockname()[1]}", "--out",
                  str(tmp_path / "x"), "-q", timeout=120)
        assert r.returncode == 3 and "dask scheduler" in r.stderr, r.stderr
        assert r.stderr.strip().count("\n") == 0, r.stderr
        assert time.monotonic() - t0 < 40
    finally:
        srv.close()


def test_a_scheduler_without_workers_times_out(tmp_path):
    port = _free_port()
    sched = start_scheduler(port)
    try:
        r = sweep(SMOKE, "--scheduler", f"tcp://127.0.0.1:{port}", "--worker-timeout", "3",
                  "--out", str(tmp_path / "x"), timeout=120)
        assert r.returncode == 3 and "no workers after 3 s" in r.stderr, r.stderr
        assert "has no workers yet; waiting up to 3 s" in r.stderr
    finally:
        sched.terminate()
        sched.wait(timeout=20)


def test_a_bad_last_journal_line_is_redone(serial, tmp_path):
    out = str(tmp_path / "bad")
    assert sweep(SMOKE, "--serial", "--out", out, "-q").returncode == 0
    j = os.path.join(out, "runs.jsonl")
    lines = open(j).read().splitlines()
    open(j, "w").write("\n".join(lines[:15]) + "\ngarbage{\n")
    r = sweep(SMOKE, "--serial", "--out", out, "--resume", "-q")
    assert r.returncode == 0 and "incomplete" in r.stderr, r.stderr
    assert table(out) == table(serial)
    # a bad line before the last is not a torn write: refused, nothing rewritten
    lines = open(j).read().splitlines()
    open(j, "w").write(lines[0] + "\n[]\n" + "\n".join(lines[1:]) + "\n")
    r = sweep(SMOKE, "--serial", "--out", out, "--resume", "-q")
    assert r.returncode == 2 and "runs.jsonl:2: not a journal line" in r.stderr


def test_ctrl_c_while_the_cluster_starts(tmp_path):
    f = tmp_path / "s.toml"
    f.write_text('name = "s"\nscenario = "paper_noise"\nseeds = 200\n')
    out = tmp_path / "s"
    p = subprocess.Popen([sys.executable, "-m", "iwip_tools.sweep", str(f), "--out", str(out),
                          "-q"], cwd=ROOT, env=ENV, stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE, text=True)
    time.sleep(1.0)  # importing dask and starting the workers takes longer
    p.send_signal(signal.SIGINT)
    _, err = p.communicate(timeout=60)
    assert p.returncode == 130, err
    assert err.strip().count("\n") == 0, err


@pytest.mark.parametrize("text, msg", [
    ('scenario = "--help"\n', "not starting with '-'"),
    ('scenario = "paper_noise"\n[grid]\nscenario = ["--version"]\n', "not starting with '-'"),
    ('scenario = "paper_noise"\n[grid]\n"calib.law" = ["hosm\\nx"]\n', "control character"),
    ('scenario = "paper_noise"\nmetrics = ["run"]\n', "'run' is a column of its own"),
    ('scenario = "paper_noise"\nmetrics = ["plant.mlg_scale"]\n[grid]\n"plant.mlg_scale" = [1]\n',
     "a column of its own"),
    ('scenario = "paper_noise"\nseeds = 1000000\n[grid]\n"plant.mlg_scale" = [1, 2]\n',
     "more than 1000000"),
    ('scenario = "paper_noise"\n[grid]\n"plant.mlg_scale" = [1]\n[plot]\nx = ["a"]\ny = "b"\n',
     "two grid keys"),
])
def test_more_bad_sweep_files(tmp_path, text, msg):
    f = tmp_path / "bad.toml"
    f.write_text(text)
    r = sweep(str(f), "--out", str(tmp_path / "o"))
    assert r.returncode == 2, r.stderr
    assert msg in r.stderr and r.stderr.strip().count("\n") == 0, r.stderr


def test_an_unknown_metric_stops_at_the_first_run(tmp_path):
    f = tmp_path / "m.toml"
    f.write_text('scenario = "paper_noise"\nseeds = 2\nmetrics = ["nosuch"]\n')
    r = sweep(str(f), "--serial", "--out", str(tmp_path / "o"))
    assert r.returncode == 1 and "metric 'nosuch' is not in the run's summary" in r.stderr


def test_maps_do_not_collide_and_stale_ones_go(tmp_path):
    f = tmp_path / "maps.toml"
    f.write_text('scenario = "paper_noise"\nseeds = 1\nduration_s = 4\n[grid]\n'
                 'scenario = ["scenarios/paper_noise.ini", "scenarios//paper_noise.ini"]\n'
                 '"plant.mlg_scale" = [1, 2]\n"noise.std_rel" = [0, 0.01]\n'
                 '[plot]\nx = "plant.mlg_scale"\ny = "noise.std_rel"\n')
    out = tmp_path / "o"
    assert sweep(str(f), "--serial", "--out", str(out), "-q").returncode == 0
    maps = sorted(p for p in os.listdir(out) if p.startswith("map_"))
    assert len(maps) == 2, maps
    f.write_text(f.read_text().replace('"scenarios//paper_noise.ini"', '"paper_sine"'))
    (out / "map_99_old.png").write_bytes(b"x")
    assert sweep(str(f), "--serial", "--out", str(out), "-q").returncode == 0
    assert "map_99_old.png" not in os.listdir(out)
