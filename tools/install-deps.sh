#!/usr/bin/env bash
# install-deps.sh - install what this project needs and is missing; fast no-op
# when everything is there. Debian packages via apt-get (needs root), Python
# packages via pip from tools/requirements.txt, then the tools themselves as an
# editable package (pip install -e tools: the iwip-* console scripts on PATH,
# running this tree's code; no download, the build needs only setuptools and wheel).
set -euo pipefail
cd "$(dirname "$0")/.."
PYTHON=${PYTHON:-python3}

# Debian package -> a file or command that proves it is installed
declare -A probe=(
  [build-essential]=/usr/bin/make
  [gcc]=/usr/bin/gcc
  [pkg-config]=/usr/bin/pkg-config
  [check]=/usr/include/check.h
  [libinih-dev]=/usr/include/ini.h
  [valgrind]=/usr/bin/valgrind
  [can-utils]=/usr/bin/candump
  [qemu-system-x86]=/usr/bin/qemu-system-x86_64
  [busybox-static]=/bin/busybox
  [cpio]=/usr/bin/cpio
  [gcc-arm-none-eabi]=/usr/bin/arm-none-eabi-gcc
  [libnewlib-arm-none-eabi]=/usr/lib/arm-none-eabi/newlib/thumb/v6-m/nofp/libc_nano.a
  [qemu-system-arm]=/usr/bin/qemu-system-arm
  [clang]=/usr/bin/clang
  [libclang-rt-14-dev]=/usr/lib/llvm-14/lib/clang/14.0.6/lib/linux/libclang_rt.fuzzer-x86_64.a
  [cppcheck]=/usr/lib/x86_64-linux-gnu/cppcheck/addons/misra.py
  [clang-tidy]=/usr/bin/clang-tidy
)
missing=()
for pkg in "${!probe[@]}"; do
  [ -e "${probe[$pkg]}" ] || missing+=("$pkg")
done
if [ ${#missing[@]} -gt 0 ]; then
  if [ "$(id -u)" -ne 0 ]; then
    echo "install-deps: missing Debian packages: ${missing[*]}" >&2
    echo "install-deps: run as root, or: sudo apt-get install -y ${missing[*]}" >&2
    exit 1
  fi
  echo "install-deps: apt-get install ${missing[*]}"
  export DEBIAN_FRONTEND=noninteractive
  apt-get update -qq
  apt-get install -y -qq "${missing[@]}" >/dev/null
fi

if ! "$PYTHON" - <<'PY' 2>/dev/null
import numpy, matplotlib, pytest, can, cantools, dask, distributed, pyarrow, control
import crccheck, setuptools, wheel, fmpy
from importlib.metadata import version
assert cantools.__version__ == "45.1.0", "pinned: the committed codec is compared"
assert tuple(int(x) for x in can.__version__.split(".")[:2]) >= (4, 5)
assert version("ruff") == "0.17.8" and version("mypy") == "2.5.0", "pinned: make lint"
PY
then
  echo "install-deps: pip install -r tools/requirements.txt"
  "$PYTHON" -m pip install -q --disable-pip-version-check -r tools/requirements.txt
fi

# the tools package: installed editable from this very tree, with this tree's scripts
if ! "$PYTHON" - "$PWD/tools" <<'PY' 2>/dev/null
import json, sys, tomllib
from importlib.metadata import distribution
d = distribution("iwip-tools")
url = json.loads(d.read_text("direct_url.json") or "{}")
assert url.get("dir_info", {}).get("editable") and url.get("url") == "file://" + sys.argv[1]
with open(sys.argv[1] + "/pyproject.toml", "rb") as f:
    want = set(tomllib.load(f)["project"]["scripts"])
assert {e.name for e in d.entry_points if e.group == "console_scripts"} == want
PY
then
  echo "install-deps: pip install -e tools (console scripts iwip-*)"
  "$PYTHON" -m pip install -q --disable-pip-version-check --no-deps --no-build-isolation \
    --no-index -e tools
  if command -v pyenv >/dev/null 2>&1; then pyenv rehash || true; fi  # shims for the scripts
fi
