/* app_emcy.c - EMCY: a fault's code and error register from the one fault
 * table (app_faults.h), the fault entry, and the FW_Emcy frame. */
#include "app_priv.h"

#include "../protocol/iwip_msg.h"

typedef struct {
    uint16_t flag;
    uint16_t code;
    uint8_t reg;
} emcy_entry_t;

/* a row of k[] from a row of the table */
#define APP_EMCY_ROW(name, bit, emcy, regbit, text) {APP_FAULT_BIT(bit), (emcy), (regbit)},

void app_emcy_lookup(uint16_t why, uint16_t *code, uint8_t *reg, uint16_t *cause)
{
    static const emcy_entry_t k[] = {APP_FAULT_TABLE(APP_EMCY_ROW)};
    *code = APP_EMCY_GENERIC; /* generic error: unreachable with a known flag */
    *reg = APP_EMCY_GENERIC_REG;
    *cause = why;
    /* backwards: the first flag of the table that is set wins */
    for (unsigned i = (sizeof k) / (sizeof k[0]); i > 0u; i--) {
        const unsigned j = i - 1u;
        if ((why & k[j].flag) != 0u) {
            *code = k[j].code;
            *reg = k[j].reg;
            *cause = k[j].flag;
        }
    }
}

/* Called only from WARMUP/RUN: latch; app_step then sends the EMCY and a
 * heartbeat "stopped" right after this step's (zero) command. */
void app_emcy_enter(app_t *a, uint16_t why)
{
    uint16_t code;
    uint16_t cause;
    uint8_t reg;
    app_emcy_lookup(why, &code, &reg, &cause);
    a->state = APP_FAULT;
    a->faults = why;
    a->fault_cause = cause;
    a->safe_state_step = (int64_t)a->n.steps - 1;
    a->n.fault_entries++;
}

void app_emcy_send(app_t *a)
{
    uint16_t code;
    uint16_t cause;
    uint8_t reg;
    can_frame_t f;
    app_emcy_lookup(a->faults, &code, &reg, &cause);
    msg_emcy_pack(&f, code, reg, a->faults, a->sync);
    app_send(a, &f);
}
