/* Minimal use of the generated C: FK + geometric Jacobian of cobot7 at one configuration.
 * Build: gcc -std=c99 -O2 -I generated/cobot7 docs/example_fk.c generated/cobot7/cobot7_fk_jac.c -lm */
#include <stdio.h>
#include "cobot7.h"

int main(void) {
    const casadi_real q[COBOT7_N] = {0.3, 2.2, -0.4, 2.0, 0.5, 1.9, -0.6};
    casadi_real T[16], J[6 * COBOT7_N];           /* dense, column-major */
    casadi_real w[COBOT7_FK_JAC_SZ_W + 1];        /* work array sized from the index header */
    casadi_int iw[COBOT7_FK_JAC_SZ_IW + 1];
    const casadi_real *arg[COBOT7_FK_JAC_SZ_ARG] = {q};
    casadi_real *res[COBOT7_FK_JAC_SZ_RES] = {T, J};
    if (cobot7_fk_jac(arg, res, iw, w, 0) != 0) return 1;
    printf("tool position [m]: %.15f %.15f %.15f\n", (double)T[12], (double)T[13], (double)T[14]);
    printf("J[0][0] = dx/dq1 = %.15f\n", (double)J[0]);
    return 0;
}
