/* cobot_finite.h - internal to the C harness (cobot_ctrl.c, cobot_sim.c): the one all_finite.
 *
 * Not part of the API. A plain `static` function (C99; not `inline`, so each object file keeps the
 * code the compiler chose before it moved here); every file that includes this header uses it,
 * otherwise -Wunused-function (and -Werror) would reject the file.
 */
#ifndef COBOT_FINITE_H
#define COBOT_FINITE_H

#include <math.h>

#include "cobot_robot.h"

/* 1 if x[0..n-1] are all finite (no NaN, no +-Inf), else 0 */
static int all_finite(const casadi_real *x, int n)
{
    int i;
    for (i = 0; i < n; ++i) {
        if (!isfinite(x[i])) {
            return 0;
        }
    }
    return 1;
}

#endif /* COBOT_FINITE_H */
