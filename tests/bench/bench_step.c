/* bench_step.c - drive the float control step N times for callgrind.
 * usage: bench_step N   (the per-step cost is the difference of two N's,
 * so start-up and libc cost cancel out). The case - paper_sine tuning and a
 * noisy 5 deg sine of one reference period - is the PIL case, shared with the
 * Cortex-M image (firmware/port/cortex-m/pil_case.h). */
#include <stdlib.h>

#include "../../firmware/core/ctrl_f32.h"
#include "../../firmware/port/cortex-m/pil_case.h"

int main(int argc, char **argv)
{
    const long n = argc > 1 ? atol(argv[1]) : 1000;
    static ctrl_f32_t k;
    static float in[PIL_IN_LEN]; /* made before the loop: a cost that cancels */
    if (pil_case_init(&k) != 0) {
        return 2;
    }
    pil_case_input(in);
    volatile float sink = 0.0f;
    for (long i = 0; i < n; i++) {
        sink = ctrl_f32_step(&k, in[i % PIL_IN_LEN]);
    }
    (void)sink;
    return 0;
}
