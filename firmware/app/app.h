/* app.h - the firmware application: the 5 ms step as an ISR body.
 *
 * Two entry points, both constant-time and non-blocking:
 *   app_rx(app, frame)  - called for every received frame (CAN RX ISR, or the
 *                         SIL main loop): validates and latches the latest
 *                         encoder and motor samples; returns APP_RX_SYNC for a
 *                         SYNC, so a lockstep scheduler can then call app_step;
 *   app_step(app)       - the control period (SysTick ISR, SYNC or timerfd):
 *                         runs the control law on the latest encoder sample and
 *                         sends one torque command plus the telemetry.
 *
 * Receive path of SIM_Encoder, in this order (each rejection counted once):
 *   DLC (bad_dlc) -> E2E CRC + alive counter (bad_crc, repeated, wrong_seq;
 *   lost counts accepted gaps; a wrong_seq frame's counter becomes the
 *   reference, so only a frame that follows it is accepted again: a sender
 *   with counters out of order keeps being refused) -> EncStatus bit0 (enc_invalid) -> |Theta1| <=
 *   enc_theta_max (enc_range) -> |Theta1 - last used| <= enc_jump_max * d,
 *   d = periods since the last sample a step used (at least 1: every frame of
 *   one period is held to one period's bound; a sample refused for its
 *   EncSync is not a reference) (enc_jump). In app_step the
 *   latched sample is usable only if its EncSync is within one period of the
 *   step's SYNC counter (off by one: used, enc_sync_skew; further:
 *   enc_sync_mismatch; not checked before the first SYNC).
 * A period without a usable sample is "missing" (the law predicts); more than
 * enc_timeout consecutive ones is a fault. A skewed sample (one period late)
 * is used: a constant skew is a transport delay of one period, which the
 * law tolerates (docs/safety.md, make faults' delay rows), and is counted.
 *
 * The control plane:
 *   SYNC: the counter must advance by 1..APP_SYNC_MAX_GAP on the last one
 *     accepted; any other (repeated, backwards, far ahead: a second SYNC
 *     source, a replay) is refused, is not a step, and in WARMUP/RUN is a
 *     SCHEDULE fault at the next step. A refused SYNC followed by its
 *     successor starts a new sequence, which is adopted (a restarted SYNC
 *     producer; the refusal was still a fault). A step without a SYNC since the last
 *     one (real time) advances the step's counter by itself (sync_missing);
 *     more than enc_timeout such steps in a row is a SCHEDULE fault.
 *   Own ids: FW_MotorCmd or FW_Heartbeat received means another node sends
 *     as this firmware (a second firmware on the bus): an ID_CLASH fault in
 *     WARMUP/RUN; INIT does not engage and FAULT does not reset until none
 *     has been seen for heartbeat_steps periods.
 *   TOOL_FwControl: E2E (CRC over data id 0x202, a repeated counter refused)
 *     and FwCtlSync at most APP_FWCTL_MAX_AGE periods behind the step's SYNC
 *     counter (or one ahead); else refused (fwctl_refused).
 *   app_watchdog(): the port's scheduler lost the schedule (no SYNC for its
 *     timeout in lockstep, or its own loop stalled): a SCHEDULE fault now.
 *
 * State machine:
 *   INIT --a usable encoder sample inside the engage angle (|Theta1| <=
 *        engage; and, when the law needs the drive, a fresh motor status in
 *        the calibration's mode)--> WARMUP --t > t0--> RUN
 *   WARMUP/RUN --more than enc_timeout periods without a usable sample-->
 *        FAULT (ENC_STALE, or ENC_INVALID if the last period's sample was
 *        rejected for its content)
 *   WARMUP/RUN --a usable sample beyond the abort angle--> FAULT (TILT)
 *   WARMUP/RUN --|wheel speed| >= wheel_speed_max (with wheel_speed_max > 0),
 *        or motor status older than mot_timeout periods (with wheel_speed_max
 *        > 0 or need_motor)--> FAULT
 *   WARMUP/RUN --a motor status in another mode than the calibration's-->
 *        FAULT (DRIVE_MODE)
 *   WARMUP/RUN --law command non-finite or |C2| > cmd_absurd--> FAULT (LAW)
 *   WARMUP/RUN --SYNC refused, SYNC missing, app_watchdog--> FAULT (SCHEDULE)
 *   WARMUP/RUN --a frame with the firmware's own id--> FAULT (ID_CLASH)
 *   FAULT --TOOL_FwControl FwCommand=1 in a period with a usable encoder
 *        sample inside the engage angle (and, with the motor monitored, a
 *        fresh in-limit motor status in the right mode)--> INIT --same
 *        step--> WARMUP (law restarted from that sample, u = 0 until t0
 *        again). A reset in any other case is refused (reset_rejected).
 * The bus state: each step reads the port's (can_port_get_state) into bus and
 * counts the entries into bus-off and error-passive (bus_off, bus_passive;
 * a state shorter than a period can be missed: the bxCAN driver counts every
 * edge in its own status). Bus-off is not a fault of its own: a controller in
 * bus-off neither sends nor receives, so the firmware's commands stop reaching
 * the drive (whose command timeout is its safety) and its encoder samples stop
 * arriving, which is ENC_STALE after enc_timeout periods; a bus-off shorter
 * than that (automatic recovery takes 128 x 11 recessive bits, 1.4 ms at
 * 1 Mbit/s) costs at most the frames of a period or two, which the monitors
 * already bound, and latching FAULT for it would stop a pendulum that the law
 * still holds. An EMCY in bus-off would not be sent anyway (tx_errors).
 * Error-passive and error-warning are counted and reported, not acted on
 * (CANopenNode's CO_EM_CAN_BUS_WARNING / CAN_TX_BUS_PASSIVE are warnings too).
 * In INIT and FAULT the command is drive off (CmdMode 0, no value). Entering
 * FAULT sends one FW_Emcy (code per cause, below) and at once a heartbeat
 * NMT stopped (then every heartbeat_steps). Each periodic heartbeat is
 * followed by one FW_CalibInfo entry (cfg.info, entries in turn). */
