/* cobot_ctrl.h - the firmware-style control loop around the generated code.
 *
 * Two layers. The core, cobot_ctrl_step_setpoint (and its short form cobot_ctrl_step_target),
 * takes the desired pose from the caller (a planner, a fieldbus); one tick k (period dt) of it:
 *   1. one call of <robot>_ik_step_rate at the desired joints q_d with the setpoint eta_d,
 *      eta_d_dot, eta_d_ddot of t_k: qd_d of eq. (19) (bit for bit the output of <robot>_ik_step,
 *      and the first RK4 stage of 3.), its time derivative qdd_d and the IK diagnostics and status;
 *   2. the computed-torque command of eq. (25) (<robot>_computed_torque) from the measured q, qd;
 *      optionally clipped to +-tau_max;
 *   3. q_d integrated to t_{k+1} (eq. 18) by RK4 (stages at t, t + dt/2, t + dt/2, t + dt, with the
 *      setpoint's values at t + dt/2 and t + dt) or explicit Euler, as cobot_casadi/loops/ik_loop.py.
 * The path generator is an optional layer above it: cobot_ctrl_step evaluates the built-in path
 * (eq. 26; cobot_path.h) at t_k, t_k + dt/2 and t_k + dt and runs the same core, so the two are
 * the same arithmetic (bit for bit).
 * The IK method (params.ik_method): COBOT_IK_NULLSPACE (default, the value 0: eq. 19, the paper's),
 * COBOT_IK_PINV (eq. 19 with alpha = 0) or COBOT_IK_QP (<robot>_ik_step_qp: eq. 19 as a QP with the
 * joint limits as hard bounds). With the QP, 1. is one QP call at q_d (qd_d, the diagnostics, the
 * status) plus one <robot>_ik_step_rate call for qdd_d (the time derivative of eq. 19's q-dot: the
 * QP's own where no bound is active), and the RK4 stages of 3. are QP calls too, all four with the
 * box evaluated at q_d (the frozen box, q_ref = q_k) and each warm-started from the previous call's
 * task multiplier y (kept in cobot_ctrl across ticks), as ik_loop.run_path with a QPParams; with
 * qp_gamma * dt <= 1 every stage state and q_d(t_{k+1}) stay inside [q_min, q_max].
 * Then the checks: on any fault (COBOT_FAULTS) the command is the fault reaction chosen in the
 * parameters (COBOT_REACT_*; exactly one of the COBOT_REACTION bits says which) and the state (q_d,
 * k) stays unchanged: the desired motion pauses until the fault clears (or cobot_ctrl_reset
 * restarts it). The plant is not part of this library (cobot_sim.h).
 *
 * Fault reaction (params.fault_reaction), default COBOT_REACT_GRAVITY (the value 0, so a zeroed
 * parameter block gets it):
 *   COBOT_REACT_GRAVITY  u = g(q) of the generated <robot>_gravity at the measured q: the arm holds
 *                        itself where it is (no fall, no push); when g(q) cannot be computed
 *                        (q NaN/Inf or g not finite) u = 0 (COBOT_ZERO_TORQUE);
 *   COBOT_REACT_ZERO     u = 0: the arm falls under gravity (for a brake-equipped arm whose brakes
 *                        engage on the fault);
 *   COBOT_REACT_HOLD     u = the last command of a fault-free tick (init: g(q0)): the behaviour of
 *                        earlier versions; that command may be the one that drove the joint over
 *                        its limit, which is why it is not the default.
 * With saturation on, the gravity and hold commands are clipped to +-tau_max as well.
 *
 * Time: the controller counts integer ticks k (0 .. COBOT_TICK_MAX, 24.8 days at 1 kHz); it never
 * forms a time beyond the built-in path: the path gets t_k = k dt as casadi_real while it moves
 * (at most COBOT_PATH_TICKS_MAX ticks, where k dt is exact to the period also in float) and its
 * end time from then on, where it is at rest. t_k = k dt for logging: from cobot_tick.k, in double.
 *
 * Names: every function and type below is reached by its short name (cobot_ctrl_step), a macro of
 * the robot-prefixed external symbol (cobot7_ctrl_step): see cobot_robot.h.
 *
 * Memory: everything lives in the caller's cobot_ctrl (no heap, no globals, no static state); the
 * work arrays are sized at compile time from the generated <FN>_SZ_* macros and checked against
 * the generated <fn>_work() at init.
 */
#ifndef COBOT_CTRL_H
#define COBOT_CTRL_H

#include "cobot_path.h"
#include "cobot_robot.h"
#include "cobot_status.h"

#define COBOT_RK4 0   /* classical RK4, the default of the Python loop */
#define COBOT_EULER 1 /* explicit Euler, as in the paper */

