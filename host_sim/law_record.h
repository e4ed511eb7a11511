/* law_record.h - a law that records what the app feeds the real one: the
 * processor-in-the-loop vector of a MIL run (firmware/port/cortex-m/pil_vec.h). */
#ifndef LAW_RECORD_H
#define LAW_RECORD_H

#include <stdio.h>

#include "../firmware/app/law.h"
#include "../firmware/core/ctrl_f32.h"

typedef struct {
    law_t inner;
    FILE *f;
    int err;       /* a write failed */
} law_record_t;

/* Wrap *law (rebinding it to the recorder) and write the vector header to
 * path. arithmetic: 0 float, 1 fixed. @retval 0  @retval -1 errno set */
int law_record_open(law_record_t *r, law_t *law, const char *path, unsigned arithmetic,
                    const ctrl_f32_cfg_t *cfg);
/* @retval 0 every word written and the file closed, else -1 (the file is removed) */
int law_record_close(law_record_t *r, const char *path);

#endif /* LAW_RECORD_H */