#ifndef APP_H
#define APP_H

#include <stdint.h>

#include "../hal/can_port.h"
#include "../protocol/e2e.h"
#include "app_faults.h"
#include "law.h"

enum app_state { APP_INIT = 0, APP_WARMUP = 1, APP_RUN = 2, APP_FAULT = 3 };

enum app_rx_kind {
    APP_RX_SYNC = 1,
    APP_RX_ENCODER,   /* an E2E-valid encoder frame (its content may still be rejected) */
    APP_RX_MOTOR,
    APP_RX_CONTROL,
    APP_RX_OTHER,     /* a valid id of the bus that the firmware does not consume */
    APP_RX_UNKNOWN,   /* an id not in the DBC */
    APP_RX_BAD        /* wrong DLC or failed E2E check */
};

/* Fault flags (TlmFaults, EmcyFaultFlags, 16 bits): why the firmware left RUN.
 * One table, app_faults.h, gives each its bit, EMCY error code (CiA 301 /
 * CiA 402 numbering), error register and description; if several are
 * detected in the same step, the EMCY carries the code of the first in that
 * table and all flags. APP_FAULT_ENC_STALE = 1 << 0 ... APP_FAULT_ID_CLASH =
 * 1 << 9. */
#define APP_FAULT_ENUM(name, bit, emcy, reg, text) APP_FAULT_##name = APP_FAULT_BIT(bit),
enum { APP_FAULT_TABLE(APP_FAULT_ENUM) };

/* The EMCY of the flag set why: its error code and register, and the flag
 * that gives them (the first of app_faults.h's table that is set; a set with
 * none: APP_EMCY_GENERIC, APP_EMCY_GENERIC_REG, *cause = why). */
void app_emcy_lookup(uint16_t why, uint16_t *code, uint8_t *reg, uint16_t *cause);

/* A SYNC may advance by at most this much on the last one accepted (lost
 * SYNC frames); TOOL_FwControl's FwCtlSync may be this many periods old. */
#define APP_SYNC_MAX_GAP 16u
#define APP_FWCTL_MAX_AGE 200u

/* The frames for the firmware in one period, at most (the plant node sends 3,
 * the tools a few): beyond it the period is a BUS_FLOOD, and a port's receive
 * loop stops draining after this many so that the step and the safety monitor
 * run every period whatever the bus does. */
#define APP_RX_MAX_PER_PERIOD 64u

/* What the firmware says of its calibration on the bus (FW_CalibInfo, one
 * entry per heartbeat period, in turn): its CVN and its model, in the DBC's
 * raw units of 1e-12 (N m, kg m^2, kg m^2, rad). A log then says which
 * calibration made it (docs/calibration.md). */
typedef struct {
    uint32_t cvn;
    int64_t mlg;
    int64_t inertia;
    int64_t wheel_inertia;
    int64_t amplitude;
} app_calib_info_t;

