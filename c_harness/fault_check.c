/* fault_check.c - the command of every fault reaction, checked to the bit (make fault-check).
 *
 *   fault_check
 *
 * For each reaction (gravity hold, the default; zero torque; hold the last command) and each fault
 * (a NaN, an Inf in the measured q, a NaN measured velocity, a measured joint over its limit, a
 * joint far over its limit where g(q) itself is not finite, a NaN setpoint, a NULL measurement):
 * the controller tracks the scenario's line path for a few ticks with a perfect measurement, then
 * gets the faulty tick. Checked: the status is exactly the fault's bit plus the expected reaction
 * bit, the command is exactly (memcmp) g(q) from the generated <robot>_gravity at the measured q /
 * 0 / the command of the tick before, the desired state (q_d, k) did not move, and the next
 * fault-free tick runs normally. Also: the default of the scenario and of a zeroed parameter block
 * is gravity hold, and with saturation the gravity command is clipped to +-tau_max.
 * One line per case; exit 0 when every case holds, 1 otherwise.
 */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "cobot_ctrl.h"
#include "cobot_math.h"
#include "cobot_scenario.h"

#define NJ COBOT_N

#ifdef COBOT_FLOAT_OUTPUT
#define FMT "%.9g"
#else
#define FMT "%.17g"
#endif

static int failures, cases;

/* g(q) of the generated gravity, called here directly */
static void gravity_of(const casadi_real *q, casadi_real *g)
{
    const casadi_real *arg[CC_MAC(GRAVITY_SZ_ARG)];
    casadi_real *res[CC_MAC(GRAVITY_SZ_RES)];
    casadi_int iw[CC_MAX(CC_MAC(GRAVITY_SZ_IW), 1)];
    casadi_real w[CC_MAX(CC_MAC(GRAVITY_SZ_W), 1)];
    arg[0] = q;
    res[0] = g;
    CC_FN(gravity)(arg, res, iw, w, 0);
}

static void status_names(cobot_status st, char *out, size_t n)
{
    cobot_status b;
    out[0] = '\0';
    for (b = 1; b != 0 && b <= COBOT_LAST_BIT; b <<= 1) {
        if ((st & b) && strlen(out) + 20 < n) {
            if (out[0]) strcat(out, "|");
            strcat(out, cobot_status_name(b));
        }
    }
}

static const char *reaction_name(int r)
{
    return r == COBOT_REACT_GRAVITY ? "gravity" : (r == COBOT_REACT_ZERO ? "zero" : "hold");
}

#define F_Q_NAN 0
#define F_Q_INF 1
#define F_QD_NAN 2
#define F_LIMIT 3
#define F_FAR 4
#define F_TARGET 5
#define F_NULL 6
#define N_FAULTS 7

static const char *fault_names[N_FAULTS] = {"q_nan", "q_inf", "qd_nan", "joint_limit", "far_over_limit", "target_nan",
                                            "null_q"};

static void check(int ok, const char *reaction, const char *fault, const char *what, cobot_status st)
{
    char names[256];
    status_names(st, names, sizeof names);
    cases += 1;
    if (!ok) failures += 1;
    printf("fault_check: reaction %s, fault %s: status 0x%08lx (%s): %s: %s\n", reaction, fault, st, names, what,
           ok ? "ok" : "FAILED");
}

/* the controller after `ticks` fault-free ticks of perfect tracking; its last command in u_prev */
static int start(cobot_ctrl *c, cobot_params *prm, int reaction, int saturate, casadi_real *u_prev)
{
    casadi_real q0[NJ], qd[NJ];
    int k, i;
    cobot_scenario_params(prm);
    cobot_scenario_path("line", &prm->path, q0);
    prm->fault_reaction = reaction;
    prm->saturate = saturate;
    if (cobot_ctrl_init(c, prm, q0) != COBOT_OK) return 0;
    for (i = 0; i < NJ; ++i) qd[i] = 0;
    for (k = 0; k < 200; ++k) { /* 0.2 s into the path: the command is not g(q) */
        casadi_real q[NJ];
        memcpy(q, c->q_d, sizeof q);
        if (cobot_ctrl_step(c, q, qd, u_prev) & COBOT_FAULTS) return 0;
        memcpy(qd, c->last.qd_d, sizeof qd);
    }
    return 1;
}

