/* law_f32.h - the float control core (ctrl_f32) behind the app's law interface. */
#ifndef LAW_F32_H
#define LAW_F32_H

#include <math.h>

#include "../core/ctrl_f32.h"
#include "../protocol/gen/iwip_scale.h"
#include "law.h"

/* Initialise the controller in *storage with cfg and bind it to *law.
 * @retval IWIP_OK  @retval IWIP_EINVAL cfg rejected by ctrl_f32_init */
int law_f32_init(law_t *law, ctrl_f32_t *storage, const ctrl_f32_cfg_t *cfg);

/* Saturating, rounding float -> raw conversion: v * inv_scale to the nearest
 * integer, halves away from zero; NaN -> 0; beyond the range -> the extreme.
 * Exported for the tests. */
int32_t law_f32_q32(float v, float inv_scale);
int16_t law_f32_q16(float v, float inv_scale);

/* The bus units of law_in_t as a float core takes them (the scales are the
 * DBC's, iwip_scale.h): Theta1 [1e-8 rad] to rad, WheelSpeed [0.002 rad/s] to
 * rad/s. Every float law (law_f32, law_lqg_f32, law_sta_f32) converts
 * through these. */
static inline float law_f32_theta_rad(int32_t theta)
{
    return (float)theta * (float)IWIP_SIM_ENCODER_THETA1_SCALE;
}

static inline float law_f32_wheel_rad_s(int32_t wheel_speed)
{
    return (float)wheel_speed * (float)IWIP_SIM_MOTOR_STATUS_WHEEL_SPEED_SCALE;
}

/* For the float-only laws (law_lqg_f32, law_sta_f32), whose steps take a
 * NaN as the missing sample; ctrl_f32_step takes the fresh flags. */
static inline void law_f32_inputs(const law_in_t *in, float *y, float *w)
{
    *w = (in->wheel_fresh != 0u) ? law_f32_wheel_rad_s(in->wheel_speed) : NAN;
    *y = (in->theta_fresh != 0u) ? law_f32_theta_rad(in->theta) : NAN;
}

/* The law's answer from a float torque C2 [N m] and command (in the unit of
 * `mode`, enum act_mode): c2 rounded to 1e-8 N m (a non-finite C2:
 * INT32_MIN, a law fault for the app), the command to its bus unit. For the
 * host-only float laws (law_lqg_f32, law_sta_f32). */
void law_f32_out(law_out_t *out, float c2, float cmd, uint8_t mode);

#endif /* LAW_F32_H */
