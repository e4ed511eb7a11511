/* fixture.h - the paper calibration (firmware/config/paper.ini) as the tests'
 * one fixture: loaded through the product's own loader, so a test and a MIL
 * run configure the firmware from the same file.  A test that needs another
 * tuning starts from the fixture and overrides named fields, saying why; no
 * test writes the paper configuration out by hand. */
#ifndef FIXTURE_H
#define FIXTURE_H

#include "../../firmware/config/calib.h"

#define FIXTURE_PAPER "firmware/config/paper.ini"

/* The paper calibration (fails the test if it does not load). */
const calib_t *fixture_paper(void);

/* Its app configuration. */
void fixture_app_cfg(app_cfg_t *cfg);

/* Its HOSM law configuration (calib_ctrl_f32_cfg: what a MIL run of
 * paper.ini gives the float core; ctrl_q31_cfg_from_f32 of it, the fixed one). */
void fixture_ctrl_cfg(ctrl_f32_cfg_t *cfg);

#endif /* FIXTURE_H */
