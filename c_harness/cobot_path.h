/* cobot_path.h - the desired end-effector paths of the paper's section 4, in C.
 *
 * The same formulas as cobot_casadi/loops/paths.py (tested against it to 1e-15):
 *   time law, eq. (26):  s(t) = t/tf - sin(2 pi t/tf)/(2 pi),  s' = (1 - cos(2 pi t/tf))/tf,
 *                        s'' = (2 pi/tf) sin(2 pi t/tf)/tf;  outside [0, tf] the path holds its end
 *   orientation:         eta2(t) = eta2_start + s(t) (eta2_end - eta2_start)   (RPY, R = Rz Ry Rx)
 *   line:                p(s) = A + s (B - A)
 *   half circle:         p(s) = C + cos(pi s) u + sin(pi s) v,  C = (A + B)/2, u = A - C,
 *                        v = |u| b_perp/|b_perp| with b_perp the part of `bulge` orthogonal to u
 * eta = [x, y, z, psi, theta, phi]; eta_dot and eta_ddot are the analytic derivatives.
 */
#ifndef COBOT_PATH_H
#define COBOT_PATH_H

#include "cobot_robot.h"
#include "cobot_status.h"

#define COBOT_PATH_LINE 0
#define COBOT_PATH_HALF_CIRCLE 1
/* no built-in path: the controller is driven by cobot_ctrl_step_target / _step_setpoint only
 * (cobot_ctrl_step then faults with COBOT_NO_PATH); cobot_path_init refuses it */
#define COBOT_PATH_NONE 2

/* the short names: macros of the robot-prefixed ones (cobot_robot.h) */
#define cobot_path_spec COBOT_SYM(path_spec)
#define cobot_path COBOT_SYM(path)
#define cobot_path_init COBOT_SYM(path_init)
#define cobot_path_eval COBOT_SYM(path_eval)

/* A path as data (all of it is a parameter: nothing about the paper's points is compiled in). */
typedef struct {
    int kind;                  /* COBOT_PATH_LINE or COBOT_PATH_HALF_CIRCLE */
    casadi_real A[3];          /* start point, m (world) */
    casadi_real B[3];          /* end point, m */
    casadi_real bulge[3];      /* half circle: the side the circle bulges to (not parallel to AB) */
    casadi_real eta2_start[3]; /* RPY [psi, theta, phi] at t = 0, rad */
    casadi_real eta2_end[3];   /* RPY at t = tf, rad */
    casadi_real tf;            /* duration, s (> 0) */
} cobot_path_spec;

/* A path ready to evaluate (cobot_path_init fills it; treat it as read-only). */
typedef struct {
    cobot_path_spec spec;
    casadi_real d[3];     /* B - A */
    casadi_real d_eta2[3];/* eta2_end - eta2_start */
    casadi_real C[3];     /* half circle: centre */
    casadi_real u[3];     /* half circle: C -> A */
    casadi_real v[3];     /* half circle: in-plane, orthogonal to u, same length */
} cobot_path;

/* Validate `spec` and precompute: COBOT_OK, COBOT_NULL_POINTER or COBOT_BAD_PATH (NaN/Inf,
 * unknown kind, tf <= 0, A == B for the circle, bulge parallel to AB). */
cobot_status cobot_path_init(cobot_path *path, const cobot_path_spec *spec);

/* eta, eta_dot, eta_ddot (6 each) at time t (s). Any output pointer may be NULL. For t <= 0 and
 * t >= tf the path is at rest at its start / end (the outputs do not depend on t there). */
void cobot_path_eval(const cobot_path *path, casadi_real t, casadi_real eta[6], casadi_real eta_dot[6],
                     casadi_real eta_ddot[6]);

#endif /* COBOT_PATH_H */
