/* law_q31.h - the fixed-point control core (ctrl_q31) behind the app's law
 * interface. Integer only: a Cortex-M0 build links no soft-float code. */
#ifndef LAW_Q31_H
#define LAW_Q31_H

#include "../core/ctrl_q31.h"
#include "law.h"

/* Initialise the controller in *storage with cfg and bind it to *law.
 * @retval IWIP_OK  @retval IWIP_EINVAL cfg rejected by ctrl_q31_init */
int law_q31_init(law_t *law, ctrl_q31_t *storage, const ctrl_q31_cfg_t *cfg);

/* Exact rational rescaling between the core's Q formats and the bus's
 * decimal raw units: round(x * m / 2^s), half away from zero, saturated to
 * int32 (exported for the tests). */
int32_t law_q31_rescale(int32_t x, uint32_t m, unsigned s);

/* Theta1 raw (1e-8 rad) to Q3.28 rad, saturated at +-8 rad. */
int32_t law_q31_theta(int32_t raw);

#endif /* LAW_Q31_H */
