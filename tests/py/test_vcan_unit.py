"""tools/vcan (the iwip_tools.vcan package) without booting a guest.

The run loop is driven by a fake QEMU (a Python script given as VCAN_QEMU) that
reads vcan.job= from -append and plays the guest's part of the protocol: it
creates JOB/booted, writes JOB/stdout and JOB/rc, or hangs, or dies, on order.
The kernel cache is a fake tree of .ko files with modinfo depends= fields."""
import gzip
import lzma
import os
import shlex
import signal
import subprocess
import sys
import textwrap
import time

import pytest

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
sys.path.insert(0, os.path.join(ROOT, "tools"))

from iwip_tools.vcan import cache as vc  # noqa: E402
from iwip_tools.vcan import cli, guest  # noqa: E402
from iwip_tools.vcan.common import EX_INTERNAL, EX_TIMEOUT, EX_USAGE, VcanExit  # noqa: E402

VCAN = os.path.join(ROOT, "tools", "vcan")


# --------------------------------------------------------------------------
# argument parsing


def test_run_defaults():
    a = cli.parse_run_args(["true"], {})
    assert (a.cmd, a.ifaces, a.timeout, a.extra_env) == (["true"], ["vcan0"], 1800, [])


def test_run_options_long_short_and_equals():
    a = cli.parse_run_args(["-i", "vcan0", "--iface=vcan1", "-t", "900", "-e", "A=1 2", "--env=B",
                            "--", "-x", "--iface", "y"], {"B": "from env"})
    assert a.ifaces == ["vcan0", "vcan1"]
    assert a.timeout == 900
    assert a.extra_env == [("A", "1 2"), ("B", "from env")]
    assert a.cmd == ["-x", "--iface", "y"]          # after --, nothing is an option


def test_run_options_stop_at_the_command():
    a = cli.parse_run_args(["--timeout=5", "sh", "-c", "exit 3", "-i", "x"], {})
    assert a.timeout == 5 and a.cmd == ["sh", "-c", "exit 3", "-i", "x"] and a.ifaces == ["vcan0"]


def test_env_name_not_set_is_dropped():
    assert cli.parse_run_args(["-e", "NOPE", "true"], {}).extra_env == []


@pytest.mark.parametrize("argv, text", [
    ([], "no command given"),
    (["--"], "no command given"),
    (["--bogus", "true"], "unknown option '--bogus'"),
    (["-i"], "-i needs an interface name"),
    (["-t"], "-t needs a number of seconds"),
    (["--env"], "--env needs NAME or NAME=VALUE"),
    (["-t", "1.5", "true"], "whole number of seconds, not '1.5'"),
    (["-t", "-1", "true"], "whole number of seconds"),
    (["-i", "vcan0123456789abc", "true"], "invalid interface name"),
    (["-i", "a b", "true"], "invalid interface name"),
    (["-e", "1X=2", "true"], "invalid variable name '1X'"),
])
def test_run_usage_errors(argv, text):
    with pytest.raises(VcanExit) as e:
        cli.parse_run_args(argv, {})
    assert e.value.code == EX_USAGE and text in e.value.message


def test_help_inside_run():
    assert cli.parse_run_args(["-i", "vcan0", "--help", "x"], {}).help


# --------------------------------------------------------------------------
# the CLI as a process: one error line, exit 2; help on stdout


@pytest.mark.parametrize("args, text", [
    (["run", "--bogus"], "vcan: run: unknown option '--bogus'"),
    (["run"], "vcan: run: no command given"),
    (["run", "-t", "soon", "--", "true"], "vcan: --timeout must be a whole number"),
    (["bogus"], "vcan: unknown command 'bogus'"),
])
def test_cli_usage_errors(args, text):
    r = subprocess.run([VCAN, *args], capture_output=True, text=True, timeout=60)
    assert r.returncode == 2
    assert r.stderr.splitlines()[0] == text or r.stderr.startswith(text), r.stderr


def test_cli_no_args_prints_usage_and_exits_2():
    r = subprocess.run([VCAN], capture_output=True, text=True, timeout=60)
    assert r.returncode == 2 and r.stderr.startswith("Usage: tools/vcan up")


