/* pil_run.h - the PIL replay loop, shared by the host reference and the
 * target image: read a vector (pil_vec.h) through `rd`, run its events
 * through the law under test, write one record per step through `wr`. The
 * optional `tick` callback brackets each step (the target counts SysTick
 * there; the reads and writes stay outside the measured window). */
#ifndef PIL_RUN_H
#define PIL_RUN_H

#include <stdint.h>

#include "pil_vec.h"

typedef int (*pil_read_fn)(void *ctx, uint32_t *w, unsigned n);        /* words read */
typedef int (*pil_write_fn)(void *ctx, const uint32_t *w, unsigned n); /* 0 ok */
typedef void (*pil_tick_fn)(void *ctx, int begin);

typedef struct {
    uint32_t steps, resets;
} pil_stats_t;

enum { PIL_OK = 0, PIL_EIO = -1, PIL_EMAGIC = -2, PIL_EVERSION = -3, PIL_EARITH = -4,
       PIL_ECFG = -5, PIL_EEVENT = -6 };

int pil_run(pil_read_fn rd, pil_write_fn wr, pil_tick_fn tick, void *ctx, pil_stats_t *st);
const char *pil_strerror(int rc);

#endif /* PIL_RUN_H */
