#!/usr/bin/env bash
# run_pil.sh - processor-in-the-loop check of the float control step on an
# emulated Cortex-M4F (QEMU mps2-an386) against the host build.
#   1. build (make -f firmware/port/cortex-m/cross.mk pil-bins)
#   2. pil.elf under QEMU -icount shift=0: C2 lines + instructions/step
#   3. pil_systick.elf: the same steps run from the 5 ms SysTick ISR
#   4. pil_samemath.elf vs host_ref_samemath: both linked with the same
#      portable sinf/cosf/cbrtf (tests/pil/pil_libm.c)
# Each target output is compared with the host reference (tests/pil/compare.py).
# Exit 0 only if the main comparison (newlib target vs glibc host) is bit-exact;
# the other results are printed either way. Run from anywhere.
set -u
cd "$(dirname "$0")/../.."
BUILD=${BUILD:-build}
D=$BUILD/cross/m4f
make --no-print-directory -f firmware/port/cortex-m/cross.mk BUILD="$BUILD" pil-bins >"$D.make.log" 2>&1 ||
    { cat "$D.make.log"; echo "run_pil: build failed"; exit 2; }
grep -A3 '^ *text' "$D.make.log"

QEMU=(timeout 60 qemu-system-arm -M mps2-an386 -nographic -monitor none
      -semihosting-config enable=on,target=native)
# QEMU prints semihosting SYS_WRITE0 output on its stderr
run() { # elf out [extra qemu args]
    local elf=$1 out=$2; shift 2
    "${QEMU[@]}" "$@" -kernel "$elf" >"$out.qemu" 2>&1
    local rc=$?
    grep -E '^[0-9a-f]{8}$' "$out.qemu" >"$out"
    grep '^#' "$out.qemu" | sed 's/^/  /'
    if [ $rc -ne 0 ]; then echo "run_pil: $elf: QEMU exit $rc (124 = timeout)"; fi
    return $rc
}

N=6000
"$D/host_ref" $N >"$D/host.hex"
"$D/host_ref_samemath" $N >"$D/host_samemath.hex"

echo "== pil.elf (newlib libm) vs host (glibc libm), $N steps; -icount shift=0"
run "$D/pil.elf" "$D/target.hex" -icount shift=0 || exit 2
python3 tests/pil/compare.py "$D/target.hex" "$D/host.hex"
main_rc=$?

echo "== pil_systick.elf (step called from SysTick_Handler every 5 ms) vs host"
run "$D/pil_systick.elf" "$D/target_systick.hex" -icount shift=0,sleep=off || exit 2
python3 tests/pil/compare.py "$D/target_systick.hex" "$D/host.hex"
echo "   ISR-driven vs direct loop on target:"
cmp -s "$D/target_systick.hex" "$D/target.hex" && echo "   identical" || echo "   DIFFERENT"

echo "== pil_samemath.elf vs host_ref_samemath (same portable sinf/cosf/cbrtf)"
run "$D/pil_samemath.elf" "$D/target_samemath.hex" -icount shift=0 || exit 2
python3 tests/pil/compare.py "$D/target_samemath.hex" "$D/host_samemath.hex"
sm_rc=$?

echo "== summary: newlib-vs-glibc $([ $main_rc -eq 0 ] && echo bit-exact || echo DIFFERS)," \
     "same-math $([ $sm_rc -eq 0 ] && echo bit-exact || echo DIFFERS)"
exit $main_rc
