/* app_sm.c - the state machine of one period (app.h "State machine"): the
 * schedule, this period's inputs, reset and engagement, the monitors and the
 * law; the frames are app.c's. */
#include "app_priv.h"

static uint16_t age_inc(uint16_t age)
{
    /* cppcheck-suppress misra-c2012-12.1 ; D13: FP, parenthesised (DEVIATIONS.md) */
    return (uint16_t)((age < UINT16_MAX) ? (age + 1u) : UINT16_MAX);
}

/* What one period brought, for the step's decisions (all 0/1). */
typedef struct {
    uint8_t sched;       /* SYNC refused or missing too long, or the watchdog */
    uint8_t alone;       /* no frame with an own id for a heartbeat period */
    uint8_t flood;       /* the second flooded period in a row */
    uint8_t usable;      /* an encoder sample this step may use */
    uint8_t bad_content; /* an E2E-valid sample was refused for its content */
    uint8_t mot_fresh;   /* a valid motor status arrived */
    uint8_t mot_stale;
    uint8_t overspeed;
    uint8_t wrong_mode;
    uint8_t in_engage;   /* a usable sample inside the engage angle */
    uint8_t drive_ok;    /* the drive is ready for the law */
} period_t;

/* The step's SYNC counter and the control plane's flags; counts the step. */
static void step_schedule(app_t *a, period_t *p)
{
    if (a->have_sync == 0u) {
        a->sync = (uint16_t)a->n.steps; /* free-running: own step count */
    } else if (a->sync_fresh == 0u) {
        a->sync++; /* a step without its SYNC (real time): the count goes on */
        a->n.sync_missing++;
        a->sync_age = age_inc(a->sync_age);
    } else {
        a->sync_age = 0u;
    }
    /* SYNC out of schedule, missing, or the port's watchdog */
    p->sched = ((a->sync_refused != 0u) || (a->watchdog != 0u) ||
                (a->sync_age > a->cfg.enc_timeout)) ? 1u : 0u;
    a->sync_fresh = 0u;
    a->sync_refused = 0u;
    a->watchdog = 0u;
    a->clash_age = (a->clash != 0u) ? 0u : age_inc(a->clash_age);
    a->clash = 0u;
    p->alone = (a->clash_age >= a->cfg.heartbeat_steps) ? 1u : 0u;
    a->n.steps++;
    /* a flood is two flooded periods in a row: one late step of a stalled loop
     * catches up a backlog of several periods' frames once */
    const uint8_t flooded = (a->rx_period > APP_RX_MAX_PER_PERIOD) ? 1u : 0u;
    a->rx_period = 0u;
    p->flood = ((flooded != 0u) && (a->flood_prev != 0u)) ? 1u : 0u;
    a->flood_prev = flooded;
    if (flooded != 0u) {
        a->n.rx_flood++;
    }
}

/* This period's encoder and motor inputs. EncSync within one period of the
 * step's SYNC counter: in real time a sample and its SYNC can straddle the
 * firmware's tick (the encoder frame of k+1 in, SYNC k+1 not yet), and a
 * lockstep sample delayed past its own SYNC is one period late; both are used
 * and counted (enc_sync_skew). Further off: not y_k, rejected
 * (enc_sync_mismatch), the law predicts. */
static void step_inputs(app_t *a, period_t *p)
{
    const app_cfg_t *cfg = &a->cfg;
    const uint16_t skew = (uint16_t)(a->sync - a->enc_sync);
    const uint8_t near = ((skew == 0u) || (skew == 1u) || (skew == 0xFFFFu)) ? 1u : 0u;
    const uint8_t sync_ok = ((a->have_sync == 0u) || (near != 0u)) ? 1u : 0u;
    if ((a->enc_fresh != 0u) && (sync_ok == 0u)) {
        a->n.enc_sync_mismatch++;
    } else if ((a->enc_fresh != 0u) && (a->have_sync != 0u) && (skew != 0u)) {
        a->n.enc_sync_skew++;
    } else {
        /* on time, or no sample: nothing to count */
    }
    p->usable = ((a->enc_fresh != 0u) && (sync_ok != 0u)) ? 1u : 0u;
    if (p->usable != 0u) {
        a->ref_theta = a->enc_theta;
        a->ref_step = a->n.steps;
        a->have_ref = 1u;
    }
    p->mot_fresh = a->mot_fresh;
    p->bad_content = a->enc_bad_content;
    a->enc_fresh = 0u;
    a->enc_bad_content = 0u;
    a->enc_age = (p->usable != 0u) ? 0u : age_inc(a->enc_age);
    a->mot_age = (a->mot_fresh != 0u) ? 0u : age_inc(a->mot_age);
    a->mot_fresh = 0u;
    const uint8_t speed_on = (cfg->wheel_speed_max > 0u) ? 1u : 0u;
    const uint8_t monitored = ((speed_on != 0u) || (cfg->need_motor != 0u)) ? 1u : 0u;
    p->mot_stale = ((monitored != 0u) && (a->mot_age > cfg->mot_timeout)) ? 1u : 0u;
    p->overspeed =
        ((speed_on != 0u) && (app_uabs32(a->wheel_speed) >= cfg->wheel_speed_max)) ? 1u : 0u;
    p->wrong_mode = ((a->have_motor != 0u) && (a->drive_mode != cfg->cmd_mode)) ? 1u : 0u;
    p->in_engage = ((p->usable != 0u) && ((cfg->engage_raw == 0u) ||
                                          (app_uabs32(a->enc_theta) <= cfg->engage_raw))) ? 1u : 0u;
    /* the drive is ready for the law: fresh, in its mode (when the law needs it) */
    p->drive_ok = ((p->wrong_mode == 0u) &&
                   ((cfg->need_motor == 0u) || (p->mot_fresh != 0u))) ? 1u : 0u;
}

