/* scenario.h - a run of the simulator: which firmware calibration, which
 * plant (its truth, with tolerances), which perturbation, sensor noise, how
 * long. Loaded from an INI file through the table of SCENARIO_FIELDS and
 * firmware/config/ini_keys (inih), checked once after every override.
 *
 * The firmware's own parameters are not here: [firmware] calibration names
 * the calibration file the firmware would run (firmware/config/NAME.ini), and
 * the simulator reads it only to record it and for the figures relative to
 * its reference. The plant's parameters are the simulator's truth: a named
 * set with overrides, and optional tolerances drawn per seed
 * (scenario_plant_truth), so that the firmware's model is as wrong as a real
 * one. Keys, units, defaults and ranges: scenarios/README.md (written from
 * this table by `mil --keys`). */
#ifndef SCENARIO_H
#define SCENARIO_H

#include <stdbool.h>
#include <stdint.h>

#include "../firmware/config/calib_ini.h"
#include "../firmware/config/ini_keys.h"
#include "plant.h"
#include "plant_sets.h"

#define SCENARIO_ERR_LEN INI_KEYS_ERR_LEN

/* [plant] params: SCENARIO_SET_A, ... in the order of PLANT_SETS (plant_sets.h) */
#define SCENARIO_SET_ENUM(id) SCENARIO_SET_##id,
enum { PLANT_SETS(SCENARIO_SET_ENUM) SCENARIO_NSETS };
#undef SCENARIO_SET_ENUM
enum { SENSOR_CONTINUOUS = 0, SENSOR_ENCODER = 1 };

