"""The guest cache: Debian's kernel, its CAN/9p modules in load order, the initramfs.

Layout (CACHE_DIR, default build/vcan-guest in the repository):
  kernel/{vmlinuz,kver,pkg,ok,modules.order,modules/*.ko}   kernel stage
  vmlinux  initramfs.gz  stamp  [pvh-broken]  .lock         boot stage
`stamp` is written last; a stage that is incomplete or outdated is rebuilt.
"""
from __future__ import annotations

import fcntl
import gzip
import hashlib
import lzma
import os
import re
import shutil
import subprocess
import tempfile
import time
import zlib
from collections.abc import Iterable, Mapping, Sequence
from typing import Callable

from .common import (
    CACHE_FORMAT,
    EX_INTERNAL,
    EX_UNAVAILABLE,
    GUEST_INIT,
    GUEST_PKGS,
    OPTIONAL_MODULES,
    REQUIRED_MODULES,
    VcanExit,
    have,
    is_root,
    msg,
    run_quiet,
    valid_uint,
    vmsg,
)

Runner = Callable[[Sequence[str]], subprocess.CompletedProcess]

# --------------------------------------------------------------------------
# host prerequisites


def is_static(path: str) -> bool:
    r = run_quiet(["ldd", path], env=dict(os.environ, LC_ALL="C"))
    out = r.stdout + r.stderr
    return "not a dynamic executable" in out or "statically linked" in out


def find_static_busybox(env: Mapping[str, str] | None = None) -> str | None:
    """Path of a static busybox (VCAN_BUSYBOX overrides), or None."""
    env = os.environ if env is None else env
    if env.get("VCAN_BUSYBOX"):
        return env["VCAN_BUSYBOX"] if os.access(env["VCAN_BUSYBOX"], os.X_OK) else None
    r = run_quiet(["dpkg-query", "-W", "-f=${db:Status-Status}", "busybox-static"])
    if r.returncode == 0 and r.stdout == "installed":
        for f in ("/bin/busybox", "/usr/bin/busybox"):
            if os.access(f, os.X_OK):
                return f
    for f in ("/bin/busybox", "/usr/bin/busybox", "/usr/lib/initramfs-tools/bin/busybox"):
        if os.access(f, os.X_OK) and is_static(f):
            return f
    return None


def guest_missing_pkgs(qemu: str) -> list[str]:
    """The Debian packages guest mode still needs."""
    miss = []
    if not have(qemu):
        miss.append("qemu-system-x86")
    if find_static_busybox() is None:
        miss.append("busybox-static")
    for tool in ("cpio", "gzip"):
        if not have(tool):
            miss.append(tool)
    return miss


class Apt:
    """apt-get, retrying while another process holds the dpkg/apt lock."""

    LOCKED = re.compile(r"could not get lock|unable to lock|is another process using it", re.I)

    def __init__(self) -> None:
        self.updated = False

    def run(self, *args: str) -> bool:
        t0 = time.monotonic()
        mx = os.environ.get("VCAN_APT_LOCK_WAIT", "900")
        max_wait = int(mx) if valid_uint(mx) else 900
        waited = False
        while True:
            r = run_quiet(["apt-get", "-o", "DPkg::Lock::Timeout=60", *args],
                          env=dict(os.environ, DEBIAN_FRONTEND="noninteractive"))
            out = (r.stdout + r.stderr).splitlines()
            if r.returncode == 0:
                _err_lines(out[-3:])
                return True
            if self.LOCKED.search("\n".join(out)) and time.monotonic() - t0 < max_wait:
                if not waited:
                    msg("waiting for another apt/dpkg process to release its lock...")
                waited = True
                time.sleep(5)
                continue
            _err_lines(out[-15:])
            return False

    def update_once(self) -> bool:
        if self.updated:
            return True
        self.updated = True
        msg("running apt-get update...")
        return self.run("update")

    def install(self, pkgs: Sequence[str]) -> bool:
        msg(f"installing: {' '.join(pkgs)}")
        if self.run("install", "-y", "--no-install-recommends", *pkgs):
            return True
        return self.update_once() and self.run("install", "-y", "--no-install-recommends", *pkgs)


def _err_lines(lines: Iterable[str]) -> None:
    import sys
    for line in lines:
        sys.stderr.write(line + "\n")


