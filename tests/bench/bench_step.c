/* bench_step.c - drive the float control step N times for callgrind.
 * usage: bench_step N   (the per-step cost is the difference of two N's,
 * so start-up and libc cost cancel out). Input: a noisy 5 deg sine, the
 * paper_sine tuning. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>

#include "../../firmware/core/ctrl_f32.h"

int main(int argc, char **argv)
{
    const long n = argc > 1 ? atol(argv[1]) : 1000;
    ctrl_f32_cfg_t c;
    static ctrl_f32_t k;
    ctrl_f32_cfg_default(&c, 0.005f);
    c.inertia = 4.572e-3f;
    c.model_a = 77.6f;
    c.diff.mode = RED_MODE_OBSERVER;
    c.diff.L = 15.0f;
    c.diff.taylor = true;
    c.diff.substeps = 4;
    c.qc.alpha = 900.0f;
    c.qc.t0 = 0.05f;
    c.ref.amplitude = 0.0873f;
    c.ref.freq = 1.0f / 3.0f;
    if (ctrl_f32_init(&k, &c) != 0) {
        return 2;
    }
    ctrl_f32_reset(&k, 0.0349f);
    /* one reference period of input, made before the loop: a constant cost
     * that cancels in the difference of two N */
    static float in[600];
    unsigned s = 1u;
    for (int i = 0; i < 600; i++) {
        s = s * 1103515245u + 12345u;
        const float noise = 3.3e-3f * ((float)((s >> 8) & 0xFFFF) / 32768.0f - 1.0f);
        in[i] = 0.0873f * sinf(2.0944f * 0.005f * (float)i) + noise;
    }
    volatile float sink = 0.0f;
    for (long i = 0; i < n; i++) {
        sink = ctrl_f32_step(&k, in[i % 600]);
    }
    (void)sink;
    return 0;
}
