"""Shared bits of tools/vcan: exit statuses, messages, the environment knobs.

Standard library only: tools/vcan runs before (and without) the package install.
"""
from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
from collections.abc import Mapping, Sequence

PROG = "vcan"

EX_USAGE = 2
EX_UNAVAILABLE = 3
EX_TIMEOUT = 124
EX_INTERNAL = 125
EX_NOTFOUND = 127

GUEST_PKGS = "qemu-system-x86 busybox-static cpio"
DEFAULT_TIMEOUT = 1800
CACHE_FORMAT = 2
# Kernel modules for the guest: required ones, then optional extras.
REQUIRED_MODULES = ("virtio_pci", "9pnet_virtio", "9p", "can", "can_raw", "can_dev", "vcan")
OPTIONAL_MODULES = ("can_bcm", "can_gw", "vxcan", "can_isotp", "can_j1939")
# Variables always carried into the guest (when set on the host).
BASE_PASS_ENV = ("PATH", "HOME", "USER", "LOGNAME", "LANG", "LC_ALL", "LC_CTYPE", "TERM", "TZ",
                 "TMPDIR", "VIRTUAL_ENV", "PYTHONPATH", "PYENV_ROOT", "PYENV_VERSION")

PKG_DIR = os.path.dirname(os.path.abspath(__file__))
GUEST_INIT = os.path.join(PKG_DIR, "guest-init.sh")

_IFACE_RE = re.compile(r"[A-Za-z0-9_.-]{1,15}")
_NAME_RE = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")
_UINT_RE = re.compile(r"[0-9]+")


class VcanExit(Exception):
    """Stop with exit status `code`, after printing `message` (if any) as 'vcan: message'."""

    def __init__(self, code: int, message: str = "") -> None:
        super().__init__(message)
        self.code = code
        self.message = message


def msg(text: str) -> None:
    sys.stderr.write(f"{PROG}: {text}\n")
    sys.stderr.flush()


def vmsg(text: str, env: Mapping[str, str] | None = None) -> None:
    if (os.environ if env is None else env).get("VCAN_VERBOSE", "0") == "1":
        msg(text)


def valid_iface(name: str) -> bool:
    return _IFACE_RE.fullmatch(name) is not None


def valid_name(name: str) -> bool:
    return _NAME_RE.fullmatch(name) is not None


def valid_uint(text: str) -> bool:
    return _UINT_RE.fullmatch(text) is not None


def check_ifaces(ifaces: Sequence[str]) -> None:
    for i in ifaces:
        if not valid_iface(i):
            raise VcanExit(EX_USAGE, f"invalid interface name '{i}' (1-15 chars of A-Z a-z 0-9 _ . -)")


def have(cmd: str) -> bool:
    return shutil.which(cmd) is not None


def is_root() -> bool:
    return os.geteuid() == 0


def run_quiet(args: Sequence[str], **kw) -> subprocess.CompletedProcess:
    """Run a helper command, capturing its output as text; a missing binary is status 127."""
    try:
        return subprocess.run(list(args), capture_output=True, text=True, check=False, **kw)
    except FileNotFoundError as e:
        return subprocess.CompletedProcess(list(args), EX_NOTFOUND, "", str(e))
