/* ctrl_q31_cfg.h - the float side of the fixed-point law, host / init time
 * only (ctrl_q31_cfg.c, the one q31 file that uses float/double): a float
 * config converted into Q formats, and the float <-> Q conversions the
 * host, the tests and the telemetry use.  ctrl_q31.h itself includes no float
 * header; an image that takes a ready Q config (the M0's) never includes this. */
#ifndef CTRL_Q31_CFG_H
#define CTRL_Q31_CFG_H

#include <stdint.h>

#include "ctrl_f32.h"
#include "ctrl_q31.h"

/* Convert a float config (as ctrl_f32_init interprets it) into Q formats.
 * @retval IWIP_OK
 * @retval IWIP_EINVAL a value is non-finite, out of the range ctrl_f32_init
 *         accepts, or does not fit its Q format; filter = 1 is not supported. */
int ctrl_q31_cfg_from_f32(ctrl_q31_cfg_t *q, const ctrl_f32_cfg_t *f);

/* round(x 2^frac) saturated to int32 (NaN -> 0), and raw 2^-frac. */
int32_t ctrl_q31_from_double(double x, unsigned frac);
double ctrl_q31_to_double(int32_t raw, unsigned frac);

#endif /* CTRL_Q31_CFG_H */
