/* plant_sets.h - the plant's named parameter sets (docs/plant.md): the one
 * place their numbers are written. C compiles this file (plant.c builds its
 * table from it, scenario.c the names of [plant] params); Python parses it
 * (tools/iwip_tools/plant_sets.py). Nothing else may restate a set's value:
 * tests read them from here (tests/c/test_plant.c, tests/py/test_plant_sets.py
 * compares the parsed values with what `mil` records for each set).
 *
 * Why a header and not a data file turned into C by a generator: the C side
 * needs no build step, no generated file and no tool (the cross images, the
 * linters and a bare `cc` read it as it is), and the literals are compiled as
 * written, so the simulator's traces stay bit for bit what they were. Python
 * reads the same text: float() of a decimal literal is the correctly rounded
 * double, as the C compiler's is, and a quotient "a / b" is one IEEE double
 * division in both (FLT_EVAL_METHOD 0 on every host we build for). The cost is
 * a format Python must parse; it is kept small and the parser strict: any line
 * of a set it cannot read, an unknown or repeated key, a set listed in
 * PLANT_SETS without its macro (or the reverse) is an error, not a skip.
 *
 * Format (the parser's whole grammar):
 *   #define PLANT_SETS(S) S(A) S(B) ...   the set ids, in the order of the
 *                                         scenario's [plant] params enum
 *   #define PLANT_SET_<ID>(X) \           one set; then one line per value:
 *       X(member, key, value) \           member: the plant_params_t member;
 *                                         key: its name in scenario files and
 *                                         the run record (units in the name);
 *                                         value: a string literal without
 *                                         escapes, an unsigned literal (10u),
 *                                         a decimal real, or the quotient of
 *                                         two decimal reals (12.0 / 12.1)
 *   an optional one-line comment after the X(...), before the backslash.
 * The set's last line has no backslash. The id is the set's name (plant_params_t
 * name, [plant] params = A); every other member of plant_params_t is given in
 * every set (test_plant.c checks the count).
 *
 * Set A: reaction-wheel pendulum teaching kit (public MATLAB model,
 * unattributed), as docs/plant.md gives them; its motor Kt = Kb = 27.4e-3
 * N m/A, R = 12.1 Ohm at 12 V (stall torque Kt*12/R = 27.2 mN m, no-load
 * speed 12/Kb = 438 rad/s). The kit's model gives no inductance, drive or
 * friction: L and friction are left at "unknown" (0 = none), the current
 * limit is the stall current, the PWM an assumed 10 bits.
 * Set B: Cubli 1-D (ETH), public re-implementations; its motor the maxon EC 45
 * flat 50 W 24 V (catalogue: R 0.942 Ohm, L 0.363 mH, Kt 36 mN m/A), the
 * current limited to the Cubli's 0.1255 N m (3.486 A); bearing friction as
 * identified by an open build with this motor and an ESCON (Coulomb 3.4e-3
 * N m, viscous 1.513e-5 N m s/rad), quadratic drag from a second one
 * (1.7e-8 N m s^2/rad^2); 12-bit PWM for the voltage-mode drive. */
#ifndef PLANT_SETS_H
#define PLANT_SETS_H

#define PLANT_SETS(S) S(A) S(B)

#define PLANT_SET_A(X)                                                                             \
    X(source, source, "reaction-wheel pendulum teaching kit, public MATLAB model (docs/plant.md set A)") \
    X(inertia, inertia_kgm2, 4.572e-3)                                                             \
    X(wheel_inertia, wheel_inertia_kgm2, 2.495e-5)                                                 \
    X(mlg, mlg_nm, 0.3549)                                                                         \
    X(motor.kt, kt_nm_per_a, 27.4e-3)                                                              \
    X(motor.r, resistance_ohm, 12.1)                                                               \
    X(motor.l, inductance_h, 0.0)                   /* not given by the kit's model */             \
    X(motor.vbus, vbus_v, 12.0)                                                                    \
    X(motor.i_max, current_max_a, 12.0 / 12.1)      /* the stall current vbus / R */               \
    X(motor.duty_bits, duty_bits, 10u)              /* assumed */                                  \
    X(motor.tc, friction_coulomb_nm, 0.0)           /* friction not given: none */                 \
    X(motor.b, friction_viscous_nms, 0.0)                                                          \
    X(motor.cd, friction_drag_nms2, 0.0)                                                           \
    X(motor.w_s, friction_coulomb_speed_rad_s, 0.1) /* smoothing of the Coulomb term */            \
    X(motor_source, motor_source, "the kit's model: Kt = Kb = 27.4 mN m/A, R = 12.1 Ohm, 12 V; no L, drive or friction data (docs/plant.md)")

#define PLANT_SET_B(X)                                                                             \
    X(source, source, "Cubli 1-D, ETH Zurich, public re-implementations (docs/plant.md set B)")    \
    X(inertia, inertia_kgm2, 4.81e-3)                                                              \
    X(wheel_inertia, wheel_inertia_kgm2, 0.57e-3)                                                  \
    X(mlg, mlg_nm, 0.478)                                                                          \
    X(motor.kt, kt_nm_per_a, 36e-3)                                                                \
    X(motor.r, resistance_ohm, 0.942)                                                              \
    X(motor.l, inductance_h, 0.363e-3)                                                             \
    X(motor.vbus, vbus_v, 24.0)                                                                    \
    X(motor.i_max, current_max_a, 0.1255 / 36e-3)   /* the Cubli's 0.1255 N m over Kt */           \
    X(motor.duty_bits, duty_bits, 12u)                                                             \
    X(motor.tc, friction_coulomb_nm, 3.4e-3)                                                       \
    X(motor.b, friction_viscous_nms, 1.513e-5)                                                     \
    X(motor.cd, friction_drag_nms2, 1.7e-8)                                                        \
    X(motor.w_s, friction_coulomb_speed_rad_s, 0.1)                                                \
    X(motor_source, motor_source, "maxon EC 45 flat 50 W 24 V catalogue; current limit = the Cubli's 0.1255 N m; friction of open Cubli builds (docs/plant.md)")

#endif /* PLANT_SETS_H */
