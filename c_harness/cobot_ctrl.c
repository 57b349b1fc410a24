/* cobot_ctrl.c - IK (eq. 19) + integration (eq. 18) + computed torque (eq. 25) per tick, on a
 * setpoint from the caller or from the built-in path (eq. 26). See cobot_ctrl.h for the contract.
 * The arithmetic of the integration is written in the order of cobot_casadi/loops/ik_loop.py
 * (run_path) so the double build reproduces the Python loop bit for bit. */
#include <math.h>

#include "cobot_ctrl.h"
#include "cobot_finite.h"

#define NJ COBOT_N

/* the generated functions called per tick */
#define IK_STEP CC_FN(ik_step)
#define IK_RATE CC_FN(ik_step_rate)
#define CT_LAW CC_FN(computed_torque)
#define GRAVITY CC_FN(gravity)
#define IK_QP CC_FN(ik_step_qp)

const char *cobot_status_name(cobot_status bit)
{
    switch (bit) {
    case COBOT_OK: return "ok";
    case COBOT_DAMPED: return "damped";
    case COBOT_SATURATED: return "saturated";
    case COBOT_QP_BOUND_ACTIVE: return "qp_bound_active";
    case COBOT_QP_TASK_INFEASIBLE: return "qp_task_infeasible";
    case COBOT_QP_ITERATION_CAP: return "qp_iteration_cap";
    case COBOT_GRAVITY_HOLD: return "gravity_hold";
    case COBOT_ZERO_TORQUE: return "zero_torque";
    case COBOT_HELD: return "held";
    case COBOT_Q_NOT_FINITE: return "q_not_finite";
    case COBOT_QD_NOT_FINITE: return "qd_not_finite";
    case COBOT_JOINT_LIMIT: return "joint_limit";
    case COBOT_DESIRED_LIMIT: return "desired_limit";
    case COBOT_RPY_SINGULAR: return "rpy_singular";
    case COBOT_NOT_FINITE: return "not_finite";
    case COBOT_BAD_TARGET: return "bad_target";
    case COBOT_NULL_POINTER: return "null_pointer";
    case COBOT_NOT_INITIALISED: return "not_initialised";
    case COBOT_NO_PATH: return "no_path";
    case COBOT_BAD_DT: return "bad_dt";
    case COBOT_BAD_GAINS: return "bad_gains";
    case COBOT_BAD_LIMITS: return "bad_limits";
    case COBOT_BAD_WEIGHTS: return "bad_weights";
    case COBOT_BAD_PATH: return "bad_path";
    case COBOT_BAD_REACTION: return "bad_reaction";
    case COBOT_BAD_LAYOUT: return "bad_layout";
    case COBOT_WORK_TOO_SMALL: return "work_too_small";
    case COBOT_BAD_TICK: return "bad_tick";
    case COBOT_BAD_IK_METHOD: return "bad_ik_method";
    default: return "unknown";
    }
}

static void copy(casadi_real *dst, const casadi_real *src, int n)
{
    int i;
    for (i = 0; i < n; ++i) {
        dst[i] = src[i];
    }
}

static void zero(casadi_real *dst, int n)
{
    int i;
    for (i = 0; i < n; ++i) {
        dst[i] = 0;
    }
}

/* 1 if every joint is inside [q_min, q_max] (NaN counts as outside) */
static int inside_limits(const cobot_params *p, const casadi_real *q)
{
    int i;
    for (i = 0; i < NJ; ++i) {
        if (!(q[i] >= p->q_min[i] && q[i] <= p->q_max[i])) {
            return 0;
        }
    }
    return 1;
}

/* 1 if x[0..n-1] are all finite and >= 0 */
static int all_nonnegative(const casadi_real *x, int n)
{
    int i;
    for (i = 0; i < n; ++i) {
        if (!(isfinite(x[i]) && x[i] >= 0)) {
            return 0;
        }
    }
    return 1;
}

/* clip u to +-tau_max; 1 if anything was clipped */
static int clip(const cobot_params *p, casadi_real *u)
{
    int i, clipped = 0;
    for (i = 0; i < NJ; ++i) {
        casadi_real m = p->tau_max[i], v = u[i];
        casadi_real c = v < -m ? -m : (v > m ? m : v);
        if (c != v) clipped = 1;
        u[i] = c;
    }
    return clipped;
}

/* work sizes that one generated function reports (<fn>_work) against the arrays of `w` */
#define COUNT(a) ((long)(sizeof(a) / sizeof((a)[0])))
#define CHECK_WORK(w, fn) check_work((w), CC_FN(fn)(&sz[0], &sz[1], &sz[2], &sz[3]), sz)

static cobot_status check_work(const cobot_work *w, int ret, const casadi_int *sz)
{
    if (ret != 0 || (long)sz[0] > COUNT(w->arg) || (long)sz[1] > COUNT(w->res) || (long)sz[2] > COUNT(w->iw) ||
        (long)sz[3] > COUNT(w->w)) {
        return COBOT_WORK_TOO_SMALL;
    }
    return COBOT_OK;
}