/* the largest tick index (fits a 32-bit long; 24.8 days at 1 kHz) */
#define COBOT_TICK_MAX 2147483646L
/* the longest built-in path in ticks (tf / dt): in float 2^24 (4.66 h at 1 kHz), the last integer
 * tick count a float holds exactly, so that every path time k dt is one rounding of an exact
 * product; in double COBOT_TICK_MAX. Longer paths are refused with COBOT_BAD_PATH. */
#define COBOT_PATH_TICKS_MAX (sizeof(casadi_real) < sizeof(double) ? 16777216L : COBOT_TICK_MAX)

#define COBOT_MODE_RPY 0      /* the paper's RPY orientation error */
#define COBOT_MODE_ROTATION 1 /* rotation-matrix error, free of the RPY singularity */

#define COBOT_REACT_GRAVITY 0 /* default: u = g(q) at the measured q (u = 0 if q is not finite) */
#define COBOT_REACT_ZERO 1    /* u = 0 */
#define COBOT_REACT_HOLD 2    /* u = the last command of a fault-free tick */

#define COBOT_IK_NULLSPACE 0 /* default: eq. (19), the paper's null-space method */
#define COBOT_IK_QP 1        /* <robot>_ik_step_qp: eq. (19) as a QP with hard joint bounds */
#define COBOT_IK_PINV 2      /* eq. (19) with alpha = 0: the damped pseudoinverse alone */

/* The QP method is compiled in unless the build says -DCOBOT_IK_QP_ENABLED=0 (a firmware that does
 * not need it saves its flash; ik_method COBOT_IK_QP is then refused with COBOT_BAD_IK_METHOD). */
#ifndef COBOT_IK_QP_ENABLED
#define COBOT_IK_QP_ENABLED 1
#endif
/* the largest qp_gamma * dt: 1 less 4 units in the last place of casadi_real (the room the proof of
 * the frozen box needs for its roundings, docs/ik.md; ik_qp.GAMMA_DT_MAX = 1 - 2^-50 in double) */
#define COBOT_QP_GAMMA_DT_MAX \
    (sizeof(casadi_real) < sizeof(double) ? (casadi_real)0.99999952316284180 : (casadi_real)0.99999999999999911)

/* the short names of the types and functions: macros of the robot-prefixed ones */
#define cobot_params COBOT_SYM(params)
#define cobot_work COBOT_SYM(work)
#define cobot_setpoint COBOT_SYM(setpoint)
#define cobot_tick COBOT_SYM(tick)
#define cobot_ctrl COBOT_SYM(ctrl)
#define cobot_ctrl_init COBOT_SYM(ctrl_init)
#define cobot_ctrl_reset COBOT_SYM(ctrl_reset)
#define cobot_ctrl_desired_rate COBOT_SYM(ctrl_desired_rate)
#define cobot_ctrl_step COBOT_SYM(ctrl_step)
#define cobot_ctrl_step_target COBOT_SYM(ctrl_step_target)
#define cobot_ctrl_step_setpoint COBOT_SYM(ctrl_step_setpoint)

/* The static parameter block (copied and validated by cobot_ctrl_init). Units: s, m, rad, N m. */
typedef struct {
    casadi_real dt;               /* control period, s (> 0) */
    int integrator;               /* COBOT_RK4 or COBOT_EULER */
    /* inverse kinematics, eq. (19) */
    casadi_real K[6];             /* feedback gain per task row [x y z psi theta phi], 1/s (>= 0) */
    casadi_real W[COBOT_N];       /* diagonal of the weighting matrix W of eq. (12), > 0 */
    casadi_real c[COBOT_N];       /* weights c_i of eq. (16) */
    casadi_real alpha;            /* alpha of eq. (15) */
    casadi_real lambda0;          /* largest damping of the damped least squares */
    casadi_real w0;               /* manipulability below which the damping starts */
    int orientation_mode;         /* COBOT_MODE_RPY or COBOT_MODE_ROTATION */
    casadi_real cos_theta_min;    /* |cos pitch| below which COBOT_RPY_SINGULAR is reported */
    /* computed torque, eq. (25) */
    casadi_real Kp[COBOT_N];      /* 1/s^2 (>= 0) */
    casadi_real Kd[COBOT_N];      /* 1/s (>= 0) */
    /* limits (a continuous joint may have q_min = -HUGE_VAL, q_max = HUGE_VAL) */
    casadi_real q_min[COBOT_N];   /* rad */
    casadi_real q_max[COBOT_N];   /* rad */
    casadi_real tau_max[COBOT_N]; /* N m (used when saturate != 0) */
    int saturate;                 /* clip the command to +-tau_max */
    int fault_reaction;           /* COBOT_REACT_GRAVITY (default, 0), COBOT_REACT_ZERO or COBOT_REACT_HOLD */
    /* the IK method and the QP's parameters (read only with COBOT_IK_QP; the QP's box is
     * [q_min, q_max] above and the speed limits qd_max) */
    int ik_method;                /* COBOT_IK_NULLSPACE (default, 0), COBOT_IK_QP or COBOT_IK_PINV */
    casadi_real qd_max[COBOT_N];  /* speed limits, rad/s (> 0) */
    casadi_real qp_gamma;         /* 1/s: position limits -> velocity bounds; 0 < qp_gamma dt <= COBOT_QP_GAMMA_DT_MAX */
    casadi_real qp_lambda_task;   /* slack of the QP's stage 2 when the task is infeasible in the box (> 0) */
    casadi_real qp_tol;           /* convergence tolerance of the QP's dual gradient (>= 0) */
    int qp_warm;                  /* 1: warm-start each QP call from the previous call's y; 0: not */
    cobot_path_spec path;         /* the built-in path (kind COBOT_PATH_NONE: none) */
} cobot_params;

