/* cobot_status.h - the status word returned by every call of the C harness.
 *
 * A status is a set of bits; 0 is "ok". One cause, one bit. Four groups:
 *   info      (COBOT_INFO)      the step ran normally; these only report;
 *   reaction  (COBOT_REACTION)  on a faulted step exactly one of them says what the command is;
 *   fault     (COBOT_FAULTS)    a tick could not run: the fault reaction replaced the command and the
 *                               desired motion did not advance (q_d and k unchanged);
 *   config    (COBOT_CONFIG)    init (or reset) refused its arguments; init adds COBOT_NOT_INITIALISED.
 * The type has at least 32 bits (unsigned long), so the bit values are portable C99.
 */
#ifndef COBOT_STATUS_H
#define COBOT_STATUS_H

#include "cobot_robot.h"

typedef unsigned long cobot_status;

#define COBOT_OK 0ul

/* --- info --- */
/* the Jacobian is near-singular and the damped least-squares step of eq. (12) was used
 * (the same bit as status 1 of <robot>_ik_step) */
#define COBOT_DAMPED 0x00000001ul
/* the command was clipped to +-tau_max (only when saturation is switched on) */
#define COBOT_SATURATED 0x00000002ul
/* ik_method COBOT_IK_QP: a bound of the QP's box was active in one of the tick's QP calls (status 32
 * of <robot>_ik_step_qp): the joint motion differs from eq. (19) there, the joints stay inside */
#define COBOT_QP_BOUND_ACTIVE 0x00000004ul
/* ik_method COBOT_IK_QP: the task was infeasible inside the box in one of the tick's QP calls
 * (status 16): the least-squares compromise was used, the pose error grows, the joints stay inside */
#define COBOT_QP_TASK_INFEASIBLE 0x00000008ul

/* --- reaction: what the command of a faulted step is (params.fault_reaction) --- */
/* u = g(q), the generated <robot>_gravity at the measured q (clipped when saturating) */
#define COBOT_GRAVITY_HOLD 0x00000010ul
/* u = 0 (asked for, or gravity hold was asked for but g(q) could not be computed: q not finite) */
#define COBOT_ZERO_TORQUE 0x00000020ul
/* u = the last command of a fault-free tick (init: g(q0)) */
#define COBOT_HELD 0x00000040ul

/* --- info (continued) --- */
/* ik_method COBOT_IK_QP: a QP call ended at its iteration cap (status 8; its q-dot is still inside
 * the box, an unconverged iterate) */
#define COBOT_QP_ITERATION_CAP 0x00000080ul

/* --- faults of a tick --- */
/* a measured joint position q_i is NaN or +-Inf */
#define COBOT_Q_NOT_FINITE 0x00000100ul
/* a measured joint velocity qd_i is NaN or +-Inf */
#define COBOT_QD_NOT_FINITE 0x00000200ul
/* a measured joint is outside [q_min, q_max] (init, reset: the start configuration q0 is) */
#define COBOT_JOINT_LIMIT 0x00000400ul
/* the next desired joints q_d(t_{k+1}) of the IK integration would leave [q_min, q_max] */
#define COBOT_DESIRED_LIMIT 0x00000800ul
/* RPY singularity, |cos(pitch)| < cos_theta_min at q_d with the paper's RPY error (eq. 9) */
#define COBOT_RPY_SINGULAR 0x00001000ul
/* a result (q_d, qd_d, qdd_d, u or an IK output) came out NaN or Inf, e.g. from huge inputs */
#define COBOT_NOT_FINITE 0x00002000ul
/* a setpoint given to step_target / step_setpoint is NaN or +-Inf */
#define COBOT_BAD_TARGET 0x00004000ul
/* a pointer argument is NULL */
#define COBOT_NULL_POINTER 0x00008000ul
/* the controller was not (successfully) initialised */
#define COBOT_NOT_INITIALISED 0x00010000ul
/* cobot_ctrl_step (or desired_rate) on a controller configured without a path (COBOT_PATH_NONE) */
#define COBOT_NO_PATH 0x00020000ul

