/* cobot_path.c - time law (eq. 26), line and half-circle paths; see cobot_path.h.
 * The operations are written in the order of cobot_casadi/loops/paths.py so that the double build gives
 * the same values as NumPy (to the last bit where libm agrees). */
#include <math.h>

#include "cobot_path.h"
#include "cobot_math.h"

#define COBOT_PI ((casadi_real)3.14159265358979323846)

static int finite3(const casadi_real x[3])
{
    return isfinite(x[0]) && isfinite(x[1]) && isfinite(x[2]);
}

static casadi_real dot3(const casadi_real a[3], const casadi_real b[3])
{
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}

cobot_status cobot_path_init(cobot_path *path, const cobot_path_spec *spec)
{
    const cobot_path_spec *s = spec;
    int i;
    if (path == 0 || spec == 0) {
        return COBOT_NULL_POINTER;
    }
    if (!(finite3(s->A) && finite3(s->B) && finite3(s->bulge) && finite3(s->eta2_start) &&
          finite3(s->eta2_end) && isfinite(s->tf))) {
        return COBOT_BAD_PATH;
    }
    if (!(s->tf > 0) || (s->kind != COBOT_PATH_LINE && s->kind != COBOT_PATH_HALF_CIRCLE)) {
        return COBOT_BAD_PATH;
    }
    path->spec = *s;
    for (i = 0; i < 3; ++i) {
        path->d[i] = s->B[i] - s->A[i];
        path->d_eta2[i] = s->eta2_end[i] - s->eta2_start[i];
        path->C[i] = (casadi_real)0.5 * (s->A[i] + s->B[i]);
        path->u[i] = s->A[i] - path->C[i];
        path->v[i] = 0;
    }
    if (s->kind == COBOT_PATH_HALF_CIRCLE) {
        casadi_real uu = dot3(path->u, path->u), R = cobot_sqrt(uu), b_perp[3], nb, k;
        if (!(R >= (casadi_real)1e-12)) {
            return COBOT_BAD_PATH; /* A == B: no circle */
        }
        k = dot3(s->bulge, path->u) / uu;
        for (i = 0; i < 3; ++i) {
            b_perp[i] = s->bulge[i] - k * path->u[i];
        }
        nb = cobot_sqrt(dot3(b_perp, b_perp));
        if (!(nb >= (casadi_real)1e-9 * cobot_sqrt(dot3(s->bulge, s->bulge))) || !(nb > 0)) {
            return COBOT_BAD_PATH; /* bulge parallel to AB (or zero) */
        }
        for (i = 0; i < 3; ++i) {
            path->v[i] = R * b_perp[i] / nb;
        }
    }
    return COBOT_OK;
}

/* sigma, its first and second time derivative, eq. (26) normalised to [0, 1] */
static void time_law(casadi_real tf, casadi_real t, casadi_real *s, casadi_real *sd, casadi_real *sdd)
{
    casadi_real two_pi = (casadi_real)2 * COBOT_PI;
    casadi_real tc = t < 0 ? (casadi_real)0 : (t > tf ? tf : t);
    casadi_real w = two_pi / tf;
    int inside = t > 0 && t < tf;
    *s = t >= tf ? (casadi_real)1 : (t <= 0 ? (casadi_real)0 : tc / tf - cobot_sin(w * tc) / two_pi);
    *sd = inside ? ((casadi_real)1 - cobot_cos(w * tc)) / tf : (casadi_real)0;
    *sdd = inside ? w * cobot_sin(w * tc) / tf : (casadi_real)0;
}

void cobot_path_eval(const cobot_path *path, casadi_real t, casadi_real eta[6], casadi_real eta_dot[6],
                     casadi_real eta_ddot[6])
{
    const cobot_path_spec *sp = &path->spec;
    casadi_real s, sd, sdd, p[3], dp[3], ddp[3];
    int i;
    time_law(sp->tf, t, &s, &sd, &sdd);
    if (sp->kind == COBOT_PATH_HALF_CIRCLE) {
        casadi_real a = COBOT_PI * s, c = cobot_cos(a), sn = cobot_sin(a), pi2 = COBOT_PI * COBOT_PI;
        for (i = 0; i < 3; ++i) {
            p[i] = path->C[i] + c * path->u[i] + sn * path->v[i];
            dp[i] = COBOT_PI * (-sn * path->u[i] + c * path->v[i]);
            ddp[i] = -pi2 * (c * path->u[i] + sn * path->v[i]);
        }
    } else {
        for (i = 0; i < 3; ++i) {
            p[i] = sp->A[i] + s * path->d[i];
            dp[i] = path->d[i];
            ddp[i] = 0;
        }
    }
    for (i = 0; i < 3; ++i) {
        if (eta) {
            eta[i] = p[i];
            eta[3 + i] = sp->eta2_start[i] + s * path->d_eta2[i];
        }
        if (eta_dot) {
            eta_dot[i] = dp[i] * sd;
            eta_dot[3 + i] = sd * path->d_eta2[i];
        }
        if (eta_ddot) {
            eta_ddot[i] = ddp[i] * (sd * sd) + dp[i] * sdd;
            eta_ddot[3 + i] = sdd * path->d_eta2[i];
        }
    }
}
