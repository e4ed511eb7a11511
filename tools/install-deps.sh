#!/usr/bin/env bash
# install-deps.sh - install what this project needs and is missing; fast no-op
# when everything is there. Debian packages via apt-get (needs root), Python
# packages via pip from tools/requirements.txt.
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
assert cantools.__version__ == "45.1.0", "pinned: the committed codec is compared"
PY
then
  echo "install-deps: pip install -r tools/requirements.txt"
  "$PYTHON" -m pip install -q --disable-pip-version-check -r tools/requirements.txt
fi
