"""tools/vcan's command line: up, down, run, status, prepare, clean (see USAGE)."""
from __future__ import annotations

import os
import shutil
import sys
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

from . import native
from .cache import Apt, Cache, find_static_busybox, guest_missing_pkgs, guest_prereqs
from .common import (
    DEFAULT_TIMEOUT,
    EX_UNAVAILABLE,
    EX_USAGE,
    GUEST_PKGS,
    VcanExit,
    check_ifaces,
    have,
    is_root,
    msg,
    run_quiet,
    valid_name,
    valid_uint,
    vmsg,
)
from .guest import GuestConfig, GuestRun, Interrupted, install_signal_handlers

USAGE = """\
Usage: tools/vcan up [IFACE...]
       tools/vcan down [IFACE...]
       tools/vcan run [--iface IFACE]... [--timeout SECONDS] [--env NAME[=VALUE]]... [--] CMD [ARG...]
       tools/vcan status
       tools/vcan prepare
       tools/vcan clean
       tools/vcan --help

Give CMD real SocketCAN virtual CAN interfaces (vcan0 by default).

When the running kernel has SocketCAN (CONFIG_CAN, CONFIG_CAN_VCAN), the
interfaces are created natively (modprobe vcan; ip link add dev IFACE type
vcan; ip link set IFACE up) and CMD runs directly.  When it has not (WSL2's
stock kernel, many containers and CI VMs), `run` boots a throwaway QEMU x86-64
guest instead: Debian's linux-image-6.1.0-*-amd64 kernel plus a busybox
initramfs; the guest mounts this host's whole root filesystem over virtio-9p,
chroots into it, creates the interfaces, cd's to your current directory and
runs CMD with your PATH, HOME, VIRTUAL_ENV, PYTHONPATH (and more, see
ENVIRONMENT).  Everything CMD sees is the host's own files, so the project's
binaries, Python, pip packages and can-utils work unchanged.  CMD's stdout,
stderr and exit status come back to the caller; kernel messages do not.

Commands:
  up [IFACE...]     Create and bring up IFACE (default vcan0) natively.  Needs
                    root and a kernel with CAN; if the kernel has no CAN it
                    says so and exits 3 (use `run` then).  Idempotent.
  down [IFACE...]   Delete native interfaces (default vcan0).
  run [OPTS] [--] CMD [ARG...]
                    Run CMD where the interfaces exist, natively or in the
                    guest (see VCAN_MODE).  Exit status is CMD's.
  status            Show whether native vcan works, whether QEMU, busybox-static
                    and cpio are installed, and the state of the guest cache.
                    Exit 0 if `run` can work, 3 if not.
  prepare           Build the guest cache now (download and unpack the kernel,
                    pack the initramfs) without running anything.  Handy as a
                    CI warm-up step.
  clean             Delete the guest cache.

Options for run:
  -i, --iface IFACE      Interface to create; repeatable (default: vcan0).
  -t, --timeout SECONDS  Kill CMD (and the guest) after SECONDS; exit 124.
                         Default 1800; 0 means no limit.
  -e, --env NAME[=VALUE] Also pass NAME (from the caller's environment, or
                         set to VALUE) to CMD in the guest; repeatable.
  --                     End of options; CMD follows.

Guest mode details:
  * First use downloads the newest linux-image-6.1.0-N-amd64 with `apt-get
    download` (about 70 MB), unpacks it with dpkg-deb -x, keeps only the
    kernel and the needed modules and builds the initramfs, all under
    build/vcan-guest/ in the repository (about 7 s).  Later runs reuse it;
    an incomplete or outdated cache is rebuilt automatically.
  * Boot + a trivial command takes about 4-5 s (TCG software emulation).
    Code runs several times slower than on the host: boot once and run a
    whole test suite inside one `run`.
  * CMD's stdout and stderr are written to files on the shared filesystem and
    streamed live to the caller's stdout and stderr.  They stay separate, but
    their relative order is not kept, and CMD's stdout is a regular file, not
    a terminal (so Python and C stdio use block buffering; set
    PYTHONUNBUFFERED=1 via --env for line-by-line output).  CMD's stdin is
    /dev/null.  CMD runs as root in the guest.
  * The guest sees the host filesystem read-write: files CMD writes are on the
    host.  /proc, /sys, /dev, /dev/pts and /dev/shm are the guest's own.
    Network: loopback only.  VCAN_IN_GUEST=1 is set for CMD.
  * Ctrl-C, SIGTERM or SIGHUP kill the guest and delete the temp files.

Packages: guest mode needs qemu-system-x86, busybox-static and cpio (and
apt-get/dpkg-deb for the first download).  When they are missing and you are
root, they are installed with apt-get install -y (waiting for the dpkg lock);
otherwise the tool prints the apt-get command and exits 3.  cansend/candump
come from can-utils.

Exit status:
  run: CMD's exit status; 124 timeout; 125 the guest failed (boot failure,
  cannot cd, ...; the console log tail is printed), or CMD exited 0 but the
  host refused some of its writes at writeback (a full disk: one line says
  so; a non-zero CMD status is kept, with that line); 127 CMD not found;
  130/143/129 interrupted by SIGINT/SIGTERM/SIGHUP.
  all: 2 usage error; 3 vcan unavailable (why and what to install is printed).

ENVIRONMENT
  VCAN_MODE=auto|native|guest  auto (default): native if the kernel has CAN
                          (creating the interfaces if missing), else guest.
  VCAN_PASS_ENV="A B"     Extra variables to carry into the guest.  Always
                          carried when set: PATH HOME USER LOGNAME LANG LC_ALL
                          LC_CTYPE TERM TZ TMPDIR VIRTUAL_ENV PYTHONPATH
                          PYENV_ROOT PYENV_VERSION.
  VCAN_PYENV=1            If PATH holds pyenv shims, put the selected pyenv
                          version's bin dir before them in the guest (what
                          `pyenv exec` does; a shim costs ~10 s under TCG).
                          0 passes PATH unchanged.
  VCAN_ACCEL=tcg|kvm      tcg (default).  kvm tries KVM first and falls back
                          to TCG if the guest has not booted within
                          VCAN_KVM_BOOT_TIMEOUT seconds (default 20).
  VCAN_MEM=2048 VCAN_SMP=2  Guest memory (MiB) and CPUs.
  VCAN_CPU=max            QEMU CPU model under TCG (numpy 2 needs x86-64-v2,
                          which the default qemu64 model lacks).
  VCAN_BOOT_TIMEOUT=300   Give up if the guest has not mounted the host
                          filesystem after this many seconds (exit 125).
  VCAN_9P_CACHE=loose     Cache mode of the guest's view of /: loose (default;
                          about 2-3x faster exec and imports; guest writes
                          reach the host within ~1 s and at exit, and a write
                          the host refuses then fails the run, see 125 above;
                          changes the host makes to files the guest already
                          read may go unseen during the run) or none (fully
                          coherent). CMD's stdout/stderr/exit status never go
                          through this cache.
  VCAN_9P_OPTS=OPTS       Extra 9p mount options for / (comma separated).
  VCAN_KERNEL_BOOT=pvh|bzimage  pvh (default) boots the unpacked vmlinux
                          directly (~3 s faster); falls back to the bzImage.
  VCAN_CACHE_DIR=DIR      Cache location (default: build/vcan-guest in repo).
  VCAN_KERNEL_PKG=NAME    Kernel package to download instead of the newest
                          linux-image-6.1.0-N-amd64.
  VCAN_KERNEL_DEB=FILE    Use this kernel .deb instead of downloading one.
  VCAN_QEMU=PATH          QEMU binary (default qemu-system-x86_64).
  VCAN_BUSYBOX=PATH       Static busybox for the initramfs (default: busybox-static's).
  VCAN_NO_INSTALL=1       Never run apt-get; just say what is missing.
  VCAN_KEEP=1             Keep the per-run temp dir (console log etc.).
  VCAN_TMPDIR=DIR         Where per-run temp dirs go (default $TMPDIR or /tmp).
  VCAN_VERBOSE=1          Progress messages (mode chosen, boot time...).
  VCAN_STREAM=0           Print CMD's output only after the guest exits.

Examples:
  tools/vcan run -- candump -n 1 vcan0
  tools/vcan run -i vcan0 -i vcan1 -- python3 -m pytest tests/sil
  VCAN_MODE=guest tools/vcan run -- sh -c 'cansend vcan0 123#11; echo done'
  sudo tools/vcan up vcan0 vcan1
"""


