/* sta_f32.h - the super-twisting yardstick: a first-order sliding-mode law with
 * its own robust differentiator, float.
 *
 * The second-order sliding mode that most sliding-mode designs for
 * underactuated pendulums use, behind the same interface as the HOSM
 * (ctrl_f32.h): the angle in, C2 out, the same actuator bounds, reference and
 * momentum loop (the lean it adds to the reference, mom_f32.h).
 *
 *   e = theta1 - (r + lean)
 *   z0' = -l1 L^(1/2) |z0 - e|^(1/2) sign(z0 - e) + z1,   z1' = -l0 L sign(z0 - e)
 *         (Levant's first-order robust exact differentiator: z0 -> e, z1 -> e';
 *          explicit Euler, `substeps` per period)
 *   s   = z1 + c z0                                       (the sliding variable)
 *   v   = -k1 |s|^(1/2) sign(s) + q,   q' = -k2 sign(s)   (super-twisting; q frozen
 *                                                         while C2 is at a bound in
 *                                                         the direction q pushes)
 *   C2  = I (a sin(theta1) - r'' + c z1 - v)              (so that s' = v + the
 *                                                         unknown part of e'')
 * saturated to the drive's bounds at the wheel speed, 0 until t > t0.
 * With |d/dt of the unknown part| <= C, k1 = 1.5 sqrt(C), k2 = 1.1 C is the
 * classical choice (Levant 1993; Moreno and Osorio 2012). */
#ifndef STA_F32_H
#define STA_F32_H

#include <stdint.h>

#include "act_f32.h"
#include "mom_f32.h"
#include "refgen_f32.h"

typedef struct {
    float dt;            /* [s] */
    float inertia;       /* model I [kg m^2] */
    float model_a;       /* model mlg / I [1/s^2] */
    float t0;            /* C2 = 0 while t <= t0 [s] */
    float c;             /* sliding surface slope [1/s], > 0 */
    float k1;            /* [rad^(1/2) / s^(3/2)], > 0 */
    float k2;            /* [rad / s^3], > 0 */
    float L;             /* the differentiator's bound on |e''| [rad/s^2], > 0 */
    float l0;            /* its gains (Levant: 1.1, 1.5) */
    float l1;
    uint16_t substeps;   /* differentiator steps per period, >= 1 */
    act_f32_cfg_t act;
    refgen_f32_cfg_t ref;
    mom_f32_cfg_t mom;   /* mom.lean_max 0 = no momentum loop */
} sta_f32_cfg_t;

typedef struct {
    float t;
    float y;
    float ref[3];
    float z[2];          /* the estimated e, e' */
    float s;
    float v;
    float c2;
    float cmd;
    float w;
    float lean;
    float wheel_err;
    uint8_t running;
    uint8_t sat;         /* bit0 C2 at its upper bound, bit1 at its lower, bit2 lean at its limit */
} sta_f32_tlm_t;

typedef struct {
    sta_f32_cfg_t cfg;
    float z[2];
    float q;             /* the super-twisting integral */
    float w;             /* the last wheel speed */
    float y;             /* the last angle */
    uint32_t k;
    uint32_t k_hold;
    refgen_f32_t ref;
    mom_f32_t mom;
    sta_f32_tlm_t tlm;
} sta_f32_t;

/* @retval IWIP_OK
 * @retval IWIP_EINVAL a value out of its range or non-finite, the act, ref or
 *         mom config invalid. */
int sta_f32_init(sta_f32_t *c, const sta_f32_cfg_t *cfg);

/* Restart at t = 0 from the first measured angle y0. */
void sta_f32_reset(sta_f32_t *c, float y0);

/* One period: y = theta1 [rad], w = wheel speed [rad/s], either NaN when no
 * sample arrived (the angle: the differentiator's prediction; the wheel: the
 * last one). Returns C2 [N m]. Constant time, never fails. */
float sta_f32_step(sta_f32_t *c, float y, float w);

static inline const sta_f32_tlm_t *sta_f32_telemetry(const sta_f32_t *c)
{
    return &c->tlm;
}

#endif /* STA_F32_H */