def test_cli_help():
    r = subprocess.run([VCAN, "--help"], capture_output=True, text=True, timeout=60)
    assert r.returncode == 0 and "Exit status:" in r.stdout and r.stderr == ""


def test_bad_mode_is_a_usage_error():
    r = subprocess.run([VCAN, "run", "true"], capture_output=True, text=True, timeout=60,
                       env=dict(os.environ, VCAN_MODE="sideways"))
    assert r.returncode == 2 and "VCAN_MODE must be auto, native or guest" in r.stderr


def test_package_needs_only_the_standard_library():
    # -S: no site-packages; -I: no PYTHONPATH, no user site
    code = ("import sys; sys.path.insert(0, sys.argv[1]); import iwip_tools.vcan.cli as c; "
            "import iwip_tools.vcan.native, iwip_tools.vcan.cache, iwip_tools.vcan.guest; "
            "print(len(c.USAGE) > 0)")
    r = subprocess.run([sys.executable, "-S", "-I", "-c", code, os.path.join(ROOT, "tools")],
                       capture_output=True, text=True, timeout=60)
    assert r.returncode == 0 and r.stdout.strip() == "True", r.stderr


# --------------------------------------------------------------------------
# the job script and the QEMU command line


def test_job_script_runs_cmd_with_env_cwd_and_quoting(tmp_path):
    env = {"PATH": "/usr/bin:/bin", "HOME": "/h o'me", "NOT_PASSED": "x", "VCAN_PASS_ENV": "EXTRA 9bad",
           "EXTRA": "$(echo no)"}
    text = guest.job_script(["sh", "-c", 'printf "%s|" "$HOME" "$EXTRA" "$X" "$VCAN_IN_GUEST" "$NOT_PASSED" '
                             '"$(pwd)" "$1"; exit 7', "arg0", "it's *"],
                            str(tmp_path), env, [("X", "a b\nc")], 0o027, "/bin/bash")
    assert text.startswith("#!/bin/bash\n") and "umask 0027" in text
    job = tmp_path / "job.sh"
    job.write_text(text)
    job.chmod(0o755)
    r = subprocess.run(["env", "-i", str(job)], capture_output=True, text=True, cwd="/", timeout=30)
    assert r.returncode == 7
    assert r.stdout.split("|")[:-1] == ["/h o'me", "$(echo no)", "a b\nc", "1", "", str(tmp_path), "it's *"]


def test_job_script_missing_command_and_cwd(tmp_path):
    cases = ((["no-such-cmd-xyz"], str(tmp_path), 127, "no-such-cmd-xyz: command not found"),
             (["true"], str(tmp_path / "gone"), 125, "cannot cd to"))
    for cmd, cwd, rc, text in cases:
        job = tmp_path / "job.sh"
        job.write_text(guest.job_script(cmd, cwd, {"PATH": "/usr/bin:/bin"}, [], 0o022))
        job.chmod(0o755)
        r = subprocess.run([str(job)], capture_output=True, text=True, timeout=30)
        assert r.returncode == rc and text in r.stderr


def test_job_script_path_gets_pyenv_bin(tmp_path):
    text = guest.job_script(["true"], "/", {"PATH": "/a/shims:/bin"}, [], 0o022,
                            guest_path="/v/bin:/a/shims:/bin")
    assert "export PATH=/v/bin:/a/shims:/bin\n" in text


def test_resolve_pyenv_path_puts_version_bin_before_shims(tmp_path, monkeypatch):
    root = tmp_path / "pyenv"
    (root / "bin").mkdir(parents=True)
    (root / "bin" / "pyenv").write_text("#!/bin/sh\n")
    (root / "bin" / "pyenv").chmod(0o755)
    (root / "shims").mkdir()
    ver = tmp_path / "versions" / "3.11.7"
    (ver / "bin").mkdir(parents=True)
    monkeypatch.setattr(guest.shutil, "which", lambda name: "/x/pyenv")
    answers = {"version-name": "3.11.7\n", "prefix": f"{ver}\n"}

    def fake_run(args):
        return subprocess.CompletedProcess(args, 0, answers[args[1]], "")
    path = f"/usr/local/bin:{root}/shims:/usr/bin"
    assert guest.resolve_pyenv_path(path, {}, fake_run) == f"/usr/local/bin:{ver}/bin:{root}/shims:/usr/bin"
    assert guest.resolve_pyenv_path(path, {"VCAN_PYENV": "0"}, fake_run) == path
    answers["version-name"] = "system\n"
    assert guest.resolve_pyenv_path(path, {}, fake_run) == path


