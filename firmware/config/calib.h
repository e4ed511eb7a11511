/* calib.h - the firmware's calibration: every parameter the firmware owns,
 * defined once.
 *
 * CALIB_FIELDS is the one field list. From it come the struct below, the
 * defaults, the INI keys of a calibration file (calib_keys, loaded by
 * calib_ini.c with inih on the host), the C that gen_calib compiles into a
 * target image, the record in every run summary and the docs table
 * (docs/calibration.md, written by gen_calib --doc). Each value is stored as
 * written in the file, in the unit its key names; the conversions to the
 * cores' configurations (SI, raw bus units) are below, in one place.
 *
 * The calibration holds the firmware's *model* of the plant (inertia, mlg,
 * wheel inertia), never the plant's truth: the simulator has its own (a
 * scenario's [plant]), and the two differ whenever the model is wrong.
 * The model keys have no default: a calibration must say what plant it was
 * made for. Every other default is the paper tuning (docs/design.md).
 *
 * This header and calib.c are pure (no I/O); they use double and are built
 * for the host only (targets get gen_calib's output). */
#ifndef CALIB_H
#define CALIB_H

#include <stdbool.h>
#include <stdint.h>

#include "../app/app.h"
#include "../app/law_f32.h"
#include "../app/law_lqg_f32.h"
#include "../app/law_sta_f32.h"
#include "../app/law_q31.h"
#include "../core/ctrl_f32.h"
#include "ini_keys.h"

enum calib_law { CALIB_LAW_HOSM = 0, CALIB_LAW_LQG = 1, CALIB_LAW_STA = 2 };
enum calib_arith { CALIB_ARITH_FLOAT = 0, CALIB_ARITH_FIXED = 1 };
/* the drive's mode; + 1 is the bus's CmdMode (enum act_mode) */
enum calib_drive { CALIB_DRIVE_TORQUE = 0, CALIB_DRIVE_CURRENT = 1, CALIB_DRIVE_DUTY = 2 };

/* X(section, key, type, default, lo, hi, flags, names, unit, doc) (ini_keys.h)
 * type: REAL (double), UINT (unsigned), BOOL (bool), ENUM (int, index into names) */
