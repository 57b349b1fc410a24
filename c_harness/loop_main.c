/* loop_main.c - the closed loop (controller + simulated plant) on one path, as CSV on stdout.
 *
 * The same program runs on the host and, built for the Cortex-M4F, under qemu-system-arm
 * (arguments and output through semihosting). Its columns are those of the Python control loop
 * (cobot_casadi/cmd_control.py write_csv): per tick k the plant state q, qd, the desired q_d,
 * qd_d, qdd_d, the command u (nan in the last row, as in Python), saturated, eta_d, the tool pose
 * eta of the plant, the position and rotation errors and q_d - q.
 *
 *   loop [--path line|circle] [--tf S] [--dt S] [--steps N] [--every M] [--q0 a,b,...]
 *        [--A x,y,z] [--B x,y,z] [--bulge x,y,z] [--eta2-start r,p,y] [--eta2-end r,p,y]
 *        [--integrator rk4|euler] [--mode rpy|rotation] [--saturate] [--no-rows] [--csv control|ik]
 *        [--drive path|setpoint|target] [--start-tick K] [--fault-reaction gravity|zero|hold]
 *        [--ik-method nullspace|qp|pinv] [--gamma G] [--qp-tol T] [--shrink-limits F]
 * --ik-method: the IK step (params.ik_method; default the scenario's, nullspace); --gamma: the QP's
 * gain qp_gamma (1/s); --qp-tol: its convergence tolerance qp_tol; --shrink-limits F (0 < F <= 1): every finite joint range scaled by F about its
 * middle and the weights c_i of eq. (16) divided by F^2 (analysis/compare.py: Phi on the shrunk
 * ranges), applied after --q0 and before init (the QP's box is then the shrunk limits).
 * --csv ik prints the columns of the Python IK loop instead (cobot_casadi/analysis/files.py write_ik_csv: the
 * desired motion q_d, its rate, eta_d, eta(q_d), errors, joint margins, w, lambda2, cos pitch, the
 * IK status bits 1 damped / 2 RPY singular).
 * --drive: how the controller gets its desired pose: path (default) cobot_ctrl_step on the built-in
 * path; setpoint: this program evaluates the same path (its own cobot_path) at t_k, t_k + dt/2,
 * t_k + dt and calls cobot_ctrl_step_setpoint; target: only eta_d, eta_d_dot, eta_d_ddot at t_k
 * into cobot_ctrl_step_target (the RK4 stages then take a constant acceleration over the tick).
 * --start-tick K: cobot_ctrl_reset(q0, K) after init (the clock starts at t = K dt).
 * Defaults: scenario_<robot>.c. Non-ok statuses and a summary go to stderr. Exit 0 when every
 * tick was ok (info bits allowed), 1 when a fault was met, 2 on a usage error.
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cobot_ctrl.h"
#include "cobot_math.h"
#include "cobot_scenario.h"
#include "cobot_sim.h"

#define NJ COBOT_N

#ifdef COBOT_FLOAT_OUTPUT
#define FMT "%.9g"
#else
#define FMT "%.17g"
#endif

static int usage(const char *msg)
{
    fprintf(stderr, "loop: %s\n", msg);
    return 2;
}

/* "a,b,c" -> n reals; 1 on success */
static int parse_list(const char *s, casadi_real *v, int n)
{
    int i;
    char *end;
    for (i = 0; i < n; ++i) {
        double x = strtod(s, &end);
        if (end == s) {
            return 0;
        }
        v[i] = (casadi_real)x;
        s = end;
        if (i < n - 1) {
            if (*s != ',') {
                return 0;
            }
            ++s;
        }
    }
    return *s == '\0';
}

static int parse_real(const char *s, casadi_real *v)
{
    return parse_list(s, v, 1);
}

static void put(casadi_real x)
{
    printf("," FMT, (double)x);
}

static void put_n(const casadi_real *x, int n)
{
    int i;
    for (i = 0; i < n; ++i) {
        put(x[i]);
    }
}

static void header(void)
{
    static const char *eta[6] = {"x", "y", "z", "psi", "theta", "phi"};
    static const char *groups[6] = {"q", "qd", "q_d", "qd_d", "qdd_d", "u"};
    int g, i;
    printf("t");
    for (g = 0; g < 6; ++g) {
        for (i = 1; i <= NJ; ++i) printf(",%s%d", groups[g], i);
    }
    printf(",saturated");
    for (i = 0; i < 6; ++i) printf(",eta_d_%s", eta[i]);
    for (i = 0; i < 6; ++i) printf(",eta_%s", eta[i]);
    printf(",e_pos_m,e_rot_rad");
    for (i = 1; i <= NJ; ++i) printf(",e_q%d", i);
    printf("\n");
}

