/* test_plant.c - IWIP plant: linearised growth rate, angular momentum balance,
 * RK4 order. */
#include <math.h>

#include "../../host_sim/plant.h"
#include "suites.h"

/* Linearised about upright with C2 = 0: theta1 grows as exp(sqrt(mlg/I) t). */
START_TEST(test_growth_rate)
{
    const plant_params_t *p = plant_params_find("A");
    ck_assert_ptr_nonnull(p);
    const pert_t none = {0};
    plant_state_t x = {1e-7, 0, 0, 0};
    const double lam = sqrt(p->mlg / p->inertia);
    /* start on the unstable eigenvector so the decaying mode is absent */
    x.th1d = lam * x.th1;
    const double T = 0.5;
    plant_step(p, &x, 0.0, T, 500, &none, 0.0, 0.0);
    const double measured = log(x.th1 / 1e-7) / T;
    ck_assert_msg(fabs(measured - lam) / lam < 1e-6, "rate %.9g vs sqrt(mlg/I) %.9g", measured, lam);
}
END_TEST

/* d/dt[(I+i2) th1' + i2 th2'] = mlg sin th1 + C1, whatever C2 does. */
START_TEST(test_momentum_balance)
{
    const plant_params_t *p = plant_params_find("B");
    const pert_t c1 = {.kind = PERT_SINE, .amplitude = 0.01, .freq = 1.0, .offset = 0.003};
    plant_state_t x = {0.05, 0.1, 0, 20};
    double t = 0.0;
    const double h = 1e-3;
    for (int k = 0; k < 2000; k++) {
        const double c2 = 0.02 * sin(7.0 * t) - 0.01;
        const double h0 = plant_momentum(p, &x);
        /* integral of the external torque over the step by Simpson on the path */
        plant_state_t xm = x, xe = x;
        plant_step(p, &xm, t, 0.5 * h, 10, &c1, 0.0, c2);
        plant_step(p, &xe, t, h, 20, &c1, 0.0, c2);
        const double ext = h / 6.0 * ((p->mlg * sin(x.th1) + pert_eval(&c1, t)) +
                                      4.0 * (p->mlg * sin(xm.th1) + pert_eval(&c1, t + 0.5 * h)) +
                                      (p->mlg * sin(xe.th1) + pert_eval(&c1, t + h)));
        const double dh = plant_momentum(p, &xe) - h0;
        ck_assert_msg(fabs(dh - ext) < 1e-12 + 1e-8 * fabs(ext), "k=%d dH=%g ext=%g", k, dh, ext);
        x = xe;
        t += h;
    }
}
END_TEST

/* Halving the RK4 sub-step divides the error by ~16. */
START_TEST(test_rk4_order)
{
    const plant_params_t *p = plant_params_find("A");
    const pert_t c1 = {.kind = PERT_SINE, .amplitude = 0.003, .freq = 2.0};
    plant_state_t ref = {0.3, 0, 0, 0}, a = ref, b = ref;
    plant_step(p, &ref, 0.0, 0.2, 4096, &c1, 0.0, 0.01);
    plant_step(p, &a, 0.0, 0.2, 16, &c1, 0.0, 0.01);
    plant_step(p, &b, 0.0, 0.2, 32, &c1, 0.0, 0.01);
    const double ea = fabs(a.th1 - ref.th1), eb = fabs(b.th1 - ref.th1);
    const double r = ea / eb;
    ck_assert_msg(r > 12.0 && r < 20.0, "RK4 error ratio %.2f (%.3g / %.3g), want ~16", r, ea, eb);
}
END_TEST

START_TEST(test_param_sets)
{
    ck_assert_ptr_null(plant_params_find("Z"));
    const plant_params_t *a = plant_params_find("A");
    ck_assert_double_eq_tol(a->mlg / a->inertia, 77.6, 0.1);
    ck_assert_double_eq_tol(a->inertia / a->wheel_inertia, 183.2, 0.1);
    ck_assert(plant_params_find("B")->source != NULL);
}
END_TEST

Suite *plant_suite(void)
{
    Suite *s = suite_create("plant");
    TCase *tc = tcase_create("core");
    tcase_add_test(tc, test_growth_rate);
    tcase_add_test(tc, test_momentum_balance);
    tcase_add_test(tc, test_rk4_order);
    tcase_add_test(tc, test_param_sets);
    suite_add_tcase(s, tc);
    return s;
}
