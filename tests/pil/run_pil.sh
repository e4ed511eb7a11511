#!/usr/bin/env bash
# run_pil.sh - processor-in-the-loop: replay what the control law was fed in
# MIL runs of the paper scenarios on emulated Cortex-M cores and compare the
# target's step records with the host build of the same arithmetic, bit for bit.
#
#   tests/pil/run_pil.sh [--scenarios "a b ..."] [--quiet]
#
# For each scenario and each image:
#   1. build/mil SCENARIO [--set calib.arithmetic=fixed] --pil-vec V
#   2. the target image under qemu-system-arm -icount shift=0 (semihosting
#      reads V, writes the records T) and the host reference (writes H)
#   3. cmp T H, and the instruction counts the image reports
# Images: m4f/pil_f32.elf (mps2-an386), m0/pil_q31.elf (microbit),
# m3/pil_q31.elf (mps2-an385), and the
# naive m4f/pil_f32_powf.elf, which is compared too but whose difference from
# the host (newlib's powf/sinf against glibc's) is reported, not failed.
# Prints one line per run and a summary table; exit 0 only if every required
# comparison is bit-exact. Needs make cross + the host references (make pil).
set -u
cd "$(dirname "$0")/../.."
BUILD=${BUILD:-build}
SCENARIOS="paper_nominal paper_noise paper_constant paper_sine"
QUIET=0
while [ $# -gt 0 ]; do
    case $1 in
        --scenarios) SCENARIOS=$2; shift 2 ;;
        --quiet) QUIET=1; shift ;;
        -h|--help) sed -n '2,17p' "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
        *) echo "run_pil: unknown argument '$1' (try --help)" >&2; exit 2 ;;
    esac
done
X=$BUILD/cross
OUT=$X/pil
mkdir -p "$OUT"
for f in "$X/m4f/pil_f32.elf" "$X/m4f/pil_f32_powf.elf" "$X/m0/pil_q31.elf" "$X/m3/pil_q31.elf" \
         "$X/host/pil_f32" "$X/host/pil_f32_powf" "$X/host/pil_q31" "$BUILD/mil"; do
    [ -e "$f" ] || { echo "run_pil: $f missing: run 'make pil'" >&2; exit 2; }
done

# image board host-reference arithmetic required
IMAGES="pil_f32:m4f:mps2-an386:float:1 pil_f32_powf:m4f:mps2-an386:float:0 pil_q31:m0:microbit:fixed:1
        pil_q31:m3:mps2-an385:fixed:1"
rc=0
table=()
for scn in $SCENARIOS; do
    for img in $IMAGES; do
        IFS=: read -r name core board arith required <<<"$img"
        vec="$OUT/$scn.$arith.vec"
        if [ ! -s "$vec" ] || [ "$BUILD/mil" -nt "$vec" ]; then
            "$BUILD/mil" "$scn" -q --set "calib.arithmetic=$arith" --pil-vec "$vec" ||
                { echo "run_pil: $scn: MIL run failed"; rc=1; continue; }
        fi
        t="$OUT/$scn.$name.$core.target" h="$OUT/$scn.$name.host"
        rm -f "$t" "$h"
        log=$(cd "$OUT" && timeout 120 qemu-system-arm -M "$board" -nographic -monitor none \
              -icount shift=0 -kernel "$OLDPWD/$X/$core/$name.elf" \
              -semihosting-config "enable=on,target=native,arg=pil,arg=$scn.$arith.vec,arg=$scn.$name.$core.target" 2>&1)
        qrc=$?
        "$X/host/$name" "$vec" "$h" 2>/dev/null || { echo "run_pil: host reference $name failed on $vec"; rc=1; continue; }
        steps=$(sed -n 's/^# steps //p' <<<"$log")
        ips=$(sed -n 's/^# instr_per_step_x1000 //p' <<<"$log")
        imax=$(sed -n 's/^# max_instr_step //p' <<<"$log")
        if [ $qrc -ne 0 ] || [ -z "$steps" ]; then
            echo "run_pil: $scn $name: QEMU exit $qrc (124 = timeout)"; sed 's/^/  /' <<<"$log"; rc=1; continue
        fi
        if cmp -s "$t" "$h"; then
            verdict="bit-exact"
        else
            verdict="DIFFERS ($(python3 tests/pil/pil_diff.py "$t" "$h"))"
            [ "$required" = 1 ] && rc=1
        fi
        line=$(printf '%-15s %-13s %-7s %-11s %6s %9.1f %8s  %s' "$scn" "$name" "$core" "$board" \
               "$steps" "$(awk -v x="$ips" 'BEGIN{print x/1000}')" "$imax" "$verdict")
        table+=("$line")
        [ $QUIET = 1 ] || echo "$line"
    done
done
echo
echo "PIL summary (QEMU instruction counts under -icount shift=0, not silicon cycles):"
printf '%-15s %-13s %-7s %-11s %6s %9s %8s  %s\n' scenario image core board steps instr/step max result
printf '%s\n' "${table[@]}"
exit $rc
