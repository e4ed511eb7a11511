"""Native SocketCAN: modprobe vcan, ip link add, and running CMD directly."""
from __future__ import annotations

import glob
import os
import signal
import subprocess
from collections.abc import Sequence

from .common import (
    EX_TIMEOUT,
    EX_UNAVAILABLE,
    EX_USAGE,
    VcanExit,
    check_ifaces,
    have,
    is_root,
    msg,
    run_quiet,
    vmsg,
)


class NativeUnavailable(Exception):
    """Native vcan cannot be used; the message says why."""


def iface_exists(name: str) -> bool:
    return os.path.exists(f"/sys/class/net/{name}")


def iface_is_vcan(name: str) -> bool:
    r = run_quiet(["ip", "-details", "link", "show", "dev", name])
    return r.returncode == 0 and "vcan" in r.stdout.split()


def kernel_has_vcan() -> None:
    """Return if the running kernel supports vcan, else raise NativeUnavailable(why)."""
    kr = os.uname().release
    if os.path.isdir("/sys/module/vcan"):
        return
    if is_root() and have("modprobe"):
        run_quiet(["modprobe", "-q", "vcan"])
        run_quiet(["modprobe", "-q", "can-raw"])
        if os.path.isdir("/sys/module/vcan"):
            return
    try:
        with open(f"/lib/modules/{kr}/modules.builtin", encoding="utf-8", errors="replace") as f:
            if any(line.rstrip().endswith("/vcan.ko") for line in f):
                return
    except OSError:
        pass
    if is_root() and have("ip"):
        probe = f"vcnprobe{os.getpid()}"[:15]
        r = run_quiet(["ip", "link", "add", "dev", probe, "type", "vcan"])
        if r.returncode == 0:
            run_quiet(["ip", "link", "del", "dev", probe])
            return
        out = (r.stdout + r.stderr).strip() or "failed"
        raise NativeUnavailable(f"kernel {kr} has no SocketCAN vcan support ('ip link add type vcan': {out}; "
                                "CONFIG_CAN/CONFIG_CAN_VCAN not available)")
    if not is_root():
        if glob.glob(f"/lib/modules/{kr}/**/vcan.ko*", recursive=True):
            raise NativeUnavailable(f"kernel {kr} has vcan as a module, but loading it needs root "
                                    "(sudo tools/vcan up)")
        raise NativeUnavailable(f"kernel {kr} shows no vcan support (no vcan module loaded or available); "
                                "creating interfaces would need root anyway")
    raise NativeUnavailable(f"kernel {kr} has no vcan module and 'ip' (iproute2) is not installed")


def _is_up(name: str) -> bool:
    try:
        with open(f"/sys/class/net/{name}/operstate", encoding="utf-8") as f:
            if f.read().strip() == "down":
                return False
    except OSError:
        pass
    r = run_quiet(["ip", "link", "show", "dev", name])
    head = r.stdout.split(">", 1)[0]
    return r.returncode == 0 and ("<UP" in head or ",UP" in head)


def native_ensure(ifaces: Sequence[str]) -> None:
    """Make sure every interface exists natively and is up, else raise NativeUnavailable."""
    if all(iface_exists(i) for i in ifaces):
        for i in ifaces:
            if not _is_up(i):
                r = run_quiet(["ip", "link", "set", "dev", i, "up"])
                if r.returncode != 0:
                    out = (r.stdout + r.stderr).strip()
                    raise NativeUnavailable(f"{i} exists but cannot be set up: {out}")
        return
    kernel_has_vcan()
    if not is_root():
        raise NativeUnavailable("the kernel has vcan, but creating interfaces needs root "
                                f"(run: sudo tools/vcan up {' '.join(ifaces)})")
    if not have("ip"):
        raise NativeUnavailable("'ip' (iproute2) is not installed: apt-get install iproute2")
    for i in ifaces:
        if not iface_exists(i):
            r = run_quiet(["ip", "link", "add", "dev", i, "type", "vcan"])
            if r.returncode != 0:
                raise NativeUnavailable(f"ip link add dev {i} type vcan: {(r.stdout + r.stderr).strip()}")
        r = run_quiet(["ip", "link", "set", "dev", i, "up"])
        if r.returncode != 0:
            raise NativeUnavailable(f"ip link set dev {i} up: {(r.stdout + r.stderr).strip()}")


def cmd_up(ifaces: Sequence[str]) -> int:
    ifaces = list(ifaces) or ["vcan0"]
    check_ifaces(ifaces)
    if os.environ.get("VCAN_MODE", "auto") == "guest":
        raise VcanExit(EX_USAGE, "'up' creates native interfaces only; with VCAN_MODE=guest use: "
                       "tools/vcan run -- CMD")
    try:
        native_ensure(ifaces)
    except NativeUnavailable as e:
        why = str(e)
        msg(f"cannot create {' '.join(ifaces)} natively: {why}")
        if "no SocketCAN" in why or "no vcan" in why:
            msg("this kernel has no CAN; run your command inside a throwaway QEMU guest instead:")
            msg("  tools/vcan run" + "".join(f" --iface {i}" for i in ifaces) + " -- CMD [ARGS...]")
        return EX_UNAVAILABLE
    for i in ifaces:
        if not iface_is_vcan(i):
            msg(f"warning: {i} exists but is not a vcan interface")
        print(f"{i}: up", flush=True)
    return 0


def cmd_down(ifaces: Sequence[str]) -> int:
    ifaces = list(ifaces) or ["vcan0"]
    check_ifaces(ifaces)
    rc = 0
    for i in ifaces:
        if not iface_exists(i):
            print(f"{i}: absent", flush=True)
            continue
        r = run_quiet(["ip", "link", "del", "dev", i])
        if r.returncode == 0:
            print(f"{i}: deleted", flush=True)
        else:
            msg(f"cannot delete {i}: {(r.stdout + r.stderr).strip()}")
            rc = 1
    return rc


def run_native(timeout: int, cmd: Sequence[str]) -> int:
    """Run CMD here; after `timeout` s (0: none) TERM it, KILL it 10 s later, and return 124."""
    vmsg(f"native mode: running {cmd[0]} directly")
    if timeout == 0:
        try:
            os.execvp(cmd[0], list(cmd))
        except OSError as e:
            msg(f"{cmd[0]}: {e.strerror}")
            return 127 if isinstance(e, FileNotFoundError) else 126
    try:
        p = subprocess.Popen(list(cmd))
    except OSError as e:
        msg(f"{cmd[0]}: {e.strerror}")
        return 127 if isinstance(e, FileNotFoundError) else 126
    try:
        rc = p.wait(timeout=timeout)
    except subprocess.TimeoutExpired:
        p.send_signal(signal.SIGTERM)
        try:
            p.wait(timeout=10)
        except subprocess.TimeoutExpired:
            p.kill()
            p.wait()
        msg(f"timeout: '{cmd[0]}' did not finish within {timeout} s")
        return EX_TIMEOUT
    if rc < 0:
        return 128 - rc
    if rc == EX_TIMEOUT:
        msg(f"timeout: '{cmd[0]}' did not finish within {timeout} s (or exited 124 itself)")
    return rc
