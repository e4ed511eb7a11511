/* refgen_f32.h - reference trajectory: offset + sine + step (float build).
 *
 *   r(t) = offset + amplitude sin(2 pi freq t + phase) + (t >= step_time ? step : 0)
 *
 * with exact first and second derivatives (the step contributes none: the
 * controller sees it as a jump in sigma).  Evaluated at sample k from the phase
 * in turns phase0 + k dphase (uint32, modulo one turn exactly, as the fixed
 * core's refgen_q31), so there is no accumulated drift and no loss of the
 * phase at any k: w t in float froze the reference once |w t| > 8192 rad
 * (fm_sincosf's range; a 0.5 s period at 652 s).  dphase = freq dt 2^32
 * rounded: the frequency is quantised to 2^-32 turns per sample. */
#ifndef REFGEN_F32_H
#define REFGEN_F32_H

#include <stdint.h>

typedef struct {
    float offset;     /* [rad] */
    float amplitude;  /* [rad], >= 0 */
    float freq;       /* [Hz], >= 0 */
    float phase;      /* [rad] */
    float step_time;  /* [s], >= 0 */
    float step;       /* [rad]; 0 disables */
} refgen_f32_cfg_t;

typedef struct {
    refgen_f32_cfg_t cfg;
    float w;          /* 2 pi freq */
    float aw;         /* amplitude*w */
    float maww;       /* -amplitude*w*w */
    uint32_t dphase;  /* turns per sample, 2^-32 */
    uint32_t phase0;  /* phase / 2 pi modulo 1, 2^-32 */
    uint32_t step_k;  /* the first k with k dt >= step_time (as float) */
} refgen_f32_t;

/* @retval IWIP_OK
 * @retval IWIP_EINVAL a non-finite value, amplitude < 0, freq < 0, step_time < 0,
 *         dt <= 0 or freq dt >= 1/2 (the sampling cannot represent the sine). */
int refgen_f32_init(refgen_f32_t *r, const refgen_f32_cfg_t *cfg, float dt);

/* r, r', r'' at sample k (t = k dt) into out[0..2]. */
void refgen_f32_eval(const refgen_f32_t *r, uint32_t k, float out[3]);

#endif /* REFGEN_F32_H */
