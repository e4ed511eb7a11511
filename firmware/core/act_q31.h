/* act_q31.h - the firmware's actuator model, fixed-point build (integer
 * only): the same bounds and commands as act_f32.h (read it), computed in
 * the control's own units so that the step has no division:
 *   the bounds on u = -C2 / I [rad/s^2, Q8.23] at wheel speed w (Q12.19):
 *     u_hi = min(a_lim, a0 + a1 w),  u_lo = -min(a_lim, a0 - a1 w)
 *   with a_lim = Kt i_max / I, a0 = Kt vbus / (R I), a1 = Kt^2 / (R I), each
 *   also capped by a_cap = c2_max / I when c2_max > 0 (torque mode: +-a_cap,
 *   or no bound); beyond the no-load speed both are the supply's (act_f32.h);
 *   formed in Q10.21, where a0 +- a1 w has room to +-1024;
 *   the command for C2 (Q4.27): torque C2; current C2 / Kt (Q12.19 A); duty
 *   (R / (Kt vbus)) C2 + (Kt / vbus) w (Q1.30, clamped to +-1);
 *   the friction f(w) = tc |w| / (|w| + w_c) sign w + b w (Q4.27 N m, q_sgk
 *   and a gain) is added to C2 in the command, and f / I to both bounds on u.
 * Formats of the constants: a_cap, a_lim, a0 Q8.23 (a0 saturated: it only
 * matters where it is below a_lim), a1 Q8.23 per rad/s, inv_kt Q8.23 A/(N m),
 * d_c2 Q8.23 per N m, d_w Q0.31 per rad/s, tc Q4.27 N m, b Q(-9).40 N m per
 * rad/s, w_c Q12.19 rad/s, inv_i Q16.15 1/(kg m^2) (ctrl_q31_cfg_from_f32 converts a
 * float configuration and refuses one that does not fit). */
#ifndef ACT_Q31_H
#define ACT_Q31_H

#include <stdint.h>

#include "act_mode.h"
#include "qmath_q31.h"

#define ACT_Q31_W_FRAC 19   /* wheel speed: Q12.19 rad/s (+-4096 rad/s) */
#define ACT_Q31_I_FRAC 19   /* current command: Q12.19 A */
#define ACT_Q31_D_FRAC 30   /* duty command: Q1.30 */

typedef struct {
    uint8_t mode;     /* enum act_mode */
    int32_t a_cap;    /* Q23, 0 = none */
    int32_t a_lim;    /* Q23 */
    int32_t a0;       /* Q23 */
    int32_t a1;       /* Q23 */
    int32_t inv_kt;   /* Q23 */
    int32_t d_c2;     /* Q23 */
    int32_t d_w;      /* Q31 */
    int32_t tc;       /* Q27, >= 0 */
    int32_t b;        /* Q40, >= 0 */
    int32_t w_c;      /* Q19, > 0 if tc > 0 */
    int32_t inv_i;    /* Q15, > 0 in the motor modes */
} act_q31_cfg_t;

typedef struct {
    act_q31_cfg_t cfg;
    q_gain_t g_a1;    /* w Q19 -> Q21 (the bounds are formed in Q10.21) */
    q_gain_t g_i;     /* C2 Q27 -> A Q19 */
    q_gain_t g_dc2;   /* C2 Q27 -> duty Q30 */
    q_gain_t g_dw;    /* w Q19 -> duty Q30 */
    q_sgk_t k_tc;     /* tc |w| / (|w| + w_c): Q19 -> Q27 */
    q_gain_t g_b;     /* b w: Q19 -> Q27 */
    q_gain_t g_inv_i; /* f / I: Q27 -> Q23 */
} act_q31_t;

/* @retval IWIP_OK  @retval IWIP_EINVAL unknown mode or a negative constant. */
int act_q31_init(act_q31_t *a, const act_q31_cfg_t *cfg);

/* The bounds on u (Q23) at wheel speed w (Q19); *lo <= *hi. */
void act_q31_u_bounds(const act_q31_t *a, int32_t w, int32_t *lo, int32_t *hi);

/* The friction model at w (Q19): Q27 N m (0 in torque mode). */
int32_t act_q31_friction(const act_q31_t *a, int32_t w);

/* The command for C2 (Q27) at w (Q19): Q27 N m, Q19 A or Q30 duty. */
int32_t act_q31_command(const act_q31_t *a, int32_t c2, int32_t w);

#endif /* ACT_Q31_H */
