/* fuzz_step.c - seeded random and adversarial inputs to the controller's steps and init.
 *
 *   fuzz [--cases N] [--seed S] [--qp-cases M]
 *
 * Each case sets the desired state (cobot_ctrl_reset: q_d, tick), the fault reaction (gravity,
 * zero or hold, at random) and a measurement (q, qd), drawn from: random in-limit values, exact
 * limits and values just outside them, the singular configurations of scenario_<robot>.c
 * (Jacobian-singular, RPY-singular), and per-element adversarial values (NaN, +-Inf, +-1e308,
 * +-1e30, subnormals, -0); one step in 8 goes through cobot_ctrl_step_target or _step_setpoint
 * with a setpoint that is the path's or adversarial; one case in 16 runs a short stretch of
 * consecutive ticks, one in 64 corrupts one field of the parameter block for init.
 * After every call it checks the contract: the status has only defined bits, the command is finite;
 * a fault sets exactly one reaction bit, the one of the configured reaction, and the command is
 * exactly that reaction's (g(q) of the generated <robot>_gravity at the measured q, clipped when
 * saturating, or 0 when q is not finite; 0; the previous command), q_d and k unchanged; no fault
 * means no reaction bit and the returned command becomes the last one.
 * Each case runs one of three controllers, ik_method nullspace, qp (<robot>_ik_step_qp, the frozen
 * box and the warm start) or pinv, chosen at random; the init cases also corrupt the method and the
 * QP's parameters.
 * Then M (default 100000) direct calls of the generated <robot>_ik_step_qp as the harness makes them
 * (fuzz_qp below): states on and beyond the limits, near singularities, random valid and invalid
 * parameters, random warm starts; with finite inputs the status must be an integer in [0, 63] (the
 * harness's defined bits), qdot finite and inside the box computed here independently (0 with
 * status bit 4 exactly when the parameters are invalid), the iteration count in [0, 3], y finite;
 * with non-finite elements in the inputs the harness's reading of the outputs must be defined
 * (NaN status or qdot -> COBOT_NOT_FINITE, a fault).
 * Built with ASan + UBSan (make sanitize), any undefined behaviour aborts the run.
 * Prints the count of every status bit; exits 1 on the first contract violation.
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cobot_ctrl.h"
#include "cobot_scenario.h"

#define NJ COBOT_N

static unsigned long long rng_state;

static unsigned long long next_u64(void)
{ /* xorshift64* */
    rng_state ^= rng_state >> 12;
    rng_state ^= rng_state << 25;
    rng_state ^= rng_state >> 27;
    return rng_state * 2685821657736338717ULL;
}

static double uniform(void)
{
    return (double)(next_u64() >> 11) * (1.0 / 9007199254740992.0);
}

static int pick(int n)
{
    return (int)(next_u64() % (unsigned long long)n);
}

static casadi_real adversarial(void)
{
    switch (pick(12)) {
    case 0: return (casadi_real)NAN;
    case 1: return (casadi_real)INFINITY;
    case 2: return (casadi_real)-INFINITY;
    case 3: return (casadi_real)1e308; /* +-Inf in the float build */
    case 4: return (casadi_real)-1e308;
    case 5: return (casadi_real)1e30;
    case 6: return (casadi_real)-1e30;
    case 7: return (casadi_real)1e-310; /* subnormal (0 in float) */
    case 8: return (casadi_real)-0.0;
    case 9: return (casadi_real)1e15;
    case 10: return (casadi_real)(uniform() * 2e6 - 1e6);
    default: return 0;
    }
}

/* a joint vector of kind 0 random in limits, 1 exact limits, 2 just outside, 3 singular, 4 adversarial
 * elements mixed into in-limit values */
