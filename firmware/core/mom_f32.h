/* mom_f32.h - wheel momentum management (float build): a slow lean added to
 * the reference that keeps the wheel speed bounded and brings it back to
 * zero, around the paper's HOSM inner loop (docs/design.md "Momentum loop").
 *
 * Why a lean. The total angular momentum about the pivot obeys
 *   d/dt [(I + i2) th1' + i2 th2'] = mlg sin th1 + C1,
 * whatever the motor does: the wheel can shed momentum only through
 * gravity, by the pendulum leaning. A torque term in the law would be undone
 * by the HOSM's integral action (it drives sigma to 0 regardless), so the
 * loop moves the set-point instead: with the inner loop converged
 * (th1 = ref + lean), i2 d(e)/dt = mlg lean + d for the wheel speed error e
 * and a slow disturbance d (a constant C1, a balance-point error).
 *
 * The error. The reference itself swings the wheel: tracking r(t) needs
 * C2 = mlg sin r - I r'', and for the sine reference the wheel speed
 * follows w_ff = -k_ff r' with k_ff = mlg / (i2 W^2) + I / i2 + 1 (W = 2 pi
 * f; for set B and the paper's 5 deg, 3 s sine: 36.7 rad/s peak). The loop
 * acts on e = w - w_ff, so it leaves the reference's swing alone.
 *
 * When it leans. Leaning is tracking error: the pendulum is off its
 * reference by the lean. So the loop waits until the wheel's momentum
 * buffer is filling up: it engages when |e_f| first reaches e_on (0: at
 * once), as a spacecraft unloads its reaction wheels at a momentum
 * threshold, and stays engaged until the law is reset. The reference's swing
 * and the start transient stay below e_on (set B: under 80 rad/s against an
 * e_on of 150), so a run without a sustained perturbation never leans; a
 * constant perturbation or a balance-point error fills the buffer, and the
 * loop then brings e back to 0 and holds it there.
 *
 * The law, per period dt:
 *   e_f  <- e_f + a (e - e_f)          first-order filter (a = 1 - exp(-dt/tau))
 *   on   <- on or |e_f| >= e_on;  at the step it turns on, iq = -kp e_f
 *           (bumpless: the lean starts from 0)
 *   iq   <- iq + ki dt e                integral of the error, as a lean [rad]
 *   lean  = -(kp e_f + iq), |lean| <= lean_max; at the limit iq is clamped
 *           to it (back-calculation: no wind-up); lean = 0 while off.
 * kp = 2 zeta wn i2 / mlg and ki = wn^2 i2 / mlg place the loop's poles at
 * wn with damping zeta (calib.c derives them from the calibration's model).
 * A missing wheel sample (NaN) repeats the last error. lean_max = 0 turns
 * the loop off (lean = 0). */
#ifndef MOM_F32_H
#define MOM_F32_H

#include <stdint.h>

/* The period dt is given to mom_f32_init, not held here (red_f32.h). */
typedef struct {
    float k_ff;      /* reference feedforward: w_ff = -k_ff r' [1], >= 0 */
    float kp;        /* [rad per rad/s], >= 0 */
    float ki;        /* [rad per rad], >= 0 */
    float a;         /* filter coefficient per period, (0, 1] */
    float lean_max;  /* [rad], >= 0; 0 = off */
    float e_on;      /* |e_f| at which the loop engages [rad/s], >= 0; 0 = at once */
} mom_f32_cfg_t;

typedef struct {
    mom_f32_cfg_t cfg;
    float kidt;      /* ki dt */
    float e;         /* last error [rad/s] */
    float ef;        /* filtered error */
    float iq;        /* integral part [rad] */
    float lean;      /* [rad] */
    uint8_t on;      /* engaged (latched until reset) */
    uint8_t sat;     /* the lean is at its limit */
} mom_f32_t;

/* @retval IWIP_OK  @retval IWIP_EINVAL a value out of its range or non-finite. */
int mom_f32_init(mom_f32_t *m, const mom_f32_cfg_t *cfg, float dt);
void mom_f32_reset(mom_f32_t *m);

/* One period: the wheel speed w [rad/s], fresh == 0 = no sample (the last
 * one stands; a non-finite w too), and the reference's rate r' at the same
 * time. Returns the lean [rad]. The arguments of mom_q31_step (red_f32.h
 * says why a flag). */
float mom_f32_step(mom_f32_t *m, float w, int fresh, float ref_dot);

#endif /* MOM_F32_H */
