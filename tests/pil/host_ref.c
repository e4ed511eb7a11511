/* host_ref.c - host reference for the Cortex-M4F PIL image: the same case
 * (firmware/port/cortex-m/pil_case.h), the same step sequence, the same
 * output (C2 as 8 hex digits of its IEEE bits, one line per step).
 * usage: host_ref [N]   (default 6000, as PIL_N in pil_main.c)
 * Build with -ffp-contract=off so no FMA is fused on either side. */
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "ctrl_f32.h"
#include "pil_case.h"

int main(int argc, char **argv)
{
    const long n = argc > 1 ? atol(argv[1]) : 6000;
    static ctrl_f32_t k;
    static float in[PIL_IN_LEN];
    pil_case_input(in);
    if (pil_case_init(&k) != 0) {
        return 2;
    }
    for (long i = 0; i < n; i++) {
        const float c2 = ctrl_f32_step(&k, in[i % PIL_IN_LEN]);
        uint32_t bits;
        memcpy(&bits, &c2, sizeof bits);
        printf("%08x\n", (unsigned)bits);
    }
    return 0;
}