static void joints(const cobot_params *p, casadi_real *q, int kind)
{
    int i, sk;
    for (i = 0; i < NJ; ++i) {
        q[i] = p->q_min[i] + (casadi_real)uniform() * (p->q_max[i] - p->q_min[i]);
    }
    switch (kind) {
    case 1:
        for (i = 0; i < NJ; ++i) {
            if (pick(2)) q[i] = pick(2) ? p->q_min[i] : p->q_max[i];
        }
        break;
    case 2:
        i = pick(NJ);
        q[i] = pick(2) ? p->q_min[i] - (casadi_real)1e-9 * (casadi_real)(1 + pick(1000))
                       : p->q_max[i] + (casadi_real)1e-9 * (casadi_real)(1 + pick(1000));
        break;
    case 3: {
        int n = 0;
        while (cobot_scenario_singular(n, q, &sk)) ++n;
        if (n > 0) cobot_scenario_singular(pick(n), q, &sk);
        break;
    }
    case 4: {
        int m = 1 + pick(NJ);
        while (m--) q[pick(NJ)] = adversarial();
        break;
    }
    default:
        break;
    }
}

static void velocities(casadi_real *qd)
{
    int i, kind = pick(5);
    double scale = kind == 0 ? 0.0 : (kind == 1 ? 0.1 : (kind == 2 ? 3.0 : 1e3));
    for (i = 0; i < NJ; ++i) qd[i] = (casadi_real)((uniform() * 2 - 1) * scale);
    if (kind == 4) {
        int m = 1 + pick(NJ);
        while (m--) qd[pick(NJ)] = adversarial();
    }
}

static int finite_vec(const casadi_real *x, int n)
{
    int i;
    for (i = 0; i < n; ++i) {
        if (!isfinite(x[i])) return 0;
    }
    return 1;
}

static long counts[32], cases_run, steps_run, resets_rejected, inits_rejected;
static long method_cases[3];

static void count_bits(cobot_status st)
{
    cobot_status b;
    int j;
    for (b = 1, j = 0; b != 0 && b <= COBOT_LAST_BIT; b <<= 1, ++j) {
        if (st & b) counts[j] += 1;
    }
}

/* the command the fault reaction must give, computed here independently of the library */
static cobot_status expected_reaction(const cobot_ctrl *c, const casadi_real *q, const casadi_real *before,
                                      casadi_real *u)
{
    static const casadi_real *arg[CC_MAC(GRAVITY_SZ_ARG)];
    static casadi_real *res[CC_MAC(GRAVITY_SZ_RES)];
    static casadi_int iw[CC_MAX(CC_MAC(GRAVITY_SZ_IW), 1)];
    static casadi_real w[CC_MAX(CC_MAC(GRAVITY_SZ_W), 1)];
    int i;
    if (c->prm.fault_reaction == COBOT_REACT_HOLD) {
        memcpy(u, before, NJ * sizeof u[0]);
        return COBOT_HELD;
    }
    if (c->prm.fault_reaction == COBOT_REACT_GRAVITY && q != 0 && finite_vec(q, NJ)) {
        arg[0] = q;
        res[0] = u;
        if (CC_FN(gravity)(arg, res, iw, w, 0) == 0 && finite_vec(u, NJ)) {
            if (c->prm.saturate) {
                for (i = 0; i < NJ; ++i) {
                    casadi_real m = c->prm.tau_max[i];
                    u[i] = u[i] < -m ? -m : (u[i] > m ? m : u[i]);
                }
            }
            return COBOT_GRAVITY_HOLD;
        }
    }
    for (i = 0; i < NJ; ++i) u[i] = 0;
    return COBOT_ZERO_TORQUE;
}

/* the setpoint of the controller's current tick from its own path, or adversarial elements in it */
static void make_setpoint(const cobot_ctrl *c, cobot_setpoint *sp, int adversarial_elements)
{
    casadi_real dt = c->prm.dt, t = (casadi_real)c->k * dt;
    casadi_real *fields[7];
    fields[0] = sp->eta_d;
    fields[1] = sp->eta_d_dot;
    fields[2] = sp->eta_d_ddot;
    fields[3] = sp->eta_mid;
    fields[4] = sp->eta_mid_dot;
    fields[5] = sp->eta_next;
    fields[6] = sp->eta_next_dot;
    cobot_path_eval(&c->path, t, sp->eta_d, sp->eta_d_dot, sp->eta_d_ddot);
    cobot_path_eval(&c->path, t + (casadi_real)0.5 * dt, sp->eta_mid, sp->eta_mid_dot, 0);
    cobot_path_eval(&c->path, t + dt, sp->eta_next, sp->eta_next_dot, 0);
    while (adversarial_elements-- > 0) fields[pick(7)][pick(6)] = adversarial();
}