/* work arrays of the generated functions called by a tick, sized from the generated macros */
/* (COBOT_SZ_*_OVERRIDE: a test builds a too-small work struct to see init refuse it) */
#define CC_MAX4(a, b, c, d) CC_MAX(CC_MAX(a, b), CC_MAX(c, d))
#if COBOT_IK_QP_ENABLED
#define CC_QP_SZ(what) CC_MAC(CC_CAT(IK_STEP_QP_SZ_, what))
#else
#define CC_QP_SZ(what) 0
#endif
#ifdef COBOT_SZ_RES_OVERRIDE
#define COBOT_SZ_RES COBOT_SZ_RES_OVERRIDE
#else
#define COBOT_SZ_RES \
    CC_MAX(CC_MAX4(CC_MAC(IK_STEP_SZ_RES), CC_MAC(IK_STEP_RATE_SZ_RES), CC_MAC(COMPUTED_TORQUE_SZ_RES), \
                   CC_MAC(GRAVITY_SZ_RES)), CC_QP_SZ(RES))
#endif
#define COBOT_SZ_ARG \
    CC_MAX(CC_MAX4(CC_MAC(IK_STEP_SZ_ARG), CC_MAC(IK_STEP_RATE_SZ_ARG), CC_MAC(COMPUTED_TORQUE_SZ_ARG), \
                   CC_MAC(GRAVITY_SZ_ARG)), CC_QP_SZ(ARG))
#define COBOT_SZ_IW CC_MAX(CC_MAX(CC_MAX4(CC_MAC(IK_STEP_SZ_IW), CC_MAC(IK_STEP_RATE_SZ_IW), \
                                          CC_MAC(COMPUTED_TORQUE_SZ_IW), CC_MAC(GRAVITY_SZ_IW)), CC_QP_SZ(IW)), 1)
#define COBOT_SZ_W CC_MAX(CC_MAX(CC_MAX4(CC_MAC(IK_STEP_SZ_W), CC_MAC(IK_STEP_RATE_SZ_W), \
                                         CC_MAC(COMPUTED_TORQUE_SZ_W), CC_MAC(GRAVITY_SZ_W)), CC_QP_SZ(W)), 1)

typedef struct {
    const casadi_real *arg[COBOT_SZ_ARG];
    casadi_real *res[COBOT_SZ_RES];
    casadi_int iw[COBOT_SZ_IW];
    casadi_real w[COBOT_SZ_W];
} cobot_work;

/* The desired task-space motion over one tick, from the caller (eta = [x y z psi theta phi]).
 * eta_d, eta_d_dot, eta_d_ddot at t_k; the RK4 integrator also needs eta and eta_dot at
 * t_k + dt/2 (mid) and t_k + dt (next); Euler uses only the t_k values. */
typedef struct {
    casadi_real eta_d[6];
    casadi_real eta_d_dot[6];
    casadi_real eta_d_ddot[6];
    casadi_real eta_mid[6];
    casadi_real eta_mid_dot[6];
    casadi_real eta_next[6];
    casadi_real eta_next_dot[6];
} cobot_setpoint;

/* What one tick computed (for logging; filled by every step). */
typedef struct {
    long k;                        /* tick index of the desired motion: t_k = k dt */
    casadi_real eta_d[6];          /* desired pose at t_k */
    casadi_real eta_d_dot[6];
    casadi_real q_d[COBOT_N];      /* desired joints at t_k */
    casadi_real qd_d[COBOT_N];     /* eq. (19) at (q_d, t_k) */
    casadi_real qdd_d[COBOT_N];    /* its time derivative */
    casadi_real u[COBOT_N];        /* the command returned (the fault reaction on a fault) */
    casadi_real eta[6];            /* the pose eta(q_d) = [p, RPY] of the desired joints */
    casadi_real e_pos;             /* IK position error |p_d - p(q_d)|, m */
    casadi_real e_rot;             /* IK rotation angle error, rad */
    casadi_real w;                 /* weighted manipulability at q_d */
    casadi_real lambda2;           /* damping used */
    casadi_real cos_theta;         /* cos of the pitch at q_d */
    int qp_iterations;             /* COBOT_IK_QP: the most Newton iterations of the tick's QP calls (else 0) */
    cobot_status status;
} cobot_tick;

