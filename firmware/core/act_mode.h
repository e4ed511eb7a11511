/* act_mode.h - the drive's modes, shared by the float (act_f32.h) and the
 * fixed-point (act_q31.h) actuator models; no code, no float: the q31 build
 * includes this, not act_f32.h. */
#ifndef ACT_MODE_H
#define ACT_MODE_H

/* The drive's modes, numbered as FW_MotorCmd.CmdMode and
 * SIM_MotorStatus.DriveMode (iwip.dbc). */
enum act_mode { ACT_MODE_TORQUE = 1, ACT_MODE_CURRENT = 2, ACT_MODE_DUTY = 3 };

#endif /* ACT_MODE_H */
