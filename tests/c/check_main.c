/* check_main.c - runs every Check suite; exit status is the failure count. */
#include <stdlib.h>

#include "suites.h"

int main(void)
{
    SRunner *sr = srunner_create(red_suite());
    srunner_add_suite(sr, qc3_suite());
    srunner_add_suite(sr, ctrl_suite());
    srunner_add_suite(sr, plant_suite());
    srunner_add_suite(sr, motor_suite());
    srunner_add_suite(sr, scenario_suite());
    srunner_add_suite(sr, app_suite());
    srunner_add_suite(sr, fmath_suite());
    srunner_add_suite(sr, e2e_suite());
    srunner_add_suite(sr, qmath_suite());
    srunner_add_suite(sr, ctrl_q31_suite());
    srunner_add_suite(sr, law_suite());
    srunner_add_suite(sr, calib_suite());
    srunner_add_suite(sr, act_suite());
    srunner_add_suite(sr, feasible_suite());
    srunner_add_suite(sr, simnode_suite());
    srunner_run_all(sr, CK_NORMAL);
    int failed = srunner_ntests_failed(sr);
    srunner_free(sr);
    return failed == 0 ? EXIT_SUCCESS : EXIT_FAILURE;
}
