/* test_plant.c - IWIP plant: linearised growth rate, angular momentum balance,
 * RK4 order. */
#include <math.h>
#include <string.h>

#include "../../host_sim/plant.h"
#include "../../host_sim/plant_sets.h"
#include "../../host_sim/scenario.h"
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

/* The table plant_params_find serves is plant_sets.h, every member of every
 * set (the same header Python parses: tests/py/test_plant_sets.py). */
#define WANT_FIELD(member, key, value) want.member = value;
#define COUNT_FIELD(member, key, value) +1
#define CHECK_SET(id)                                                                              \
    {                                                                                              \
        plant_params_t want;                                                                       \
        memset(&want, 0, sizeof want);                                                             \
        want.name = #id;                                                                           \
        PLANT_SET_##id(WANT_FIELD) check_set(&want, 0 PLANT_SET_##id(COUNT_FIELD));                \
        nsets++;                                                                                   \
    }

static void check_set(const plant_params_t *want, int nfields)
{
    const plant_params_t *p = plant_params_find(want->name);
    ck_assert_ptr_nonnull(p);
    /* every member but the name (the set's id): a member added to plant_params_t
     * or motor_params_t needs a value in every set, and a line here */
    ck_assert_int_eq(nfields, 15);
    ck_assert_str_eq(p->name, want->name);
    ck_assert_str_eq(p->source, want->source);
    ck_assert_str_eq(p->motor_source, want->motor_source);
    /* bit for bit: the traces depend on these */
    ck_assert(memcmp(&p->inertia, &want->inertia, sizeof(double)) == 0);
    ck_assert(memcmp(&p->wheel_inertia, &want->wheel_inertia, sizeof(double)) == 0);
    ck_assert(memcmp(&p->mlg, &want->mlg, sizeof(double)) == 0);
    const motor_params_t *m = &p->motor, *w = &want->motor;
    const double *have[] = {&m->kt, &m->r, &m->l, &m->vbus, &m->i_max, &m->tc, &m->b, &m->cd,
                            &m->w_s};
    const double *wants[] = {&w->kt, &w->r, &w->l, &w->vbus, &w->i_max, &w->tc, &w->b, &w->cd,
                             &w->w_s};
    for (size_t i = 0; i < sizeof have / sizeof have[0]; i++) {
        ck_assert_msg(memcmp(have[i], wants[i], sizeof(double)) == 0,
                      "set %s motor field %zu: %.17g != %.17g", p->name, i, *have[i], *wants[i]);
    }
    ck_assert_uint_eq(m->duty_bits, w->duty_bits);
}

START_TEST(test_param_sets_are_the_header)
{
    int nsets = 0;
    PLANT_SETS(CHECK_SET)
    ck_assert_int_eq(nsets, SCENARIO_NSETS);
    /* the scenario's [plant] params names are the header's ids, in its order */
    for (int i = 0; i < SCENARIO_NSETS; i++) {
        ck_assert_ptr_nonnull(scenario_set_names[i]);
        ck_assert_ptr_nonnull(plant_params_find(scenario_set_names[i]));
    }
    ck_assert_ptr_null(scenario_set_names[SCENARIO_NSETS]);
    ck_assert_str_eq(scenario_set_names[SCENARIO_SET_A], "A");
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
    tcase_add_test(tc, test_param_sets_are_the_header);
    suite_add_tcase(s, tc);
    return s;
}
