/* cobot_sim.h - the simulated plant of the simulation builds (not part of the control library).
 *
 * One call advances the plant of eq. (20) by one RK4 step of dt with the torque u held
 * (<robot>_plant_rk4, zero-order hold), as cobot_casadi/control.py does; cobot_sim_pose gives the
 * tool pose of the current q (<robot>_fk).
 */
#ifndef COBOT_SIM_H
#define COBOT_SIM_H

#include "cobot_robot.h"
#include "cobot_status.h"

/* the short names: macros of the robot-prefixed ones (cobot_robot.h) */
#define cobot_sim COBOT_SYM(sim)
#define cobot_sim_init COBOT_SYM(sim_init)
#define cobot_sim_step COBOT_SYM(sim_step)
#define cobot_sim_pose COBOT_SYM(sim_pose)

#define COBOT_SIM_SZ_ARG CC_MAX(CC_MAC(PLANT_RK4_SZ_ARG), CC_MAC(FK_SZ_ARG))
#define COBOT_SIM_SZ_RES CC_MAX(CC_MAC(PLANT_RK4_SZ_RES), CC_MAC(FK_SZ_RES))
#define COBOT_SIM_SZ_IW CC_MAX(CC_MAX(CC_MAC(PLANT_RK4_SZ_IW), CC_MAC(FK_SZ_IW)), 1)
#define COBOT_SIM_SZ_W CC_MAX(CC_MAX(CC_MAC(PLANT_RK4_SZ_W), CC_MAC(FK_SZ_W)), 1)

typedef struct {
    casadi_real q[COBOT_N];   /* joint positions, rad */
    casadi_real qd[COBOT_N];  /* joint velocities, rad/s */
    casadi_real gcomp;        /* 1: ideal gravity compensation inside the plant; 0: a real plant */
    const casadi_real *arg[COBOT_SIM_SZ_ARG];
    casadi_real *res[COBOT_SIM_SZ_RES];
    casadi_int iw[COBOT_SIM_SZ_IW];
    casadi_real w[COBOT_SIM_SZ_W];
} cobot_sim;

/* Start at rest-or-moving state (q0, qd0); COBOT_NULL_POINTER, COBOT_Q_NOT_FINITE /
 * COBOT_QD_NOT_FINITE for NaN/Inf, COBOT_WORK_TOO_SMALL, COBOT_BAD_LAYOUT. */
cobot_status cobot_sim_init(cobot_sim *sim, const casadi_real q0[COBOT_N], const casadi_real qd0[COBOT_N]);

/* One RK4 step of dt with u held; COBOT_NOT_FINITE for a NaN/Inf u or dt, or if the state left
 * the finite numbers. */
cobot_status cobot_sim_step(cobot_sim *sim, const casadi_real u[COBOT_N], casadi_real dt);

/* World -> tool transform of the current q, 4x4 column-major. */
cobot_status cobot_sim_pose(cobot_sim *sim, casadi_real T[16]);

#endif /* COBOT_SIM_H */
