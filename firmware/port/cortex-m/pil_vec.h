/* pil_vec.h - the processor-in-the-loop vector and result formats, shared by
 * both sides: whatever records a vector (the simulator's `mil --pil-vec`), and
 * whatever replays one (pil_run.c: the target image pil_main.c, and the same
 * loop built for the host as its reference). It is this port's contract:
 * change it here, bump PIL_VEC_VERSION, and both sides follow.
 *
 * A vector is what the firmware's control law saw during one MIL run, in the
 * bus's raw units: little-endian 32-bit words
 *   [0] PIL_VEC_MAGIC 'IWPV'   [1] PIL_VEC_VERSION   [2] arithmetic (0 float, 1 fixed)
 *   [3] PIL_CFG_WORDS, then the controller configuration (pil_cfg_put order)
 *   then events of 3 words until the end of the file:
 *     (PIL_EV_RESET, theta, 0)  law reset with the first sample (1e-8 rad)
 *     (PIL_EV_STEP | fresh << 8 | wheel_fresh << 9, theta, wheel_speed)
 *                               one control period (law_in_t: 1e-8 rad, 0.002 rad/s)
 * The result is one record of PIL_OUT_WORDS words per step (pil_out_*.c):
 * the command as sent (law_out_t: cmd in its mode's unit, c2 in 1e-8 N m,
 * mode) and the core's own telemetry bits. */
#ifndef PIL_VEC_H
#define PIL_VEC_H

#include <stdint.h>
#include <string.h>

#include "../../core/ctrl_f32.h"

#define PIL_VEC_MAGIC 0x56505749u /* "IWPV" */
#define PIL_VEC_VERSION 2u
#define PIL_HDR_WORDS 4u
#define PIL_EV_RESET 1u
#define PIL_EV_STEP 2u
#define PIL_EV_WORDS 3u
#define PIL_OUT_WORDS 19u

static inline uint32_t pil_fbits(float f)
{
    uint32_t u;
    memcpy(&u, &f, sizeof u);
    return u;
}

static inline float pil_bitsf(uint32_t u)
{
    float f;
    memcpy(&f, &u, sizeof f);
    return f;
}

/* The float configuration as words, member by member in the order of
 * CTRL_F32_CFG_FIELDS (struct layouts differ: arm-none-eabi uses 1-byte
 * enums): floats as their IEEE bits, the others as unsigned values. */
#define PIL_CFG_COUNT(m, kind) +1
enum { PIL_CFG_WORDS = 0 CTRL_F32_CFG_FIELDS(PIL_CFG_COUNT) };
#undef PIL_CFG_COUNT

#define PIL_PUT_F(m) w[n] = pil_fbits(c->m);
#define PIL_PUT_U16(m) w[n] = (uint32_t)c->m;
#define PIL_PUT_U8(m) w[n] = (uint32_t)c->m;
#define PIL_PUT_B(m) w[n] = c->m ? 1u : 0u;
#define PIL_PUT_E(m) w[n] = (uint32_t)c->m;
#define PIL_GET_F(m) c->m = pil_bitsf(w[n]);
#define PIL_GET_U16(m) c->m = (uint16_t)w[n];
#define PIL_GET_U8(m) c->m = (uint8_t)w[n];
#define PIL_GET_B(m) c->m = (w[n] != 0u);
#define PIL_GET_E(m) c->m = (w[n] == 1u) ? RED_MODE_OBSERVER : RED_MODE_PLAIN;

static inline void pil_cfg_put(uint32_t w[PIL_CFG_WORDS], const ctrl_f32_cfg_t *c)
{
    unsigned n = 0u;
#define PIL_PUT(m, kind) PIL_PUT_##kind(m) n++;
    CTRL_F32_CFG_FIELDS(PIL_PUT)
#undef PIL_PUT
}

static inline void pil_cfg_get(ctrl_f32_cfg_t *c, const uint32_t w[PIL_CFG_WORDS])
{
    unsigned n = 0u;
    (void)memset(c, 0, sizeof *c);
#define PIL_GET(m, kind) PIL_GET_##kind(m) n++;
    CTRL_F32_CFG_FIELDS(PIL_GET)
#undef PIL_GET
}

/* --- one arithmetic per build: pil_out_f32.c or pil_out_q31.c --------------- */
#include "../../app/law.h"

/* Bind the law under test from the vector's configuration.
 * @retval 0 ok, else the core's error (the vector does not fit this build) */
int pil_law_init(law_t *law, const ctrl_f32_cfg_t *cfg);
/* The record of the step just taken: w[0..2] = out (cmd, c2, mode), then the
 * core's telemetry. */
void pil_law_out(const law_t *law, const law_out_t *out, uint32_t w[PIL_OUT_WORDS]);
/* 0 float, 1 fixed: the vector's arithmetic must match. */
extern const uint32_t pil_law_arithmetic;

#endif /* PIL_VEC_H */
