/* ctrl_q31.h - the IWIP control law, fixed-point build (integer only, for a
 * Cortex-M0 without FPU): differentiator + QC 3-sliding controller +
 * reference + perturbation estimate, one call per sampling period.  Same
 * timing convention and evaluation order as ctrl_f32.h (read it).
 *
 * Formats: angle Q3.28 rad, rate Q7.24 rad/s, acceleration Q8.23 rad/s^2,
 * Psi Q1.30, torque Q4.27 N m, inertia Q0.31 kg m^2, dt Q0.31 s, wheel
 * speed Q12.19 rad/s; the command Q4.27 N m, Q12.19 A or Q1.30 duty
 * (act_q31.h); the momentum loop's formats in mom_q31.h.
 * A float config is converted with ctrl_q31_cfg_from_f32 (ctrl_q31_cfg.h, host
 * or init time only); nothing in this module uses float and this header
 * includes no float header. */
#ifndef CTRL_Q31_H
#define CTRL_Q31_H

#include <stdint.h>

#include "act_q31.h"
#include "mom_q31.h"
#include "qc3_q31.h"
#include "red_q31.h"
#include "refgen_q31.h"

#define CTRL_Q31_Y_FRAC 28    /* measurement y, angles: Q3.28 rad */
#define CTRL_Q31_RATE_FRAC 24 /* rates: Q7.24 rad/s */
#define CTRL_Q31_ACC_FRAC 23  /* z2, u, zeta, sigma'': Q8.23 rad/s^2 */
#define CTRL_Q31_PSI_FRAC 30  /* Psi: Q1.30 */
#define CTRL_Q31_C2_FRAC 27   /* torque C2: Q4.27 N m (+-16 N m, LSB 7.5e-9) */
#define CTRL_Q31_INERTIA_FRAC 31 /* inertia: Q0.31 kg m^2 (< 1) */
#define CTRL_Q31_W_FRAC ACT_Q31_W_FRAC /* wheel speed: Q12.19 rad/s */

typedef struct {
    int32_t dt;             /* [s] Q0.31 (informative; the derived constants carry it) */
    int32_t inertia;        /* model I [kg m^2] Q0.31, > 0: C2 = -I u */
    act_q31_cfg_t act;
    red_q31_cfg_t diff;     /* diff.model_a: model mlg/I [1/s^2] Q8.23 (the one copy) */
    qc3_q31_cfg_t qc;
    refgen_q31_cfg_t ref;
    mom_q31_cfg_t mom;
} ctrl_q31_cfg_t;

typedef struct {
    uint32_t k;             /* index of the sample this step consumed, t = k dt */
    int32_t y;              /* measurement used (z0 when fresh == 0), Q28 */
    int32_t z[3];           /* estimate of theta1, theta1', theta1'' at t: Q28, Q24, Q23 */
    int32_t ref[3];         /* reference at t: Q28, Q24, Q23 */
    int32_t sigma[3];       /* sigma, sigma', sigma'' used by the controller: Q28, Q24, Q23 */
    int32_t psi;            /* Q30 */
    int32_t u;              /* [rad/s^2] Q23 */
    int32_t zeta_hat;       /* estimate of zeta = C1/I [rad/s^2] Q23 */
    int32_t c2;             /* torque command [N m] Q27 */
    int32_t cmd;            /* the command in the drive's unit (act_q31_command) */
    int32_t w;              /* wheel speed used, Q19 */
    int32_t wheel_err;      /* the momentum loop's error, Q19 */
    int32_t lean;           /* the momentum loop's lean, Q28 */
    uint8_t sat;            /* as ctrl_f32_tlm_t.sat */
    uint8_t running;        /* 0 while t <= t0 (warm-up), 1 after */
} ctrl_q31_tlm_t;

typedef struct {
    ctrl_q31_cfg_t cfg;
    q_gain_t g_inertia;     /* inertia prepared for u Q23 -> C2 Q27 (init) */
    act_q31_t act;
    red_q31_t diff;
    qc3_q31_t qc;
    refgen_q31_t ref;
    mom_q31_t mom;
    int32_t w;              /* last wheel speed received, Q19 (0 before any) */
    uint32_t k;
    int32_t ref_next[3];    /* reference at t_{k+1}, reused as ref(t_k) next step */
    ctrl_q31_tlm_t tlm;
} ctrl_q31_t;

/* @retval IWIP_OK
 * @retval IWIP_EINVAL any sub-config is invalid, inertia <= 0. */
int ctrl_q31_init(ctrl_q31_t *c, const ctrl_q31_cfg_t *cfg);

/* Restart at t = 0 with the first measurement y0 (Q28): z = (y0, 0, 0). */
void ctrl_q31_reset(ctrl_q31_t *c, int32_t y0);

/* One period: y (Q3.28 rad, CTRL_Q31_Y_FRAC), y_fresh == 0 = no valid sample
 * this period (pure prediction); w the wheel speed (Q12.19 rad/s), w_fresh
 * == 0 = none (the last one is used).  Returns C2 (Q4.27 N m,
 * CTRL_Q31_C2_FRAC).  Constant time (no data-dependent loops), never fails.
 * The arguments of ctrl_f32_step, in its order. */
int32_t ctrl_q31_step(ctrl_q31_t *c, int32_t y, int y_fresh, int32_t w, int w_fresh);

static inline const ctrl_q31_tlm_t *ctrl_q31_telemetry(const ctrl_q31_t *c)
{
    return &c->tlm;
}

#endif /* CTRL_Q31_H */
