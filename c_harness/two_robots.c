/* two_robots.c - one robot's part of the two-robot program (make two-robots).
 *
 * Compiled once per robot, each time with its own -DCOBOT_ROBOT / -DCOBOT_ROBOT_UPPER: every
 * symbol of the harness, of the generated code and of this file carries the robot prefix
 * (cobot7_ctrl_step, panda_ctrl_step, ...), so the objects of both robots link into one program
 * (two_robots_main.c) without a clash. Per robot: the closed loop of loop_main.c (controller +
 * simulated plant on the scenario's line path), one tick per call, so the main program can
 * interleave the two controllers.
 */
#include <stdio.h>

#include "cobot_ctrl.h"
#include "cobot_scenario.h"
#include "cobot_sim.h"

/* the program's state for this robot (the program's, not the library's) */
static cobot_ctrl ctrl;
static cobot_sim sim;
static cobot_params prm;
static long faults;

int COBOT_SYM(two_robots_init)(void);
int COBOT_SYM(two_robots_tick)(int last);
void COBOT_SYM(two_robots_report)(long steps);

/* init as loop_main.c: scenario parameters, the line path, the plant on the desired motion */
int COBOT_SYM(two_robots_init)(void)
{
    casadi_real q0[COBOT_N], qd0[COBOT_N];
    cobot_scenario_params(&prm);
    if (!cobot_scenario_path("line", &prm.path, q0)) return 0;
    if (cobot_ctrl_init(&ctrl, &prm, q0) != COBOT_OK) return 0;
    if (cobot_ctrl_desired_rate(&ctrl, qd0) & COBOT_FAULTS) return 0;
    return cobot_sim_init(&sim, q0, qd0) == COBOT_OK;
}

/* one tick of the controller and, unless `last`, one plant step; 0 when the plant failed */
int COBOT_SYM(two_robots_tick)(int last)
{
    casadi_real u[COBOT_N];
    cobot_status st = cobot_ctrl_step(&ctrl, sim.q, sim.qd, u);
    if (st & COBOT_FAULTS) faults += 1;
    return last || cobot_sim_step(&sim, u, prm.dt) == COBOT_OK;
}

/* the desired and the plant joints of the last tick, as the loop program's row of that tick */
void COBOT_SYM(two_robots_report)(long steps)
{
    int i;
    printf("%s: joints %d, steps %ld, faulted ticks %ld, t %.6f, q_d", CC_STR(COBOT_ROBOT), COBOT_N, steps, faults,
           (double)ctrl.last.k * (double)prm.dt);
    for (i = 0; i < COBOT_N; ++i) printf(" %.17g", (double)ctrl.last.q_d[i]);
    printf(", q");
    for (i = 0; i < COBOT_N; ++i) printf(" %.17g", (double)sim.q[i]);
    printf("\n");
}
