/* cobot_float_math.h - forced-included (-include) into every file of the float build.
 *
 * With -Dcasadi_real=float the generated code still calls the double functions of math.h
 * (sin(a) with a float a computes in double and rounds back): on a Cortex-M4F, whose FPU is
 * single precision, every such call would run in software double. After math.h is included
 * here, these macros send the calls to the float versions (sinf, ...); the generated files'
 * own #include <math.h> is then a no-op. Together with -fsingle-precision-constant (the generated
 * constants are double literals) the float build does all its arithmetic in float.
 */
#ifndef COBOT_FLOAT_MATH_H
#define COBOT_FLOAT_MATH_H
#include <math.h>
#define sin sinf
#define cos cosf
#define tan tanf
#define atan2 atan2f
#define sqrt sqrtf
#define fabs fabsf
#define hypot hypotf
#endif