/* the generated input sparsity: rows x cols, dense */
static int dense_input(const casadi_int *sp, casadi_int rows, casadi_int cols)
{
    return sp != 0 && sp[0] == rows && sp[1] == cols && sp[2] == 1;
}

static cobot_status check_layout(void)
{
    if (CC_FN(ik_step_casadi_real_size)() != (int)sizeof(casadi_real) ||
        CC_FN(ik_step_n_in)() != 4 || CC_FN(ik_step_n_out)() != 9 ||
        !dense_input(CC_FN(ik_step_sparsity_in)(0), NJ, 1) ||
        !dense_input(CC_FN(ik_step_sparsity_in)(3), COBOT_N_P, 1) ||
        CC_FN(ik_step_rate_n_in)() != 5 || CC_FN(ik_step_rate_n_out)() != 10 ||
        !dense_input(CC_FN(ik_step_rate_sparsity_in)(4), COBOT_N_P, 1) ||
        CC_FN(computed_torque_n_in)() != 7 || CC_FN(computed_torque_n_out)() != 1 ||
        CC_FN(gravity_n_in)() != 1 || CC_FN(gravity_n_out)() != 1 ||
        !dense_input(CC_FN(gravity_sparsity_in)(0), NJ, 1)) {
        return COBOT_BAD_LAYOUT;
    }
#if COBOT_IK_QP_ENABLED
    if (CC_FN(ik_step_qp_casadi_real_size)() != (int)sizeof(casadi_real) || CC_FN(ik_step_qp_n_in)() != 6 ||
        CC_FN(ik_step_qp_n_out)() != 14 || !dense_input(CC_FN(ik_step_qp_sparsity_in)(3), COBOT_N_PQP, 1) ||
        !dense_input(CC_FN(ik_step_qp_sparsity_in)(4), NJ, 1) || !dense_input(CC_FN(ik_step_qp_sparsity_in)(5), 6, 1)) {
        return COBOT_BAD_LAYOUT;
    }
#endif
    return COBOT_OK;
}

/* every problem of the parameter block, one bit per group */
static cobot_status check_params(const cobot_params *p)
{
    cobot_status st = COBOT_OK;
    int i;
    if (!(isfinite(p->dt) && p->dt > 0) || (p->integrator != COBOT_RK4 && p->integrator != COBOT_EULER)) {
        st |= COBOT_BAD_DT;
    }
    if (!all_nonnegative(p->K, 6) || !all_nonnegative(p->Kp, NJ) || !all_nonnegative(p->Kd, NJ)) {
        st |= COBOT_BAD_GAINS;
    }
    for (i = 0; i < NJ; ++i) {
        /* NaN fails the comparison; -HUGE_VAL / HUGE_VAL (continuous joints) pass */
        if (!(p->q_min[i] < p->q_max[i]) || (p->saturate && !(p->tau_max[i] >= 0))) {
            st |= COBOT_BAD_LIMITS;
        }
        if (!(isfinite(p->W[i]) && p->W[i] > 0) || !isfinite(p->c[i])) {
            st |= COBOT_BAD_WEIGHTS;
        }
    }
    if (!isfinite(p->alpha) || !(isfinite(p->lambda0) && p->lambda0 >= 0) || !(isfinite(p->w0) && p->w0 >= 0) ||
        !(isfinite(p->cos_theta_min) && p->cos_theta_min >= 0) ||
        (p->orientation_mode != COBOT_MODE_RPY && p->orientation_mode != COBOT_MODE_ROTATION)) {
        st |= COBOT_BAD_WEIGHTS;
    }
    if (p->fault_reaction != COBOT_REACT_GRAVITY && p->fault_reaction != COBOT_REACT_ZERO &&
        p->fault_reaction != COBOT_REACT_HOLD) {
        st |= COBOT_BAD_REACTION;
    }
    if (p->ik_method == COBOT_IK_QP) {
        /* the QP's own parameters (docs/ik.md); gamma dt > 1 would let the frozen box leave the limits */
        if (!COBOT_IK_QP_ENABLED || !(isfinite(p->qp_gamma) && p->qp_gamma > 0) ||
            !(isfinite(p->dt) && p->qp_gamma * p->dt <= COBOT_QP_GAMMA_DT_MAX) ||
            !(isfinite(p->qp_lambda_task) && p->qp_lambda_task > 0) || !(isfinite(p->qp_tol) && p->qp_tol >= 0) ||
            (p->qp_warm != 0 && p->qp_warm != 1)) {
            st |= COBOT_BAD_IK_METHOD;
        }
        for (i = 0; i < NJ; ++i) {
            if (!(isfinite(p->qd_max[i]) && p->qd_max[i] > 0)) st |= COBOT_BAD_IK_METHOD;
        }
    } else if (p->ik_method != COBOT_IK_NULLSPACE && p->ik_method != COBOT_IK_PINV) {
        st |= COBOT_BAD_IK_METHOD;
    }
    return st;
}