def test_qemu_command():
    cfg = guest.GuestConfig.from_env({"VCAN_MEM": "1024", "VCAN_9P_OPTS": "access=any"})
    argv = guest.qemu_command(cfg, "tcg", "/c/vmlinux", "/c/initramfs.gz", "/tmp/vcan.X", 2)
    assert argv[:6] == ["qemu-system-x86_64", "-nodefaults", "-no-user-config", "-display", "none",
                        "-no-reboot"]
    s = " ".join(argv)
    assert "-accel tcg,thread=multi -cpu max -m 1024 -smp 2" in s
    assert "-kernel /c/vmlinux -initrd /c/initramfs.gz" in s
    append = argv[argv.index("-append") + 1]
    assert append.endswith("vcan.job=/tmp/vcan.X vcan.9p=cache=loose,access=any")
    assert "file:/tmp/vcan.X/console-2.log" in argv
    sm = "passthrough" if os.geteuid() == 0 else "none"
    assert f"local,id=hostroot,path=/,security_model={sm},multidevs=remap" in argv
    assert f"local,id=vcanjob,path=/tmp/vcan.X,security_model={sm}" in argv
    kvm = guest.qemu_command(cfg, "kvm", "k", "i", "/j", 1)
    assert kvm[kvm.index("-accel") + 1] == "kvm" and kvm[kvm.index("-cpu") + 1] == "host"


def test_9p_options_with_spaces_are_refused():
    with pytest.raises(VcanExit) as e:
        guest.GuestConfig.from_env({"VCAN_9P_OPTS": "a b"})
    assert e.value.code == EX_USAGE


@pytest.mark.parametrize("waited, booted, rc, status", [
    (guest.EXITED, True, "0\n", 0),
    (guest.EXITED, True, "7\n", 7),
    (guest.EXITED, True, "125\n", 125),
    (guest.EXITED, False, "3\n", 3),         # rc without booted: still CMD's status
    (guest.TIMEOUT, True, None, EX_TIMEOUT),
    (guest.TIMEOUT, True, "0\n", EX_TIMEOUT),
    (guest.BOOT_TIMEOUT, False, None, None),
    (guest.EXITED, False, None, None),       # QEMU died before boot
    (guest.EXITED, True, None, None),        # booted, no status
    (guest.EXITED, True, "garbage", None),
])
def test_run_status(waited, booted, rc, status):
    assert guest.run_status(waited, booted, rc) == status


# --------------------------------------------------------------------------
# kernel and module discovery on a fake kernel tree


def _ko(path, depends):
    path.parent.mkdir(parents=True, exist_ok=True)
    blob = b"\x7fELF junk\0license=GPL\0depends=" + depends.encode() + b"\0vermagic=6.1\0"
    if path.name.endswith(".xz"):
        blob = lzma.compress(blob)
    path.write_bytes(blob)


def _fake_tree(tmp_path):
    m = tmp_path / "lib" / "modules" / "6.1.0-9-amd64"
    k = m / "kernel"
    _ko(k / "virtio" / "virtio_ring.ko", "")
    _ko(k / "virtio" / "virtio.ko", "virtio_ring")
    _ko(k / "virtio" / "virtio_pci.ko.xz", "virtio,virtio_ring")
    _ko(k / "net" / "9pnet.ko", "")
    _ko(k / "net" / "9pnet_virtio.ko", "9pnet,virtio_ring,virtio")
    _ko(k / "fs" / "9p.ko", "9pnet,netfs")
    _ko(k / "fs" / "netfs.ko", "")
    _ko(k / "can" / "can.ko", "")
    _ko(k / "can" / "can-raw.ko", "can")
    _ko(k / "can" / "can-dev.ko", "")
    _ko(k / "can" / "vcan.ko", "")
    _ko(k / "can" / "can-bcm.ko", "can")
    _ko(k / "can" / "can-gw.ko", "can,no_such_dep")      # optional, unresolvable
    (m / "modules.builtin").write_text("kernel/fs/netfs.ko\n")   # built in: not loaded
    return m


