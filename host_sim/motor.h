/* motor.h - the wheel's motor, its drive and the wheel bearing, as the
 * simulator's truth (docs/plant.md "Motor and drive").
 *
 * DC motor (a brushless motor with block or sine commutation behaves the
 * same on average), SI units, Ke = Kt:
 *     L di/dt = v - R i - Kt w,    motor torque  Tm = Kt i
 * w is the wheel's speed relative to the body (the stator is on the body).
 * Bearing friction between wheel and body:
 *     Tf = tc tanh(w / w_s) + b w + cd w |w|
 * (Coulomb smoothed over w_s so that the integrator sees a continuous
 * right-hand side; viscous; quadratic air drag). The wheel gets Tm - Tf, the
 * body its reaction: in eq. (1) of the paper C2 = Tm - Tf.
 *
 * Quasi-static current. The electrical pole R/L (Maxon EC 45 flat:
 * L/R = 0.39 ms) is faster than the plant's sub-step (0.5 ms) and far faster
 * than the 5 ms control period, so the current is taken at its steady state
 * at every integrator stage (a singular perturbation of the L di/dt
 * equation): it converges with the sub-steps like the rest of the plant, and
 * tests/c/test_motor.c checks it against the full R-L model integrated with
 * a step 100 times shorter than L/R (the error is proportional to L).
 *
 * Drives, the command held over the control period:
 *   ideal    a torque source, C2 = command: the paper's plant, no friction,
 *            no limit (bit for bit the simulator before the motor model);
 *   current  a current (torque) mode drive, the maxon ESCON type: the
 *            command clamped to +-i_max, held while the supply allows it,
 *            |R i + Kt w| <= vbus; beyond, the full supply voltage and the
 *            current it can push (voltage limit);
 *   voltage  a PWM (duty) mode H-bridge: v = d vbus, |d| <= 1 with a
 *            sign-magnitude resolution of duty_bits; no current loop, so
 *            the current is what the voltage makes (the current limit is
 *            only flagged, as an over-current warning).
 * A drive that is off (no command, watchdog) leaves the motor open: i = 0.
 * The wheel's top speed is not a clamp: it is where the back-EMF eats the
 * supply, vbus / Kt (less the friction). */
#ifndef MOTOR_H
#define MOTOR_H

#include <stdint.h>

enum act_kind { ACT_IDEAL = 0, ACT_CURRENT = 1, ACT_VOLTAGE = 2 };

/* a current within 1 % of the limit counts as at the limit */
#define MOTOR_AT_LIMIT 0.99

typedef struct {
    double kt;        /* torque constant = back-EMF constant [N m/A = V s/rad] */
    double r;         /* terminal resistance [Ohm] */
    double l;         /* terminal inductance [H]: only L/R, for the quasi-static check */
    double vbus;      /* supply voltage [V] */
    double i_max;     /* drive current limit [A] */
    unsigned duty_bits; /* voltage mode: PWM resolution of |d| [bits], 0 = continuous */
    double tc;        /* Coulomb friction [N m] */
    double b;         /* viscous friction [N m s/rad] */
    double cd;        /* quadratic drag [N m s^2/rad^2] */
    double w_s;       /* speed over which the Coulomb term changes sign [rad/s] */
} motor_params_t;

/* What the drive does over one control period: its kind, whether it is on,
 * and its set-point (ideal: N m, current: A, voltage: the duty in [-1, 1]
 * after quantisation). */
typedef struct {
    enum act_kind kind;
    int on;
    double value;
} drive_cmd_t;

/* The motor at one instant. */
typedef struct {
    double i;         /* current [A] */
    double v;         /* terminal voltage [V] */
    double tm;        /* motor torque Kt i [N m] */
    double tf;        /* friction torque [N m] (the wheel gets tm - tf) */
    uint8_t i_limit;  /* |i| >= MOTOR_AT_LIMIT i_max: at the current limit (current mode: the
                       * drive clamped the command, or the command was the limit; voltage
                       * mode: an over-current warning) */
    uint8_t v_limit;  /* current mode: the supply could not hold the current */
} motor_out_t;

/* The motor at wheel speed w under cmd (ideal: tm = value, no friction). */
void motor_eval(const motor_params_t *m, const drive_cmd_t *cmd, double w, motor_out_t *o);

/* Quantise a duty request: clamp to [-1, 1] (*clipped = 1 if it had to be)
 * and round |d| to duty_bits. */
double motor_duty(const motor_params_t *m, double d, int *clipped);

/* Friction torque at w. */
double motor_friction(const motor_params_t *m, double w);

/* The limits a scenario's figures are measured against: the largest torque
 * the drive may give at standstill, Kt min(i_max, vbus/R) (a voltage-mode
 * drive could push the stall current vbus/R, but i_max is the motor's and
 * the driver's rating: the firmware must keep within it), and the no-load
 * speed at the supply voltage, vbus / Kt. Both +inf for the ideal drive. */
double motor_torque_limit(const motor_params_t *m, enum act_kind kind);
double motor_speed_limit(const motor_params_t *m, enum act_kind kind);

#endif /* MOTOR_H */