/* the parameter vector p of <robot>_ik_step, in the layout of IKParams.vector (cobot_casadi/ik.py);
 * COBOT_IK_PINV is eq. (19) with alpha = 0 */
static void pack_ik_params(const cobot_params *p, casadi_real *v)
{
    int i, k = 0;
    for (i = 0; i < 6; ++i) v[k++] = p->K[i];
    for (i = 0; i < NJ; ++i) v[k++] = p->W[i];
    for (i = 0; i < NJ; ++i) v[k++] = p->c[i];
    v[k++] = p->ik_method == COBOT_IK_PINV ? (casadi_real)0 : p->alpha;
    v[k++] = p->lambda0;
    v[k++] = p->w0;
    v[k++] = (casadi_real)p->orientation_mode;
    v[k++] = p->cos_theta_min;
}

#if COBOT_IK_QP_ENABLED
/* the parameter vector p of <robot>_ik_step_qp (QPParams.vector, cobot_casadi/symbolic/ik_qp.py):
 * ik_step's p, the box [q_min, q_max], qd_max, gamma, lambda_task, tol, warm */
static void pack_qp_params(const cobot_params *p, const casadi_real *p_ik, casadi_real *v)
{
    int i, k = 0;
    for (i = 0; i < COBOT_N_P; ++i) v[k++] = p_ik[i];
    for (i = 0; i < NJ; ++i) v[k++] = p->q_min[i];
    for (i = 0; i < NJ; ++i) v[k++] = p->q_max[i];
    for (i = 0; i < NJ; ++i) v[k++] = p->qd_max[i];
    v[k++] = p->qp_gamma;
    v[k++] = p->qp_lambda_task;
    v[k++] = p->qp_tol;
    v[k++] = (casadi_real)p->qp_warm;
}

/* one QP step (<robot>_ik_step_qp) at q with the box at q_ref, warm start y_in: qdot, y_out, the
 * status output and, if `diag` != 0, the diagnostics of the tick record */
static int qp_step(cobot_ctrl *c, const casadi_real *q, const casadi_real *eta_d, const casadi_real *eta_d_dot,
                   const casadi_real *q_ref, const casadi_real *y_in, casadi_real *y_out, casadi_real *qdot,
                   cobot_tick *diag, casadi_real *status, casadi_real *iterations)
{
    cobot_work *w = &c->work;
    int i;
    w->arg[0] = q;
    w->arg[1] = eta_d;
    w->arg[2] = eta_d_dot;
    w->arg[3] = c->p_qp;
    w->arg[4] = q_ref;
    w->arg[5] = y_in;
    for (i = 0; i < 14 && i < COUNT(w->res); ++i) w->res[i] = 0; /* qdot_ns, e, active, task_residual: not needed */
    w->res[0] = qdot;
    if (diag != 0) {
        w->res[2] = diag->eta;
        w->res[4] = &diag->e_pos;
        w->res[5] = &diag->e_rot;
        w->res[6] = &diag->w;
        w->res[7] = &diag->lambda2;
        w->res[8] = &diag->cos_theta;
    }
    w->res[9] = status;
    w->res[12] = iterations;
    w->res[13] = y_out;
    return IK_QP(w->arg, w->res, w->iw, w->w, 0);
}
#endif

/* IK step at (q, eta_d, eta_d_dot): qdot and, if `status` != 0, the status output */
static int ik_step(cobot_ctrl *c, const casadi_real *q, const casadi_real *eta_d, const casadi_real *eta_d_dot,
                   casadi_real *qdot, casadi_real *status)
{
    cobot_work *w = &c->work;
    w->arg[0] = q;
    w->arg[1] = eta_d;
    w->arg[2] = eta_d_dot;
    w->arg[3] = c->p_ik;
    w->res[0] = qdot;
    w->res[1] = 0; /* eta, e, e_pos, e_rot, w, lambda2, cos_theta: not needed here */
    w->res[2] = 0;
    w->res[3] = 0;
    w->res[4] = 0;
    w->res[5] = 0;
    w->res[6] = 0;
    w->res[7] = 0;
    w->res[8] = status;
    return IK_STEP(w->arg, w->res, w->iw, w->w, 0);
}

/* the IK status output (a real) as status bits; NaN or out-of-range values are a fault */
static cobot_status ik_bits(casadi_real s)
{
    unsigned int b;
    if (!(s >= 0 && s <= 7)) {
        return COBOT_NOT_FINITE;
    }
    b = (unsigned int)(s + (casadi_real)0.5);
    return ((b & 1u) ? COBOT_DAMPED : 0u) | ((b & 2u) ? COBOT_RPY_SINGULAR : 0u) | ((b & 4u) ? COBOT_BAD_WEIGHTS : 0u);
}

#if COBOT_IK_QP_ENABLED
/* the QP's status output as status bits: 1, 2, 4 as ik_bits, 8 iteration cap, 16 task infeasible,
 * 32 bound active; with `all` 0 only the QP's own bits (8, 16, 32: the RK4 stage calls) */