def guest_prereqs(qemu: str, apt: Apt, native_why: str) -> None:
    if os.uname().machine != "x86_64":
        raise VcanExit(EX_UNAVAILABLE, f"no native vcan ({native_why or 'kernel has no CAN'}), and the QEMU "
                       "guest fallback only supports x86_64 hosts (this is "
                       f"{os.uname().machine}): the guest runs the host's own binaries")
    miss = guest_missing_pkgs(qemu)
    if miss and is_root() and have("apt-get") and os.environ.get("VCAN_NO_INSTALL", "0") != "1":
        apt.install(miss)
        miss = guest_missing_pkgs(qemu)
    if miss:
        msg("vcan is not available here:")
        msg(f"  native: {native_why or 'not usable'}")
        msg(f"  guest:  missing package(s): {' '.join(miss)}")
        msg("install them with:")
        msg(f"  {'' if is_root() else 'sudo '}apt-get install {GUEST_PKGS}")
        raise VcanExit(EX_UNAVAILABLE)
    if not os.access(GUEST_INIT, os.R_OK):
        raise VcanExit(EX_INTERNAL, f"missing helper {GUEST_INIT} (part of the iwip_tools.vcan package)")


# --------------------------------------------------------------------------
# kernel discovery


def pick_kernel_pkg(run: Runner = run_quiet) -> str | None:
    """Newest downloadable linux-image-6.1.0-N-amd64, e.g. linux-image-6.1.0-58-amd64."""
    r = run(["apt-cache", "pkgnames", "linux-image-6.1.0-"])
    names = [n for n in r.stdout.split() if re.fullmatch(r"linux-image-6\.1\.0-[0-9]+-amd64", n)]
    names.sort(key=lambda n: int(n.split("-")[3]), reverse=True)
    for p in names[:8]:
        s = run(["apt-cache", "show", "--no-all-versions", p])
        if re.search(r"^Filename:", s.stdout, re.M):
            return p
    return None


def norm(name: str) -> str:
    """Module name as the kernel compares them: dashes are underscores."""
    return name.replace("-", "_")


def ko_base(path: str) -> str:
    b = os.path.basename(path)
    return b[:b.index(".ko")] if ".ko" in b else b


def decompress_ko(src: str, dst: str) -> None:
    if src.endswith(".ko"):
        shutil.copyfile(src, dst)
    elif src.endswith(".ko.xz"):
        with lzma.open(src) as f, open(dst, "wb") as o:
            shutil.copyfileobj(f, o)
    elif src.endswith(".ko.gz"):
        with gzip.open(src) as f, open(dst, "wb") as o:
            shutil.copyfileobj(f, o)
    elif src.endswith(".ko.zst"):
        with open(dst, "wb") as o:
            if subprocess.run(["zstd", "-qdc", "--", src], stdout=o, check=False).returncode != 0:
                raise OSError(f"zstd -d {src} failed")
    else:
        raise OSError(f"unknown module compression: {src}")


def ko_depends(data: bytes) -> list[str]:
    """The modinfo 'depends=' list of a .ko's contents."""
    for field in data.split(b"\0"):
        if field.startswith(b"depends="):
            return [d for d in field[len(b"depends="):].decode("ascii", "replace").split(",") if d]
    return []


def resolve_modules(mdir: str, out_dir: str, required: Sequence[str] = REQUIRED_MODULES,
                    optional: Sequence[str] = OPTIONAL_MODULES) -> list[str]:
    """Unpack the needed modules of kernel tree `mdir` into out_dir as NAME.ko and return their
    load order (a depth-first topological sort over each module's depends=).  Built-in modules
    are skipped; a missing required module raises VcanExit, a missing optional one is left out."""
    modpath: dict[str, str] = {}
    for root, _dirs, files in os.walk(mdir):
        for f in files:
            if ".ko" in f:
                modpath[norm(ko_base(f))] = os.path.join(root, f)
    builtin: set[str] = set()
    try:
        with open(os.path.join(mdir, "modules.builtin"), encoding="utf-8") as fh:
            builtin = {norm(ko_base(line.strip())) for line in fh if line.strip()}
    except OSError:
        pass
    state: dict[str, str] = {}
    order: list[str] = []

    def visit(name: str, req: bool) -> bool:
        n = norm(name)
        if state.get(n) == "done":
            return True
        if state.get(n) == "visiting":
            msg(f"module dependency cycle at {n}")
            return False
        if n in builtin:
            state[n] = "done"
            return True
        src = modpath.get(n)
        if src is None:
            if req:
                msg(f"kernel {os.path.basename(mdir)} has no module {n} (needed)")
            return False
        state[n] = "visiting"
        base = ko_base(src)
        dst = os.path.join(out_dir, base + ".ko")
        try:
            decompress_ko(src, dst)
        except OSError as e:
            msg(f"cannot unpack {src}: {e}")
            return False
        with open(dst, "rb") as fh:
            deps = ko_depends(fh.read())
        for d in deps:
            if not visit(d, True):
                return False
        state[n] = "done"
        order.append(base)
        return True

    for n in required:
        if not visit(n, True):
            raise VcanExit(EX_INTERNAL, "cannot resolve guest kernel modules")
    for n in optional:
        if not visit(n, False):
            vmsg(f"optional module {n} not available")
    return order