/* one step through cobot_ctrl_step (most), _step_target or _step_setpoint, then the contract */
static int check_step(cobot_ctrl *c, const casadi_real *q, const casadi_real *qd, long id)
{
    casadi_real u[NJ], before[NJ], want[NJ], q_d_before[NJ];
    cobot_status st, react_bits, want_bit;
    long k_before = c->k;
    int i, how = pick(8);
    memcpy(before, c->u_last, sizeof before);
    memcpy(q_d_before, c->q_d, sizeof q_d_before);
    for (i = 0; i < NJ; ++i) u[i] = (casadi_real)NAN; /* the step must overwrite it */
    if (how == 0 || how == 1) {
        cobot_setpoint sp;
        make_setpoint(c, &sp, pick(2) ? 0 : 1 + pick(3));
        if (how == 0) st = cobot_ctrl_step_target(c, sp.eta_d, sp.eta_d_dot, sp.eta_d_ddot, q, qd, u);
        else st = cobot_ctrl_step_setpoint(c, pick(64) == 0 ? 0 : &sp, q, qd, u);
    } else {
        st = cobot_ctrl_step(c, q, qd, u);
    }
    steps_run += 1;
    count_bits(st);
    if (st & ~COBOT_ALL_BITS) {
        fprintf(stderr, "case %ld: undefined status bits 0x%lx\n", id, st);
        return 0;
    }
    if (!finite_vec(u, NJ)) {
        fprintf(stderr, "case %ld: non-finite command (status 0x%lx)\n", id, st);
        return 0;
    }
    react_bits = st & COBOT_REACTION;
    if (st & COBOT_FAULTS) {
        want_bit = expected_reaction(c, q, before, want);
        if (react_bits != want_bit || memcmp(u, want, sizeof want) != 0) {
            fprintf(stderr, "case %ld: fault 0x%lx (reaction %d) without the reaction's command\n", id, st,
                    c->prm.fault_reaction);
            return 0;
        }
        if (c->k != k_before || memcmp(c->q_d, q_d_before, sizeof q_d_before) != 0) {
            fprintf(stderr, "case %ld: fault 0x%lx moved the desired state\n", id, st);
            return 0;
        }
    } else if (react_bits) {
        fprintf(stderr, "case %ld: reaction without a fault (0x%lx)\n", id, st);
        return 0;
    } else if (memcmp(c->u_last, u, sizeof u) != 0) {
        fprintf(stderr, "case %ld: the returned command is not the last command\n", id);
        return 0;
    }
    if (c->last.status != st || memcmp(c->last.u, u, sizeof u) != 0) {
        fprintf(stderr, "case %ld: the tick record differs from the returned status or command\n", id);
        return 0;
    }
    return 1;
}