static cobot_status qp_bits(casadi_real s, int all)
{
    unsigned int b;
    if (!(s >= 0 && s <= 63)) {
        return COBOT_NOT_FINITE;
    }
    b = (unsigned int)(s + (casadi_real)0.5);
    return (all ? ik_bits((casadi_real)(b & 7u)) : 0u) | ((b & 8u) ? COBOT_QP_ITERATION_CAP : 0u) |
           ((b & 16u) ? COBOT_QP_TASK_INFEASIBLE : 0u) | ((b & 32u) ? COBOT_QP_BOUND_ACTIVE : 0u);
}

/* the QP's iteration count output (a real) as an int, 0 when not a count (the status then faults) */
static int qp_count(casadi_real it)
{
    return (it >= 0 && it <= 1000) ? (int)(it + (casadi_real)0.5) : 0;
}
#endif

/* g(q) of the generated <robot>_gravity into u; 0 if it ran and every element is finite */
static int gravity(cobot_ctrl *c, const casadi_real *q, casadi_real *u)
{
    cobot_work *w = &c->work;
    w->arg[0] = q;
    w->res[0] = u;
    return GRAVITY(w->arg, w->res, w->iw, w->w, 0) != 0 || !all_finite(u, NJ);
}

/* the command of a faulted tick into u, by params.fault_reaction (cobot_ctrl.h); its status bits */
static cobot_status react(cobot_ctrl *c, const casadi_real *q, casadi_real *u)
{
    cobot_status st;
    if (c->prm.fault_reaction == COBOT_REACT_HOLD) {
        copy(u, c->u_last, NJ);
        return COBOT_HELD;
    }
    if (c->prm.fault_reaction == COBOT_REACT_GRAVITY && q != 0 && all_finite(q, NJ)) {
        if (gravity(c, q, u) == 0) {
            st = COBOT_GRAVITY_HOLD;
            if (c->prm.saturate && clip(&c->prm, u)) st |= COBOT_SATURATED;
            return st;
        }
    }
    zero(u, NJ); /* asked for, or g(q) not computable */
    return COBOT_ZERO_TORQUE;
}

/* The time of the path. A tick is an integer; the path gets t = k dt (+ dt/2 for the RK4 mid stage)
 * as casadi_real only while it moves, i.e. for k below its end tick, and its end time tf from then
 * on (where its outputs do not depend on t). The end ticks come from the same arithmetic at init,
 * so this equals evaluating at (casadi_real)k * dt (bit for bit) while never forming a time that
 * casadi_real cannot hold: past the path's end k can go to COBOT_TICK_MAX in any build. */
static casadi_real path_time(const cobot_ctrl *c, long k, int mid)
{
    casadi_real dt = c->prm.dt;
    if (k >= (mid ? c->k_mid_end : c->k_end)) {
        return c->path.spec.tf;
    }
    return mid ? (casadi_real)k * dt + (casadi_real)0.5 * dt : (casadi_real)k * dt;
}

/* the first tick k >= 0 with (casadi_real)k * dt + off >= tf (the rounding is monotone in k); -1
 * when it would be past `limit` */
static long end_tick(casadi_real tf, casadi_real dt, casadi_real off, long limit)
{
    casadi_real kf = (tf - off) / dt;
    long k;
    if (!(kf < (casadi_real)(limit - 2))) {
        return -1;
    }
    k = kf > 0 ? (long)kf : 0;
    while (k > 0 && (casadi_real)(k - 1) * dt + off >= tf) --k;
    while ((casadi_real)k * dt + off < tf) ++k;
    return k;
}

cobot_status cobot_ctrl_init(cobot_ctrl *c, const cobot_params *prm, const casadi_real q0[NJ])
{
    cobot_status st;
    casadi_int sz[4] = {0, 0, 0, 0};
    if (c == 0) {
        return COBOT_NULL_POINTER | COBOT_NOT_INITIALISED;
    }
    c->initialised = 0;
    if (prm == 0 || q0 == 0) {
        return COBOT_NULL_POINTER | COBOT_NOT_INITIALISED;
    }
    st = CHECK_WORK(&c->work, ik_step_work);
    st |= CHECK_WORK(&c->work, ik_step_rate_work);
    st |= CHECK_WORK(&c->work, computed_torque_work);
    st |= CHECK_WORK(&c->work, gravity_work);
#if COBOT_IK_QP_ENABLED
    st |= CHECK_WORK(&c->work, ik_step_qp_work);
#endif
    if (st == COBOT_OK) st = check_layout();
    if (st == COBOT_OK) {
        st = check_params(prm);
        c->has_path = prm->path.kind != COBOT_PATH_NONE;
        c->k_end = c->k_mid_end = 0;
        if (c->has_path) {
            st |= cobot_path_init(&c->path, &prm->path);
            if (!(st & (COBOT_BAD_PATH | COBOT_BAD_DT))) {
                c->k_end = end_tick(prm->path.tf, prm->dt, 0, COBOT_PATH_TICKS_MAX);
                c->k_mid_end = end_tick(prm->path.tf, prm->dt, (casadi_real)0.5 * prm->dt, COBOT_PATH_TICKS_MAX);
                if (c->k_end < 0 || c->k_mid_end < 0) st |= COBOT_BAD_PATH; /* too many ticks long */
            }
        }
        if (!all_finite(q0, NJ)) st |= COBOT_Q_NOT_FINITE;
        else if (!(st & COBOT_BAD_LIMITS) && !inside_limits(prm, q0)) st |= COBOT_JOINT_LIMIT;
    }
    if (st != COBOT_OK) {
        return st | COBOT_NOT_INITIALISED;
    }
    c->prm = *prm;
    pack_ik_params(&c->prm, c->p_ik);
#if COBOT_IK_QP_ENABLED
    pack_qp_params(&c->prm, c->p_ik, c->p_qp);
    zero(c->qp_y, 6);
#endif
    c->k = 0;
    copy(c->q_d, q0, NJ);
    /* the command held until the first fault-free tick (COBOT_REACT_HOLD): g(q0), the torque that holds q0 */
    if (gravity(c, q0, c->u_last) != 0) {
        zero(c->u_last, NJ);
        return COBOT_NOT_FINITE | COBOT_NOT_INITIALISED;
    }
    if (c->prm.saturate) clip(&c->prm, c->u_last);
    copy(c->last.u, c->u_last, NJ);
    c->last.status = COBOT_OK;
    c->initialised = 1;
    return COBOT_OK;
}

