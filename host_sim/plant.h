/* plant.h - inertia wheel inverted pendulum (IWIP) plant, eq. (1)/(2) of
 * Zayane-Aissa et al. (2015), integrated with classical RK4 at fixed sub-steps.
 *
 *   (I + i2) th1'' + i2 th2'' - mlg sin th1 = C1
 *   i2 (th1'' + th2'') = C2
 * i.e. th1'' = (mlg sin th1 + C1 - C2) / I,  th2'' = C2 / i2 - th1''.
 *
 * C2 (motor torque) is held over the control period (zero-order hold); C1
 * (perturbation) is evaluated at every RK4 stage time. Double precision: the
 * plant is the reference, not the thing under test. */
#ifndef PLANT_H
#define PLANT_H

#include <stdbool.h>

#include "motor.h"

/* Physical parameters with their provenance. */
typedef struct {
    const char *name;     /* "A", "B", or "custom" */
    const char *source;   /* where the numbers come from */
    double inertia;       /* I  : whole system about the pivot [kg m^2] */
    double wheel_inertia; /* i2 : wheel [kg m^2] */
    double mlg;           /* (m l) g [N m] */
    motor_params_t motor; /* the wheel's motor, drive and bearing (motor.h) */
    const char *motor_source;
} plant_params_t;

/* Look up a named set ("A" or "B"); returns NULL if unknown. */
const plant_params_t *plant_params_find(const char *name);

typedef struct {
    double th1, th1d;  /* pendulum angle [rad], rate [rad/s] */
    double th2, th2d;  /* wheel angle [rad], wheel speed [rad/s] (relative to the body) */
} plant_state_t;

/* Perturbation torque C1(t) [N m]: a tagged union of the paper's profiles. */
enum pert_kind { PERT_NONE = 0, PERT_CONSTANT, PERT_STEP, PERT_SINE };

typedef struct {
    enum pert_kind kind;
    double value;      /* constant value, or step height [N m] */
    double start;      /* constant: active from; step: step time [s] */
    double amplitude;  /* sine [N m] */
    double freq;       /* sine [Hz] */
    double phase;      /* sine [rad] */
    double offset;     /* sine offset [N m] */
} pert_t;

double pert_eval(const pert_t *p, double t);

/* State derivative for a given C1, C2. */
void plant_deriv(const plant_params_t *p, const plant_state_t *x, double c1, double c2,
                 plant_state_t *dx);

/* Integrate from t over one period T in n RK4 sub-steps, C2 held, C1(t) from
 * `pert` plus the constant `c1_extra` (bus-injected, held). */
void plant_step(const plant_params_t *p, plant_state_t *x, double t, double T, unsigned n,
                const pert_t *pert, double c1_extra, double c2);

/* What a driven step measured (plant_step_drive), SI units. The energies
 * are integrated by the same RK4 stages as the state, so that the balance
 *   e_in = (E(end) - E(start)) + e_cu + e_fr - w_c1,
 *   E = I th1'^2 / 2 + i2 (th1' + th2')^2 / 2 + mlg cos th1
 * holds to the integrator's accuracy (tests/c/test_motor.c). They
 * accumulate over calls; the rest describes the last call. */
typedef struct {
    double e_in;      /* electrical energy drawn, integral of v i [J] */
    double e_cu;      /* copper loss, integral of R i^2 [J] */
    double e_fr;      /* friction loss, integral of Tf th2' [J] */
    double w_c1;      /* work of the perturbation, integral of C1 th1' [J] */
    double sat_time;  /* sub-step time at the current or voltage limit [s] */
    /* the last call */
    double max_abs_i, max_abs_tm; /* over its sub-step ends [A], [N m] */
    double c2_mean;   /* mean net torque on the wheel (Tm - Tf) [N m] */
    motor_out_t end;  /* the motor at its end */
    uint8_t i_limit, v_limit;     /* a sub-step was at the current / voltage limit */
} drive_acc_t;

/* plant_step driven by a motor (s->motor, motor.h) under cmd, held over the
 * period: the current is quasi-static, evaluated at every RK4 stage from the
 * stage's wheel speed. The ideal drive is plant_step with C2 = the command
 * (exactly). acc may not be NULL. */
void plant_step_drive(const plant_params_t *p, plant_state_t *x, double t, double T, unsigned n,
                      const pert_t *pert, double c1_extra, const drive_cmd_t *cmd,
                      drive_acc_t *acc);

/* The mechanical energy E above [J]. */
double plant_energy(const plant_params_t *p, const plant_state_t *x);

/* Total angular momentum about the pivot: (I + i2) th1' + i2 th2'. */
double plant_momentum(const plant_params_t *p, const plant_state_t *x);

#endif /* PLANT_H */