/* R = Rz(psi) Ry(theta) Rx(phi), row-major */
static void rpy_matrix(const casadi_real *e, casadi_real R[3][3])
{
    casadi_real cz = cobot_cos(e[0]), sz = cobot_sin(e[0]), cy = cobot_cos(e[1]), sy = cobot_sin(e[1]), cx = cobot_cos(e[2]), sx = cobot_sin(e[2]);
    R[0][0] = cz * cy; R[0][1] = cz * sy * sx - sz * cx; R[0][2] = cz * sy * cx + sz * sx;
    R[1][0] = sz * cy; R[1][1] = sz * sy * sx + cz * cx; R[1][2] = sz * sy * cx - cz * sx;
    R[2][0] = -sy;     R[2][1] = cy * sx;                R[2][2] = cy * cx;
}

/* tool pose eta = [p, RPY] of T (column-major), |p_d - p| and the rotation angle of R_d R^T */
static void pose_errors(const casadi_real *T, const casadi_real *eta_d, casadi_real *eta, casadi_real *e_pos,
                        casadi_real *e_rot)
{
    casadi_real Rd[3][3], E[3][3], dx, dy, dz, s, c, v[3];
    int i, j, k;
#define TM(r, col) T[(r) + 4 * (col)]
    for (i = 0; i < 3; ++i) eta[i] = TM(i, 3);
    eta[3] = cobot_atan2(TM(1, 0), TM(0, 0));
    eta[4] = cobot_atan2(-TM(2, 0), cobot_hypot(TM(2, 1), TM(2, 2)));
    eta[5] = cobot_atan2(TM(2, 1), TM(2, 2));
    dx = eta_d[0] - eta[0];
    dy = eta_d[1] - eta[1];
    dz = eta_d[2] - eta[2];
    *e_pos = cobot_sqrt(dx * dx + dy * dy + dz * dz);
    rpy_matrix(eta_d + 3, Rd);
    for (i = 0; i < 3; ++i) {
        for (j = 0; j < 3; ++j) {
            E[i][j] = 0;
            for (k = 0; k < 3; ++k) E[i][j] += Rd[i][k] * TM(j, k); /* R_d R^T */
        }
    }
#undef TM
    c = (casadi_real)0.5 * (E[0][0] + E[1][1] + E[2][2] - 1);
    v[0] = E[2][1] - E[1][2];
    v[1] = E[0][2] - E[2][0];
    v[2] = E[1][0] - E[0][1];
    s = (casadi_real)0.5 * cobot_sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
    *e_rot = cobot_atan2(s, c);
}

/* t_k = k dt, in double from the integer tick (exact to the period for every k) */
static double tick_time(const cobot_tick *tk, casadi_real dt)
{
    return (double)tk->k * (double)dt;
}

static void row(const cobot_sim *sim, const cobot_tick *tk, casadi_real dt, int last, int saturated)
{
    casadi_real T[16], eta[6], e_pos, e_rot, dq[NJ];
    int i;
    cobot_sim_pose((cobot_sim *)sim, T);
    pose_errors(T, tk->eta_d, eta, &e_pos, &e_rot);
    printf("%.6f", tick_time(tk, dt));
    put_n(sim->q, NJ);
    put_n(sim->qd, NJ);
    put_n(tk->q_d, NJ);
    put_n(tk->qd_d, NJ);
    put_n(tk->qdd_d, NJ);
    for (i = 0; i < NJ; ++i) {
        if (last) printf(",nan");
        else put(tk->u[i]);
    }
    printf(",%d", last ? 0 : saturated);
    put_n(tk->eta_d, 6);
    put_n(eta, 6);
    put(e_pos);
    put(e_rot);
    for (i = 0; i < NJ; ++i) dq[i] = tk->q_d[i] - sim->q[i];
    put_n(dq, NJ);
    printf("\n");
}

static void ik_header(void)
{
    static const char *task[6] = {"x", "y", "z", "psi", "theta", "phi"};
    int i;
    printf("t");
    for (i = 1; i <= NJ; ++i) printf(",q%d", i);
    for (i = 1; i <= NJ; ++i) printf(",qdot%d", i);
    for (i = 0; i < 6; ++i) printf(",eta_d_%s", task[i]);
    for (i = 0; i < 6; ++i) printf(",eta_%s", task[i]);
    for (i = 0; i < 6; ++i) printf(",e_%s", task[i]);
    printf(",e_pos,e_rot");
    for (i = 1; i <= NJ; ++i) printf(",margin%d", i);
    printf(",manipulability,lambda2,cos_pitch,status\n");
}