cobot_status cobot_ctrl_reset(cobot_ctrl *c, const casadi_real q0[NJ], long k)
{
    cobot_status st = COBOT_OK;
    if (c == 0 || !c->initialised) {
        return COBOT_NOT_INITIALISED;
    }
    if (q0 == 0) {
        return COBOT_NULL_POINTER;
    }
    if (!all_finite(q0, NJ)) st |= COBOT_Q_NOT_FINITE;
    else if (!inside_limits(&c->prm, q0)) st |= COBOT_JOINT_LIMIT;
    if (k < 0 || k > COBOT_TICK_MAX) st |= COBOT_BAD_TICK;
    if (st != COBOT_OK) {
        return st;
    }
    copy(c->q_d, q0, NJ);
    c->k = k;
#if COBOT_IK_QP_ENABLED
    zero(c->qp_y, 6);
#endif
    return COBOT_OK;
}

cobot_status cobot_ctrl_desired_rate(cobot_ctrl *c, casadi_real qd_d[NJ])
{
    casadi_real eta_d[6], eta_d_dot[6], ik_status = 0;
    if (qd_d == 0) {
        return COBOT_NULL_POINTER;
    }
    zero(qd_d, NJ);
    if (c == 0 || !c->initialised) {
        return COBOT_NOT_INITIALISED;
    }
    if (!c->has_path) {
        return COBOT_NO_PATH;
    }
    cobot_path_eval(&c->path, path_time(c, c->k, 0), eta_d, eta_d_dot, 0);
#if COBOT_IK_QP_ENABLED
    if (c->prm.ik_method == COBOT_IK_QP) {
        /* the first QP call of the next tick, to the bit (its y is not kept: nothing changes) */
        casadi_real y[6], it = 0;
        if (qp_step(c, c->q_d, eta_d, eta_d_dot, c->q_d, c->qp_y, y, qd_d, 0, &ik_status, &it) != 0 ||
            !all_finite(qd_d, NJ)) {
            zero(qd_d, NJ);
            return COBOT_NOT_FINITE;
        }
        return qp_bits(ik_status, 1);
    }
#endif
    if (ik_step(c, c->q_d, eta_d, eta_d_dot, qd_d, &ik_status) != 0 || !all_finite(qd_d, NJ)) {
        zero(qd_d, NJ);
        return COBOT_NOT_FINITE;
    }
    return ik_bits(ik_status);
}

/* one call at q_d (<robot>_ik_step_rate): qdot (bit for bit the IK step's, the k1 of RK4), its
 * time derivative qdd_d along the motion, and the IK step's diagnostics and status bits */
static int ik_rate(cobot_ctrl *c, const casadi_real *q, const casadi_real *eta_d, const casadi_real *eta_d_dot,
                   const casadi_real *eta_d_ddot, casadi_real *qdot, casadi_real *qddot, cobot_tick *diag,
                   casadi_real *status)
{
    cobot_work *w = &c->work;
    w->arg[0] = q;
    w->arg[1] = eta_d;
    w->arg[2] = eta_d_dot;
    w->arg[3] = eta_d_ddot;
    w->arg[4] = c->p_ik;
    w->res[0] = qdot;
    w->res[1] = qddot;
    w->res[2] = diag->eta;
    w->res[3] = 0; /* the task error vector e is not needed */
    w->res[4] = &diag->e_pos;
    w->res[5] = &diag->e_rot;
    w->res[6] = &diag->w;
    w->res[7] = &diag->lambda2;
    w->res[8] = &diag->cos_theta;
    w->res[9] = status;
    return IK_RATE(w->arg, w->res, w->iw, w->w, 0);
}