def test_resolve_modules_orders_dependencies_first(tmp_path):
    m = _fake_tree(tmp_path)
    out = tmp_path / "out"
    out.mkdir()
    order = vc.resolve_modules(str(m), str(out), optional=("can_bcm", "can_gw", "vxcan"))
    assert order == ["virtio_ring", "virtio", "virtio_pci", "9pnet", "9pnet_virtio", "9p", "can", "can-raw",
                     "can-dev", "vcan", "can-bcm"]
    for i, name in enumerate(order):                       # every dependency loads before its user
        deps = vc.ko_depends((out / f"{name}.ko").read_bytes())
        assert all(vc.norm(d) in [vc.norm(x) for x in order[:i]] or d == "netfs" for d in deps), name
    assert (out / "virtio_pci.ko").read_bytes().startswith(b"\x7fELF")    # .xz unpacked
    assert not (out / "netfs.ko").exists()


def test_resolve_modules_missing_required(tmp_path, capsys):
    m = _fake_tree(tmp_path)
    os.unlink(m / "kernel" / "can" / "vcan.ko")
    (tmp_path / "out").mkdir()
    with pytest.raises(VcanExit) as e:
        vc.resolve_modules(str(m), str(tmp_path / "out"))
    assert e.value.code == EX_INTERNAL
    assert "has no module vcan (needed)" in capsys.readouterr().err


def test_pick_kernel_pkg_takes_the_newest_downloadable():
    shows = {"linux-image-6.1.0-60-amd64": "Package: x\n",          # listed, not downloadable
             "linux-image-6.1.0-59-amd64": "Package: x\nFilename: pool/x.deb\n",
             "linux-image-6.1.0-9-amd64": "Package: x\nFilename: pool/y.deb\n"}

    def fake(args):
        if args[1] == "pkgnames":
            out = "linux-image-6.1.0-9-amd64\nlinux-image-6.1.0-60-amd64\nlinux-image-6.1.0-59-amd64\n" \
                  "linux-image-6.1.0-59-amd64-dbg\nlinux-image-6.1.0-59-cloud-amd64\n"
            return subprocess.CompletedProcess(args, 0, out, "")
        return subprocess.CompletedProcess(args, 0, shows[args[-1]], "")
    assert vc.pick_kernel_pkg(fake) == "linux-image-6.1.0-59-amd64"
    assert vc.pick_kernel_pkg(lambda a: subprocess.CompletedProcess(a, 0, "", "")) is None


@pytest.mark.parametrize("kind", ["xz", "gzip"])
def test_extract_vmlinux(tmp_path, kind):
    payload = b"\x7fELF" + b"\0" * 100 + b"Xen\0" + os.urandom(1000)
    packed = lzma.compress(payload, format=lzma.FORMAT_XZ) if kind == "xz" else gzip.compress(payload)
    bz = tmp_path / "vmlinuz"
    bz.write_bytes(b"MZ setup code " * 50 + packed + b"\0trailer")
    assert vc.extract_vmlinux(str(bz), str(tmp_path / "vmlinux"))
    assert (tmp_path / "vmlinux").read_bytes() == payload


def test_extract_vmlinux_needs_a_pvh_elf(tmp_path):
    bz = tmp_path / "vmlinuz"
    bz.write_bytes(b"MZ" + lzma.compress(b"\x7fELF no pvh note here"))
    assert not vc.extract_vmlinux(str(bz), str(tmp_path / "vmlinux"))
    assert not (tmp_path / "vmlinux").exists()


# --------------------------------------------------------------------------
# the whole run against a fake QEMU

