/* law_sta_f32.h - the super-twisting yardstick (sta_f32) behind the app's law interface. */
#ifndef LAW_STA_F32_H
#define LAW_STA_F32_H

#include "../core/sta_f32.h"
#include "law.h"

/* Initialise the law in *storage with cfg and bind it to *law.
 * @retval IWIP_OK  @retval IWIP_EINVAL cfg rejected by sta_f32_init */
int law_sta_f32_init(law_t *law, sta_f32_t *storage, const sta_f32_cfg_t *cfg);

#endif /* LAW_STA_F32_H */
