/* cobot_ctrl.c - path + IK (eq. 19) + integration (eq. 18) + computed torque (eq. 25) per tick.
 * See cobot_ctrl.h for the contract. The arithmetic of the integration is written in the order of
 * cobot_casadi/loops/ik_loop.py (run_path) so the double build reproduces the Python loop bit for bit. */
#include <math.h>

#include "cobot_ctrl.h"
#include "cobot_finite.h"

#define NJ COBOT_N

/* the generated functions called per tick */
#define IK_STEP CC_FN(ik_step)
#define IK_RATE CC_FN(ik_step_rate)
#define CT_LAW CC_FN(computed_torque)

const char *cobot_status_name(cobot_status bit)
{
    switch (bit) {
    case COBOT_OK: return "ok";
    case COBOT_DAMPED: return "damped";
    case COBOT_RPY_SINGULAR: return "rpy_singular";
    case COBOT_BAD_INPUT: return "bad_input";
    case COBOT_JOINT_LIMIT: return "joint_limit";
    case COBOT_WORK_TOO_SMALL: return "work_too_small";
    case COBOT_BAD_PARAMS: return "bad_params";
    case COBOT_NOT_FINITE: return "not_finite";
    case COBOT_HELD: return "held";
    case COBOT_SATURATED: return "saturated";
    case COBOT_NOT_INITIALISED: return "not_initialised";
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
        CC_FN(computed_torque_n_in)() != 7 || CC_FN(computed_torque_n_out)() != 1) {
        return COBOT_BAD_PARAMS;
    }
    return COBOT_OK;
}

static cobot_status check_params(const cobot_params *p)
{
    int i;
    if (!(isfinite(p->dt) && all_finite(p->K, 6) && all_finite(p->W, NJ) && all_finite(p->c, NJ) &&
          isfinite(p->alpha) && isfinite(p->lambda0) && isfinite(p->w0) && isfinite(p->cos_theta_min) &&
          all_finite(p->Kp, NJ) && all_finite(p->Kd, NJ) && all_finite(p->q_min, NJ) && all_finite(p->q_max, NJ) &&
          all_finite(p->tau_max, NJ))) {
        return COBOT_BAD_INPUT;
    }
    if (!(p->dt > 0) || (p->integrator != COBOT_RK4 && p->integrator != COBOT_EULER) ||
        (p->orientation_mode != COBOT_MODE_RPY && p->orientation_mode != COBOT_MODE_ROTATION) ||
        p->lambda0 < 0 || p->w0 < 0 || p->cos_theta_min < 0) {
        return COBOT_BAD_PARAMS;
    }
    for (i = 0; i < NJ; ++i) {
        if (!(p->W[i] > 0) || !(p->q_min[i] < p->q_max[i]) || (p->saturate && !(p->tau_max[i] >= 0))) {
            return COBOT_BAD_PARAMS;
        }
    }
    return COBOT_OK;
}

/* the parameter vector p of <robot>_ik_step, in the layout of IKParams.vector (cobot_casadi/ik.py) */
static void pack_ik_params(const cobot_params *p, casadi_real *v)
{
    int i, k = 0;
    for (i = 0; i < 6; ++i) v[k++] = p->K[i];
    for (i = 0; i < NJ; ++i) v[k++] = p->W[i];
    for (i = 0; i < NJ; ++i) v[k++] = p->c[i];
    v[k++] = p->alpha;
    v[k++] = p->lambda0;
    v[k++] = p->w0;
    v[k++] = (casadi_real)p->orientation_mode;
    v[k++] = p->cos_theta_min;
}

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
    cobot_status b;
    if (!(s >= 0 && s <= 7)) {
        return COBOT_NOT_FINITE;
    }
    b = (cobot_status)(s + (casadi_real)0.5);
    return ((b & 1u) ? COBOT_DAMPED : 0u) | ((b & 2u) ? COBOT_RPY_SINGULAR : 0u) | ((b & 4u) ? COBOT_BAD_PARAMS : 0u);
}

static cobot_status hold_torque_at(cobot_ctrl *c, const casadi_real *q0)
{
    cobot_work *w = &c->work;
    casadi_real zero[NJ];
    int i;
    for (i = 0; i < NJ; ++i) {
        zero[i] = 0;
    }
    /* u = M(q0) (0 + Kd 0 + Kp 0) + C(q0, 0) 0 + g(q0) = g(q0) */
    w->arg[0] = q0;
    w->arg[1] = zero;
    w->arg[2] = q0;
    w->arg[3] = zero;
    w->arg[4] = zero;
    w->arg[5] = c->prm.Kp;
    w->arg[6] = c->prm.Kd;
    w->res[0] = c->u_safe;
    if (CT_LAW(w->arg, w->res, w->iw, w->w, 0) != 0 || !all_finite(c->u_safe, NJ)) {
        for (i = 0; i < NJ; ++i) {
            c->u_safe[i] = 0;
        }
        return COBOT_NOT_FINITE;
    }
    if (c->prm.saturate) {
        for (i = 0; i < NJ; ++i) {
            casadi_real m = c->prm.tau_max[i];
            c->u_safe[i] = c->u_safe[i] < -m ? -m : (c->u_safe[i] > m ? m : c->u_safe[i]);
        }
    }
    return COBOT_OK;
}