/* x wrapped to [-pi, pi) as ik_loop.wrap: (x + pi) mod 2 pi - pi */
static double wrap(double x)
{
    const double pi = 3.14159265358979323846, two_pi = 2.0 * pi;
    double m = fmod(x + pi, two_pi);
    if (m < 0) m += two_pi;
    return m - pi;
}

static void ik_row(const cobot_params *p, const cobot_tick *tk)
{
    int i;
    printf("%.17g", tick_time(tk, p->dt));
    put_n(tk->q_d, NJ);
    put_n(tk->qd_d, NJ);
    put_n(tk->eta_d, 6);
    put_n(tk->eta, 6);
    for (i = 0; i < 3; ++i) put(tk->eta_d[i] - tk->eta[i]);
    for (i = 3; i < 6; ++i) printf("," FMT, wrap((double)tk->eta_d[i] - (double)tk->eta[i]));
    put(tk->e_pos);
    put(tk->e_rot);
    for (i = 0; i < NJ; ++i) {
        casadi_real lo = tk->q_d[i] - p->q_min[i], hi = p->q_max[i] - tk->q_d[i];
        put((lo < hi ? lo : hi) / (p->q_max[i] - p->q_min[i]));
    }
    put(tk->w);
    put(tk->lambda2);
    put(tk->cos_theta);
    printf(",%d\n", ((tk->status & COBOT_DAMPED) ? 1 : 0) | ((tk->status & COBOT_RPY_SINGULAR) ? 2 : 0));
}

static void print_status(long k, cobot_status st)
{
    cobot_status b;
    fprintf(stderr, "tick %ld: status 0x%08lx", k, st);
    for (b = 1; b != 0 && b <= COBOT_LAST_BIT; b <<= 1) {
        if (st & b) fprintf(stderr, " %s", cobot_status_name(b));
    }
    fprintf(stderr, "\n");
}

#define DRIVE_PATH 0
#define DRIVE_SETPOINT 1
#define DRIVE_TARGET 2

/* one tick of the controller, its desired pose from `drive` (see the header comment) */
static cobot_status drive_step(int drive, cobot_ctrl *ctrl, const cobot_path *path, const casadi_real *q,
                               const casadi_real *qd, casadi_real *u)
{
    cobot_setpoint sp;
    casadi_real dt = ctrl->prm.dt, t = (casadi_real)ctrl->k * dt; /* the planner's clock: the controller's tick */
    if (drive == DRIVE_PATH) {
        return cobot_ctrl_step(ctrl, q, qd, u);
    }
    cobot_path_eval(path, t, sp.eta_d, sp.eta_d_dot, sp.eta_d_ddot);
    if (drive == DRIVE_TARGET) {
        return cobot_ctrl_step_target(ctrl, sp.eta_d, sp.eta_d_dot, sp.eta_d_ddot, q, qd, u);
    }
    cobot_path_eval(path, t + (casadi_real)0.5 * dt, sp.eta_mid, sp.eta_mid_dot, 0);
    cobot_path_eval(path, (casadi_real)(ctrl->k + 1) * dt, sp.eta_next, sp.eta_next_dot, 0);
    return cobot_ctrl_step_setpoint(ctrl, &sp, q, qd, u);
}