static void one_case(int reaction, int fault)
{
    static cobot_ctrl c;
    cobot_params prm;
    casadi_real u_prev[NJ], u[NJ], want[NJ], q[NJ], qd[NJ], q_d_before[NJ], eta[6], eta_dot[6], eta_ddot[6];
    cobot_status st, want_st, want_fault;
    long k_before;
    int i, ok;
    char what[160];
    const char *rn = reaction_name(reaction), *fn = fault_names[fault];
    if (!start(&c, &prm, reaction, 0, u_prev)) {
        check(0, rn, fn, "start", 0);
        return;
    }
    memcpy(q, c.q_d, sizeof q);
    memcpy(qd, c.last.qd_d, sizeof qd);
    memcpy(q_d_before, c.q_d, sizeof q_d_before);
    k_before = c.k;
    switch (fault) {
    case F_Q_NAN: q[2] = (casadi_real)NAN; want_fault = COBOT_Q_NOT_FINITE; break;
    case F_Q_INF: q[0] = (casadi_real)-INFINITY; want_fault = COBOT_Q_NOT_FINITE; break;
    case F_QD_NAN: qd[3] = (casadi_real)NAN; want_fault = COBOT_QD_NOT_FINITE; break;
    case F_LIMIT: q[1] = prm.q_max[1] + (casadi_real)1e-3; want_fault = COBOT_JOINT_LIMIT; break;
    case F_FAR: /* g(q) and the law are NaN there */
        q[1] = (casadi_real)1e7;
        want_fault = COBOT_JOINT_LIMIT | COBOT_NOT_FINITE;
        break;
    case F_TARGET: want_fault = COBOT_BAD_TARGET; break;
    default: want_fault = COBOT_NULL_POINTER; break;
    }
    /* the expected command */
    if (reaction == COBOT_REACT_HOLD) {
        memcpy(want, u_prev, sizeof want);
        want_st = COBOT_HELD;
    } else if (reaction == COBOT_REACT_GRAVITY && fault != F_Q_NAN && fault != F_Q_INF && fault != F_NULL &&
               fault != F_FAR) {
        gravity_of(q, want);
        want_st = COBOT_GRAVITY_HOLD;
    } else {
        for (i = 0; i < NJ; ++i) want[i] = 0;
        want_st = COBOT_ZERO_TORQUE;
    }
    if (fault == F_FAR) { /* the premise of that case: g is not finite there */
        casadi_real g[NJ];
        gravity_of(q, g);
        if (isfinite(g[0]) && isfinite(g[1])) check(0, rn, fn, "g(q) at q2 = 1e7 is finite: no such case", 0);
    }
    if (fault == F_TARGET) {
        cobot_path_eval(&c.path, (casadi_real)c.k * prm.dt, eta, eta_dot, eta_ddot);
        eta_dot[4] = (casadi_real)NAN;
        st = cobot_ctrl_step_target(&c, eta, eta_dot, eta_ddot, q, qd, u);
    } else {
        st = cobot_ctrl_step(&c, fault == F_NULL ? 0 : q, qd, u);
    }
    ok = (st & ~COBOT_DAMPED) == (want_fault | want_st) && memcmp(u, want, sizeof u) == 0 &&
         memcmp(c.q_d, q_d_before, sizeof q_d_before) == 0 && c.k == k_before;
    if (reaction == COBOT_REACT_GRAVITY && want_st == COBOT_GRAVITY_HOLD) {
        /* the case must tell the reactions apart: g(q) is neither 0 nor the last command */
        ok = ok && memcmp(want, u_prev, sizeof want) != 0 && want[1] != 0;
    }
    snprintf(what, sizeof what, "u == %s (u2 = " FMT ", last command u2 = " FMT "), q_d and k unchanged",
            want_st == COBOT_HELD ? "the last command" : (want_st == COBOT_ZERO_TORQUE ? "0" : "g(q) of the generated gravity"),
            (double)u[1], (double)u_prev[1]);
    check(ok, rn, fn, what, st);
    /* the next tick with a good measurement runs normally */
    memcpy(q, c.q_d, sizeof q);
    memcpy(qd, c.last.qd_d, sizeof qd);
    for (i = 0; i < NJ; ++i) {
        if (!isfinite(qd[i])) qd[i] = 0;
    }
    st = cobot_ctrl_step(&c, q, qd, u);
    check(!(st & (COBOT_FAULTS | COBOT_REACTION)) && c.k == k_before + 1, rn, fn, "the next good tick runs", st);
}

