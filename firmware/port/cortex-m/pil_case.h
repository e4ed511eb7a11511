/* pil_case.h - the PIL test case, shared verbatim by the target image
 * (pil_main.c) and the host reference (tests/pil/host_ref.c) so both run the
 * same configuration and input.
 *
 * tests/bench/bench_step.c (the host callgrind benchmark) uses it too:
 * paper_sine tuning, a noisy 5 deg sine of one reference period (600 samples
 * at 5 ms) generated in float with an LCG, indexed i % 600. */
#ifndef PIL_CASE_H
#define PIL_CASE_H

#include <math.h>

#include "ctrl_f32.h"
#include "fmath_f32.h" /* fm_sinf: the same input bits on host and target */

#define PIL_IN_LEN 600

static inline int pil_case_init(ctrl_f32_t *k)
{
    ctrl_f32_cfg_t c;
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
    if (ctrl_f32_init(k, &c) != 0) {
        return -1;
    }
    ctrl_f32_reset(k, 0.0349f);
    return 0;
}

static inline void pil_case_input(float in[PIL_IN_LEN])
{
    unsigned s = 1u;
    for (int i = 0; i < PIL_IN_LEN; i++) {
        s = s * 1103515245u + 12345u;
        const float noise = 3.3e-3f * ((float)((s >> 8) & 0xFFFF) / 32768.0f - 1.0f);
        in[i] = 0.0873f * fm_sinf(2.0944f * 0.005f * (float)i) + noise;
    }
}

#endif /* PIL_CASE_H */