/* X(section, key, type, default, lo, hi, flags, names, unit, doc) */
#define SCENARIO_FIELDS(X)                                                                         \
    X(firmware, calibration, TEXT, "", 0, 0, IK_DERIVED, NULL, "",                                \
      "the firmware's calibration: a name in the calibration directory or a path "                 \
      "relative to this file; required unless --calib gives one")                                   \
    X(run, duration_s, REAL, 0, 1e-3, 3600, IK_REQUIRED, NULL, "s", "simulated time")              \
    X(run, te_s, REAL, 0.005, 1e-4, 0.1, IK_DERIVED, NULL, "s",                                    \
      "SYNC period of the simulated bus; not given: the calibration's te_s")                        \
    X(run, plant_substeps, UINT, 10, 1, 1000, 0, NULL, "", "RK4 sub-steps per period")             \
    X(plant, params, ENUM, SCENARIO_SET_A, 0, 0, 0, scenario_set_names, "",                        \
      "nominal parameter set (docs/plant.md)")                                                     \
    X(plant, actuator, ENUM, ACT_IDEAL, 0, 0, IK_REQUIRED, scenario_act_names, "",                 \
      "the wheel's drive: ideal (the paper's torque source), current (torque mode, ESCON type) "    \
      "or voltage (PWM duty); its motor: [motor], docs/plant.md")                                   \
    X(plant, inertia_kgm2, REAL, 0, 1e-7, 100, IK_DERIVED, NULL, "kg m²", "the true I; not given: the set's")           \
    X(plant, wheel_inertia_kgm2, REAL, 0, 1e-9, 100, IK_DERIVED, NULL, "kg m²", "the true i2; not given: the set's")    \
    X(plant, mlg_nm, REAL, 0, 1e-6, 1000, IK_DERIVED, NULL, "N m", "the true mlg; not given: the set's")                \
    X(plant, mlg_scale, REAL, 1, 0.01, 100, 0, NULL, "", "multiply the nominal mlg (model error)")  \
    X(plant, mlg_tol_rel, REAL, 0, 0, 0.9, 0, NULL, "",                                            \
      "true mlg drawn per seed uniformly within +-tol of the nominal")                              \
    X(plant, inertia_tol_rel, REAL, 0, 0, 0.9, 0, NULL, "", "same for I")                           \
    X(plant, wheel_inertia_tol_rel, REAL, 0, 0, 0.9, 0, NULL, "", "same for i2")                    \
    X(plant, theta1_bias_deg, REAL, 0, -10, 10, 0, NULL, "deg",                                    \
      "constant bias of the measured angle (a mounting or balance-point error)")                    \
    X(plant, theta1_bias_tol_deg, REAL, 0, 0, 10, 0, NULL, "deg",                                  \
      "bias drawn per seed uniformly within +-tol, added to theta1_bias_deg")                       \
    X(plant, theta1_0_deg, REAL, 2, -60, 60, 0, NULL, "deg", "initial angle")                      \
    X(plant, theta1_dot_0_rad_s, REAL, 0, -100, 100, 0, NULL, "rad/s", "initial rate")             \
    X(plant, wheel_speed_0_rad_s, REAL, 0, -1e4, 1e4, 0, NULL, "rad/s", "initial wheel speed")     \
    X(motor, kt_nm_per_a, REAL, 0, 1e-5, 10, IK_DERIVED, NULL, "N m/A",                         \
      "torque constant = back-EMF constant; not given: the set's motor")                           \
    X(motor, resistance_ohm, REAL, 0, 1e-3, 1000, IK_DERIVED, NULL, "Ohm",                      \
      "terminal resistance; not given: the set's")                                                  \
    X(motor, inductance_h, REAL, 0, 0, 1, IK_DERIVED, NULL, "H",                                \
      "terminal inductance (recorded: the current is quasi-static); not given: the set's")          \
    X(motor, vbus_v, REAL, 0, 0.1, 1000, IK_DERIVED, NULL, "V", "supply voltage; not given: the set's") \
    X(motor, current_max_a, REAL, 0, 1e-4, 1000, IK_DERIVED, NULL, "A",                         \
      "drive current limit; not given: the set's")                                                  \
    X(motor, duty_bits, UINT, 0, 0, 16, IK_DERIVED, NULL, "bits",                               \
      "voltage mode: PWM resolution of |duty|, 0 = continuous; not given: the set's")               \
    X(motor, friction_coulomb_nm, REAL, 0, 0, 1, IK_DERIVED, NULL, "N m",                       \
      "wheel bearing, Coulomb; not given: the set's")                                               \
    X(motor, friction_viscous_nms, REAL, 0, 0, 1, IK_DERIVED, NULL, "N m s/rad",                \
      "wheel bearing, viscous; not given: the set's")                                               \
    X(motor, friction_drag_nms2, REAL, 0, 0, 1, IK_DERIVED, NULL, "N m s²/rad²",                \
      "wheel, quadratic drag; not given: the set's")                                                \
    X(motor, kt_tol_rel, REAL, 0, 0, 0.5, 0, NULL, "",                                          \
      "true Kt drawn per seed uniformly within +-tol of the nominal")                               \
    X(motor, resistance_tol_rel, REAL, 0, 0, 0.5, 0, NULL, "",                                  \
      "same for R (copper: +0.39 %/K)")                                                             \
    X(sensors, angle, ENUM, SENSOR_CONTINUOUS, 0, 0, 0, scenario_angle_names, "",                  \
      "the pendulum angle: continuous (the true angle + [noise] + bias: IMU-like) or encoder "     \
      "(the same, quantised to angle_cpr counts per revolution)")                                  \
    X(sensors, angle_cpr, UINT, 16384, 4, 1u << 24, 0, NULL, "counts/rev",                         \
      "angle = encoder: counts per revolution (16384: a 4096-line quadrature encoder)")             \
    X(sensors, wheel_cpr, UINT, 0, 0, 1u << 20, 0, NULL, "counts/rev",                             \
      "the wheel speed from counts per period: counts per revolution of the motor's encoder or "   \
      "hall sensor (EC 45 flat: 48 hall states), 0 = exact")                                        \
    X(perturbation, kind, ENUM, PERT_NONE, 0, 0, IK_REQUIRED, scenario_kind_names, "",             \
      "C1 profile")                                                                                 \
    X(perturbation, value_nm, REAL, 0, -10, 10, 0, NULL, "N m", "constant / step value")           \
    X(perturbation, start_s, REAL, 0, 0, 3600, 0, NULL, "s", "C1 is 0 before this")                \
    X(perturbation, amplitude_nm, REAL, 0, 0, 10, 0, NULL, "N m", "sine amplitude")                \
    X(perturbation, freq_hz, REAL, 0, 0, 100, 0, NULL, "Hz", "sine frequency")                     \
    X(perturbation, phase_deg, REAL, 0, -360, 360, 0, NULL, "deg", "sine phase")                   \
    X(perturbation, offset_nm, REAL, 0, -10, 10, 0, NULL, "N m", "sine offset")                    \
    X(noise, std_rad, REAL, 0, 0, 1, 0, NULL, "rad", "white Gaussian noise std on the angle")      \
    X(noise, std_rel, REAL, 0, 0, 1, IK_DERIVED, NULL, "",                                         \
      "std as a fraction of the calibration's reference amplitude (not with std_rad)")              \
    X(noise, seed, U64, 1, 0, 0, 0, NULL, "", "seed of the noise and of the tolerance draws")

/* The keys as written (units in their names). */
typedef struct {
    SCENARIO_FIELDS(IK_MEMBER)
} scenario_keys_t;

enum {
#define SCENARIO_COUNT(sec, key, type, def, lo, hi, flags, names, unit, doc) SCENARIO_IDX_##key,
    SCENARIO_FIELDS(SCENARIO_COUNT)
#undef SCENARIO_COUNT
    SCENARIO_NKEYS
};

