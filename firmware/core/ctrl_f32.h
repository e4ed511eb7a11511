/* ctrl_f32.h - the IWIP control law: differentiator + QC 3-sliding controller
 * + reference + perturbation estimate, with the momentum loop around it and
 * the actuator's limits inside it; one call per sampling period (float build).
 *
 * This is the body the 5 ms ISR calls: ctrl_f32_step() takes one measurement
 * y = theta1 [rad] and the wheel speed w [rad/s], and returns the motor
 * torque command C2 [N m]; the command in the drive's unit (N m, A or duty)
 * is in the telemetry (tlm.cmd).
 *
 * Timing convention of step k (t_k = k dt):
 *   1. the differentiator consumes y_k and the previous u, and advances its
 *      estimate z from t_k to t_{k+1};
 *   2. the momentum loop (mom_f32.h) takes w_k and r'(t_k) and sets the lean;
 *   3. sigma = z(t_{k+1}) - (ref(t_{k+1}) + lean): the control held over
 *      [t_k, t_{k+1}) is computed from the one-period-ahead estimate, which
 *      compensates the zero-order hold;
 *   4. u is integrated with u' = -alpha Psi(sigma), clamped to what the
 *      actuator can give at w_k (act_f32.h: [c2_lo, c2_hi] / -I), and
 *      C2 = -I u; the command is C2 in the drive's unit at w_k.
 * A missing w is the last one received. The telemetry reports z at t_k
 * (the estimate for the sample just taken) and sigma as used in 3. */
#ifndef CTRL_F32_H
#define CTRL_F32_H

#include <stdint.h>

#include "act_f32.h"
#include "mom_f32.h"
#include "qc3_f32.h"
#include "red_f32.h"
#include "refgen_f32.h"

/* One field per fact: the period is dt alone (the sub-configs hold none; each
 * sub-init is given it) and the model's mlg/I is diff.model_a alone (the
 * observer's term and the zeta estimate are the differentiator's). */
typedef struct {
    float dt;               /* sampling period [s], > 0 */
    float inertia;          /* model I [kg m^2]: C2 = -I u */
    act_f32_cfg_t act;      /* the drive: its mode, its limits (act.c2_max: |C2| cap) */
    red_f32_cfg_t diff;     /* diff.model_a: model mlg/I [1/s^2] */
    qc3_f32_cfg_t qc;
    refgen_f32_cfg_t ref;
    mom_f32_cfg_t mom;      /* mom.lean_max 0 = no momentum loop */
} ctrl_f32_cfg_t;

/* Every member of ctrl_f32_cfg_t, in a fixed order, with its kind:
 * F float, U16 / U8 unsigned, B bool, E enum red_mode. The one list from which
 * the configuration is serialised (the PIL vector, pil_vec.h) and printed as
 * C (gen_calib); both check that it names every member. */
#define CTRL_F32_CFG_FIELDS(X)                                                                     \
    X(dt, F) X(inertia, F)                                                                         \
    X(act.mode, U8) X(act.c2_max, F) X(act.kt, F) X(act.r, F) X(act.vbus, F) X(act.i_max, F)      \
    X(act.tc, F) X(act.b, F) X(act.w_c, F)                                                        \
    X(diff.L, F) X(diff.lambda0, F) X(diff.lambda1, F) X(diff.lambda2, F)                          \
    X(diff.eps, F) X(diff.substeps, U16) X(diff.taylor, B) X(diff.mode, E) X(diff.model_a, F)      \
    X(diff.filter, U8) X(diff.k[0], F) X(diff.k[1], F) X(diff.k[2], F) X(diff.k[3], F)             \
    X(diff.disc, U8) X(qc.alpha, F) X(qc.t0, F) X(qc.implicit, U8) X(qc.kappa, F)                  \
    X(ref.offset, F) X(ref.amplitude, F) X(ref.freq, F) X(ref.phase, F) X(ref.step_time, F)        \
    X(ref.step, F)                                                                                 \
    X(mom.k_ff, F) X(mom.kp, F) X(mom.ki, F) X(mom.a, F) X(mom.lean_max, F) X(mom.e_on, F)

typedef struct {
    float t;                /* time of the sample this step consumed [s] */
    float y;                /* measurement used (after the non-finite check) */
    float z[3];             /* estimate of theta1, theta1', theta1'' at t */
    float ref[3];           /* reference at t */
    float sigma[3];         /* sigma, sigma', sigma'' used by the controller */
    float psi;
    float u;                /* [rad/s^2] */
    float zeta_hat;         /* estimate of zeta = C1/I [rad/s^2] */
    float c2;               /* torque command [N m] */
    float cmd;              /* the command in the drive's unit: N m, A or duty */
    float w;                /* wheel speed used [rad/s] */
    float wheel_err;        /* the momentum loop's error w - w_ff [rad/s] */
    float lean;             /* the momentum loop's lean [rad] */
    uint8_t sat;            /* bit0 C2 at the actuator's upper bound, bit1 at its lower
                             * bound (both only after t0), bit2 the lean at its limit */
    uint8_t running;        /* 0 while t <= t0 (warm-up), 1 after */
} ctrl_f32_tlm_t;

typedef struct {
    ctrl_f32_cfg_t cfg;
    red_f32_t diff;
    qc3_f32_t qc;
    refgen_f32_t ref;
    mom_f32_t mom;
    float inv_inertia;      /* 1 / I */
    float w;                /* last wheel speed received [rad/s] (0 before any) */
    uint32_t k;
    float ref_next[3];      /* reference at t_{k+1}, reused as ref(t_k) next step */
    ctrl_f32_tlm_t tlm;
} ctrl_f32_t;

/* Paper values: Te = dt, L = 100, lambdas (1.1, 1.5, 2), eps = 1e-4, no
 * reference (amplitude 0), alpha = 0, an ideal torque drive without a cap,
 * no momentum loop; the caller sets plant model and gains. */
void ctrl_f32_cfg_default(ctrl_f32_cfg_t *cfg, float dt);

/* @retval IWIP_OK
 * @retval IWIP_EINVAL any sub-config is invalid, inertia <= 0. */
int ctrl_f32_init(ctrl_f32_t *c, const ctrl_f32_cfg_t *cfg);

/* Restart at t = 0 with the first measurement y0 (z = (y0, 0, 0)). */
void ctrl_f32_reset(ctrl_f32_t *c, float y0);

/* One period: y = theta1 [rad], y_fresh == 0 = no sample this period (pure
 * prediction); w = wheel speed [rad/s], w_fresh == 0 = none (the last one is
 * used). A non-finite y or w is missing too (robustness). Returns C2 [N m].
 * Constant time, never fails. The arguments of ctrl_q31_step, in its order:
 * each measurement followed by its fresh flag (red_f32.h says why a flag). */
float ctrl_f32_step(ctrl_f32_t *c, float y, int y_fresh, float w, int w_fresh);

static inline const ctrl_f32_tlm_t *ctrl_f32_telemetry(const ctrl_f32_t *c)
{
    return &c->tlm;
}

#endif /* CTRL_F32_H */
