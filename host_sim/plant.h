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

/* Physical parameters with their provenance. */
typedef struct {
    const char *name;     /* "A", "B", or "custom" */
    const char *source;   /* where the numbers come from */
    double inertia;       /* I  : whole system about the pivot [kg m^2] */
    double wheel_inertia; /* i2 : wheel [kg m^2] */
    double mlg;           /* (m l) g [N m] */
    double torque_limit;  /* motor stall torque [N m] (informative; 0 = unknown) */
    double speed_limit;   /* motor no-load wheel speed [rad/s] (informative) */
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

/* Total angular momentum about the pivot: (I + i2) th1' + i2 th2'. */
double plant_momentum(const plant_params_t *p, const plant_state_t *x);

#endif /* PLANT_H */