/* corrupt one field of the parameter block; init must refuse or work, never crash */
static int fuzz_init(const cobot_params *base, const casadi_real *q0, long id)
{
    static cobot_ctrl c2;
    cobot_params p = *base;
    casadi_real q[NJ], qd[NJ];
    cobot_status st;
    casadi_real v = pick(3) ? adversarial() : (casadi_real)(uniform() * 4 - 2);
    int i = pick(NJ);
    switch (pick(18)) {
    case 0: p.dt = v; break;
    case 1: p.K[pick(6)] = v; break;
    case 2: p.W[i] = v; break;
    case 3: p.c[i] = v; break;
    case 4: p.alpha = v; break;
    case 5: p.lambda0 = v; break;
    case 6: p.w0 = v; break;
    case 7: p.cos_theta_min = v; break;
    case 8: p.Kp[i] = v; break;
    case 9: p.q_min[i] = v; break;
    case 10: p.path.A[pick(3)] = v; break;
    case 11: p.path.tf = v; break;
    case 12: p.integrator = pick(4) - 1; p.orientation_mode = pick(4) - 1; p.saturate = pick(2); break;
    case 13: p.fault_reaction = pick(5) - 1; p.Kd[i] = v; break;
    case 16: p.ik_method = pick(5) - 1; break;
    case 17: /* the QP's parameters */
        p.ik_method = COBOT_IK_QP;
        switch (pick(6)) {
        case 0: p.qd_max[i] = v; break;
        case 1: p.qp_gamma = v; break;
        case 2: p.qp_gamma = (casadi_real)(1 + pick(3)) / p.dt; break; /* gamma dt = 1, 2, 3: 1 is refused too */
        case 3: p.qp_lambda_task = v; break;
        case 4: p.qp_tol = v; break;
        default: p.qp_warm = pick(4) - 1; break;
        }
        break;
    case 14: p.tau_max[i] = v; p.saturate = 1; p.q_max[i] = p.q_min[i] + v; break;
    default: p.path.kind = pick(3); p.path.bulge[0] = p.path.B[0] - p.path.A[0];
        p.path.bulge[1] = p.path.B[1] - p.path.A[1]; p.path.bulge[2] = p.path.B[2] - p.path.A[2]; break;
    }
    st = cobot_ctrl_init(&c2, &p, q0);
    count_bits(st);
    if (st & ~COBOT_ALL_BITS) {
        fprintf(stderr, "case %ld: init returned undefined bits 0x%lx\n", id, st);
        return 0;
    }
    if (st != COBOT_OK) {
        inits_rejected += 1;
        if (!(st & COBOT_NOT_INITIALISED) || !(st & ~COBOT_NOT_INITIALISED)) {
            fprintf(stderr, "case %ld: failed init without COBOT_NOT_INITIALISED and a cause (0x%lx)\n", id, st);
            return 0;
        }
        /* a step on the refused controller must say so and still write a finite command */
        joints(base, q, 0);
        velocities(qd);
        {
            casadi_real u[NJ];
            int j;
            for (j = 0; j < NJ; ++j) u[j] = (casadi_real)NAN;
            st = cobot_ctrl_step(&c2, q, qd, u);
            if (st != (COBOT_NOT_INITIALISED | COBOT_ZERO_TORQUE) || !finite_vec(u, NJ) || u[0] != 0) {
                fprintf(stderr, "case %ld: step after a failed init: 0x%lx\n", id, st);
                return 0;
            }
        }
        return 1;
    }
    joints(base, q, pick(5));
    velocities(qd);
    return check_step(&c2, q, qd, id);
}

/* --- direct calls of <robot>_ik_step_qp ------------------------------------------------------ */

#define QP_NP COBOT_N_PQP
static long qp_calls, qp_nonfinite_inputs, qp_refused, qp_invalid_params, qp_status_bits[6], qp_iter_hist[4];

/* the parameter vector of one QP call: the scenario's (as cobot_ctrl_init packs it), then random
 * valid changes, and with probability 1/4 one invalid value; returns 1 if it is valid per docs/ik.md
 * (W_i > 0, qd_max_i >= 0, q_min_i <= q_max_i, gamma > 0, lambda_task > 0) */