@dataclass
class RunArgs:
    cmd: list[str]
    ifaces: list[str] = field(default_factory=list)
    timeout: int = DEFAULT_TIMEOUT
    extra_env: list[tuple[str, str]] = field(default_factory=list)
    help: bool = False


def _add_env(spec: str, env: Mapping[str, str], out: list[tuple[str, str]]) -> None:
    name, eq, value = spec.partition("=")
    if not valid_name(name):
        raise VcanExit(EX_USAGE, f"--env: invalid variable name '{name}'")
    if eq:
        out.append((name, value))
    elif name in env:
        out.append((name, env[name]))


def parse_run_args(argv: Sequence[str], env: Mapping[str, str]) -> RunArgs:
    """`run`'s options, as the bash tool took them: options until the first non-option or `--`."""
    a = RunArgs(cmd=[])
    timeout = str(DEFAULT_TIMEOUT)
    i = 0
    argv = list(argv)
    while i < len(argv):
        x = argv[i]
        if x in ("-i", "--iface", "-t", "--timeout", "-e", "--env"):
            if i + 1 >= len(argv):
                need = {"i": "an interface name", "t": "a number of seconds", "e": "NAME or NAME=VALUE"}
                raise VcanExit(EX_USAGE, f"{x} needs {need[x.lstrip('-')[0]]}")
            val = argv[i + 1]
            i += 2
        elif x.startswith(("--iface=", "--timeout=", "--env=")):
            x, _, val = x.partition("=")
            i += 1
        elif x in ("-h", "--help"):
            a.help = True
            return a
        elif x == "--":
            i += 1
            break
        elif x.startswith("-"):
            raise VcanExit(EX_USAGE, f"run: unknown option '{x}' (see tools/vcan --help)")
        else:
            break
        if x in ("-i", "--iface"):
            a.ifaces.append(val)
        elif x in ("-t", "--timeout"):
            timeout = val
        else:
            _add_env(val, env, a.extra_env)
    a.cmd = argv[i:]
    if not a.cmd:
        raise VcanExit(EX_USAGE, "run: no command given (usage: tools/vcan run [OPTIONS] -- CMD [ARG...])")
    if not valid_uint(timeout):
        raise VcanExit(EX_USAGE, f"--timeout must be a whole number of seconds, not '{timeout}'")
    a.timeout = int(timeout)
    a.ifaces = a.ifaces or ["vcan0"]
    check_ifaces(a.ifaces)
    return a