#define CALIB_FIELDS(X)                                                                            \
    X(law, law, ENUM, CALIB_LAW_HOSM, 0, 0, 0, calib_law_names, "",                               \
      "control law: hosm = Levant's quasi-continuous 3-sliding controller on his differentiator; "  \
      "lqg = the LQR + Kalman yardstick ([lqg]); sta = the super-twisting yardstick ([sta]); "    \
      "lqg and sta: float, host only")                                                             \
    X(law, arithmetic, ENUM, CALIB_ARITH_FLOAT, 0, 0, 0, calib_arith_names, "",                   \
      "float: the float core (ctrl_f32); fixed: the fixed-point core (ctrl_q31)")                   \
    X(law, te_s, REAL, 0.005, 1e-4, 0.1, 0, NULL, "s",                                              \
      "control period: the firmware steps once per SYNC / timer tick of this period")               \
    X(model, inertia_kgm2, REAL, 0, 1e-7, 100, IK_REQUIRED, NULL, "kg m²",                         \
      "the model's I (pendulum + wheel about the pivot): C2 = -I u")                                \
    X(model, wheel_inertia_kgm2, REAL, 0, 1e-9, 100, IK_REQUIRED, NULL, "kg m²",                   \
      "the model's wheel inertia i2")                                                               \
    X(model, mlg_nm, REAL, 0, 1e-6, 1000, IK_REQUIRED, NULL, "N m",                                \
      "the model's m l g: the observer's term (mlg/I) sin(theta1)")                                \
    X(hosm, alpha, REAL, 900, -1e6, 1e6, 0, NULL, "rad/s³", "QC gain: u' = -alpha Psi")             \
    X(hosm, t0_s, REAL, 0.05, 0, 10, 0, NULL, "s", "u = 0 while t <= t0 (warm-up)")                 \
    X(hosm, diff_mode, ENUM, RED_MODE_OBSERVER, 0, 0, 0, calib_mode_names, "",                     \
      "plain: the paper's differentiator; observer: the model term fed in (docs/design.md)")        \
    X(hosm, L, REAL, 15, 1e-6, 1e7, 0, NULL, "",                                                   \
      "Lipschitz constant: bound of |zeta'| (observer) or |theta1'''| (plain)")                    \
    X(hosm, lambda0, REAL, 1.1, 1e-3, 100, 0, NULL, "", "Levant's gain lambda0")                    \
    X(hosm, lambda1, REAL, 1.5, 1e-3, 100, 0, NULL, "", "Levant's gain lambda1")                    \
    X(hosm, lambda2, REAL, 2.0, 1e-3, 100, 0, NULL, "", "Levant's gain lambda2")                    \
    X(hosm, eps, REAL, 1e-4, 0, 1, 0, NULL, "", "sign smoothing t/(|t| + eps); 0 = exact sign")    \
    X(hosm, diff_substeps, UINT, 4, 1, 1000, 0, NULL, "", "differentiator sub-steps per period")    \
    X(hosm, taylor, BOOL, true, 0, 0, 0, NULL, "", "Livne-Levant tau²/2 term in z0")               \
    X(hosm, diff_disc, ENUM, RED_DISC_EXPLICIT, 0, 0, 0, calib_disc_names, "",                     \
      "the differentiator's discretisation: explicit (Euler, sub-steps, eps) or implicit "          \
      "(backward Euler, exact set-valued sign: eps = 0, one step; docs/design.md)")                 \
    X(hosm, ctrl_disc, ENUM, 0, 0, 0, 0, calib_disc_names, "",                                     \
      "the QC law's step: explicit (u' = -alpha Psi at the estimate) or implicit (solved with "      \
      "sigma'' moving with u; alpha > 0)")                                                          \
    X(hosm, kappa, REAL, 1, 1e-3, 1e3, 0, NULL, "",                                                \
      "time scale of the QC law's manifold: Psi(s, s'/kappa, s''/kappa²); 1 = the paper")         \
    X(hosm, filter_order, UINT, 0, 0, 1, 0, NULL, "", "1 = Levant-Livne filtering differentiator") \
    X(hosm, c2_max_nm, REAL, 0, 0, 20, 0, NULL, "N m",                                             \
      "the law's torque clamp, also bounds the integrated u; 0 = none")                             \
    X(lqg, k_e, REAL, 0, -1e6, 1e6, 0, NULL, "N m/rad",                                          \
      "LQR gain on the angle error (tools/iwip_tools/lqg_design.py writes the [lqg] gains)")        \
    X(lqg, k_rate, REAL, 0, -1e6, 1e6, 0, NULL, "N m s/rad", "LQR gain on the rate error")          \
    X(lqg, k_wheel, REAL, 0, -1e6, 1e6, 0, NULL, "N m s/rad",                                     \
      "LQR gain on the wheel speed against the reference's own")                                   \
    X(lqg, kd, REAL, 1, 0, 2, 0, NULL, "", "share of the estimated disturbance cancelled")          \
    X(lqg, m_e_e, REAL, 0, -1e6, 1e6, 0, NULL, "", "Kalman gain: angle error from the angle")       \
    X(lqg, m_e_w, REAL, 0, -1e6, 1e6, 0, NULL, "rad s", "Kalman gain: angle error from the wheel") \
    X(lqg, m_rate_e, REAL, 0, -1e6, 1e6, 0, NULL, "1/s", "Kalman gain: rate from the angle")        \
    X(lqg, m_rate_w, REAL, 0, -1e6, 1e6, 0, NULL, "", "Kalman gain: rate from the wheel")           \
    X(lqg, m_wheel_e, REAL, 0, -1e6, 1e6, 0, NULL, "1/s", "Kalman gain: wheel from the angle")      \
    X(lqg, m_wheel_w, REAL, 0, -1e6, 1e6, 0, NULL, "", "Kalman gain: wheel from the wheel")         \
    X(lqg, m_dist_e, REAL, 0, -1e6, 1e6, 0, NULL, "1/s²", "Kalman gain: disturbance from the angle") \
    X(lqg, m_dist_w, REAL, 0, -1e6, 1e6, 0, NULL, "1/s", "Kalman gain: disturbance from the wheel") \
    X(sta, sta_c_per_s, REAL, 10, 0.01, 1000, 0, NULL, "1/s",                                        \
      "the sliding variable s = e' + c e (docs/design.md \"The super-twisting yardstick\")")       \
    X(sta, sta_k1, REAL, 10, 1e-6, 1e6, 0, NULL, "rad^½/s^3/2", "v = -k1 |s|^½ sign(s) + q")          \
    X(sta, sta_k2, REAL, 30, 1e-6, 1e6, 0, NULL, "rad/s³", "q' = -k2 sign(s)")                      \
    X(sta, sta_diff_L, REAL, 15, 1e-6, 1e7, 0, NULL, "rad/s²",                                         \
      "its first-order differentiator's bound on |e''| (Levant's gains 1.1, 1.5)")               \
    X(sta, sta_substeps, UINT, 4, 1, 1000, 0, NULL, "", "its differentiator steps per period")     \
    X(actuator, drive, ENUM, CALIB_DRIVE_TORQUE, 0, 0, 0, calib_drive_names, "",                   \
      "the command the drive takes: torque (an ideal drive, N m), current (a torque-mode drive: "   \
      "C2 / Kt), duty (a PWM drive: (R C2 / Kt + Kt w) / vbus)")                                    \
    X(actuator, kt_nm_per_a, REAL, 0, 0, 10, 0, NULL, "N m/A",                                     \
      "the model's torque constant (= back-EMF constant); current and duty only")                  \
    X(actuator, resistance_ohm, REAL, 0, 0, 1000, 0, NULL, "Ohm",                                  \
      "the model's terminal resistance; current and duty only")                                    \
    X(actuator, vbus_v, REAL, 0, 0, 1000, 0, NULL, "V", "the supply voltage; current and duty only") \
    X(actuator, current_max_a, REAL, 0, 0, 1000, 0, NULL, "A",                                     \
      "the current the law may ask (the drive's limit, or lower); current and duty only")          \
    X(actuator, friction_coulomb_nm, REAL, 0, 0, 1, 0, NULL, "N m",                                \
      "the model of the wheel bearing's Coulomb friction, compensated; 0 = none")                  \
    X(actuator, friction_viscous_nms, REAL, 0, 0, 0.001, 0, NULL, "N m s/rad",                     \
      "its viscous friction, compensated; 0 = none")                                                \
    X(actuator, friction_speed_rad_s, REAL, 1, 0.001, 100, 0, NULL, "rad/s",                       \
      "the Coulomb term changes sign over this speed (the wheel speed's resolution or more)")       \
    X(momentum, omega_n_rad_s, REAL, 0, 0, 10, 0, NULL, "rad/s",                                   \
      "the momentum loop's natural frequency: the lean that brings the wheel speed back to 0; "   \
      "0 = off (docs/design.md)")                                                                   \
    X(momentum, zeta, REAL, 1, 0.1, 10, 0, NULL, "", "its damping")                                \
    X(momentum, lean_max_deg, REAL, 5, 0, 30, 0, NULL, "deg", "the largest lean it may add")       \
    X(momentum, engage_rad_s, REAL, 0, 0, 4000, 0, NULL, "rad/s",                                  \
      "it engages when the wheel speed error first reaches this, and stays on; 0 = at once")       \
    X(momentum, filter_s, REAL, 1, 0, 100, 0, NULL, "s",                                           \
      "time constant of the filter on its proportional term; 0 = none")                            \
    X(reference, amplitude_deg, REAL, 5, 0, 30, 0, NULL, "deg", "sine amplitude")                   \
    X(reference, period_s, REAL, 3, 0.01, 1e4, 0, NULL, "s", "sine period")                         \
    X(reference, offset_deg, REAL, 0, -30, 30, 0, NULL, "deg", "constant offset")                   \
    X(reference, phase_deg, REAL, 0, -360, 360, 0, NULL, "deg", "sine phase")                       \
    X(reference, step_time_s, REAL, 0, 0, 3600, 0, NULL, "s", "time of the step")                   \
    X(reference, step_deg, REAL, 0, -30, 30, 0, NULL, "deg", "step height (0 = none)")              \
    X(app, enc_timeout_periods, UINT, 3, 1, 1000, 0, NULL, "periods",                                \
      "N: missing encoder periods bridged by prediction; N + 1 is the safe state")                  \
    X(app, enc_jump_max_rad, REAL, 0.05, 0, 3.14159, 0, NULL, "rad",                               \
      "largest change of the angle per period between accepted samples; 0 = no check")              \
    X(app, enc_theta_max_deg, REAL, 90, 0, 180, 0, NULL, "deg",                                    \
      "largest plausible |angle|; 0 = no check")                                                   \
    X(app, torque_max_nm, REAL, 0, 0, 20, 0, NULL, "N m",                                          \
      "the app's clamp of the command, unseen by the law (drive = current: as a current "          \
      "torque_max_nm / Kt, and never above current_max_a); 0 = none")                              \
    X(app, engage_deg, REAL, 0, 0, 90, 0, NULL, "deg",                                             \
      "the law engages (and a fault resets) only with |angle| <= this; 0 = at any angle")          \
    X(app, abort_deg, REAL, 0, 0, 180, 0, NULL, "deg",                                             \
      "|angle| beyond this is the safe state (EMCY 0x8611); 0 = off")                              \
    X(app, cmd_absurd_nm, REAL, 1, 0, 20, 0, NULL, "N m",                                          \
      "a law command above this is a law fault; 0 = only non-finite")                               \
    X(app, wheel_speed_max_rad_s, REAL, 0, 0, 16000, 0, NULL, "rad/s",                             \
      "|wheel speed| at which the app enters the safe state; 0 = off")                              \
    X(app, mot_timeout_periods, UINT, 10, 1, 1000, 0, NULL, "periods",                             \
      "M: periods without a motor status before the safe state (with the speed limit, a motor "    \
      "drive or the momentum loop)")                                                                \
    X(app, heartbeat_periods, UINT, 20, 1, 65535, 0, NULL, "periods", "heartbeat period")

