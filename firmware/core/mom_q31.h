/* mom_q31.h - wheel momentum management, fixed-point build (integer only):
 * the same loop and evaluation order as mom_f32.h (read it).
 *
 * Formats: the wheel speed and the error Q12.19 rad/s, r' Q7.24 rad/s, the
 * lean and the integral part Q3.28 rad; constants k_ff Q16.15, kp Q0.31 rad
 * per rad/s, kidt = ki dt Q(-9).40 rad per rad/s (ki dt < 2^-9), the filter
 * coefficient Q1.30, lean_max Q3.28, e_on Q12.19. */
#ifndef MOM_Q31_H
#define MOM_Q31_H

#include <stdint.h>

#include "qmath_q31.h"

#define MOM_Q31_W_FRAC 19

typedef struct {
    int32_t k_ff;     /* Q15, >= 0 */
    int32_t kp;       /* Q31, >= 0 */
    int32_t kidt;     /* Q40, >= 0 */
    int32_t a;        /* Q30, (0, 2^30] */
    int32_t lean_max; /* Q28, >= 0; 0 = off */
    int32_t e_on;     /* Q19, >= 0 */
} mom_q31_cfg_t;

typedef struct {
    mom_q31_cfg_t cfg;
    q_gain_t g_kff;   /* r' Q24 -> Q19 */
    q_gain_t g_kp;    /* ef Q19 -> Q28 */
    q_gain_t g_kidt;  /* e Q19 -> Q28 */
    q_gain_t g_a;     /* Q19 -> Q19 */
    int32_t e;        /* last error, Q19 */
    int32_t ef;       /* filtered error, Q19 */
    int32_t iq;       /* integral part, Q28 */
    int32_t lean;     /* Q28 */
    uint8_t on;       /* engaged (latched until reset) */
    uint8_t sat;      /* the lean is at its limit */
} mom_q31_t;

/* @retval IWIP_OK  @retval IWIP_EINVAL a constant out of its range. */
int mom_q31_init(mom_q31_t *m, const mom_q31_cfg_t *cfg);
void mom_q31_reset(mom_q31_t *m);

/* One period: w (Q19; fresh == 0: no sample, the last error is repeated)
 * and r' (Q24) at the same time. Returns the lean (Q28). */
int32_t mom_q31_step(mom_q31_t *m, int32_t w, int fresh, int32_t ref_dot);

#endif /* MOM_Q31_H */