static int qp_params(const cobot_params *base, casadi_real *v, int *finite)
{
    cobot_params p = *base;
    int i, k = 0, valid = 1;
    casadi_real F = (casadi_real)(0.05 + 0.95 * uniform());
    if (pick(2)) { /* shrink the box about the middle */
        for (i = 0; i < NJ; ++i) {
            casadi_real mid = (casadi_real)0.5 * (p.q_min[i] + p.q_max[i]), half = (casadi_real)0.5 * (p.q_max[i] - p.q_min[i]);
            p.q_min[i] = mid - F * half;
            p.q_max[i] = mid + F * half;
        }
    }
    if (pick(2)) {
        for (i = 0; i < NJ; ++i) p.W[i] = (casadi_real)(1e-3 * pow(1e6, uniform()));
    }
    if (pick(2)) p.alpha = (casadi_real)(uniform() * 200 - 100);
    if (pick(4) == 0) p.lambda0 = (casadi_real)uniform();
    if (pick(4) == 0) p.orientation_mode = pick(2);
    if (pick(4) == 0) for (i = 0; i < 6; ++i) p.K[i] = (casadi_real)(100 * uniform());
    if (pick(2)) for (i = 0; i < NJ; ++i) p.qd_max[i] = pick(16) == 0 ? 0 : (casadi_real)(1e-3 + 10 * uniform());
    if (pick(2)) p.qp_gamma = (casadi_real)(1e-3 + 1000 * uniform());
    if (pick(4) == 0) p.qp_lambda_task = (casadi_real)(1e-6 + uniform());
    if (pick(4) == 0) p.qp_tol = pick(2) ? 0 : (casadi_real)(1e-3 * uniform());
    p.qp_warm = pick(2);
    if (pick(4) == 0) { /* one invalid value */
        i = pick(NJ);
        switch (pick(5)) {
        case 0: p.W[i] = pick(2) ? 0 : (casadi_real)-uniform(); break;
        case 1: p.qd_max[i] = (casadi_real)-(1e-6 + uniform()); break;
        case 2: p.q_min[i] = p.q_max[i] + (casadi_real)(1e-6 + uniform()); break;
        case 3: p.qp_gamma = pick(2) ? 0 : (casadi_real)-uniform(); break;
        default: p.qp_lambda_task = pick(2) ? 0 : (casadi_real)-uniform(); break;
        }
    }
    for (i = 0; i < NJ; ++i) {
        if (!(p.W[i] > 0) || !(p.qd_max[i] >= 0) || !(p.q_min[i] <= p.q_max[i])) valid = 0;
    }
    if (!(p.qp_gamma > 0) || !(p.qp_lambda_task > 0)) valid = 0;
    for (i = 0; i < 6; ++i) v[k++] = p.K[i];
    for (i = 0; i < NJ; ++i) v[k++] = p.W[i];
    for (i = 0; i < NJ; ++i) v[k++] = p.c[i];
    v[k++] = p.alpha;
    v[k++] = p.lambda0;
    v[k++] = p.w0;
    v[k++] = (casadi_real)p.orientation_mode;
    v[k++] = p.cos_theta_min;
    for (i = 0; i < NJ; ++i) v[k++] = p.q_min[i];
    for (i = 0; i < NJ; ++i) v[k++] = p.q_max[i];
    for (i = 0; i < NJ; ++i) v[k++] = p.qd_max[i];
    v[k++] = p.qp_gamma;
    v[k++] = p.qp_lambda_task;
    v[k++] = p.qp_tol;
    v[k++] = (casadi_real)p.qp_warm;
    *finite = 1;
    if (pick(32) == 0) { /* adversarial elements in p */
        int m = 1 + pick(3);
        while (m--) v[pick(QP_NP)] = adversarial();
        *finite = 0; /* outside the domain: no claim about the box */
        valid = 0;
    }
    return valid;
}

/* joints for the QP: in limits, on them, just beyond, singular, beyond by up to 1 rad (a joint the
 * box drives back), or adversarial elements (kind 4: the only one outside the function's domain,
 * which ends at non-finite values and |q| >= 1e6 rad, where its sin/cos give NaN); 1 for kind 4 */
static int qp_joints(const cobot_params *p, casadi_real *q)
{
    int kind = pick(6), i;
    if (kind == 5) {
        joints(p, q, 0);
        i = pick(NJ);
        q[i] = pick(2) ? p->q_min[i] - (casadi_real)uniform() : p->q_max[i] + (casadi_real)uniform();
    } else {
        joints(p, q, kind);
    }
    return kind == 4;
}

static void dump(const char *name, const casadi_real *x, int n)
{
    int i;
    fprintf(stderr, "  %s", name);
    for (i = 0; i < n; ++i) fprintf(stderr, " %.17g", (double)x[i]);
    fprintf(stderr, "\n");
}