cobot_status cobot_ctrl_init(cobot_ctrl *c, const cobot_params *prm, const casadi_real q0[NJ])
{
    cobot_status st;
    casadi_int sz[4] = {0, 0, 0, 0};
    int i;
    if (c == 0) {
        return COBOT_BAD_PARAMS | COBOT_NOT_INITIALISED;
    }
    c->initialised = 0;
    if (prm == 0 || q0 == 0) {
        return COBOT_BAD_PARAMS | COBOT_NOT_INITIALISED;
    }
    st = CHECK_WORK(&c->work, ik_step_work);
    st |= CHECK_WORK(&c->work, ik_step_rate_work);
    st |= CHECK_WORK(&c->work, computed_torque_work);
    if (st == COBOT_OK) st = check_layout();
    if (st == COBOT_OK) st = check_params(prm);
    if (st == COBOT_OK) st = cobot_path_init(&c->path, &prm->path);
    if (st == COBOT_OK && !all_finite(q0, NJ)) st = COBOT_BAD_INPUT;
    if (st == COBOT_OK && !inside_limits(prm, q0)) st = COBOT_JOINT_LIMIT;
    if (st != COBOT_OK) {
        return st | COBOT_NOT_INITIALISED;
    }
    c->prm = *prm;
    pack_ik_params(&c->prm, c->p_ik);
    c->k = 0;
    copy(c->q_d, q0, NJ);
    st = hold_torque_at(c, q0);
    if (st != COBOT_OK) {
        return st | COBOT_NOT_INITIALISED;
    }
    for (i = 0; i < NJ; ++i) {
        c->last.u[i] = c->u_safe[i];
    }
    c->last.status = COBOT_OK;
    c->initialised = 1;
    return COBOT_OK;
}

cobot_status cobot_ctrl_reset(cobot_ctrl *c, const casadi_real q0[NJ], long k)
{
    if (c == 0 || !c->initialised) {
        return COBOT_NOT_INITIALISED;
    }
    if (q0 == 0 || !all_finite(q0, NJ)) {
        return COBOT_BAD_INPUT;
    }
    if (!inside_limits(&c->prm, q0)) {
        return COBOT_JOINT_LIMIT;
    }
    if (k < 0 || k > COBOT_TICK_MAX) {
        return COBOT_BAD_PARAMS;
    }
    copy(c->q_d, q0, NJ);
    c->k = k;
    return COBOT_OK;
}

cobot_status cobot_ctrl_desired_rate(cobot_ctrl *c, casadi_real qd_d[NJ])
{
    casadi_real eta_d[6], eta_d_dot[6], ik_status = 0;
    cobot_status st;
    int i;
    if (qd_d == 0) {
        return COBOT_BAD_INPUT;
    }
    for (i = 0; i < NJ; ++i) qd_d[i] = 0;
    if (c == 0 || !c->initialised) {
        return COBOT_NOT_INITIALISED;
    }
    cobot_path_eval(&c->path, (casadi_real)c->k * c->prm.dt, eta_d, eta_d_dot, 0);
    if (ik_step(c, c->q_d, eta_d, eta_d_dot, qd_d, &ik_status) != 0 || !all_finite(qd_d, NJ)) {
        for (i = 0; i < NJ; ++i) qd_d[i] = 0;
        return COBOT_NOT_FINITE;
    }
    st = ik_bits(ik_status);
    return st;
}

/* one call at q_d (<robot>_ik_step_rate): qdot (bit for bit the IK step's, the k1 of RK4), its
 * time derivative q̈_d along the motion, and the IK step's diagnostics and status bits */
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