int main(void)
{
    static cobot_ctrl c;
    cobot_params prm;
    casadi_real u_prev[NJ], u[NJ], want[NJ], q[NJ], qd[NJ], g[NJ];
    cobot_status st;
    int r, f, i, clipped = 0;
    memset(q, 0, sizeof q);
    memset(qd, 0, sizeof qd);

    /* the default */
    cobot_scenario_params(&prm);
    check(prm.fault_reaction == COBOT_REACT_GRAVITY, "default", "-", "cobot_scenario_params gives gravity hold", 0);
    memset(&prm, 0, sizeof prm);
    check(prm.fault_reaction == COBOT_REACT_GRAVITY, "default", "-", "a zeroed parameter block gives gravity hold", 0);

    for (r = COBOT_REACT_GRAVITY; r <= COBOT_REACT_HOLD; ++r) {
        for (f = 0; f < N_FAULTS; ++f) one_case(r, f);
    }

    /* gravity hold with saturation: clipped to +-tau_max, reported */
    if (start(&c, &prm, COBOT_REACT_GRAVITY, 1, u_prev)) {
        memcpy(q, c.q_d, sizeof q);
        memcpy(qd, c.last.qd_d, sizeof qd);
        gravity_of(q, g);
        for (i = 0; i < NJ; ++i) { /* half of |g| as the limit of every joint */
            c.prm.tau_max[i] = (casadi_real)0.5 * cobot_fabs(g[i]);
            want[i] = g[i] < -c.prm.tau_max[i] ? -c.prm.tau_max[i] : (g[i] > c.prm.tau_max[i] ? c.prm.tau_max[i] : g[i]);
            if (want[i] != g[i]) clipped = 1;
        }
        qd[0] = (casadi_real)NAN;
        st = cobot_ctrl_step(&c, q, qd, u);
        check(clipped && (st & ~COBOT_DAMPED) == (COBOT_QD_NOT_FINITE | COBOT_GRAVITY_HOLD | COBOT_SATURATED) &&
                  memcmp(u, want, sizeof u) == 0,
              "gravity", "qd_nan, saturate on", "u == g(q) clipped to +-tau_max", st);
    } else {
        check(0, "gravity", "qd_nan, saturate on", "start", 0);
    }
    /* a step on a controller whose init failed: zero torque */
    memset(&prm, 0, sizeof prm);
    st = cobot_ctrl_init(&c, &prm, q);
    check((st & COBOT_NOT_INITIALISED) && (st & COBOT_BAD_DT) && (st & COBOT_BAD_PATH), "-", "init refused",
          "a zeroed parameter block: bad dt and bad path", st);
    for (i = 0; i < NJ; ++i) u[i] = 1;
    st = cobot_ctrl_step(&c, q, qd, u);
    check(st == (COBOT_NOT_INITIALISED | COBOT_ZERO_TORQUE) && u[0] == 0 && u[NJ - 1] == 0, "-", "not initialised",
          "u == 0", st);

    printf("fault_check: %d cases, %d failed (casadi_real = %s)\n", cases, failures,
           sizeof(casadi_real) == sizeof(double) ? "double" : "float");
    return failures ? 1 : 0;
}