/* The app's numbers: plain data, so a target can have it generated as a const
 * (gen_calib from a calibration file, firmware/config); the values and their
 * reasons are the calibration's [app] keys (docs/calibration.md). */
typedef struct {
    uint16_t enc_timeout;     /* N: consecutive periods without a usable encoder sample
                               * that the law bridges by prediction; N + 1 is a fault (3) */
    uint16_t heartbeat_steps; /* heartbeat period in steps (20 = 100 ms) */
    uint32_t enc_jump_max;    /* largest |Theta1| change per period between accepted
                               * samples [1e-8 rad], times the periods since the last
                               * one; 0 = no check (5000000 = 0.05 rad, README) */
    uint32_t enc_theta_max;   /* largest plausible |Theta1| [1e-8 rad]; 0 = no check
                               * (157079633 = pi/2: beyond it the pendulum has fallen) */
    uint32_t cmd_max_raw;     /* app clamp of |command| in the mode's raw unit (TorqueCmd
                               * 1e-8 N m, CurrentCmd 1e-6 A, DutyCmd 1e-9); 0 = none
                               * beyond the law's own limits */
    uint32_t cmd_absurd_raw;  /* |law command| above this is a LAW fault [1e-8 N m];
                               * 0 = only a non-finite/int32-saturated one (1e8 = 1 N m) */
    uint32_t wheel_speed_max; /* |WheelSpeed| limit [0.002 rad/s], trips at >=; 0 = off (0) */
    uint16_t mot_timeout;     /* M: periods without a valid SIM_MotorStatus before
                               * MOTOR_STALE, with wheel_speed_max > 0 or need_motor (10) */
    uint8_t cmd_mode;         /* the drive's mode, FW_MotorCmd.CmdMode = the
                               * SIM_MotorStatus.DriveMode it must report (1 torque) */
    uint8_t need_motor;       /* the law uses the wheel speed (a motor drive mode or the
                               * momentum loop): the motor status is monitored */
    uint32_t engage_raw;      /* |Theta1| to engage or reset [1e-8 rad]; 0 = any */
    uint32_t abort_raw;       /* |Theta1| beyond this is a TILT fault [1e-8 rad]; 0 = off */
    app_calib_info_t info;    /* announced on the bus, not used by the loop */
} app_cfg_t;

typedef struct {
    uint32_t sync;      /* SYNC frames (accepted or not) */
    uint32_t encoder;   /* E2E-valid encoder frames */
    uint32_t motor;     /* E2E-valid motor status frames */
    uint32_t control;   /* TOOL_FwControl accepted */
    uint32_t other;     /* DBC ids the firmware does not consume */
    uint32_t unknown;   /* ids not in the DBC */
    uint32_t bad_dlc;
    uint32_t bad_crc;
    uint32_t repeated;
    uint32_t lost;      /* counter gaps accepted */
    uint32_t wrong_seq;
    uint32_t steps;
    uint32_t tx_errors;
    /* encoder content and timing (see the receive path above) */
    uint32_t enc_invalid;       /* EncStatus bit0 = 0 */
    uint32_t enc_range;         /* |Theta1| > enc_theta_max */
    uint32_t enc_jump;          /* jump beyond enc_jump_max * d */
    uint32_t enc_sync_mismatch; /* latched sample's EncSync > 1 period off the step's SYNC */
    uint32_t enc_sync_skew;     /* ... exactly 1 period off: used */
    uint32_t enc_missing;       /* WARMUP/RUN periods without a usable sample */
    uint32_t enc_stale;         /* current run of periods without a usable sample */
    uint32_t enc_stale_max;     /* longest such run seen in WARMUP/RUN */
    uint32_t mot_stale_max;     /* longest run without a valid motor status (WARMUP/RUN) */
    uint32_t torque_clamped;    /* periods in which cmd_max_raw limited the command */
    uint32_t engage_wait;       /* INIT periods with a usable sample outside the engage angle */
    uint32_t mode_mismatch;     /* motor status frames in another mode than cmd_mode */
    uint32_t fault_entries;     /* transitions into FAULT */
    uint32_t resets;            /* FwCommand=1 in FAULT: accepted */
    uint32_t reset_rejected;    /* ... refused (the causes have not cleared) */
    uint32_t rx_flood;          /* periods with more than APP_RX_MAX_PER_PERIOD frames
                                 * (two in a row are a BUS_FLOOD fault) */
    uint32_t sync_bad;          /* SYNCs refused: repeated, backwards or too far ahead */
    uint32_t sync_missing;      /* steps without a SYNC since the last (after the first) */
    uint32_t id_clash;          /* frames received with the firmware's own ids */
    uint32_t fwctl_refused;     /* TOOL_FwControl refused: E2E or stale FwCtlSync */
    uint32_t watchdog;          /* app_watchdog calls */
#if IWIP_BUS_STATE
    uint32_t bus_off;           /* steps that found the port newly in bus-off */
    uint32_t bus_passive;       /* ... newly error-passive */
#endif
} app_counters_t;

