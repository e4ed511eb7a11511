/* act_f32.h - what the firmware knows of its actuator (float build): the
 * torque the drive can give at the present wheel speed, and the command the
 * drive's mode needs for a torque.
 *
 * DC motor model with the calibration's Kt (= Ke), R, supply vbus and
 * current limit i_max, w the wheel speed relative to the body [rad/s]:
 *   torque  (ideal drive): C2 within [-c2_max, c2_max] (c2_max 0: no bound);
 *   current (torque-mode drive): i = C2 / Kt; the drive holds i while
 *           |R i + Kt w| <= vbus, so
 *           C2 in [-Kt min(i_max, (vbus + Kt w) / R), Kt min(i_max, (vbus - Kt w) / R)];
 *   duty    (PWM drive): d = (R C2 / Kt + Kt w) / vbus, |d| <= 1, the same
 *           bounds at steady current (the firmware keeps |i| <= i_max itself).
 * c2_max, if > 0, also caps the motor modes. Beyond the no-load speed plus
 * R i_max / Kt the bounds cross: whatever current is asked, the supply
 * pushes (vbus - Kt w) / R (w > 0; -(vbus + Kt w) / R for w < 0), so both
 * bounds are that torque, the one the drive gives anyway (it may exceed
 * c2_max and i_max: the app's clamp of the command still holds).
 *
 * Bearing friction. C2 is the net torque on the wheel (eq. (1)): the motor
 * must give C2 + f(w), with the model
 *   f(w) = tc w / (|w| + w_c) + b w
 * (Coulomb smoothed over w_c: near standstill the measured speed cannot
 * tell the friction's sign, and a full tc there would chatter). So the
 * command is for C2 + f(w), and the bounds on C2 are the motor's less f(w).
 * tc = b = 0: no compensation; always 0 in torque mode. Without it, each
 * reversal of the wheel is a step of 2 tc in the pendulum's torque
 * (docs/design.md "Friction compensation"). */
#ifndef ACT_F32_H
#define ACT_F32_H

#include <stdint.h>

#include "act_mode.h"

typedef struct {
    uint8_t mode;   /* enum act_mode */
    float c2_max;   /* |C2| cap [N m]; 0 = none (torque mode: no bound at all) */
    float kt;       /* [N m/A], > 0 in the motor modes */
    float r;        /* [Ohm], > 0 in the motor modes */
    float vbus;     /* [V], > 0 in the motor modes */
    float i_max;    /* [A], > 0 in the motor modes */
    float tc;       /* friction model: Coulomb [N m], >= 0 (motor modes only) */
    float b;        /* viscous [N m s/rad], >= 0 */
    float w_c;      /* speed over which the Coulomb term changes sign [rad/s], > 0 if tc > 0 */
} act_f32_cfg_t;

/* @retval IWIP_OK  @retval IWIP_EINVAL unknown mode, c2_max < 0, a motor
 * parameter <= 0 in a motor mode, or a non-finite value. */
int act_f32_check(const act_f32_cfg_t *cfg);

/* The friction model f(w) [N m] (0 in torque mode; NaN w: 0). */
float act_f32_friction(const act_f32_cfg_t *cfg, float w);

/* The range of the net torque C2 at wheel speed w (NaN: the range at w = 0);
 * lo <= hi. */
void act_f32_bounds(const act_f32_cfg_t *cfg, float w, float *lo, float *hi);

/* The command for net torque c2 at wheel speed w: N m, A or the duty in
 * [-1, 1] (for the motor torque c2 + f(w)). */
float act_f32_command(const act_f32_cfg_t *cfg, float c2, float w);

/* The telemetry's saturation bits of a step (every law's): bit0 C2 at the upper
 * bound, bit1 at the lower one, both only while the law runs (after t0). */
static inline uint8_t act_f32_sat_bits(uint8_t running, float c2, float lo, float hi)
{
    return (uint8_t)((((running != 0u) && (c2 >= hi)) ? 1u : 0u) |
                     (((running != 0u) && (c2 <= lo)) ? 2u : 0u));
}

#endif /* ACT_F32_H */
