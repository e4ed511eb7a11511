/* red_mode.h - what the float (red_f32.h) and the fixed-point (red_q31.h)
 * differentiators share: the mode and the discretisation (red_f32.h says
 * what they mean). No code, no float: the q31 build includes this, not
 * red_f32.h. */
#ifndef RED_MODE_H
#define RED_MODE_H

enum red_mode { RED_MODE_PLAIN = 0, RED_MODE_OBSERVER = 1 };

/* How the differential inclusion is discretised (README "Discretisation"). */
enum red_disc { RED_DISC_EXPLICIT = 0, RED_DISC_IMPLICIT = 1 };

#endif /* RED_MODE_H */