/* --- configuration, from init and reset --- */
/* dt is not a finite number > 0, or the integrator is unknown */
#define COBOT_BAD_DT 0x00100000ul
/* a gain K_i, Kp_i or Kd_i is NaN, +-Inf or negative */
#define COBOT_BAD_GAINS 0x00200000ul
/* a limit is NaN, q_min_i >= q_max_i, or (with saturation) tau_max_i is NaN or negative */
#define COBOT_BAD_LIMITS 0x00400000ul
/* an IK weight is bad: W_i <= 0 or not finite, c_i, alpha, lambda0, w0, cos_theta_min not finite
 * or (lambda0, w0, cos_theta_min) negative, or an unknown orientation mode; during a tick: the
 * generated IK step reported bad weights (its status bit 4) */
#define COBOT_BAD_WEIGHTS 0x00800000ul
/* the path spec is bad: NaN/Inf, unknown kind, tf <= 0, A == B for the circle, bulge parallel to AB */
#define COBOT_BAD_PATH 0x01000000ul
/* params.fault_reaction is not one of COBOT_REACT_* */
#define COBOT_BAD_REACTION 0x02000000ul
/* the generated code does not have the layout this harness was built for (casadi_real size,
 * numbers of inputs/outputs, the dense parameter vector) */
#define COBOT_BAD_LAYOUT 0x04000000ul
/* a work array of the controller is smaller than the generated code needs (<fn>_work()) */
#define COBOT_WORK_TOO_SMALL 0x08000000ul
/* reset: the tick index is outside [0, COBOT_TICK_MAX] */
#define COBOT_BAD_TICK 0x10000000ul
/* params.ik_method is not one of COBOT_IK_*, or (COBOT_IK_QP) a QP parameter is bad: qd_max_i not
 * finite or <= 0, qp_gamma not finite or <= 0, qp_gamma * dt above COBOT_QP_GAMMA_DT_MAX,
 * qp_lambda_task not finite or <= 0, qp_tol not finite or < 0, qp_warm not 0 or 1, or the QP
 * method not compiled in (COBOT_IK_QP_ENABLED 0) */
#define COBOT_BAD_IK_METHOD 0x20000000ul

#define COBOT_INFO \
    (COBOT_DAMPED | COBOT_SATURATED | COBOT_QP_BOUND_ACTIVE | COBOT_QP_TASK_INFEASIBLE | COBOT_QP_ITERATION_CAP)
#define COBOT_REACTION (COBOT_GRAVITY_HOLD | COBOT_ZERO_TORQUE | COBOT_HELD)
#define COBOT_FAULTS (COBOT_Q_NOT_FINITE | COBOT_QD_NOT_FINITE | COBOT_JOINT_LIMIT | COBOT_DESIRED_LIMIT | \
                      COBOT_RPY_SINGULAR | COBOT_NOT_FINITE | COBOT_BAD_TARGET | COBOT_NULL_POINTER | \
                      COBOT_NOT_INITIALISED | COBOT_NO_PATH | COBOT_BAD_WEIGHTS)
#define COBOT_CONFIG (COBOT_BAD_DT | COBOT_BAD_GAINS | COBOT_BAD_LIMITS | COBOT_BAD_WEIGHTS | COBOT_BAD_PATH | \
                      COBOT_BAD_REACTION | COBOT_BAD_LAYOUT | COBOT_WORK_TOO_SMALL | COBOT_BAD_TICK | \
                      COBOT_BAD_IK_METHOD)
/* every bit a status can have */
#define COBOT_ALL_BITS (COBOT_INFO | COBOT_REACTION | COBOT_FAULTS | COBOT_CONFIG)
/* the highest bit (for loops over the bits) */
#define COBOT_LAST_BIT COBOT_BAD_IK_METHOD

/* Name of one status bit ("ok" for 0, "unknown" for anything else). */
#define cobot_status_name COBOT_SYM(status_name)
const char *cobot_status_name(cobot_status bit);

#endif /* COBOT_STATUS_H */
