/* suites.h - the Check suites of the host test runner. */
#ifndef SUITES_H
#define SUITES_H
#include <check.h>
Suite *red_suite(void);
Suite *qc3_suite(void);
Suite *ctrl_suite(void);
Suite *plant_suite(void);
Suite *motor_suite(void);
Suite *scenario_suite(void);
Suite *app_suite(void);
Suite *fmath_suite(void);
Suite *e2e_suite(void);
Suite *qmath_suite(void);
Suite *ctrl_q31_suite(void);
Suite *law_suite(void);
Suite *calib_suite(void);
Suite *act_suite(void);
Suite *feasible_suite(void);
Suite *simnode_suite(void);
#endif
