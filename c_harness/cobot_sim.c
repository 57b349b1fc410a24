/* cobot_sim.c - the simulated plant; see cobot_sim.h. */
#include <math.h>

#include "cobot_finite.h"
#include "cobot_sim.h"

#define NJ COBOT_N
#define COUNT(a) ((long)(sizeof(a) / sizeof((a)[0])))

#define CHECK_WORK(s, fn) check_work((s), CC_FN(fn)(&sz[0], &sz[1], &sz[2], &sz[3]), sz)

static cobot_status check_work(const cobot_sim *s, int ret, const casadi_int *sz)
{
    if (ret != 0 || (long)sz[0] > COUNT(s->arg) || (long)sz[1] > COUNT(s->res) || (long)sz[2] > COUNT(s->iw) ||
        (long)sz[3] > COUNT(s->w)) {
        return COBOT_WORK_TOO_SMALL;
    }
    return COBOT_OK;
}

cobot_status cobot_sim_init(cobot_sim *s, const casadi_real q0[NJ], const casadi_real qd0[NJ])
{
    int i;
    cobot_status st;
    casadi_int sz[4] = {0, 0, 0, 0};
    if (s == 0 || q0 == 0 || qd0 == 0) {
        return COBOT_NULL_POINTER;
    }
    st = CHECK_WORK(s, plant_rk4_work);
    st |= CHECK_WORK(s, fk_work);
    if (CC_FN(plant_rk4_casadi_real_size)() != (int)sizeof(casadi_real)) {
        st |= COBOT_BAD_LAYOUT;
    }
    if (st != COBOT_OK) {
        return st;
    }
    if (!all_finite(q0, NJ)) st |= COBOT_Q_NOT_FINITE;
    if (!all_finite(qd0, NJ)) st |= COBOT_QD_NOT_FINITE;
    if (st != COBOT_OK) {
        return st;
    }
    for (i = 0; i < NJ; ++i) {
        s->q[i] = q0[i];
        s->qd[i] = qd0[i];
    }
    s->gcomp = 0;
    return COBOT_OK;
}

cobot_status cobot_sim_step(cobot_sim *s, const casadi_real u[NJ], casadi_real dt)
{
    casadi_real q[NJ], qd[NJ];
    int i;
    if (!all_finite(u, NJ) || !isfinite(dt)) {
        return COBOT_NOT_FINITE;
    }
    for (i = 0; i < NJ; ++i) {
        q[i] = s->q[i];
        qd[i] = s->qd[i];
    }
    s->arg[0] = q;
    s->arg[1] = qd;
    s->arg[2] = u;
    s->arg[3] = &dt;
    s->arg[4] = &s->gcomp;
    s->res[0] = s->q;
    s->res[1] = s->qd;
    if (CC_FN(plant_rk4)(s->arg, s->res, s->iw, s->w, 0) != 0 || !all_finite(s->q, NJ) || !all_finite(s->qd, NJ)) {
        return COBOT_NOT_FINITE;
    }
    return COBOT_OK;
}

cobot_status cobot_sim_pose(cobot_sim *s, casadi_real T[16])
{
    s->arg[0] = s->q;
    s->res[0] = T;
    if (CC_FN(fk)(s->arg, s->res, s->iw, s->w, 0) != 0 || !all_finite(T, 16)) {
        return COBOT_NOT_FINITE;
    }
    return COBOT_OK;
}