/* one call as cobot_ctrl.c's qp_step makes it; 0 on a contract violation */
static int fuzz_qp(const cobot_params *base, const cobot_path *path, casadi_real *y_prev, long id)
{
    static const casadi_real *arg[CC_MAC(IK_STEP_QP_SZ_ARG)];
    static casadi_real *res[CC_MAC(IK_STEP_QP_SZ_RES)];
    static casadi_int iw[CC_MAX(CC_MAC(IK_STEP_QP_SZ_IW), 1)];
    static casadi_real w[CC_MAX(CC_MAC(IK_STEP_QP_SZ_W), 1)];
    casadi_real pv[QP_NP], q[NJ], q_ref[NJ], eta[6], eta_dot[6], y_in[6], qdot[NJ], y[6], status = -1, it = -1;
    casadi_real scale, eta_out[6], diag[5];
    int i, valid, p_finite, in_domain, accepted, ret, b, adv;
    valid = qp_params(base, pv, &p_finite);
    adv = qp_joints(base, q);
    if (pick(2)) memcpy(q_ref, q, sizeof q); /* the frozen box at the state itself (the k1 call) */
    else adv |= qp_joints(base, q_ref);
    cobot_path_eval(path, (casadi_real)(uniform() * 12 - 1), eta, eta_dot, 0);
    if (pick(2)) for (i = 0; i < 6; ++i) eta[i] += (casadi_real)(uniform() - 0.5) * (i < 3 ? (casadi_real)0.5 : (casadi_real)6.3);
    scale = (casadi_real)(pick(4) == 0 ? 0.0 : (pick(2) ? 1.0 : 30.0));
    for (i = 0; i < 6; ++i) eta_dot[i] += scale * (casadi_real)(uniform() * 2 - 1);
    switch (pick(4)) {
    case 0: for (i = 0; i < 6; ++i) y_in[i] = 0; break;
    case 1: memcpy(y_in, y_prev, sizeof y_in); break;
    case 2: for (i = 0; i < 6; ++i) y_in[i] = (casadi_real)((uniform() * 2 - 1) * pow(10.0, uniform() * 8 - 4)); break;
    default: for (i = 0; i < 6; ++i) y_in[i] = (casadi_real)((uniform() * 2 - 1) * 1e-3); break;
    }
    if (pick(32) == 0) { /* adversarial elements in a state input */
        casadi_real *pick_in[4];
        pick_in[0] = q;
        pick_in[1] = q_ref;
        pick_in[2] = eta;
        pick_in[3] = y_in;
        i = pick(4);
        pick_in[i][pick(i < 2 ? NJ : 6)] = adversarial();
        adv = 1;
    }
    in_domain = !adv && p_finite;
    for (i = 0; i < CC_MAC(IK_STEP_QP_SZ_RES); ++i) res[i] = 0;
    arg[0] = q;
    arg[1] = eta;
    arg[2] = eta_dot;
    arg[3] = pv;
    arg[4] = q_ref;
    arg[5] = y_in;
    for (i = 0; i < NJ; ++i) qdot[i] = (casadi_real)NAN;
    res[0] = qdot;
    res[2] = eta_out;
    for (i = 0; i < 5; ++i) res[4 + i] = &diag[i]; /* e_pos, e_rot, w, lambda2, cos_theta */
    res[9] = &status;
    res[12] = &it;
    res[13] = y;
    ret = CC_FN(ik_step_qp)(arg, res, iw, w, 0);
    qp_calls += 1;
    if (ret != 0) {
        fprintf(stderr, "qp case %ld: ik_step_qp returned %d\n", id, ret);
        return 0;
    }
    /* what the harness accepts (cobot_ctrl.c: qp_bits, the tick's checks): a status in [0, 63] and
     * finite qdot, y and diagnostics (y may be NaN with status bit 4); anything else is COBOT_NOT_FINITE, a fault whose command is
     * the fault reaction's: defined too. Inside the domain everything must be accepted. */
    accepted = status >= 0 && status <= 63 && finite_vec(qdot, NJ) && finite_vec(eta_out, 6) && finite_vec(diag, 5) &&
               (finite_vec(y, 6) || ((int)status & 4)); /* with bad parameters (bit 4, a fault) y means nothing */
    if (!in_domain) {
        qp_nonfinite_inputs += 1;
        if (!accepted) {
            qp_refused += 1;
            return 1;
        }
    } else if (!accepted) {
        fprintf(stderr, "qp case %ld: inputs in the domain but status %g, qdot finite %d, y finite %d, diagnostics finite %d\n",
                id, (double)status, finite_vec(qdot, NJ), finite_vec(y, 6), finite_vec(diag, 5) && finite_vec(eta_out, 6));
        dump("q", q, NJ);
        dump("eta_d", eta, 6);
        dump("eta_d_dot", eta_dot, 6);
        dump("p", pv, QP_NP);
        dump("q_ref", q_ref, NJ);
        dump("y_warm", y_in, 6);
        dump("qdot", qdot, NJ);
        dump("y", y, 6);
        dump("e_pos e_rot w lambda2 cos_theta", diag, 5);
        return 0;
    }
    if (status != (casadi_real)(int)status) {
        fprintf(stderr, "qp case %ld: status %g is not an integer\n", id, (double)status);
        return 0;
    }
    b = (int)status;
    for (i = 0; i < 6; ++i) {
        if (b & (1 << i)) qp_status_bits[i] += 1;
    }
    if (!(it >= 0 && it <= 3 && it == (casadi_real)(int)it)) {
        fprintf(stderr, "qp case %ld: iterations %g\n", id, (double)it);
        return 0;
    }
    qp_iter_hist[(int)it] += 1;
    if (!in_domain) {
        /* accepted although outside the domain: a defined status and finite outputs, nothing more to claim */
    } else if (!valid) {
        int invalid = 0;
        for (i = 0; i < NJ; ++i) {
            if (!(pv[6 + i] > 0) || !(pv[COBOT_N_P + 2 * NJ + i] >= 0) || !(pv[COBOT_N_P + i] <= pv[COBOT_N_P + NJ + i])) invalid = 1;
        }
        if (!(pv[COBOT_N_P + 3 * NJ] > 0) || !(pv[COBOT_N_P + 3 * NJ + 1] > 0)) invalid = 1;
        if (invalid) {
            qp_invalid_params += 1;
            if (!(b & 4)) {
                fprintf(stderr, "qp case %ld: invalid parameters without status bit 4 (%d)\n", id, b);
                return 0;
            }
            for (i = 0; i < NJ; ++i) {
                if (qdot[i] != 0) {
                    fprintf(stderr, "qp case %ld: invalid parameters but qdot != 0\n", id);
                    return 0;
                }
            }
        }
    } else {
        if (b & 4) {
            fprintf(stderr, "qp case %ld: valid parameters but status bit 4 (%d)\n", id, b);
            return 0;
        }
        for (i = 0; i < NJ; ++i) { /* the box of docs/ik.md, computed here */
            casadi_real qmin = pv[COBOT_N_P + i], qmax = pv[COBOT_N_P + NJ + i], vmax = pv[COBOT_N_P + 2 * NJ + i];
            casadi_real g = pv[COBOT_N_P + 3 * NJ], a = g * (qmin - q_ref[i]), c = g * (qmax - q_ref[i]);
            casadi_real lo = a > -vmax ? a : -vmax, hi = c < vmax ? c : vmax;
            lo = lo < vmax ? lo : vmax;
            hi = hi > -vmax ? hi : -vmax;
            if (!(qdot[i] >= lo && qdot[i] <= hi)) {
                fprintf(stderr, "qp case %ld: qdot_%d = %.17g outside the box [%.17g, %.17g]\n", id, i + 1, (double)qdot[i],
                        (double)lo, (double)hi);
                return 0;
            }
        }
    }
    if (finite_vec(y, 6)) memcpy(y_prev, y, sizeof y); /* the harness keeps only a finite y */
    return 1;
}

