/* run_args.h - the arguments every simulator program shares (mil, iwip-sim):
 * the scenario and calibration directories, --calib, and the ordered list of
 * "section.key=value" overrides (--set, and --seed / --duration as
 * shorthands), unbounded. */
#ifndef RUN_ARGS_H
#define RUN_ARGS_H

typedef struct {
    const char *dir;        /* scenario directory: --scenario-dir, $IWIP_SCENARIO_DIR, scenarios */
    const char *calib;      /* --calib, or NULL: the scenario's [firmware] calibration */
    const char *calib_dir;  /* --calib-dir, $IWIP_CALIB_DIR, firmware/config */
    const char **sets;
    int nsets, cap;
    char **owned;           /* the shorthands' overrides, freed by run_args_free */
    int nowned;
} run_args_t;

void run_args_init(run_args_t *a);
/* Append an override (the string must outlive a). @retval 0  @retval -1 out of memory */
int run_args_set(run_args_t *a, const char *assignment);
/* --seed N and --duration S: "noise.seed=N", "run.duration_s=S", each a copy of
 * its own, so that every one given is checked. @retval 0  @retval -1 out of memory */
int run_args_seed(run_args_t *a, const char *value);
int run_args_duration(run_args_t *a, const char *value);
void run_args_free(run_args_t *a);

#endif /* RUN_ARGS_H */
