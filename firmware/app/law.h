/* law.h - the control law behind the app, as an ops interface.
 *
 * The app speaks the bus's raw units (iwip.dbc): the measured angle arrives
 * as SIM_Encoder.Theta1 (1e-8 rad) and the command leaves as
 * FW_MotorCmd.TorqueCmd (1e-8 N m). A law converts to its own arithmetic and
 * back, so the app, the message layer and the codec contain no floating
 * point, and the build chooses the arithmetic by linking one law file:
 *   law_f32.c  the float core (firmware/core/ctrl_f32)
 *   law_q31.c  the fixed-point core (firmware/core/ctrl_q31)
 * (in the style of Zephyr's driver API structs: a const ops table and an
 * instance pointer). All three calls are constant-time and never fail.
 * The law also converts its torque into the drive's command (a current, a
 * duty: firmware/core/act_f32.h), since that needs its arithmetic. */
#ifndef LAW_H
#define LAW_H

#include <stdint.h>

#include "../protocol/iwip_msg.h"

/* What the app gives the law each period, in the bus's raw units. */
typedef struct {
    int32_t theta;        /* SIM_Encoder.Theta1 [1e-8 rad] */
    int32_t wheel_speed;  /* SIM_MotorStatus.WheelSpeed [0.002 rad/s] */
    uint8_t theta_fresh;  /* 0: no usable sample this period (the law predicts) */
    uint8_t wheel_fresh;  /* 0: no motor status this period (the last one stands) */
} law_in_t;

/* What the law answers: the torque it wants (for the app's monitors) and the
 * command in the unit of the drive's mode. */
typedef struct {
    int32_t c2;           /* [1e-8 N m], saturated to int32; INT32_MIN: non-finite */
    int32_t cmd;          /* FW_MotorCmd value: TorqueCmd 1e-8 N m, CurrentCmd 1e-6 A or
                           * DutyCmd 1e-9, as `mode` says */
    uint8_t mode;         /* FW_MotorCmd.CmdMode: ACT_MODE_TORQUE, _CURRENT or _DUTY */
} law_out_t;

typedef struct law_ops {
    /* Restart at t = 0 from the first measured angle (1e-8 rad). */
    void (*reset)(void *self, int32_t theta);
    /* One period. */
    void (*step)(void *self, const law_in_t *in, law_out_t *out);
    /* Telemetry of the last step in raw FW_Tlm* units; returns 1 once the law
     * is past its warm-up (t > t0), else 0. */
    uint8_t (*telemetry)(const void *self, msg_tlm_t *t);
} law_ops_t;

typedef struct {
    const law_ops_t *ops;
    void *self;
} law_t;

#endif /* LAW_H */