typedef struct {
    cobot_params prm;              /* validated copy */
    cobot_path path;               /* the built-in path (unused when has_path == 0) */
    int has_path;
    long k_end;                    /* the first tick with k dt >= tf: the path has ended */
    long k_mid_end;                /* the first tick with k dt + dt/2 >= tf */
    casadi_real p_ik[COBOT_N_P];   /* the parameter vector of <robot>_ik_step */
#if COBOT_IK_QP_ENABLED
    casadi_real p_qp[COBOT_N_PQP]; /* the parameter vector of <robot>_ik_step_qp (COBOT_IK_QP) */
    casadi_real qp_y[6];           /* the last QP call's task multiplier y of a fault-free tick (the warm start) */
#endif
    long k;                        /* ticks done */
    casadi_real q_d[COBOT_N];      /* desired joints at t_k */
    casadi_real u_last[COBOT_N];   /* last command of a fault-free tick (init: g(q0)) */
    int initialised;
    cobot_tick last;
    cobot_work work;
} cobot_ctrl;

/* Validate `prm`, pack the IK parameters, check the work arrays against <fn>_work() and the
 * generated layout, start the desired motion at q0 (t = 0). Returns COBOT_OK or every problem
 * found (COBOT_CONFIG bits, COBOT_Q_NOT_FINITE / COBOT_JOINT_LIMIT for q0, COBOT_NULL_POINTER)
 * together with COBOT_NOT_INITIALISED; on failure the controller stays unusable. */
cobot_status cobot_ctrl_init(cobot_ctrl *ctrl, const cobot_params *prm, const casadi_real q0[COBOT_N]);

/* Restart the desired motion at q_d = q0 and tick k in [0, COBOT_TICK_MAX] (keeps the parameters
 * and the last command): the way out of a latched fault such as an RPY singularity at q_d.
 * COBOT_OK, or COBOT_NOT_INITIALISED, COBOT_NULL_POINTER, COBOT_Q_NOT_FINITE, COBOT_JOINT_LIMIT,
 * COBOT_BAD_TICK (nothing changed). The QP's warm start restarts from y = 0. */
cobot_status cobot_ctrl_reset(cobot_ctrl *ctrl, const casadi_real q0[COBOT_N], long k);

/* The desired joint velocity qd_d = qdot(q_d, t_k) the next cobot_ctrl_step will use (eq. 19 at the
 * current desired state and the built-in path; nothing changes): e.g. to start a plant on the
 * desired motion. */
cobot_status cobot_ctrl_desired_rate(cobot_ctrl *ctrl, casadi_real qd_d[COBOT_N]);

/* One tick on the built-in path: measured joints q, qd in, command u out (always written when u
 * is not NULL, always finite). = cobot_path_eval at t_k, t_k + dt/2, t_k + dt, then
 * cobot_ctrl_step_setpoint. */
cobot_status cobot_ctrl_step(cobot_ctrl *ctrl, const casadi_real q[COBOT_N], const casadi_real qd[COBOT_N],
                             casadi_real u[COBOT_N]);

/* One tick on the caller's setpoint, all stages given (see cobot_setpoint). */
cobot_status cobot_ctrl_step_setpoint(cobot_ctrl *ctrl, const cobot_setpoint *sp, const casadi_real q[COBOT_N],
                                      const casadi_real qd[COBOT_N], casadi_real u[COBOT_N]);

/* One tick on the caller's setpoint at t_k only (the usual fieldbus setpoint): the RK4 stages take
 * the setpoint as a constant acceleration over the tick, eta(t_k + h) = eta_d + h (eta_d_dot +
 * (h/2) eta_d_ddot), eta_dot(t_k + h) = eta_d_dot + h eta_d_ddot, for h = dt/2 and dt. With Euler
 * it is exactly cobot_ctrl_step_setpoint; with RK4 it differs from the exact stages by O(dt^3). */
cobot_status cobot_ctrl_step_target(cobot_ctrl *ctrl, const casadi_real eta_d[6], const casadi_real eta_d_dot[6],
                                    const casadi_real eta_d_ddot[6], const casadi_real q[COBOT_N],
                                    const casadi_real qd[COBOT_N], casadi_real u[COBOT_N]);

#endif /* COBOT_CTRL_H */
