/* app_faults.h - the one table of the firmware's faults: flag bit, EMCY code,
 * error register and description, from which app.h's APP_FAULT_* flags and
 * app_emcy.c's code lookup are made (an X-macro list: tools/lint/DEVIATIONS.md D16).
 *
 * IWIP_FAULT(NAME, bit, emcy_code, error_register, "description")
 *   NAME            APP_FAULT_<NAME>, the flag 1 << bit in TlmFaults and
 *                   EmcyFaultFlags (16 bits)
 *   emcy_code       FW_Emcy.EmcyErrorCode (CiA 301 / CiA 402 numbering)
 *   error_register  FW_Emcy.EmcyErrorRegister (CiA 301 object 0x1001 bits:
 *                   0 generic 0x01, 4 communication 0x10, 5 device profile 0x20)
 * If several are detected in the same step, the EMCY carries the code of the
 * first in this list and all flags; a flag not in it gives 0x1000 (generic),
 * register 0x01. The rows are in priority order, and so are the bits. */
#ifndef APP_FAULTS_H
#define APP_FAULTS_H

#include <stdint.h>

#define APP_FAULT_TABLE(IWIP_FAULT)                                                              \
    IWIP_FAULT(ENC_STALE, 0, 0x8100u, 0x11u,                                                    \
               "no usable encoder sample (nothing, E2E, EncSync): communication, generic")     \
    IWIP_FAULT(ENC_INVALID, 1, 0x7300u, 0x21u,                                                  \
               "encoder samples arrive but are implausible: sensor (CiA 402)")                  \
    IWIP_FAULT(WHEEL_SPEED, 2, 0x8400u, 0x21u,                                                  \
               "|WheelSpeed| >= wheel_speed_max: velocity/speed monitoring (CiA 402)")          \
    IWIP_FAULT(MOTOR_STALE, 3, 0x8250u, 0x11u,                                                  \
               "no valid SIM_MotorStatus for > mot_timeout periods: RPDO timeout (CiA 301)")    \
    IWIP_FAULT(LAW, 4, 0x6100u, 0x01u,                                                          \
               "law command non-finite, absurd or in another mode: internal software")          \
    IWIP_FAULT(TILT, 5, 0x8611u, 0x21u,                                                         \
               "|Theta1| beyond the abort angle: following error (CiA 402)")                    \
    IWIP_FAULT(DRIVE_MODE, 6, 0x6320u, 0x21u,                                                   \
               "the drive reports another mode than the calibration's: parameter error")       \
    IWIP_FAULT(BUS_FLOOD, 7, 0x8110u, 0x11u,                                                    \
               "more than APP_RX_MAX_PER_PERIOD frames in two periods in a row: CAN overrun")  \
    IWIP_FAULT(SCHEDULE, 8, 0x8200u, 0x11u,                                                     \
               "a SYNC refused, SYNCs missing, or the port's watchdog: protocol error (301)")  \
    IWIP_FAULT(ID_CLASH, 9, 0x8150u, 0x11u,                                                     \
               "another node sends the firmware's own ids: CAN-ID collision (CiA 301)")

/* a flag from its bit (a 16-bit operand: bits 8..15 are in its range) */
#define APP_FAULT_BIT(bit) ((uint16_t)((uint16_t)1u << (bit)))

/* the EMCY of a flag set that no row names */
#define APP_EMCY_GENERIC 0x1000u
#define APP_EMCY_GENERIC_REG 0x01u

#endif /* APP_FAULTS_H */