int main(int argc, char **argv)
{
    static cobot_ctrl ctrl; /* static storage in the program, not in the library: one instance */
    static cobot_sim sim;
    static cobot_path own_path; /* the path of --drive setpoint|target, evaluated here */
    cobot_params prm;
    casadi_real q0[NJ], qd0[NJ], u[NJ], tf = -1;
    const char *path_name = "line";
    long steps = -1, every = 1, k, start_tick = -1, counts[32] = {0}, outside = 0;
    casadi_real shrink = 1;
    int i, rows = 1, faults = 0, ik_csv = 0, drive = DRIVE_PATH;
    cobot_status st;

    cobot_scenario_params(&prm);
    for (i = 1; i < argc; ++i) { /* the path first: the other options override its values */
        if (strcmp(argv[i], "--path") == 0 && i + 1 < argc) path_name = argv[i + 1];
    }
    if (!cobot_scenario_path(path_name, &prm.path, q0)) {
        return usage("--path: unknown path (line, circle)");
    }
    for (i = 1; i < argc; ++i) {
        const char *a = argv[i], *v = i + 1 < argc ? argv[i + 1] : 0;
        int ok = 1, takes = 1;
        if (strcmp(a, "--path") == 0) ok = v != 0;
        else if (strcmp(a, "--tf") == 0) ok = v && parse_real(v, &tf);
        else if (strcmp(a, "--dt") == 0) ok = v && parse_real(v, &prm.dt);
        else if (strcmp(a, "--steps") == 0) ok = v && (steps = strtol(v, 0, 10)) > 0;
        else if (strcmp(a, "--every") == 0) ok = v && (every = strtol(v, 0, 10)) > 0;
        else if (strcmp(a, "--q0") == 0) ok = v && parse_list(v, q0, NJ);
        else if (strcmp(a, "--A") == 0) ok = v && parse_list(v, prm.path.A, 3);
        else if (strcmp(a, "--B") == 0) ok = v && parse_list(v, prm.path.B, 3);
        else if (strcmp(a, "--bulge") == 0) ok = v && parse_list(v, prm.path.bulge, 3);
        else if (strcmp(a, "--eta2-start") == 0) ok = v && parse_list(v, prm.path.eta2_start, 3);
        else if (strcmp(a, "--eta2-end") == 0) ok = v && parse_list(v, prm.path.eta2_end, 3);
        else if (strcmp(a, "--csv") == 0) {
            ok = v && (strcmp(v, "control") == 0 || strcmp(v, "ik") == 0);
            if (ok) ik_csv = strcmp(v, "ik") == 0;
        } else if (strcmp(a, "--drive") == 0) {
            ok = v && (strcmp(v, "path") == 0 || strcmp(v, "setpoint") == 0 || strcmp(v, "target") == 0);
            if (ok) drive = strcmp(v, "path") == 0 ? DRIVE_PATH : (strcmp(v, "setpoint") == 0 ? DRIVE_SETPOINT : DRIVE_TARGET);
        } else if (strcmp(a, "--start-tick") == 0) {
            ok = v && (start_tick = strtol(v, 0, 10)) >= 0;
        } else if (strcmp(a, "--fault-reaction") == 0) {
            ok = v && (strcmp(v, "gravity") == 0 || strcmp(v, "zero") == 0 || strcmp(v, "hold") == 0);
            if (ok) {
                prm.fault_reaction = strcmp(v, "gravity") == 0 ? COBOT_REACT_GRAVITY
                                                               : (strcmp(v, "zero") == 0 ? COBOT_REACT_ZERO : COBOT_REACT_HOLD);
            }
        } else if (strcmp(a, "--ik-method") == 0) {
            ok = v && (strcmp(v, "nullspace") == 0 || strcmp(v, "qp") == 0 || strcmp(v, "pinv") == 0);
            if (ok) {
                prm.ik_method = strcmp(v, "nullspace") == 0 ? COBOT_IK_NULLSPACE
                                                             : (strcmp(v, "qp") == 0 ? COBOT_IK_QP : COBOT_IK_PINV);
            }
        } else if (strcmp(a, "--gamma") == 0) {
            ok = v && parse_real(v, &prm.qp_gamma);
        } else if (strcmp(a, "--qp-tol") == 0) {
            ok = v && parse_real(v, &prm.qp_tol);
        } else if (strcmp(a, "--shrink-limits") == 0) {
            ok = v && parse_real(v, &shrink) && shrink > 0 && shrink <= 1;
        } else if (strcmp(a, "--integrator") == 0) {
            ok = v && (strcmp(v, "rk4") == 0 || strcmp(v, "euler") == 0);
            if (ok) prm.integrator = strcmp(v, "rk4") == 0 ? COBOT_RK4 : COBOT_EULER;
        } else if (strcmp(a, "--mode") == 0) {
            ok = v && (strcmp(v, "rpy") == 0 || strcmp(v, "rotation") == 0);
            if (ok) prm.orientation_mode = strcmp(v, "rpy") == 0 ? COBOT_MODE_RPY : COBOT_MODE_ROTATION;
        } else {
            takes = 0;
            if (strcmp(a, "--saturate") == 0) prm.saturate = 1;
            else if (strcmp(a, "--no-rows") == 0) rows = 0;
            else {
                fprintf(stderr, "loop: unknown option %s\n", a);
                return 2;
            }
        }
        if (!ok) {
            fprintf(stderr, "loop: bad value for %s\n", a);
            return 2;
        }
        i += takes;
    }
    if (tf > 0) prm.path.tf = tf;
    if (shrink < 1) { /* as analysis/trajopt.robot_limits and compare.loop_params */
        for (i = 0; i < NJ; ++i) {
            casadi_real mid = (casadi_real)0.5 * (prm.q_min[i] + prm.q_max[i]);
            casadi_real half = (casadi_real)0.5 * (prm.q_max[i] - prm.q_min[i]);
            if (isfinite(mid) && isfinite(half)) {
                prm.q_min[i] = mid - shrink * half;
                prm.q_max[i] = mid + shrink * half;
            }
            prm.c[i] = prm.c[i] / (shrink * shrink);
        }
    }
    if (steps < 0) {
        double ratio = (double)prm.path.tf / (double)prm.dt, miss;
        if (!(ratio >= 0.5 && ratio < 1e9)) {
            return usage("tf/dt out of range (give --steps)");
        }
        steps = (long)(ratio + 0.5);
        miss = (double)steps * (double)prm.dt - (double)prm.path.tf;
        if (miss < 0) miss = -miss;
        if (!(miss <= 1e-6 * (double)prm.path.tf)) {
            return usage("tf is not a whole number of steps dt (give --steps)");
        }
    }

    st = cobot_ctrl_init(&ctrl, &prm, q0);
    if (st != COBOT_OK) {
        print_status(-1, st);
        return usage("cobot_ctrl_init failed");
    }
    if (drive != DRIVE_PATH && cobot_path_init(&own_path, &prm.path) != COBOT_OK) {
        return usage("the path does not initialise");
    }
    if (start_tick >= 0) {
        st = cobot_ctrl_reset(&ctrl, q0, start_tick);
        if (st != COBOT_OK) {
            print_status(-1, st);
            return usage("--start-tick: cobot_ctrl_reset failed");
        }
    }
    /* the plant starts on the desired motion, q_d(0) and qd_d(0), as control.run_control: the path
     * is at rest at t = 0 but the null-space term of eq. (19) may already move the joints */
    st = cobot_ctrl_desired_rate(&ctrl, qd0);
    if (st & COBOT_FAULTS) {
        print_status(-1, st);
        return usage("cobot_ctrl_desired_rate failed");
    }
    st = cobot_sim_init(&sim, q0, qd0);
    if (st != COBOT_OK) {
        print_status(-1, st);
        return usage("cobot_sim_init failed");
    }
    if (rows) {
        if (ik_csv) ik_header();
        else header();
    }
    for (k = 0; k <= steps; ++k) {
        cobot_status b;
        int j;
        st = drive_step(drive, &ctrl, &own_path, sim.q, sim.qd, u);
        for (b = 1, j = 0; b != 0 && b <= COBOT_LAST_BIT; b <<= 1, ++j) {
            if (st & b) counts[j] += 1;
        }
        if ((st & ~COBOT_INFO) != 0 && k < steps) {
            print_status(k, st);
            faults += 1;
        }
        for (j = 0; j < NJ; ++j) { /* desired joints outside the limits (the fault check refuses them) */
            if (!(ctrl.last.q_d[j] >= prm.q_min[j] && ctrl.last.q_d[j] <= prm.q_max[j])) {
                outside += 1;
                break;
            }
        }
        if (rows && (k % every == 0 || k == steps)) {
            if (ik_csv) ik_row(&prm, &ctrl.last);
            else row(&sim, &ctrl.last, prm.dt, k == steps, (st & COBOT_SATURATED) != 0);
        }
        if (k == steps) break;
        st = cobot_sim_step(&sim, u, prm.dt);
        if (st != COBOT_OK) {
            print_status(k, st);
            fprintf(stderr, "loop: the plant state left the finite numbers\n");
            return 1;
        }
    }
    fprintf(stderr, "loop: %s, %ld steps of %g s, casadi_real = %s, ik_method %s, faulted ticks %d, q_d outside %ld",
            path_name, steps, (double)prm.dt, sizeof(casadi_real) == sizeof(double) ? "double" : "float",
            prm.ik_method == COBOT_IK_QP ? "qp" : (prm.ik_method == COBOT_IK_PINV ? "pinv" : "nullspace"), faults,
            outside);
    {
        cobot_status b;
        int j;
        for (b = 1, j = 0; b != 0 && b <= COBOT_LAST_BIT; b <<= 1, ++j) {
            if (counts[j]) fprintf(stderr, ", %s %ld", cobot_status_name(b), counts[j]);
        }
    }
    fprintf(stderr, "\n");
    return faults ? 1 : 0;
}