cobot_status cobot_ctrl_step(cobot_ctrl *c, const casadi_real q[NJ], const casadi_real qd[NJ], casadi_real u[NJ])
{
    cobot_tick *tk;
    cobot_status st = COBOT_OK;
    casadi_real dt, t, eta_d_ddot[6], eta_m[6], eta_m_dot[6], eta_n[6], eta_n_dot[6];
    casadi_real k2[NJ], k3[NJ], k4[NJ], qs[NJ], q_next[NJ], u_new[NJ], ik_status = 0, h;
    int i, fail = 0;
    if (c == 0 || !c->initialised) {
        if (u != 0) {
            for (i = 0; i < NJ; ++i) u[i] = 0;
        }
        return COBOT_NOT_INITIALISED | COBOT_HELD;
    }
    if (u == 0) {
        c->last.status = COBOT_BAD_INPUT;
        return COBOT_BAD_INPUT;
    }
    tk = &c->last;
    dt = c->prm.dt;
    tk->k = c->k;
    t = (casadi_real)c->k * dt;
    tk->t = t;

    /* 1. the measurement */
    if (q == 0 || qd == 0 || !all_finite(q, NJ) || !all_finite(qd, NJ)) {
        st |= COBOT_BAD_INPUT;
    } else if (!inside_limits(&c->prm, q)) {
        st |= COBOT_JOINT_LIMIT;
    }

    /* 2. the path at t_k; 3. IK at q_d: qd_d = q̇(q_d, t_k) and qdd_d */
    cobot_path_eval(&c->path, t, tk->eta_d, tk->eta_d_dot, eta_d_ddot);
    copy(tk->q_d, c->q_d, NJ);
    fail |= ik_rate(c, c->q_d, tk->eta_d, tk->eta_d_dot, eta_d_ddot, tk->qd_d, tk->qdd_d, tk, &ik_status);
    st |= ik_bits(ik_status);

    /* 4. the command of eq. (25) */
    for (i = 0; i < NJ; ++i) u_new[i] = 0;
    if (!(st & COBOT_BAD_INPUT)) {
        fail |= law(c, q, qd, tk, u_new);
        if (c->prm.saturate) {
            for (i = 0; i < NJ; ++i) {
                casadi_real m = c->prm.tau_max[i], v = u_new[i];
                casadi_real clipped = v < -m ? -m : (v > m ? m : v);
                if (clipped != v) st |= COBOT_SATURATED;
                u_new[i] = clipped;
            }
        }
    }

    /* 5. q_d to t_{k+1}, eq. (18), as ik_loop.run_path */
    if (c->prm.integrator == COBOT_EULER) {
        for (i = 0; i < NJ; ++i) q_next[i] = c->q_d[i] + dt * tk->qd_d[i];
    } else {
        casadi_real t_mid = t + (casadi_real)0.5 * dt, t_next = (casadi_real)(c->k + 1) * dt; /* k < COBOT_TICK_MAX */
        cobot_path_eval(&c->path, t_mid, eta_m, eta_m_dot, 0);
        cobot_path_eval(&c->path, t_next, eta_n, eta_n_dot, 0);
        h = (casadi_real)0.5 * dt;
        for (i = 0; i < NJ; ++i) qs[i] = c->q_d[i] + h * tk->qd_d[i];
        fail |= ik_step(c, qs, eta_m, eta_m_dot, k2, 0);
        for (i = 0; i < NJ; ++i) qs[i] = c->q_d[i] + h * k2[i];
        fail |= ik_step(c, qs, eta_m, eta_m_dot, k3, 0);
        for (i = 0; i < NJ; ++i) qs[i] = c->q_d[i] + dt * k3[i];
        fail |= ik_step(c, qs, eta_n, eta_n_dot, k4, 0);
        h = dt / (casadi_real)6;
        for (i = 0; i < NJ; ++i) {
            q_next[i] = c->q_d[i] + h * (tk->qd_d[i] + (casadi_real)2 * k2[i] + (casadi_real)2 * k3[i] + k4[i]);
        }
    }

    /* 6. checks */
    if (fail || !all_finite(tk->qd_d, NJ) || !all_finite(tk->qdd_d, NJ) || !all_finite(u_new, NJ) ||
        !all_finite(q_next, NJ) || !isfinite(tk->e_pos) || !isfinite(tk->e_rot) || !isfinite(tk->w) ||
        !isfinite(tk->lambda2) || !isfinite(tk->cos_theta)) {
        st |= COBOT_NOT_FINITE;
    }
    if (!(st & COBOT_NOT_FINITE) && !inside_limits(&c->prm, q_next)) {
        st |= COBOT_JOINT_LIMIT;
    }
    if (st & COBOT_FAULTS) {
        copy(u, c->u_safe, NJ); /* hold the last safe command; q_d and k stay */
        st |= COBOT_HELD;
    } else {
        copy(u, u_new, NJ);
        copy(c->u_safe, u_new, NJ);
        copy(c->q_d, q_next, NJ);
        if (c->k < COBOT_TICK_MAX) {
            c->k += 1; /* past COBOT_TICK_MAX (25 days at 1 kHz) the path time stops: it has long ended */
        }
    }
    copy(tk->u, u, NJ);
    tk->status = st;
    return st;
}