int main(int argc, char **argv)
{
    static cobot_ctrl ctrls[3];
    cobot_ctrl *cp;
    cobot_params prm;
    casadi_real q0[NJ], q[NJ], qd[NJ];
    long n_cases = 100000, n_qp = 100000, id;
    casadi_real y_prev[6] = {0, 0, 0, 0, 0, 0};
    unsigned long long seed = 1;
    int i, kinds_seen = 0, dummy;
    cobot_status st, b;
    for (i = 1; i + 1 < argc; i += 2) {
        if (strcmp(argv[i], "--cases") == 0) n_cases = strtol(argv[i + 1], 0, 10);
        else if (strcmp(argv[i], "--seed") == 0) seed = strtoull(argv[i + 1], 0, 10);
        else if (strcmp(argv[i], "--qp-cases") == 0) n_qp = strtol(argv[i + 1], 0, 10);
        else {
            fprintf(stderr, "usage: fuzz [--cases N] [--seed S] [--qp-cases M]\n");
            return 2;
        }
    }
    rng_state = seed * 0x9E3779B97F4A7C15ULL + 1;
    cobot_scenario_params(&prm);
    if (!cobot_scenario_path("line", &prm.path, q0)) return 2;
    prm.saturate = 1; /* as a firmware would run it; the init cases also try it off */
    for (i = 0; i < 3; ++i) { /* one controller per IK method */
        cobot_params pm = prm;
        pm.ik_method = i == 0 ? COBOT_IK_NULLSPACE : (i == 1 ? COBOT_IK_QP : COBOT_IK_PINV);
        st = cobot_ctrl_init(&ctrls[i], &pm, q0);
        if (st != COBOT_OK) {
            fprintf(stderr, "fuzz: init (ik_method %d) failed 0x%lx\n", pm.ik_method, st);
            return 1;
        }
    }
    while (cobot_scenario_singular(kinds_seen, q, &dummy)) ++kinds_seen;

    for (id = 0; id < n_cases; ++id) {
        int ok = 1;
        cases_run += 1;
        if (pick(64) == 0) {
            ok = fuzz_init(&prm, q0, id);
        } else {
            int m = pick(3);
            long k = pick(4) == 0 ? (long)pick(20000) : (pick(8) == 0 ? COBOT_TICK_MAX - pick(3) : (long)pick(10001));
            joints(&prm, q, pick(5));
            if (pick(16) == 0) k = -1 - pick(5); /* rejected */
            cp = &ctrls[m];
            method_cases[m] += 1;
            st = cobot_ctrl_reset(cp, q, k);
            count_bits(st);
            if (st & ~COBOT_ALL_BITS) {
                fprintf(stderr, "case %ld: reset returned undefined bits 0x%lx\n", id, st);
                return 1;
            }
            if (st != COBOT_OK) resets_rejected += 1;
            /* the reaction of this case (the fuzzer sets the validated copy directly: the same as
             * three controllers with the three reactions) */
            cp->prm.fault_reaction = pick(3);
            if (pick(16) == 0) { /* a stretch of consecutive ticks from the last state */
                int t, n = 2 + pick(30);
                for (t = 0; t < n && ok; ++t) {
                    memcpy(q, cp->q_d, sizeof q);
                    velocities(qd);
                    if (pick(8) == 0) q[pick(NJ)] = adversarial();
                    ok = check_step(cp, q, qd, id);
                }
            } else {
                joints(&prm, q, pick(5));
                velocities(qd);
                ok = check_step(cp, pick(64) == 0 ? 0 : q, qd, id);
            }
        }
        if (!ok) {
            fprintf(stderr, "fuzz: contract violated (seed %llu, case %ld)\n", seed, id);
            return 1;
        }
    }
    for (id = 0; id < n_qp; ++id) {
        if (!fuzz_qp(&prm, &ctrls[0].path, y_prev, id)) {
            fprintf(stderr, "fuzz: ik_step_qp contract violated (seed %llu, qp case %ld)\n", seed, id);
            return 1;
        }
    }
    printf("fuzz: %ld cases, %ld steps (seed %llu, casadi_real = %s), %ld resets and %ld inits refused, 0 violations\n",
           cases_run, steps_run, seed, sizeof(casadi_real) == sizeof(double) ? "double" : "float", resets_rejected,
           inits_rejected);
    printf("fuzz: cases by ik_method: nullspace %ld, qp %ld, pinv %ld\n", method_cases[0], method_cases[1], method_cases[2]);
    printf("fuzz qp: %ld ik_step_qp calls, %ld with inputs outside the domain (%ld of them refused as not_finite), "
           "%ld with invalid parameters, 0 violations; "
           "status bits damped=%ld rpy_singular=%ld bad_params=%ld iteration_cap=%ld task_infeasible=%ld bound_active=%ld; "
           "iterations 0/1/2/3: %ld/%ld/%ld/%ld\n",
           qp_calls, qp_nonfinite_inputs, qp_refused, qp_invalid_params, qp_status_bits[0], qp_status_bits[1], qp_status_bits[2],
           qp_status_bits[3], qp_status_bits[4], qp_status_bits[5], qp_iter_hist[0], qp_iter_hist[1], qp_iter_hist[2],
           qp_iter_hist[3]);
    printf("status bits:");
    for (b = 1, i = 0; b != 0 && b <= COBOT_LAST_BIT; b <<= 1, ++i) {
        if (b & COBOT_ALL_BITS) printf(" %s=%ld", cobot_status_name(b), counts[i]);
    }
    printf("\n");
    return 0;
}