typedef struct {
    CALIB_FIELDS(IK_MEMBER)
} calib_t;

enum {
#define CALIB_COUNT(sec, key, type, def, lo, hi, flags, names, unit, doc) CALIB_IDX_##key,
    CALIB_FIELDS(CALIB_COUNT)
#undef CALIB_COUNT
    CALIB_NKEYS
};

/* the names of the ENUM keys' values (the index is the value), NULL-terminated */
extern const char *const calib_law_names[4];
extern const char *const calib_arith_names[3];
extern const char *const calib_mode_names[3];
extern const char *const calib_disc_names[3];
extern const char *const calib_drive_names[4];
extern const ini_key_t calib_keys[CALIB_NKEYS];

/* The defaults of every key (the model keys 0: they are required). */
void calib_defaults(calib_t *c);

/* Bind c to a key table view (for ini_keys_load/set/write/doc); line[] has
 * CALIB_NKEYS slots. */
void calib_keys_bind(ini_keys_t *t, calib_t *c, int line[CALIB_NKEYS]);

/* Cross-key checks and what the cores accept: the float core's init, and with
 * arithmetic = fixed the fixed-point formats; the app's raw limits.
 * On error writes "ORIGIN: [section] key: problem" (or a core's verdict).
 * @retval 0  @retval -2 */
