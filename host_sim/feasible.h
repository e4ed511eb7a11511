/* feasible.h - what a scenario asks of its actuator, from the physics alone:
 * the peak torque and the peak wheel speed that tracking the calibration's
 * reference exactly, against the scenario's perturbation, needs on the
 * run's true plant, next to the drive's limits (docs/plant.md
 * "Feasibility").
 *
 * With th1 = r(t) exactly:
 *   C2(t) = mlg sin r + C1(t) - I r''             (eq. (1): I th1'' = mlg sin th1 + C1 - C2)
 *   H(t)  = H(0) + integral of (mlg sin r + C1)    (the total momentum about the pivot)
 *   w(t)  = (H(t) - (I + i2) r'(t)) / i2           (the wheel's speed relative to the body)
 * with H(0) from r'(0) and the scenario's initial wheel speed; the motor
 * must also give the bearing friction at w(t). Sampled at a tenth of the
 * control period over the run (the reference step's impulse is left out: it
 * asks an unbounded torque for an instant). Nothing here knows the
 * controller: a figure above its limit means no law can track this
 * reference with this perturbation; the momentum loop's lean is how the
 * firmware gives up tracking exactly to stay within the wheel's speed. */
#ifndef FEASIBLE_H
#define FEASIBLE_H

#include "scenario.h"

typedef struct {
    double torque_nm;          /* peak |motor torque| needed */
    double wheel_speed_rad_s;  /* peak |wheel speed| needed */
    double torque_limit_nm;    /* motor_torque_limit (+inf: the ideal drive) */
    double speed_limit_rad_s;  /* motor_speed_limit (+inf: the ideal drive) */
} feasible_t;

void feasible_compute(const scenario_t *s, const plant_truth_t *t, feasible_t *f);

/* One line for a run summary: the figures, the limits, and the verdict
 * (feasible, or which limit is exceeded: the wheel speed against 80 % of
 * its limit, the acceptance margin of docs/plant.md). */
void feasible_print(FILE *out, const feasible_t *f);

#endif /* FEASIBLE_H */
