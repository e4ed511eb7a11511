/* ctrl_f32.h - the IWIP control law: differentiator + QC 3-sliding controller
 * + reference + perturbation estimate, one call per sampling period (float build).
 *
 * This is the body the 5 ms ISR calls: ctrl_f32_step() takes one measurement
 * y = theta1 [rad] and returns the motor torque command C2 [N m].
 *
 * Timing convention of step k (t_k = k dt):
 *   1. the differentiator consumes y_k and the previous u, and advances its
 *      estimate z from t_k to t_{k+1};
 *   2. sigma = z(t_{k+1}) - ref(t_{k+1}): the control held over [t_k, t_{k+1})
 *      is computed from the one-period-ahead estimate, which compensates the
 *      zero-order hold;
 *   3. u is integrated with u' = -alpha Psi(sigma) and C2 = -I u, clamped to
 *      c2_max.
 * The telemetry reports z at t_k (the estimate for the sample just taken) and
 * sigma as used in 2. */
#ifndef CTRL_F32_H
#define CTRL_F32_H

#include <stdint.h>

#include "qc3_f32.h"
#include "red_f32.h"
#include "refgen_f32.h"

typedef struct {
    float dt;               /* [s] */
    float inertia;          /* model I [kg m^2]: C2 = -I u */
    float model_a;          /* model mlg/I [1/s^2]: observer and zeta estimate */
    float c2_max;           /* |C2| limit [N m]; 0 = none */
    red_f32_cfg_t diff;
    qc3_f32_cfg_t qc;       /* qc.dt, qc.u_max are set from dt and c2_max */
    refgen_f32_cfg_t ref;
} ctrl_f32_cfg_t;

/* Every member of ctrl_f32_cfg_t, in a fixed order, with its kind:
 * F float, U16 / U8 unsigned, B bool, E enum red_mode. The one list from which
 * the configuration is serialised (the PIL vector, pil_vec.h) and printed as
 * C (gen_calib); both check that it names every member. */
#define CTRL_F32_CFG_FIELDS(X)                                                                     \
    X(dt, F) X(inertia, F) X(model_a, F) X(c2_max, F)                                             \
    X(diff.dt, F) X(diff.L, F) X(diff.lambda0, F) X(diff.lambda1, F) X(diff.lambda2, F)            \
    X(diff.eps, F) X(diff.substeps, U16) X(diff.taylor, B) X(diff.mode, E) X(diff.model_a, F)      \
    X(diff.filter, U8) X(diff.k[0], F) X(diff.k[1], F) X(diff.k[2], F) X(diff.k[3], F)             \
    X(qc.dt, F) X(qc.alpha, F) X(qc.t0, F) X(qc.u_max, F)                                          \
    X(ref.offset, F) X(ref.amplitude, F) X(ref.freq, F) X(ref.phase, F) X(ref.step_time, F)        \
    X(ref.step, F)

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
    uint8_t running;        /* 0 while t <= t0 (warm-up), 1 after */
} ctrl_f32_tlm_t;

typedef struct {
    ctrl_f32_cfg_t cfg;
    red_f32_t diff;
    qc3_f32_t qc;
    refgen_f32_t ref;
    uint32_t k;
    float ref_next[3];      /* reference at t_{k+1}, reused as ref(t_k) next step */
    ctrl_f32_tlm_t tlm;
} ctrl_f32_t;

/* Paper values: Te = dt, L = 100, lambdas (1.1, 1.5, 2), eps = 1e-4, no
 * reference (amplitude 0), alpha = 0; the caller sets plant model and gains. */
void ctrl_f32_cfg_default(ctrl_f32_cfg_t *cfg, float dt);

/* @retval IWIP_OK
 * @retval IWIP_EINVAL any sub-config is invalid, inertia <= 0, c2_max < 0. */
int ctrl_f32_init(ctrl_f32_t *c, const ctrl_f32_cfg_t *cfg);

/* Restart at t = 0 with the first measurement y0 (z = (y0, 0, 0)). */
void ctrl_f32_reset(ctrl_f32_t *c, float y0);

/* One period. Returns C2 [N m]. Constant time, never fails. */
float ctrl_f32_step(ctrl_f32_t *c, float y);

static inline const ctrl_f32_tlm_t *ctrl_f32_telemetry(const ctrl_f32_t *c)
{
    return &c->tlm;
}

#endif /* CTRL_F32_H */
