/* cobot_scenario.h - default parameters and the paper's two paths for the loop programs.
 * Implemented by the generated scenario_<robot>.c (python -m cobot_casadi.integrations.c_harness scenario). */
#ifndef COBOT_SCENARIO_H
#define COBOT_SCENARIO_H

#include "cobot_ctrl.h"

/* the short names: macros of the robot-prefixed ones (cobot_robot.h) */
#define cobot_scenario_params COBOT_SYM(scenario_params)
#define cobot_scenario_path COBOT_SYM(scenario_path)
#define cobot_scenario_singular COBOT_SYM(scenario_singular)

/* The defaults of the Python loops (gains, weights, limits, dt, RK4, gravity-hold fault reaction);
 * the path is left zeroed. */
void cobot_scenario_params(cobot_params *p);

/* Path `name` ("line" or "circle") of section 4 and its start configuration; 0 if unknown. */
int cobot_scenario_path(const char *name, cobot_path_spec *path, casadi_real q0[COBOT_N]);

/* Singular configuration i for the fuzzer: kind 0 Jacobian-singular, 1 RPY-singular; 0 past the end. */
int cobot_scenario_singular(int i, casadi_real q[COBOT_N], int *kind);

#endif /* COBOT_SCENARIO_H */
