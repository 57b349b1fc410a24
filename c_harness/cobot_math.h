/* cobot_math.h - the math.h functions the harness calls, in the precision of casadi_real.
 *
 * cobot_sqrt(x) is sqrtf(x) when casadi_real is float and sqrt(x) when it is double (sizeof is a
 * compile-time constant: the other branch is not compiled in), and so on. The float build thereby
 * computes in float on a single-precision FPU (no call through software double), without
 * redefining any standard name; every literal in the harness is written (casadi_real)..., so the
 * float build compiles clean with -Wdouble-promotion -Wfloat-conversion (the Makefile checks that).
 */
#ifndef COBOT_MATH_H
#define COBOT_MATH_H
#include <math.h>

#ifndef casadi_real
#define casadi_real double
#endif

#define COBOT_IS_FLOAT (sizeof(casadi_real) < sizeof(double))

static inline casadi_real cobot_sin(casadi_real x)
{
    return COBOT_IS_FLOAT ? (casadi_real)sinf((float)x) : (casadi_real)sin((double)x);
}
static inline casadi_real cobot_cos(casadi_real x)
{
    return COBOT_IS_FLOAT ? (casadi_real)cosf((float)x) : (casadi_real)cos((double)x);
}
static inline casadi_real cobot_sqrt(casadi_real x)
{
    return COBOT_IS_FLOAT ? (casadi_real)sqrtf((float)x) : (casadi_real)sqrt((double)x);
}
static inline casadi_real cobot_fabs(casadi_real x)
{
    return COBOT_IS_FLOAT ? (casadi_real)fabsf((float)x) : (casadi_real)fabs((double)x);
}
static inline casadi_real cobot_atan2(casadi_real y, casadi_real x)
{
    return COBOT_IS_FLOAT ? (casadi_real)atan2f((float)y, (float)x) : (casadi_real)atan2((double)y, (double)x);
}
static inline casadi_real cobot_hypot(casadi_real x, casadi_real y)
{
    return COBOT_IS_FLOAT ? (casadi_real)hypotf((float)x, (float)y) : (casadi_real)hypot((double)x, (double)y);
}
#endif
