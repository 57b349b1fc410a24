/* cobot_ctrl.h - the firmware-style control loop around the generated code.
 *
 * One tick k (period dt, time t_k = k dt) of cobot_ctrl_step:
 *   1. the desired pose eta_d, eta_d_dot, eta_d_ddot from the path (eq. 26; cobot_path.h);
 *   2. one call of <robot>_ik_step_rate at the desired joints q_d: qd_d of eq. (19) (bit for bit
 *      the output of <robot>_ik_step, and the first RK4 stage of 4.), its time derivative qdd_d
 *      and the IK diagnostics and status;
 *   3. the computed-torque command of eq. (25) (<robot>_computed_torque) from the measured q, qd;
 *      optionally clipped to +-tau_max;
 *   4. q_d integrated to t_{k+1} (eq. 18) by RK4 (stages at t, t + dt/2, t + dt/2, t + dt) or
 *      explicit Euler, exactly as cobot_casadi/loops/ik_loop.py.
 * Then the checks: on any fault (COBOT_FAULTS) the step returns the last safe command with
 * COBOT_HELD and leaves the state (q_d, k) unchanged: the desired motion pauses until the fault
 * clears (or cobot_ctrl_reset restarts it). The plant is not part of this library (cobot_sim.h).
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

#define COBOT_MODE_RPY 0      /* the paper's RPY orientation error */
#define COBOT_MODE_ROTATION 1 /* rotation-matrix error, free of the RPY singularity */

/* The static parameter block (copied and validated by cobot_ctrl_init). Units: s, m, rad, N m. */
typedef struct {
    casadi_real dt;               /* control period, s (> 0) */
    int integrator;               /* COBOT_RK4 or COBOT_EULER */
    /* inverse kinematics, eq. (19) */
    casadi_real K[6];             /* feedback gain per task row [x y z psi theta phi], 1/s */
    casadi_real W[COBOT_N];       /* diagonal of the weighting matrix W of eq. (12), > 0 */
    casadi_real c[COBOT_N];       /* weights c_i of eq. (16) */
    casadi_real alpha;            /* alpha of eq. (15) */
    casadi_real lambda0;          /* largest damping of the damped least squares */
    casadi_real w0;               /* manipulability below which the damping starts */
    int orientation_mode;         /* COBOT_MODE_RPY or COBOT_MODE_ROTATION */
    casadi_real cos_theta_min;    /* |cos pitch| below which COBOT_RPY_SINGULAR is reported */
    /* computed torque, eq. (25) */
    casadi_real Kp[COBOT_N];      /* 1/s^2 */
    casadi_real Kd[COBOT_N];      /* 1/s */
    /* limits */
    casadi_real q_min[COBOT_N];   /* rad */
    casadi_real q_max[COBOT_N];   /* rad */
    casadi_real tau_max[COBOT_N]; /* N m (used when saturate != 0) */
    int saturate;                 /* clip the command to +-tau_max */
    cobot_path_spec path;         /* the desired end-effector path */
} cobot_params;

/* work arrays of the generated functions called by a tick, sized from the generated macros */
/* (COBOT_SZ_*_OVERRIDE: a test builds a too-small work struct to see init refuse it) */
#ifdef COBOT_SZ_RES_OVERRIDE
#define COBOT_SZ_RES COBOT_SZ_RES_OVERRIDE
#else
#define COBOT_SZ_RES CC_MAX(CC_MAX(CC_MAC(IK_STEP_SZ_RES), CC_MAC(IK_STEP_RATE_SZ_RES)), CC_MAC(COMPUTED_TORQUE_SZ_RES))
#endif
#define COBOT_SZ_ARG CC_MAX(CC_MAX(CC_MAC(IK_STEP_SZ_ARG), CC_MAC(IK_STEP_RATE_SZ_ARG)), CC_MAC(COMPUTED_TORQUE_SZ_ARG))
#define COBOT_SZ_IW \
    CC_MAX(CC_MAX(CC_MAX(CC_MAC(IK_STEP_SZ_IW), CC_MAC(IK_STEP_RATE_SZ_IW)), CC_MAC(COMPUTED_TORQUE_SZ_IW)), 1)
