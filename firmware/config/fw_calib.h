/* fw_calib.h - the calibration compiled into a target image.
 *
 * gen_calib (firmware/config/gen_calib.c, a host program) reads a calibration
 * file exactly as iwip-fw does at start-up and writes its values as C
 * initialisers, so a board and a SIL run of the same calibration use
 * bit-identical numbers, and the fixed-point image links no float at all (the
 * Q-format conversion runs on the host). An image links the file generated
 * for its arithmetic: it defines fw_calib_law_f32 or fw_calib_law_q31. */
#ifndef FW_CALIB_H
#define FW_CALIB_H

#include <stdint.h>

#include "../app/app.h"
#include "../core/ctrl_f32.h"
#include "../core/ctrl_q31.h"

extern const char fw_calib_source[];       /* the calibration file it came from */
extern const uint32_t fw_calib_cvn;        /* its calibration verification number */
extern const uint32_t fw_calib_te_us;      /* the control period [us] (te_s, rounded) */
extern const app_cfg_t fw_calib_app;
extern const ctrl_f32_cfg_t fw_calib_law_f32; /* float images */
extern const ctrl_q31_cfg_t fw_calib_law_q31; /* fixed-point images */

#endif /* FW_CALIB_H */
