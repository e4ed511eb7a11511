/* law_lqg_f32.h - the LQG yardstick (lqg_f32) behind the app's law interface. */
#ifndef LAW_LQG_F32_H
#define LAW_LQG_F32_H

#include "../core/lqg_f32.h"
#include "law.h"

/* Initialise the LQG in *storage with cfg and bind it to *law.
 * @retval IWIP_OK  @retval IWIP_EINVAL cfg rejected by lqg_f32_init */
int law_lqg_f32_init(law_t *law, lqg_f32_t *storage, const lqg_f32_cfg_t *cfg);

#endif /* LAW_LQG_F32_H */