# --------------------------------------------------------------------------
# PVH vmlinux

MAGICS = (("xz", b"\xfd7zXZ\x00"), ("zstd", b"\x28\xb5\x2f\xfd"), ("gzip", b"\x1f\x8b\x08"))


def _unpack_stream(kind: str, data: bytes) -> bytes:
    if kind == "xz":
        return lzma.LZMADecompressor(format=lzma.FORMAT_XZ).decompress(data)
    if kind == "gzip":
        return zlib.decompressobj(16 + zlib.MAX_WBITS).decompress(data)
    r = subprocess.run(["zstd", "-qdc"], input=data, capture_output=True, check=False)
    return r.stdout


def extract_vmlinux(bzimage: str, out: str) -> bool:
    """Unpack the bzImage's payload into a plain ELF vmlinux with a Xen (PVH) note, which QEMU
    boots directly, skipping ~3 s of in-guest decompression under TCG.  False if impossible."""
    with open(bzimage, "rb") as f:
        img = f.read()
    for kind, magic in MAGICS:
        off = img.find(magic)
        if off < 0 or (kind == "zstd" and not have("zstd")):
            continue
        try:
            data = _unpack_stream(kind, img[off:])
        except (lzma.LZMAError, zlib.error, EOFError):
            continue
        if data[:4] == b"\x7fELF" and b"Xen" in data:
            with open(out + ".tmp", "wb") as o:
                o.write(data)
            os.replace(out + ".tmp", out)
            return True
    return False


# --------------------------------------------------------------------------
# the cache itself


