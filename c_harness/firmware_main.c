/* firmware_main.c - the smallest firmware around the controller, for `make sizes`: one static
 * controller, init, a few ticks with the measurement equal to the desired state, exit. No stdio:
 * its image is the library + libm + the startup code, nothing else. */
#include <string.h>

#include "arm_board.h"
#include "cobot_ctrl.h"
#include "cobot_scenario.h"

/* the controller's RAM: one static instance (what a firmware would have) */
static cobot_ctrl ctrl;

int main(int argc, char **argv)
{
    cobot_params prm;
    casadi_real q0[COBOT_N], qd[COBOT_N], u[COBOT_N];
    cobot_status all = 0;
    int k;
    (void)argc;
    (void)argv;
    cobot_scenario_params(&prm);
    cobot_scenario_path("line", &prm.path, q0);
    if (cobot_ctrl_init(&ctrl, &prm, q0) != COBOT_OK) {
        return 1;
    }
    memset(qd, 0, sizeof qd);
    for (k = 0; k < 10; ++k) {
        all |= cobot_ctrl_step(&ctrl, ctrl.q_d, qd, u);
        memcpy(qd, ctrl.last.qd_d, sizeof qd);
    }
    return (all & COBOT_FAULTS) ? 1 : 0;
}