/* A reset (only in FAULT, only once the causes have cleared), then INIT's
 * engagement on a usable sample. */
static void step_reset_engage(app_t *a, const period_t *p)
{
    const law_t *law = &a->law;
    if ((a->state == APP_FAULT) && (a->reset_request != 0u)) {
        if ((p->in_engage != 0u) && (p->drive_ok != 0u) && (p->mot_stale == 0u) &&
            (p->overspeed == 0u) && (p->alone != 0u)) {
            a->state = APP_INIT;
            a->faults = 0u;
            a->n.resets++;
        } else {
            a->n.reset_rejected++;
        }
    }
    a->reset_request = 0u;
    if ((a->state == APP_INIT) && (p->usable != 0u)) {
        if ((p->in_engage != 0u) && (p->drive_ok != 0u) && (p->alone != 0u)) {
            law->ops->reset(law->self, a->enc_theta);
            a->state = APP_WARMUP;
        } else if (p->in_engage == 0u) {
            a->n.engage_wait++;
        } else {
            /* the drive is not ready: wait for it */
        }
    }
}

/* The monitors of the running loop (WARMUP/RUN); returns 1 if FAULT was
 * entered. */
static uint8_t step_monitors(app_t *a, const period_t *p)
{
    const app_cfg_t *cfg = &a->cfg;
    uint8_t entered = 0u;
    if ((a->state == APP_WARMUP) || (a->state == APP_RUN)) {
        a->n.enc_stale = a->enc_age;
        if (p->usable == 0u) {
            a->n.enc_missing++;
        }
        if (a->enc_age > a->n.enc_stale_max) {
            a->n.enc_stale_max = a->enc_age;
        }
        if (a->mot_age > a->n.mot_stale_max) {
            a->n.mot_stale_max = a->mot_age;
        }
        uint16_t why = 0u;
        if (a->enc_age > cfg->enc_timeout) {
            why |= (p->bad_content != 0u) ? APP_FAULT_ENC_INVALID : APP_FAULT_ENC_STALE;
        }
        why |= (p->overspeed != 0u) ? APP_FAULT_WHEEL_SPEED : 0u;
        why |= (p->mot_stale != 0u) ? APP_FAULT_MOTOR_STALE : 0u;
        why |= (p->wrong_mode != 0u) ? APP_FAULT_DRIVE_MODE : 0u;
        why |= (p->flood != 0u) ? APP_FAULT_BUS_FLOOD : 0u;
        why |= (p->sched != 0u) ? APP_FAULT_SCHEDULE : 0u;
        why |= (a->clash_age == 0u) ? APP_FAULT_ID_CLASH : 0u;
        if ((p->usable != 0u) && (cfg->abort_raw > 0u) &&
            (app_uabs32(a->enc_theta) > cfg->abort_raw)) {
            why |= APP_FAULT_TILT;
        }
        if (why != 0u) {
            app_emcy_enter(a, why);
            entered = 1u;
        }
    }
    return entered;
}

/* The law's step (WARMUP/RUN) into *cmd / *mode, its own sanity check (a LAW
 * fault: *entered) and the app's clamp; returns 1 if the law ran. */
static uint8_t step_law(app_t *a, const period_t *p, int32_t *cmd, uint8_t *mode,
                        uint8_t *entered)
{
    const app_cfg_t *cfg = &a->cfg;
    const law_t *law = &a->law;
    uint8_t running = 0u;
    if ((a->state == APP_WARMUP) || (a->state == APP_RUN)) {
        /* a missing sample (age 1..enc_timeout) is a pure prediction */
        const law_in_t in = {a->enc_theta, a->wheel_speed, p->usable, p->mot_fresh};
        law_out_t out;
        law->ops->step(law->self, &in, &out);
        running = 1u;
        *mode = out.mode;
        *cmd = out.cmd;
        /* law_f32 returns INT32_MIN for a non-finite command; both extremes
         * also mean |C2| >= 21.47 N m, the int32 saturation of the law; a law
         * that commands another mode than the calibration's is broken */
        if ((out.c2 == INT32_MIN) || (out.c2 == INT32_MAX) || (out.mode != cfg->cmd_mode) ||
            ((cfg->cmd_absurd_raw > 0u) && (app_uabs32(out.c2) > cfg->cmd_absurd_raw))) {
            app_emcy_enter(a, APP_FAULT_LAW);
            *entered = 1u;
            *cmd = 0;
            *mode = 0u;
            running = 0u;
        } else if ((cfg->cmd_max_raw > 0u) && (app_uabs32(*cmd) > cfg->cmd_max_raw)) {
            *cmd = (*cmd < 0) ? -(int32_t)cfg->cmd_max_raw : (int32_t)cfg->cmd_max_raw;
            a->n.torque_clamped++;
        } else {
            /* within the limits */
        }
    }
    return running;
}

uint8_t app_sm_step(app_t *a, int32_t *cmd, uint8_t *mode, msg_tlm_t *tlm)
{
    period_t p;
    step_schedule(a, &p);
    step_inputs(a, &p);
    step_reset_engage(a, &p);
    uint8_t entered = step_monitors(a, &p);
    const uint8_t running = step_law(a, &p, cmd, mode, &entered);
    /* telemetry of the last step the law took (in INIT/FAULT: the last one before) */
    const uint8_t past_t0 = a->law.ops->telemetry(a->law.self, tlm);
    if (running != 0u) {
        a->state = (past_t0 != 0u) ? APP_RUN : APP_WARMUP;
    }
    return entered;
}