class Cache:
    def __init__(self, cache_dir: str, busybox: str, guest_init: str = GUEST_INIT) -> None:
        self.dir = cache_dir
        self.kdir = os.path.join(cache_dir, "kernel")
        self.busybox = busybox
        self.guest_init = guest_init
        self.cleanup: list[str] = []

    def path(self, *p: str) -> str:
        return os.path.join(self.dir, *p)

    @staticmethod
    def _sha16(path: str) -> str:
        with open(path, "rb") as f:
            return hashlib.sha256(f.read()).hexdigest()[:16]

    def _read(self, *p: str) -> str:
        try:
            with open(self.path(*p), encoding="utf-8") as f:
                return f.read()
        except OSError:
            return ""

    def pkg(self) -> str:
        return self._read("kernel", "pkg").strip()

    def stamp(self) -> str:
        return (f"format={CACHE_FORMAT} kernel={self.pkg()} init={self._sha16(self.guest_init)} "
                f"busybox={self._sha16(self.busybox)}\n")

    def modules_order(self) -> list[str]:
        return [m for m in self._read("kernel", "modules.order").splitlines() if m]

    def kernel_ok(self) -> bool:
        k = self.kdir
        for f in ("vmlinuz", "modules.order", "pkg"):
            if not os.path.isfile(os.path.join(k, f)) or os.path.getsize(os.path.join(k, f)) == 0:
                return False
        if not os.path.isfile(os.path.join(k, "ok")):
            return False
        return all(os.path.getsize(os.path.join(k, "modules", m + ".ko")) > 0
                   if os.path.isfile(os.path.join(k, "modules", m + ".ko")) else False
                   for m in self.modules_order())

    def ok(self) -> bool:
        init = self.path("initramfs.gz")
        return (self.kernel_ok() and os.path.isfile(init) and os.path.getsize(init) > 0
                and self._read("stamp") == self.stamp())

    # -- building

    def build_kernel(self, apt: Apt) -> None:
        env = os.environ
        if not have("dpkg-deb"):
            raise VcanExit(EX_UNAVAILABLE, "dpkg-deb not found: guest mode needs a Debian-based host "
                           "(or set VCAN_KERNEL_DEB and install dpkg)")
        tmp = tempfile.mkdtemp(prefix=".fetch.", dir=self.dir)
        self.cleanup.append(tmp)
        no_install = env.get("VCAN_NO_INSTALL", "0") == "1"
        if env.get("VCAN_KERNEL_DEB"):
            deb = env["VCAN_KERNEL_DEB"]
            if not os.access(deb, os.R_OK):
                raise VcanExit(EX_UNAVAILABLE, f"VCAN_KERNEL_DEB={deb} is not readable")
            deb = os.path.realpath(deb)
            pkg = run_quiet(["dpkg-deb", "-f", deb, "Package"]).stdout.strip()
        else:
            if not have("apt-get"):
                raise VcanExit(EX_UNAVAILABLE, "apt-get not found: cannot download the guest kernel "
                               "(set VCAN_KERNEL_DEB=/path/to/linux-image-6.1.0-N-amd64_*.deb)")
            pkg = env.get("VCAN_KERNEL_PKG", "") or (pick_kernel_pkg() or "")
            if not pkg and is_root() and not no_install:
                apt.update_once()
                pkg = pick_kernel_pkg() or ""
            if not pkg:
                raise VcanExit(EX_UNAVAILABLE, "apt-cache knows no linux-image-6.1.0-N-amd64 package (run "
                               "'apt-get update' as root; Debian 12 bookworm sources needed, or set "
                               "VCAN_KERNEL_DEB)")
            msg(f"building the guest cache: downloading kernel {pkg} (apt-get download, ~70 MB)...")
            os.chmod(tmp, 0o755)
            r = run_quiet(["apt-get", "download", pkg], cwd=tmp)
            if r.returncode != 0 and is_root() and not apt.updated and not no_install:
                apt.update_once()
                r = run_quiet(["apt-get", "download", pkg], cwd=tmp)
            debs = sorted(f for f in os.listdir(tmp) if f.endswith(".deb"))
            if not debs:
                _err_lines((r.stdout + r.stderr).splitlines()[-5:])
                raise VcanExit(EX_UNAVAILABLE, f"apt-get download {pkg} failed (no network to the Debian "
                               "mirror?)")
            deb = os.path.join(tmp, debs[0])
        ver = run_quiet(["dpkg-deb", "-f", deb, "Version"]).stdout.strip()
        msg(f"unpacking {pkg} {ver} (dpkg-deb -x)...")
        kroot = os.path.join(tmp, "x")
        if run_quiet(["dpkg-deb", "-x", deb, kroot]).returncode != 0:
            raise VcanExit(EX_INTERNAL, f"dpkg-deb -x {deb} failed")
        vmlinuz = sorted(os.path.join(kroot, "boot", f) for f in _listdir(os.path.join(kroot, "boot"))
                         if f.startswith("vmlinuz-"))
        kvers = sorted(_listdir(os.path.join(kroot, "lib", "modules")))
        if not vmlinuz or not kvers:
            raise VcanExit(EX_INTERNAL, f"{deb} contains no boot/vmlinuz-* or lib/modules/*")
        new = self.path(f".kernel.new.{os.getpid()}")
        shutil.rmtree(new, ignore_errors=True)
        self.cleanup.append(new)
        os.makedirs(os.path.join(new, "modules"))
        order = resolve_modules(os.path.join(kroot, "lib", "modules", kvers[0]), os.path.join(new, "modules"))
        _write(os.path.join(new, "modules.order"), "".join(m + "\n" for m in order))
        shutil.copyfile(vmlinuz[0], os.path.join(new, "vmlinuz"))
        _write(os.path.join(new, "pkg"), f"{pkg} {ver}\n")
        _write(os.path.join(new, "kver"), kvers[0] + "\n")
        _write(os.path.join(new, "ok"), "")
        shutil.rmtree(self.kdir, ignore_errors=True)
        os.rename(new, self.kdir)
        shutil.rmtree(tmp, ignore_errors=True)
        vmsg(f"kernel cache: {kvers[0]}, modules: {' '.join(order)}")

    def build_initramfs(self) -> None:
        tmp = tempfile.mkdtemp(prefix=".initramfs.", dir=self.dir)
        self.cleanup.append(tmp)
        for d in ("bin", "lib/modules", "dev", "proc", "sys", "mnt", "tmp"):
            os.makedirs(os.path.join(tmp, d), exist_ok=True)
        shutil.copyfile(self.busybox, os.path.join(tmp, "bin", "busybox"))
        for m in self.modules_order():
            shutil.copyfile(os.path.join(self.kdir, "modules", m + ".ko"),
                            os.path.join(tmp, "lib", "modules", m + ".ko"))
        shutil.copyfile(os.path.join(self.kdir, "modules.order"), os.path.join(tmp, "modules.order"))
        shutil.copyfile(self.guest_init, os.path.join(tmp, "init"))
        os.chmod(os.path.join(tmp, "init"), 0o755)
        os.chmod(os.path.join(tmp, "bin", "busybox"), 0o755)
        names = []
        for root, dirs, files in os.walk(tmp):
            for n in dirs + files:
                names.append("./" + os.path.relpath(os.path.join(root, n), tmp))
        listing = "".join(n + "\n" for n in sorted(names, key=lambda s: s.encode()))
        out = self.path("initramfs.gz.tmp")
        cp = subprocess.run(["cpio", "-o", "-H", "newc", "-R", "0:0", "--quiet"], cwd=tmp,
                            input=listing.encode(), capture_output=True, check=False)
        if cp.returncode != 0 or not cp.stdout:
            _rm(out)
            raise VcanExit(EX_INTERNAL, "packing the initramfs failed (cpio/gzip)")
        with open(out, "wb") as o:
            o.write(gzip.compress(cp.stdout, compresslevel=1, mtime=0))
        os.replace(out, self.path("initramfs.gz"))
        _rm(self.path("vmlinux"))
        _rm(self.path("pvh-broken"))
        if os.environ.get("VCAN_KERNEL_BOOT", "pvh") != "bzimage":
            if not extract_vmlinux(os.path.join(self.kdir, "vmlinuz"), self.path("vmlinux")):
                vmsg("cannot extract vmlinux for PVH boot; booting the bzImage")
        _write(self.path("stamp"), self.stamp())
        shutil.rmtree(tmp, ignore_errors=True)

    def ensure(self, apt: Apt) -> None:
        """Build whatever is missing or outdated, one builder at a time (flock)."""
        if self.ok():
            return
        try:
            os.makedirs(self.dir, exist_ok=True)
        except OSError as e:
            raise VcanExit(EX_INTERNAL, f"cannot create {self.dir}: {e.strerror}") from e
        with open(self.path(".lock"), "w") as lock:
            t0 = time.monotonic()
            while True:
                try:
                    fcntl.flock(lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
                    break
                except BlockingIOError:
                    if time.monotonic() - t0 > 900:
                        raise VcanExit(EX_INTERNAL, "timed out waiting for another tools/vcan to finish "
                                       f"building {self.dir}") from None
                    time.sleep(0.5)
            try:
                if not self.ok():
                    t1 = time.monotonic()
                    # Leftovers of a build that was killed (we hold the lock now).
                    for f in _listdir(self.dir):
                        if f.startswith((".fetch.", ".initramfs.", ".kernel.new.")):
                            shutil.rmtree(self.path(f), ignore_errors=True)
                    for f in ("initramfs.gz.tmp", "vmlinux.tmp", "stamp"):
                        _rm(self.path(f))
                    if not self.kernel_ok():
                        self.build_kernel(apt)
                    self.build_initramfs()
                    msg(f"guest cache ready in {self.dir} ({int(time.monotonic() - t1)} s)")
            finally:
                for d in self.cleanup:
                    shutil.rmtree(d, ignore_errors=True)
                self.cleanup = []
        if not self.ok():
            raise VcanExit(EX_INTERNAL, f"guest cache in {self.dir} is still incomplete after building it")


def _listdir(d: str) -> list[str]:
    try:
        return os.listdir(d)
    except OSError:
        return []


def _write(path: str, text: str) -> None:
    with open(path, "w", encoding="utf-8") as f:
        f.write(text)


def _rm(path: str) -> None:
    try:
        os.unlink(path)
    except FileNotFoundError:
        pass