typedef struct {
    app_cfg_t cfg;
    law_t law;
    can_port_t port;
    enum app_state state;
    uint16_t faults;
    uint16_t sync;             /* the step's SYNC counter: the last SYNC, advanced by the
                                * steps without one (own step count before any SYNC) */
    uint16_t sync_rx;          /* the last SYNC accepted */
    uint16_t sync_cand;        /* the last SYNC refused (a new sequence if its successor follows) */
    uint8_t sync_cand_ok;
    uint8_t sync_fresh;        /* a SYNC was accepted since the last step */
    uint8_t sync_refused;      /* a SYNC was refused since the last step */
    uint16_t sync_age;         /* steps since the last SYNC */
    uint8_t watchdog;          /* app_watchdog asked for this step */
    uint16_t clash_age;        /* steps since the last frame with an own id (UINT16_MAX never) */
    uint8_t clash;             /* such a frame arrived since the last step */
    uint32_t rx_period;        /* frames through app_rx since the last step */
    uint8_t flood_prev;        /* the last step's period had more than APP_RX_MAX_PER_PERIOD */
    uint8_t have_sync;
    int32_t enc_theta;         /* latest encoder sample that passed the rx checks [1e-8 rad] */
    uint16_t enc_sync;         /* its EncSync */
    uint8_t enc_fresh;         /* such a sample arrived since the last step */
    uint8_t enc_bad_content;   /* an E2E-valid sample was rejected for content since the last step */
    uint8_t have_ref;          /* a reference sample for the jump check exists */
    int32_t ref_theta;         /* the last sample a step used [1e-8 rad] */
    uint32_t ref_step;         /* n.steps of that step */
    uint16_t enc_age;          /* steps since the last usable sample */
    int32_t wheel_speed;       /* latest motor status [0.002 rad/s] */
    int16_t current;           /* [1e-3 A] */
    uint8_t motor_bits;
    uint8_t drive_mode;        /* its DriveMode */
    uint8_t have_motor;        /* a motor status was received */
    uint8_t mot_fresh;         /* a valid motor status arrived since the last step */
    uint16_t mot_age;          /* steps since the last valid motor status */
    e2e_rx_t enc_e2e;
    e2e_rx_t mot_e2e;
    e2e_rx_t ctl_e2e;
    uint8_t cmd_alive;
    uint8_t reset_request;
    uint32_t hb_count;
    uint8_t info_index;        /* the FW_CalibInfo entry sent with the next heartbeat */
    int64_t safe_state_step;   /* 0-based step index of the last FAULT entry; -1 never */
    uint16_t fault_cause;      /* the flag that caused it (0 never); kept across a reset */
    app_counters_t n;
#if IWIP_BUS_STATE
    can_port_bus_t bus;        /* the port's bus state at the last step (can_port_get_state;
                                * error-active with a port that does not know it) */
#endif
} app_t;

/* Start the app with its configuration, a bound control law (law_f32_init,
 * law_q31_init, ...) and its CAN port; sends the boot-up heartbeat.
 * @retval IWIP_OK  @retval IWIP_EINVAL the law has no ops, enc_timeout 0,
 * heartbeat_steps 0, mot_timeout 0 with the motor monitored, cmd_mode not 1..3,
 * cmd_max_raw > INT32_MAX, or engage_raw > abort_raw with both set. */
int app_init(app_t *a, const app_cfg_t *cfg, law_t law, can_port_t port);
enum app_rx_kind app_rx(app_t *a, const can_frame_t *f);
void app_step(app_t *a);
/* The port's scheduler lost the schedule (lockstep: no SYNC for its timeout;
 * any mode: its own loop stalled beyond it): one step now that enters FAULT
 * (SCHEDULE) from WARMUP/RUN and sends the drive-off command and the EMCY. */
void app_watchdog(app_t *a);
/* Drain the port through app_rx; returns the number of SYNCs seen. */
unsigned app_poll(app_t *a);
/* The ids the firmware consumes (for kernel/hardware filters). */
unsigned app_rx_ids(const uint32_t **ids);

#endif /* APP_H */