class Tool:
    """The commands, with the repository (for the default cache dir) and environment they run in."""

    def __init__(self, repo_dir: str | None, env: Mapping[str, str] | None = None) -> None:
        self.env = os.environ if env is None else env
        self.repo_dir = repo_dir
        if self.env.get("VCAN_CACHE_DIR"):
            self.cache_dir = self.env["VCAN_CACHE_DIR"]
        elif repo_dir:
            self.cache_dir = os.path.join(repo_dir, "build", "vcan-guest")
        else:
            xdg = self.env.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
            self.cache_dir = os.path.join(xdg, "iwip-vcan")
        self.qemu = self.env.get("VCAN_QEMU", "qemu-system-x86_64")
        self.apt = Apt()
        self.native_why = ""

    def cache(self) -> Cache:
        bb = find_static_busybox(self.env)
        if bb is None:
            raise VcanExit(EX_UNAVAILABLE, "busybox-static is not installed")
        return Cache(self.cache_dir, bb)

    def run(self, argv: Sequence[str]) -> int:
        a = parse_run_args(argv, self.env)
        if a.help:
            sys.stdout.write(USAGE)
            return 0
        mode = self.env.get("VCAN_MODE", "auto")
        if mode not in ("auto", "native", "guest"):
            raise VcanExit(EX_USAGE, f"VCAN_MODE must be auto, native or guest, not '{mode}'")
        if mode == "guest":
            self.native_why = "skipped (VCAN_MODE=guest)"
        else:
            try:
                native.native_ensure(a.ifaces)
                return native.run_native(a.timeout, a.cmd)
            except native.NativeUnavailable as e:
                self.native_why = str(e)
                if mode == "native":
                    raise VcanExit(EX_UNAVAILABLE, "VCAN_MODE=native but native vcan is not usable: "
                                   f"{self.native_why}") from None
                vmsg(f"native vcan not usable ({self.native_why}); using the QEMU guest", self.env)
        guest_prereqs(self.qemu, self.apt, self.native_why)
        cache = self.cache()
        cache.ensure(self.apt)
        cfg = GuestConfig.from_env(self.env)
        g = GuestRun(cfg=cfg, cache_dir=self.cache_dir, timeout=a.timeout, env=self.env,
                     stream=self.env.get("VCAN_STREAM", "1") != "0",
                     keep=self.env.get("VCAN_KEEP", "0") == "1")
        try:
            return g.run(a.cmd, a.ifaces, a.extra_env)
        except Interrupted as e:
            msg(f"{e.name} received: stopping the guest")
            return e.code
        finally:
            g.cleanup()

    def status(self) -> int:
        ok_native = False
        ok_guest = True

        def row(k: str, v: str) -> None:
            print(f"  {k:<20} {v}")

        print("tools/vcan status")
        row("host kernel", f"{os.uname().release} ({os.uname().machine})")
        if native.iface_exists("vcan0") and native.iface_is_vcan("vcan0"):
            ok_native = True
            row("native vcan", "yes: vcan0 exists")
        else:
            try:
                native.kernel_has_vcan()
                ok_native = True
                row("native vcan", "yes: the kernel supports vcan (tools/vcan up creates it)" if is_root()
                    else "kernel supports vcan, but creating interfaces needs root")
            except native.NativeUnavailable as e:
                row("native vcan", f"no: {e}")
        if have(self.qemu):
            qv = run_quiet([self.qemu, "--version"]).stdout.splitlines()
            ver = qv[0].replace("QEMU emulator ", "") if qv else "?"
            row("qemu-system-x86_64", f"yes: {shutil.which(self.qemu)} ({ver})")
        else:
            row("qemu-system-x86_64", "MISSING (package qemu-system-x86)")
            ok_guest = False
        bb = find_static_busybox(self.env)
        row("busybox-static", f"yes: {bb}" if bb else "MISSING (package busybox-static)")
        ok_guest = ok_guest and bb is not None
        for tool in ("cpio", "gzip", "dpkg-deb", "apt-get"):
            row(tool, "yes" if have(tool) else "MISSING")
        ok_guest = ok_guest and have("cpio") and have("gzip")
        row("can-utils", "yes (cansend, candump)" if have("cansend") and have("candump")
            else "not installed (optional: apt-get install can-utils)")
        accel = self.env.get("VCAN_ACCEL", "tcg")
        row("/dev/kvm", f"present; accel: {accel} (KVM only with VCAN_ACCEL=kvm)"
            if os.path.exists("/dev/kvm") else "absent; accel: tcg")
        ok_guest = ok_guest and os.uname().machine == "x86_64"
        if bb and Cache(self.cache_dir, bb).ok():
            du = run_quiet(["du", "-sh", self.cache_dir]).stdout.split("\t")[0]
            row("guest cache", f"complete: {self.cache_dir} ({du}, kernel {Cache(self.cache_dir, bb).pkg()})")
        elif os.path.isdir(self.cache_dir):
            row("guest cache", f"incomplete or outdated: {self.cache_dir} (rebuilt on next run)")
        else:
            row("guest cache", f"absent: {self.cache_dir} (built on first run, ~70 MB download)")
        mode = self.env.get("VCAN_MODE", "auto")
        if mode == "native":
            use = "native" if ok_native else "none (native unavailable)"
        elif mode == "guest":
            use = "guest" if ok_guest else "none (guest unavailable)"
        elif ok_native and (is_root() or native.iface_exists("vcan0")):
            use = "native"
        else:
            use = "guest" if ok_guest else "none"
        row("run would use", f"{use} (VCAN_MODE={mode})")
        if use.startswith("none"):
            miss = " ".join(guest_missing_pkgs(self.qemu)) or GUEST_PKGS
            print(f"vcan is unavailable: install with: apt-get install {miss}")
            return EX_UNAVAILABLE
        return 0

    def prepare(self) -> int:
        self.native_why = "not checked"
        guest_prereqs(self.qemu, self.apt, self.native_why)
        c = self.cache()
        c.ensure(self.apt)
        print(f"guest cache ready: {self.cache_dir} (kernel {c.pkg()})")
        return 0

    def clean(self) -> int:
        d = self.cache_dir
        if os.path.isdir(d):
            if os.path.realpath(d) in {"/", os.path.realpath(self.repo_dir or "/"),
                                       os.path.realpath(os.path.expanduser("~"))}:
                raise VcanExit(EX_USAGE, f"refusing to delete {d}")
            shutil.rmtree(d)
            print(f"removed {d}")
        else:
            print(f"no cache at {d}")
        return 0


def main(argv: Sequence[str] | None = None, repo_dir: str | None = None) -> int:
    """tools/vcan's entry point; returns the exit status (see USAGE)."""
    argv = sys.argv[1:] if argv is None else list(argv)
    if not argv:
        sys.stderr.write(USAGE)
        return EX_USAGE
    install_signal_handlers()
    tool = Tool(repo_dir)
    sub, rest = argv[0], argv[1:]
    try:
        if sub in ("-h", "--help", "help"):
            sys.stdout.write(USAGE)
            return 0
        if sub == "up":
            return native.cmd_up(rest)
        if sub == "down":
            return native.cmd_down(rest)
        if sub == "run":
            return tool.run(rest)
        if sub == "status":
            return tool.status()
        if sub == "prepare":
            return tool.prepare()
        if sub == "clean":
            return tool.clean()
        msg(f"unknown command '{sub}'")
        sys.stderr.write(USAGE)
        return EX_USAGE
    except VcanExit as e:
        if e.message:
            msg(e.message)
        return e.code
    except Interrupted as e:
        msg(f"{e.name} received: stopping")
        return e.code
    finally:
        sys.stdout.flush()
