/* pil_run.c - the PIL replay loop (host and target). */
#include "pil_run.h"

#define PIL_BLOCK 64u /* events per read: bounded RAM on a 16 KiB part */

const char *pil_strerror(int rc)
{
    switch (rc) {
    case PIL_OK: return "ok";
    case PIL_EIO: return "read/write error or truncated vector";
    case PIL_EMAGIC: return "not a PIL vector (bad magic)";
    case PIL_EVERSION: return "unsupported vector version";
    case PIL_EARITH: return "vector recorded with the other arithmetic";
    case PIL_ECFG: return "configuration rejected by the core";
    case PIL_EEVENT: return "bad event in vector";
    default: return "unknown error";
    }
}

int pil_run(pil_read_fn rd, pil_write_fn wr, pil_tick_fn tick, void *ctx, pil_stats_t *st)
{
    static uint32_t hdr[PIL_HDR_WORDS + PIL_CFG_WORDS];
    static uint32_t ev[PIL_EV_WORDS * PIL_BLOCK];
    static uint32_t out[PIL_OUT_WORDS * PIL_BLOCK];
    static ctrl_f32_cfg_t cfg;
    static law_t law;
    st->steps = 0u;
    st->resets = 0u;
    if (rd(ctx, hdr, PIL_HDR_WORDS + PIL_CFG_WORDS) != (int)(PIL_HDR_WORDS + PIL_CFG_WORDS)) {
        return PIL_EIO;
    }
    if (hdr[0] != PIL_VEC_MAGIC) {
        return PIL_EMAGIC;
    }
    if (hdr[1] != PIL_VEC_VERSION || hdr[3] != PIL_CFG_WORDS) {
        return PIL_EVERSION;
    }
    if (hdr[2] != pil_law_arithmetic) {
        return PIL_EARITH;
    }
    pil_cfg_get(&cfg, &hdr[PIL_HDR_WORDS]);
    if (pil_law_init(&law, &cfg) != 0) {
        return PIL_ECFG;
    }
    for (;;) {
        const int n = rd(ctx, ev, PIL_EV_WORDS * PIL_BLOCK);
        if (n < 0 || ((unsigned)n % PIL_EV_WORDS) != 0u) {
            return PIL_EIO;
        }
        if (n == 0) {
            return PIL_OK;
        }
        unsigned nout = 0u;
        for (int i = 0; i < n; i += (int)PIL_EV_WORDS) {
            const uint32_t kind = ev[i] & 0xFFu;
            const law_in_t in = {(int32_t)ev[i + 1], (int32_t)ev[i + 2],
                                 (uint8_t)((ev[i] >> 8) & 1u), (uint8_t)((ev[i] >> 9) & 1u)};
            if (kind == PIL_EV_RESET) {
                law.ops->reset(law.self, in.theta);
                st->resets++;
            } else if (kind == PIL_EV_STEP) {
                law_out_t o;
                if (tick != NULL) {
                    tick(ctx, 1);
                }
                law.ops->step(law.self, &in, &o);
                if (tick != NULL) {
                    tick(ctx, 0);
                }
                pil_law_out(&law, &o, &out[PIL_OUT_WORDS * nout++]);
                st->steps++;
            } else {
                return PIL_EEVENT;
            }
        }
        if (nout > 0u && wr(ctx, out, PIL_OUT_WORDS * nout) != 0) {
            return PIL_EIO;
        }
        if (n < (int)(PIL_EV_WORDS * PIL_BLOCK)) {
            return PIL_OK;
        }
    }
}
