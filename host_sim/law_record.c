/* law_record.c - record the law's inputs as a PIL vector. */
#include "law_record.h"

#include "../firmware/port/cortex-m/pil_vec.h"

static void put(law_record_t *r, uint32_t a, uint32_t b, uint32_t c)
{
    const uint32_t w[PIL_EV_WORDS] = {a, b, c};
    if (fwrite(w, 4, PIL_EV_WORDS, r->f) != PIL_EV_WORDS) {
        r->err = 1;
    }
}

static void rec_reset(void *self, int32_t theta)
{
    law_record_t *r = self;
    put(r, PIL_EV_RESET, (uint32_t)theta, 0u);
    r->inner.ops->reset(r->inner.self, theta);
}

static void rec_step(void *self, const law_in_t *in, law_out_t *out)
{
    law_record_t *r = self;
    put(r, PIL_EV_STEP | (in->theta_fresh ? 1u << 8 : 0u) | (in->wheel_fresh ? 1u << 9 : 0u),
        (uint32_t)in->theta, (uint32_t)in->wheel_speed);
    r->inner.ops->step(r->inner.self, in, out);
}

static uint8_t rec_telemetry(const void *self, msg_tlm_t *t)
{
    const law_record_t *r = self;
    return r->inner.ops->telemetry(r->inner.self, t);
}

static const law_ops_t k_rec_ops = {rec_reset, rec_step, rec_telemetry};

int law_record_open(law_record_t *r, law_t *law, const char *path, unsigned arithmetic,
                    const ctrl_f32_cfg_t *cfg)
{
    uint32_t w[PIL_HDR_WORDS + PIL_CFG_WORDS] = {PIL_VEC_MAGIC, PIL_VEC_VERSION, arithmetic,
                                                 PIL_CFG_WORDS};
    r->f = fopen(path, "wb");
    if (r->f == NULL) {
        return -1;
    }
    r->err = 0;
    pil_cfg_put(&w[PIL_HDR_WORDS], cfg);
    if (fwrite(w, 4, PIL_HDR_WORDS + PIL_CFG_WORDS, r->f) != PIL_HDR_WORDS + PIL_CFG_WORDS) {
        r->err = 1;
    }
    r->inner = *law;
    law->ops = &k_rec_ops;
    law->self = r;
    return 0;
}

int law_record_close(law_record_t *r, const char *path)
{
    const int bad = (fclose(r->f) != 0) || r->err;
    if (bad) {
        (void)remove(path);
    }
    return bad ? -1 : 0;
}