#if COBOT_IK_QP_ENABLED
/* qdd_d alone from <robot>_ik_step_rate at q (the QP tick takes qd_d and the diagnostics from the QP) */
static int ik_qdd(cobot_ctrl *c, const casadi_real *q, const casadi_real *eta_d, const casadi_real *eta_d_dot,
                  const casadi_real *eta_d_ddot, casadi_real *qddot)
{
    cobot_work *w = &c->work;
    int i;
    w->arg[0] = q;
    w->arg[1] = eta_d;
    w->arg[2] = eta_d_dot;
    w->arg[3] = eta_d_ddot;
    w->arg[4] = c->p_ik;
    for (i = 0; i < 10 && i < COUNT(w->res); ++i) w->res[i] = 0; /* (init checked the size) */
    w->res[1] = qddot;
    return IK_RATE(w->arg, w->res, w->iw, w->w, 0);
}

/* The QP tick's IK (ik_method COBOT_IK_QP): qd_d, the diagnostics and the status bits from the QP at
 * q_d, qdd_d from ik_step_rate, and q_next by Euler or RK4 with every QP call's box at q_d (frozen)
 * and each call warm-started from the previous one's y (y_next: the last call's), in the operation
 * order of ik_loop.run_path. Returns nonzero if a generated function failed. */
static int qp_tick(cobot_ctrl *c, const cobot_setpoint *sp, cobot_tick *tk, casadi_real *q_next,
                   casadi_real *y_next, cobot_status *st)
{
    casadi_real dt = c->prm.dt, h, k2[NJ], k3[NJ], k4[NJ], qs[NJ], ya[6], yb[6], s = 0, it = 0;
    const casadi_real *qd = c->q_d;
    int i, fail, n;
    fail = qp_step(c, qd, sp->eta_d, sp->eta_d_dot, qd, c->qp_y, ya, tk->qd_d, tk, &s, &it);
    *st |= qp_bits(s, 1);
    tk->qp_iterations = qp_count(it);
    fail |= ik_qdd(c, qd, sp->eta_d, sp->eta_d_dot, sp->eta_d_ddot, tk->qdd_d);
    if (c->prm.integrator == COBOT_EULER) {
        for (i = 0; i < NJ; ++i) q_next[i] = qd[i] + dt * tk->qd_d[i];
        copy(y_next, ya, 6);
        return fail;
    }
    h = (casadi_real)0.5 * dt;
    for (i = 0; i < NJ; ++i) qs[i] = qd[i] + h * tk->qd_d[i];
    fail |= qp_step(c, qs, sp->eta_mid, sp->eta_mid_dot, qd, ya, yb, k2, 0, &s, &it);
    *st |= qp_bits(s, 0);
    n = qp_count(it);
    if (n > tk->qp_iterations) tk->qp_iterations = n;
    for (i = 0; i < NJ; ++i) qs[i] = qd[i] + h * k2[i];
    fail |= qp_step(c, qs, sp->eta_mid, sp->eta_mid_dot, qd, yb, ya, k3, 0, &s, &it);
    *st |= qp_bits(s, 0);
    n = qp_count(it);
    if (n > tk->qp_iterations) tk->qp_iterations = n;
    for (i = 0; i < NJ; ++i) qs[i] = qd[i] + dt * k3[i];
    fail |= qp_step(c, qs, sp->eta_next, sp->eta_next_dot, qd, ya, y_next, k4, 0, &s, &it);
    *st |= qp_bits(s, 0);
    n = qp_count(it);
    if (n > tk->qp_iterations) tk->qp_iterations = n;
    h = dt / (casadi_real)6;
    for (i = 0; i < NJ; ++i) {
        q_next[i] = qd[i] + h * (tk->qd_d[i] + (casadi_real)2 * k2[i] + (casadi_real)2 * k3[i] + k4[i]);
    }
    return fail;
}
#endif

/* u of eq. (25) (<robot>_computed_torque) */
static int law(cobot_ctrl *c, const casadi_real *q, const casadi_real *qd, const cobot_tick *tk, casadi_real *u)
{
    cobot_work *w = &c->work;
    w->arg[0] = q;
    w->arg[1] = qd;
    w->arg[2] = tk->q_d;
    w->arg[3] = tk->qd_d;
    w->arg[4] = tk->qdd_d;
    w->arg[5] = c->prm.Kp;
    w->arg[6] = c->prm.Kd;
    w->res[0] = u;
    return CT_LAW(w->arg, w->res, w->iw, w->w, 0);
}

/* the setpoint values the integrator reads (Euler: only those at t_k) are finite */
static int setpoint_finite(const cobot_setpoint *sp, int integrator)
{
    int ok = all_finite(sp->eta_d, 6) && all_finite(sp->eta_d_dot, 6) && all_finite(sp->eta_d_ddot, 6);
    if (integrator == COBOT_RK4) {
        ok = ok && all_finite(sp->eta_mid, 6) && all_finite(sp->eta_mid_dot, 6) && all_finite(sp->eta_next, 6) &&
             all_finite(sp->eta_next_dot, 6);
    }
    return ok;
}

