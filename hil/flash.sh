#!/usr/bin/env bash
# flash.sh - build the STM32F4 image and write it to the board over ST-LINK.
# See hil/README.md.
set -euo pipefail
cd "$(dirname "$0")/.."

usage() {
  cat <<'USAGE'
usage: hil/flash.sh [options]

Builds the firmware (make -f firmware/port/stm32f4/stm32f4.mk hil-fw) and
flashes it to the NUCLEO-F446RE's on-board ST-LINK:
  st-flash --reset write build/cross/stm32f4/IMAGE.bin 0x08000000   (stlink-tools)
or
  openocd -f interface/stlink.cfg -f target/stm32f4x.cfg \
          -c "program build/cross/stm32f4/IMAGE.elf verify reset exit"

options:
  -t, --tool TOOL        st-flash (default if installed) or openocd
  -l, --lockstep         flash iwip-fw-lockstep (one step per SYNC; run iwip-sim in
                         lockstep) instead of iwip-fw (5 ms SysTick; iwip-sim --mode realtime)
  -c, --calib NAME|PATH  calibration compiled in (default cubli: firmware/config/
                         cubli.ini, as the paper_* scenarios); docs/calibration.md
  -p, --pins PINS        PA11_PA12 (default) or PB8_PB9
  -B, --no-build         flash what is built
  -n, --dry-run          print the commands, flash nothing
  -h, --help

exit status: 0 flashed, 1 build or flash failed, or no flashing tool
(apt-get install stlink-tools, or openocd), 2 bad arguments.
USAGE
}

tool="" image=iwip-fw calib=cubli pins=PA11_PA12 build=1 dry=0
while [ $# -gt 0 ]; do
  case "$1" in
    -t|--tool) tool=${2:?--tool needs a value}; shift 2 ;;
    -l|--lockstep) image=iwip-fw-lockstep; shift ;;
    -c|--calib) calib=${2:?--calib needs a value}; shift 2 ;;
    -p|--pins) pins=${2:?--pins needs a value}; shift 2 ;;
    -B|--no-build) build=0; shift ;;
    -n|--dry-run) dry=1; shift ;;
    -h|--help) usage; exit 0 ;;
    *) echo "flash: unknown argument '$1' (try --help)" >&2; exit 2 ;;
  esac
done
case "$pins" in
  PA11_PA12|PB8_PB9) ;;
  *) echo "flash: --pins must be PA11_PA12 or PB8_PB9" >&2; exit 2 ;;
esac
if [ -z "$tool" ]; then
  if command -v st-flash >/dev/null; then tool=st-flash
  elif command -v openocd >/dev/null; then tool=openocd
  elif [ "$dry" -eq 1 ]; then tool=st-flash
  else
    echo "flash: neither st-flash nor openocd found:" >&2
    echo "  sudo apt-get install stlink-tools   (or: sudo apt-get install openocd)" >&2
    exit 1
  fi
fi
case "$tool" in
  st-flash|openocd) [ "$dry" -eq 1 ] || command -v "$tool" >/dev/null || {
    echo "flash: '$tool' not found: sudo apt-get install $([ "$tool" = st-flash ] && echo stlink-tools || echo openocd)" >&2
    exit 1; } ;;
  *) echo "flash: --tool must be st-flash or openocd" >&2; exit 2 ;;
esac

BUILD=${BUILD:-build}
out="$BUILD/cross/stm32f4"
if [ "$build" -eq 1 ]; then
  command -v arm-none-eabi-gcc >/dev/null || {
    echo "flash: arm-none-eabi-gcc not found: sudo apt-get install gcc-arm-none-eabi libnewlib-arm-none-eabi" >&2
    exit 1; }
  make -f firmware/port/stm32f4/stm32f4.mk hil-fw BUILD="$BUILD" \
    STM32_CALIB="$calib" STM32_CAN_PINS="BXCAN_PINS_$pins" || {
    echo "flash: build failed" >&2; exit 1; }
fi
[ -f "$out/$image.bin" ] || { echo "flash: $out/$image.bin is not built (drop --no-build)" >&2; exit 1; }

if [ "$tool" = st-flash ]; then
  cmd=(st-flash --reset write "$out/$image.bin" 0x08000000)
else
  cmd=(openocd -f interface/stlink.cfg -f target/stm32f4x.cfg
       -c "program $out/$image.elf verify reset exit")
fi
echo "+ ${cmd[*]}"
if [ "$dry" -eq 0 ]; then
  "${cmd[@]}" || { echo "flash: $tool failed (board connected? 'st-info --probe' lists ST-LINKs)" >&2; exit 1; }
  echo "flash: $image ($scenario, CAN on $pins) written; LD2 blinks 1 Hz until encoder samples arrive"
fi