int calib_check(const calib_t *c, const char *origin, char err[INI_KEYS_ERR_LEN]);

/* The float core's configuration (SI units). */
void calib_ctrl_f32_cfg(const calib_t *c, ctrl_f32_cfg_t *out);

/* The app's configuration (raw bus units, rounded to nearest), with what it
 * announces on the bus (FW_CalibInfo: the CVN, the model, the amplitude). */
void calib_app_cfg(const calib_t *c, app_cfg_t *out);

/* A value in the 1e-12 raw unit of the bus's *Info signals (FW_CalibInfo,
 * SIM_PlantInfo), rounded. */
int64_t calib_info_raw(double x);

/* Storage for whichever core the calibration selects (the caller's, static). */
typedef struct {
    ctrl_f32_t f32;
    ctrl_q31_t q31;
    lqg_f32_t lqg;
    sta_f32_t sta;
} calib_law_storage_t;

/* The super-twisting yardstick's configuration (law = sta). */
void calib_sta_f32_cfg(const calib_t *c, sta_f32_cfg_t *out);

/* The LQG yardstick's configuration (law = lqg). */
void calib_lqg_f32_cfg(const calib_t *c, lqg_f32_cfg_t *out);

/* Initialise the core `arithmetic` names from the calibration and bind it to
 * *law. @retval IWIP_OK  @retval IWIP_EINVAL rejected (calib_check says why) */
int calib_law_bind(const calib_t *c, law_t *law, calib_law_storage_t *st);

/* Calibration verification number: CRC-32 (IEEE 802.3, as zlib) over the
 * values in field-list order, each as 8 little-endian bytes (IEEE-754
 * binary64 for reals, the integer otherwise). Identifies a calibration in a
 * record or on the bus (FW_CalibInfo) whatever the file's formatting. */
uint32_t calib_cvn(const calib_t *c);

#endif /* CALIB_H */
