/* cobot_robot.h - which robot's generated code the harness is built on, and the name macros.
 *
 * The generated functions are prefixed by the robot name (cobot7_ik_step, COBOT7_IK_STEP_SZ_W).
 * The build selects the robot with two defines, both required:
 *     -DCOBOT_ROBOT=panda -DCOBOT_ROBOT_UPPER=PANDA   and   -I generated/panda
 * CC_FN(ik_step) is then panda_ik_step and CC_MAC(IK_STEP_SZ_W) is PANDA_IK_STEP_SZ_W.
 *
 * Every external symbol of the harness carries the same prefix (COBOT_SYM(ctrl_init) is
 * panda_ctrl_init): the headers declare the short names (cobot_ctrl_init, ...) as macros of the
 * prefixed ones, so a translation unit sees one robot, and one program can link the libraries of
 * several robots, each compiled with its own COBOT_ROBOT.
 */
#ifndef COBOT_ROBOT_H
#define COBOT_ROBOT_H

#if !defined(COBOT_ROBOT)
#error "define COBOT_ROBOT (the robot's name, e.g. -DCOBOT_ROBOT=cobot7)"
#include "cobot_robot_stop.h" /* no such file: ends the compilation at the line above */
#elif !defined(COBOT_ROBOT_UPPER)
#error "define COBOT_ROBOT_UPPER (the robot's name in capitals, e.g. -DCOBOT_ROBOT_UPPER=COBOT7)"
#include "cobot_robot_stop.h" /* no such file: ends the compilation at the line above */
#endif

#define CC_CAT_(a, b) a##b
#define CC_CAT(a, b) CC_CAT_(a, b)
#define CC_FN(suffix) CC_CAT(CC_CAT(COBOT_ROBOT, _), suffix)
#define CC_MAC(suffix) CC_CAT(CC_CAT(COBOT_ROBOT_UPPER, _), suffix)
#define CC_STR_(x) #x
#define CC_STR(x) CC_STR_(x)
#define CC_MAX(a, b) ((a) > (b) ? (a) : (b))

/* the external name of a harness symbol: <robot>_<name> */
#define COBOT_SYM(name) CC_FN(name)

/* the index header of the generated code: generated/<robot>/<robot>.h */
#include CC_STR(COBOT_ROBOT.h)

/* number of joints */
#define COBOT_N CC_MAC(N)
/* length of the parameter vector p of <robot>_ik_step (layout: cobot_casadi/ik.py): K (6), W (n),
 * c (n), alpha, lambda0, w0, mode, cos_theta_min; checked against the generated sparsity at init */
#define COBOT_N_P (6 + 2 * COBOT_N + 5)
/* length of the parameter vector p of <robot>_ik_step_qp (layout: cobot_casadi/symbolic/ik_qp.py
 * QPParams.vector): ik_step's p, q_min (n), q_max (n), qd_max (n), gamma, lambda_task, tol, warm */
#define COBOT_N_PQP (COBOT_N_P + 3 * COBOT_N + 4)

/* introspection entry points that CasADi exports from every generated file (not in the index
 * header); the harness checks the layout it was written for with them at init */
#define CC_DECLARE_INTROSPECTION(fn) \
    int CC_FN(CC_CAT(fn, _casadi_real_size))(void); \
    casadi_int CC_FN(CC_CAT(fn, _n_in))(void); \
    casadi_int CC_FN(CC_CAT(fn, _n_out))(void); \
    const casadi_int *CC_FN(CC_CAT(fn, _sparsity_in))(casadi_int i); \
    const casadi_int *CC_FN(CC_CAT(fn, _sparsity_out))(casadi_int i);
CC_DECLARE_INTROSPECTION(ik_step)
CC_DECLARE_INTROSPECTION(ik_step_rate)
CC_DECLARE_INTROSPECTION(ik_step_qp)
CC_DECLARE_INTROSPECTION(computed_torque)
CC_DECLARE_INTROSPECTION(gravity)
CC_DECLARE_INTROSPECTION(plant_rk4)
CC_DECLARE_INTROSPECTION(fk)

#endif /* COBOT_ROBOT_H */
