/* fixture.c - the paper calibration, loaded once. */
#include "fixture.h"

#include "../../firmware/config/calib_ini.h"
#include "suites.h"

const calib_t *fixture_paper(void)
{
    static calib_file_t f;
    static int loaded;
    if (!loaded) {
        char err[INI_KEYS_ERR_LEN];
        const int rc = calib_ini_load(&f, FIXTURE_PAPER, err);
        ck_assert_msg(rc == 0, "%s", err);
        ck_assert_msg(calib_ini_check(&f, err) == 0, "%s", err);
        loaded = 1;
    }
    return &f.c;
}

void fixture_app_cfg(app_cfg_t *cfg)
{
    calib_app_cfg(fixture_paper(), cfg);
}

void fixture_ctrl_cfg(ctrl_f32_cfg_t *cfg)
{
    calib_ctrl_f32_cfg(fixture_paper(), cfg);
}