/* The tick of the contract (cobot_ctrl.h) on setpoint `sp` (checked for NaN/Inf when `check_sp`:
 * the caller's; the built-in path's is finite by construction, and anything that overflows in it
 * shows in the IK outputs); `given` are fault bits the caller already found (COBOT_NO_PATH, with
 * sp == 0). c is initialised and u is not NULL. */
static cobot_status tick(cobot_ctrl *c, const cobot_setpoint *sp, int check_sp, cobot_status given,
                         const casadi_real *q, const casadi_real *qd, casadi_real *u)
{
    cobot_tick *tk = &c->last;
    cobot_status st = given;
    casadi_real dt = c->prm.dt, k2[NJ], k3[NJ], k4[NJ], qs[NJ], q_next[NJ], u_new[NJ], ik_status = 0, h;
    int i, fail = 0, meas_ok, qp = 0;
#if COBOT_IK_QP_ENABLED
    casadi_real y_next[6];
    qp = c->prm.ik_method == COBOT_IK_QP;
    zero(y_next, 6);
#endif
    tk->k = c->k;
    tk->qp_iterations = 0;

    /* 1. the measurement and the setpoint */
    if (q == 0 || qd == 0) {
        st |= COBOT_NULL_POINTER;
    } else {
        if (!all_finite(q, NJ)) st |= COBOT_Q_NOT_FINITE;
        else if (!inside_limits(&c->prm, q)) st |= COBOT_JOINT_LIMIT;
        if (!all_finite(qd, NJ)) st |= COBOT_QD_NOT_FINITE;
    }
    meas_ok = !(st & (COBOT_NULL_POINTER | COBOT_Q_NOT_FINITE | COBOT_QD_NOT_FINITE));
    if (sp == 0) {
        if (!(st & COBOT_NO_PATH)) st |= COBOT_NULL_POINTER;
    } else if (check_sp && !setpoint_finite(sp, c->prm.integrator)) {
        st |= COBOT_BAD_TARGET;
    }
    copy(tk->q_d, c->q_d, NJ);
    if (sp == 0 || (st & COBOT_BAD_TARGET)) {
        /* nothing to track: the record says so, the fault reaction takes over */
        zero(tk->eta_d, 6);
        zero(tk->eta_d_dot, 6);
        zero(tk->qd_d, NJ);
        zero(tk->qdd_d, NJ);
        zero(tk->eta, 6);
        tk->e_pos = tk->e_rot = tk->w = tk->lambda2 = tk->cos_theta = 0;
    } else {
        /* 2. IK at q_d: qd_d = qdot(q_d, t_k) and qdd_d (the QP: also 4., in qp_tick) */
        copy(tk->eta_d, sp->eta_d, 6);
        copy(tk->eta_d_dot, sp->eta_d_dot, 6);
#if COBOT_IK_QP_ENABLED
        if (qp) {
            fail |= qp_tick(c, sp, tk, q_next, y_next, &st);
        } else
#endif
        {
            fail |= ik_rate(c, c->q_d, sp->eta_d, sp->eta_d_dot, sp->eta_d_ddot, tk->qd_d, tk->qdd_d, tk, &ik_status);
            st |= ik_bits(ik_status);
        }

        /* 3. the command of eq. (25) */
        zero(u_new, NJ);
        if (meas_ok) {
            fail |= law(c, q, qd, tk, u_new);
            if (c->prm.saturate && clip(&c->prm, u_new)) st |= COBOT_SATURATED;
        }

        /* 4. q_d to t_{k+1}, eq. (18), as ik_loop.run_path (the QP: done in qp_tick) */
        if (qp) {
            /* q_next from qp_tick */
        } else if (c->prm.integrator == COBOT_EULER) {
            for (i = 0; i < NJ; ++i) q_next[i] = c->q_d[i] + dt * tk->qd_d[i];
        } else {
            h = (casadi_real)0.5 * dt;
            for (i = 0; i < NJ; ++i) qs[i] = c->q_d[i] + h * tk->qd_d[i];
            fail |= ik_step(c, qs, sp->eta_mid, sp->eta_mid_dot, k2, 0);
            for (i = 0; i < NJ; ++i) qs[i] = c->q_d[i] + h * k2[i];
            fail |= ik_step(c, qs, sp->eta_mid, sp->eta_mid_dot, k3, 0);
            for (i = 0; i < NJ; ++i) qs[i] = c->q_d[i] + dt * k3[i];
            fail |= ik_step(c, qs, sp->eta_next, sp->eta_next_dot, k4, 0);
            h = dt / (casadi_real)6;
            for (i = 0; i < NJ; ++i) {
                q_next[i] = c->q_d[i] + h * (tk->qd_d[i] + (casadi_real)2 * k2[i] + (casadi_real)2 * k3[i] + k4[i]);
            }
        }

        /* 5. checks */
        if (fail || !all_finite(tk->qd_d, NJ) || !all_finite(tk->qdd_d, NJ) || !all_finite(u_new, NJ) ||
            !all_finite(q_next, NJ) || !isfinite(tk->e_pos) || !isfinite(tk->e_rot) || !isfinite(tk->w) ||
            !isfinite(tk->lambda2) || !isfinite(tk->cos_theta)) {
            st |= COBOT_NOT_FINITE;
        }
#if COBOT_IK_QP_ENABLED
        if (qp && !all_finite(y_next, 6)) st |= COBOT_NOT_FINITE; /* never a NaN into the next warm start */
#endif
        if (!(st & COBOT_NOT_FINITE) && !inside_limits(&c->prm, q_next)) {
            st |= COBOT_DESIRED_LIMIT;
        }
    }
    if (st & COBOT_FAULTS) {
        /* the fault reaction; q_d and k stay. The clipping of the unused u_new is not reported. */
        st = (st & ~COBOT_SATURATED) | react(c, q, u);
    } else {
        copy(u, u_new, NJ);
        copy(c->u_last, u_new, NJ);
        copy(c->q_d, q_next, NJ);
#if COBOT_IK_QP_ENABLED
        if (qp) copy(c->qp_y, y_next, 6);
#endif
        if (c->k < COBOT_TICK_MAX) {
            c->k += 1; /* past COBOT_TICK_MAX (24.8 days at 1 kHz) the time stops */
        }
    }
    copy(tk->u, u, NJ);
    tk->status = st;
    return st;
}