FAKE_QEMU = textwrap.dedent("""\
    #!{python}
    import os, sys, time
    argv = sys.argv[1:]
    append = argv[argv.index("-append") + 1]
    kernel = argv[argv.index("-kernel") + 1]
    job = [a for a in append.split() if a.startswith("vcan.job=")][0][len("vcan.job="):]
    mode = open(os.environ["FAKE_MODE_FILE"]).read().strip()
    with open(os.environ["FAKE_MODE_FILE"] + ".calls", "a") as f:
        f.write(os.path.basename(kernel) + "\\n")
    if mode == "die" or (mode == "pvh-broken" and kernel.endswith("vmlinux")):
        print("qemu: cannot boot this", file=sys.stderr)
        sys.exit(1)
    if mode == "noboot" or (mode == "noboot-pvh" and kernel.endswith("vmlinux")):
        time.sleep(600)
    open(os.path.join(job, "booted"), "w").close()
    if mode == "hang":
        time.sleep(600)
    if mode == "norc":
        sys.exit(0)
    ifaces = open(os.path.join(job, "ifaces")).read().split()
    with open(os.path.join(job, "stdout"), "a") as f:
        f.write("ifaces=" + ",".join(ifaces) + "\\n")
    with open(os.path.join(job, "stderr"), "a") as f:
        f.write("to stderr\\n")
    rc = "0" if mode in ("pvh-broken", "noboot-pvh") else mode
    open(os.path.join(job, "rc.tmp"), "w").write(rc + "\\n")
    os.rename(os.path.join(job, "rc.tmp"), os.path.join(job, "rc"))
    """)


@pytest.fixture
def fake_guest(tmp_path):
    """A complete fake cache, a fake busybox and the fake QEMU; returns run(mode, *args)."""
    cache = tmp_path / "cache"
    (cache / "kernel" / "modules").mkdir(parents=True)
    (cache / "kernel" / "modules" / "vcan.ko").write_bytes(b"ko")
    for name, text in (("vmlinuz", "bz"), ("modules.order", "vcan\n"), ("pkg", "linux-image-fake 1\n"),
                       ("kver", "6.1\n"), ("ok", "")):
        (cache / "kernel" / name).write_text(text)
    (cache / "initramfs.gz").write_bytes(b"x")
    (cache / "vmlinux").write_bytes(b"elf")
    bb = tmp_path / "busybox"
    bb.write_text("#!/bin/sh\n")
    bb.chmod(0o755)
    (cache / "stamp").write_text(vc.Cache(str(cache), str(bb)).stamp())
    qemu = tmp_path / "qemu"
    qemu.write_text(FAKE_QEMU.format(python=sys.executable))
    qemu.chmod(0o755)
    mode_file = tmp_path / "mode"
    jobs = tmp_path / "jobs"
    jobs.mkdir()

    def run(mode, *args, extra_env=None, timeout=120):
        mode_file.write_text(mode)
        env = dict(os.environ, VCAN_MODE="guest", VCAN_NO_INSTALL="1", VCAN_CACHE_DIR=str(cache),
                   VCAN_BUSYBOX=str(bb), VCAN_QEMU=str(qemu), FAKE_MODE_FILE=str(mode_file),
                   VCAN_TMPDIR=str(jobs), **(extra_env or {}))
        r = subprocess.run([VCAN, "run", *args], capture_output=True, text=True, env=env, timeout=timeout)
        calls_file = tmp_path / "mode.calls"
        r.calls = calls_file.read_text().split() if calls_file.exists() else []   # type: ignore[attr-defined]
        if calls_file.exists():
            calls_file.unlink()
        r.jobs_left = os.listdir(jobs)                                            # type: ignore[attr-defined]
        return r
    run.cache = cache
    return run


def test_guest_exit_status_and_output(fake_guest):
    r = fake_guest("7", "-i", "vcan0", "-i", "vcan1", "--", "true")
    assert r.returncode == 7
    assert r.stdout == "ifaces=vcan0,vcan1\n" and r.stderr == "to stderr\n"
    assert r.calls == ["vmlinux"] and r.jobs_left == []


def test_guest_output_without_streaming(fake_guest):
    r = fake_guest("0", "true", extra_env={"VCAN_STREAM": "0"})
    assert (r.returncode, r.stdout, r.stderr) == (0, "ifaces=vcan0\n", "to stderr\n")


def test_guest_timeout_kills_the_guest(fake_guest):
    r = fake_guest("hang", "-t", "2", "--", "sleep", "1000")
    assert r.returncode == EX_TIMEOUT
    assert r.stderr.strip() == "vcan: timeout: 'sleep' did not finish within 2 s; the guest was killed"
    assert r.jobs_left == []