#define COBOT_SZ_W CC_MAX(CC_MAX(CC_MAX(CC_MAC(IK_STEP_SZ_W), CC_MAC(IK_STEP_RATE_SZ_W)), CC_MAC(COMPUTED_TORQUE_SZ_W)), 1)

typedef struct {
    const casadi_real *arg[COBOT_SZ_ARG];
    casadi_real *res[COBOT_SZ_RES];
    casadi_int iw[COBOT_SZ_IW];
    casadi_real w[COBOT_SZ_W];
} cobot_work;

/* What one tick computed (for logging; filled by every cobot_ctrl_step). */
typedef struct {
    long k;                        /* tick index of the desired motion */
    casadi_real t;                 /* t_k = k dt, s */
    casadi_real eta_d[6];          /* desired pose at t_k */
    casadi_real eta_d_dot[6];
    casadi_real q_d[COBOT_N];      /* desired joints at t_k */
    casadi_real qd_d[COBOT_N];     /* eq. (19) at (q_d, t_k) */
    casadi_real qdd_d[COBOT_N];    /* its time derivative */
    casadi_real u[COBOT_N];        /* the command returned (the held one on a fault) */
    casadi_real eta[6];            /* the pose eta(q_d) = [p, RPY] of the desired joints */
    casadi_real e_pos;             /* IK position error |p_d - p(q_d)|, m */
    casadi_real e_rot;             /* IK rotation angle error, rad */
    casadi_real w;                 /* weighted manipulability at q_d */
    casadi_real lambda2;           /* damping used */
    casadi_real cos_theta;         /* cos of the pitch at q_d */
    cobot_status status;
} cobot_tick;

typedef struct {
    cobot_params prm;              /* validated copy */
    cobot_path path;
    casadi_real p_ik[COBOT_N_P];   /* the parameter vector of <robot>_ik_step */
    long k;                        /* ticks done */
    casadi_real q_d[COBOT_N];      /* desired joints at t_k */
    casadi_real u_safe[COBOT_N];   /* last safe command (init: g(q0), the torque that holds q0) */
    int initialised;
    cobot_tick last;
    cobot_work work;
} cobot_ctrl;

/* Validate `prm`, pack the IK parameters, check the work arrays against <fn>_work() and the
 * generated layout, start the desired motion at q0 (t = 0). Returns COBOT_OK, COBOT_BAD_INPUT,
 * COBOT_BAD_PARAMS or COBOT_WORK_TOO_SMALL; on failure the controller stays unusable. */
cobot_status cobot_ctrl_init(cobot_ctrl *ctrl, const cobot_params *prm, const casadi_real q0[COBOT_N]);

/* Restart the desired motion at q_d = q0 and tick k in [0, COBOT_TICK_MAX] (keeps the parameters
 * and the held command): the way out of a latched fault such as an RPY singularity at q_d. */
cobot_status cobot_ctrl_reset(cobot_ctrl *ctrl, const casadi_real q0[COBOT_N], long k);

/* The desired joint velocity qd_d = q̇(q_d, t_k) the next step will use (eq. 19 at the current
 * desired state; nothing changes): e.g. to start a plant on the desired motion. */
cobot_status cobot_ctrl_desired_rate(cobot_ctrl *ctrl, casadi_real qd_d[COBOT_N]);

/* One tick: measured joints q, qd in, command u out (always written, always finite). */
cobot_status cobot_ctrl_step(cobot_ctrl *ctrl, const casadi_real q[COBOT_N], const casadi_real qd[COBOT_N],
                             casadi_real u[COBOT_N]);

#endif /* COBOT_CTRL_H */
