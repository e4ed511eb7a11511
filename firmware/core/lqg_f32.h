/* lqg_f32.h - the LQG yardstick: a discrete LQR on the tracking error with a
 * Kalman filter that estimates a disturbance, float.
 *
 * What every open reaction-wheel build runs, here behind the same interface as
 * the HOSM (ctrl_f32.h: one measurement in, C2 out, the same actuator bounds
 * and reference), so that the two can be compared on the same plant.
 *
 * Model (the calibration's), linearised about the reference r(t) with the
 * feedforward C2_ff = mlg sin r - I r'' (the torque that holds the pendulum on
 * r without disturbance) and C2 = C2_ff + v:
 *
 *   e   = theta1 - r,   ew = w - w_ref   (w_ref' = C2_ff / i2 - r'', the wheel
 *                                         speed the reference alone gives)
 *   e'' = a e - v / I + d                (a = mlg / I; d = C1 / I, a random walk)
 *   ew' = -a e + (1/I + 1/i2) v - d      (th2'' = C2 / i2 - th1'')
 *
 *   x = (e, e', ew, d), x_{k+1} = Ad x_k + Bd v_k (zero-order hold, exact:
 *   lqg_f32_init computes Ad, Bd from the model by series), y = (e, ew).
 *
 * Each period (the current-estimator form):
 *   x_f = x^ + M (y - C x^)              (a missing measurement: its column skipped)
 *   v   = -K (x_f0, x_f1, x_f2) + kd I x_f3   (kd = 1 cancels the estimated d)
 *   C2  = C2_ff + v, saturated to the drive's bounds at w (act_f32_bounds); 0
 *         until t > t0
 *   x^  = Ad x_f + Bd (C2 - C2_ff)       (the applied v: no wind-up at a bound)
 *
 * K (dlqr on the (e, e', ew) part) and M (the filtered-estimate gain of dlqe)
 * come from tools/iwip_tools/lqg_design.py (python-control), which writes them
 * into the calibration; docs/design.md "The LQG yardstick" has the weights.
 * The wheel-speed state keeps the wheel bounded: with a constant d the loop
 * settles at the lean e = -d / a, at the pace that q_w sets. */
#ifndef LQG_F32_H
#define LQG_F32_H

#include <stdint.h>

#include "act_f32.h"
#include "refgen_f32.h"

typedef struct {
    float dt;            /* [s] */
    float inertia;       /* model I [kg m^2] */
    float wheel_inertia; /* model i2 [kg m^2] */
    float model_a;       /* model mlg / I [1/s^2] */
    float t0;            /* C2 = 0 while t <= t0 [s] */
    float k[3];          /* LQR gains on (e, e', ew) [N m/rad, N m s/rad, N m s/rad] */
    float kd;            /* disturbance cancellation factor (1: v gets I d^) */
    float m[4][2];       /* filtered-estimate gain: x_f = x^ + M (y - C x^) */
    act_f32_cfg_t act;
    refgen_f32_cfg_t ref;
} lqg_f32_cfg_t;

typedef struct {
    float t;
    float y;
    float ref[3];
    float x[4];          /* the filtered estimate (e, e', ew, d) */
    float c2_ff;
    float c2;
    float cmd;
    float w;
    float w_ref;
    uint8_t running;
    uint8_t sat;         /* bit0 C2 at its upper bound, bit1 at its lower */
} lqg_f32_tlm_t;

typedef struct {
    lqg_f32_cfg_t cfg;
    float ad[4][4];
    float bd[4];
    float x[4];          /* the predicted estimate x^ */
    float w;             /* the last wheel speed */
    float w_ref;
    uint32_t k;
    uint32_t k_hold;
    refgen_f32_t ref;
    lqg_f32_tlm_t tlm;
} lqg_f32_t;

/* @retval IWIP_OK
 * @retval IWIP_EINVAL dt, I, i2 not > 0, a gain not finite, the act or ref
 *         config invalid. */
int lqg_f32_init(lqg_f32_t *c, const lqg_f32_cfg_t *cfg);

/* Restart at t = 0: the estimate at (y0 - r(0), 0, 0, 0), w_ref = 0. */
void lqg_f32_reset(lqg_f32_t *c, float y0);

/* One period: y = theta1 [rad], w = wheel speed [rad/s], either NaN when no
 * sample arrived. Returns C2 [N m]. Constant time, never fails. */
float lqg_f32_step(lqg_f32_t *c, float y, float w);

static inline const lqg_f32_tlm_t *lqg_f32_telemetry(const lqg_f32_t *c)
{
    return &c->tlm;
}

#endif /* LQG_F32_H */