def test_guest_that_never_boots(fake_guest):
    r = fake_guest("noboot", "true", extra_env={"VCAN_BOOT_TIMEOUT": "1", "VCAN_KERNEL_BOOT": "bzimage"})
    assert r.returncode == EX_INTERNAL
    assert r.stderr.startswith("vcan: the guest did not boot (not up after 1 s, QEMU killed)")


def test_qemu_that_dies_shows_its_log(fake_guest):
    r = fake_guest("die", "true")
    assert r.returncode == EX_INTERNAL
    assert "retrying with the bzImage" in r.stderr
    assert "vcan: the guest did not boot (QEMU exited with status 1: qemu: cannot boot this)" in r.stderr
    assert "last lines of qemu.log" in r.stderr and r.calls == ["vmlinux", "vmlinuz"]


def test_guest_without_exit_status(fake_guest):
    r = fake_guest("norc", "true")
    assert r.returncode == EX_INTERNAL
    assert "the guest ended without reporting an exit status (QEMU exit status 0)" in r.stderr


def test_pvh_failure_falls_back_to_the_bzimage_and_is_remembered(fake_guest):
    r = fake_guest("pvh-broken", "true")
    assert r.returncode == 0 and r.calls == ["vmlinux", "vmlinuz"]
    assert (fake_guest.cache / "pvh-broken").exists()
    r = fake_guest("pvh-broken", "true")
    assert r.returncode == 0 and r.calls == ["vmlinuz"]


def test_sigterm_stops_the_guest(fake_guest, tmp_path):
    (tmp_path / "mode").write_text("hang")
    env = dict(os.environ, VCAN_MODE="guest", VCAN_NO_INSTALL="1", VCAN_CACHE_DIR=str(fake_guest.cache),
               VCAN_BUSYBOX=str(tmp_path / "busybox"), VCAN_QEMU=str(tmp_path / "qemu"),
               FAKE_MODE_FILE=str(tmp_path / "mode"), VCAN_TMPDIR=str(tmp_path / "jobs"))
    p = subprocess.Popen([VCAN, "run", "true"], env=env, stderr=subprocess.PIPE, text=True,
                         preexec_fn=lambda: signal.signal(signal.SIGHUP, signal.SIG_IGN))   # as nohup
    jobs = tmp_path / "jobs"
    for _ in range(100):
        if any((jobs / d / "booted").exists() for d in os.listdir(jobs)):
            break
        time.sleep(0.1)
    p.send_signal(signal.SIGHUP)            # ignored, as the caller asked
    time.sleep(1)
    assert p.poll() is None
    p.terminate()
    _out, err = p.communicate(timeout=30)
    assert p.returncode == 143 and "SIGTERM received: stopping the guest" in err
    assert os.listdir(tmp_path / "jobs") == []


def test_a_slow_pvh_boot_is_retried_but_not_remembered(fake_guest):
    # the fake "noboot-pvh" hangs on the vmlinux (a boot slower than its 1 s limit here)
    r = fake_guest("noboot-pvh", "true", extra_env={"VCAN_BOOT_TIMEOUT": "1"})
    assert r.returncode == 0 and r.calls == ["vmlinux", "vmlinuz"]
    assert "not up after 1 s" in r.stderr
    assert not (fake_guest.cache / "pvh-broken").exists()


def test_stale_cache_is_rebuilt_not_used(fake_guest, tmp_path):
    (fake_guest.cache / "stamp").write_text("format=1 old\n")
    c = vc.Cache(str(fake_guest.cache), str(tmp_path / "busybox"))
    assert c.kernel_ok() and not c.ok()
    (fake_guest.cache / "kernel" / "modules" / "vcan.ko").unlink()
    assert not c.kernel_ok()


def test_shlex_quoting_matches_the_shell():
    # job.sh's quoting must survive any byte a caller's variable may hold
    nasty = "a'b\"c$d`e\\f\ng"
    r = subprocess.run(["bash", "-c", f"printf %s {shlex.quote(nasty)}"], capture_output=True, text=True)
    assert r.stdout == nasty