/* the status of a step that cannot run at all (no controller, no output array) */
static cobot_status refuse(cobot_ctrl *c, casadi_real *u)
{
    if (u == 0) {
        if (c != 0 && c->initialised) c->last.status = COBOT_NULL_POINTER;
        return COBOT_NULL_POINTER | ((c == 0 || !c->initialised) ? COBOT_NOT_INITIALISED : 0u);
    }
    zero(u, NJ); /* no parameters, no robot state to trust: zero torque */
    return COBOT_NOT_INITIALISED | COBOT_ZERO_TORQUE;
}

cobot_status cobot_ctrl_step_setpoint(cobot_ctrl *c, const cobot_setpoint *sp, const casadi_real q[NJ],
                                      const casadi_real qd[NJ], casadi_real u[NJ])
{
    if (c == 0 || !c->initialised || u == 0) {
        return refuse(c, u);
    }
    return tick(c, sp, 1, COBOT_OK, q, qd, u);
}

cobot_status cobot_ctrl_step_target(cobot_ctrl *c, const casadi_real eta_d[6], const casadi_real eta_d_dot[6],
                                    const casadi_real eta_d_ddot[6], const casadi_real q[NJ], const casadi_real qd[NJ],
                                    casadi_real u[NJ])
{
    cobot_setpoint sp;
    casadi_real dt, h;
    int i;
    if (c == 0 || !c->initialised || u == 0) {
        return refuse(c, u);
    }
    if (eta_d == 0 || eta_d_dot == 0 || eta_d_ddot == 0) {
        return tick(c, 0, 1, COBOT_OK, q, qd, u);
    }
    dt = c->prm.dt;
    h = (casadi_real)0.5 * dt;
    for (i = 0; i < 6; ++i) {
        sp.eta_d[i] = eta_d[i];
        sp.eta_d_dot[i] = eta_d_dot[i];
        sp.eta_d_ddot[i] = eta_d_ddot[i];
        /* constant acceleration over the tick */
        sp.eta_mid[i] = eta_d[i] + h * (eta_d_dot[i] + (casadi_real)0.5 * h * eta_d_ddot[i]);
        sp.eta_mid_dot[i] = eta_d_dot[i] + h * eta_d_ddot[i];
        sp.eta_next[i] = eta_d[i] + dt * (eta_d_dot[i] + (casadi_real)0.5 * dt * eta_d_ddot[i]);
        sp.eta_next_dot[i] = eta_d_dot[i] + dt * eta_d_ddot[i];
    }
    return tick(c, &sp, 1, COBOT_OK, q, qd, u);
}

cobot_status cobot_ctrl_step(cobot_ctrl *c, const casadi_real q[NJ], const casadi_real qd[NJ], casadi_real u[NJ])
{
    cobot_setpoint sp;
    if (c == 0 || !c->initialised || u == 0) {
        return refuse(c, u);
    }
    if (!c->has_path) {
        return tick(c, 0, 0, COBOT_NO_PATH, q, qd, u);
    }
    /* the path at t_k and, for RK4, at t_k + dt/2 and t_{k+1} (k + 1 <= COBOT_TICK_MAX + 1 fits a long) */
    cobot_path_eval(&c->path, path_time(c, c->k, 0), sp.eta_d, sp.eta_d_dot, sp.eta_d_ddot);
    if (c->prm.integrator == COBOT_RK4) {
        cobot_path_eval(&c->path, path_time(c, c->k, 1), sp.eta_mid, sp.eta_mid_dot, 0);
        cobot_path_eval(&c->path, path_time(c, c->k + 1, 0), sp.eta_next, sp.eta_next_dot, 0);
    }
    return tick(c, &sp, 0, COBOT_OK, q, qd, u);
}