extern const char *const scenario_set_names[];
extern const char *const scenario_kind_names[];
extern const char *const scenario_act_names[];
extern const char *const scenario_angle_names[];
extern const ini_key_t scenario_keys[SCENARIO_NKEYS];

typedef struct {
    scenario_keys_t k;            /* as written, after overrides */
    int line[SCENARIO_NKEYS];     /* where each key was set (ini_keys_t.line) */
    char path[4096];              /* the scenario file */
    calib_file_t calib;           /* the firmware's calibration, with calib.* overrides */
    /* derived by scenario_open, SI units */
    double duration, te;          /* [s] */
    unsigned substeps;
    plant_params_t plant;         /* nominal: the set, its overrides and mlg_scale, its motor */
    enum act_kind actuator;       /* [actuator] kind */
    unsigned angle_cpr;           /* 0 = continuous angle */
    unsigned wheel_cpr;           /* 0 = exact wheel speed */
    double th1_0, th1d_0, th2d_0; /* initial state [rad, rad/s, rad/s] */
    pert_t pert;
    double noise_std;             /* [rad] */
    uint64_t seed;
    double ref_amplitude;         /* the calibration's reference amplitude [rad] */
} scenario_t;

/* The plant's truth for this run: the nominal parameters with the
 * tolerances drawn from the seed (a stream of its own: the noise sequence
 * does not change when a tolerance is added), and the angle bias. */
typedef struct {
    plant_params_t p;
    double theta1_bias;           /* [rad] */
} plant_truth_t;

void scenario_plant_truth(const scenario_t *s, plant_truth_t *t);

/* What every command-line program does: resolve `arg` (a path, or a name
 * looked up as DIR/NAME.ini), load it, apply the "section.key=value"
 * overrides in order ("calib.KEY=VALUE" to the calibration), load the
 * calibration (`calib`, if not NULL, instead of [firmware] calibration; a
 * name is looked up as CALIB_DIR/NAME.ini), then check the merged result
 * once. On error err holds the one-line message.
 * @retval 0  @retval -1 a file is missing  @retval -2 a bad value */
int scenario_open(scenario_t *s, const char *arg, const char *dir, const char *calib,
                  const char *calib_dir, const char *const *sets, int nsets,
                  char err[SCENARIO_ERR_LEN]);

/* The same from a text in memory named `name`: its [firmware] calibration is
 * one of `calibs` by name (an array ended by a NULL name), not a file.
 * @retval 0  @retval -2 a bad value or an unknown calibration */
typedef struct {
    const char *name;
    const char *text;
} scenario_text_t;
int scenario_open_text(scenario_t *s, const char *text, const char *name,
                       const scenario_text_t *calibs, const char *const *sets, int nsets,
                       char err[SCENARIO_ERR_LEN]);

/* Every key of the scenario in canonical form (the overrides applied);
 * [firmware] calibration is `calibration` if not NULL (e.g. the absolute path
 * of the file loaded), else the text given. Reading it back gives the same
 * run, but for overrides of the calibration, which a scenario cannot hold
 * (write those with calib_ini_write). @retval 0  @retval -1 write error */
int scenario_write(FILE *f, const scenario_t *s, const char *calibration);

/* The run's size: periods x (plant sub-steps + the law's differentiator
 * sub-steps) evaluations, and the trace's rows.  A run beyond
 * SCENARIO_WORK_MAX evaluations (about a minute here) or, with a trace, beyond
 * SCENARIO_TRACE_ROWS_MAX rows (about 260 MB: a row is ~260 bytes) is refused unless allow_long:
 * te_s 1e-4 s over 3600 s with 1000 sub-steps each would run for hours and
 * write gigabytes.  @retval 0  @retval -1 too large (err says why and names --allow-long) */
#define SCENARIO_WORK_MAX 3.0e8
#define SCENARIO_TRACE_ROWS_MAX 1.0e6
int scenario_check_size(const scenario_t *s, int trace, int allow_long,
                        char err[SCENARIO_ERR_LEN]);

/* The key table as Markdown (scenarios/README.md). */
void scenario_doc(FILE *f);

/* The record of a run: "scenario", "seed", "plant" (the truth: params,
 * mlg_nm, inertia_kgm2, wheel_inertia_kgm2, theta1_bias_deg, and mlg/I
 * relative to the calibration's) and "calibration" (path, cvn, every key)
 * as JSON members, each line starting with indent, a comma after the last. */
void scenario_record_json(FILE *f, const scenario_t *s, const plant_truth_t *t, const char *indent);

/* The same, as the trace's comment lines ("# key: ..."). */
void scenario_record_comment(FILE *f, const scenario_t *s, const plant_truth_t *t);

#endif /* SCENARIO_H */
